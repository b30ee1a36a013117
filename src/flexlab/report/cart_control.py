"""The control parts of the linear flexible joint's report (lab 004 sec. 7.3, 7.4 and 9).

The LQR tuning in simulation (the untuned start, the trends of each weight, Bryson's
rule, the tuning, the final design), the implementation on the rig with LQR and LQI
(step 14's simulated and actual x₂ on one plot, step 15's voltage, steps 17-19),
disturbance rejection (steps 20-21), and the knowledge test answered from the run.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from flexlab.report import design_work as dw
from flexlab.report import equations as eq
from flexlab.report.sections import ReportContext, tracking_figures
from flexlab.report.text import as_number, fixed, poles_text
from flexlab.report.text import table_value as _num
from flexlab.report.workbook import answer, question, specifications_list, steps

__all__ = ["STAGES", "control_sections", "knowledge_test"]

STAGES = {"simulation": "LQR, simulation on the model", "lqr_rig": "LQR on the rig",
          "lqi_simulation": "LQI, simulation on the model", "lqi_rig": "LQI on the rig"}


def _weights(design: dict) -> str:
    return ", ".join(f"{v:g}" for v in np.diag(design["Q"]))


def _describe(s: dict) -> str:
    return (f"ts = {s['settling_time_s']:.3f} s, PO = {s['overshoot_percent']:.2f} %, "
            f"steady-state error {s['steady_state_error_mm']:.4f} mm, largest |Vm| "
            f"{s['max_abs_voltage_V']:.2f} V.")


def _lqr_simulation(ctx: ReportContext, figure: Callable) -> None:
    rep, r = ctx.report, ctx.results
    d, _ = dw.study(ctx)
    rep.heading("LQR design in simulation (in-lab sec. 7.3)")
    rep.heading("Procedure", 3)
    specifications_list(rep, r["simulation"]["specs"], intro=(
        f"The specifications (sec. 5), for a ±{r['config']['amplitude_mm']:g} mm, "
        f"{r['config']['frequency_Hz']:g} Hz square wave of the load cart:"))
    steps(rep, ["Start from the tuning dialog's untuned values, Q = diag(0, 1, 0, 0), R = "
                "0.5, and simulate (step 7).",
                "Raise and lower each of Q(1,1) ... Q(4,4) and R(1,1) and note the trend of "
                "the two carts and the voltage (step 8).",
                "Tune until the specifications are met with Vm inside ±10 V (step 9): Bryson's "
                "rule gives a first design, then one weight at a time is changed.",
                "Note the final gain and weights, and compare the closed-loop poles with the "
                "open-loop ones (step 9)."])
    rep.heading("Results", 3)
    for latex in eq.LQR_COST:
        rep.equation(latex)
    if d is not None:
        dw.start_table(ctx, caption="Step 7: the untuned start Q = diag(0, 1, 0, 0), R = 0.5 "
                       "on the identified model")
        dw.trends_table(ctx, knobs=["Q(1,1)", "Q(2,2)", "Q(3,3)", "Q(4,4)", "R(1,1)"],
                        caption="Step 8: the tuning trends, each weight ten times up and down "
                        "from the weights the lab runs (a zero weight raised to 1)")
        dw.variation_figure(ctx, caption="Step 8 as small multiples: the first period of the "
                            "simulated response with each weight raised (solid) and lowered "
                            "(dashed) ten-fold, the base design in grey.")
        dw.bryson_to_designs(
            ctx, deflection="|dx|", bryson_caption="Bryson's maxima (flexlab's choice: lab 004 "
            "gives none) and the weights they give", tuning_caption="Step 9: tuning one weight "
            "at a time from Bryson's design", figure_caption="Step 9 d: the designs of the table "
            "above, simulated on the identified model; the solid line is the final LQR, the "
            "simulation stage of this run.")
    des = r["design"]
    rep.matrix("K", [des["K"]])
    rep.heading("Analysis", 3)
    rep.paragraph(
        f"Step 9 c: the closed-loop poles of the final LQR are "
        f"{poles_text(des['closed_loop_poles'])} rad/s, against the open-loop "
        f"{poles_text(r['model']['open_loop_poles'])} rad/s: the pole at the origin has moved "
        "into the left half-plane (the controller holds a position) and the spring pair is "
        "much better damped.")
    if d is not None:
        rep.paragraph(
            "Step 8, the trends: raising Q(1,1) or Q(2,2) (the positions) makes the carts "
            "faster and asks for more voltage; raising Q(4,4) (the load cart's speed) damps "
            "the spring and slows the response; raising R(1,1) lowers every gain, slows the "
            "carts and saves voltage. The untuned start barely moves the load cart (ts "
            f"{fixed(d['start']['settling_time_s'])}, final error "
            f"{abs(as_number(d['start']['steady_state_error_mm'])):.1f} mm).")
    rep.heading("Conclusions", 3)
    s = r["simulation"]
    failed = [v["label"].lower() for v in s["specs"].values() if not v["pass"]]
    rep.paragraph("In simulation the final LQR " + ("meets every specification" if not failed
                                                    else "misses " + ", ".join(failed))
                  + f" (step 9 a: {_describe(s)})")


def _step14_figure(ctx: ReportContext, figure: Callable, vlim: float) -> int:
    r = ctx.results
    vmin = float(np.min(ctx.runs["lqi_rig"]["voltage"]))
    vmax = float(np.max(ctx.runs["lqi_rig"]["voltage"]))
    return ctx.figure("lqi_simulated_and_actual", figure(
        [("LQI, simulated", ctx.runs["lqi_simulation"], "#2ca02c"),
         ("LQI, actual (rig)", ctx.runs["lqi_rig"], "#1f77b4")],
        title="Steps 14-15: simulated and actual LQI response", voltage_limit_V=vlim),
        caption="Steps 14-15: the simulated (dashed, on top) and actual (solid) load-cart "
        f"position x₂ with the setpoint, the motorized cart, the spring deflection and the "
        f"motor voltage (on the rig from {vmin:.2f} V to {vmax:.2f} V; limits ±{vlim:g} V). "
        f"Overshoot {r['lqi_simulation']['overshoot_percent']:.1f} % simulated, "
        f"{r['lqi_rig']['overshoot_percent']:.1f} % actual.", alt="simulated and actual x2")


def _implementation(ctx: ReportContext, figure: Callable) -> None:
    rep, r = ctx.report, ctx.results
    vlim = r["simulation"]["specs"]["voltage"]["limit"]
    qi = r["lqi_design"]
    rep.heading("Real-time implementation (in-lab sec. 7.4)")
    rep.heading("Procedure", 3)
    steps(rep, ["Run the final LQR on the rig with the simulation in parallel (steps 1-9); "
                "look for a steady-state error (step 10).",
                "Add the integral of the load cart's error, x_d − x₂ (LQI; steps 11-13), and "
                "run it (steps 14-15).",
                "Note PO, ts, e_ss, Vm and the final weights and gains (steps 17-18); compare "
                "simulation and rig (step 19).",
                "With a zero setpoint, push the load cart and watch both controllers bring it "
                "back (steps 20-21)."])
    rep.heading("Results", 3)
    nums = tracking_figures(ctx, {"lqr_rig": "Steps 7-10: " + STAGES["lqr_rig"]},
                            lambda run, title: figure([("LQR, rig", run, "#1f77b4")],
                                                      title=title, voltage_limit_V=vlim),
                            _describe)
    rep.paragraph("The LQI adds the integral of the load cart's error as a fifth state; its "
                  "weight q5 sets Ki (lab step 13's slider, here from the weights):")
    for latex in eq.LQI:
        rep.equation(latex)
    rep.paragraph(f"Q = diag({_weights(qi)}), R = {qi['R'][0][0]:g}: K = "
                  f"[{', '.join(f'{k:.4g}' for k in qi['K'])}], Ki = {qi['Ki']:.4g} V/(m s); "
                  f"integrator: {qi['integrator_rule']}"
                  + ("" if qi["workbook_integrator"] else f" ({qi['deviation']})") + ".")
    n14 = _step14_figure(ctx, figure, vlim)
    ncmp = ctx.figure("lqr_vs_lqi", figure(
        [("LQR, rig", ctx.runs["lqr_rig"], "#ff7f0e"),
         ("LQI, rig", ctx.runs["lqi_rig"], "#1f77b4")],
        title="LQR and LQI on the rig", voltage_limit_V=vlim),
        caption="The same square wave with LQR (solid) and with LQI (dash-dotted) on the rig.",
        alt="LQR vs LQI")
    rows = []
    for title, stage, design in (("LQR", "lqr_rig", r["design"]), ("LQI", "lqi_rig", qi)):
        s, volts = r[stage], ctx.runs[stage]["voltage"]
        rows += [[f"<b>{title}</b>", "", ""],
                 ["weights", f"Q = diag({_weights(design)}), R = {design['R'][0][0]:g}", ""],
                 ["gain", f"K = [{', '.join(f'{k:.4g}' for k in design['K'])}]"
                  + (f", Ki = {design['Ki']:.4g}" if "Ki" in design else ""), ""],
                 ["percent overshoot PO", _num(s["overshoot_percent"]), "%"],
                 ["settling time ts (5 %)", _num(s["settling_time_s"]), "s"],
                 ["steady-state error e_ss", _num(s["steady_state_error_mm"]), "mm"],
                 ["Vm min / max", f"{float(np.min(volts)):.2f} / {float(np.max(volts)):.2f}",
                  "V"]]
    rep.table(["quantity", "value", "unit"], rows, raw_cells=True,
              caption="Steps 17-18: final results on the rig")
    dist = r["disturbance"]
    nd = ctx.figure("disturbance", figure(
        [("LQR", ctx.runs["disturbance_lqr"], "#ff7f0e"),
         ("LQI", ctx.runs["disturbance_lqi"], "#1f77b4")],
        title=f"A {dist['lqr']['force_N']:g} N, {dist['lqr']['pulse_width_s']:g} s push on the "
              "load cart at zero setpoint", voltage_limit_V=vlim, setpoint=False),
        caption="Steps 20-21: zero setpoint; a force pulse on the load cart (the finger of step "
        f"21) from {dist['lqr']['pulse_start_s']:g} s.", alt="disturbance")
    rep.table(["controller", "peak |x_2| (mm)", "peak |x_c| (mm)", "recovery (s)",
               "residual x_2 (mm)", "|Vm| max (V)"],
              [[k.upper(), _num(v["peak_displacement_mm"]), _num(v["peak_motor_cart_mm"]),
                _num(v["recovery_time_s"]), _num(v["residual_error_mm"]),
                _num(v["max_abs_voltage_V"])] for k, v in dist.items()],
              caption=f"Steps 20-21 (Figure {nd}); {dist['lqr']['recovery_rule']}; the "
              "residual is the mean of the last 0.5 s")
    _implementation_analysis(ctx, nums.get("lqr_rig"), n14, ncmp)


def _implementation_analysis(ctx: ReportContext, n_lqr, n14, ncmp) -> None:
    rep, r = ctx.report, ctx.results
    lq, li, ls, ss = r["lqr_rig"], r["lqi_rig"], r["lqi_simulation"], r["simulation"]
    count = r["simulation"]["specs"]["steady_state_error"]["limit"]
    rep.heading("Analysis", 3)
    rep.paragraph(
        f"Step 10 (Figure {n_lqr}): with LQR the load cart stops "
        f"{abs(lq['steady_state_error_mm']):.4f} mm from the setpoint in the worst step "
        f"(one encoder count is {count:.4f} mm), while the simulation has "
        f"{abs(ss['steady_state_error_mm']):.2e} mm. The model is of type 1 and has no "
        "friction; on the rig the motorized cart sticks as soon as the controller's force "
        "falls inside its Coulomb friction band, and no tuning of Q and R removes that "
        "offset, since the force that remains is proportional to the error. An integrator on "
        f"x₂'s error keeps raising the force until the cart breaks away: with LQI the worst "
        f"error is {abs(li['steady_state_error_mm']):.4f} mm (Figure {ncmp}).")
    rep.paragraph(
        f"Step 19 (Figure {n14}): the actual load cart follows the simulated one closely "
        f"(ts {li['settling_time_s']:.3f} s against {ls['settling_time_s']:.3f} s, PO "
        f"{li['overshoot_percent']:.1f} % against {ls['overshoot_percent']:.1f} %); the "
        "motorized cart on the rig moves in small jerks where the simulated one glides, "
        "because of its friction and the encoder's counts. The plain integrator charges "
        "during each 40 mm edge of the square wave, which is why both overshoot: the "
        "discrepancies come from the rig's Coulomb friction, the masses and friction "
        "assumed in the model, and the quantized encoders.")


def control_sections(ctx: ReportContext, figure: Callable) -> None:
    """Sections 7.3 and 7.4 of lab 004."""
    _lqr_simulation(ctx, figure)
    _implementation(ctx, figure)
    rep, r = ctx.report, ctx.results
    rep.heading("Conclusions", 3)
    items = []
    for stage, title in STAGES.items():
        failed = [v["label"].lower() for v in r[stage]["specs"].values() if not v["pass"]]
        items.append(f"{title}: " + ("misses " + ", ".join(failed) if failed else
                                     "meets every specification") + ".")
    steps(rep, items)


def knowledge_test(ctx: ReportContext) -> None:
    """Lab 004 sec. 9, answered where this run's numbers answer it."""
    rep, r = ctx.report, ctx.results
    ident, des, qi = r["identification"], r["design"], r["lqi_design"]
    d, _ = dw.study(ctx)
    rep.heading("Knowledge test (sec. 9)")
    qa = [
        ("1.", "The difference between obtaining the ABCD matrices of linear and nonlinear "
               "systems.",
         "A linear system's equations already are x' = Ax + Bu; a nonlinear one must first "
         "be linearized about an operating point (the Jacobians of its equations there), and "
         "the matrices hold only near that point. The carts, without Coulomb friction, are "
         "linear as they stand."),
        ("2.", "What is system identification, and which part of this experiment was it?",
         "Estimating a model's parameters from measured data: here Ks and Beq2 from the load "
         f"cart's free response (Ks = {ident['stiffness_N_per_m']:.2f} N/m, Beq2 = "
         f"{ident['damping_Ns_per_m']:.3f} N s/m). It is used wherever a model must match a "
         "real plant: a motor's constants, a vehicle's tyres, a building's modes."),
        ("3.", "The procedure to determine Ks and Beq2.",
         f"Clamp the motorized cart, release the load cart from a compressed spring, read the "
         f"first two positive peaks (p1 = {ident['p1_mm']:.3f} mm, p2 = {ident['p2_mm']:.3f} "
         f"mm) and the period (T = {ident['period_s']:.4f} s); ζ from ln(p1/p2), ω_n from T "
         "and ζ, then Ks = Mc2 ω_n² and Beq2 = 2ζω_n Mc2 (section 3)."),
        ("4.", "The cost function J of the LQR designed here.",
         f"J = ∫ (x'Qx + R Vm²) dt with Q = diag({_weights(des)}) and R = "
         f"{des['R'][0][0]:g} for x = [x_c, x_2, ẋ_c, ẋ_2]."),
        ("5.", "What does increasing R mean?", _r_answer(d)),
        ("6.", "What does increasing one diagonal element of Q relative to the others mean?",
         "That state's deviation costs more, so the controller drives it to zero faster at "
         "the expense of the others and of the voltage (the trends table of section 4 shows "
         "it for each weight)."),
        ("7.", "The size of R for 4 states, 3 outputs and 2 inputs.",
         "R weights the inputs: 2 × 2."),
        ("8.", "The size of Q for that system.", "Q weights the states: 4 × 4."),
        ("9.", "The aim of LQR design, its steps and formulation.",
         "To find the state-feedback gain that minimizes J, a trade-off between how fast the "
         "states return to zero and how much input it takes. Steps: a linear model, weights "
         "Q ≥ 0 and R > 0 (e.g. Bryson's rule), the Riccati equation A'P + PA − PBR⁻¹B'P + Q "
         "= 0, K = R⁻¹B'P, a simulation, and tuning."),
        ("10.", "What is LQI control, and why is it used?",
         "LQR on the model augmented with the integral of the tracked output's error, so that "
         "the gain includes Ki: it removes the steady-state error that friction or a constant "
         f"disturbance leaves. Here Ki = {qi['Ki']:.4g} V/(m s) brings the worst error from "
         f"{abs(r['lqr_rig']['steady_state_error_mm']):.4f} mm (LQR) to "
         f"{abs(r['lqi_rig']['steady_state_error_mm']):.4f} mm on the rig."),
    ]
    for label, text, ans in qa:
        question(rep, f"Question {label}", text)
        answer(rep, ans)


def _r_answer(d) -> str:
    text = ("The voltage costs more, so the controller uses less of it: every gain is "
            "smaller and the response slower.")
    if d is None:
        return text
    up = next((v for v in d["variations"] if v["knob"] == "r" and v["direction"] == "up"), None)
    if up is None:
        return text
    base = d["implemented"]
    return text + (f" In the trends table R × 10 takes |Vm|max from "
                   f"{base['max_abs_voltage_V']:.2f} to {up['max_abs_voltage_V']:.2f} V and ts "
                   f"from {base['settling_time_s']:.3f} to {up['settling_time_s']:.3f} s.")
