"""``flexlab labs`` and ``flexlab model``: what labs exist, and a lab's linear model."""

from __future__ import annotations

from flexlab.cli.common import (
    add_common,
    emit,
    lab_model,
    lab_payload,
    load_lab,
    named_matrices,
    poles_inline,
)


def cmd_labs(args) -> int:
    """List the labs (from the registry), or with ``--params LAB`` that lab's parameters."""
    from flexlab.labs.registry import LABS

    if args.params:
        return _lab_parameters(args)
    payload = {"labs": [{"id": i.id, "title": i.title, "plant": i.plant, "workbook": i.workbook}
                        for i in LABS.values()]}
    text = "\n".join(f"{i.id:24s} {i.title}: {i.plant}" for i in LABS.values())
    emit(args, payload, text)
    return 0


def _lab_parameters(args) -> int:
    """The parameter names of a lab (what ``--set`` accepts), with value, unit and source."""
    lab = load_lab(args.params)
    params = lab.nominal_parameters()
    rows = params.table()
    payload = {"lab": lab.id, "parameters": rows}
    width = max(len(r["name"]) for r in rows)
    lines = [f"Parameters of {lab.id} (--set NAME=VALUE; * derived from others unless set):"]
    lines += [f"  {r['name']:{width}s} {r['value']:<12.6g} {r['unit']:12s} {r['source']}"
              + (" *" if r["derived"] else "") for r in rows]
    emit(args, payload, "\n".join(lines))
    return 0


def cmd_model(args) -> int:
    """A, B, C, D, poles, stability and controllability of the lab's model."""
    lab, params, model = lab_model(args)
    payload = lab_payload(lab, params, model.to_dict())
    text = (f"Linear model of {lab.id} (states {', '.join(model.states)}; input "
            f"{model.inputs[0]})\n"
            + named_matrices({"A": model.A, "B": model.B, "C": model.C, "D": model.D})
            + f"\nopen-loop poles: {poles_inline(model.poles())}\n"
            f"stability: {model.stability()}\n"
            f"controllability: rank {model.controllability_rank()} of {model.n_states} -> "
            f"{'controllable' if model.is_controllable() else 'NOT controllable'}")
    emit(args, payload, text)
    return 0


def add_parsers(sub) -> None:
    """Register ``labs`` and ``model``."""
    sp = sub.add_parser("labs", help="list the labs, or a lab's parameters")
    sp.add_argument("--params", metavar="LAB", help="list the parameters of LAB (the names "
                    "--set accepts) with value, unit and source")
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_labs)

    sp = sub.add_parser("model", help="linear model: A, B, C, D, poles, stability, "
                        "controllability")
    add_common(sp)
    sp.set_defaults(func=cmd_model)
