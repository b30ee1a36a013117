"""The report of the Rotary Flexible Link lab, with the workbook's Tables 1 and 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flexlab.plotting.figures import (
    free_oscillation_figure,
    overlay_figure,
    tracking_figure,
    validation_figure,
)
from flexlab.plotting.render import render_figure
from flexlab.report.html import Report, pass_fail
from flexlab.report.text import matrix_mathml
from flexlab.report.text import poles_text as _poles
from flexlab.report.text import table_value as _num

_STAGE_TITLES = {"simulation": "Simulation on the model",
                 "full_state": "Rig, full-state feedback",
                 "partial_state": "Rig, partial-state feedback"}








def build(result, *, lab_title: str, figures_dir: Path, renderer=None) -> Report:
    """Assemble the report and write its figures to ``figures_dir`` (through ``renderer``,
    a :class:`~flexlab.plotting.render.FigureRenderer`, when given)."""
    r = result.results
    rep = Report(f"{lab_title} lab report")
    rig = r["rig"]
    true = rig.get("true_parameters", {})
    ident = r["identification"]
    def fig(name: str, figure):
        if renderer is not None:
            return renderer.submit(figure, name=name)
        return render_figure(figure, name=name, folder=figures_dir)

    # --- summary ---------------------------------------------------------------------
    rep.paragraph(
        f"Rig: {rig.get('kind', 'unknown')}"
        + (f" (seed {rig.get('seed')})" if "seed" in rig else "")
        + f"; sample time {rig.get('sample_time_s', 0) * 1000:.1f} ms. "
        "All angles are shown in degrees; computations use radians.")
    rows = []
    for stage in ("simulation", "full_state", "partial_state"):
        s = r[stage]
        rows.append([_STAGE_TITLES[stage]] + [pass_fail(v["pass"]) for v in s["specs"].values()])
    spec_labels = [v["label"] for v in r["simulation"]["specs"].values()]
    rep.heading("Summary")
    rep.table(["experiment", *spec_labels], rows, caption="Specifications met (workbook sec. 3.1)",
              raw_cells=True)

    # --- parameters ------------------------------------------------------------------
    rep.heading("1. Parameters")
    used = r["parameters"]["used"]
    nominal = r["parameters"]["nominal"]
    units = {rec.name: rec.unit for rec in result.parameters.records.values()}
    prow = [[k, nominal[k], used[k], units.get(k, ""), r["parameters"]["sources"][k]]
            for k in used]
    rep.table(["name", "nominal", "used in the model", "unit", "source"], prow,
              caption="Design-model parameters (SI units)")

    rep.paragraph("Sources: [SRV02-UM] SRV02 rotary servo user manual; [WB000] Quanser Rotary "
                  "Flexible Link workbook (student version), sec. 2.3.1; [LAB003] university "
                  "Rotary Flexible Link lab (beam geometry); [QCFG] Quanser lab configuration "
                  "scripts. See docs/parameters.md for where they disagree.")

    # --- stiffness ----------------------------------------------------------------------
    rep.heading("2. Finding the link stiffness (free oscillation)")
    n_fig = rep.figure(fig("fig1_free_oscillation",
                           free_oscillation_figure(result.runs["free_oscillation"],
                                                   result.identification)),
                       caption="Link angle measured by the strain gauge while the servo is held "
                       "and the link is bent and released. Triangles mark the positive peaks "
                       "used; the dotted line is the rest offset removed before measuring.",
                       alt="free oscillation of the link")
    id_rows = [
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
        err = 100 * (ident["stiffness_Nm_per_rad"] / true["Ks"] - 1)
        id_rows.append(["virtual rig's true Ks (for checking)", true["Ks"], "N m/rad"])
        id_rows.append(["identification error in Ks", err, "%"])
    rep.table(["quantity", "value", "unit"], id_rows,
              caption=f"Identification from the record of Figure {n_fig}")
    rep.paragraph(
        "The damping ratio uses ζ = 1/√(1 + (2π/δ)²), with the log decrement δ "
        "counted per period between the chosen peaks (n peaks span n - 1 periods). "
        + ("The identified Ks is used in the model; Bl is kept at 0 in the design model."
           if ident.get("used_in_model") else
           "Ks was set by the user, so the identified value is reported but not used."))

    # --- model -------------------------------------------------------------------------
    model = r["model"]
    rep.heading("3. Linear model")
    rep.paragraph("States x = [θ, α, θ̇, α̇], input Vm (V), outputs θ and α. From the "
                  "Lagrangian with T = ½ Jeq θ̇² + ½ Jl (θ̇ + α̇)² and V = ½ Ks α², with the motor "
                  "torque of "
                  "workbook eq. 2.9.")
    t1 = rep.table(["description", "symbol", "value", "unit"], [
        ["natural frequency", "ω_n", ident["natural_frequency_rad_s"], "rad/s"],
        ["stiffness", "Ks", used["Ks"], "N m/rad"],
        ["state-space matrix", "A", matrix_mathml(model['A']), ""],
        ["state-space matrix", "B", matrix_mathml(model['B']), ""],
        ["state-space matrix", "C", matrix_mathml(model['C']), ""],
        ["state-space matrix", "D", matrix_mathml(model['D']), ""],
        ["open-loop poles", "OL", _poles(model["open_loop_poles"]), "rad/s"],
    ], caption="Workbook Table 1: modelling results", raw_cells=True)
    rep.paragraph(f"The open-loop system is {model['stability']} (one pole at the origin: the "
                  "servo angle integrates its speed). The controllability matrix has rank "
                  f"{model['controllability_rank']} of 4, so the model is "
                  f"{'controllable' if model['controllable'] else 'not controllable'} "
                  f"(Table {t1}).")

    # --- validation ------------------------------------------------------------------
    rep.heading("4. Model validation")
    val = r["validation"]
    nums = []
    for name in ("step", "pulse"):
        nums.append(rep.figure(
            fig(f"fig{rep.next_figure}_validation_{name}",
                validation_figure(result.runs[f"validation_{name}"],
                                  title=f"Open-loop {name} of {val[name]['input_V']:g} V: rig "
                                  "and model",
                                  alpha_offset=result.runs[f"validation_{name}"]
                                  .meta.get("alpha_offset_rad", 0.0))),
            caption=f"A {val[name]['input_V']:g} V voltage {name} applied to the rig and to the "
            "model at the same time. Fit: θ "
            f"{val[name]['fit_percent_theta']:.1f} %, α "
            f"{val[name]['fit_percent_alpha']:.1f} %.",
            alt=f"validation {name}"))
    rep.paragraph("Before comparing, the measured α is referred to its mean over the rest "
                  "period before the input starts (the strain gauge has an offset of a few "
                  "tenths of a degree, as a real gauge module has before its offset is trimmed).")
    rep.table(["experiment", "fit θ (%)", "fit α (%)"],
              [[n, val[n]["fit_percent_theta"], val[n]["fit_percent_alpha"]]
               for n in ("step", "pulse")],
              caption="Fit = 100 (1 - |y - y_model| / |y - mean(y)|)")
    reasons = ["the servo's friction is not purely viscous: the rig has Coulomb friction and a "
               "viscous coefficient that differs from the workbook's Beq",
               "the link is a continuous beam with higher bending modes, which the one-spring "
               "model leaves out", "the strain gauge adds noise, offset and quantization"]
    if "Beq" in true:
        reasons[0] += (f" (the twin's true Beq is {true['Beq']:.4f} against {used['Beq']:.4f} in "
                       "the model)")
    rep.paragraph("Why the model and the rig differ (Figures "
                  f"{nums[0]}-{nums[1]}): " + "; ".join(reasons) + ".")

    # --- design -----------------------------------------------------------------------
    d = r["design"]
    rep.heading("5. LQR design")
    q_text = ", ".join(f"{v:g}" for v in np.diag(d["Q"]))
    k_text = ", ".join(f"{k:.4g}" for k in d["K"])
    rep.paragraph(f"Control law {d['control_law']}. Q = diag({q_text}), R = {d['R'][0][0]:g}. "
                  f"K = [{k_text}]. Closed-loop poles: {_poles(d['closed_loop_poles'])}.")

    weights = d.get("weights", {})
    tuning = d.get("tuning")
    if tuning:
        worst = tuning.get("worst_case_over_family") or {}
        rows = [["criterion", tuning.get("criterion", "")],
                ["margin inside each limit", f"{100 * tuning.get('margin', 0):g} %"],
                ["weight sets evaluated", tuning.get("candidates_evaluated", "")],
                ["closed-loop runs simulated", tuning.get("simulated_runs", "")],
                ["time taken", f"{tuning.get('elapsed_s', float('nan')):.2f} s"],
                ["plants the design must pass on", ", ".join(worst.get("plants", []))],
                ["worst margin over those plants",
                 f"{100 * worst.get('worst_margin', float('nan')):.1f} % "
                 f"({worst.get('worst_plant', '')})"]]
        rep.table(["tuning", "value"], rows,
                  caption="Automatic tuning of the LQR weights in simulation (docs/tuning.md)")
    rep.paragraph(f"How the weights were chosen: {weights.get('rule', 'given by the user')}.")

    # --- closed loop ------------------------------------------------------------------
    rep.heading("6. Closed-loop tracking")
    limit_defl = r["simulation"]["specs"]["link_deflection"]["limit"]
    limit_v = r["simulation"]["specs"]["voltage"]["limit"]
    stage_fig = {}
    for stage in ("simulation", "full_state", "partial_state"):
        s = r[stage]
        stage_fig[stage] = rep.figure(
            fig(f"fig{rep.next_figure}_{stage}",
                tracking_figure(result.runs[stage], title=_STAGE_TITLES[stage],
                                deflection_limit_deg=limit_defl, voltage_limit_V=limit_v)),
            caption=f"{_STAGE_TITLES[stage]}: tracking the +-30 deg square wave. Settling "
            f"time {s['settling_time_s']:.3f} s, overshoot {s['overshoot_percent']:.2f} %, "
            f"largest |α| {s['max_abs_link_deflection_deg']:.2f} deg, largest |Vm| "
            f"{s['max_abs_voltage_V']:.2f} V." if isinstance(s["settling_time_s"], float) else
            f"{_STAGE_TITLES[stage]}: {s.get('stop_reason')}", alt=stage)
    spec_rows = []
    for stage in ("simulation", "full_state", "partial_state"):
        for v in r[stage]["specs"].values():
            spec_rows.append([_STAGE_TITLES[stage], v["label"], f"<= {v['limit']:g} {v['unit']}",
                              _num(v["value"]), pass_fail(v["pass"])])
    rep.table(["experiment", "specification", "limit", "value", "verdict"], spec_rows,
              caption=f"Specification checks ({r['simulation']['settling_band_percent']:g} % "
              f"settling band; {r['simulation']['metrics_rule']})", raw_cells=True)

    cmp1 = rep.figure(fig(f"fig{rep.next_figure}_simulation_vs_rig", overlay_figure(
        [("simulation", result.runs["simulation"], "#2ca02c"),
         ("rig, full-state", result.runs["full_state"], "#1f77b4")],
        title="Simulated and measured closed-loop response", deflection_limit_deg=limit_defl)),
        caption="Simulation on the design model against the rig with the same gain.",
        alt="simulation against rig")
    cmp2 = rep.figure(fig(f"fig{rep.next_figure}_full_vs_partial", overlay_figure(
        [("full-state", result.runs["full_state"], "#1f77b4"),
         ("partial-state", result.runs["partial_state"], "#ff7f0e")],
        title="Full- and partial-state feedback on the rig", deflection_limit_deg=limit_defl)),
        caption="The same LQR gain with all four states fed back, and with the link angle and "
        "rate gains set to zero.", alt="full against partial")
    sim, full, part = r["simulation"], r["full_state"], r["partial_state"]
    rep.paragraph(
        f"Simulation and rig (Figure {cmp1}): settling {sim['settling_time_s']:.3f} s simulated "
        f"against {full['settling_time_s']:.3f} s measured; overshoot "
        f"{sim['overshoot_percent']:.2f} % against {full['overshoot_percent']:.2f} %; largest "
        f"link deflection {sim['max_abs_link_deflection_deg']:.2f} deg against "
        f"{full['max_abs_link_deflection_deg']:.2f} deg. The rig's extra friction and the "
        "unmodelled bending modes account for the difference."
        if all(isinstance(x["settling_time_s"], float) for x in (sim, full)) else
        "The simulation or the rig run did not complete; see the figures.")
    if all(isinstance(x["max_abs_link_deflection_deg"], float) for x in (full, part)):
        ratio = part["max_abs_link_deflection_deg"] / max(full["max_abs_link_deflection_deg"],
                                                           1e-9)
        rep.paragraph(
            f"Full against partial-state feedback (Figure {cmp2}): without the α and "
            f"α̇ feedback the link deflects up to {part['max_abs_link_deflection_deg']:.2f}"
            f" deg, {ratio:.1f} times the {full['max_abs_link_deflection_deg']:.2f} deg of "
            "full-state feedback, and it keeps ringing after each step: the controller no "
            "longer sees the link, so nothing damps its vibration except the link's own small "
            "damping.")

    t2_rows = []
    for title, stage in (("LQR simulation", "simulation"), ("LQR implementation (rig)",
                                                            "full_state")):
        s = r[stage]
        t2_rows += [[f"<b>{title}</b>", "", "", ""],
                    ["LQR weighting matrix", "Q", f"diag({q_text})", ""],
                    ["", "R", f"{d['R'][0][0]:g}", ""],
                    ["LQR gain", "K", f"[{k_text}]", ""],
                    ["settling time", "ts", _num(s["settling_time_s"]), "s"],
                    ["percent overshoot", "PO", _num(s["overshoot_percent"]), "%"],
                    ["maximum deflection", "|α|max", _num(s["max_abs_link_deflection_deg"]),
                     "deg"]]
    rep.table(["description", "symbol", "value", "unit"], t2_rows,
              caption="Workbook Table 2: control results", raw_cells=True)

    cut = r["config"]["derivative_cutoff_rad_s"]
    rep.heading("Method notes", appendix=True)
    rep.paragraph(
        "Step metrics are measured for each step of the square wave against the commanded "
        "level, also for steps that start from -30 deg: settling time is the last exit from "
        f"the {sim['settling_band_percent']:g} % band around the target, measured from the "
        "switching instant of the square wave (before the rate limiter); overshoot is the "
        "excursion past the target as a percentage of the step size. The voltage is the "
        "controller's demand before the +-10 V clip, so a design that would saturate fails. "
        "Velocities are obtained on the rig and in simulation by the same filtered "
        f"differentiation of the measured angles (cut-offs: θ̇ {cut[0]:.0f} rad/s, α̇ "
        f"{cut[1]:.0f} rad/s). The α̇ filter is kept low because the strain gauge sees the "
        "second bending mode strongly, and feeding it back at high bandwidth destabilizes that "
        "mode. The link angle is zeroed on its first reading of each run. The short voltage "
        "bursts on the rig are single encoder counts (0.088 deg) differentiated by the θ̇ "
        "filter.", css_class="note")

    # --- vibration analysis of lab 003 (sections 7-11) ------------------------------------
    from flexlab.report.link_vibration import add_sections

    add_sections(rep, result, fig, first_section=7)
    return rep
