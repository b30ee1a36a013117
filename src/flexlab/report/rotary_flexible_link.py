"""The report of the Rotary Flexible Link lab, in the shape of workbook 000's template.

Objectives; modelling (sec. 2) and control design (sec. 3), each with its procedure,
pre-lab questions, results (the workbook's Tables 1 and 2 filled), analysis and
conclusions; the vibration analysis of lab 003 (:mod:`flexlab.report.link_vibration`);
the conclusions with every specification's verdict; method notes and parameters in the
appendix.  The control design shows the student's work as the workbook teaches it
(:mod:`flexlab.report.design_work`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexlab.plotting.figures import free_oscillation_figure
from flexlab.report import design_work as dw
from flexlab.report import equations as eq
from flexlab.report.html import Report
from flexlab.report.link_control import control_section
from flexlab.report.link_vibration import add_sections
from flexlab.report.rotary_designs import spec_set_003_section
from flexlab.report.rotary_sections import STAGE_TITLES, modelling_section
from flexlab.report.sections import ReportContext, identification_table, lab_report
from flexlab.report.workbook import conclusions

__all__ = ["STAGE_TITLES", "build", "notes_text", "validation_reasons"]

SOURCES = ("Sources: [SRV02-UM] SRV02 rotary servo user manual; [WB000] Quanser Rotary "
           "Flexible Link workbook (student version), sec. 2.3.1; [LAB003] university "
           "Rotary Flexible Link lab (beam geometry); [QCFG] Quanser lab configuration "
           "scripts. See docs/parameters.md for where they disagree.")

#: Every tracking stage the conclusions list (the re-tuned run when there is one).
ALL_STAGES = {**STAGE_TITLES, "full_state_retuned": "Rig, re-tuned full-state feedback"}


#: The objectives: a sentence and its list.
OBJECTIVES = ("The goal is to turn the servo to a commanded angle quickly while keeping the "
              "flexible link from swinging. On the way:", [
                  "model the servo and link with the Lagrange method and find the linear "
                  "state-space model;",
                  "measure the link's stiffness from a free oscillation and validate the model "
                  "against the rig;",
                  "design a state-feedback gain with LQR in simulation, as the workbook "
                  "teaches it (the default weights, one weight at a time, Bryson's rule, "
                  "tuning);",
                  "run the gain on the rig, compare simulation and measurement, and see what "
                  "partial-state feedback does;",
                  "(lab 003) study the link's vibration: repeated free oscillations, bending "
                  "modes and their shapes, bandwidth and stability margins."])


def _stiffness_results(ctx: ReportContext) -> None:
    ident, used = ctx.results["identification"], ctx.results["parameters"]["used"]
    n_free = ctx.figure("free_oscillation",
                        free_oscillation_figure(ctx.runs["free_oscillation"], ident),
                        caption="Step 3: the link angle measured by the strain gauge while the "
                        "servo is held and the link is bent and released. Triangles mark the "
                        "positive peaks used; the dotted line is the rest offset removed before "
                        "measuring.", alt="free oscillation of the link")
    t, o = ident["peak_times_s"], ident["peak_values_rad"]
    rows = [["peaks used n (periods between them)", f"{len(t)} ({ident['n_periods']})", ""],
            ["time of the first peak t_1", t[0], "s"], ["time of the last peak t_n", t[-1], "s"],
            ["first peak O_1 (from the rest offset)", float(np.degrees(o[0])), "deg"],
            ["last peak O_n", float(np.degrees(o[-1])), "deg"],
            ["oscillation period T_osc", ident["period_s"], "s"],
            ["log decrement δ (per period)", ident["log_decrement"], "-"],
            ["damping ratio ζ", ident["damping_ratio"], "-"],
            ["damped frequency ω_d", ident["damped_frequency_rad_s"], "rad/s"],
            ["natural frequency ω_n", ident["natural_frequency_rad_s"], "rad/s"],
            ["link inertia Jl (rod about its end)", used["Jl"], "kg m^2"],
            ["stiffness Ks = Jl ω_n²", ident["stiffness_Nm_per_rad"], "N m/rad"],
            ["damping Bl = 2 ζ ω_n Jl", ident["damping_Nms_per_rad"], "N m s/rad"]]
    identification_table(ctx, rows, identified_Ks=ident["stiffness_Nm_per_rad"],
                         unit="N m/rad",
                         caption=f"Steps 4-5: identification from the record of Figure {n_free}")


def _modelling(ctx: ReportContext) -> None:
    r = ctx.results
    ident, used, val = r["identification"], r["parameters"]["used"], r["validation"]
    modelling_section(
        ctx, body="link", J="J_l", alpha_label="link angle α (deg)",
        stiffness_goal="link's stiffness Ks, from the frequency at which it swings freely.",
        stiffness_steps=[
            "The servo is held so that only the link moves.",
            f"The link is bent and let go; its angle α is recorded for "
            f"{r['config']['free_oscillation_s']:g} s by the strain gauge.",
            "The peaks of the decaying swing give the period and the log decrement, and with "
            "the link's inertia Jl = ml Ll²/3, the stiffness."],
        validation_steps=[
            f"A {val['step']['input_V']:g} V step and then a {val['pulse']['input_V']:g} V "
            "pulse are applied to the rig and, at the same time, to the model.",
            "The measured and simulated θ and α are compared (fit percentages)."],
        question_8=(
            "The natural frequency of a response whose first and fifth peaks are at t1 = 1.12 "
            "s and t5 = 1.71 s (damped and undamped taken as equal).",
            eq.period_with_numbers(1.12, 1.71, 4, last=5),
            "Five peaks span four periods, so T = 0.1475 s and ω_n ≈ ω_d = 2π/T = "
            f"{2 * np.pi / 0.1475:.1f} rad/s ({1 / 0.1475:.2f} Hz)."),
        stiffness_results=_stiffness_results,
        stiffness_analysis=(
            "The stiffness (steps 4-5). The free oscillation is a second-order system (the "
            "servo is held, so only the link moves); its peaks give the period and the "
            "decrement, and those the frequency and the damping:",
            eq.FREE_OSCILLATION,
            f"Here n = {len(ident['peak_times_s'])} peaks span {ident['n_periods']} periods, so "
            f"T_osc = {ident['period_s']:.4f} s and ω_d = {ident['damped_frequency_rad_s']:.3f} "
            f"rad/s; δ = {ident['log_decrement']:.4f} (a least-squares line through ln O_k "
            f"against k, which uses every peak), ζ = {ident['damping_ratio']:.4f} and ω_n = "
            f"{ident['natural_frequency_rad_s']:.3f} rad/s. With Jl = ml Ll²/3 = "
            f"{used['Jl']:.4g} kg m², Ks = Jl ω_n² = {ident['stiffness_Nm_per_rad']:.4f} N "
            f"m/rad and Bl = 2ζω_n Jl = {ident['damping_Nms_per_rad']:.3g} N m s/rad. The "
            "damping is so small that ω_d and ω_n agree to "
            f"{100 * (ident['natural_frequency_rad_s'] / ident['damped_frequency_rad_s'] - 1):.3f}"
            " %, as the workbook assumes (step 4). (Workbook 000 prints ζ = 1/√(1 + 2π²/δ), a "
            "slip; the relation above is the correct one, as lab 003 has it.)"),
        validation_reasons=validation_reasons(r))


def validation_reasons(results) -> list[str]:
    """Why the link's model and rig differ, with the twin's friction when known."""
    true = results["rig"].get("true_parameters", {})
    used = results["parameters"]["used"]
    reasons = ["the servo's friction is not purely viscous: the rig has Coulomb friction and a "
               "viscous coefficient that differs from the workbook's Beq",
               "the link is a continuous beam with higher bending modes, which the one-spring "
               "model leaves out", "the strain gauge adds noise, offset and quantization",
               "the measured α is referred to its mean before the input starts (the gauge has "
               "an offset of a few tenths of a degree before its trim)"]
    if "Beq" in true:
        reasons[0] += (f" (the twin's true Beq is {true['Beq']:.4f} against {used['Beq']:.4f} in "
                       "the model)")
    return reasons


#: Why a stage can miss a specification, for the conclusions.
WHY = {
    "spec_set_003": "a step without the rate limiter puts K1 times the whole 30 deg on the "
                    "motor at the first sample; the square-wave design is not detuned for it",
    "partial_state": "without the α and α̇ feedback nothing damps the link's swing, and the "
                     "servo's settling waits for the ringing to die out",
    "full_state": "the rig has friction and bending modes the design model lacks",
    "full_state_retuned": "the re-tuned weights still met the tightened limits only in "
                          "simulation",
    "simulation": "the weights do not meet the specification on the model itself",
}


def _conclusions(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    stages = {k: v for k, v in ALL_STAGES.items() if k in r}
    if "spec_set_003" in r:
        stages = {**stages, "spec_set_003": "Seed 003's 30 deg step (simulation)"}
    conclusions(rep, r, stages, WHY, caption=f"workbook sec. 3.1, ±"
                f"{r['config']['amplitude_deg']:g} deg square wave, "
                f"{r['simulation']['settling_band_percent']:g} % settling band; seed 003's "
                "step set", all_met="Every specification is met in simulation and on the rig, "
                "with full- and partial-state feedback.")
    d, _ = dw.study(ctx)
    if d is not None:
        rep.paragraph(f"The workbook's starting weights (Q = I, R = 1) "
                      f"{'meet' if d['start']['all_specs_pass'] else 'do not meet'} the "
                      "specifications; the design the rig ran came from "
                      f"{d['implemented']['author']}.")


def notes_text(results) -> str:
    """How the link lab's numbers are measured (the method notes)."""
    config = results["config"]
    cut = config["derivative_cutoff_rad_s"]
    band = results["simulation"]["settling_band_percent"]
    rule = results["simulation"].get("settling_band_rule", "step")
    of = "the commanded level" if rule == "level" else "the step size"
    estimate = (
        "The state is estimated on the rig and in simulation by the same steady-state Kalman "
        "filter of the identified model, fed with both measured angles and the applied "
        "voltage (a named deviation from the workbook's filtered derivatives, which are run "
        "beside it with the same gain). " if config.get("estimator") == "kalman" else
        "Velocities are obtained on the rig and in simulation by the same filtered "
        f"differentiation of the measured angles (cut-offs: θ̇ {cut[0]:.0f} rad/s, α̇ "
        f"{cut[1]:.0f} rad/s); the α̇ filter is kept low because the strain gauge sees the "
        "second bending mode strongly, and feeding it back at high bandwidth destabilizes "
        "that mode. ")
    return (
        "Step metrics are measured for each step of the square wave against the commanded "
        "level, also for steps that start from −30 deg: settling time is the last exit from "
        f"the band of {band:g} % of {of} around the target, measured from the switching "
        "instant of the square wave (before the rate limiter); the settling time in the band "
        "of the other rule is listed beside it in results.json. Overshoot is the excursion "
        "past the target as a percentage of the step size. The first step, from rest and half "
        "the size, is listed but not counted. The voltage is the controller's demand before "
        "the ±10 V clip, so a design that would saturate fails. " + estimate +
        "The link angle is zeroed on its first reading of each run. Single encoder counts "
        "(0.088 deg) show as short voltage bursts on the rig; the figures draw such long, "
        "dense traces as a band (the smallest and largest sample of each pixel column) around "
        "their mean. The design study's responses are simulated on the identified model with "
        f"the workbook's filtered derivatives (cut-offs {cut[0]:.0f} and {cut[1]:.0f} rad/s) "
        "and the gauge zeroed, the same for every design.")


def _vibration_analysis(ctx: ReportContext) -> None:
    ctx.report.heading("Vibration analysis (lab 003)")
    add_sections(ctx, level=3)
    spec_set_003_section(ctx, "Seed 003's specification set", level=3)


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a link lab ``result`` and write its figures to ``figures_dir``."""
    return lab_report(result, figures_dir, renderer=renderer, hide_truth=hide_truth,
                      units_text="All angles are shown in degrees; computations use radians.",
                      lab_objectives=OBJECTIVES,
                      sections=(_modelling, control_section, _vibration_analysis,
                                _conclusions),
                      notes=notes_text, parameter_notes=(SOURCES,))
