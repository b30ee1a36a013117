"""Write a lab's output folder all at once: results.json, report.html, figures, data.

Everything is written into a fresh temporary folder beside the target and moved
into place at the end, so an error or Ctrl-C never leaves a half-written result.
An existing folder is replaced only if it is empty or an earlier flexlab output
(it has a ``results.json``); anything else is refused, so nothing is lost.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from flexlab.errors import DataError
from flexlab.jsonio import dumps


def check_output_folder(out: str | os.PathLike) -> None:
    """Raise :class:`DataError` if ``out`` may not be written (see the module doc)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DataError(f"output path {out} exists and is not a folder; choose another --out")
    if out.is_dir() and any(out.iterdir()) and not (out / "results.json").is_file():
        raise DataError(f"output folder {out} is not empty and holds no earlier flexlab results; "
                        "choose another --out (nothing was written)")


def write_lab_outputs(result, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write the outputs of a lab run to ``out_dir``.

    Parameters
    ----------
    result : LabResult
        What :func:`run_lab` returned.
    out_dir : path
        Target folder.

    Returns
    -------
    dict
        Paths of ``results``, ``report``, ``figures`` and ``data``.
    """
    from flexlab.report.lab_report import build_report

    out = Path(out_dir).resolve()
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent))
    try:
        (tmp / "figures").mkdir()
        (tmp / "data").mkdir()
        for name, run in result.runs.items():
            run.to_csv(tmp / "data" / f"{name}.csv")
            run.to_mat(tmp / "data" / f"{name}.mat")
        report = build_report(result, figures_dir=tmp / "figures")
        (tmp / "report.html").write_text(report.to_html(), encoding="utf-8")
        (tmp / "results.json").write_text(dumps(result.to_dict(), indent=2) + "\n",
                                          encoding="utf-8")
        _swap_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {"results": out / "results.json", "report": out / "report.html",
            "figures": out / "figures", "data": out / "data"}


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
