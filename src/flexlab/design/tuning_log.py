"""A CSV log of the weights tried during an LQR tuning session (``design lqr --log FILE``).

Each call appends one row: the time, the lab, the weights, the gain and, for a lab with the
simulation hook ``Lab.simulate_design(params, gain) -> dict``, the metrics of the lab's
tracking experiment simulated with that gain (lab 004 sec. 7.3 keeps such a log of
its tuning dialog).  The header is written once, when the file is created; a row is written
with a single ``write`` on a file opened for appending, so concurrent sessions never
interleave half rows.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Mapping, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from flexlab.errors import DataError

BASE_COLUMNS = ("time_utc", "lab", "q", "r", "K")


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def tuning_row(*, lab: str, q: Sequence[float], r: Sequence[float], gain: Sequence[float],
               metrics: Mapping[str, Any] | None = None) -> dict[str, str]:
    """One log row: weights and gains joined with ``;``, then the metrics."""
    row = {"time_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), "lab": lab,
           "q": ";".join(f"{v:g}" for v in q), "r": ";".join(f"{v:g}" for v in r),
           "K": ";".join(f"{v:.6g}" for v in gain)}
    for key, value in (metrics or {}).items():
        row[str(key)] = _cell(value)
    return row


def append_tuning_log(path: str | os.PathLike, row: Mapping[str, str]) -> Path:
    """Append ``row`` to the CSV at ``path`` (created with its header if missing).

    Raises
    ------
    DataError
        If the existing file's header differs from the row's columns (another lab's log,
        or not a tuning log), or the file cannot be written.
    OutputError
        If the log's folder does not exist or is read-only (it is never created).
    """
    path = Path(path)
    columns = list(row)
    header = ",".join(columns) + "\n"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([row[c] for c in columns])
    line = buf.getvalue()
    from flexlab.preflight import check_new_file

    check_new_file(path, option="--log")  # the folder must exist: a typo grows no tree
    try:
        try:  # a new log: header and first row in one write
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o666)
            text = header + line
        except FileExistsError:
            with open(path, encoding="utf-8") as f:
                existing = f.readline()
            if existing.strip() != header.strip():
                raise DataError(
                    f"tuning log {path} has the columns {existing.strip()!r}, not "
                    f"{header.strip()!r}; give another --log file for this lab") from None
            fd = os.open(path, os.O_WRONLY | os.O_APPEND)
            text = line
        try:
            os.write(fd, text.encode("utf-8"))
        finally:
            os.close(fd)
    except OSError as exc:
        raise DataError(f"cannot write the tuning log {path}: {exc.strerror}") from None
    return path


def log_design(path: str | os.PathLike, *, lab_id: str, params, q, r, gain,
               simulate: Callable[..., Mapping[str, Any]] | None = None) -> dict[str, str]:
    """Append a row for one tried design; returns the row.

    ``simulate(params, gain) -> metrics`` (a lab's ``simulate_design``, when it has one)
    fills the metric columns.
    """
    from flexlab.preflight import check_new_file

    check_new_file(path, option="--log")  # before the simulation
    metrics = simulate(params, gain) if simulate is not None else {}
    row = tuning_row(lab=lab_id, q=q, r=r, gain=gain, metrics=metrics)
    append_tuning_log(path, row)
    return row
