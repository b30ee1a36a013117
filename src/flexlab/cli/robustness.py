"""``flexlab robustness``: a design over the twin's units, a Monte Carlo study.

The command checks every input (the lab, the gain or the results.json it comes from,
the count, the seed, the distributions, the output folder, Dask and its scheduler)
before any twin runs, then calls :func:`flexlab.robustness.run_robustness` and writes
``robustness.json`` (the study's :meth:`~flexlab.robustness.RobustnessResult.to_dict`)
and ``robustness.html`` (:func:`flexlab.report.robustness.robustness_report`) into an
output folder of its own (:class:`~flexlab.report.outputs.OutputFolder`: a user's
folder is never written, an earlier result is kept in ``earlier-runs/``).
"""

from __future__ import annotations

import sys
from typing import Any

from flexlab.cli.common import add_common, emit, lab_and_params, parse_numbers
from flexlab.errors import DesignError

#: Free space a study needs: robustness.json and an HTML report with four histograms.
REQUIRED_BYTES = 5_000_000


def _gain(args, lab) -> tuple[list[float] | None, str | None]:
    """The gain of ``--gain`` or ``--from`` (None: the lab's default design) and its origin."""
    from flexlab.robustness import gain_from_results

    if args.gain is not None:
        return parse_numbers(args.gain, "--gain"), "given with --gain"
    if args.from_results is None:
        return None, None
    owner, gain = gain_from_results(args.from_results)
    if owner != lab.id:
        raise DesignError(f"--from {args.from_results} holds a result of {owner}, not of "
                          f"{lab.id}; give --lab {owner} or a results.json of {lab.id}")
    return gain.tolist(), f"the design of {args.from_results}"


def _g(value: Any) -> str:
    """A JSON-ready number for the terminal (infinities and NaN arrive as text)."""
    return format(value, ".4g") if isinstance(value, (int, float)) else str(value)


def _table(d: dict[str, Any]) -> str:
    """The terminal summary of a study's ``to_dict()``."""
    lines = [f"{d['lab']}: {d['runs']} twin units (twin seeds {d['twin_seeds'][0]} to "
             f"{d['twin_seeds'][1]}), {d['feedback']} feedback",
             f"K = [{', '.join(f'{k:.4g}' for k in d['gain'])}]"
             + (f", Ki = {d['integral_gain']:.4g}" if d["integral_gain"] else ""),
             f"design: {d['design']}"]
    specs = list(d["specs"].values())
    limits = [f"<= {s['limit']:g} {s['unit']}" for s in specs]
    wl = max(len("every specification"), *(len(s["label"]) for s in specs))
    wm = max(len("limit"), *(len(x) for x in limits))
    lines.append(f"  {'specification':<{wl}} {'limit':>{wm}} {'pass':>7} {'median':>10} "
                 f"{'worst':>10}  worst unit")
    for s, limit in zip(specs, limits, strict=True):
        lines.append(f"  {s['label']:<{wl}} {limit:>{wm}} {100 * s['pass_fraction']:6.1f}% "
                     f"{_g(s['median']):>10} {_g(s['worst']):>10}  seed {s['worst_twin_seed']}")
    lines.append(f"  {'every specification':<{wl}} {'':>{wm}} "
                 f"{100 * d['all_specs_pass_fraction']:6.1f}%")
    worst = [w for w in d["worst_cases"] if w["failed"]]
    if worst:
        lines.append("worst cases: " + "; ".join(
            f"seed {w['twin_seed']} fails {', '.join(w['failed'])}"
            + (" (stopped by a safety limit)" if w["stopped"] else "") for w in worst))
    else:
        lines.append(f"every unit passes; the nearest to a limit: seed "
                     f"{d['worst_cases'][0]['twin_seed']} at "
                     f"{_g(100 * d['worst_cases'][0]['worst_ratio_to_limit'])} % of it")
    if d["stopped_runs"]:
        lines.append(f"{d['stopped_runs']} runs stopped by a safety limit (they fail every "
                     "specification)")
    lines.append(f"{d['runs']} runs in {d['elapsed_s']:.2f} s on {d['scheduler']}")
    return "\n".join(lines)


def cmd_robustness(args) -> int:
    """Run the study and write robustness.json and robustness.html."""
    from flexlab.jsonio import dumps
    from flexlab.report.outputs import OutputFolder
    from flexlab.report.robustness import robustness_report
    from flexlab.robustness import load_distributions, run_robustness, study_lab

    lab = study_lab(args.lab)
    params = None
    if args.set:
        if args.gain is not None or args.from_results is not None:
            raise DesignError("--set changes the model the lab's default design is made on; "
                              "with --gain or --from there is no design to make")
        _, params = lab_and_params(args)
    gain, design = _gain(args, lab)
    dists = load_distributions(args.distributions, lab.id) if args.distributions else None
    folder = OutputFolder(args.out or f"robustness-{lab.id}", lab=lab.id,
                          required_bytes=REQUIRED_BYTES)
    folder.check()  # refusals and free space, before any twin runs

    def progress(msg: str) -> None:
        if not args.json:
            print(f"  - {msg}", file=sys.stderr)

    with folder:  # locked for the study; nothing is written before it ends
        result = run_robustness(lab.id, runs=args.runs, seed=args.seed, gain=gain,
                                design=design, design_parameters=params, partial=args.partial,
                                distributions=dists, scheduler=args.scheduler,
                                dask_local=args.dask, progress=progress)
        d = result.to_dict()
        data = folder.write_file("robustness.json", dumps(d, indent=2) + "\n")
        report = folder.write_file("robustness.html", robustness_report(result).to_html())
    shown = folder.given
    emit(args, {**d, "out": str(shown), "results": str(shown / data.name),
                "report": str(shown / report.name)},
         f"{_table(d)}\nwrote {shown / report.name} and {shown / data.name}")
    return 0


def add_parsers(sub) -> None:
    """Register ``robustness``."""
    sp = sub.add_parser("robustness", help="a design over many twin units (a Monte Carlo "
                        "study): pass fraction of each specification, worst cases, histograms")
    add_common(sp)
    source = sp.add_mutually_exclusive_group()
    source.add_argument("--gain", help="the gain K1,K2,K3,K4 (for a lab with integral action "
                        "a fifth entry, Ki); default: the lab's default design on its nominal "
                        "model")
    source.add_argument("--from", dest="from_results", metavar="RESULTS_JSON",
                        help="the final design of a 'flexlab run' of the same lab")
    sp.add_argument("--runs", type=int, required=True, help="number of twin units")
    sp.add_argument("--seed", type=int, default=0, help="twin seed of the first unit; unit i "
                    "is the twin 'flexlab run --seed SEED+i' meets (default 0)")
    sp.add_argument("--partial", action="store_true", help="partial-state feedback (the "
                    "lab's second stage) instead of full-state")
    sp.add_argument("--distributions", metavar="FILE.toml", help="draw the twin's true "
                    "parameters from these distributions ([parameters.NAME] tables with "
                    "uniform, normal or value) instead of the twin's own draws")
    where = sp.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of "
                       "this scheduler (pip install 'flexlab[dask]')")
    where.add_argument("--dask", action="store_true", help="run on a local Dask cluster of "
                       "two worker processes")
    sp.add_argument("--out", metavar="DIR", help="output folder (default robustness-LAB)")
    sp.set_defaults(func=cmd_robustness)
