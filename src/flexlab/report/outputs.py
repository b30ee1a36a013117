"""Output folders that never destroy: stage-by-stage writing, kept earlier results, a lock.

A lab run writes into a folder of its own, through an :class:`OutputFolder`:

* **Only flexlab's folders are written.**  The target must be new, empty, or hold an
  earlier flexlab result, recognised by the marker file ``.flexlab-output`` that
  flexlab writes (a ``results.json`` alone proves nothing).  The marker lists every
  file the run wrote; files beside them that it does not list (the user's) are never
  moved, replaced or deleted.
* **Nothing earlier is lost.**  Before the first new file is written, the earlier
  result's files (only those its marker lists) move into
  ``earlier-runs/<its start time, UTC>/`` inside the folder.
* **Refused before any experiment** (:meth:`OutputFolder.check`): a path that is a
  file, the current folder or one that contains it, the home folder, a mount point, a
  folder of another user, a read-only folder (by its mode or the file system), a
  folder with other files and no marker, a folder another run is writing into, and a
  disk with less free space than a run needs.  Each refusal is one line that says what
  to do.
* **Written as it is measured.**  While a stage of a real rig runs its samples stream
  to ``data/<stage>.stream.csv`` (:meth:`OutputFolder.stream_file`);
  :meth:`OutputFolder.stage_written` writes a stage's data (CSV and QUARC-style MAT) the
  moment the stage ends (and removes its stream file); a stage cut short is written as
  ``data/<stage>.partial.csv`` and ``.mat`` (:meth:`OutputFolder.partial_written`); then
  :meth:`~OutputFolder.write_results` writes ``results.json`` and
  :meth:`~OutputFolder.write_report` the report and its figures.  A report that fails
  leaves the data and a ``results.json`` whose ``output_failures`` says what failed; a
  write that fails (a full disk) leaves every file written before it; an interrupted
  or failed run leaves a ``results.json`` that says so, which stages it holds and which
  stage was cut (``stage_cut``), and ``data/runs.json`` with the written stages'
  provenance.
* **One run at a time.**  A lock (``.flexlab-lock``, released by the system even when
  the process is killed) refuses a second run into the same folder; a run killed
  while writing leaves its marker in state ``"running"``, and the next run keeps that
  result in ``earlier-runs/<time>-interrupted/`` (with any partial ``*.part`` file)
  and says so.
* Files get the user's normal mode (``0666`` less the umask), like any other file.

How a lab run uses it::

    folder = OutputFolder(out, lab=lab_id)
    folder.check()                        # before any experiment: refusals, free space
    with folder:                          # the lock; released on every exit path
        ...                               # after each stage of the procedure:
        folder.stage_written(name, run)   #   its data, at once
        folder.write_results(results)     # results.json
        folder.write_report(build)        # build(figures_dir) -> HTML text
    # leaving the block commits (marker "complete"), or, on an exception, records the
    # failure in the marker and results.json and re-raises it

:meth:`OutputFolder.write_lab_result` does the last steps for a finished ``LabResult``
(results.json first, then the stages not written yet, then the report).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from flexlab.errors import OutputError
from flexlab.fileio import (
    TEMP_FILE_PATTERN,
    FolderLock,
    atomic_write,
    describe_os_error,
    hold_space,
)
from flexlab.report.folder_checks import (
    check_target,
    earlier_destination,
    free_bytes,
    keep_earlier_result,
    read_marker,
    stale_temporary_folders,
)
from flexlab.report.output_manifest import DEFAULT_REQUIRED_BYTES, Manifest, OutputPlan
from flexlab.report.stage_data import PLAIN_NAME, StageData
from flexlab.rigs.interrupts import interruption

__all__ = ["DEFAULT_REQUIRED_BYTES", "EARLIER", "LOCK", "MARKER", "RESERVE", "OutputFolder",
           "OutputPlan", "check_output_folder", "write_lab_outputs"]

MARKER = ".flexlab-output"
LOCK = ".flexlab-lock"
RESERVE = ".flexlab-reserve"
EARLIER = "earlier-runs"
#: Space held from the start of a run and given back when a write fails, so that the
#: record of the failure (marker, results.json) still fits on a disk that filled up.
RESERVE_BYTES = 1_000_000


class OutputFolder(StageData):
    """The output folder of one lab run (see the module documentation).

    The folder holds ``results.json``, ``report.html`` (and ``report.pdf`` with
    ``options.pdf``), ``figures/`` (PNG and SVG of each figure), and ``data/``: each
    run as CSV and QUARC-style MAT, and ``data/runs.json`` with each run's provenance
    (what :func:`flexlab.report.rebuild.rebuild_report` needs besides the data).

    Parameters
    ----------
    path : path-like
        The folder (``--out``).
    lab : str, optional
        Lab id, recorded in the marker.
    required_bytes : int
        Free space the run needs (the pre-flight check refuses less).
    notify : callable, optional
        Called with a line for the user when an earlier result is kept or leftovers
        of an interrupted run are found (default: printed to stderr as
        ``flexlab: note: ...``).

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> from flexlab.runs import Run
    >>> folder = OutputFolder(Path(tempfile.mkdtemp()) / "out", lab="demo", notify=print)
    >>> folder.check().state
    'new'
    >>> with folder:
    ...     _ = folder.stage_written("step", Run(np.arange(20) * 1e-3, {"theta": np.zeros(20)}))
    ...     _ = folder.write_results({"lab": "demo", "passed": True})
    >>> sorted(p.name for p in (folder.path / "data").iterdir())
    ['step.csv', 'step.mat']
    >>> read_marker(folder.path / MARKER)["state"]
    'complete'
    """

    def __init__(self, path: str | os.PathLike, *, lab: str | None = None,
                 required_bytes: int = DEFAULT_REQUIRED_BYTES,
                 notify: Callable[[str], None] | None = None) -> None:
        if str(path).strip() == "":
            raise OutputError("--out is empty; give the output folder, e.g. --out flexlab-out")
        self.given = Path(path)
        self.path = Path(os.path.abspath(path))
        self.lab = lab
        self.required_bytes = int(required_bytes)
        self.notify = notify or _note_to_stderr
        self._lock: FolderLock | None = None
        self._created = False
        self._began = False
        self._done = False
        self._results: dict[str, Any] | None = None
        self._metas: dict[str, Any] = {}  # provenance of each stage written
        self._manifest = Manifest(lab=lab, started_utc=_now())
        self.plan: OutputPlan | None = None

    # --- checks -------------------------------------------------------------------
    def check(self) -> OutputPlan:
        """Refuse a target that may not be written, before any experiment runs.

        Returns
        -------
        OutputPlan
            What the run will do (nothing is changed on disk).

        Raises
        ------
        OutputError
            With one line that says why and what to do; nothing was written.
        """
        state, marker = check_target(
            self.path, given=self.given, marker_name=MARKER, lock_name=LOCK,
            earlier_name=EARLIER, reserve_name=RESERVE,
            locked_by_us=self._lock is not None and self._lock.held)
        free = free_bytes(self.path)
        if free < self.required_bytes:
            raise OutputError(
                f"only {free / 1e6:.1f} MB free on the disk of {self.given}; a lab run writes "
                f"up to about {self.required_bytes / 1e6:.0f} MB (data, figures, report): free "
                "some space or choose another --out (nothing was written)")
        keep = None
        if marker is not None:
            keep = earlier_destination(self.path / EARLIER, marker,
                                       interrupted=state == "interrupted result")
        self.plan = OutputPlan(self.path, state, None if marker is None else marker.get("lab"),
                               keep, tuple(stale_temporary_folders(self.path)), free,
                               self.required_bytes)
        return self.plan

    # --- opening and closing ------------------------------------------------------
    def open(self) -> OutputFolder:
        """Check again, create the folder if new and take the lock (nothing else changes).

        Raises
        ------
        OutputError
            The target is refused, or another run holds the lock.
        """
        if self._lock is not None and self._lock.held:
            return self
        self.check()
        try:
            self.path.mkdir(parents=True)
            self._created = True
        except FileExistsError:
            pass
        except OSError as exc:
            raise OutputError(f"cannot create the output folder {self.given}: "
                              f"{describe_os_error(exc)}", errno=exc.errno) from None
        self._lock = FolderLock(self.path, LOCK)
        try:
            self._lock.acquire()
        except BlockingIOError as exc:
            who = getattr(exc, "holder", {}) or {}
            pid, host = who.get("pid") or "?", who.get("host") or "?"
            raise OutputError(
                f"another flexlab run (pid {pid} on {host}, started "
                f"{who.get('started_utc') or '?'}) is writing into {self.given}; wait for it "
                "to finish or choose another --out") from None
        except OSError as exc:
            self._release(remove_created=True)
            raise OutputError(f"cannot lock the output folder {self.given}: "
                              f"{describe_os_error(exc)}", errno=exc.errno) from None
        try:
            self.check()  # under the lock: the folder may have changed since
            self._hold_reserve()
        except BaseException:
            self._release(remove_created=True)
            raise
        for note in self.plan.notes:
            self.notify(note)
        return self

    def __enter__(self) -> OutputFolder:
        return self.open()

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc is None:
            self.commit()
        else:
            self.abort(exc)
        return False

    def commit(self) -> dict[str, Path]:
        """Mark the result complete (or failed, if a write failed) and release the lock."""
        if self._done:
            return self.paths
        if self._began:
            self._manifest.state = "failed" if self._manifest.failures else "complete"
            self._manifest.finished_utc = _now()
            self._write_marker(best_effort=True)
        self._release(remove_created=not self._began)
        return self.paths

    def abort(self, reason: BaseException | str) -> None:
        """Record why the run stopped (marker and results.json) and release the lock.

        Nothing written before is removed.  When nothing had been written, the folder is
        left as it was (a folder this run created is removed again).
        """
        if self._done:
            return
        interrupted = isinstance(reason, KeyboardInterrupt)
        text = (interruption(reason) if interrupted else
                reason if isinstance(reason, str) else f"{type(reason).__name__}: {reason}")
        cut_run = getattr(reason, "run", None)
        held = self._lock is not None and self._lock.held
        if cut_run is not None and self._manifest.cut is None and held:
            try:  # a stage cut short that no bench wrote: keep its samples now
                self.partial_written(str(cut_run.meta.get("stage") or "cut_stage"), cut_run)
            except (OutputError, ValueError, RuntimeError):
                pass
        if self._began:
            if not getattr(reason, "recorded", False):
                self._manifest.failures.append({"what": "run", "error": text})
            self._manifest.state = "interrupted" if interrupted else "failed"
            self._manifest.finished_utc = _now()
            self._write_failed_results(text, interrupted)
            self._write_stage_provenance()
            self._write_marker(best_effort=True)
        self._release(remove_created=not self._began)

    # --- writing (the stages' data: :class:`~flexlab.report.stage_data.StageData`) -----
    def write_results(self, results: Mapping[str, Any]) -> Path:
        """Write ``results.json`` (JSON-safe: infinities as ``"inf"``)."""
        from flexlab.jsonio import json_ready

        self._begin()
        self._results = json_ready(dict(results))
        if self._manifest.failures:  # a failure recorded before stays on record
            self._results["output_failures"] = list(self._manifest.failures)
        self._dump_results()
        self._write_marker()
        return self.path / "results.json"

    def write_report(self, build: Callable[[Path], str]) -> Path:
        """Build the report with ``build(figures_dir) -> html`` and write ``report.html``.

        Raises
        ------
        OutputError
            The report could not be built or written; the data, the figures made so
            far and ``results.json`` (whose ``output_failures`` names the error) stay.
        """
        self._begin()
        figures = self.path / "figures"
        self._mkdir(figures)
        before = {p.name for p in figures.iterdir()}
        try:
            html = build(figures)
        except Exception as exc:  # a bug in a report builder must not lose the data
            self._register_new(figures, before)
            error = f"{type(exc).__name__}: {exc}"
            self._record_failure("report", error)
            failure = OutputError(
                f"the report could not be built ({error}); the data and results.json are in "
                f"{self.given} (results.json names what failed)")
            failure.recorded = True
            raise failure from exc
        self._register_new(figures, before)
        self._write("report.html", lambda: atomic_write(self.path / "report.html",
                                                        lambda f: f.write(html)))
        self._write_marker()
        return self.path / "report.html"

    def write_file(self, name: str, text: str) -> Path:
        """Write one file of the result at the folder's top (``robustness.json``), whole
        or not at all, and list it in the marker.

        Raises
        ------
        OutputError
            The file could not be written; the files written before are kept.
        ValueError
            ``name`` is not a plain file name, or one the folder keeps for itself.

        Examples
        --------
        >>> import tempfile
        >>> folder = OutputFolder(Path(tempfile.mkdtemp()) / "study", lab="demo")
        >>> with folder:
        ...     path = folder.write_file("study.json", "{}\\n")
        >>> path.read_text(), read_marker(folder.path / MARKER)["files"]
        ('{}\\n', ['study.json'])
        """
        if not PLAIN_NAME.fullmatch(name) or name in (MARKER, LOCK, RESERVE, EARLIER):
            raise ValueError(f"{name!r} is not a plain file name of a result")
        self._begin()
        target = self.path / name
        self._write(name, lambda: atomic_write(target, lambda f: f.write(text)))
        self._write_marker()
        return target

    def write_lab_result(self, result, *, options=None) -> dict[str, Path]:
        """Write a finished ``LabResult``: results.json, the stages not written yet, the
        runs' provenance (``data/runs.json``), the report (and ``report.pdf``).

        ``results.json`` (small) goes first, so that a disk filling up while the data are
        written still leaves the results, with ``output_failures`` naming what is missing.
        ``options`` (:class:`~flexlab.report.meta.ReportOptions`) bring the title block,
        ``hide_truth`` and ``pdf``.
        """
        from flexlab.report.lab_report import build_report

        self.write_results(result.results)
        for name, run in result.runs.items():
            if name not in self._manifest.stages:
                self.stage_written(name, run)
        self.write_provenance(result.runs)
        self.write_report(lambda figures: build_report(result, figures_dir=figures,
                                                       options=options).to_html())
        if options is not None and options.pdf:
            self.write_pdf()
        return self.paths

    def write_provenance(self, runs) -> Path:
        """``data/runs.json``: every run's provenance (what a report rebuild needs)."""
        from flexlab.runs import json_default

        self._begin()
        data = self.path / "data"
        self._mkdir(data)
        text = json.dumps({n: r.meta for n, r in runs.items()}, indent=1,
                          default=json_default) + "\n"
        target = data / "runs.json"
        self._write("data/runs.json", lambda: atomic_write(target, lambda f: f.write(text)))
        self._write_marker()
        return target

    def write_pdf(self) -> Path:
        """``report.pdf`` from the ``report.html`` written (print CSS, WeasyPrint)."""
        from flexlab.report.pdf import write_pdf

        page = (self.path / "report.html").read_text(encoding="utf-8")
        target = self.path / "report.pdf"
        self._write("report.pdf", lambda: write_pdf(page, target))
        self._write_marker()
        return target

    @property
    def paths(self) -> dict[str, Path]:
        """Where ``results``, ``report``, ``figures`` and ``data`` are (and ``pdf``)."""
        paths = {"results": self.path / "results.json", "report": self.path / "report.html",
                 "figures": self.path / "figures", "data": self.path / "data"}
        if (self.path / "report.pdf").is_file():
            paths["pdf"] = self.path / "report.pdf"
        return paths

    # --- internals ----------------------------------------------------------------
    def _begin(self) -> None:
        """Before the first write: keep the earlier result, then write the new marker."""
        if self._began:
            return
        if self._lock is None or not self._lock.held:
            raise RuntimeError("open the OutputFolder (with folder: ...) before writing")
        marker = read_marker(self.path / MARKER)
        if marker is not None:
            keep = earlier_destination(self.path / EARLIER, marker,
                                       interrupted=marker.get("state") == "running")
            try:
                moved = keep_earlier_result(self.path, marker, keep, marker_name=MARKER,
                                            earlier_name=EARLIER)
            except OSError as exc:
                raise OutputError(f"cannot keep the earlier result of {self.given} in {keep}: "
                                  f"{describe_os_error(exc)}; nothing new was written",
                                  errno=exc.errno) from None
            self._manifest.earlier_runs = [*marker.get("earlier_runs", []),
                                           keep.relative_to(self.path).as_posix()]
            partial = sum(1 for m in moved if TEMP_FILE_PATTERN.match(Path(m).name))
            what = ("the result of an interrupted earlier run" if marker.get("state") == "running"
                    else "the earlier result")
            extra = f", with {partial} partial file(s) of a write it did not finish" \
                if partial else ""
            self.notify(f"kept {what} ({len(moved)} files{extra}) in {keep}")
        self._began = True
        self._write_marker()

    def _hold_reserve(self) -> None:
        try:
            hold_space(self.path / RESERVE, RESERVE_BYTES)
        except OSError as exc:
            raise OutputError(f"cannot write into the output folder {self.given}: "
                              f"{describe_os_error(exc)} (nothing was written)",
                              errno=exc.errno) from None

    def _give_back_reserve(self) -> None:
        try:
            (self.path / RESERVE).unlink(missing_ok=True)
        except OSError:
            pass

    def _mkdir(self, folder: Path) -> None:
        try:
            folder.mkdir(exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create {folder}: {describe_os_error(exc)}",
                              errno=exc.errno) from None

    def _write(self, rel: str, do: Callable[[], Any]) -> None:
        try:
            do()
        except OutputError as exc:
            self._give_back_reserve()  # room for the record of the failure
            self._record_failure(rel, str(exc))
            kept = len(self._manifest.files)
            failure = OutputError(f"could not write {rel} into {self.given}: "
                                  f"{_reason(exc)}; the {kept} files written before are kept "
                                  "(results.json names what failed)", errno=exc.errno)
            failure.recorded = True
            raise failure from None
        if rel not in self._manifest.files:
            self._manifest.files.append(rel)

    def _register_new(self, folder: Path, before: set[str]) -> None:
        for p in sorted(folder.iterdir()):
            rel = f"{folder.name}/{p.name}"
            if p.is_file() and p.name not in before and rel not in self._manifest.files:
                self._manifest.files.append(rel)

    def _record_failure(self, what: str, error: str) -> None:
        self._manifest.failures.append({"what": what, "error": error})
        if self._results is not None:
            self._results["output_failures"] = list(self._manifest.failures)
            self._dump_results(best_effort=True)
        self._write_marker(best_effort=True)

    def _dump_results(self, *, best_effort: bool = False) -> None:
        text = json.dumps(self._results, indent=2) + "\n"
        target = self.path / "results.json"
        if not best_effort:
            self._write("results.json", lambda: atomic_write(target, lambda f: f.write(text)))
            return
        try:
            atomic_write(target, lambda f: f.write(text))
        except OutputError:
            return
        if "results.json" not in self._manifest.files:
            self._manifest.files.append("results.json")

    def _write_failed_results(self, text: str, interrupted: bool) -> None:
        if self._results is None:
            self._results = {"lab": self.lab, "status": "interrupted" if interrupted else
                             "failed", "error": text, "stages_written": self.stages,
                             "stage_cut": self.stage_cut,
                             "note": "the run did not finish: no specification was judged; "
                                     "the data of the stages that ended are in data/"
                                     + ("" if self._manifest.cut is None else
                                        ", the samples of the stage cut short in "
                                        f"data/{self._manifest.cut['stage']}.partial.csv")}
        self._results["output_failures"] = list(self._manifest.failures)
        self._dump_results(best_effort=True)

    def _write_marker(self, *, best_effort: bool = False) -> None:
        text = json.dumps(self._manifest.to_dict(), indent=1) + "\n"
        try:
            atomic_write(self.path / MARKER, lambda f: f.write(text))
        except OutputError:
            if not best_effort:
                raise

    def _release(self, *, remove_created: bool) -> None:
        self._done = True
        if self._lock is not None and self._lock.held:
            self._give_back_reserve()
        if self._lock is not None:
            self._lock.release()
        if remove_created and self._created:
            try:
                self.path.rmdir()  # only if still empty
            except OSError:
                pass


def _reason(exc: OutputError) -> str:
    """The operating system's reason of a failed write (without the path, given apart)."""
    text = str(exc)
    return text.rsplit(": ", 1)[-1] if text.startswith("cannot write ") else text


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _note_to_stderr(text: str) -> None:
    import sys

    print(f"flexlab: note: {text}", file=sys.stderr)


# --- the functions of flexlab 0.1.0, on top of OutputFolder ------------------------------
def check_output_folder(out: str | os.PathLike) -> OutputPlan:
    """Refuse an output folder that may not be written (see :meth:`OutputFolder.check`)."""
    return OutputFolder(out).check()


def write_lab_outputs(result, out_dir: str | os.PathLike, *, options=None) -> dict[str, Path]:
    """Write a finished lab result into ``out_dir`` (check, lock, write, commit).

    Returns
    -------
    dict
        Paths of ``results``, ``report``, ``figures`` and ``data`` (and ``pdf``).
    """
    folder = OutputFolder(out_dir, lab=result.lab.id)
    folder.check()
    with folder:
        return folder.write_lab_result(result, options=options)
