"""The stages' data in an output folder: written as each stage ends, streamed while it
runs, kept when it is cut short (the part of :class:`flexlab.report.outputs.OutputFolder`
that writes ``data/``).

A stage's record goes to ``data/<stage>.csv`` and QUARC-style ``.mat`` the moment the
stage ends; while a stage of a real rig runs its samples stream to
``data/<stage>.stream.csv``; a stage cut short is written as ``data/<stage>.partial.csv``
and ``.mat``.  Every file is listed in the folder's marker.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexlab.errors import OutputError
from flexlab.fileio import atomic_write
from flexlab.report.output_manifest import Manifest

__all__ = ["PLAIN_NAME", "StageData", "check_stage_name"]

#: A stage's (or a result file's) name: letters, digits and ``_ . -``, no path.
PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def check_stage_name(name: str) -> None:
    """Refuse a stage name that is not a plain file name (``ValueError``)."""
    if not PLAIN_NAME.fullmatch(name):
        raise ValueError(f"stage name {name!r} is not a plain file name")


class StageData:
    """Writing the stages' data into an output folder.

    The folder class that uses it has ``path`` (the folder), ``_manifest`` (its
    :class:`~flexlab.report.output_manifest.Manifest`), ``_metas`` (the provenance of
    each stage written, by name) and the steps every write goes through: ``_begin()``
    (before the first write), ``_mkdir(folder)``, ``_write(rel, do)`` (a write recorded
    in the marker, its failure too) and ``_write_marker()``.
    """

    path: Path
    _manifest: Manifest
    _metas: dict[str, Any]
    _begin: Callable[[], None]
    _mkdir: Callable[[Path], None]
    _write: Callable[[str, Callable[[], Any]], None]
    _write_marker: Callable[..., None]

    def stage_written(self, name: str, run) -> tuple[Path, ...]:
        """Write one stage's data (``data/<name>.csv`` and ``.mat``) right away.

        Parameters
        ----------
        name : str
            Stage name (letters, digits, ``_ . -``), e.g. ``"free_oscillation"``.
        run : Run
            The stage's record.

        Returns
        -------
        tuple of Path
            The files written.

        Raises
        ------
        OutputError
            A file could not be written (e.g. a full disk); the files written before
            are kept.
        ValueError
            A malformed or repeated stage name.
        """
        check_stage_name(name)
        if name in self._manifest.stages:
            raise ValueError(f"stage {name!r} was written already")
        written = self._write_run(name, run)
        self._manifest.stages.append(name)
        self._metas[name] = run.meta
        self._drop_stream(name)
        self._write_marker()
        return written

    def stream_file(self, name: str) -> Path:
        """Where a stage's samples stream while it runs: ``data/<name>.stream.csv``.

        The file and its status (``.stream.json``) are listed in the marker, so a killed
        run's stream is kept with its result; :meth:`stage_written` and
        :meth:`partial_written` remove them once the stage's own files are written.
        """
        check_stage_name(name)
        self._begin()
        self._mkdir(self.path / "data")
        for rel in (f"data/{name}.stream.csv", f"data/{name}.stream.json"):
            if rel not in self._manifest.files:
                self._manifest.files.append(rel)
        self._write_marker()
        return self.path / "data" / f"{name}.stream.csv"

    def partial_written(self, name: str, run) -> tuple[Path, ...]:
        """Write the samples of a stage cut short (``data/<name>.partial.csv`` and ``.mat``).

        The stage is recorded as the one cut (``stage_cut`` in the marker and in the
        ``results.json`` of the interrupted or failed run): its name, why it stopped and
        how many samples it kept.
        """
        check_stage_name(name)
        written = self._write_run(f"{name}.partial", run)
        t = run.time
        self._manifest.cut = {
            "stage": name, "reason": run.meta.get("stop_reason"), "samples": int(t.size),
            "recorded_s": float(t[-1] + float(run.meta.get("sample_time_s") or 0.0))
            if t.size else 0.0,
            "files": [p.relative_to(self.path).as_posix() for p in written]}
        self._metas[f"{name}.partial"] = run.meta
        self._drop_stream(name)
        self._write_marker()
        return written

    @property
    def stage_cut(self) -> dict[str, Any] | None:
        """The stage cut short (see :meth:`partial_written`), or ``None``."""
        return None if self._manifest.cut is None else dict(self._manifest.cut)

    @property
    def stages(self) -> tuple[str, ...]:
        """The stages written so far."""
        return tuple(self._manifest.stages)

    def _write_run(self, name: str, run) -> tuple[Path, ...]:
        self._begin()
        data = self.path / "data"
        self._mkdir(data)
        written = []
        for suffix, writer in ((".csv", run.to_csv), (".mat", run.to_mat)):
            target = data / f"{name}{suffix}"
            self._write(f"data/{name}{suffix}", lambda p=target, w=writer: w(p))
            written.append(target)
        return tuple(written)

    def _drop_stream(self, name: str) -> None:
        """Remove a stage's stream files (its own files hold the samples now)."""
        for rel in (f"data/{name}.stream.csv", f"data/{name}.stream.json"):
            if rel in self._manifest.files:
                try:
                    (self.path / rel).unlink(missing_ok=True)
                except OSError:
                    continue  # left on disk, and listed
                self._manifest.files.remove(rel)

    def _write_stage_provenance(self) -> None:
        """``data/runs.json`` of the stages written, after a run that did not finish."""
        if not self._metas or "data/runs.json" in self._manifest.files:
            return
        from flexlab.runs import json_default

        text = json.dumps(self._metas, indent=1, default=json_default) + "\n"
        try:
            atomic_write(self.path / "data" / "runs.json", lambda f: f.write(text))
        except OutputError:
            return
        self._manifest.files.append("data/runs.json")
