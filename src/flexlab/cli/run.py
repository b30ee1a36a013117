"""``flexlab run LAB``: a whole lab, written to an output folder."""

from __future__ import annotations

import sys
from typing import Any

from flexlab.cli.common import add_common, emit, load_lab, parse_numbers
from flexlab.errors import DesignError, SpecificationError


def _design_options(args, lab) -> dict[str, Any]:
    """The LQR weights given on the command line, for a lab whose config takes them."""
    options: dict[str, Any] = {}
    if args.q is None and args.r is None:
        return options
    if not {"q", "r"} <= set(lab.config_fields()):
        raise DesignError(f"--q/--r set LQR weights; {lab.id} designs its gain by "
                          f"{lab.design_method} (try other poles with 'flexlab design place')")
    if args.q is not None:
        options["q"] = tuple(parse_numbers(args.q, "--q"))
    if args.r is not None:
        r_values = parse_numbers(args.r, "--r")
        if len(r_values) != 1:
            raise DesignError(f"expected 1 input weight R, got {len(r_values)}: {args.r}")
        options["r"] = r_values[0]
    return options


def cmd_run(args) -> int:
    """Do the whole lab and write results.json, report.html, figures and data."""
    from flexlab.params import parse_assignments
    from flexlab.report.outputs import check_output_folder, write_lab_outputs

    lab = load_lab(args.lab)
    overrides = parse_assignments(args.set)
    lab.parameters(overrides)  # validate before any experiment
    check_output_folder(args.out)
    options: dict[str, Any] = {"seed": args.seed, "overrides": overrides,
                               **_design_options(args, lab)}
    if args.band is not None:  # else the lab's own band (2 % link, 4 % joint, 5 % cart)
        if not 0 < args.band < 100:
            raise SpecificationError(f"--band is a percentage of the step in (0, 100), e.g. 2 "
                                     f"or 5; got {args.band:g}")
        options["settling_band"] = args.band / 100.0
    config = lab.make_config(**options)
    lab.check_config(config)  # weights and options, before any experiment
    rig_factory = lab.real_rig_factory() if args.rig == "quanser" else None
    quiet = args.json

    def progress(msg: str) -> None:
        if not quiet:
            print(f"  - {msg}", file=sys.stderr)

    result = lab.run(config, rig_factory=rig_factory, progress=progress)
    paths = write_lab_outputs(result, args.out)
    r = result.results
    lines = [f"{lab.title} lab on the {r['rig'].get('kind', '?')} rig (seed {args.seed})",
             *lab.summary_lines(r), f"wrote {paths['report']}"]
    emit(args, {"out": str(args.out), **{k: str(v) for k, v in paths.items()}, **r},
         "\n".join(lines))
    return 0


def add_parsers(sub) -> None:
    """Register ``run``."""
    sp = sub.add_parser("run", help="do a whole lab and write results.json, report.html, "
                        "figures and data")
    sp.add_argument("lab", help="lab id (see 'flexlab labs')")
    sp.add_argument("--out", default="flexlab-out", help="output folder (default flexlab-out)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the virtual rig (default 0)")
    sp.add_argument("--rig", choices=("virtual", "quanser"), default="virtual",
                    help="virtual twin (default) or a real Quanser rig through the HIL API")
    sp.add_argument("--q", help="LQR weights q1,q2,q3,q4 instead of the lab's default")
    sp.add_argument("--r", help="LQR input weight R instead of the lab's default")
    sp.add_argument("--band", type=float, default=None, metavar="PERCENT",
                    help="settling band in percent of the step (default: the lab's, 2 for the "
                    "link, 4 for the joint, 5 for the cart)")
    add_common(sp, lab_required=False)
    sp.set_defaults(func=cmd_run)
