"""The shared report sections show the numbers of the results they are given."""

from html.parser import HTMLParser

import numpy as np
import pytest

from flexlab.report.html import Report
from flexlab.report.rotary_sections import validation_analysis, validation_results
from flexlab.report.sections import ReportContext, parameters_table
from flexlab.report.workbook import conclusions_table, margin_text, shortfalls
from flexlab.runs import Run


class _Tables(HTMLParser):
    """Every table of a page: caption, header cells and body rows, as text."""

    def __init__(self):
        super().__init__()
        self.tables, self._cell, self._row, self._in = [], None, None, None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append({"caption": "", "header": [], "rows": []})
        elif tag == "caption":
            self._in = "caption"
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        t = self.tables[-1] if self.tables else None
        if tag == "caption":
            self._in = None
        elif tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if not t["header"]:  # the first row is the header row
                t["header"] = self._row
            else:
                t["rows"].append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._in == "caption":
            self.tables[-1]["caption"] += data
        elif self._cell is not None:
            self._cell.append(data)


def tables(html: str) -> list[dict]:
    p = _Tables()
    p.feed(html)
    return p.tables


def _number(text: str) -> float:
    return float(text.replace("&infin;", "inf"))


def _ctx(results, runs=None, tmp_path=None):
    return ReportContext(Report("t"), results, runs or {}, tmp_path)


RESULTS = {
    "rig": {"kind": "virtual", "seed": 3, "sample_time_s": 1e-3},
    "parameters": {"nominal": {"Ks": 1.12, "Beq": 0.004, "Jeq": 0.00208},
                   "used": {"Ks": 1.2661, "Beq": 0.004, "Jeq": 0.00208},
                   "sources": {"Ks": "identified", "Beq": "[WB000]", "Jeq": "[WB000]"},
                   "units": {"Ks": "N*m/rad", "Beq": "N*m*s/rad", "Jeq": "kg*m^2"}},
}


def _stage(ts, po, volt, passes):
    specs = {"settling_time": {"label": "Settling time", "limit": 0.5, "unit": "s",
                               "value": ts, "pass": passes[0]},
             "voltage": {"label": "Voltage", "limit": 10.0, "unit": "V", "value": volt,
                         "pass": passes[1]}}
    return {"settling_time_s": ts, "overshoot_percent": po, "specs": specs,
            "settling_band_percent": 2.0, "metrics_rule": "worst case over 3 steps"}


def test_parameter_table_shows_nominal_and_used_in_their_columns():
    ctx = _ctx(RESULTS)
    parameters_table(ctx, heading="1. Parameters", notes=("a note",))
    (t,) = tables(ctx.report.to_html())
    assert t["header"] == ["name", "nominal", "used in the model", "unit", "source"]
    p = RESULTS["parameters"]
    for row in t["rows"]:
        name = row[0]
        assert _number(row[1]) == pytest.approx(p["nominal"][name], rel=1e-3)
        assert _number(row[2]) == pytest.approx(p["used"][name], rel=1e-3)
        assert row[3] == p["units"][name] and row[4] == p["sources"][name]
    ks = next(r for r in t["rows"] if r[0] == "Ks")
    assert ks[1:3] == ["1.12", "1.266"]  # nominal first: swapping the columns fails here


def test_conclusions_table_follows_the_stage_verdicts_and_says_by_how_much():
    results = {**RESULTS, "simulation": _stage(0.41, 1.5, 3.2, (True, True)),
               "full_state": _stage(0.62, 2.0, 11.5, (False, False))}
    stages = {"simulation": "Simulation", "full_state": "Rig"}
    rep = Report("t")
    conclusions_table(rep, results, stages, caption="2 % band")
    (checks,) = tables(rep.to_html())
    assert checks["caption"].endswith("Specification checks (2 % band)")
    assert checks["header"] == ["experiment", "specification", "limit", "value", "verdict",
                                "margin"]
    by = {(r[0], r[1]): r for r in checks["rows"]}
    assert _number(by["Rig", "Settling time"][3]) == pytest.approx(0.62)
    assert by["Rig", "Voltage"][2] == "≤ 10 V" and by["Rig", "Voltage"][4] == "FAIL"
    assert by["Rig", "Voltage"][5] == "over by 1.5 V (15 %)"
    assert by["Rig", "Settling time"][5] == "over by 0.12 s (24 %)"
    assert by["Simulation", "Settling time"][5] == "0.09 s to spare (18 %)"
    assert shortfalls(results, stages) == [
        ("full_state", "Rig", "settling time over by 0.12 s (24 %)"),
        ("full_state", "Rig", "voltage over by 1.5 V (15 %)")]


def test_margin_of_a_value_not_measured():
    spec = {"limit": 0.5, "value": float("inf"), "unit": "s", "pass": False}
    assert margin_text(spec) == "not measured"


def test_validation_section_tabulates_each_input_and_embeds_two_figures(tmp_path):
    t = np.arange(0, 2.0, 1e-3)
    run = Run(t, {"theta": 0.1 * t, "alpha": 0.01 * np.sin(t), "theta_model": 0.1 * t,
                  "alpha_model": 0.01 * np.sin(t), "voltage": np.ones_like(t)})
    results = {**RESULTS, "validation": {
        "step": {"input_V": 1.0, "fit_percent_theta": 55.3, "fit_percent_alpha": 83.1},
        "pulse": {"input_V": 3.0, "fit_percent_theta": 65.2, "fit_percent_alpha": "nan"}}}
    ctx = _ctx(results, {"validation_step": run, "validation_pulse": run}, tmp_path)
    ctx.report.heading("Results")
    figures = validation_results(ctx, alpha_label="α (deg)")
    validation_analysis(ctx, figures, ["friction", "modes"])
    html = ctx.report.to_html()
    (t,) = tables(html)
    assert t["rows"] == [["step", "55.3", "83.1"], ["pulse", "65.2", "nan"]]
    assert "Fit: θ 55.3 %, α 83.1 %" in html and "Fit: θ 65.2 %, α nan %" in html
    assert "servo angle with a fit of at least 55.3 % (poor)" in html
    assert "Figures 1-2). Step 15, why they differ: friction; modes." in html
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fig1_validation_step.png", "fig1_validation_step.svg", "fig2_validation_pulse.png",
        "fig2_validation_pulse.svg"]
