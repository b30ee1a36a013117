"""Write a lab's output folder all at once: results.json, report.html (report.pdf), figures,
data.

Everything is written into a fresh temporary folder beside the target and moved
into place at the end, so an error or Ctrl-C never leaves a half-written result.
An existing folder is replaced only if it is empty or an earlier flexlab output
(it has a ``results.json``); anything else is refused, so nothing is lost.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from flexlab.errors import DataError
from flexlab.report.meta import ReportOptions


def check_output_folder(out: str | os.PathLike) -> None:
    """Raise :class:`DataError` if ``out`` may not be written (see the module doc)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DataError(f"output path {out} exists and is not a folder; choose another --out")
    if out.is_dir() and any(out.iterdir()) and not (out / "results.json").is_file():
        raise DataError(f"output folder {out} is not empty and holds no earlier flexlab results; "
                        "choose another --out (nothing was written)")


def write_lab_outputs(result, out_dir: str | os.PathLike, *, lab_title: str,
                      options: ReportOptions | None = None) -> dict[str, Path]:
    """Write the outputs of a lab run to ``out_dir``.

    The folder holds ``results.json``, ``report.html`` (and ``report.pdf`` with
    ``options.pdf``), ``figures/`` (PNG and SVG of each figure), and ``data/``: each
    run as CSV and QUARC-style MAT, and ``data/runs.json`` with each run's provenance
    (what :func:`flexlab.report.rebuild.rebuild_report` needs besides the data).

    Parameters
    ----------
    result : LabResult
        What :func:`run_lab` returned.
    out_dir : path
        Target folder.
    lab_title : str
        Title used in the report.
    options : ReportOptions, optional
        Title block, ``hide_truth``, ``pdf``.

    Returns
    -------
    dict
        Paths of ``results``, ``report``, ``figures`` and ``data`` (and ``pdf``).
    """
    from flexlab.report.lab_report import build_report

    out = Path(out_dir).resolve()
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
    try:
        (tmp / "figures").mkdir()
        (tmp / "data").mkdir()
        write_runs(result.runs, tmp / "data")
        (tmp / "results.json").write_text(json.dumps(result.results, indent=2) + "\n",
                                          encoding="utf-8")
        report = build_report(result, lab_title=lab_title, figures_dir=tmp / "figures",
                              options=options)
        write_report_files(report.to_html(), tmp, pdf=bool(options and options.pdf))
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    paths = {"results": out / "results.json", "report": out / "report.html",
             "figures": out / "figures", "data": out / "data"}
    if options and options.pdf:
        paths["pdf"] = out / "report.pdf"
    return paths


def write_runs(runs, data_dir: Path) -> None:
    """Each run as ``NAME.csv`` and ``NAME.mat``, and every run's provenance in
    ``runs.json``."""
    from flexlab.runs import json_default

    for name, run in runs.items():
        run.to_csv(data_dir / f"{name}.csv")
        run.to_mat(data_dir / f"{name}.mat")
    meta = {name: run.meta for name, run in runs.items()}
    (data_dir / "runs.json").write_text(json.dumps(meta, indent=1, default=json_default) + "\n",
                                        encoding="utf-8")


def write_report_files(page: str, folder: Path, *, pdf: bool = False) -> None:
    """``report.html`` (and ``report.pdf``) of ``page`` in ``folder``."""
    from flexlab.runs import atomic_write

    atomic_write(folder / "report.html", lambda f: f.write(page))
    if pdf:
        from flexlab.report.pdf import write_pdf

        write_pdf(page, folder / "report.pdf")


def _swap_into_place(tmp: Path, out: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; the result is an ordinary folder
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
