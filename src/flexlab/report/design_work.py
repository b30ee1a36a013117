"""Report sections of the design study (:mod:`flexlab.labs.design_study`'s results).

The numbers come from results.json's ``design_study``; the figures draw the typed
study's simulated runs (``ctx.result.part("design_study")``).  Every lab's report calls
these with its own words around them.

* :func:`start_table` -- the workbook's starting design: weights (or poles), gain,
  closed-loop poles and the simulated response;
* :func:`variation_table` and :func:`variation_figure` -- one knob at a time;
* :func:`trends_table` -- the same variations in lab 004's layout (one row per tuning,
  with a comment);
* :func:`bryson_table`, :func:`tuning_table` -- Bryson's maxima, the tuning log;
* :func:`designs_table` and :func:`designs_figure` -- every design of the study side by
  side, flexlab's own labelled as such;
* :func:`bryson_to_designs` -- Bryson's rule, the tuning from it and the designs, the
  way the LQR labs go;
* :func:`retune_paragraphs` -- workbook 000 sec. 3.4.2 steps 9-12.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from flexlab.plotting.design import Signal
from flexlab.plotting.design import designs_figure as _designs_figure
from flexlab.plotting.design import variation_figure as _variation_figure
from flexlab.report import equations as eq
from flexlab.report.html import pass_fail
from flexlab.report.sections import ReportContext
from flexlab.report.text import as_number, matrix_mathml, poles_text, table_value

__all__ = ["DESIGNS_CAPTION", "SYMBOLS", "bryson_table", "bryson_to_designs", "case_key",
           "designs_figure", "designs_table", "gain_text", "signals", "start_table", "study",
           "trends_table", "tuning_table", "variation_figure", "variation_table",
           "weights_text"]

#: How the states, inputs and knobs are written for people.
SYMBOLS = {"theta": "θ", "alpha": "α", "theta_dot": "θ̇", "alpha_dot": "α̇", "x_c": "x_c",
           "x_2": "x₂", "x_c_dot": "ẋ_c", "x_2_dot": "ẋ₂", "Vm": "V_m", "zeta": "ζ",
           "wn": "ωn", "p3": "p3", "p4": "p4", "r": "R"}

#: The caption of every lab's :func:`designs_table`.
DESIGNS_CAPTION = "The designs on the identified model; the rig runs the last one"


def study(ctx: ReportContext) -> tuple[Mapping[str, Any] | None, Any]:
    """results.json's ``design_study`` and the typed study (either may be ``None``)."""
    d = ctx.results.get("design_study")
    typed = None
    if ctx.result is not None:
        try:
            typed = ctx.result.part("design_study")
        except KeyError:
            typed = None
    return d, typed


def case_key(case: Mapping[str, Any], prefix: str) -> str:
    """The key of ``case`` that starts with ``prefix`` (``max_abs_deflection_``)."""
    return next(k for k in case if k.startswith(prefix))


def gain_text(case: Mapping[str, Any], digits: int = 4) -> str:
    """``[k1, k2, k3, k4]`` (and ``Ki``)."""
    text = "[" + ", ".join(f"{k:.{digits}g}" for k in case["K"]) + "]"
    return text + (f", Ki = {case['Ki']:.{digits}g}" if "Ki" in case else "")


def weights_text(case: Mapping[str, Any]) -> str:
    """``Q = diag(1, 1, 1, 1), R = 1``, or the knob values of a pole placement."""
    if "Q_diagonal" in case:
        return (f"Q = diag({', '.join(f'{v:.4g}' for v in case['Q_diagonal'])}), "
                f"R = {case['R']:.4g}")
    if case.get("from_gain"):
        return "poles given one by one"
    v = case["values"]
    return (f"ζ = {v['zeta']:g}, ωn = {v['wn']:g} rad/s, extra poles {v['p3']:g}, "
            f"{v['p4']:g}")


def _metrics(case: Mapping[str, Any], *, error: bool = True) -> list[Any]:
    defl = case_key(case, "max_abs_deflection_")
    row = [table_value(case["settling_time_s"]), table_value(case["overshoot_percent"]),
           table_value(case[defl]), table_value(case["max_abs_voltage_V"])]
    if error:
        row.append(table_value(abs(as_number(case[case_key(case, "steady_state_error_")]))))
    return row


def _metric_header(case: Mapping[str, Any], deflection: str, *, error: bool = True
                   ) -> list[str]:
    unit = case_key(case, "max_abs_deflection_").rsplit("_", 1)[-1]
    head = ["ts (s)", "PO (%)", f"{deflection} (max, {unit})", "|Vm| max (V)"]
    return head + ([f"|e_ss| ({unit})"] if error else [])


def start_table(ctx: ReportContext, *, caption: str) -> int | None:
    """The workbook's starting design: weights or poles, gain, poles, response, verdict."""
    d, _ = study(ctx)
    s = d["start"]
    rows = [["design", weights_text(s)],
            ["gain K", matrix_mathml([s["K"]])],
            ["closed-loop poles", poles_text(s["closed_loop_poles"])]]
    defl = case_key(s, "max_abs_deflection_")
    err = case_key(s, "steady_state_error_")
    rows += [["settling time ts (s)", table_value(s["settling_time_s"])],
             ["percent overshoot PO (%)", table_value(s["overshoot_percent"])],
             [f"largest deflection ({defl.rsplit('_', 1)[-1]})", table_value(s[defl])],
             ["largest |Vm| (V)", table_value(s["max_abs_voltage_V"])],
             [f"steady-state error ({err.rsplit('_', 1)[-1]})", table_value(s[err])],
             ["meets every specification", pass_fail(s["all_specs_pass"])]]
    return ctx.report.table(["quantity", "value"], rows, caption=caption, raw_cells=True)


def _change_label(v: Mapping[str, Any]) -> str:
    name = SYMBOLS.get(v["knob"], v["knob"])
    return v["change"].replace(v["knob"], name, 1)


def variation_table(ctx: ReportContext, *, deflection: str, caption: str) -> int | None:
    """One row per knob moved: the gain and the response, the base design first."""
    d, _ = study(ctx)
    base = d["implemented"] if d["variation_base"] == d["implemented"]["label"] else d["start"]
    rows = [["base design", gain_text(base, 3), *_metrics(base)]]
    rows += [[_change_label(v), gain_text(v, 3), *_metrics(v)] for v in d["variations"]]
    return ctx.report.table(["change", "gain K", *_metric_header(base, deflection)], rows,
                            caption=caption)


#: Short names of the specifications, for the trends' comments.
SHORT = {"settling_time": "ts", "overshoot": "PO", "steady_state_error": "e_ss",
         "voltage": "|Vm|", "deflection": "|α|"}


def _trend(base: Mapping[str, Any], v: Mapping[str, Any]) -> str:
    """What changed against the base design, in a few words (lab 004's comment column).

    Examples
    --------
    >>> base = {"settling_time_s": 0.3, "overshoot_percent": 2.0, "max_abs_voltage_V": 8.0,
    ...         "all_specs_pass": True, "specs": {}}
    >>> _trend(base, {"settling_time_s": 0.6, "overshoot_percent": 2.02,
    ...               "max_abs_voltage_V": 4.0, "all_specs_pass": True, "specs": {}})
    'slower, less voltage'
    """
    words = []
    for key, more, less in (("settling_time_s", "slower", "faster"),
                            ("overshoot_percent", "more overshoot", "less overshoot"),
                            ("max_abs_voltage_V", "more voltage", "less voltage")):
        a, b = as_number(base[key]), as_number(v[key])
        if not all(isinstance(x, (int, float)) for x in (a, b)) or a == b:
            continue
        if math.isfinite(a) and math.isfinite(b) and abs(b - a) <= 0.05 * max(abs(a), 1e-9):
            continue
        words.append(more if b > a else less)
    failed = [SHORT.get(k, k) for k, s in v["specs"].items() if not s["pass"]]
    text = ", ".join(words) if words else "little change (within 5 %)"
    return text + (f"; fails {', '.join(failed)}" if failed else "")


def trends_table(ctx: ReportContext, *, knobs: Sequence[str], caption: str) -> int | None:
    """Lab 004 sec. 7.3's tuning table: each tuning of the weights and its effect."""
    d, _ = study(ctx)
    base = d["implemented"]

    def weights(case):
        q = list(case["Q_diagonal"]) + [case["R"]]
        return [f"{w:.4g}" for w in q[:len(knobs)]]

    def metrics(case):  # the specifications' metrics only (the deflection has none here)
        m = _metrics(case)
        return [m[0], m[1], m[3], m[4]]

    rows = [[*weights(d["start"]), *metrics(d["start"]), "the untuned start"],
            [*weights(base), *metrics(base), f"{base['label']} (the trends' base)"]]
    rows += [[*weights(v), *metrics(v), _trend(base, v)] for v in d["variations"]]
    head = _metric_header(base, "|dx|")
    return ctx.report.table([*knobs, head[0], head[1], head[3], head[4], "comment"], rows,
                            caption=caption)


def bryson_table(ctx: ReportContext, *, caption: str) -> int | None:
    """Bryson's maxima (with the workbook's ranges) and the weights they give."""
    d, _ = study(ctx)
    b = d.get("bryson")
    if not b:
        return None
    q = list(b["Q_diagonal"]) + [b["R"]]
    rows = []
    for (name, x), w in zip(b["maxima"].items(), q, strict=False):
        rng = b["ranges"].get(name)
        text = "" if rng is None else (f"{rng[0]:g}" if rng[0] == rng[1] else
                                       f"{rng[0]:g} to {rng[1]:g}")
        rows.append([SYMBOLS.get(name, name), text or "not given", x, w])
    return ctx.report.table(["variable", "range the workbook suggests", "largest value used",
                             "weight 1/max²"], rows, caption=caption)


def tuning_table(ctx: ReportContext, *, deflection: str, caption: str) -> int | None:
    """The one-at-a-time tuning, step by step, with the worst margin after each."""
    d, _ = study(ctx)
    t = d.get("tuning")
    if not t:
        return None
    first = d["bryson"] if d.get("bryson") and t["start"] == d["bryson"]["label"] else d["start"]
    rows = [["start", t["start"], *_metrics(first, error=False),
             f"{100 * first['worst_margin']:.1f}"]]
    for s in t["steps"]:
        name = s["change"].split(":")[0]
        rows.append([s["step"], s["change"].replace(name, SYMBOLS.get(name, name), 1),
                     *_metrics(s, error=False), f"{100 * s['worst_margin']:.1f}"])
    return ctx.report.table(["step", "change", *_metric_header(first, deflection, error=False),
                             "worst margin (%)"], rows, caption=caption)


def designs_table(ctx: ReportContext, *, deflection: str, caption: str) -> int | None:
    """Every design of the study: who chose it, weights, gain, response, verdict."""
    d, _ = study(ctx)
    cases = [(d["start"]["label"], d["start"])]
    if d.get("bryson"):
        cases.append(("Bryson's rule", d["bryson"]))
    if d.get("tuning") and d["tuning"]["steps"]:
        cases.append(("tuned one knob at a time", d["tuning"]["result"]))
    cases.append(("implemented on the rig", d["implemented"]))
    rows, seen = [], {}
    for role, c in cases:
        key = tuple(round(k, 9) for k in c["K"])
        if key in seen:  # the same design again: one row with both roles
            rows[seen[key]][0] += f"; {role}"
            continue
        seen[key] = len(rows)
        rows.append([role, c["author"], weights_text(c), gain_text(c, 4),
                     *_metrics(c, error=False), pass_fail(c["all_specs_pass"])])
    return ctx.report.table(["design", "chosen by", "weights or poles", "gain K",
                             *_metric_header(d["start"], deflection, error=False),
                             "meets the specs"], rows, caption=caption, raw_cells=True)


def _short(label: str) -> str:
    """A quantity's symbol for a small panel: ``"dx"`` of ``"spring deflection dx = x_2 -
    x_c"``, ``"α"`` of ``"link deflection α"``, subscripts as people write them.

    Examples
    --------
    >>> _short("spring deflection dx = x_2 - x_c"), _short("load cart x_2")
    ('dx', 'x₂')
    """
    word = label.split("=")[0].split()[-1]
    return word.replace("x_2", "x₂").replace("x_c", "xc")


def signals(ctx: ReportContext) -> list[Signal]:
    """Position, deflection and voltage demand of the lab's tracking setup, for the figures."""
    _, typed = study(ctx)
    setup = typed.start.stage.setup
    specs = ctx.results["simulation"]["specs"]
    pos, defl = setup.position, setup.deflection
    return [Signal(pos.signal, f"{_short(pos.label)} ({pos.unit})", pos.scale),
            Signal(defl.signal, f"{_short(defl.label)} ({defl.unit})", defl.scale,
                   specs.get("deflection", {}).get("limit")),
            Signal("voltage_demand", "Vm demand (V)", 1.0,
                   specs.get("voltage", {}).get("limit"))]


def designs_figure(ctx: ReportContext, *, caption: str) -> int | None:
    """The study's designs simulated, overlaid (start, Bryson, tuned, implemented)."""
    d, typed = study(ctx)
    if typed is None:
        return None
    runs = [(typed.start.label, typed.start.stage.run)]
    if typed.bryson is not None:
        runs.append(("Bryson's rule", typed.bryson.stage.run))
    if typed.tuning is not None:
        runs.append(("tuned one knob at a time", typed.tuning.result.stage.run))
    runs.append((typed.implemented.label, typed.implemented.stage.run))
    return ctx.figure("designs", _designs_figure(runs, signals(ctx),
                                                 title="The designs of the study, simulated"),
                      caption=caption, alt="simulated responses of the designs")


def variation_figure(ctx: ReportContext, *, caption: str) -> int | None:
    """Small multiples of the one-at-a-time variations."""
    d, typed = study(ctx)
    if typed is None or not typed.variations:
        return None
    base = typed.implemented if typed.variation_base == typed.implemented.label else \
        typed.start
    columns: dict[str, list] = {}
    for v in typed.variations:
        col = columns.setdefault(v.knob, [SYMBOLS.get(v.knob, v.knob), None, None])
        col[1 if v.direction == "up" else 2] = v.case.stage.run
    rows = signals(ctx)[:2]  # the voltage is in the table; two rows keep it light
    return ctx.figure("one_knob_at_a_time", _variation_figure(
        base.stage.run, [tuple(c) for c in columns.values()], rows,
        title=f"One knob at a time from {base.label}", up_label="knob raised",
        down_label="knob lowered"), caption=caption, alt="one knob at a time")


def bryson_to_designs(ctx: ReportContext, *, deflection: str, bryson_caption: str,
                      tuning_caption: str, figure_caption: str) -> None:
    """Bryson's rule and the weights it gives, the tuning from them one weight at a time,
    then every design of the study as a table and as a figure.

    ``deflection`` names the deflection's column (``"|α|"``); the captions are those of
    :func:`bryson_table`, :func:`tuning_table` and :func:`designs_figure`.
    """
    ctx.report.equation(eq.BRYSON[0])
    bryson_table(ctx, caption=bryson_caption)
    tuning_table(ctx, deflection=deflection, caption=tuning_caption)
    designs_table(ctx, deflection=deflection, caption=DESIGNS_CAPTION)
    designs_figure(ctx, caption=figure_caption)
