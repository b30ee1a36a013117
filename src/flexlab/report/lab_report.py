"""Choose the report builder of a lab."""

from __future__ import annotations

from pathlib import Path

from flexlab.plotting.render import FigureRenderer
from flexlab.report.assemble import finish_report, prepare_result
from flexlab.report.html import Report
from flexlab.report.meta import ReportOptions


def build_report(result, *, lab_title: str, figures_dir: Path,
                 options: ReportOptions | None = None, workers: int | None = None) -> Report:
    """Build the report of ``result`` and save its figures (PNG, SVG) in ``figures_dir``.

    With ``options.hide_truth`` the builders see the result without the twin's truth.
    Figures are drawn in ``workers`` processes (default: 2 where processes fork).
    """
    view = prepare_result(result, options)
    lab = result.results["lab"]
    if lab == "rotary-flexible-link":
        from flexlab.report.rotary_flexible_link import build
    elif lab == "rotary-flexible-joint":
        from flexlab.report.rotary_flexible_joint import build
    elif lab == "linear-flexible-joint":
        from flexlab.report.linear_flexible_joint import build
    else:
        raise ValueError(f"no report builder for lab {lab!r}")
    with FigureRenderer(figures_dir, workers=workers) as renderer:
        rep = build(view, lab_title=lab_title, figures_dir=figures_dir, renderer=renderer)
        rep.wait_for_figures()
    return finish_report(rep, view.results, options)
