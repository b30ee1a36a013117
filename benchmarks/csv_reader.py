"""Time and memory of reading a large recorded CSV: flexlab's streaming reader against the
whole-text reader of flexlab 0.1.0, measured in the same run.

Usage::

    python benchmarks/csv_reader.py [--rows 2000000] [--columns 2]

Each reader runs in a fresh Python process (so that one's memory does not hide the
other's); the peak resident memory is taken after the imports (baseline) and after
the read, and the increase is compared with the file size.  The goal: under 3x the
file size.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

_CHILD = r"""
import csv, json, resource, sys, time
import numpy as np
from flexlab import datafiles

def old_reader(p):
    # the 0.1.0 path: the whole text, a list of lines, csv rows, float() per cell
    text = p.read_text(encoding="utf-8-sig")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    head = lines[0].lstrip("#").strip()
    rows = list(csv.reader([head, *lines[1:]], delimiter=","))
    body = rows[1:]
    data = np.empty((len(body), len(rows[0])))
    for r, row in enumerate(body):
        for c, cell in enumerate(row):
            data[r, c] = float(cell)
    return data[:, 0], data[:, 1]

def peak_kB():
    # VmHWM: this process's own peak (ru_maxrss can carry the parent's across fork/exec)
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss

from pathlib import Path
path, which = Path(sys.argv[1]), sys.argv[2]
base = peak_kB()
t0 = time.perf_counter()
if which == "flexlab":
    t, x, _ = datafiles.read_signal(path)
else:
    t, x = old_reader(path)
elapsed = time.perf_counter() - t0
peak = peak_kB()
print(json.dumps({"rows": int(t.size), "seconds": elapsed, "baseline_kB": base,
                  "peak_kB": peak}))
"""


def _write(path: Path, rows: int, columns: int) -> None:
    import numpy as np

    from flexlab.runs import Run

    t = np.arange(rows) * 1e-3
    rng = np.random.default_rng(0)
    names = ["alpha", "theta", "voltage", "theta_dot", "alpha_dot", "setpoint"][:columns - 1]
    Run(t, {n: 0.05 * np.cos(17.8 * t + i) + rng.normal(0, 2e-4, rows)
            for i, n in enumerate(names)}).to_csv(path)


def main(argv: list[str] | None = None) -> int:
    """Write the file, run both readers, print a table (and JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=2_000_000)
    ap.add_argument("--columns", type=int, default=2, help="time and 1 to 6 signals")
    ap.add_argument("--skip-old", action="store_true", help="only flexlab's reader")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "record.csv"
        _write(path, args.rows, args.columns)
        size = path.stat().st_size
        out = {"file_bytes": size, "rows": args.rows, "columns": args.columns}
        for which in ("flexlab",) if args.skip_old else ("flexlab", "flexlab-0.1.0"):
            proc = subprocess.run([sys.executable, "-c", _CHILD, str(path), which],
                                  capture_output=True, text=True, check=True)
            m = json.loads(proc.stdout)
            m["increase_bytes"] = (m["peak_kB"] - m["baseline_kB"]) * 1024
            m["increase_over_file"] = m["increase_bytes"] / size
            out[which] = m
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.rows} rows x {args.columns} columns, file {size / 1e6:.1f} MB")
    print(f"{'reader':16s} {'seconds':>8s} {'memory (MB)':>12s} {'x file':>7s}")
    for which in ("flexlab", "flexlab-0.1.0"):
        if which in out:
            m = out[which]
            print(f"{which:16s} {m['seconds']:8.2f} {m['increase_bytes'] / 1e6:12.0f} "
                  f"{m['increase_over_file']:7.2f}")
    if "flexlab-0.1.0" in out:
        ratio = out["flexlab"]["seconds"] / out["flexlab-0.1.0"]["seconds"]
        print(f"time ratio flexlab/0.1.0: {ratio:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
