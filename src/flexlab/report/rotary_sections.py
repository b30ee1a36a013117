"""Report sections the two rotary labs share (workbooks 000 and 001 have the same shape).

The servo and its spring-held body (the link, the joint's arm) have the same model; the
workbooks ask the same pre-lab questions about it, fill the same Table 1, validate the
model the same way and run the same three closed-loop stages.  The functions here take
what differs (the body's inertia symbol, the deflection's label) as arguments.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from flexlab.plotting.figures import overlay_figure, tracking_figure, validation_figure
from flexlab.report import equations as eq
from flexlab.report.sections import ReportContext, tracking_figures
from flexlab.report.text import as_number, fixed, matrix_mathml, poles_text
from flexlab.report.workbook import answer, question, steps

__all__ = ["STAGE_TITLES", "fit_quality", "least_damped", "model_analysis", "worst_fit",
           "model_conclusion", "model_prelab", "modelling_section",
           "partial_state_analysis", "stage_caption", "table1", "tracking_results",
           "validation_analysis", "validation_results"]

#: The tracking stages of the rotary labs and their titles.
STAGE_TITLES = {"simulation": "Simulation on the model",
                "full_state": "Rig, full-state feedback",
                "partial_state": "Rig, partial-state feedback"}


def model_prelab(ctx: ReportContext, *, J: str, body: str) -> None:
    """Pre-lab questions 1-7 of the modelling part, answered (the body's inertia ``J``)."""
    rep, used = ctx.report, ctx.results["parameters"]["used"]
    model = eq.rotary_model(J)
    qa = [("1.", f"Potential energy stored in the {body}'s spring.",
           "The spring stores energy as it twists by α; gravity does no work (the motion is "
           "horizontal):", model[0]),
          ("2.", "Total kinetic energy of the servo and the deflection.",
           f"The servo turns at θ̇ and the {body} at θ̇ + α̇ (α is measured from the servo):",
           model[1]),
          ("3.", "The Lagrangian.", "L = T − V, with the generalized forces of the viscous "
           "friction and the motor torque:", model[2]),
          ("4.", "The first Euler-Lagrange equation, in terms of the torque τ.",
           "With q = [θ, α]:", model[3]),
          ("5.", "The second Euler-Lagrange equation.", "", model[4])]
    rep.equation(eq.EULER_LAGRANGE[0])
    for label, text, ans, latex in qa:
        question(rep, f"Question {label}", text)
        if ans:
            answer(rep, ans)
        if latex:
            rep.equation(latex)
    question(rep, "Question 6.", "The equations of motion θ̈ = f1(...), α̈ = f2(...), with the "
             f"{body}'s viscous damping Bl neglected.")
    answer(rep, "Solving the two equations for the accelerations with Bl = 0:")
    rep.equation(model[5])
    rep.equation(model[6])
    question(rep, "Question 7.", "The linear state-space matrices A and B for x = [θ, α, θ̇, "
             "α̇] (torque input).")
    answer(rep, "Reading the coefficients off the equations of motion:")
    rep.equation(eq.rotary_state_space(J))
    inertia = used.get("Jl", used.get("Jarm"))
    answer(rep, f"With this run's values (Jeq = {used['Jeq']:.4g} kg m², {J.replace('_', '')} "
           f"= {inertia:.4g} kg m², Ks = {used['Ks']:.4g} N m/rad, Beq = {used['Beq']:.4g} N m "
           f"s/rad) the torque-input A has A₃₂ = Ks/Jeq = {used['Ks'] / used['Jeq']:.4g} and "
           f"A₄₂ = −Ks(Jeq + J)/(Jeq J) = "
           f"{-used['Ks'] * (used['Jeq'] + inertia) / (used['Jeq'] * inertia):.4g} s⁻²; the "
           "voltage-input matrices of the lab follow in the analysis.")


def table1(ctx: ReportContext) -> int | None:
    """Workbook Table 1: natural frequency, stiffness, A, B, C, D, open-loop poles."""
    r = ctx.results
    model, ident, used = r["model"], r["identification"], r["parameters"]["used"]
    return ctx.report.table(["description", "symbol", "value", "unit"], [
        ["natural frequency", "ω_n", ident["natural_frequency_rad_s"], "rad/s"],
        ["stiffness", "Ks", used["Ks"], "N m/rad"],
        *[["state-space matrix", k, matrix_mathml(model[k]), ""] for k in "ABCD"],
        ["open-loop poles", "OL", poles_text(model["open_loop_poles"]), "rad/s"],
    ], caption="Workbook Table 1: modelling results", raw_cells=True)


def model_analysis(ctx: ReportContext, *, table: int | None) -> None:
    """The voltage-input model (the setup script's actuator step), its poles, stability
    and controllability."""
    rep, model = ctx.report, ctx.results["model"]
    rep.paragraph("The lab controls the motor voltage, not the torque. With the motor's "
                  "torque (below) substituted, the third and fourth rows of A gain the "
                  "back-emf damping and B is scaled by the motor's torque per volt:")
    rep.equation(eq.MOTOR_TORQUE[0])
    rep.matrix("A", model["A"])
    rep.matrix("B", model["B"])
    poles = poles_text(model["open_loop_poles"])
    pairs = [complex(a, b) for a, b in model["open_loop_poles"] if b > 1e-9]
    swing = ", ".join(f"ω = {abs(p):.1f} rad/s with ζ = {-p.real / abs(p):.2f}" for p in pairs)
    rep.paragraph(f"The open-loop poles (step 16, the eigenvalues of A) are {poles} rad/s: "
                  f"the system is {model['stability']}, with one pole at the origin (the servo "
                  "angle integrates its speed, so a voltage pulse leaves it at a new angle)"
                  + (f" and a complex pair ({swing}): the body swinging on its spring, damped "
                     "by the motor's back-emf through the servo" if pairs else "")
                  + f". The controllability matrix has rank {model['controllability_rank']} of "
                  f"4, so the model is "
                  f"{'controllable' if model['controllable'] else 'not controllable'}"
                  + (f" (Table {table})." if table else "."))


def validation_results(ctx: ReportContext, *, alpha_label: str) -> list[int]:
    """Step 13: the step and the pulse into rig and model, and the fits."""
    val, nums = ctx.results["validation"], []
    for name in ("step", "pulse"):
        run, v = ctx.runs[f"validation_{name}"], val[name]
        nums.append(ctx.figure(
            f"validation_{name}",
            validation_figure(run, title=f"Open-loop {name} of {v['input_V']:g} V: rig and model",
                              alpha_offset=run.meta.get("alpha_offset_rad", 0.0),
                              alpha_label=alpha_label),
            caption=f"A {v['input_V']:g} V voltage {name} applied to the rig and to the model at "
            f"the same time (model dashed). Fit: θ {fixed(v['fit_percent_theta'], 1)} %, α "
            f"{fixed(v['fit_percent_alpha'], 1)} %.", alt=f"validation {name}"))
    ctx.report.table(["experiment", "fit θ (%)", "fit α (%)"],
                     [[n, val[n]["fit_percent_theta"], val[n]["fit_percent_alpha"]]
                      for n in ("step", "pulse")],
                     caption="Fit = 100 (1 − |y − y_model| / |y − mean(y)|)")
    return nums


def fit_quality(percent: float) -> str:
    """``"close"``, ``"fair"`` or ``"poor"`` for a fit percentage (90 and 70 the bounds)."""
    if not math.isfinite(percent):
        return "not measured"
    return "close" if percent >= 90 else "fair" if percent >= 70 else "poor"


def worst_fit(val: Mapping, key: str) -> float:
    """The smaller fit of the step and the pulse (``nan`` when neither is a number)."""
    fits = [as_number(val[n][key]) for n in ("step", "pulse")]
    fits = [f for f in fits if isinstance(f, (int, float)) and math.isfinite(f)]
    return min(fits) if fits else math.nan


def validation_analysis(ctx: ReportContext, figures: Sequence[int], reasons: Sequence[str]
                        ) -> None:
    """Steps 14-15: how well the model represents the rig, and why it does not exactly."""
    val = ctx.results["validation"]
    th, al = worst_fit(val, "fit_percent_theta"), worst_fit(val, "fit_percent_alpha")
    ctx.report.paragraph(
        f"Step 14: the model follows the servo angle with a fit of at least {th:.1f} % "
        f"({fit_quality(th)}) and the deflection with at least {al:.1f} % ({fit_quality(al)}; "
        f"Figures {figures[0]}-{figures[-1]}). Step 15, why they differ: "
        + "; ".join(reasons) + ".")


def model_conclusion(val: Mapping, *, body: str) -> str:
    """How the model compares with the rig (the modelling conclusion), from the fits."""
    th, al = worst_fit(val, "fit_percent_theta"), worst_fit(val, "fit_percent_alpha")
    text = (f"The model with the identified stiffness puts the {body}'s swing where the rig "
            f"has it (the deflection fits to {al:.0f} % or better, {fit_quality(al)}); the "
            f"servo angle fits to {th:.0f} % or better ({fit_quality(th)}). ")
    if th < 90:
        text += ("The open-loop servo angle integrates the voltage, so a small error in the "
                 "friction grows into a drift over the record: the rig's friction is larger "
                 "than the model's and partly Coulomb friction. A closed loop corrects such "
                 "drift, which is why the model is still good enough to design with; section "
                 "3 compares the closed loops.")
    else:
        text += "The model is good enough to design the controller on."
    return text


def modelling_section(ctx: ReportContext, *, body: str, J: str, alpha_label: str,
                      stiffness_goal: str, stiffness_steps: Sequence[str],
                      validation_steps: Sequence[str], question_8: tuple[str, str, str],
                      stiffness_results: Callable[[ReportContext], None],
                      stiffness_analysis: tuple[str, Sequence[str], str],
                      validation_reasons: Sequence[str]) -> None:
    """Workbook sec. 2, the modelling: procedure, pre-lab questions, results, analysis and
    conclusions, as the two rotary workbooks lay it out.

    Parameters
    ----------
    ctx : ReportContext
        The report being built.
    body, J, alpha_label : str
        The spring-held body (``"link"``), its inertia's symbol (``"J_l"``) and the label
        of its deflection's panel.
    stiffness_goal : str
        What finding the stiffness looks for, after "the goal is the ".
    stiffness_steps, validation_steps : sequence of str
        The procedure's steps of the stiffness experiment and of the model validation.
    question_8 : (str, str, str)
        The eighth pre-lab question, its equation (LaTeX) and its answer.
    stiffness_results : callable
        Adds the stiffness experiment's figures and tables.
    stiffness_analysis : (str, sequence of str, str)
        The analysis of the stiffness: a sentence, its equations (LaTeX), this run's
        numbers in them.
    validation_reasons : sequence of str
        Why the model and the rig differ (step 15).
    """
    rep, val = ctx.report, ctx.results["validation"]
    rep.heading("Modelling (workbook sec. 2)")
    rep.heading("Procedure", 3)
    rep.paragraph(f"Finding the stiffness (sec. 2.3.1): the goal is the {stiffness_goal}")
    steps(rep, stiffness_steps)
    rep.paragraph("Model validation (sec. 2.3.2): the goal is to see whether the model "
                  "represents the rig.")
    steps(rep, validation_steps)
    rep.heading("Pre-lab questions (sec. 2.2)", 3)
    model_prelab(ctx, J=J, body=body)
    asked, latex, answered = question_8
    question(rep, "Question 8.", asked)
    rep.equation(latex)
    answer(rep, answered)
    rep.heading("Results", 3)
    stiffness_results(ctx)
    figures = validation_results(ctx, alpha_label=alpha_label)
    n_t1 = table1(ctx)
    rep.heading("Analysis", 3)
    intro, equations, numbers = stiffness_analysis
    rep.paragraph(intro)
    for latex in equations:
        rep.equation(latex)
    rep.paragraph(numbers)
    model_analysis(ctx, table=n_t1)
    validation_analysis(ctx, figures, validation_reasons)
    rep.heading("Conclusions", 3)
    rep.paragraph(model_conclusion(val, body=body))


def stage_caption(amplitude_deg: float):
    """The caption's numbers of a rotary tracking stage."""
    def describe(s: Mapping) -> str:
        return (f"tracking the ±{amplitude_deg:g} deg square wave. Settling time "
                f"{s['settling_time_s']:.3f} s, overshoot {s['overshoot_percent']:.2f} %, "
                f"largest |α| {s['max_abs_deflection_deg']:.2f} deg, largest |Vm| "
                f"{s['max_abs_voltage_V']:.2f} V.")
    return describe


def tracking_results(ctx: ReportContext, stages: Mapping[str, str], *, alpha_label: str
                     ) -> dict[str, int]:
    """One figure per tracking stage (setpoint, θ; α; Vm with the envelope)."""
    r = ctx.results
    lim_a = r["simulation"]["specs"]["deflection"]["limit"]
    lim_v = r["simulation"]["specs"]["voltage"]["limit"]
    return tracking_figures(
        ctx, stages, lambda run, title: tracking_figure(
            run, title=title, deflection_limit_deg=lim_a, voltage_limit_V=lim_v,
            alpha_label=alpha_label), stage_caption(r["config"]["amplitude_deg"]))


def overlay(ctx: ReportContext, name: str, runs, *, title: str, caption: str,
            alpha_label: str) -> int:
    """An overlay of runs (simulations dashed on top)."""
    lim = ctx.results["simulation"]["specs"]["deflection"]["limit"]
    return ctx.figure(name, overlay_figure(runs, title=title, deflection_limit_deg=lim,
                                           alpha_label=alpha_label),
                      caption=caption, alt=title)


def least_damped(A, B, K) -> tuple[np.ndarray, float]:
    """Closed-loop poles of ``A - B K`` and the smallest damping ratio among them.

    Examples
    --------
    >>> poles, zeta = least_damped([[0, 1], [-4, 0]], [[0], [1]], [[0, 0.4]])
    >>> round(zeta, 3)
    0.1
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    p = np.linalg.eigvals(A - B @ np.asarray(K, float).reshape(1, -1))
    mag = np.abs(p)
    zeta = np.where(mag > 1e-9, -p.real / np.where(mag > 1e-9, mag, 1.0), 1.0)
    return p[np.lexsort((p.imag, p.real))], float(np.min(zeta))


def _figures(numbers) -> str:
    """``Figure 8`` or ``Figures 6 and 7``."""
    if isinstance(numbers, (tuple, list)):
        return "Figures " + " and ".join(str(n) for n in numbers)
    return f"Figure {numbers}"


def partial_state_analysis(ctx: ReportContext, *, full, body: str) -> None:
    """Full against partial-state feedback (``full``: the figure number, or the numbers of
    the two figures), and lab 003's question on its stability."""
    r, rep = ctx.results, ctx.report
    f, p, key = r["full_state"], r["partial_state"], "max_abs_deflection_deg"
    K = np.asarray(r["design"]["K"], float)
    states = r["model"]["states"]
    Kp = np.array([0.0 if s.startswith("alpha") else k for s, k in zip(states, K, strict=True)])
    A, B = r["model"]["A"], r["model"]["B"]
    pf, zf = least_damped(A, B, K)
    pp, zp = least_damped(A, B, Kp)
    stable = bool(np.all(pp.real < 0))
    if not (f.get("stop_reason") or p.get("stop_reason")):
        rep.paragraph(
            f"Partial against full-state feedback ({_figures(full)}): with the α and α̇ gains "
            "set "
            f"to zero, the {body} deflects up to {p[key]:.2f} deg against {f[key]:.2f} deg and "
            f"the servo settles in {p['settling_time_s']:.3f} s against "
            f"{f['settling_time_s']:.3f} s. The controller no longer sees the {body}, so it "
            "neither leads the servo to cancel the swing nor damps it; only the coupling "
            f"through the servo's own motion and the small damping of the {body} remain.")
    question(rep, "Lab 003:", "For a controllable system, can partial-state feedback "
             "guarantee stability like full-state feedback?")
    pairs = [[float(z.real), float(z.imag)] for z in pp]
    answer(rep,
           "No. When (A, B) is controllable, full-state feedback can put the closed-loop "
           "poles anywhere (pole placement does exactly that; an LQR gain is always "
           "stabilizing, with an infinite gain margin and at least 60° of phase margin). "
           "Partial-state feedback only uses "
           "some gains, so the poles can move only along a restricted family and nothing "
           "guarantees that a stabilizing choice exists. In this run's model the full-state "
           f"loop's least-damped pole has ζ = {zf:.3f}; with only θ and θ̇ fed back the "
           f"closed-loop poles are {poles_text(pairs)} rad/s, "
           + ("all in the left half-plane: stable here, " if stable else
              "with a pole in the right half-plane: unstable, ")
           + f"but the least-damped pair has ζ = {zp:.4f} (against {zf:.3f}), so the "
           f"{body}'s vibration decays far more slowly. Whether a partial loop is stable "
           "depends on the plant and the "
           "gains chosen; it has to be checked each time.")
