"""The control-design part of the joint's report (workbook 001 sec. 3).

Specifications and desired poles, pre-lab questions (stability, the characteristic
equation, the companion matrices, the dominant poles, the companion gain), procedure,
results (the companion-form steps with T, Tc, Tc⁻¹ and W, the placement study, the
simulation, the rig, partial-state feedback, Table 2), analysis and conclusions.
"""

from __future__ import annotations

import numpy as np

from flexlab.report import design_work as dw
from flexlab.report import equations as eq
from flexlab.report.mathml import matrix_latex
from flexlab.report.rotary_designs import estimates_table, workbook_design_section
from flexlab.report.rotary_sections import (
    overlay,
    partial_state_analysis,
    stage_caption,
    tracking_results,
)
from flexlab.report.sections import ReportContext
from flexlab.report.text import fixed, matrix_mathml, poles_text
from flexlab.report.text import table_value as _num
from flexlab.report.workbook import answer, question, specifications_list, steps

__all__ = ["control_section", "dominant_pair", "polynomial_latex"]

ARM = "arm deflection α (deg)"


def polynomial_latex(c) -> str:
    """``s^4 + 42 s^3 + ...`` from the coefficients, highest power first."""
    n = len(c) - 1
    terms = []
    for i, v in enumerate(c):
        power = n - i
        if v == 0 and power:
            continue
        num = eq.value(abs(v), 5)
        body = ("" if (abs(v) == 1 and power) else num) + (
            f"s^{{{power}}}" if power > 1 else "s" if power == 1 else "")
        terms.append(("-" if v < 0 else "+") + " " + body)
    text = " ".join(terms).lstrip("+ ")
    return text.replace("- ", "-", 1) if text.startswith("- ") else text


def dominant_pair(pairs) -> tuple[float, float]:
    """``(zeta, omega_n)`` of the first complex pole of ``[re, im]`` pairs.

    Examples
    --------
    >>> [round(v, 6) for v in dominant_pair([[-40, 0], [-12, -16], [-12, 16]])]
    [0.6, 20.0]
    """
    p = next(complex(a, b) for a, b in pairs if abs(b) > 1e-9)
    return -p.real / abs(p), abs(p)


def _prelab(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    d, model = r.get("workbook_design", r["design"]), r["model"]
    zeta, wn = dominant_pair(d["desired_poles"])
    extra = sorted((a for a, b in d["desired_poles"] if abs(b) <= 1e-9), reverse=True)
    spec = {"zeta": zeta, "wn_rad_s": wn, "extra_poles": extra}
    rep.heading("Pre-lab questions (sec. 3.3)", 3)
    question(rep, "Question 1.", "Is the system stable, marginally stable or unstable?")
    answer(rep, f"The open-loop poles are {poles_text(model['open_loop_poles'])} rad/s: "
           f"{model['stability']}. One pole sits at the origin, as expected of a servo whose "
           "angle integrates its speed; the rig, pushed by a voltage pulse, stays at a new "
           "angle.")
    question(rep, "Question 2.", "The characteristic equation from the open-loop poles.")
    rep.equation(r"\det(sI - A) = " + polynomial_latex(d["open_loop_polynomial"]))
    question(rep, "Question 3.", "The companion matrices Ā and B̄.")
    rep.equation(r"\bar{A} = " + matrix_latex(d["A_companion"]) + r", \qquad \bar{B} = "
                 + matrix_latex(np.reshape(d["B_companion"], (-1, 1))))
    question(rep, "Question 4.", "The dominant poles from the specifications, the other two at "
             "−30 and −40, and the desired characteristic equation.")
    rep.equation(eq.COMPANION[4])
    wd = spec["wn_rad_s"] * np.sqrt(1 - spec["zeta"] ** 2)
    answer(rep, f"ζ = {spec['zeta']:.4g} and ω_n = {spec['wn_rad_s']:.4g} rad/s give p1,2 = "
           f"{-spec['zeta'] * spec['wn_rad_s']:.4g} ± {wd:.4g}j; with p3 = "
           f"{spec['extra_poles'][0]:g} and p4 = {spec['extra_poles'][1]:g}:")
    rep.equation(r"\Delta_d(s) = " + polynomial_latex(d["characteristic_polynomial"]))
    question(rep, "Question 5.", "The companion gain K̄ that places the poles of Ā − B̄K̄.")
    answer(rep, "Ā − B̄K̄ stays a companion matrix whose last row is −(a_i + k̄_i), so each "
           "k̄_i is the desired coefficient less the open-loop one:")
    rep.equation(r"\bar{K} = " + matrix_latex([d["Kc"]], digits=5))


def _procedure(ctx: ReportContext) -> None:
    rep = ctx.report
    rep.heading("Procedure", 3)
    rep.paragraph("Control design (sec. 3.4.1): the goal is a gain that puts the closed-loop "
                  "poles where the specifications want them.")
    steps(rep, ["Check controllability with the rank of T (step 2).",
                "Form T, the companion matrices and their controllability matrix Tc, its "
                "inverse, and W = T Tc⁻¹ (step 3).",
                "Take the companion gain of the pre-lab, K = K̄ W⁻¹, and check the "
                "closed-loop poles (steps 4-5); compare with a library's pole placement "
                "(step 6).",
                "Move ζ, ω_n and each extra pole alone, and see what each does (a placement "
                "study in simulation; flexlab's addition)."])
    rep.paragraph("Simulation (sec. 3.4.2), implementation (sec. 3.4.3) and partial-state "
                  "feedback (sec. 3.4.4): the goal is to check the design on the model and on "
                  "the rig.")
    steps(rep, ["Simulate the closed loop tracking the square wave; measure ts, PO, |α|max and "
                "|Vm|max (step 4).",
                "Run the gain on the rig with full-state feedback and measure (steps 7-8).",
                "Run it with the α and α̇ gains set to zero and compare (sec. 3.4.4)."])


def _design_results(ctx: ReportContext) -> None:
    rep, d = ctx.report, ctx.results["design"]
    rep.heading("Control design (sec. 3.4.1)", 4)
    rep.paragraph("The companion form and the gain, as workbook 001 sec. 3.2.3-3.2.4 define "
                  "them (x = W x̄):")
    for latex in (*eq.CONTROLLABILITY, *eq.COMPANION[:4]):
        rep.equation(latex)
    rep.matrix("T", d["T"])
    rep.matrix("T_c", d["Tc"])
    rep.matrix("T_c^{-1}", d["Tc_inv"] if "Tc_inv" in d else
               np.linalg.inv(np.asarray(d["Tc"], float)))
    rep.matrix("W", d["W"])
    rep.matrix("K", [d["K"]])
    spec = d["specification"]
    rep.table(["description", "symbol", "value"], [
        ["specification", "ζ, ω_n, p3, p4",
         f"{spec['zeta']:g}, {spec['wn_rad_s']:g} rad/s, "
         f"{', '.join(f'{p:g}' for p in spec['extra_poles'])}"],
        ["desired poles", "DP", poles_text(d["desired_poles"])],
        ["T, Tc, Tc⁻¹, W", "", "the equations above"],
        ["companion gain", "K̄", f"[{', '.join(f'{v:.5g}' for v in d['Kc'])}]"],
        ["control gain", "K", f"[{', '.join(f'{v:.5g}' for v in d['K'])}]"],
        ["closed-loop poles", "CLP", poles_text(d["closed_loop_poles"])],
    ], caption="Steps 3-5: the pole-placement steps", raw_cells=True)
    s, _ = dw.study(ctx)
    if s is None:
        return
    dw.variation_table(ctx, deflection="|α|", caption="The placement study: ζ, ω_n and each "
                       "extra pole moved alone from the workbook's poles (first row)")
    dw.variation_figure(ctx, caption="The placement study as small multiples: the first "
                        "period of the simulated response with each knob raised (solid) and "
                        "lowered (dashed), the workbook's poles in grey.")
    dw.designs_table(ctx, deflection="|α|", caption=dw.DESIGNS_CAPTION)


def _table2(ctx: ReportContext) -> None:
    r = ctx.results
    wb = r.get("workbook_design")
    if wb:
        rows = _table2_rows(wb, (("Simulation", wb.get("simulation")),
                                 ("Implementation (rig, full state)", wb.get("full_state"))))
        ctx.report.table(["description", "symbol", "value", "unit"], rows, raw_cells=True,
                         caption="Workbook Table 2: control results with the workbook's poles")
    d = r["design"]
    if not wb or [round(k, 9) for k in d["K"]] != [round(k, 9) for k in wb["K"]]:
        rows = _table2_rows(d, tuple((title, r[st]) for title, st in (
            ("Simulation", "simulation"), ("Implementation (rig, full state)", "full_state"),
            ("Implementation (rig, partial state)", "partial_state"))))
        ctx.report.table(["description", "symbol", "value", "unit"], rows, raw_cells=True,
                         caption="Workbook Table 2 for the design this run used")


def _table2_rows(d, stages) -> list[list]:
    t2 = [["<b>Pre-lab questions</b>", "", "", ""],
          ["desired poles", "DP", poles_text(d["desired_poles"]), "rad/s"],
          ["companion gain", "K̄", f"[{', '.join(f'{v:.4g}' for v in d['Kc'])}]", ""],
          ["<b>Control design</b>", "", "", ""],
          ["transformation matrix", "W", matrix_mathml(d["W"]), ""],
          ["control gain", "K", f"[{', '.join(f'{v:.4g}' for v in d['K'])}]", ""],
          ["closed-loop poles", "CLP", poles_text(d["closed_loop_poles"]), "rad/s"]]
    for title, s in stages:
        if not s:
            continue
        t2 += [[f"<b>{title}</b>", "", "", ""],
               ["settling time", "ts", _num(s["settling_time_s"]), "s"],
               ["percent overshoot", "PO", _num(s["overshoot_percent"]), "%"],
               ["maximum deflection", "|α|max", _num(s["max_abs_deflection_deg"]), "deg"],
               ["maximum voltage", "|Vm|max", _num(s["max_abs_voltage_V"]), "V"]]
    return t2


def _velocity(ctx: ReportContext) -> None:
    ve = ctx.results.get("velocity_estimation")
    if not ve:
        return
    labels = {"kalman": "Kalman filter of the model", "observer": "high-gain observer",
              "filtered_derivative": "filtered derivative"}
    rows = [(labels[k] + (" (this run's)" if k.replace("observer", "high_gain_observer")
                          == ve.get("estimator", "").replace("-", "_") else ""), ve[k])
            for k in labels if isinstance(ve.get(k), dict) and "settling_time_s" in ve[k]]
    estimates_table(ctx, "State estimates compared", rows, level=4, note=(
        "The observers and filtered derivatives differentiate the encoder angles (bandwidths "
        f"{', '.join(f'{c:.0f}' for c in ve['cutoff_rad_s'])} rad/s); the Kalman filter "
        "estimates the state from both angles and the applied voltage. Fewer quantization "
        "steps reach the motor voltage with the model-based estimate."))


def _analysis(ctx: ReportContext, nums) -> None:
    rep, r = ctx.report, ctx.results
    d, model = r["design"], r["model"]
    rep.heading("Analysis", 3)
    desired = np.array([complex(a, b) for a, b in d["desired_poles"]])
    placed = np.array([complex(a, b) for a, b in d["closed_loop_poles"]])
    err = max(min(abs(p - q) for q in placed) for p in desired)
    rep.paragraph(
        f"Controllability (step 2): T has rank {model['controllability_rank']} of 4, so the "
        f"pair (A, B) is {'controllable' if model['controllable'] else 'not controllable'} and "
        "every pole can be placed. Closed-loop poles (step 5): the eigenvalues of A − BK are "
        f"{poles_text(d['closed_loop_poles'])} rad/s, within {err:.1e} rad/s of the desired "
        "ones. The library command (step 6; here scipy.signal.place_poles, as Matlab's place) "
        f"gives the same gain to {d['reference_relative_difference']:.1e} (relative).")
    sim, full = r["simulation"], r["full_state"]
    rep.paragraph(
        f"Simulation (step 4): ts = {sim['settling_time_s']:.3f} s, PO = "
        f"{sim['overshoot_percent']:.2f} %, |α|max = {sim['max_abs_deflection_deg']:.2f} deg, "
        f"|Vm|max = {sim['max_abs_voltage_V']:.2f} V. On the rig (step 8): ts = "
        f"{full['settling_time_s']:.3f} s, PO = {full['overshoot_percent']:.2f} %, |α|max = "
        f"{full['max_abs_deflection_deg']:.2f} deg, |Vm|max = {full['max_abs_voltage_V']:.2f} "
        f"V (Figure {nums.get('sim_vs_rig')}). The rig's friction, partly Coulomb friction, "
        "makes the differences.")
    s, _ = dw.study(ctx)
    if s is not None:
        by_knob: dict[str, list] = {}
        for v in s["variations"]:
            by_knob.setdefault(v["knob"], []).append(v)
        texts = [f"{dw.SYMBOLS.get(k, k)} " + " or ".join(
            f"{v['change'].split(': ')[1].split(' → ')[1]} gives ts {_fmt(v['settling_time_s'])}"
            f" s, PO {fixed(v['overshoot_percent'], 1)} %, |Vm|max "
            f"{fixed(v['max_abs_voltage_V'], 1)} V" for v in vs) for k, vs in by_knob.items()]
        rep.paragraph("The placement study (against ts " + _fmt(s["start"]["settling_time_s"])
                      + f" s, PO {fixed(s['start']['overshoot_percent'], 1)} % and |Vm|max "
                      f"{fixed(s['start']['max_abs_voltage_V'], 1)} V of the workbook's poles): "
                      + "; ".join(texts) + ". A lower ζ overshoots more; a lower ω_n slows "
                      "the servo; a higher ω_n or faster extra poles ask for more voltage.")
    partial_state_analysis(ctx, full=nums.get("full_vs_partial"), body="arm")


def _fmt(v) -> str:
    return fixed(v, 3)


def _placed(d) -> bool:
    """Whether the closed-loop poles of a placement are where it asked (to 1e-6)."""
    desired = np.array([complex(a, b) for a, b in d["desired_poles"]])
    placed = np.array([complex(a, b) for a, b in d["closed_loop_poles"]])
    return max(min(abs(p - q) for q in placed) for p in desired) < 1e-6 * max(abs(desired))


def _conclusions(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    rep.heading("Conclusions", 3)
    designs = [("the workbook's poles", r["workbook_design"])] if "workbook_design" in r else []
    designs.append(("this run's poles", r["design"]))
    items = [f"Step 5 of sec. 3.4.1: with {name} the closed-loop poles "
             f"{'are' if _placed(d) else 'are not'} at the locations asked for."
             for name, d in designs]
    for stage, what in (("simulation", "Step 4 of sec. 3.4.2, the simulation"),
                        ("full_state", "Step 8 of sec. 3.4.3, full-state feedback on the rig"),
                        ("partial_state", "Step 7 of sec. 3.4.4, partial-state feedback")):
        failed = [v["label"].lower() for v in r[stage]["specs"].values() if not v["pass"]]
        items.append(f"{what}: " + ("misses " + ", ".join(failed) if failed else
                                    "meets every specification") + ".")
    wb = r.get("workbook_design", {})
    for stage, what in (("simulation", "The workbook's poles in simulation"),
                        ("full_state", "The workbook's poles on the rig")):
        if stage in wb:
            failed = [v["label"].lower() for v in wb[stage]["specs"].values()
                      if not v["pass"]]
            items.append(f"{what}: " + ("misses " + ", ".join(failed) if failed else
                                        "meets every specification") + ".")
    steps(rep, items)


def control_section(ctx: ReportContext) -> None:
    """Section 3 of the joint's report."""
    rep, r = ctx.report, ctx.results
    rep.heading("Control design (workbook sec. 3)")
    rep.heading("Specifications (sec. 3.1)", 3)
    spec = r["design"]["specification"]
    wb = r.get("workbook_design", r["design"])
    zeta, wn = dominant_pair(wb["desired_poles"])
    extra = sorted((a for a, b in wb["desired_poles"] if abs(b) <= 1e-9), reverse=True)
    own = (spec["zeta"], spec["wn_rad_s"], tuple(spec["extra_poles"])) != (
        round(zeta, 9), round(wn, 9), tuple(extra))
    specifications_list(rep, r["simulation"]["specs"], intro=(
        f"While the servo tracks a ±{r['config']['amplitude_deg']:g} deg, "
        f"{r['config']['frequency_Hz']:g} Hz square wave (the settling time to "
        f"{r['simulation']['settling_band_percent']:g} % of the final angle), with the "
        f"closed-loop poles at ζ = {zeta:.3g}, ω_n = {wn:.3g} rad/s and "
        f"{', '.join(f'{p:g}' for p in extra)}"
        + (f" (this run places ζ = {spec['zeta']:g}, ω_n = {spec['wn_rad_s']:g} rad/s and "
           f"{', '.join(f'{p:g}' for p in spec['extra_poles'])}: see the settings table; the "
           "workbook's poles run beside them)" if own else "") + ":"))
    _prelab(ctx)
    _procedure(ctx)
    rep.heading("Results", 3)
    _design_results(ctx)
    rep.heading("Simulation (sec. 3.4.2) and implementation (sec. 3.4.3)", 4)
    sim, full = r["simulation"], r["full_state"]
    describe = stage_caption(r["config"]["amplitude_deg"])
    nums = {"sim_vs_rig": overlay(
        ctx, "simulation_and_rig", [("simulation", ctx.runs["simulation"], "#2ca02c"),
                                    ("rig, full-state", ctx.runs["full_state"], "#1f77b4")],
        title="Steps 3 and 7: the placed gain simulated and on the rig", alpha_label=ARM,
        caption="Sec. 3.4.2 step 3, the simulation (dashed, on top): " + describe(sim)
        + " Sec. 3.4.3 step 7, the rig with full-state feedback (solid): " + describe(full))}
    rep.heading("Partial-state feedback (sec. 3.4.4)", 4)
    nums.update(tracking_results(ctx, {"partial_state": "Step 6: partial-state feedback on "
                                       "the rig"}, alpha_label=ARM))
    nums["full_vs_partial"] = overlay(
        ctx, "full_vs_partial", [("full-state", ctx.runs["full_state"], "#1f77b4"),
                                 ("partial-state", ctx.runs["partial_state"], "#ff7f0e")],
        title="Full- and partial-state feedback on the rig", alpha_label=ARM,
        caption="The placed gain with all four states (solid), and with the α and α̇ gains "
        "set to zero (dash-dotted).")
    _velocity(ctx)
    workbook_design_section(ctx, "The workbook's poles on the rig", level=4)
    _table2(ctx)
    _analysis(ctx, nums)
    _conclusions(ctx)
