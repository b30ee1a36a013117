"""Speed and accuracy of flexlab side by side with python-control and scipy.

Usage::

    python benchmarks/run.py [--quick] [--json FILE] [--blas-threads N]

Prints a table; with ``--json`` also writes the machine description and every
measurement to ``FILE``.  See ``benchmarks/README.md`` for what each case measures.

BLAS thread pools are limited (default: 1 thread) before numpy is imported, with
environment variables, and again with threadpoolctl when it is installed: on small
matrices a multi-threaded OpenBLAS is slower and erratic.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

_BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
             "NUMEXPR_NUM_THREADS")


def _limit_blas(threads: int) -> dict:
    """Limit BLAS threads; must run before numpy is imported."""
    for var in _BLAS_ENV:
        os.environ[var] = str(threads)
    info = {"requested": threads, "environment": {v: os.environ[v] for v in _BLAS_ENV},
            "threadpoolctl": None}
    try:
        import threadpoolctl
    except ImportError:
        info["method"] = "environment variables (threadpoolctl not installed)"
        return info
    import numpy  # noqa: F401  (load the BLAS libraries so that they can be limited)
    import scipy.linalg  # noqa: F401

    threadpoolctl.threadpool_limits(threads)
    info["method"] = "environment variables + threadpoolctl.threadpool_limits"
    info["threadpoolctl"] = threadpoolctl.__version__
    return info


def _blas_pools() -> list[dict]:
    try:
        import threadpoolctl
    except ImportError:
        return []
    return [{"library": Path(p.get("filepath", "")).name, "api": p.get("internal_api"),
             "version": p.get("version"), "num_threads": p.get("num_threads")}
            for p in threadpoolctl.threadpool_info()]


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _load() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _git_revision() -> dict:
    """The commit measured, and whether the sources differ from it (read-only git calls)."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "src_modified": None}
    return {"commit": head, "src_modified": bool(dirty)}


def machine_info(blas: dict, load_before, load_after) -> dict:
    import numpy
    import scipy

    import control
    import flexlab

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    blas = dict(blas, pools=_blas_pools())
    return {
        "cpu_model": _cpu_model(), "logical_cores": os.cpu_count(), "usable_cores": usable,
        "platform": platform.platform(), "python": platform.python_version(),
        "numpy": numpy.__version__, "scipy": scipy.__version__, "control": control.__version__,
        "flexlab": flexlab.__version__, "flexlab_git": _git_revision(), "blas_threads": blas,
        "load_average_1_5_15_min": {"before": load_before, "after": load_after},
    }


def _fmt_time(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.3f} s"


def _fmt_num(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def table(rows) -> str:
    """The results as an aligned text table."""
    head = ("case", "implementation", "best", "median", "runs", "flexlab/this", "max|diff|",
            "note")
    lines = []
    for r in rows:
        t = r.timing
        runs = f"{t.repeat}x{t.number}" if t else "-"
        lines.append((r.case, r.label, _fmt_time(t.best_s if t else None),
                      _fmt_time(t.median_s if t else None), runs,
                      _fmt_num(r.ratio, ".2f") if r.ratio is not None else "",
                      _fmt_num(r.max_abs_diff, ".1e") if r.max_abs_diff is not None else "",
                      r.note))
    widths = [max(len(h), *(len(x[i]) for x in lines)) for i, h in enumerate(head[:-1])]
    out = ["  ".join(h.ljust(w) for h, w in zip(head[:-1], widths, strict=True)) + "  note"]
    out.append("  ".join("-" * w for w in widths) + "  ----")
    prev = None
    for x in lines:
        if prev is not None and x[0] != prev:
            out.append("")
        prev = x[0]
        cells = "  ".join(v.ljust(w) for v, w in zip(x[:-1], widths, strict=True))
        out.append((cells + "  " + x[-1]).rstrip())
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats (15-30 s); python-control and solve_ivp "
                             "closed loops run once")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--blas-threads", type=int, default=1, metavar="N",
                        help="BLAS threads (default 1)")
    args = parser.parse_args(argv)
    if "numpy" in sys.modules:  # imported by something before us: the env vars come too late
        print("warning: numpy was imported before the BLAS limit was set", file=sys.stderr)
    blas = _limit_blas(args.blas_threads)
    sys.path.insert(0, str(Path(__file__).resolve().parent))

    import cases

    load_before = _load()
    if load_before and load_before[0] > 0.5:
        print(f"note: load average {load_before[0]:.2f} before the run; other processes share "
              "the cores and the times will be high and noisy", file=sys.stderr)
    start = time.perf_counter()

    def progress(msg: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {msg}", file=sys.stderr, flush=True)

    rows = cases.run_all(cases.Settings(quick=args.quick), progress)
    total = time.perf_counter() - start
    machine = machine_info(blas, load_before, _load())
    print(f"flexlab benchmarks ({'quick' if args.quick else 'full'}), {machine['cpu_model']}, "
          f"{machine['usable_cores']} cores, Python {machine['python']}, numpy "
          f"{machine['numpy']}, scipy {machine['scipy']}, control {machine['control']}, "
          f"BLAS threads {args.blas_threads} ({blas['method']}), load average "
          f"{machine['load_average_1_5_15_min']['before']} before the run")
    print("times per run; flexlab/this = flexlab best / this best (above 1: flexlab is slower); "
          "max|diff| against the case's flexlab result")
    print()
    print(table(rows))
    print()
    print(f"total {total:.1f} s")
    if args.json:
        doc = {"mode": "quick" if args.quick else "full", "total_s": total,
               "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": machine,
               "results": [r.to_dict() for r in rows]}
        Path(args.json).write_text(json.dumps(doc, indent=2, default=_json_default) + "\n")
        print(f"wrote {args.json}")
    return 0


def _json_default(obj):
    try:
        return float(obj)
    except (TypeError, ValueError):
        return str(obj)


if __name__ == "__main__":
    sys.exit(main())
