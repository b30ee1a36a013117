"""What the studio page draws, as plain data (no page library needed).

* :func:`trace_columns` -- a run's position, deflection and voltage demand in display
  units, every :func:`~flexlab.interactive.session.plot_stride`-th sample;
* :func:`band_columns` -- the envelope of the band's runs on the same samples;
* :func:`spec_segments` -- the specification lines of each plot (settling band and
  overshoot limit around each level, deflection and voltage limits);
* :func:`spec_rows` and :func:`spec_table_html` -- the specification table: limit, the
  simulated value, pass/fail and margin, the band's worst case, the rig's value.

Examples
--------
>>> from flexlab.interactive.session import TuningSession
>>> s = TuningSession("rotary-flexible-link", band=False)
>>> cols = trace_columns(s.current.stage)
>>> sorted(cols), cols["t"].size
(['deflection', 'position', 'setpoint', 't', 'voltage'], 2000)
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from flexlab.interactive.session import Band, Evaluation, plot_stride
from flexlab.tracking import TrackingSetup, TrackingStage

__all__ = ["band_columns", "poles_columns", "spec_rows", "spec_segments", "spec_table_html",
           "trace_columns"]

#: The three plots and the signal each shows.
PLOTS = ("position", "deflection", "voltage")


def trace_columns(stage: TrackingStage, *, stride: int | None = None) -> dict[str, np.ndarray]:
    """``t``, ``setpoint``, ``position``, ``deflection``, ``voltage`` (the demand) of a run,
    in the setup's display units (deg or mm; V), every ``stride``-th sample."""
    run, setup = stage.run, stage.setup
    step = stride or plot_stride(run.time.size)
    pick = slice(None, None, step)
    pos, defl = setup.position, setup.deflection
    setpoint = run["setpoint"] if "setpoint" in run else run["x_d"] if "x_d" in run else \
        np.full(run.time.size, np.nan)
    demand = run["voltage_demand"] if "voltage_demand" in run else run["voltage"]
    return {"t": run.time[pick], "setpoint": pos.show(setpoint[pick]),
            "position": pos.show(run[pos.signal][pick]),
            "deflection": defl.show(run[defl.signal][pick]), "voltage": demand[pick]}


def band_columns(band: Band, nominal: TrackingStage) -> dict[str, np.ndarray]:
    """``t`` and ``<plot>_lo``, ``<plot>_hi`` over the band's runs and the nominal one (a
    run a safety limit stopped counts until it stopped)."""
    base = trace_columns(nominal)
    n = base["t"].size
    stride = plot_stride(nominal.run.time.size)
    stack = {k: [base[k]] for k in PLOTS}
    for stage in band.stages:
        cols = trace_columns(stage, stride=stride)
        for k in PLOTS:
            v = np.full(n, np.nan)
            m = min(n, cols[k].size)
            v[:m] = cols[k][:m]
            stack[k].append(v)
    out = {"t": base["t"]}
    for k in PLOTS:
        arr = np.vstack(stack[k])
        with np.errstate(all="ignore"):
            out[f"{k}_lo"] = np.nanmin(arr, axis=0)
            out[f"{k}_hi"] = np.nanmax(arr, axis=0)
    return out


def spec_segments(setup: TrackingSetup) -> dict[str, dict[str, list[float]]]:
    """Specification lines per plot as segment columns ``x0, x1, y0, y1``.

    Position: for each step, the settling band around the new level from the settling
    time limit on (the band is the setup's fraction of the step, the rule the metrics
    use) and the overshoot limit; deflection and voltage: ``+-`` their limits.
    """
    specs = {s.metric: s for s in setup.specs}
    steps = setup.setpoint.steps(setup.duration_s)
    ends = [s.time_s for s in steps[1:]] + [setup.duration_s]
    scale = setup.position.scale
    seg: dict[str, dict[str, list[float]]] = {k: {"x0": [], "x1": [], "y0": [], "y1": []}
                                               for k in PLOTS}

    def add(plot: str, x0: float, x1: float, y: float) -> None:
        d = seg[plot]
        d["x0"].append(x0)
        d["x1"].append(x1)
        d["y0"].append(y)
        d["y1"].append(y)

    ts = specs.get("settling_time_s")
    po = specs.get("overshoot_percent")
    for st, end in zip(steps, ends, strict=True):
        size = abs(st.size)
        if size == 0:
            continue
        level, sign = st.final * scale, math.copysign(1.0, st.size)
        if ts is not None and st.time_s + ts.limit < end:
            for side in (-1.0, 1.0):
                add("position", st.time_s + ts.limit, end,
                    level + side * setup.settling_band * size * scale)
        if po is not None:
            add("position", st.time_s, end, level + sign * po.limit / 100 * size * scale)
    for plot, metric in (("deflection", setup.deflection_key), ("voltage", "max_abs_voltage_V")):
        spec = specs.get(metric)
        if spec is not None:
            for side in (-1.0, 1.0):
                add(plot, 0.0, setup.duration_s, side * spec.limit)
    return seg


def poles_columns(evaluation: Evaluation) -> dict[str, np.ndarray]:
    """The closed-loop poles as ``re``, ``im`` columns."""
    p = evaluation.poles
    return {"re": p.real.copy(), "im": p.imag.copy()}


def spec_rows(evaluation: Evaluation, band: Band | None = None,
              rig: TrackingStage | None = None) -> list[dict[str, Any]]:
    """One row per specification: ``key, label, unit, limit, value, passed, margin``, and
    ``band_value, band_passed`` and ``rig_value, rig_passed`` when given (``None`` else).

    The margin is ``limit - value`` (positive: inside the limit).
    """
    rows = []
    for key, res in evaluation.stage.specs.items():
        row = {"key": key, "label": res.spec.label, "unit": res.spec.unit,
               "limit": res.spec.limit, "value": res.value, "passed": res.passed,
               "margin": res.spec.limit - res.value,
               "band_value": None, "band_passed": None, "rig_value": None, "rig_passed": None}
        if band is not None:
            row["band_value"] = band.worst[key]
            row["band_passed"] = bool(band.worst[key] <= res.spec.limit)
        if rig is not None:
            row["rig_value"] = rig.specs[key].value
            row["rig_passed"] = rig.specs[key].passed
        rows.append(row)
    return rows


def _num(v: float | None) -> str:
    if v is None:
        return "–"
    if not math.isfinite(v):
        return "∞" if v > 0 else ("−∞" if v < 0 else "n/a")
    return f"{v:.4g}"


def _verdict(passed: bool | None) -> str:
    if passed is None:
        return "<td></td>"
    cls, text = ("pass", "pass") if passed else ("fail", "FAIL")
    return f'<td class="{cls}">{text}</td>'


def _cell(value: float | None, col: str, key: str) -> str:
    attr = "" if value is None else f' data-value="{value!r}"'
    return f'<td class="num" data-spec="{key}" data-col="{col}"{attr}>{_num(value)}</td>'


def spec_table_html(rows: Sequence[dict[str, Any]], *, rig_label: str | None = None) -> str:
    """The specification table as an HTML ``<table id="spec-table">``; each number cell
    has ``data-spec`` (the key), ``data-col`` and ``data-value`` (the full value)."""
    head = ("<tr><th>specification</th><th>limit</th><th>simulation</th><th></th>"
            "<th>margin</th><th>band (worst)</th><th></th>"
            f"<th>{html.escape(rig_label or 'rig')}</th><th></th></tr>")
    body = []
    for r in rows:
        unit = html.escape(r["unit"])
        body.append(
            f'<tr data-spec="{r["key"]}"><td>{html.escape(r["label"])} ({unit})</td>'
            f'{_cell(r["limit"], "limit", r["key"])}{_cell(r["value"], "value", r["key"])}'
            f'{_verdict(r["passed"])}{_cell(r["margin"], "margin", r["key"])}'
            f'{_cell(r["band_value"], "band", r["key"])}{_verdict(r["band_passed"])}'
            f'{_cell(r["rig_value"], "rig", r["key"])}{_verdict(r["rig_passed"])}</tr>')
    return f'<table id="spec-table" class="spec-table">{head}{"".join(body)}</table>'
