"""``flexlab tune``: a lab's design tuned to its specifications, or one parameter swept."""

from __future__ import annotations

import inspect
from typing import Any

from flexlab.cli.common import (
    add_common,
    emit,
    lab_and_params,
    lab_payload,
    parse_numbers,
    parse_poles,
    plot_path,
)
from flexlab.errors import DesignError

#: Options of ``tune`` that shape a lab's tuning problem -> the keyword of the lab's
#: ``tuning_problem`` each sets, and its parser.  A lab whose ``tuning_problem`` has no
#: such keyword refuses the option with one line.
_PROBLEM_OPTIONS = (
    ("--no-integrator", "integral", lambda v: not v),
    ("--zeta", "zeta", lambda t: _one_number(t, "--zeta")),
    ("--wn", "wn", lambda t: _one_number(t, "--wn")),
    ("--extra-poles", "extra_poles",
     lambda t: tuple(p.real for p in parse_poles(t, "--extra-poles"))),
    ("--scale-extra-poles", "scale_extra_poles", bool),
)
_ARG_OF = {"integral": "no_integrator", "scale_extra_poles": "scale_extra_poles"}


def _one_number(text: str, option: str) -> float:
    values = parse_numbers(text, option, example="0.7")
    if len(values) != 1:
        raise DesignError(f"{option} takes one number; got {len(values)}: {text}")
    return values[0]


def _problem_options(args, lab) -> dict[str, Any]:
    """The problem options given, for a lab whose ``tuning_problem`` takes them."""
    taken = inspect.signature(lab.tuning_problem).parameters
    options: dict[str, Any] = {}
    for flag, name, parse in _PROBLEM_OPTIONS:
        value = getattr(args, _ARG_OF.get(name, name))
        if value is None or value is False:
            continue
        if name not in taken:
            what = ("its controller has no integral action" if name == "integral" else
                    "it tunes no pole placement")
            raise DesignError(f"{lab.id} takes no {flag}: {what} (its design: "
                              f"{lab.design_method})")
        options[name] = parse(value)
    return options


def cmd_tune(args) -> int:
    """Tune (or sweep) the lab's design in simulation and confirm on the twin."""
    from flexlab.design.tune import confirm_on_rig, sweep, tune
    from flexlab.design.tune_report import sweep_plot, sweep_text, tuning_text

    lab, params = lab_and_params(args)
    if lab.tuning_problem is None:
        raise DesignError(f"{lab.id} has no tuning problem yet: design with 'flexlab design "
                          f"{'place' if lab.design_method == 'pole placement' else 'lqr'}'")
    from flexlab.preflight import check_seed

    check_seed(args.seed)
    plot = plot_path(args.plot) if args.plot else None  # checked before any work
    problem = lab.tuning_problem(params, **_problem_options(args, lab))
    family = problem.gain_family
    if args.q and not family.input_weight:
        raise DesignError(f"{lab.id} takes no --q: it tunes {family.kind} parameters "
                          f"({', '.join(problem.weight_names)}); set the reference with "
                          + ", ".join(f"--{n}" for n in problem.weight_names if n in
                                      ("zeta", "wn")))
    if args.sweep is not None:
        base = tuple(parse_numbers(args.q, "--q")) if args.q else None
        rows = sweep(problem, args.sweep, base_q=base)
        payload = {"lab": lab.id, "sweep": args.sweep, "family": family.kind, "rows": rows}
        text = sweep_text(lab.id, args.sweep, rows, problem.setup.specs)
        if plot is not None:
            i = problem.weight_names.index(args.sweep) if args.sweep in problem.weight_names \
                else None
            log_x = True if i is None else bool(family.log_mask(len(problem.weight_names))[i])
            payload["plot"] = str(sweep_plot(plot, lab.id, args.sweep, rows,
                                             problem.setup.specs,
                                             gain_labels=problem.gain_labels,
                                             family=family.kind, log_x=log_x))
            text += f"\nwrote {plot}"
        emit(args, payload, text)
        return 0
    if args.plot:
        raise DesignError("--plot draws the --sweep study; give --sweep WEIGHT with it")
    if args.q:
        raise DesignError("--q sets the other weights of a --sweep; give --sweep WEIGHT with it")
    result = tune(problem, margin=args.margin, criterion=args.criterion)
    rig = None if args.no_rig else confirm_on_rig(problem, result, seed=args.seed)
    payload = lab_payload(lab, params, {**result.to_dict(), "rig": rig})
    emit(args, payload, tuning_text(lab.id, result, rig, problem.notes))
    return 0 if result.passed and (rig is None or rig["all_specs_pass"]) else 1


def add_parsers(sub) -> None:
    """Register ``tune``."""
    sp = sub.add_parser("tune", help="tune the lab's design (LQR or LQI weights, or the "
                        "dominant pair of a pole placement) to its specifications in "
                        "simulation, or sweep one parameter")
    add_common(sp)
    sp.add_argument("--margin", type=float, default=0.1,
                    help="distance inside each limit, as a fraction (default 0.1 = 10 %%)")
    sp.add_argument("--criterion", choices=("least-voltage", "robust"), default=None,
                    help="choose among passing designs by the least voltage or the largest "
                    "worst-case margin over the lab's plant family (default: the lab's)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the virtual rig the design is "
                    "confirmed on (default 0)")
    sp.add_argument("--no-rig", action="store_true", help="do not confirm on the rig")
    sp.add_argument("--sweep", metavar="NAME", help="vary one parameter instead of tuning, "
                    "and tabulate gains and metrics: a weight q1..qn or r (LQR and LQI "
                    "labs), zeta or wn (pole placement)")
    sp.add_argument("--q", help="with --sweep: the other weights q1,q2,... (default the "
                    "lab's)")
    sp.add_argument("--plot", metavar="FILE", help="with --sweep: also draw the table into FILE "
                    "(.png, .svg or .pdf)")
    sp.add_argument("--no-integrator", action="store_true",
                    help="tune the LQR stage instead of the lab's LQI (labs with integral "
                    "action)")
    sp.add_argument("--zeta", help="pole placement: the reference damping ratio (the first "
                    "candidate, and the fixed one of --sweep wn; default the lab's)")
    sp.add_argument("--wn", help="pole placement: the reference natural frequency, rad/s "
                    "(the first candidate, and the fixed one of --sweep zeta)")
    sp.add_argument("--extra-poles", help="pole placement: the other poles, e.g. -30,-40 "
                    "(default the lab's)")
    sp.add_argument("--scale-extra-poles", action="store_true",
                    help="pole placement: also search a common factor on the extra poles")
    sp.set_defaults(func=cmd_tune)
