"""``flexlab tune``: weights tuned to the lab's specifications, or one weight swept."""

from __future__ import annotations

from flexlab.cli.common import add_common, emit, lab_and_params, parse_numbers, plot_path
from flexlab.errors import DesignError


def cmd_tune(args) -> int:
    """Tune (or sweep) the lab's LQR weights in simulation and confirm on the twin."""
    from flexlab.design.tune import confirm_on_rig, sweep, tune
    from flexlab.design.tune_report import sweep_plot, sweep_text, tuning_text

    lab, params = lab_and_params(args)
    if lab.tuning_problem is None:
        raise DesignError(f"{lab.id} has no tuning problem yet: design with 'flexlab design "
                          f"{'place' if lab.design_method == 'pole placement' else 'lqr'}'")
    from flexlab.preflight import check_seed

    check_seed(args.seed)
    plot = plot_path(args.plot) if args.plot else None  # checked before any work
    problem = lab.tuning_problem(params)
    if args.sweep is not None:
        base = tuple(parse_numbers(args.q, "--q")) if args.q else None
        rows = sweep(problem, args.sweep, base_q=base)
        payload = {"lab": lab.id, "sweep": args.sweep, "rows": rows}
        text = sweep_text(lab.id, args.sweep, rows, problem.setup.specs)
        if plot is not None:
            payload["plot"] = str(sweep_plot(plot, lab.id, args.sweep, rows,
                                             problem.setup.specs))
            text += f"\nwrote {plot}"
        emit(args, payload, text)
        return 0
    if args.plot:
        raise DesignError("--plot draws the --sweep study; give --sweep WEIGHT with it")
    result = tune(problem, margin=args.margin, criterion=args.criterion)
    rig = None if args.no_rig else confirm_on_rig(problem, result, seed=args.seed)
    payload = {"lab": lab.id, "parameters": params.as_dict(), **result.to_dict(), "rig": rig}
    emit(args, payload, tuning_text(lab.id, result, rig))
    return 0 if result.passed and (rig is None or rig["all_specs_pass"]) else 1


def add_parsers(sub) -> None:
    """Register ``tune``."""
    sp = sub.add_parser("tune", help="tune the LQR weights to the lab's specifications in "
                        "simulation, or sweep one weight")
    add_common(sp)
    sp.add_argument("--margin", type=float, default=0.1,
                    help="distance inside each limit, as a fraction (default 0.1 = 10 %%)")
    sp.add_argument("--criterion", choices=("least-voltage", "robust"), default=None,
                    help="choose among passing designs by the least voltage or the largest "
                    "worst-case margin over the lab's plant family (default: the lab's)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the virtual rig the design is "
                    "confirmed on (default 0)")
    sp.add_argument("--no-rig", action="store_true", help="do not confirm on the rig")
    sp.add_argument("--sweep", metavar="WEIGHT", help="vary one weight (q1..q4 or r) instead "
                    "of tuning, and tabulate gains and metrics")
    sp.add_argument("--q", help="with --sweep: the other weights q1,q2,q3,q4 (default the "
                    "lab's)")
    sp.add_argument("--plot", metavar="FILE", help="with --sweep: also draw the table into FILE "
                    "(.png, .svg or .pdf)")
    sp.set_defaults(func=cmd_tune)
