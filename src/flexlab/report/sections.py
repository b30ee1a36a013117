"""Report sections the three labs share: summary, parameters, validation, tracking, notes.

A section reads its numbers from the JSON-ready results (``results.json``'s content) and
its traces from the runs, and appends headings, tables, figures and paragraphs to a
:class:`~flexlab.report.html.Report` through a :class:`ReportContext`.  The per-lab
report modules (``report/rotary_flexible_link.py`` ...) call these and add their own
sections.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flexlab.plotting.figures import validation_figure
from flexlab.plotting.render import render_figure
from flexlab.report.html import Report, pass_fail
from flexlab.report.text import fixed, table_value, with_numbers
from flexlab.runs import Run

__all__ = ["ReportContext", "method_notes", "parameters_table", "rig_note", "spec_check_table",
           "summary_table", "tracking_figures", "validation_section"]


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
        return cls(Report(f"{result.lab.title} lab report", hide_truth=hide_truth), results,
                   runs, Path(figures_dir), result, renderer)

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


def summary_table(ctx: ReportContext, stages: Mapping[str, str], *, caption: str) -> None:
    """One row per stage, one pass/fail column per specification."""
    r = ctx.results
    first = r[next(iter(stages))]
    rows = [[title] + [pass_fail(v["pass"]) for v in r[name]["specs"].values()]
            for name, title in stages.items()]
    ctx.report.heading("Summary")
    ctx.report.table(["experiment", *[v["label"] for v in first["specs"].values()]], rows,
                     caption=caption, raw_cells=True)


def settings_table(ctx: ReportContext) -> None:
    """The run's settings beside the workbook's, each deviation marked and explained."""
    settings = ctx.results.get("settings")
    if not settings:
        return
    rows = [[s["name"], s["value"], s["workbook"], s["source"],
             ("deviation" + (f": {s['why']}" if s.get("why") else "")) if s["deviation"]
             else "as the workbook"] for s in settings]
    ctx.report.heading("Settings and deviations")
    deviations = ctx.results.get("deviations", [])
    ctx.report.paragraph(
        "Every setting of this run beside the workbook's, with its source. "
        + (f"This run deviates in {len(deviations)}: {', '.join(deviations)}."
           if deviations else "This run uses the workbook's settings throughout."))
    ctx.report.table(["setting", "this run", "workbook", "source", ""], rows,
                     caption="The run's settings and the workbook's")


def parameters_table(ctx: ReportContext, *, heading: str, notes: Sequence[str] = ()) -> int:
    """The design model's parameters: nominal and used value, unit and source."""
    p = ctx.results["parameters"]
    used, nominal, units = p["used"], p["nominal"], p.get("units", {})
    rows = [[k, nominal[k], used[k], units.get(k, ""), p["sources"][k]] for k in used]
    ctx.report.heading(heading)
    n = ctx.report.table(["name", "nominal", "used in the model", "unit", "source"], rows,
                         caption="Design-model parameters (SI units)")
    for note in notes:
        ctx.report.paragraph(note)
    return n


def validation_section(ctx: ReportContext, *, heading: str, alpha_label: str,
                       reasons: Sequence[str], offset_note: str | None = None) -> None:
    """The step and pulse into rig and model: one figure each, the fits, why they differ."""
    rep, val = ctx.report, ctx.results["validation"]
    rep.heading(heading)
    nums = []
    for name in ("step", "pulse"):
        run = ctx.runs[f"validation_{name}"]
        v = val[name]
        nums.append(ctx.figure(
            f"validation_{name}",
            validation_figure(run, title=f"Open-loop {name} of {v['input_V']:g} V: rig and model",
                              alpha_offset=run.meta.get("alpha_offset_rad", 0.0),
                              alpha_label=alpha_label),
            caption=f"A {v['input_V']:g} V voltage {name} applied to the rig and to the model at "
            f"the same time. Fit: θ {fixed(v['fit_percent_theta'], 1)} %, α "
            f"{fixed(v['fit_percent_alpha'], 1)} %.", alt=f"validation {name}"))
    if offset_note:
        rep.paragraph(offset_note)
    rep.table(["experiment", "fit θ (%)", "fit α (%)"],
              [[n, val[n]["fit_percent_theta"], val[n]["fit_percent_alpha"]]
               for n in ("step", "pulse")],
              caption="Fit = 100 (1 - |y - y_model| / |y - mean(y)|)")
    rep.paragraph(f"Why the model and the rig differ (Figures {nums[0]}-{nums[1]}): "
                  + "; ".join(reasons) + ".")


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


def spec_check_table(ctx: ReportContext, stages: Mapping[str, str]) -> int:
    """Every specification of every stage: limit, value, verdict."""
    r = ctx.results
    rows = [[title, v["label"], f"<= {v['limit']:g} {v['unit']}", table_value(v["value"]),
             pass_fail(v["pass"])] for name, title in stages.items()
            for v in r[name]["specs"].values()]
    first = r[next(iter(stages))]
    return ctx.report.table(["experiment", "specification", "limit", "value", "verdict"], rows,
                            caption=f"Specification checks ({first['settling_band_percent']:g} % "
                            f"settling band; {first['metrics_rule']})", raw_cells=True)


def method_notes(ctx: ReportContext, heading: str, text: str) -> None:
    """How the numbers were measured: a note in the appendix."""
    ctx.report.heading(heading, appendix=True)
    ctx.report.paragraph(text, css_class="note")
