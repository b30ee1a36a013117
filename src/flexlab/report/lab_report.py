"""Build a lab's report through the lab contract (``Lab.build_report``)."""

from __future__ import annotations

from pathlib import Path

from flexlab.plotting.render import FigureRenderer, PngCache
from flexlab.report.assemble import finish_report
from flexlab.report.html import Report
from flexlab.report.meta import ReportOptions


def build_report(result, *, figures_dir: Path, options: ReportOptions | None = None,
                 workers: int | None = None, reuse_figures: Path | None = None) -> Report:
    """The report of ``result`` (a ``LabResult``), its figures saved in ``figures_dir``.

    Each figure is written as PNG (200 dpi) and SVG; the SVG is embedded in the page.
    ``options`` brings the title block and ``hide_truth`` (the twin's true parameters left
    out of the page; results.json keeps them).  ``workers`` draw the figures in parallel
    processes (0: in this process, which measured faster on two busy cores).
    ``reuse_figures`` is the figures folder of an earlier build of the same results: a
    figure drawn the same (its SVG identical) keeps its PNG from there.
    """
    options = options or ReportOptions()
    cache = PngCache.from_folder(reuse_figures) if reuse_figures is not None else None
    with FigureRenderer(figures_dir, workers=workers, cache=cache) as renderer:
        rep = result.lab.build_report(result, figures_dir=figures_dir, renderer=renderer,
                                      hide_truth=options.hide_truth)
        rep.wait_for_figures()
    return finish_report(rep, result.results, options)
