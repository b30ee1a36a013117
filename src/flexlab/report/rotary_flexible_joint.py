"""The report of the Rotary Flexible Joint lab, with the workbook's Tables 1 and 2.

The tracking figures are the link lab's, with the deflection panel labelled for the arm's
deflection across the joint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexlab.plotting.figures import Trace, overlay_figure, stacked_figure, tracking_figure
from flexlab.report.html import Report
from flexlab.report.rotary_designs import estimates_table, workbook_design_section
from flexlab.report.rotary_flexible_link import STAGE_TITLES
from flexlab.report.sections import (
    ReportContext,
    parameters_table,
    rig_note,
    settings_table,
    spec_check_table,
    summary_table,
    tracking_figures,
    validation_section,
)
from flexlab.report.text import matrix_mathml
from flexlab.report.text import poles_text as _poles
from flexlab.report.text import table_value as _num
from flexlab.units import DEG_PER_RAD

#: The deflection panel of this lab shows the arm across the spring joint.
ARM_LABEL = "arm deflection α (deg)"

def sweep_figure(run) -> Figure:
    """Setpoint, servo angle, arm deflection and voltage during the sine sweep."""
    t = run.time
    return stacked_figure([
        ("servo angle θ (deg)", [
            Trace(t, run["setpoint"] * DEG_PER_RAD, "sweep setpoint", "#555555", "--", 1.0),
            Trace(t, run["theta"] * DEG_PER_RAD, "θ (encoder)", "#1f77b4", width=1.0)], []),
        ("arm deflection α (deg)", [Trace(t, run["alpha"] * DEG_PER_RAD, "α", "#1f77b4",
                                          width=0.9)], []),
        ("motor voltage $V_m$ (V)", [Trace(t, run["voltage"], "applied", "k", width=0.8)], []),
    ], title="Sine sweep of the servo angle and the arm's response", xlabel="time (s)",
        height_ratios=(0.8, 1.0, 0.6))


def spectrum_figure(ident, *, true_frequency_Hz: float | None = None) -> Figure:
    """The power spectrum of alpha with the peak (and the twin's true frequency) marked."""
    s = ident.spectrum
    f, p = s.frequency_Hz, s.values
    lo, hi = ident.band_Hz
    keep = (f > 0) & (f <= 2 * hi)  # the DC bin is empty (mean removed)
    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    ax = fig.subplots()
    floor = max(float(np.percentile(p[keep], 1)), 1e-12 * float(p[keep].max()))
    ax.semilogy(f[keep], np.maximum(p[keep], floor), color="#1f77b4", lw=1.0,
                label="power spectrum of α")
    ax.set_ylim(bottom=0.5 * floor)
    top = ident.peaks[0]
    ax.plot([top.frequency_Hz], [top.value], "v", color="#d62728", ms=8,
            label=f"peak {top.frequency_Hz:.3f} Hz ({top.frequency_rad_s:.2f} rad/s)")
    if true_frequency_Hz is not None:
        ax.axvline(true_frequency_Hz, color="0.4", ls=":", lw=1.0,
                   label=f"twin's true f_n {true_frequency_Hz:.3f} Hz")
    ax.axvspan(lo, hi, color="0.9", zorder=0, label="band searched")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("power P = 2|Y|²/N (rad²)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"Power spectrum of the arm deflection (N = {s.n_samples}, FFT length "
                 f"{s.n_fft}, resolution {s.resolution_Hz * 1000:.1f} mHz)", fontsize=11)
    return fig


def identification_section(ctx: ReportContext) -> None:
    """Sec. 2: the sine sweep, its power spectrum and ``Ks`` from the peak."""
    r, rep = ctx.results, ctx.report
    ident = r["identification"]
    true = r["rig"].get("true_parameters", {})
    rep.heading("2. Finding the stiffness (sine sweep and power spectrum)")
    sw = ident["sweep"]
    n1 = ctx.figure("sine_sweep", sweep_figure(ctx.runs["sine_sweep"]),
                    caption=f"The servo tracks a {sw['amplitude_deg']:g} deg sine sweep from "
                    f"{sw['start_Hz']:g} to {sw['stop_Hz']:g} Hz over {sw['duration_s']:g} s "
                    "(PD loop on θ); the arm swings most where the sweep crosses its natural "
                    "frequency.", alt="sine sweep")
    n2 = ctx.figure("power_spectrum", spectrum_figure(
        ctx.result.part("identification").result,
        true_frequency_Hz=true.get("natural_frequency_Hz")),
        caption=f"Power spectrum of α from Figure {n1} (power-of-two FFT length, single-sided, "
        "workbook sec. 2.1.6), with the highest peak marked.", alt="power spectrum")
    rows = [["FFT length (samples in the record)", f"{ident['n_fft']} ({ident['n_samples']})", ""],
            ["frequency resolution", ident["resolution_Hz"], "Hz"],
            ["peak / median power in the band", ident["peak_to_median"], "-"],
            ["natural frequency f_n", ident["natural_frequency_Hz"], "Hz"],
            ["natural frequency ω_n", ident["natural_frequency_rad_s"], "rad/s"],
            ["arm inertia Jarm", ident["inertia_kg_m2"], "kg m^2"],
            ["stiffness Ks = Jarm ω_n²", ident["stiffness_Nm_per_rad"], "N m/rad"]]
    if "Ks" in true:
        rows += [["virtual rig's true Ks (for checking)", true["Ks"], "N m/rad"],
                 ["identification error in Ks",
                  100 * (ident["stiffness_Nm_per_rad"] / true["Ks"] - 1), "%"]]
    rep.table(["quantity", "value", "unit"], rows,
              caption=f"Identification from the spectrum of Figure {n2}")
    rep.table(["peak", "frequency (Hz)", "frequency (rad/s)", "power (rad²)"],
              [[i + 1, p["frequency_Hz"], p["frequency_rad_s"], p["power"]]
               for i, p in enumerate(ident["peaks"])], caption="Highest peaks of the spectrum")


def model_section(ctx: ReportContext) -> None:
    """Sec. 3: the lumped model (workbook Table 1)."""
    r, rep = ctx.results, ctx.report
    model, ident, used = r["model"], r["identification"], r["parameters"]["used"]
    rep.heading("3. Linear model")
    rep.paragraph("States x = [θ, α, θ̇, α̇], input Vm (V), outputs θ and α; T = ½ Jeq θ̇² + "
                  "½ Jarm (θ̇ + α̇)², V = ½ Ks α², motor torque of workbook 001 eq. 2.8.")
    rep.table(["description", "symbol", "value", "unit"], [
        ["natural frequency", "ω_n", ident["natural_frequency_rad_s"], "rad/s"],
        ["stiffness", "Ks", used["Ks"], "N m/rad"],
        *[["state-space matrix", k, matrix_mathml(model[k]), ""] for k in "ABCD"],
        ["open-loop poles", "OL", _poles(model["open_loop_poles"]), "rad/s"],
    ], caption="Workbook Table 1: modelling results", raw_cells=True)
    rep.paragraph(f"The open-loop system is {model['stability']}; the controllability matrix has "
                  f"rank {model['controllability_rank']} of 4.")


def placement_section(ctx: ReportContext) -> None:
    """Sec. 5: the companion-form pole placement, step by step."""
    d, rep = ctx.results["design"], ctx.report
    rep.heading("5. Pole placement (companion form)")
    rep.paragraph("Convention: T = [B, AB, A²B, A³B]; Ā, B̄ the companion matrices of "
                  "det(sI - A); Tc = T̄ their controllability matrix; W = T Tc⁻¹ (x = W x̄, "
                  "W⁻¹ A W = Ā, W⁻¹ B = B̄); Kc = K̄ = desired minus open-loop coefficients; "
                  "K = Kc W⁻¹; u = K (x_d - x). "
                  f"The gain agrees with scipy.signal.place_poles to "
                  f"{d['reference_relative_difference']:.1e} (relative).")
    spec = d["specification"]
    rep.table(["description", "symbol", "value"], [
        ["specification", "ζ, ω_n, p3, p4",
         f"{spec['zeta']:g}, {spec['wn_rad_s']:g} rad/s, "
         f"{', '.join(f'{p:g}' for p in spec['extra_poles'])}"],
        ["desired poles", "DP", _poles(d["desired_poles"])],
        ["desired characteristic polynomial", "", _polynomial(d["characteristic_polynomial"])],
        ["open-loop characteristic polynomial", "", _polynomial(d["open_loop_polynomial"])],
        ["controllability matrix", "T", matrix_mathml(d['T'])],
        ["companion matrices", "Ā", matrix_mathml(d['A_companion'])],
        ["", "B̄", matrix_mathml(np.reshape(d['B_companion'], (-1, 1)))],
        ["companion controllability matrix", "Tc", matrix_mathml(d['Tc'])],
        ["its inverse", "Tc⁻¹", matrix_mathml(d['Tc_inv'])],
        ["transformation matrix", "W", matrix_mathml(d['W'])],
        ["companion gain", "Kc", f"[{', '.join(f'{v:.5g}' for v in d['Kc'])}]"],
        ["control gain", "K", f"[{', '.join(f'{v:.5g}' for v in d['K'])}]"],
        ["closed-loop poles", "CLP", _poles(d["closed_loop_poles"])],
    ], caption="Pole-placement steps (workbook sec. 3.2.3-3.2.5)", raw_cells=True)


def _polynomial(c) -> str:
    return " + ".join(f"{v:.6g} s^{len(c) - 1 - i}" for i, v in enumerate(c))


def tracking_section(ctx: ReportContext) -> None:
    """Sec. 6: the tracking stages, the spec checks, full against partial, Table 2."""
    r = ctx.results
    lim_a = r["simulation"]["specs"]["deflection"]["limit"]
    lim_v = r["simulation"]["specs"]["voltage"]["limit"]
    amp = r["config"]["amplitude_deg"]
    ctx.report.heading("6. Closed-loop tracking")
    tracking_figures(
        ctx, STAGE_TITLES,
        lambda run, title: tracking_figure(run, title=title, deflection_limit_deg=lim_a,
                                           voltage_limit_V=lim_v, alpha_label=ARM_LABEL),
        lambda s: (f"tracking the +-{amp:g} deg square wave; ts {s['settling_time_s']:.3f} s, "
                   f"PO {s['overshoot_percent']:.2f} %, |α|max "
                   f"{s['max_abs_deflection_deg']:.2f} deg, |Vm|max "
                   f"{s['max_abs_voltage_V']:.2f} V."))
    spec_check_table(ctx, STAGE_TITLES)
    ctx.figure("full_vs_partial", overlay_figure(
        [("full-state", ctx.runs["full_state"], "#1f77b4"),
         ("partial-state", ctx.runs["partial_state"], "#ff7f0e")],
        title="Full- and partial-state feedback on the rig", deflection_limit_deg=lim_a,
        alpha_label=ARM_LABEL),
        caption="The placed gain with all four states, and with the α and α̇ gains set to "
        "zero: without them nothing damps the arm's swing.", alt="full against partial")
    _table2(ctx)


def _table2(ctx: ReportContext) -> None:
    r, d = ctx.results, ctx.results["design"]
    t2 = [["<b>Pre-lab</b>", "", "", ""],
          ["desired poles", "DP", _poles(d["desired_poles"]), "rad/s"],
          ["companion gain", "Kc", f"[{', '.join(f'{v:.4g}' for v in d['Kc'])}]", ""],
          ["<b>Control design</b>", "", "", ""],
          ["transformation matrix", "W", matrix_mathml(d['W']), ""],
          ["control gain", "K", f"[{', '.join(f'{v:.4g}' for v in d['K'])}]", ""],
          ["closed-loop poles", "CLP", _poles(d["closed_loop_poles"]), "rad/s"]]
    for title, st in (("Simulation", "simulation"),
                      ("Implementation (rig, full state)", "full_state"),
                      ("Implementation (rig, partial state)", "partial_state")):
        s = r[st]
        t2 += [[f"<b>{title}</b>", "", "", ""],
               ["settling time", "ts", _num(s["settling_time_s"]), "s"],
               ["percent overshoot", "PO", _num(s["overshoot_percent"]), "%"],
               ["maximum deflection", "|α|max", _num(s["max_abs_deflection_deg"]), "deg"],
               ["maximum voltage", "|Vm|max", _num(s["max_abs_voltage_V"]), "V"]]
    ctx.report.table(["description", "symbol", "value", "unit"], t2,
                     caption="Workbook Table 2: control results", raw_cells=True)


def velocity_section(ctx: ReportContext) -> None:
    """Sec. 7: the state estimates compared with one gain, and the workbook's poles."""
    ve = ctx.results.get("velocity_estimation")
    if not ve:
        return
    ctx.report.heading("7. State estimates and the workbook's poles")
    labels = {"kalman": "Kalman filter of the model", "observer": "high-gain observer",
              "filtered_derivative": "filtered derivative"}
    rows = [(labels[k] + (" (this run's)" if k.replace("observer", "high_gain_observer")
                          == ve.get("estimator", "").replace("-", "_") else ""), ve[k])
            for k in labels if isinstance(ve.get(k), dict) and "settling_time_s" in ve[k]]
    estimates_table(ctx, "7.1 State estimates compared", rows, note=(
        "The observers and filtered derivatives differentiate the encoder angles (bandwidths "
        f"{', '.join(f'{c:.0f}' for c in ve['cutoff_rad_s'])} rad/s); the Kalman filter "
        "estimates the state from both angles and the applied voltage. Fewer quantization "
        "steps reach the motor voltage with the model-based estimate."))
    workbook_design_section(ctx, "7.2 The workbook's poles")


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a joint lab ``result`` and write its figures to ``figures_dir``."""
    ctx = ReportContext.for_result(result, figures_dir, renderer=renderer,
                                   hide_truth=hide_truth)
    true = ctx.results["rig"].get("true_parameters", {})
    used = ctx.results["parameters"]["used"]
    rig_note(ctx, "Angles in degrees; computations in radians. α is the arm's deflection "
             "across the spring joint.")
    summary_table(ctx, STAGE_TITLES, caption="Specifications met (workbook 001 sec. 3.1)")
    settings_table(ctx)
    parameters_table(ctx, heading="1. Parameters", notes=(
        "Jarm = m1 L1²/3 + m2 L2²/12 + m2 d12² (parallel-axis theorem, pre-lab question 8). "
        "Sources: [SRV02-UM] SRV02 user manual; [WB001] Quanser Rotary Flexible Joint "
        "workbook, sec. 2.3.1; [RFJ-UM] ROTFLEX user manual.",))
    identification_section(ctx)
    model_section(ctx)
    validation_section(
        ctx, heading="4. Model validation", alpha_label=ARM_LABEL,
        reasons=["the rig's Coulomb friction on the load gear and the arm",
                 "a servo damping that differs from the catalog Beq"
                 + (f" (true {true['Beq']:.4f} against {used['Beq']:.4f})" if "Beq" in true
                    else ""),
                 "the springs' geometric nonlinearity", "encoder quantization"])
    placement_section(ctx)
    tracking_section(ctx)
    velocity_section(ctx)
    return ctx.report
