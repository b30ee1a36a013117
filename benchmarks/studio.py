"""Slider-to-update latency of the studio, server side, for each lab.

Usage::

    python benchmarks/studio.py [--moves N] [--json FILE]

One "update" is what the page does after a slider move: the design (the lab's design
space), the simulation of the tracking experiment, the uncertainty band (a batch over the
band's plants), the tuning-log row and the plot data (trace and band columns, the
specification table).  Goal: under 50 ms.  The reference row of each lab is the same
update with the simulation forced onto the Python loop (``run_tracking`` on a
``LinearModelRig``): the path the compiled engine replaces.  On a lab whose controller
the engine does not run yet, both rows are the Python loop.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import flexlab.simulation as simulation  # noqa: E402
from flexlab.interactive.session import TuningSession  # noqa: E402
from flexlab.interactive.view import (  # noqa: E402
    band_columns,
    spec_rows,
    spec_table_html,
    trace_columns,  # noqa: E402
)

#: The cases: (label, lab, knob moved, the values it steps through, starting values).  The
#: joint with filtered derivatives shows what its observers will cost on a compiled path.
CASES = (("rotary-flexible-link", "rotary-flexible-link", "q1", np.geomspace(50, 800, 8), {}),
         ("rotary-flexible-joint", "rotary-flexible-joint", "wn", np.linspace(16, 24, 8), {}),
         ("joint, filtered deriv.", "rotary-flexible-joint", "wn", np.linspace(16, 24, 8),
          {"estimator": "filtered-derivative"}),
         ("linear-flexible-joint", "linear-flexible-joint", "q2", np.geomspace(3e5, 3e6, 8), {}))


def _update(session: TuningSession, knob: str, value: float) -> dict[str, float]:
    t0 = time.perf_counter()
    out = session.set(**{knob: float(value)})
    t1 = time.perf_counter()
    band = session.compute_band(out.evaluation)
    t2 = time.perf_counter()
    trace_columns(out.evaluation.stage)
    if band is not None:
        band_columns(band, out.evaluation.stage)
    spec_table_html(spec_rows(out.evaluation, band))
    t3 = time.perf_counter()
    return {"design_ms": 1e3 * out.evaluation.timings_s["design"],
            "simulation_ms": 1e3 * out.evaluation.timings_s["simulation"],
            "band_ms": 1e3 * (t2 - t1), "plot_data_ms": 1e3 * (t3 - t2),
            "total_ms": 1e3 * (t3 - t0)}


def measure(case, moves: int, *, python_loop: bool = False) -> dict:
    label, lab, knob, values, start = case
    saved = simulation.PATHS
    if python_loop:
        simulation.PATHS = (simulation.python_loop_path,)
    try:
        session = TuningSession(lab, band=False, values=start)
        _update(session, knob, values[0])  # warm-up (compilation, caches)
        rows = [_update(session, knob, values[i % len(values)]) for i in range(1, moves + 1)]
        path = session.current.path
    finally:
        simulation.PATHS = saved
    out = {"case": label, "lab": lab, "knob": knob, "path": path,
           "plants_in_band": len(session.plants()), "moves": moves}
    for key in rows[0]:
        vals = sorted(r[key] for r in rows)
        out[key] = {"median": statistics.median(vals),
                    "p90": vals[min(len(vals) - 1, int(0.9 * len(vals)))]}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--moves", type=int, default=20, help="slider moves per lab")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    results = []
    print(f"studio update latency (server side), median [p90] ms over {args.moves} moves; "
          f"load average {load:.2f}")
    print(f"{'lab':24s} {'path':16s} {'design':>13s} {'simulation':>15s} {'band':>15s} "
          f"{'plot data':>11s} {'total':>15s}  vs Python loop")
    for case in CASES:
        lab = case[0]
        fast = measure(case, args.moves)
        slow = measure(case, max(3, args.moves // 4), python_loop=True)
        ratio = fast["total_ms"]["median"] / slow["total_ms"]["median"]
        results.append({"studio": fast, "python_loop": slow, "ratio_total": ratio})

        def cell(d, key):
            return f"{d[key]['median']:6.1f} [{d[key]['p90']:5.1f}]"

        for name, d in (("studio", fast), ("python loop", slow)):
            tag = f"{ratio:.2f}x" if name == "studio" else ""
            first = name == "studio"
            print(f"{lab if first else '':24s} {d['path'] if first else name:16s} "
                  f"{cell(d, 'design_ms'):>13s} {cell(d, 'simulation_ms'):>15s} "
                  f"{cell(d, 'band_ms'):>15s} {cell(d, 'plot_data_ms'):>11s} "
                  f"{cell(d, 'total_ms'):>15s}  {tag}")
    goal = all(r["studio"]["total_ms"]["median"] < 50 for r in results)
    print(f"goal (median total < 50 ms on every lab): {'met' if goal else 'NOT met'}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"load_average": load, "results": results}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
