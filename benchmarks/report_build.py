"""Time to build each lab's report (figures included) from a finished lab run.

Usage::

    python benchmarks/report_build.py [--repeat N] [--labs LAB ...] [--json FILE]

For each lab, the lab runs once on the virtual twin (seed 0), then ``build_report`` is
timed ``N`` times into a temporary folder (the first build, which warms caches, is not
counted): wall time and CPU time (this process and its figure workers; the CPU time stays
meaningful on a machine shared with other work, the wall time does not).  ``--rebuild``
times ``flexlab report DIR`` instead (rehydrating the result from a results folder, then
building), each time in a fresh process, as a user runs it.  The script uses only the lab
contract (``Lab.run``, or a module's ``run_lab`` in an older checkout) and
``flexlab.report.lab_report.build_report``, so the same file times an older checkout
(``PYTHONPATH=that/src python benchmarks/report_build.py``) for a before/after table.

The goal: under 3 s per lab on a 2-core machine.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

LABS = ("rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint")


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_lab(lab: str, repeat: int, workers: int | None = None) -> dict:
    """Build ``lab``'s report ``repeat`` times after one warm-up build.

    CPU time counts this process and the figure workers it started (``workers``: passed
    to ``build_report`` where it takes it).
    """
    import flexlab
    import flexlab.labs.registry as registry
    from flexlab.report.lab_report import build_report

    loaded = registry.get_lab(lab).load()
    result = loaded.run() if hasattr(loaded, "run") else loaded.run_lab()
    kwargs = {}
    params = inspect.signature(build_report).parameters
    if "lab_title" in params:  # an older checkout
        kwargs["lab_title"] = registry.get_lab(lab).title
    if "workers" in params:
        kwargs["workers"] = workers
    elif workers:
        raise SystemExit("this checkout's build_report draws in one process (no workers=)")
    walls, cpus, sizes, figures = [], [], [], 0
    for i in range(repeat + 1):
        with tempfile.TemporaryDirectory() as tmp:
            w0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
            rep = build_report(result, figures_dir=Path(tmp), **kwargs)
            page = rep.to_html()
            wall = time.perf_counter() - w0
            cpu = time.process_time() - c0 + _children_cpu() - k0
            figures = len(list(Path(tmp).glob("*.png")))
        if i:  # the first build warms caches (fonts, imports)
            walls.append(wall)
            cpus.append(cpu)
            sizes.append(len(page.encode("utf-8")))
    return {"lab": lab, "flexlab": getattr(flexlab, "__file__", ""), "figures": figures,
            "workers": kwargs.get("workers"),
            "wall_best_s": min(walls), "wall_median_s": statistics.median(walls),
            "cpu_best_s": min(cpus), "cpu_median_s": statistics.median(cpus),
            "html_bytes": sizes[-1], "repeat": repeat}


def time_rebuild(lab: str, repeat: int) -> dict:
    """``flexlab report DIR`` in a fresh process, ``repeat`` times, after one ``flexlab run``."""
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        subprocess.run([sys.executable, "-m", "flexlab.cli.app", "run", lab, "--out", str(out),
                        "--json"], check=True, capture_output=True)
        walls = []
        for _ in range(repeat):
            w0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "flexlab.cli.app", "report", str(out),
                            "--json"], check=True, capture_output=True)
            walls.append(time.perf_counter() - w0)
        figures = len(list((out / "figures").glob("*.png")))
    return {"lab": lab, "figures": figures, "rebuild_wall_best_s": min(walls),
            "rebuild_wall_median_s": statistics.median(walls), "repeat": repeat}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--labs", nargs="+", default=list(LABS), choices=LABS)
    ap.add_argument("--workers", type=int, default=None,
                    help="figure worker processes (default: the library's choice)")
    ap.add_argument("--rebuild", action="store_true",
                    help="time 'flexlab report DIR' in a fresh process (import and rehydrate "
                    "included)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rows = []
    if args.rebuild:
        print(f"{'lab':24s} {'figs':>4s} {'wall best':>10s} {'wall med':>9s}  (flexlab report)")
        for lab in args.labs:
            row = time_rebuild(lab, args.repeat)
            rows.append(row)
            print(f"{lab:24s} {row['figures']:4d} {row['rebuild_wall_best_s']:9.2f}s "
                  f"{row['rebuild_wall_median_s']:8.2f}s", flush=True)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=2) + "\n")
        return 0
    print(f"{'lab':24s} {'figs':>4s} {'wall best':>10s} {'wall med':>9s} {'cpu best':>9s} "
          f"{'cpu med':>8s} {'HTML':>8s}")
    for lab in args.labs:
        row = time_lab(lab, args.repeat, args.workers)
        rows.append(row)
        print(f"{lab:24s} {row['figures']:4d} {row['wall_best_s']:9.2f}s "
              f"{row['wall_median_s']:8.2f}s {row['cpu_best_s']:8.2f}s "
              f"{row['cpu_median_s']:7.2f}s {row['html_bytes'] / 1e6:6.2f}MB", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", file=sys.stderr)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
