"""``flexlab labs`` and ``flexlab model``: what labs exist, and a lab's linear model."""

from __future__ import annotations

from flexlab.cli.common import add_common, emit, lab_and_params, matrix_lines, poles_inline


def cmd_labs(args) -> int:
    """List the labs (from the registry; imports no lab module)."""
    from flexlab.labs.registry import LABS

    payload = {"labs": [{"id": i.id, "title": i.title, "plant": i.plant, "workbook": i.workbook}
                        for i in LABS.values()]}
    text = "\n".join(f"{i.id:24s} {i.title}: {i.plant}" for i in LABS.values())
    emit(args, payload, text)
    return 0


def cmd_model(args) -> int:
    """A, B, C, D, poles, stability and controllability of the lab's model."""
    lab, params = lab_and_params(args)
    model = lab.linear_model(params)
    payload = {"lab": lab.id, "parameters": params.as_dict(), **model.to_dict()}
    text = (f"Linear model of {lab.id} (states {', '.join(model.states)}; input "
            f"{model.inputs[0]})\nA =\n{matrix_lines(model.A)}\nB =\n{matrix_lines(model.B)}\n"
            f"C =\n{matrix_lines(model.C)}\nD =\n{matrix_lines(model.D)}\n"
            f"open-loop poles: {poles_inline(model.poles())}\n"
            f"stability: {model.stability()}\n"
            f"controllability: rank {model.controllability_rank()} of {model.n_states} -> "
            f"{'controllable' if model.is_controllable() else 'NOT controllable'}")
    emit(args, payload, text)
    return 0


def add_parsers(sub) -> None:
    """Register ``labs`` and ``model``."""
    sp = sub.add_parser("labs", help="list the labs")
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_labs)

    sp = sub.add_parser("model", help="linear model: A, B, C, D, poles, stability, "
                        "controllability")
    add_common(sp)
    sp.set_defaults(func=cmd_model)
