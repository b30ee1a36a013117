"""The report of the Rotary Flexible Joint lab, in the shape of workbook 001's template.

Objectives; modelling (sec. 2: the sine sweep and its power spectrum, the model and its
validation) and control design (sec. 3: pole placement through the companion form, the
placement study, simulation, implementation, partial-state feedback), each with its
procedure, pre-lab questions, results (Tables 1 and 2 filled), analysis and conclusions;
the conclusions with every specification's verdict; method notes and parameters in the
appendix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexlab.plotting.figures import Trace, stacked_figure
from flexlab.plotting.style import COLORS, styled, styled_figure
from flexlab.plotting.traces import draw_trace
from flexlab.report import design_work as dw
from flexlab.report import equations as eq
from flexlab.report.html import Report
from flexlab.report.joint_control import control_section
from flexlab.report.rotary_sections import STAGE_TITLES, modelling_section
from flexlab.report.sections import ReportContext, identification_table, lab_report
from flexlab.report.workbook import conclusions
from flexlab.units import DEG_PER_RAD

__all__ = ["ARM_LABEL", "build", "spectrum_figure", "sweep_figure"]

#: The deflection panel of this lab shows the arm across the spring joint.
ARM_LABEL = "arm deflection α (deg)"


def sweep_figure(run) -> Figure:
    """Setpoint, servo angle, arm deflection and voltage during the sine sweep."""
    t = run.time
    return stacked_figure([
        ("θ (deg)", [
            Trace(t, run["setpoint"] * DEG_PER_RAD, "sweep setpoint", COLORS["setpoint"],
                  (0, (6.0, 2.0, 1.5, 2.0)), 1.0),
            Trace(t, run["theta"] * DEG_PER_RAD, "θ (encoder)", COLORS["measured"], width=1.0)],
         []),
        ("α (deg)", [Trace(t, run["alpha"] * DEG_PER_RAD, "α", COLORS["measured"],
                           width=0.9)], []),
        ("Vm (V)", [Trace(t, run["voltage"], "applied", COLORS["input"], width=0.8)], []),
    ], title="Sine sweep of the servo angle and the arm's response", xlabel="time (s)",
        height_ratios=(0.8, 1.0, 0.6))


@styled
def spectrum_figure(ident, *, true_frequency_Hz: float | None = None) -> Figure:
    """The power spectrum of alpha with the peak (and the twin's true frequency) marked."""
    s = ident.spectrum
    f, p = s.frequency_Hz, s.values
    lo, hi = ident.band_Hz
    keep = (f > 0) & (f <= 2 * hi)  # the DC bin is empty (mean removed)
    fig, (ax,) = styled_figure(panel_height_in=2.6, title=(
        f"Power spectrum of the arm deflection (N = {s.n_samples}, FFT length {s.n_fft}, "
        f"resolution {s.resolution_Hz * 1000:.1f} mHz)"))
    floor = max(float(np.percentile(p[keep], 1)), 1e-12 * float(p[keep].max()))
    ax.set_yscale("log")
    handle = draw_trace(ax, Trace(f[keep], np.maximum(p[keep], floor), "power spectrum of α",
                                  COLORS["measured"], width=1.0))
    ax.set_ylim(bottom=0.5 * floor)
    top = ident.peaks[0]
    handles = [handle, *ax.plot([top.frequency_Hz], [top.value], "v", color=COLORS["model"],
                                ms=7)]
    labels = ["power spectrum of α",
              f"peak {top.frequency_Hz:.3f} Hz ({top.frequency_rad_s:.2f} rad/s)"]
    if true_frequency_Hz is not None:
        handles.append(ax.axvline(true_frequency_Hz, color="0.4", ls=":", lw=1.0))
        labels.append(f"twin's true f_n {true_frequency_Hz:.3f} Hz")
    handles.append(ax.axvspan(lo, hi, color="0.92", zorder=0))
    labels.append("band searched")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("power P = 2|Y|²/N (rad²)")
    ax.legend(handles, labels, loc="upper right")
    return fig


#: The objectives: a sentence and its list.
OBJECTIVES = ("The goal is to turn the servo to a commanded angle while keeping the arm on its "
              "spring joint from swinging. On the way:", [
                  "model the servo and the arm with the Lagrange method and find the linear "
                  "state-space model;",
                  "find the joint's stiffness from the power spectrum of a sine-sweep "
                  "response, and validate the model against the rig;",
                  "place the closed-loop poles through the companion form, and see what each "
                  "pole does (a placement study in simulation);",
                  "simulate the closed loop, run it on the rig, and assess partial-state "
                  "feedback."])


def _stiffness_results(ctx: ReportContext) -> None:
    rep, ident = ctx.report, ctx.results["identification"]
    true = ctx.results["rig"].get("true_parameters", {})
    n1 = ctx.figure("sine_sweep", sweep_figure(ctx.runs["sine_sweep"]),
                    caption="Step 3: the servo tracks the sine sweep; the arm swings most where "
                    "the sweep crosses its natural frequency.", alt="sine sweep")
    n2 = ctx.figure("power_spectrum", spectrum_figure(
        ctx.result.part("identification").result,
        true_frequency_Hz=true.get("natural_frequency_Hz")),
        caption=f"Step 4: power spectrum of α from Figure {n1}, with the highest peak marked.",
        alt="power spectrum")
    rows = [["FFT length (samples in the record)", f"{ident['n_fft']} ({ident['n_samples']})", ""],
            ["frequency resolution", ident["resolution_Hz"], "Hz"],
            ["peak / median power in the band", ident["peak_to_median"], "-"],
            ["natural frequency f_n", ident["natural_frequency_Hz"], "Hz"],
            ["natural frequency ω_n", ident["natural_frequency_rad_s"], "rad/s"],
            ["arm inertia Jarm", ident["inertia_kg_m2"], "kg m^2"],
            ["stiffness Ks = Jarm ω_n²", ident["stiffness_Nm_per_rad"], "N m/rad"]]
    identification_table(ctx, rows, identified_Ks=ident["stiffness_Nm_per_rad"],
                         unit="N m/rad",
                         caption=f"Steps 5-7: identification from the spectrum of Figure {n2}")
    rep.table(["peak", "frequency (Hz)", "frequency (rad/s)", "power (rad²)"],
              [[i + 1, p["frequency_Hz"], p["frequency_rad_s"], p["power"]]
               for i, p in enumerate(ident["peaks"])], caption="Highest peaks of the spectrum")


def _modelling(ctx: ReportContext) -> None:
    r = ctx.results
    ident, used, val = r["identification"], r["parameters"]["used"], r["validation"]
    true = r["rig"].get("true_parameters", {})
    sw = ident["sweep"]
    modelling_section(
        ctx, body="arm", J="J_{arm}", alpha_label=ARM_LABEL,
        stiffness_goal="joint's stiffness Ks, from the frequency at which the arm swings most.",
        stiffness_steps=[
            f"The servo tracks a {sw['amplitude_deg']:g} deg sine sweep from "
            f"{sw['start_Hz']:g} to {sw['stop_Hz']:g} Hz over {sw['duration_s']:g} s (a stiff "
            "PD loop on θ), and the arm's deflection α is recorded (step 3).",
            "The power spectrum of α (an FFT over a power-of-two length) peaks at the natural "
            "frequency (steps 4-5).",
            "The arm's inertia comes from the parallel-axis theorem, and Ks = Jarm ω_n² "
            "(steps 6-7)."],
        validation_steps=[
            f"A {val['step']['input_V']:g} V step and then a {val['pulse']['input_V']:g} V "
            "pulse go into the rig and the model at once (steps 9-13).",
            "The measured and simulated θ and α are compared (steps 14-15)."],
        question_8=(
            "The moment of inertia of the arm in terms of its lengths and masses.",
            eq.ARM_INERTIA[0],
            f"The long arm (m1 = {used['m1']:g} kg, L1 = {used['L1']:g} m) turns about its "
            f"end; the short arm (m2 = {used['m2']:g} kg, L2 = {used['L2']:g} m) about its "
            f"centre, d12 = {used['d12']:g} m from the pivot: Jarm = {used['Jarm']:.4g} kg m²."),
        stiffness_results=_stiffness_results,
        stiffness_analysis=(
            "The stiffness (steps 4-7). The power of a signal, its discrete estimate over the "
            "FFT's bins, and the stiffness from the peak:",
            eq.POWER_SPECTRUM,
            f"The highest peak lies at f_n = {ident['natural_frequency_Hz']:.4f} Hz (ω_n = "
            f"{ident['natural_frequency_rad_s']:.3f} rad/s), {ident['peak_to_median']:.0f} "
            "times the median power of the band; the damping is low, so the damped frequency "
            "the sweep finds is taken as ω_n (step 5). Ks = Jarm ω_n² = "
            f"{used['Jarm']:.4g} × {ident['natural_frequency_rad_s']:.3f}² = "
            f"{ident['stiffness_Nm_per_rad']:.4f} N m/rad. The resolution of "
            f"{1000 * ident['resolution_Hz']:.1f} mHz bounds the error of f_n, about "
            f"{100 * ident['resolution_Hz'] / ident['natural_frequency_Hz']:.1f} % of it "
            "(twice that in Ks)."),
        validation_reasons=[
            "the rig's Coulomb friction on the load gear and the arm",
            "a servo damping that differs from the catalog Beq"
            + (f" (true {true['Beq']:.4f} against {used['Beq']:.4f})" if "Beq" in true else ""),
            "the springs' geometric nonlinearity", "encoder quantization"])


#: Why a stage can miss a specification, for the conclusions.
WHY = {"partial_state": "without the α and α̇ feedback nothing damps the arm's swing",
       "full_state": "the rig has friction the design model lacks",
       "simulation": "the placed poles do not meet the specification on the model itself"}


def _conclusions(ctx: ReportContext) -> None:
    rep, r = ctx.report, ctx.results
    conclusions(rep, r, STAGE_TITLES, WHY, caption=f"workbook 001 sec. 3.1, ±"
                f"{r['config']['amplitude_deg']:g} deg square wave, "
                f"{r['simulation']['settling_band_percent']:g} % settling band",
                all_met="Every specification is met in simulation and on the rig, with full- "
                "and partial-state feedback.")
    d, _ = dw.study(ctx)
    if d is not None:
        v = d["implemented"].get("values") or {}
        poles = (f": ζ = {v['zeta']:g}, ωn = {v['wn']:g} rad/s, extra poles {v['p3']:g} and "
                 f"{v['p4']:g} rad/s" if {"zeta", "wn", "p3", "p4"} <= set(v) else "")
        rep.paragraph(f"The rig ran {d['implemented']['label']}{poles}; the design came from "
                      f"{d['implemented']['author']}.")


def notes_text(results) -> str:
    """How the joint lab's numbers are measured."""
    band = results["simulation"]["settling_band_percent"]
    cut = results["config"]["observer_cutoff_rad_s"]
    return (
        "Step metrics are measured for each step of the square wave against the commanded "
        f"level, with a {band:g} % band (workbook 001 sec. 3.1: the angle must settle within "
        "4 % of its final value); the first step, from rest and half the size, is listed but "
        "not counted. The voltage is the controller's demand before the ±10 V clip. The "
        "velocities come from high-gain observers wc² s/(s² + 2ζ wc s + wc²) at "
        f"{cut[0]:.0f} and {cut[1]:.0f} rad/s on the encoder angles, on the rig and in "
        "simulation alike. The power spectrum removes the record's mean first, so that the "
        "DC bin does not hide the resonance. Long, dense traces are drawn as a band (the "
        "smallest and largest sample of each pixel column) around their mean.")


def build(result, *, figures_dir: Path, renderer=None, hide_truth: bool = False) -> Report:
    """Assemble the report of a joint lab ``result`` and write its figures to ``figures_dir``."""
    return lab_report(
        result, figures_dir, renderer=renderer, hide_truth=hide_truth,
        units_text="Angles in degrees; computations in radians. α is the arm's deflection "
        "across the spring joint.", lab_objectives=OBJECTIVES,
        sections=(_modelling, control_section, _conclusions), notes=notes_text,
        parameter_notes=(
            "Jarm = m1 L1²/3 + m2 L2²/12 + m2 d12² (parallel-axis theorem, pre-lab question "
            "8). Sources: [SRV02-UM] SRV02 user manual; [WB001] Quanser Rotary Flexible Joint "
            "workbook, sec. 2.3.1; [RFJ-UM] ROTFLEX user manual.",))
