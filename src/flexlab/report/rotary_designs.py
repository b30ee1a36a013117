"""Report sections of the rotary labs' designs at the workbooks' settings.

The link's tuning in simulation and on the rig (every trial), the state estimates compared
with one gain, seed 003's step specification set, and the joint's workbook poles run as
their own design.  Each reads results.json's entries (``simulation_design``,
``design.rig_tuning``, ``estimation``, ``velocity_estimation``, ``spec_set_003``,
``workbook_design``) and adds nothing when they are absent; ``level`` is the heading's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from flexlab.report.html import pass_fail
from flexlab.report.sections import ReportContext

__all__ = ["estimates_table", "link_tuning_section", "spec_set_003_section",
           "workbook_design_section"]

_METRICS = (("settling_time_s", "ts (s)"), ("overshoot_percent", "PO (%)"),
            ("max_abs_deflection_deg", "|α|max (deg)"), ("max_abs_voltage_V", "|Vm|max (V)"))


def _num(value: Any, digits: int = 3) -> str:
    if value is None:
        return "—"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    return "—" if not math.isfinite(v) else f"{v:.{digits}f}"


def _metric_cells(stage: Mapping[str, Any]) -> list[str]:
    return [_num(stage.get(key)) for key, _ in _METRICS]


def _verdict(stage: Mapping[str, Any]) -> str:
    if "all_specs_pass" in stage:
        ok = stage["all_specs_pass"]
    else:
        ok = all(v.get("pass") for v in stage.get("specs", {}).values())
    failed = [k for k, v in stage.get("specs", {}).items() if not v.get("pass")]
    return pass_fail(bool(ok)) + (f" ({', '.join(failed)})" if failed else "")


def _weights(q: Sequence[Any]) -> str:
    """``diag(q1, ...)`` of a weight list or of a diagonal matrix (a list of rows)."""
    values = [row[i] for i, row in enumerate(q)] if q and isinstance(q[0], list) else q
    return "diag(" + ", ".join(f"{float(v):.4g}" for v in values) + ")"


def link_tuning_section(ctx: ReportContext, heading: str, *, level: int = 2) -> None:
    """The link's design in simulation, that design on the rig, and q3 tuned on the rig."""
    r = ctx.results
    sim = r.get("simulation_design")
    tuning = r["design"].get("rig_tuning")
    if not sim or not tuning:
        return
    rep = ctx.report
    rep.heading(heading, level)
    rep.paragraph(
        "As workbook 000 has the student do: q3 (the weight of the servo rate) is tuned in "
        "simulation, that design is run on the rig, and q3 is tuned again on the rig, by "
        "bisection on the measured overshoot toward "
        f"{tuning['target_overshoot_percent']:g} % (inside the band, so the servo settles "
        "without leaving it). Every trial is a full tracking run recorded in data/; the "
        "chosen weights are run once more as the full-state stage, and that run is judged.")
    rows = [["simulation's design, in simulation", _weights(sim["Q"]),
             *_metric_cells(r["simulation"]), _verdict(r["simulation"])],
            ["simulation's design, on the rig", "",
             *_metric_cells(sim["on_the_rig"]), _verdict(sim["on_the_rig"])]]
    for i, trial in enumerate(tuning["trials"], start=1):
        m = trial["metrics"]
        rows.append([f"rig trial {i}", _weights(trial["q"]), *_metric_cells(m),
                     pass_fail(trial["passed"])])
    rows.append(["chosen, run again (full state)", _weights(tuning["chosen"]["q"]),
                 *_metric_cells(r["full_state"]), _verdict(r["full_state"])])
    rep.table(["experiment", "Q (R = 1)", *[label for _, label in _METRICS], "verdict"], rows,
              caption="Tuning q3 in simulation and on the rig (workbook 000 sec. 3.4.1 step 5, "
              "sec. 3.4.2 steps 9-11)", raw_cells=True)
    rep.paragraph(tuning["rule"], css_class="note")


def estimates_table(ctx: ReportContext, heading: str,
                    rows: Sequence[tuple[str, Mapping[str, Any]]], *, note: str = "",
                    level: int = 2) -> None:
    """Full-state feedback on the rig with each state estimate, one gain."""
    if not rows:
        return
    ctx.report.heading(heading, level)
    body = [[label, *_metric_cells(e), _num(e.get("voltage_ripple_rms_V")), _verdict(e)]
            for label, e in rows]
    ctx.report.table(["state estimate", *[label for _, label in _METRICS],
                      "Vm ripple RMS (V)", "verdict"], body,
                     caption="Full-state feedback on the rig with each state estimate and the "
                     "same gain (ripple: RMS of the demand about its 20 ms moving average)",
                     raw_cells=True)
    if note:
        ctx.report.paragraph(note, css_class="note")


def spec_set_003_section(ctx: ReportContext, heading: str, *, level: int = 2) -> None:
    """Seed 003's step specification set, checked on the design in simulation."""
    s = ctx.results.get("spec_set_003")
    if not s:
        return
    ctx.report.heading(heading, level)
    labels = dict(_METRICS)
    rows = [[labels.get(k, k), _num(v["value"]), f"{v['limit']:g}", pass_fail(v["pass"])]
            for k, v in s["specs"].items()]
    ctx.report.table(["quantity", "value", "limit", "verdict"], rows,
                     caption=f"Seed 003's specification set: {s['source']}", raw_cells=True)
    volt = s["specs"].get("max_abs_voltage_V", {})
    if volt and not volt.get("pass"):
        ctx.report.paragraph(
            "A step without a rate limiter puts K1 times the whole 30 deg on the motor at "
            f"the first sample: {volt['value']:.2f} V against the {volt['limit']:g} V limit. "
            "The square-wave design, made for the workbook's 3000 deg/s setpoint, is not "
            "detuned to pass this set.", css_class="note")


def workbook_design_section(ctx: ReportContext, heading: str, *, level: int = 2) -> None:
    """The joint's workbook poles designed, simulated and run on the rig."""
    wb = ctx.results.get("workbook_design")
    if not wb:
        return
    ctx.report.heading(heading, level)
    ctx.report.paragraph(
        f"The workbook's poles ({wb['poles_source']}) are placed on the same model and run "
        "with the same estimate; the lab's default design uses a slower, better damped "
        "dominant pair (see the settings table).")
    k = ", ".join(f"{v:.4g}" for v in wb["K"])
    rows = [[title, f"[{k}]", *_metric_cells(wb[name]), _verdict(wb[name])]
            for name, title in (("simulation", "simulation"), ("full_state", "rig, full state"))
            if name in wb]
    ctx.report.table(["experiment", "K", *[label for _, label in _METRICS], "verdict"], rows,
                     caption="The workbook's poles at the workbook's setpoint", raw_cells=True)
