"""Rebuild a report from a results folder, without running any experiment again.

What is read from the folder (as :meth:`~flexlab.report.outputs.OutputFolder.write_lab_result`
writes it):

* ``results.json`` — the lab id, the parameters used, the model, the design, every
  number the tables show;
* ``data/NAME.csv`` — every run (SI units, 10 significant digits);
* ``data/runs.json`` — each run's provenance (rig kind, controller, zeroing, offsets),
  which the figures use (a simulated run is drawn dashed, a gauge offset is removed).

The lab's ``Lab.rehydrate`` (:mod:`flexlab.labs.rehydrate`) makes the result again from
these, recomputing by analysis only what the figures draw besides the runs.  A figure
that comes out the same as in the old ``figures/`` (its SVG identical) keeps its PNG,
which is most of a figure's drawing time.  The new
``report.html`` (``report.pdf``) and figures replace the old ones under the folder's
lock (a run writing into the folder refuses the rebuild, and the other way round); the
marker's list of files is brought up to date; an old ``report.pdf`` is removed when no
new one is asked for, as it would no longer match.  results.json, ``data/`` and every
file the marker does not list are not touched.

This module reaches the lab contract only to ask the registry for the lab of the
folder (``lab=`` skips that).

Examples
--------
>>> rebuild_report("lab-out", options=ReportOptions(pdf=True))  # doctest: +SKIP
{'report': PosixPath('lab-out/report.html'), 'pdf': PosixPath('lab-out/report.pdf'), ...}
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexlab.errors import DataError, OutputError
from flexlab.report.meta import ReportOptions
from flexlab.runs import Run

__all__ = ["ResultsFolder", "load_results_folder", "rebuild_report"]

#: Figure files a report writes (used when a folder has no marker listing them).
_FIGURE_FILE = re.compile(r"fig\d+_[A-Za-z0-9_.-]+\.(png|svg)")


@dataclass(frozen=True, eq=False)
class ResultsFolder:
    """What a results folder holds: ``results`` (results.json) and the runs with their
    provenance."""

    path: Path
    results: dict[str, Any]
    runs: dict[str, Run]

    @property
    def lab(self) -> str:
        """The lab id the results are of."""
        return str(self.results.get("lab"))


def load_results_folder(path: str | os.PathLike) -> ResultsFolder:
    """Read ``results.json``, ``data/*.csv`` and ``data/runs.json`` of a results folder.

    Raises
    ------
    DataError
        The folder is missing, holds no results.json (or one of a run that did not
        finish), or a run listed in runs.json has no CSV.
    """
    from flexlab.datafiles import read_run

    p = Path(path)
    if p.exists() and not p.is_dir():
        raise DataError(f"{p} is a file, not a results folder (give the folder 'flexlab run "
                        "--out' wrote)")
    if not p.is_dir():
        raise DataError(f"results folder {p} does not exist")
    rj = p / "results.json"
    if not rj.is_file():
        raise DataError(f"{p} is not a flexlab results folder: it has no results.json")
    try:
        results = json.loads(rj.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read {rj}: {exc}") from None
    if not isinstance(results, dict) or "lab" not in results:
        raise DataError(f"{rj} names no lab; it was not written by 'flexlab run'")
    if results.get("status") in ("failed", "interrupted"):
        what = "failed" if results["status"] == "failed" else "was interrupted"
        raise DataError(f"{rj} is the record of a run that {what}; it has no results to "
                        "report")
    meta_file = p / "data" / "runs.json"
    try:
        metas = json.loads(meta_file.read_text(encoding="utf-8")) if meta_file.is_file() \
            else None
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read {meta_file}: {exc}") from None
    names = list(metas) if metas is not None else sorted(
        f.stem for f in (p / "data").glob("*.csv"))
    runs = {}
    for name in names:
        csv = p / "data" / f"{name}.csv"
        if not csv.is_file():
            raise DataError(f"{p}: data/runs.json lists run {name!r} but data/{name}.csv is "
                            "missing")
        run = read_run(csv)
        meta = dict(metas.get(name, {})) if metas is not None else {}
        runs[name] = Run(run.time, run.signals, meta)
    return ResultsFolder(path=p, results=results, runs=runs)


def _lab_of(folder: ResultsFolder):
    from flexlab.labs.registry import load_lab

    lab = load_lab(folder.lab)
    if lab.rehydrate is None:
        raise DataError(f"lab {lab.id} cannot rebuild a report from a results folder")
    return lab


def _replace(folder: Path, tmp: Path, listed: list[str], pdf: bool) -> list[str]:
    """Swap the new report in; returns the files of the marker's new list."""
    figures = folder / "figures"
    figures.mkdir(exist_ok=True)
    old = [f for f in listed if f.startswith("figures/")] if listed else [
        f"figures/{p.name}" for p in figures.iterdir() if _FIGURE_FILE.fullmatch(p.name)]
    for rel in old:
        (folder / rel).unlink(missing_ok=True)
    new = []
    for p in sorted((tmp / "figures").iterdir()):
        os.replace(p, figures / p.name)
        new.append(f"figures/{p.name}")
    os.replace(tmp / "report.html", folder / "report.html")
    if pdf:
        os.replace(tmp / "report.pdf", folder / "report.pdf")
    else:  # a PDF of the old report would no longer match report.html
        (folder / "report.pdf").unlink(missing_ok=True)
    keep = [f for f in listed if not f.startswith("figures/")
            and f not in ("report.html", "report.pdf")]
    return keep + ["report.html"] + (["report.pdf"] if pdf else []) + new


def rebuild_report(path: str | os.PathLike, *, options: ReportOptions | None = None,
                   lab=None, workers: int | None = None) -> dict[str, Path]:
    """Write a new ``report.html`` (and ``report.pdf``) and figures into ``path``.

    Parameters
    ----------
    path : path-like
        A folder written by ``flexlab run``.
    options : ReportOptions, optional
        Title block, ``hide_truth``, ``pdf``.
    lab : Lab, optional
        The folder's lab (default: the registry's lab of results.json's id).
    workers : int or None
        Figure worker processes (see :func:`flexlab.report.lab_report.build_report`).

    Returns
    -------
    dict
        Paths of ``report``, ``figures`` (and ``pdf``).

    Raises
    ------
    DataError
        The folder is not a complete results folder.
    OutputError
        A run is writing into the folder, or a file cannot be written.
    """
    from flexlab.fileio import FolderLock, atomic_write, describe_os_error
    from flexlab.report.folder_checks import read_marker
    from flexlab.report.lab_report import build_report
    from flexlab.report.outputs import LOCK, MARKER

    options = options or ReportOptions()
    if options.pdf:
        from flexlab.report.pdf import check_pdf_available

        check_pdf_available()
    folder = load_results_folder(path)
    lab = lab or _lab_of(folder)
    if lab.id != folder.lab:
        raise DataError(f"{folder.path}/results.json is of lab {folder.lab}, not {lab.id}")
    lock = FolderLock(folder.path, LOCK)
    try:
        lock.acquire()
    except BlockingIOError:
        raise OutputError(f"a flexlab run is writing into {folder.path}; wait for it to "
                          "finish before rebuilding its report") from None
    except OSError as exc:
        raise OutputError(f"cannot lock {folder.path}: {describe_os_error(exc)}",
                          errno=exc.errno) from None
    try:
        result = lab.rehydrate(folder.results, folder.runs)
        tmp = Path(tempfile.mkdtemp(prefix=".report.", suffix=".part", dir=folder.path))
        try:
            (tmp / "figures").mkdir()
            rep = build_report(result, figures_dir=tmp / "figures", options=options,
                               workers=workers, reuse_figures=folder.path / "figures")
            page = rep.to_html()
            atomic_write(tmp / "report.html", lambda f: f.write(page))
            if options.pdf:
                from flexlab.report.pdf import write_pdf

                write_pdf(page, tmp / "report.pdf")
            marker = read_marker(folder.path / MARKER)
            files = _replace(folder.path, tmp, list((marker or {}).get("files", [])),
                             options.pdf)
            if marker is not None:
                marker["files"] = files
                text = json.dumps(marker, indent=1) + "\n"
                atomic_write(folder.path / MARKER, lambda f: f.write(text))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    finally:
        lock.release()
    out = {"report": folder.path / "report.html", "figures": folder.path / "figures"}
    if options.pdf:
        out["pdf"] = folder.path / "report.pdf"
    return out
