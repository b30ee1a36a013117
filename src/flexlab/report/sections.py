"""Report pieces the three labs share: the context, the rig note, parameters, tracking
figures, method notes (the workbook's shape: :mod:`flexlab.report.workbook`).

A section reads its numbers from the JSON-ready results (``results.json``'s content) and
its traces from the runs, and appends headings, tables, figures and paragraphs to a
:class:`~flexlab.report.html.Report` through a :class:`ReportContext`.  The per-lab
report modules (``report/rotary_flexible_link.py`` ...) call these and add their own
sections.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexlab.plotting.render import render_figure
from flexlab.report.html import Report
from flexlab.report.text import with_numbers
from flexlab.report.workbook import objectives
from flexlab.runs import Run

__all__ = ["ReportContext", "identification_table", "lab_report", "method_notes",
           "parameters_table", "rig_note", "settings_table", "tracking_figures"]

#: A section of a lab's report: it appends its part through the context.
Section = Callable[["ReportContext"], None]


@dataclass
class ReportContext:
    """What a section needs: the report being built, the results, the runs, where figures go.

    Attributes
    ----------
    report : Report
        The report under construction.
    results : mapping
        The results of the run as results.json holds them, numbers as floats (also
        ``inf`` and ``nan``: :func:`flexlab.report.text.with_numbers`).
    runs : mapping
        The recorded runs by name.
    figures_dir : Path
        Where the figures are written as PNG.
    result : object, optional
        The typed ``LabResult`` (for figures drawn from typed objects).
    """

    report: Report
    results: Mapping[str, Any]
    runs: Mapping[str, Run]
    figures_dir: Path
    result: Any = None
    renderer: Any = None
    #: Figure numbers by role, for a later section to refer to an earlier figure.
    figures_by_role: dict = field(default_factory=dict)

    @classmethod
    def for_result(cls, result, figures_dir: Path, *, renderer=None,
                   hide_truth: bool = False) -> ReportContext:
        """The context of a lab ``result``'s report, titled after its lab.

        The results are those written to results.json with the non-finite numbers as
        floats again (``inf``, ``nan``), so that every number formats.  With
        ``hide_truth`` the twin's true parameters and every truth-tagged value are
        removed from the results and the runs' provenance the sections see
        (:mod:`flexlab.report.truth`); results.json keeps them.
        """
        from flexlab.report.truth import redact

        results, runs = with_numbers(result.results), result.runs
        if hide_truth:
            results = redact(results)
            runs = {name: Run(run.time, run.signals, redact(run.meta))
                    for name, run in runs.items()}
        report = Report(f"{result.lab.title} lab report", subtitle=result.lab.workbook,
                        hide_truth=hide_truth, numbered=True)
        return cls(report, results, runs, Path(figures_dir), result, renderer)

    def figure(self, name: str, figure, *, caption: str, alt: str) -> int:
        """Draw ``figure`` as ``fig<N>_<name>`` (PNG at 200 dpi and SVG in the figures
        folder), embed it; returns its number ``N``."""
        number = self.report.next_figure
        file_name = f"fig{number}_{name}"
        drawn = (self.renderer.submit(figure, name=file_name) if self.renderer is not None
                 else render_figure(figure, name=file_name, folder=self.figures_dir))
        return self.report.figure(drawn, caption=caption, alt=alt)


def rig_note(ctx: ReportContext, units_text: str) -> None:
    """The opening line: which rig, its seed and sample time, and the display units."""
    rig = ctx.results["rig"]
    ctx.report.paragraph(
        f"Rig: {rig.get('kind', 'unknown')}"
        + (f" (seed {rig.get('seed')})" if "seed" in rig else "")
        + f"; sample time {rig.get('sample_time_s', 0) * 1000:.1f} ms. {units_text}")


def settings_table(ctx: ReportContext, *, level: int = 2, appendix: bool = False) -> None:
    """The run's settings beside the workbook's, each deviation marked and explained."""
    settings = ctx.results.get("settings")
    if not settings:
        return
    rows = [[s["name"], s["value"], s["workbook"], s["source"],
             ("deviation" + (f": {s['why']}" if s.get("why") else "")) if s["deviation"]
             else "as the workbook"] for s in settings]
    ctx.report.heading("Settings and deviations", level, appendix=appendix)
    deviations = ctx.results.get("deviations", [])
    ctx.report.paragraph(
        "Every setting of this run beside the workbook's, with its source. "
        + (f"This run deviates in {len(deviations)}: {', '.join(deviations)}."
           if deviations else "This run uses the workbook's settings throughout."))
    ctx.report.table(["setting", "this run", "workbook", "source", ""], rows,
                     caption="The run's settings and the workbook's")


def parameters_table(ctx: ReportContext, *, heading: str, notes: Sequence[str] = (),
                     appendix: bool = False) -> int:
    """The design model's parameters: nominal and used value, unit and source."""
    p = ctx.results["parameters"]
    used, nominal, units = p["used"], p["nominal"], p.get("units", {})
    rows = [[k, nominal[k], used[k], units.get(k, ""), p["sources"][k]] for k in used]
    ctx.report.heading(heading, appendix=appendix)
    n = ctx.report.table(["name", "nominal", "used in the model", "unit", "source"], rows,
                         caption="Design-model parameters (SI units)")
    for note in notes:
        ctx.report.paragraph(note)
    return n


def tracking_figures(ctx: ReportContext, stages: Mapping[str, str],
                     draw: Callable[[Run, str], Any], describe: Callable[[dict], str]
                     ) -> dict[str, int]:
    """One figure per tracking stage; returns their numbers by stage.

    ``draw(run, title)`` makes the figure, ``describe(stage_results)`` the caption's
    numbers (used only when the run completed).
    """
    nums = {}
    for name, title in stages.items():
        s = ctx.results[name]
        done = not s.get("stop_reason")
        nums[name] = ctx.figure(name, draw(ctx.runs[name], title),
                                caption=f"{title}: {describe(s)}" if done else
                                f"{title}: {s.get('stop_reason')}", alt=name)
    return nums


def method_notes(ctx: ReportContext, heading: str, text: str) -> None:
    """How the numbers were measured: a note in the appendix."""
    ctx.report.heading(heading, appendix=True)
    ctx.report.paragraph(text, css_class="note")


def identification_table(ctx: ReportContext, rows: Sequence[list], *, identified_Ks: float,
                         unit: str, caption: str,
                         more_truth: Sequence[tuple[str, str, str]] = ()) -> int | None:
    """The identification's ``[quantity, value, unit]`` rows as a table.

    On a virtual rig (its true parameters known) the rows end with the true Ks, the
    identification's error in it and ``more_truth``'s ``(label, true parameter, unit)``
    rows, all tagged as truth.
    """
    true = ctx.results["rig"].get("true_parameters", {})
    rows, truth = list(rows), []
    if "Ks" in true:
        checks = [["virtual rig's true Ks (for checking)", true["Ks"], unit],
                  ["identification error in Ks", 100 * (identified_Ks / true["Ks"] - 1), "%"],
                  *[[label, true[key], key_unit] for label, key, key_unit in more_truth]]
        truth = list(range(len(rows), len(rows) + len(checks)))
        rows += checks
    return ctx.report.table(["quantity", "value", "unit"], rows, truth_rows=truth,
                            caption=caption)


def lab_report(result, figures_dir: Path, *, renderer=None, hide_truth: bool = False,
               units_text: str, lab_objectives: tuple[str, Sequence[str]],
               sections: Sequence[Section], notes: Callable[[Mapping[str, Any]], str],
               parameter_notes: Sequence[str]) -> Report:
    """The report of a lab ``result`` in the order every lab's report has.

    The rig note (with ``units_text``), the objectives (``lab_objectives``: a sentence
    and its list), the settings, the lab's own ``sections`` in turn, then in the
    appendix the method notes (``notes(results)``) and the design model's parameters
    with ``parameter_notes`` below them.  The figures are written to ``figures_dir``.
    """
    ctx = ReportContext.for_result(result, figures_dir, renderer=renderer,
                                   hide_truth=hide_truth)
    rig_note(ctx, units_text)
    ctx.report.heading("Objectives")
    objectives(ctx.report, *lab_objectives)
    settings_table(ctx)
    for section in sections:
        section(ctx)
    method_notes(ctx, "Method notes", notes(ctx.results))
    parameters_table(ctx, heading="Design-model parameters", notes=parameter_notes,
                     appendix=True)
    return ctx.report
