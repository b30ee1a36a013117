"""The report of the Rotary Flexible Link lab, with the workbook's Tables 1 and 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexlab.plotting.figures import free_oscillation_figure, overlay_figure, tracking_figure
from flexlab.report.html import Report
from flexlab.report.link_vibration import add_sections
from flexlab.report.rotary_designs import (
    estimates_table,
    link_tuning_section,
    spec_set_003_section,
)
from flexlab.report.sections import (
    ReportContext,
    method_notes,
    parameters_table,
    rig_note,
    settings_table,
    spec_check_table,
    summary_table,
    tracking_figures,
    validation_section,
)
from flexlab.report.text import matrix_mathml, poles_text
from flexlab.report.text import table_value as _num

#: The tracking stages of the rotary labs and their titles.
STAGE_TITLES = {"simulation": "Simulation on the model",
                "full_state": "Rig, full-state feedback",
                "partial_state": "Rig, partial-state feedback"}

SOURCES = ("Sources: [SRV02-UM] SRV02 rotary servo user manual; [WB000] Quanser Rotary "
           "Flexible Link workbook (student version), sec. 2.3.1; [LAB003] university "
           "Rotary Flexible Link lab (beam geometry); [QCFG] Quanser lab configuration "
           "scripts. See docs/parameters.md for where they disagree.")


def identification_section(ctx: ReportContext) -> None:
    """Sec. 2: the free oscillation, its peaks, and ``Ks``, ``Bl`` from them."""
    r = ctx.results
    ident, used = r["identification"], r["parameters"]["used"]
    true = r["rig"].get("true_parameters", {})
    ctx.report.heading("2. Finding the link stiffness (free oscillation)")
    n_fig = ctx.figure("free_oscillation",
                       free_oscillation_figure(ctx.runs["free_oscillation"], ident),
                       caption="Link angle measured by the strain gauge while the servo is held "
                       "and the link is bent and released. Triangles mark the positive peaks "
                       "used; the dotted line is the rest offset removed before measuring.",
                       alt="free oscillation of the link")
    rows = [
        ["peaks used (periods between them)", f"{len(ident['peak_times_s'])} "
         f"({ident['n_periods']})", ""],
        ["oscillation period T_osc", ident["period_s"], "s"],
        ["log decrement (per period)", ident["log_decrement"], "-"],
        ["damping ratio ζ", ident["damping_ratio"], "-"],
        ["damped frequency ω_d", ident["damped_frequency_rad_s"], "rad/s"],
        ["natural frequency ω_n", ident["natural_frequency_rad_s"], "rad/s"],
        ["link inertia Jl (rod about its end)", used["Jl"], "kg m^2"],
        ["stiffness Ks = Jl ω_n²", ident["stiffness_Nm_per_rad"], "N m/rad"],
        ["damping Bl = 2 ζ ω_n Jl", ident["damping_Nms_per_rad"], "N m s/rad"],
    ]
    if "Ks" in true:
        rows.append(["virtual rig's true Ks (for checking)", true["Ks"], "N m/rad"])
        rows.append(["identification error in Ks",
                     100 * (ident["stiffness_Nm_per_rad"] / true["Ks"] - 1), "%"])
    ctx.report.table(["quantity", "value", "unit"], rows,
                     caption=f"Identification from the record of Figure {n_fig}")
    ctx.report.paragraph(
        "The damping ratio uses ζ = 1/√(1 + (2π/δ)²), with the log decrement δ "
        "counted per period between the chosen peaks (n peaks span n - 1 periods). "
        + ("The identified Ks is used in the model; Bl is kept at 0 in the design model."
           if ident.get("used_in_model") else
           "Ks was set by the user, so the identified value is reported but not used."))


def model_section(ctx: ReportContext) -> None:
    """Sec. 3: the lumped model, workbook Table 1, stability and controllability."""
    r = ctx.results
    model, ident, used = r["model"], r["identification"], r["parameters"]["used"]
    ctx.report.heading("3. Linear model")
    ctx.report.paragraph("States x = [θ, α, θ̇, α̇], input Vm (V), outputs θ and α. From the "
                         "Lagrangian with T = ½ Jeq θ̇² + ½ Jl (θ̇ + α̇)² and V = ½ Ks α², with "
                         "the motor torque of workbook eq. 2.9.")
    t1 = ctx.report.table(["description", "symbol", "value", "unit"], [
        ["natural frequency", "ω_n", ident["natural_frequency_rad_s"], "rad/s"],
        ["stiffness", "Ks", used["Ks"], "N m/rad"],
        *[["state-space matrix", k, matrix_mathml(model[k]), ""] for k in "ABCD"],
        ["open-loop poles", "OL", poles_text(model["open_loop_poles"]), "rad/s"],
    ], caption="Workbook Table 1: modelling results", raw_cells=True)
    ctx.report.paragraph(
        f"The open-loop system is {model['stability']} (one pole at the origin: the servo angle "
        f"integrates its speed). The controllability matrix has rank "
        f"{model['controllability_rank']} of 4, so the model is "
        f"{'controllable' if model['controllable'] else 'not controllable'} (Table {t1}).")


def validation_reasons(results) -> list[str]:
    """Why the link's model and rig differ, with the twin's friction when known."""
    true = results["rig"].get("true_parameters", {})
    used = results["parameters"]["used"]
    reasons = ["the servo's friction is not purely viscous: the rig has Coulomb friction and a "
               "viscous coefficient that differs from the workbook's Beq",
               "the link is a continuous beam with higher bending modes, which the one-spring "
               "model leaves out", "the strain gauge adds noise, offset and quantization"]
    if "Beq" in true:
        reasons[0] += (f" (the twin's true Beq is {true['Beq']:.4f} against {used['Beq']:.4f} in "
                       "the model)")
    return reasons


def design_section(ctx: ReportContext) -> None:
    """Sec. 5: the LQR design and, when tuned, how the weights were found."""
    d = ctx.results["design"]
    ctx.report.heading("5. LQR design")
    q_text = ", ".join(f"{v:g}" for v in np.diag(d["Q"]))
    k_text = ", ".join(f"{k:.4g}" for k in d["K"])
    ctx.report.paragraph(f"Control law {d['control_law']}. Q = diag({q_text}), R = "
                         f"{d['R'][0][0]:g}. K = [{k_text}]. Closed-loop poles: "
                         f"{poles_text(d['closed_loop_poles'])}.")
    tuning = d.get("tuning")
    if tuning:
        worst = tuning.get("worst_case_over_family") or {}
        rows = [["criterion", tuning.get("criterion", "")],
                ["margin inside each limit", f"{100 * tuning.get('margin', 0):g} %"],
                ["weight sets evaluated", tuning.get("candidates_evaluated", "")],
                ["closed-loop runs simulated", tuning.get("simulated_runs", "")],
                ["time taken", f"{_num(tuning.get('elapsed_s', 'nan')):.2f} s"
                 if isinstance(tuning.get("elapsed_s"), float) else "n/a"],
                ["plants the design must pass on", ", ".join(worst.get("plants", []))],
                ["worst margin over those plants",
                 f"{100 * worst['worst_margin']:.1f} % ({worst.get('worst_plant', '')})"
                 if isinstance(worst.get("worst_margin"), float) else "n/a"]]
        ctx.report.table(["tuning", "value"], rows,
                         caption="Automatic tuning of the LQR weights in simulation "
                         "(docs/tuning.md)")
    ctx.report.paragraph(f"How the weights were chosen: "
                         f"{d.get('weights', {}).get('rule', 'given by the user')}.")


def _stage_caption(s: dict) -> str:
    return (f"tracking the +-30 deg square wave. Settling time {s['settling_time_s']:.3f} s, "
            f"overshoot {s['overshoot_percent']:.2f} %, largest |α| "
            f"{s['max_abs_deflection_deg']:.2f} deg, largest |Vm| {s['max_abs_voltage_V']:.2f} V.")


def tracking_section(ctx: ReportContext) -> None:
    """Sec. 6: the three tracking stages, the spec checks, comparisons and Table 2."""
    r, rep = ctx.results, ctx.report
    limit_defl = r["simulation"]["specs"]["deflection"]["limit"]
    limit_v = r["simulation"]["specs"]["voltage"]["limit"]
    rep.heading("6. Closed-loop tracking")
    tracking_figures(ctx, STAGE_TITLES,
                     lambda run, title: tracking_figure(run, title=title,
                                                        deflection_limit_deg=limit_defl,
                                                        voltage_limit_V=limit_v),
                     _stage_caption)
    spec_check_table(ctx, STAGE_TITLES)
    cmp1 = ctx.figure("simulation_vs_rig", overlay_figure(
        [("simulation", ctx.runs["simulation"], "#2ca02c"),
         ("rig, full-state", ctx.runs["full_state"], "#1f77b4")],
        title="Simulated and measured closed-loop response", deflection_limit_deg=limit_defl),
        caption="Simulation on the design model against the rig with the same gain.",
        alt="simulation against rig")
    cmp2 = ctx.figure("full_vs_partial", overlay_figure(
        [("full-state", ctx.runs["full_state"], "#1f77b4"),
         ("partial-state", ctx.runs["partial_state"], "#ff7f0e")],
        title="Full- and partial-state feedback on the rig", deflection_limit_deg=limit_defl),
        caption="The same LQR gain with all four states fed back, and with the link angle and "
        "rate gains set to zero.", alt="full against partial")
    sim, full, part = r["simulation"], r["full_state"], r["partial_state"]
    key = "max_abs_deflection_deg"
    rep.paragraph(
        f"Simulation and rig (Figure {cmp1}): settling {sim['settling_time_s']:.3f} s simulated "
        f"against {full['settling_time_s']:.3f} s measured; overshoot "
        f"{sim['overshoot_percent']:.2f} % against {full['overshoot_percent']:.2f} %; largest "
        f"link deflection {sim[key]:.2f} deg against {full[key]:.2f} deg. The rig's extra "
        "friction and the unmodelled bending modes account for the difference."
        if not (sim.get("stop_reason") or full.get("stop_reason")) else
        "The simulation or the rig run did not complete; see the figures.")
    if not (full.get("stop_reason") or part.get("stop_reason")):
        ratio = part[key] / max(full[key], 1e-9)
        rep.paragraph(
            f"Full against partial-state feedback (Figure {cmp2}): without the α and α̇ "
            f"feedback the link deflects up to {part[key]:.2f} deg, {ratio:.1f} times the "
            f"{full[key]:.2f} deg of full-state feedback, and it keeps ringing after each step: "
            "the controller no longer sees the link, so nothing damps its vibration except the "
            "link's own small damping.")
    _table2(ctx)


def _table2(ctx: ReportContext) -> None:
    r = ctx.results
    rows = []
    for title, stage, d in (("LQR simulation", "simulation",
                             r.get("simulation_design", r["design"])),
                            ("LQR implementation (rig)", "full_state", r["design"])):
        s = r[stage]
        q_text = ", ".join(f"{v:.4g}" for v in np.diag(d["Q"]))
        k_text = ", ".join(f"{k:.4g}" for k in d["K"])
        rows += [[f"<b>{title}</b>", "", "", ""],
                 ["LQR weighting matrix", "Q", f"diag({q_text})", ""],
                 ["", "R", f"{d['R'][0][0]:g}", ""],
                 ["LQR gain", "K", f"[{k_text}]", ""],
                 ["settling time", "ts", _num(s["settling_time_s"]), "s"],
                 ["percent overshoot", "PO", _num(s["overshoot_percent"]), "%"],
                 ["maximum deflection", "|α|max", _num(s["max_abs_deflection_deg"]), "deg"]]
    ctx.report.table(["description", "symbol", "value", "unit"], rows,
                     caption="Workbook Table 2: control results", raw_cells=True)


def notes_text(results) -> str:
    """How the link lab's numbers are measured (the method notes)."""
    config = results["config"]
    cut = config["derivative_cutoff_rad_s"]
    band = results["simulation"]["settling_band_percent"]
    rule = results["simulation"].get("settling_band_rule", "step")
    of = "the commanded level" if rule == "level" else "the step size"
    kalman = config.get("estimator") == "kalman"
    estimate = (
        "The state is estimated on the rig and in simulation by the same steady-state Kalman "
        "filter of the identified model, fed with both measured angles and the applied "
        "voltage (a named deviation from the workbook's filtered derivatives, which are run "
        "beside it with the same gain). " if kalman else
        "Velocities are obtained on the rig and in simulation by the same filtered "
        f"differentiation of the measured angles (cut-offs: θ̇ {cut[0]:.0f} rad/s, α̇ "
        f"{cut[1]:.0f} rad/s); the α̇ filter is kept low because the strain gauge sees the "
        "second bending mode strongly, and feeding it back at high bandwidth destabilizes "
        "that mode. ")
    return (
        "Step metrics are measured for each step of the square wave against the commanded "
        "level, also for steps that start from -30 deg: settling time is the last exit from "
        f"the band of {band:g} % of {of} around the target, measured from the switching "
        "instant of the square wave (before the rate limiter); the settling time in the band "
        "of the other rule is listed beside it. Overshoot is the excursion past the target as "
        "a percentage of the step size. The voltage is the controller's demand before the "
        "+-10 V clip, so a design that would saturate fails. " + estimate +
        "The link angle is zeroed on its first reading of each run. Single encoder counts "
        "(0.088 deg) show as short voltage bursts on the rig.")


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a link lab ``result`` and write its figures to ``figures_dir``."""
    ctx = ReportContext.for_result(result, figures_dir, renderer=renderer,
                                   hide_truth=hide_truth)
    rig_note(ctx, "All angles are shown in degrees; computations use radians.")
    summary_table(ctx, STAGE_TITLES, caption="Specifications met (workbook sec. 3.1)")
    settings_table(ctx)
    parameters_table(ctx, heading="1. Parameters", notes=(SOURCES,))
    identification_section(ctx)
    model_section(ctx)
    validation_section(
        ctx, heading="4. Model validation", alpha_label="link angle α (deg)",
        reasons=validation_reasons(ctx.results),
        offset_note="Before comparing, the measured α is referred to its mean over the rest "
        "period before the input starts (the strain gauge has an offset of a few tenths of a "
        "degree, as a real gauge module has before its offset is trimmed).")
    design_section(ctx)
    tracking_section(ctx)
    link_tuning_section(ctx, "6.1 Tuning in simulation and on the rig")
    est = ctx.results.get("estimation", {})
    ripple = est.get("voltage_ripple_rms_V", {})
    rows = [(f"{est['estimator']} (this run's)" if key == "full_state"
             else key[len("full_state_"):].replace("_", " "),
             {**(ctx.results[key] if key == "full_state" else est[key]),
              "voltage_ripple_rms_V": value}) for key, value in ripple.items()]
    estimates_table(ctx, "6.2 State estimates compared", rows,
                    note="The filtered derivative of α̇ at 5 Hz, which the strain gauge's "
                    "second bending mode needs, lags the link mode; the Kalman filter of the "
                    "identified model estimates both rates from both angles and the applied "
                    "voltage, with the quantization and gauge noise in its design.")
    spec_set_003_section(ctx, "6.3 Seed 003's specification set")
    method_notes(ctx, "Method notes", notes_text(ctx.results))
    add_sections(ctx, first_section=7)  # the vibration analysis of lab 003 (sections 7-11)
    return ctx.report
