"""The control-design part of the link's report (workbook 000 sec. 3, lab 003 Part B).

Specifications, pre-lab questions, procedure, results (the design study, the
simulation, the rig, the re-tuned run, partial-state feedback, Table 2), analysis and
conclusions.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlab.report import design_work as dw
from flexlab.report import equations as eq
from flexlab.report.rotary_designs import estimates_table, link_tuning_section
from flexlab.report.rotary_sections import (
    overlay,
    partial_state_analysis,
    stage_caption,
    tracking_results,
)
from flexlab.report.sections import ReportContext
from flexlab.report.text import as_number, fixed, poles_text
from flexlab.report.text import table_value as _num
from flexlab.report.workbook import answer, question, specifications_list, steps

__all__ = ["control_section", "effects", "gain_trends"]

ALPHA = "link angle α (deg)"


def gain_trends(d: Mapping[str, Any], states: list[str]) -> list[str]:
    """One sentence per knob raised: which gain moved most, and what the response did."""
    base = d["start"]
    k0 = np.asarray(base["K"], float)
    out = []
    for v in d["variations"]:
        if v["direction"] != "up":
            continue
        k = np.asarray(v["K"], float)
        ratio = np.abs(k) / np.maximum(np.abs(k0), 1e-12)
        i = int(np.argmax(np.abs(np.log(np.maximum(ratio, 1e-12)))))
        name = dw.SYMBOLS.get(v["knob"], v["knob"])
        gain = dw.SYMBOLS.get(states[i], states[i])
        e0 = abs(as_number(base["steady_state_error_deg"]))
        e1 = abs(as_number(v["steady_state_error_deg"]))
        out.append(f"{name} × 10 changes k_{gain} most (from {k0[i]:.3g} to {k[i]:.3g}); the "
                   f"error left at the end of each step goes from {e0:.2f} to {e1:.2f} deg and "
                   f"the largest |α| from {base['max_abs_deflection_deg']:.2f} to "
                   f"{v['max_abs_deflection_deg']:.2f} deg")
    return out


#: What each knob of the link weighs, for people.
WEIGHS = {"q1": "q1 (the servo angle)", "q2": "q2 (the deflection)",
          "q3": "q3 (the servo's speed)", "q4": "q4 (the link's rate)", "r": "R (the voltage)"}


def effects(d: Mapping[str, Any]) -> list[str]:
    """What raising each knob ten-fold did to the response, from the study's numbers.

    Examples
    --------
    >>> base = {"steady_state_error_deg": 10.0, "max_abs_deflection_deg": 1.0,
    ...         "max_abs_voltage_V": 0.5}
    >>> up = {"knob": "q1", "direction": "up", "steady_state_error_deg": 2.0,
    ...       "max_abs_deflection_deg": 2.0, "max_abs_voltage_V": 1.5}
    >>> print(effects({"start": base, "variations": [up]})[0])  # doctest: +NORMALIZE_WHITESPACE
    q1 (the servo angle) brings θ closer to each level (error 10.0 → 2.0 deg), with more
    swing (|α|max 1.00 → 2.00 deg) and more voltage (|Vm|max 0.50 → 1.50 V)
    """
    base, out = d["start"], []

    def change(key, a, b, more, less, unit, digits):
        if abs(b - a) <= 0.05 * max(abs(a), 1e-9):
            return None
        return f"{more if b > a else less} ({key} {a:.{digits}f} → {b:.{digits}f} {unit})"

    e0 = abs(as_number(base["steady_state_error_deg"]))
    for v in d["variations"]:
        if v["direction"] != "up":
            continue
        e1 = abs(as_number(v["steady_state_error_deg"]))
        lead = ("leaves θ about where it was" if abs(e1 - e0) <= 0.05 * max(e0, 1e-9) else
                f"brings θ closer to each level (error {e0:.1f} → {e1:.1f} deg)" if e1 < e0
                else f"leaves θ further from each level (error {e0:.1f} → {e1:.1f} deg)")
        rest = [c for c in (
            change("|α|max", base["max_abs_deflection_deg"], v["max_abs_deflection_deg"],
                   "more swing", "less swing", "deg", 2),
            change("|Vm|max", base["max_abs_voltage_V"], v["max_abs_voltage_V"],
                   "more voltage", "less voltage", "V", 2)) if c]
        out.append(f"{WEIGHS.get(v['knob'], v['knob'])} {lead}"
                   + (", with " + " and ".join(rest) if rest else ""))
    return out


def _prelab(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    d, _ = dw.study(ctx)
    rep.heading("Pre-lab questions (sec. 3.3)", 3)
    question(rep, "Question 1.", "Is the system stable, marginally stable or unstable, and "
             "does that match how the rig behaves?")
    answer(rep, f"The open-loop poles are {poles_text(r['model']['open_loop_poles'])} rad/s: "
           f"{r['model']['stability']}, with one pole at the origin. It matches the rig: "
           "after a voltage pulse the servo stays at a new angle instead of returning, and the "
           "link's swing dies out only slowly (ζ = "
           f"{r['identification']['damping_ratio']:.4f}).")
    question(rep, "Question 2.", "With Q = diag(q1, q2, q3, q4) and a scalar R, expand the "
             "cost function.")
    rep.equation(eq.lqr_cost_expanded((r"\theta", r"\alpha", r"\dot{\theta}", r"\dot{\alpha}")))
    question(rep, "Question 3.", "How does increasing a diagonal element q_i affect the gain "
             "K = [k1 k2 k3 k4]?")
    text = ("Raising q_i makes the deviation of state i cost more, so the optimal control "
            "works harder on it: mostly k_i grows. The states are coupled, so the other gains "
            "move too.")
    if d is not None:
        text += " In this run's study (from Q = I, R = 1): " + "; ".join(
            gain_trends(d, r["model"]["states"])) + "."
    answer(rep, text)
    question(rep, "Question 4.", "What does increasing R do to the gain K?")
    if d is not None:
        up = next((v for v in d["variations"] if v["knob"] == "r" and v["direction"] == "up"),
                  None)
        if up is not None:
            answer(rep, "Raising R makes the voltage cost more, so every gain shrinks and the "
                   f"response slows: R × 10 turns K = {dw.gain_text(d['start'], 3)} into "
                   f"{dw.gain_text(up, 3)}, and the largest |Vm| falls from "
                   f"{d['start']['max_abs_voltage_V']:.2f} to {up['max_abs_voltage_V']:.2f} V.")


def _procedure(ctx: ReportContext) -> None:
    rep = ctx.report
    rep.heading("Procedure", 3)
    rep.paragraph("Simulation (sec. 3.4.1): the goal is a gain that meets the specifications "
                  "on the model before it runs on the rig.")
    steps(rep, ["Start from Q = I, R = 1 and simulate the closed loop on the identified model "
                "(steps 1-3).",
                "Vary each q_i, and R, ten times up and down from there, one at a time, and "
                "note the gain and the response (step 4).",
                "Find Q and R that meet the specifications (step 5): Bryson's rule with lab "
                "003's largest excursions gives a first design, then one weight at a time is "
                "changed until every specification holds with 5 % to spare. flexlab's own "
                "tuner searches the weights too; its design is the one the rig runs by "
                "default.",
                "Simulate the chosen design, plot θ, α and Vm, and measure ts, PO, |α|max "
                "(steps 6-7)."])
    rep.paragraph("Implementation (sec. 3.4.2) and partial-state feedback (sec. 3.4.3): the "
                  "goal is to check the design on the rig.")
    steps(rep, ["Run the gain on the rig with full-state feedback and measure (steps 5-8).",
                "If a specification is missed, tune the weights again and run the new gain "
                "(steps 9-12).",
                "Run the same gain with the α and α̇ gains set to zero (partial-state "
                "feedback) and compare (sec. 3.4.3)."])


def _simulation_results(ctx: ReportContext) -> None:
    rep = ctx.report
    rep.heading("Control simulation (sec. 3.4.1)", 4)
    rep.paragraph("The LQR minimizes the cost below; its gain solves the algebraic Riccati "
                  "equation, and the lab applies it around the reference state x_d = [θ_d, 0, "
                  "0, 0]:")
    for latex in (*eq.LQR_COST, *eq.CONTROL_LAW, *eq.CONTROLLABILITY):
        rep.equation(latex)
    d, typed = dw.study(ctx)
    if d is None:
        return
    dw.start_table(ctx, caption="Steps 1-3: the workbook's starting design Q = I, R = 1 on the "
                   "identified model")
    dw.variation_table(ctx, deflection="|α|", caption="Step 4: each weight ten times up and "
                       "down from Q = I, R = 1 (first row: the start)")
    dw.variation_figure(ctx, caption="Step 4 as small multiples: the first period of the "
                        "simulated response for each weight raised (solid) and lowered (dashed) "
                        "ten-fold, the start in grey.")
    rep.paragraph("Bryson's rule (lab 003, Part B) weights each state and the input by the "
                  "inverse square of the largest value it may take:")
    dw.bryson_to_designs(
        ctx, deflection="|α|", bryson_caption="Bryson's maxima (SI units) and the weights they "
        "give", tuning_caption="Step 5: tuning one weight at a time from Bryson's design (the "
        "worst margin is the smallest share of a limit left over)",
        figure_caption="Steps 3 and 6: the designs of the table above simulated on the "
        "identified model, one line style each; the solid line is the implemented design, the "
        "simulation stage of this run.")
    rep.matrix("K", [d["implemented"]["K"]])


def _rig_results(ctx: ReportContext) -> dict[str, int]:
    rep, r = ctx.report, ctx.results
    rep.heading("Implementation (sec. 3.4.2)", 4)
    tuned = "simulation_design" in r and r["design"].get("rig_tuning")
    nums = {"full_state": _rig_and_model(
        ctx, "full_state", "Step 10: the weights tuned on the rig" if tuned else
        "Step 7: full-state feedback")}
    if tuned:
        on = r["simulation_design"]["on_the_rig"]
        rep.paragraph(
            "Steps 7-8: the simulation's design on the rig settles in "
            f"{fixed(on['settling_time_s'])} s with {fixed(on['overshoot_percent'])} % overshoot "
            f"and |α|max {fixed(on['max_abs_deflection_deg'])} deg; steps 9-11: q3 is tuned "
            "again on the rig, trial by trial (the table below), and the chosen weights run "
            f"once more as the full-state stage (Figure {nums['full_state']}).")
        link_tuning_section(ctx, "Re-tuning on the rig (steps 9-11)", level=5)
    d, _ = dw.study(ctx)
    retune = (d or {}).get("retune")
    if retune is not None:
        rep.paragraph(f"Steps 9-12: {retune['reason']}.")
        if "full_state_retuned" in r:
            t = retune["tuning"]
            lim = ", ".join(f"{k.replace('_', ' ')} ≤ {v:.3g}"
                            for k, v in retune["tightened_limits"].items())
            rep.paragraph(f"The limits aimed at in simulation: {lim}; the re-tuned weights: "
                          f"{dw.weights_text(t['result'])}, K = {dw.gain_text(t['result'])}.")
            nums.update(tracking_results(ctx, {"full_state_retuned": "Step 10: the re-tuned "
                                               "gain on the rig"}, alpha_label=ALPHA))
    est = r.get("estimation", {})
    rows = [(f"{est['estimator']} (this run's)" if key == "full_state"
             else key[len("full_state_"):].replace("_", " "),
             {**(r[key] if key == "full_state" else est[key]), "voltage_ripple_rms_V": value})
            for key, value in est.get("voltage_ripple_rms_V", {}).items()]
    estimates_table(ctx, "State estimates compared", rows, level=5, note=(
        "The filtered derivative of α̇ at 5 Hz, which the strain gauge's second bending mode "
        "needs, lags the link mode; the Kalman filter of the identified model estimates both "
        "rates from both angles and the applied voltage, with the quantization and gauge "
        "noise in its design."))
    rep.heading("Partial-state feedback (sec. 3.4.3)", 4)
    nums["partial_state"] = _rig_and_model(ctx, "partial_state",
                                           "Step 6: partial-state feedback")
    _table2(ctx)
    return nums


def _rig_and_model(ctx: ReportContext, stage: str, title: str) -> int:
    """A rig run (solid) with the model simulated from its initial state (dashed, lab 003
    C.2), so that one figure serves both workbooks; section 4.5 refers to it."""
    s = ctx.results[stage]
    sim = ctx.runs.get(f"simulation_from_measured_{stage}", ctx.runs["simulation"])
    caption = (f"{title}: the rig (solid) and the model simulated from the rig's initial "
               f"state with the same gain (dashed), "
               + stage_caption(ctx.results["config"]["amplitude_deg"])(s)
               if not s.get("stop_reason") else f"{title}: {s['stop_reason']}")
    n = overlay(ctx, stage, [("simulation", sim, "#2ca02c"),
                             ("rig", ctx.runs[stage], "#1f77b4")],
                title=f"{title}: rig and model", alpha_label=ALPHA, caption=caption)
    ctx.figures_by_role[f"rig_and_model_{stage}"] = n
    return n


def _table2(ctx: ReportContext) -> None:
    r = ctx.results
    d, _ = dw.study(ctx)

    def weights(design):
        return {"Q_diagonal": np.diag(design["Q"]).tolist(), "R": design["R"][0][0],
                "K": design["K"]}

    rig, sim = weights(r["design"]), weights(r.get("simulation_design", r["design"]))
    blocks = [("LQR simulation", r["simulation"], sim)]
    if "simulation_design" in r:  # the simulation's design on the rig, then q3 re-tuned there
        blocks += [("LQR implementation", r["simulation_design"]["on_the_rig"], sim),
                   ("LQR implementation, re-tuned on the rig", r["full_state"], rig)]
    else:
        blocks.append(("LQR implementation", r["full_state"], rig))
    if "full_state_retuned" in r:
        blocks.append(("LQR implementation, re-tuned", r["full_state_retuned"],
                       d["retune"]["tuning"]["result"]))
    rows = []
    for title, s, case in blocks:
        rows += [[f"<b>{title}</b>", "", "", ""],
                 ["LQR weighting matrix", "Q",
                  f"diag({', '.join(f'{v:.4g}' for v in case['Q_diagonal'])})", ""],
                 ["", "R", f"{case['R']:.4g}", ""],
                 ["LQR gain", "K", f"[{', '.join(f'{k:.4g}' for k in case['K'])}]", ""],
                 ["settling time", "ts", _num(s["settling_time_s"]), "s"],
                 ["percent overshoot", "PO", _num(s["overshoot_percent"]), "%"],
                 ["maximum deflection", "|α|max", _num(s["max_abs_deflection_deg"]), "deg"]]
    ctx.report.table(["description", "symbol", "value", "unit"], rows,
                     caption="Workbook Table 2: control results", raw_cells=True)


def _analysis(ctx: ReportContext, nums: Mapping[str, int]) -> None:
    rep, r = ctx.report, ctx.results
    d, _ = dw.study(ctx)
    rep.heading("Analysis", 3)
    sim, full = r["simulation"], r["full_state"]
    same = r["simulation_design"]["on_the_rig"] if "simulation_design" in r else full
    slower = as_number(same["settling_time_s"]) > as_number(sim["settling_time_s"])
    swings = same["max_abs_deflection_deg"] > sim["max_abs_deflection_deg"]
    rep.paragraph(
        f"Settling time and overshoot (steps 7, 8 and 11) are measured on every step of the "
        f"square wave against the commanded level, with a {sim['settling_band_percent']:g} % "
        "band, and the worst step counts (Appendix A). Simulated: ts = "
        f"{fixed(sim['settling_time_s'])} s, PO = {fixed(sim['overshoot_percent'])} %, |α|max "
        f"= {fixed(sim['max_abs_deflection_deg'])} deg; the same design on the rig: ts = "
        f"{fixed(same['settling_time_s'])} s, PO = {fixed(same['overshoot_percent'])} %, "
        f"|α|max = {fixed(same['max_abs_deflection_deg'])} deg. The rig is "
        f"{'slower' if slower else 'no slower'} and swings the link "
        f"{'more' if swings else 'no more'}: its friction is partly Coulomb friction, and its "
        "link has bending modes the model lacks."
        + (f" With q3 tuned on the rig (step 11): ts = {fixed(full['settling_time_s'])} s, PO = "
           f"{fixed(full['overshoot_percent'])} %, |α|max = "
           f"{fixed(full['max_abs_deflection_deg'])} deg (Figure {nums.get('full_state')})."
           if same is not full else ""))
    if d is not None:
        start, t = d["start"], d.get("tuning")
        rep.paragraph(
            "Step 4, the effect of each weight: with Q = I, R = 1 the gain is small (K = "
            f"{dw.gain_text(start, 3)}) and θ creeps toward each new level, still "
            f"{abs(as_number(start['steady_state_error_deg'])):.1f} deg short at the end of a "
            "step. Ten times more weight on " + "; on ".join(effects(d)) + ".")
        if t:
            res = t["result"]
            rep.paragraph(
                f"Step 5, how Q and R were found: Bryson's rule gives "
                f"{dw.weights_text(d['bryson'])}, which "
                f"{'meets' if d['bryson']['all_specs_pass'] else 'misses'} the "
                f"specifications; {len(t['steps'])} one-at-a-time changes "
                f"({t['designs_simulated']} simulations) led to {dw.weights_text(res)}: "
                f"ts = {res['settling_time_s']:.3f} s, PO = {res['overshoot_percent']:.2f} %, "
                f"|α|max = {res['max_abs_deflection_deg']:.2f} deg, |Vm|max = "
                f"{res['max_abs_voltage_V']:.2f} V ({t['stop_reason']}). The design on the "
                f"rig is {d['implemented']['label']} ({d['implemented']['author']}).")
    partial_state_analysis(ctx, full=(nums.get("full_state"), nums.get("partial_state")),
                           body="link")


def _conclusions(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    rep.heading("Conclusions", 3)
    items = []
    for stage, what in (("simulation", "Step 7, the simulation"),
                        ("full_state", "Step 8, the rig"),
                        ("full_state_retuned", "Step 11, the re-tuned gain on the rig"),
                        ("partial_state", "Sec. 3.4.3, partial-state feedback")):
        if stage not in r:
            continue
        s = r[stage]
        failed = [v["label"].lower() for v in s["specs"].values() if not v["pass"]]
        verdict = "misses " + ", ".join(failed) if failed else "meets every specification"
        items.append(f"{what}: {verdict}.")
    steps(rep, items)


def _limiter(config: Mapping[str, Any]) -> str:
    """How the setpoint is rate limited, in words."""
    if config.get("rate_limit_deg_s") is not None:
        return f" (rate limited to {config['rate_limit_deg_s']:g} deg/s)"
    if config.get("slew_per_s") is not None:
        return (f" (through a rate limiter of {config['slew_per_s']:g} /s on the unit wave, "
                f"{config['slew_per_s'] * config['amplitude_deg']:g} deg/s)")
    return " (no rate limiter)"


def control_section(ctx: ReportContext) -> None:
    """Section 3 of the link's report."""
    rep, r = ctx.report, ctx.results
    rep.heading("Control design (workbook sec. 3)")
    rep.heading("Specifications (sec. 3.1)", 3)
    specifications_list(rep, r["simulation"]["specs"], intro=(
        f"While the servo tracks a ±{r['config']['amplitude_deg']:g} deg, "
        f"{r['config']['frequency_Hz']:g} Hz square wave{_limiter(r['config'])}:"))
    _prelab(ctx)
    _procedure(ctx)
    rep.heading("Results", 3)
    _simulation_results(ctx)
    nums = _rig_results(ctx)
    _analysis(ctx, nums)
    _conclusions(ctx)
