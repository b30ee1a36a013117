"""The report of the Linear Flexible Joint lab: the lab's tables and x_c, x_2, dx, V_m figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexlab.plotting.figures import Trace, stacked_figure
from flexlab.report.html import Report
from flexlab.report.sections import (
    ReportContext,
    method_notes,
    parameters_table,
    rig_note,
    settings_table,
    spec_check_table,
    summary_table,
    tracking_figures,
)
from flexlab.report.text import fixed, matrix_mathml
from flexlab.report.text import poles_text as _poles
from flexlab.report.text import table_value as _num
from flexlab.runs import Run

STAGES = {"simulation": "LQR, simulation on the model", "lqr_rig": "LQR on the rig",
           "lqi_simulation": "LQI, simulation on the model", "lqi_rig": "LQI on the rig"}
_MM = 1e3








def free_response_figure(run: Run, ident: dict) -> Figure:
    """The load-cart free response with the two peaks used."""
    t = run.time
    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, run["x_2"] * _MM, color="#1f77b4", lw=1.0, label="load cart $x_2$ (encoder)")
    off = ident["offset_m"]
    ax.plot(ident["peak_times_s"], [off * _MM + ident["p1_mm"], off * _MM + ident["p2_mm"]], "v",
            color="#d62728", ms=7, label="first two positive peaks p1, p2")
    ax.axhline(off * _MM, color="0.45", ls=":", lw=0.9, label="rest position")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("load cart position $x_2$ (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"Free response, motorized cart clamped: T = {ident['period_s']:.4f} s, "
                 f"ζ = {ident['damping_ratio']:.4f}", fontsize=10)
    return fig


def cart_figure(runs: list[tuple[str, Run, str]], *, title: str, voltage_limit_V: float,
                setpoint: bool = True) -> Figure:
    """x_2 (with the setpoint), x_c, dx = x_2 - x_c and V_m, one or more runs overlaid."""
    first = runs[0][1]
    x2 = ([Trace(first.time, first["x_d"] * _MM, "setpoint x_d", "#555555", "--", 1.0)]
          if setpoint else [])
    xc, dx, vm = [], [], []
    for label, run, color in runs:
        x2.append(Trace(run.time, run["x_2"] * _MM, label, color))
        xc.append(Trace(run.time, run["x_c"] * _MM, label, color, width=1.0))
        dx.append(Trace(run.time, run["dx"] * _MM, label, color, width=1.0))
        vm.append(Trace(run.time, run["voltage"], label, color, width=1.0))
    return stacked_figure([("load cart $x_2$ (mm)", x2, []), ("cart $x_c$ (mm)", xc, []),
                           ("$dx = x_2 - x_c$ (mm)", dx, []),
                           ("$V_m$ (V)", vm, [voltage_limit_V, -voltage_limit_V])],
                          title=title, height_per_panel=1.8,
                          height_ratios=(1.2, 1.0, 0.8, 0.8))


def identification_section(ctx: ReportContext) -> None:
    """Sec. 2: the clamped free response and Identify(p1, p2, Period)."""
    r, rep = ctx.results, ctx.report
    ident = r["identification"]
    true = r["rig"].get("true_parameters", {})
    rep.heading("2. Ks and Beq2 from the free response")
    n1 = ctx.figure("free_response", free_response_figure(ctx.runs["free_oscillation"], ident),
                    caption="The load cart released from a compressed spring with the motorized "
                    "cart clamped. Triangles: the first two positive peaks p1 and p2.",
                    alt="free response")
    rows = [["first positive peak p1", ident["p1_mm"], "mm"],
            ["second positive peak p2", ident["p2_mm"], "mm"],
            ["period T (between the peaks)", ident["period_s"], "s"],
            ["damping ratio ζ from ln(p1/p2)", ident["damping_ratio"], "-"],
            ["damped frequency ω_d = 2π/T", ident["damped_frequency_rad_s"], "rad/s"],
            ["natural frequency ω_n = ω_d/√(1-ζ²)", ident["natural_frequency_rad_s"], "rad/s"],
            ["load cart mass Mc2", ident["mass_kg"], "kg"],
            ["Ks = Mc2 ω_n²", ident["stiffness_N_per_m"], "N/m"],
            ["Beq2 = 2 ζ ω_n Mc2", ident["damping_Ns_per_m"], "N s/m"]]
    if "Ks" in true:
        rows += [["virtual rig's true Ks (for checking)", true["Ks"], "N/m"],
                 ["identification error in Ks",
                  100 * (ident["stiffness_N_per_m"] / true["Ks"] - 1), "%"],
                 ["virtual rig's true Beq2", true["Beq2"], "N s/m"]]
    rep.table(["quantity", "value", "unit"], rows,
              caption=f"Identify(p1, p2, Period) on the record of Figure {n1}")
    rep.paragraph("ζ = 1/√(1 + (2π/δ)²) with δ = ln(p1/p2), the log decrement over one period. "
                  "Coulomb friction on the load cart makes the peaks fall faster than viscous "
                  "damping alone, so Beq2 comes out somewhat higher than the twin's viscous "
                  "coefficient; Ks depends on the period and is hardly affected.")


def model_section(ctx: ReportContext) -> None:
    """Sec. 3: the two-cart model, stability, type and observability (assignment 2)."""
    r, rep = ctx.results, ctx.report
    model, used = r["model"], r["parameters"]["used"]
    rep.heading("3. Linear model")
    rep.paragraph("Generalized coordinates x_c and x_2; T = ½ Mc ẋ_c² + ½ Mc2 ẋ_2², "
                  "V = ½ Ks (x_2 - x_c)², Q_xc = F_c - Beq ẋ_c, Q_x2 = -Beq2 ẋ_2, and the force "
                  "of lab eq. 4, F_c = ηg Kg ηm Kt Vm/(Rm r_mp) - ηg Kg² ηm Kt Km ẋ_c/(Rm "
                  f"r_mp²): {model['force_per_volt_N_per_V']:.4f} N/V and "
                  f"{model['back_emf_damping_Ns_per_m']:.3f} N s/m of back-emf damping.")
    obs1, obs2 = model["observability_C1"], model["observability_C2"]
    rep.table(["description", "symbol", "value", "unit"], [
        ["lumped masses", "Mc, Mc2", f"{used['Mc']:.4f}, {used['Mc2']:.4f}", "kg"],
        ["state-space matrix (x = [x_c, x_2, ẋ_c, ẋ_2])", "A",
         matrix_mathml(model['A']), ""],
        ["input matrix (U = Vm)", "B", matrix_mathml(model['B']), ""],
        ["open-loop poles", "OL", _poles(model["open_loop_poles"]), "rad/s"],
        ["stability", "", model["stability"], ""],
        ["type of the system (Vm to x_2)", "", model["system_type"], ""],
        ["observability with C1 = [1 0 0 0]", "", f"rank {obs1['rank']}: "
         f"{'observable' if obs1['observable'] else 'not observable'}", ""],
        ["observability with C2 = [0 0 1 0]", "", f"rank {obs2['rank']}: "
         f"{'observable' if obs2['observable'] else 'not observable'}", ""],
    ], caption="Modelling results (assignment 2)", raw_cells=True)
    rep.paragraph("One pole sits at the origin (the carts' common position integrates their "
                  "speed), so the plant is type 1 and only marginally stable; the lightly damped "
                  "pair is the spring mode. With C1 the positions and speeds can all be "
                  "reconstructed; with C2 (the motorized cart's speed only) the common position "
                  "cannot, so closed-loop position control needs a position sensor.")


def _weights(design: dict) -> str:
    return ", ".join(f"{v:g}" for v in np.diag(design["Q"]))


def design_section(ctx: ReportContext) -> None:
    """Sec. 4: the LQR and LQI designs."""
    d, qi = ctx.results["design"], ctx.results["lqi_design"]
    ctx.report.heading("4. LQR and LQI design")
    ctx.report.paragraph(f"LQR: Q = diag({_weights(d)}), R = {d['R'][0][0]:g}, K = "
                         f"[{', '.join(f'{k:.4g}' for k in d['K'])}], closed-loop poles "
                         f"{_poles(d['closed_loop_poles'])}. Law: {d['control_law']}.")
    ctx.report.paragraph(f"LQI: Q = diag({_weights(qi)}), R = {qi['R'][0][0]:g}, K = "
                         f"[{', '.join(f'{k:.4g}' for k in qi['K'])}], Ki = {qi['Ki']:.4g} "
                         f"V/(m s), closed-loop poles {_poles(qi['closed_loop_poles'])}. Law: "
                         f"{qi['control_law']}; integrator: {qi['integrator_rule']}"
                         + ("" if qi["workbook_integrator"] else f" ({qi['deviation']})")
                         + ".")


def tracking_section(ctx: ReportContext) -> None:
    """Sec. 5: the four tracking stages, the checks, LQR against LQI, steps 17-18."""
    r, rep = ctx.results, ctx.report
    vlim = r["simulation"]["specs"]["voltage"]["limit"]
    rep.heading("5. Tracking the ±20 mm square wave")
    tracking_figures(
        ctx, STAGES,
        lambda run, title: cart_figure([(title, run, "#1f77b4")], title=title,
                                       voltage_limit_V=vlim),
        lambda s: (f"ts = {s['settling_time_s']:.3f} s, PO = {s['overshoot_percent']:.2f} %, "
                   f"steady-state error {s['steady_state_error_mm']:.4f} mm, largest |Vm| "
                   f"{s['max_abs_voltage_V']:.2f} V."))
    spec_check_table(ctx, STAGES)
    cmp_ = ctx.figure("lqr_vs_lqi", cart_figure(
        [("LQR, rig", ctx.runs["lqr_rig"], "#ff7f0e"),
         ("LQI, rig", ctx.runs["lqi_rig"], "#1f77b4")],
        title="LQR and LQI on the rig", voltage_limit_V=vlim),
        caption="The same square wave with LQR and with LQI on the rig.", alt="LQR vs LQI")
    lq, li = r["lqr_rig"], r["lqi_rig"]
    rep.paragraph(
        f"Steady-state error (Figure {cmp_}): with LQR the load cart stops "
        f"{abs(lq['steady_state_error_mm']):.4f} mm from the setpoint in the worst step, "
        f"with LQI {abs(li['steady_state_error_mm']):.4f} mm; one encoder count is "
        f"{r['simulation']['specs']['steady_state_error']['limit']:.4f} mm. The model has no "
        "steady-state error (type 1, and the reference state [x_d, x_d, 0, 0]); on the rig "
        "the motorized cart sticks as soon as the controller's force falls inside the Coulomb "
        "friction band, leaving an offset. The integrator keeps raising the force until the "
        "cart breaks away, and removes it."
        if not (lq.get("stop_reason") or li.get("stop_reason")) else
        "A rig run did not complete; see its figure.")
    rows = []
    for title, stage, design in (("LQR", "lqr_rig", r["design"]), ("LQI", "lqi_rig",
                                                                     r["lqi_design"])):
        s = r[stage]
        volts = ctx.runs[stage]["voltage"]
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
              caption="Lab steps 17-18: final results on the rig")


def disturbance_section(ctx: ReportContext) -> None:
    """Sec. 6: the push on the load cart with LQR and with LQI."""
    r, rep = ctx.results, ctx.report
    vlim = r["simulation"]["specs"]["voltage"]["limit"]
    dist = r["disturbance"]
    rep.heading("6. Disturbance rejection")
    nd = ctx.figure("disturbance", cart_figure(
        [("LQR", ctx.runs["disturbance_lqr"], "#ff7f0e"),
         ("LQI", ctx.runs["disturbance_lqi"], "#1f77b4")],
        title=f"A {dist['lqr']['force_N']:g} N, {dist['lqr']['pulse_width_s']:g} s push on the "
              "load cart at zero setpoint", voltage_limit_V=vlim, setpoint=False),
        caption="Zero setpoint; a force pulse on the load cart (the finger of in-lab step 21) "
        f"from {dist['lqr']['pulse_start_s']:g} s.", alt="disturbance")
    rep.table(["controller", "peak |x_2| (mm)", "peak |x_c| (mm)", "recovery (s)",
               "residual x_2 (mm)", "|Vm| max (V)"],
              [[k.upper(), _num(v["peak_displacement_mm"]), _num(v["peak_motor_cart_mm"]),
                _num(v["recovery_time_s"]), _num(v["residual_error_mm"]),
                _num(v["max_abs_voltage_V"])] for k, v in dist.items()],
              caption=f"Disturbance rejection (Figure {nd}); {dist['lqr']['recovery_rule']}; "
              "the residual is the mean of the last 0.5 s")


def notes_text(results) -> str:
    """How the linear lab's numbers are measured."""
    return (
        "Steps are measured against the commanded level with a 5 % band (lab sec. 5); the "
        "first step, from rest, is listed but not counted. The steady-state error is the "
        "commanded level minus the mean load-cart position over the last 10 % of each step; "
        "'zero' is read as less than one encoder count. The voltage is the controller's "
        "demand before the ±10 V clip, so a design that would saturate fails. "
        + ("The square wave steps in one sample, as the workbook's (no rate limiter). "
           if results["config"]["rate_limit_mm_s"] is None else
           f"Deviation: the square wave is rate limited to "
           f"{fixed(results['config']['rate_limit_mm_s'], 0)} mm/s (the workbook's steps in "
           "one sample). ")
        + "Velocities come from filtered differences of the encoder positions, on the rig "
        "and in simulation alike.")


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a linear lab ``result`` and write its figures to ``figures_dir``."""
    ctx = ReportContext.for_result(result, figures_dir, renderer=renderer,
                                   hide_truth=hide_truth)
    rig_note(ctx, "Positions are shown in millimetres; computations use metres.")
    summary_table(ctx, STAGES, caption="Specifications met (lab sec. 5, +-20 mm square wave at "
                  "0.33 Hz)")
    settings_table(ctx)
    parameters_table(ctx, heading="1. Parameters", notes=(
        "Mc and Mc2 are lumped masses (lab hint 2): Mc = M_cart + M_weight + eta_g Kg² Jm / "
        "r_mp² + M_connector + M_spring/2, Mc2 = M_cart2 + 2 M_weight2 + M_connector + "
        "M_spring/2. [ASSUMED] values are not public (LFJC-E cart, weights, spring): they are "
        "plausible nominal values, and the free response finds the unit's Ks and Beq2.",
        "Sources: [IP02-CFG] IP02 user manual and Quanser configuration values; [LAB004] the "
        "university Single Linear Flexible Joint lab (hints 2 and 3 of assignment 2); "
        "[ASSUMED] chosen for this project. See docs/labs/linear-flexible-joint.md."))
    identification_section(ctx)
    model_section(ctx)
    design_section(ctx)
    tracking_section(ctx)
    disturbance_section(ctx)
    method_notes(ctx, "Method notes", notes_text(ctx.results))
    return ctx.report
