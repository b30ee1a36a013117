"""Samples on disk while a stage runs, so a crash, a kill or a power cut keeps them.

:class:`StreamSink` is what :func:`flexlab.rigs.loop.run_experiment` accepts as
``sink=``: the loop calls :meth:`StreamSink.begin` once, :meth:`StreamSink.append`
every sample and :meth:`StreamSink.end` on every way out.  Samples are handed over in
blocks to a writer thread, which appends them to a CSV file (the columns of
:meth:`flexlab.runs.Run.to_csv`, unit suffixes included) and flushes and ``fsync``\\ s
it at most ``sync_interval_s`` after it was handed over (the loop hands a block over
at least that often), so the control loop never waits for the disk and at most about
twice that interval of a stage is lost if the process dies.  A JSON file beside it
says what the stage was and how it ended (``"recording"`` until then).

A lab writes each stage's CSV/MAT as usual at its end and may then call
:meth:`StreamSink.discard`; after a crash the stream files are what is left, and
:func:`read_stream` turns them back into a :class:`~flexlab.runs.Run`.
"""

from __future__ import annotations

import io
import json
import math
import os
import queue
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.errors import DataError
from flexlab.runs import SIGNAL_UNITS, Run, column_name

__all__ = ["StreamSink", "read_stream"]

_UNIT_OF_SUFFIX = {column_name(name): name for name in SIGNAL_UNITS}


class StreamSink:
    """Append a stage's samples to ``path`` (CSV) from a writer thread.

    Parameters
    ----------
    path : path-like
        The CSV file (created; its folder must exist).  The status file is the same
        path with the suffix ``.json``.
    block_samples : int
        Samples per block handed to the writer.
    sync_interval_s : float
        Longest time between two flushes to disk (and between two hand-overs).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> sink = StreamSink(folder / "stage.stream.csv")
    >>> sink.begin({"stage": "demo"})
    >>> for k in range(3):
    ...     sink.append(k * 1e-3, {"theta": 0.1 * k, "voltage": 1.0})
    >>> sink.end({"status": "complete"})
    >>> read_stream(folder / "stage.stream.csv")["theta"].tolist()
    [0.0, 0.1, 0.2]
    """

    def __init__(self, path: str | os.PathLike, *, block_samples: int = 250,
                 sync_interval_s: float = 0.5) -> None:
        if not (isinstance(block_samples, int) and block_samples >= 1):
            raise ValueError(f"block_samples must be a positive integer; got {block_samples!r}")
        if not (math.isfinite(sync_interval_s) and sync_interval_s > 0):
            raise ValueError(f"sync_interval_s must be positive; got {sync_interval_s!r}")
        self.path = Path(path)
        self.status_path = self.path.with_suffix(".json")
        self.block_samples = block_samples
        self.sync_interval_s = float(sync_interval_s)
        self.samples = 0
        self._columns: list[str] | None = None
        self._rows: list[list[float]] = []
        self._info: dict[str, Any] = {}
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._last_handover = 0.0

    # --- the loop's side ---------------------------------------------------------------
    def begin(self, info: Mapping[str, Any]) -> None:
        """Create the files and start the writer (``info``: what the stage is)."""
        self._info = {**dict(info), "status": "recording", "samples": 0,
                      "csv": self.path.name}
        self._write_status()
        handle = open(self.path, "w", newline="")  # noqa: SIM115 - owned by the writer thread
        self._thread = threading.Thread(target=self._writer, args=(handle,), daemon=True,
                                        name=f"stream {self.path.name}")
        self._thread.start()
        self._last_handover = time.monotonic()

    def append(self, time_s: float, values: Mapping[str, float]) -> None:
        """One sample (cheap: the disk is the writer thread's business)."""
        if self._columns is None:
            self._columns = list(values)
            header = ",".join(column_name(n) for n in ["time", *self._columns])
            self._queue.put(("header", header))
        elif any(name not in self._columns for name in values):
            self._handover()
            self._columns += [name for name in values if name not in self._columns]
            header = ",".join(column_name(n) for n in ["time", *self._columns])
            self._queue.put(("header", header))  # a signal that appears late: a new header
        self._rows.append([time_s, *(values.get(name, math.nan) for name in self._columns)])
        self.samples += 1
        if (len(self._rows) >= self.block_samples
                or time.monotonic() - self._last_handover >= self.sync_interval_s):
            self._handover()

    def end(self, info: Mapping[str, Any]) -> None:
        """Write what is left, wait for the disk, and record how the stage ended."""
        self._handover()
        if self._thread is not None:
            self._queue.put(("close", None))
            self._thread.join()
            self._thread = None
        self._info.update(dict(info), samples=self.samples)
        self._write_status()
        if self._error is not None:
            raise OSError(f"could not stream the samples to {self.path}: {self._error}")

    def discard(self) -> None:
        """Remove the stream files (once the stage's own files are written)."""
        for p in (self.path, self.status_path):
            p.unlink(missing_ok=True)

    # --- internals -------------------------------------------------------------------
    def _handover(self) -> None:
        if self._rows:
            self._queue.put(("rows", self._rows))
            self._rows = []
        self._last_handover = time.monotonic()

    def _writer(self, handle: io.TextIOBase) -> None:
        last_sync = time.monotonic()
        dirty = False

        def sync() -> None:
            nonlocal last_sync, dirty
            handle.flush()
            os.fsync(handle.fileno())
            last_sync, dirty = time.monotonic(), False

        try:
            with handle:
                while True:
                    wait = (max(0.0, self.sync_interval_s - (time.monotonic() - last_sync))
                            if dirty else None)
                    try:
                        kind, payload = self._queue.get(timeout=wait)
                    except queue.Empty:  # nothing new for a while: what is written goes out
                        sync()
                        continue
                    if kind == "close":
                        sync()
                        return
                    if kind == "header":
                        handle.write(payload + "\n")
                    else:
                        buf = io.StringIO()
                        np.savetxt(buf, np.asarray(payload, dtype=float), delimiter=",",
                                   fmt="%.10g")
                        handle.write(buf.getvalue())  # whole lines in one write
                    dirty = True
                    if time.monotonic() - last_sync >= self.sync_interval_s or kind == "header":
                        sync()
        except BaseException as exc:  # reported by end(); the loop must not stop for it
            self._error = exc
            while True:  # drain, so the loop's puts never pile up
                try:
                    if self._queue.get_nowait()[0] == "close":
                        return
                except queue.Empty:
                    time.sleep(0.01)

    def _write_status(self) -> None:
        tmp = self.status_path.with_name(f".{self.status_path.name}.part")
        tmp.write_text(json.dumps(self._info, indent=1, default=str))
        os.replace(tmp, self.status_path)


def read_stream(path: str | os.PathLike) -> Run:
    """The samples of a stream file as a :class:`~flexlab.runs.Run` (a cut last line is dropped).

    Raises
    ------
    DataError
        If the file holds no header or no complete sample.
    """
    path = Path(path)
    lines = path.read_text().splitlines()
    status_path = path.with_suffix(".json")
    meta = json.loads(status_path.read_text()) if status_path.exists() else {}
    blocks: list[tuple[list[str], list[list[float]]]] = []
    for line in lines:
        if not line:
            continue
        if line[0].isalpha():
            blocks.append((line.split(","), []))
            continue
        if not blocks:
            raise DataError(f"{path}: samples before the header")
        fields = line.split(",")
        if len(fields) != len(blocks[-1][0]):
            continue  # the line the process was writing when it died
        try:
            blocks[-1][1].append([float(v) for v in fields])
        except ValueError:
            continue
    if not blocks or not any(rows for _, rows in blocks):
        raise DataError(f"{path}: no complete sample in the stream")
    names = _names(blocks[-1][0])
    data = np.vstack([_widen(rows, _names(header), names) for header, rows in blocks if rows])
    signals = {name: data[:, i] for i, name in enumerate(names) if name != "time"}
    return Run(data[:, 0], signals, meta)


def _names(header: Sequence[str]) -> list[str]:
    return [_UNIT_OF_SUFFIX.get(col, col) for col in header]


def _widen(rows: list[list[float]], names: list[str], into: list[str]) -> np.ndarray:
    out = np.full((len(rows), len(into)), np.nan)
    block = np.asarray(rows, dtype=float)
    for i, name in enumerate(names):
        out[:, into.index(name)] = block[:, i]
    return out
