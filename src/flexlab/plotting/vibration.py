"""Figures of the link's vibration analysis: free oscillations, spectrum, mode shapes, Bode."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator

from flexlab.plotting.style import COLORS, styled, styled_figure
from flexlab.plotting.traces import Trace, draw_trace
from flexlab.units import DEG_PER_RAD

_CASE_COLORS = {"full_state": "#1f77b4", "partial_state": "#ff7f0e"}


@styled
def repeated_free_oscillation_figure(runs: Mapping[str, object], repeated) -> Figure:
    """One panel per perturbation location with the peaks used (lab 003, Results A.1)."""
    fig, axes = styled_figure(nrows=len(runs), panel_height_in=1.6, panel_titles=True,
                              title="Free oscillations with the servo held")
    for ax, (label, run), r in zip(axes, runs.items(), repeated.records, strict=True):
        h = [draw_trace(ax, Trace(run.time, run["alpha"] * DEG_PER_RAD, "measured α",
                                  COLORS["measured"], width=0.9))]
        h += ax.plot(r.peak_times_s, (np.asarray(r.peak_values) + r.offset) * DEG_PER_RAD, "v",
                     color=COLORS["model"], ms=4.5, zorder=4)
        ax.set_ylabel("α (deg)")
        ax.set_title(f"perturbed at the {label}: δ = {r.log_decrement:.4f}, "
                     f"T_osc = {r.period_s:.4f} s")
        ax.legend(h, ["measured α", f"peaks used ({len(r.peak_times_s)})"], loc="upper right")
    axes[-1].set_xlabel("time (s)")
    return fig


@styled
def spectrum_figure(spectrum, peaks: Sequence, *, theory_Hz: Sequence[float] = (),
                    max_frequency_Hz: float = 30.0) -> Figure:
    """Single-sided amplitude spectrum of α with the dominant peaks marked."""
    fig, (ax,) = styled_figure(panel_height_in=2.6, title="Single-sided amplitude spectrum "
                               "of α under the chirp voltage")
    f = spectrum.frequency_Hz
    keep = f <= max_frequency_Hz
    ax.plot(f[keep], spectrum.values[keep] * DEG_PER_RAD, color="#1f77b4", lw=0.8,
            label="|α| spectrum")
    for i, p in enumerate(peaks, start=1):
        y = p.value * DEG_PER_RAD
        ax.plot([p.frequency_Hz], [y], "v", color="#d62728", ms=7,
                label="dominant peaks" if i == 1 else None)
        ax.annotate(f"peak {i}: {p.frequency_Hz:.2f} Hz, {y:.3f} deg",
                    (p.frequency_Hz, y), textcoords="offset points", xytext=(8, 4))
    for i, fh in enumerate(theory_Hz, start=1):
        if fh <= max_frequency_Hz:
            ax.axvline(fh, color="0.4", ls="--", lw=0.9,
                       label="beam theory (clamped)" if i == 1 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|amplitude α| (deg)")
    ax.set_xlim(0, max_frequency_Hz)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


@styled
def theory_mode_shapes_figure(theory) -> Figure:
    """Clamped-free mode shapes of beam theory (``flexlab beam --plot``), one panel per mode.

    ``theory`` is a :class:`~flexlab.labs.link_vibration_results.BeamTheory` (``beta_L``,
    ``natural_frequencies_rad_s``, ``node_positions``).
    """
    from flexlab.plants import beam

    n = len(theory.beta_L)
    fig, axes = styled_figure(nrows=n, panel_height_in=2.0, panel_titles=True,
                              title="Clamped-free mode shapes, eq. 1.25")
    xs = np.linspace(0.0, 1.0, 401)
    for i, ax in enumerate(axes):
        v = beam.mode_shape(xs, theory.beta_L[i], 1.0)
        v = v / np.max(np.abs(v))
        v = -v if v[-1] < 0 else v
        nodes = theory.node_positions[i]
        ax.plot(xs, v, "--", color="0.3", lw=1.3, label="theory, eq. 1.25")
        for x in nodes:
            ax.plot([x], [0], "o", mfc="none", color="0.3", ms=8)
        ax.set_title(f"mode {i + 1} ({theory.natural_frequencies_rad_s[i]:.1f} rad/s): nodes at "
                     f"x/L = {', '.join(f'{x:.4f}' for x in nodes) or 'none'}", fontsize=8)
        ax.axhline(0, color="0.6", lw=0.7)
        ax.set_ylabel("v(x) / max|v|")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("position along the link x/L")
    return fig


@styled
def mode_shape_figure(shapes: Sequence) -> Figure:
    """Theoretical (eq. 1.25) and measured shapes with their nodes, one panel per mode."""
    twin = all(getattr(s, "basis", "twin") == "twin" for s in shapes)
    fig, axes = styled_figure(nrows=len(shapes), panel_height_in=2.0, panel_titles=True,
                              title="Mode shapes: theory (clamped link) and the virtual rig"
                              if twin else "Mode shapes: theory and the measured frequency")
    for ax, s in zip(axes, shapes, strict=True):
        ax.plot(s.x_over_L, s.theory, "--", color="0.3", lw=1.3, label="theory, eq. 1.25")
        ax.plot(s.x_over_L, s.measured, color="#1f77b4", lw=1.5,
                label=f"rig, relative to the hub (sine at {s.frequency_rad_s:.1f} rad/s)"
                if twin else f"eq. 1.25 at the measured {s.frequency_rad_s:.1f} rad/s")
        if not twin:
            for n in s.seen_nodes:
                ax.plot([n], [0], "+", color="#2ca02c", ms=10, mew=2)
        if s.seen is not None:
            ax.plot(s.x_over_L, s.seen, color="#2ca02c", lw=1.2, ls="-.",
                    label="rig, as seen from the bench (hub rotation included)")
            for n in s.seen_nodes:
                ax.plot([n], [0], "+", color="#2ca02c", ms=10, mew=2)
        for n in s.theory_nodes:
            ax.plot([n], [0], "o", mfc="none", color="0.3", ms=8)
        for n in s.measured_nodes:
            ax.plot([n], [0], "x", color="#d62728", ms=8, mew=2)

        def fmt(nodes):
            return ", ".join(f"{n:.3f}" for n in nodes) or "none"

        seen = f", {fmt(s.seen_nodes)} (seen, +)" if s.seen is not None or not twin else ""
        ax.set_title(f"mode {s.mode}: nodes at x/L = {fmt(s.theory_nodes)} (theory, o), "
                     f"{fmt(s.measured_nodes)} ({'relative' if twin else 'measured'}, x)"
                     f"{seen}")
        ax.axhline(0, color="0.6", lw=0.7)
        ax.set_ylabel("v(x) / max|v|")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left")
    axes[-1].set_xlabel("position along the link x/L")
    return fig


@styled
def bode_figure(analyses: Mapping[str, object], *, which: str) -> Figure:
    """Bode plots of full- and partial-state feedback.

    ``which="closed"``: magnitude and phase of the closed loop θ_d → θ; ``"loop"``: of
    L(s) = K (sI - A)^-1 B; ``"both"``: the closed loop's magnitude above the loop's
    magnitude and phase (one figure for the bandwidth and the margins).
    """
    if which not in ("closed", "loop", "both"):
        raise ValueError(f"which must be 'closed', 'loop' or 'both'; got {which!r}")
    titles = {"closed": "Closed loop θ_d → θ",
              "loop": "Loop broken at the plant input, L(s) = K (sI - A)^-1 B",
              "both": "Closed loop θ_d → θ, and the loop broken at the plant input"}
    panels = {"closed": ("closed", "closed phase"), "loop": ("loop", "loop phase"),
              "both": ("closed", "loop", "loop phase")}[which]
    fig, axes = styled_figure(nrows=len(panels), panel_height_in=1.7, title=titles[which],
                              panel_titles=which == "both")
    for ax, panel in zip(axes, panels, strict=True):
        _bode_panel(ax, analyses, panel, titled=which == "both")
    axes[-1].set_xlabel("frequency ω (rad/s)")
    return fig


def _bode_panel(ax, analyses: Mapping[str, object], panel: str, *, titled: bool) -> None:
    loop = panel.startswith("loop")
    phase = panel.endswith("phase")
    for row, (name, a) in enumerate(analyses.items()):
        H = a.loop if loop else a.closed_loop
        color = _CASE_COLORS.get(name)
        y = np.degrees(np.unwrap(np.angle(H))) if phase else 20 * np.log10(np.abs(H))
        ax.semilogx(a.omega, y, color=color, label=a.label)
        if not loop and not phase and math.isfinite(a.bandwidth_rad_s):
            ax.axvline(a.bandwidth_rad_s, color=color, ls=":", lw=1.0)
            ax.annotate(f"ω_B = {a.bandwidth_rad_s:.2f} rad/s", (a.bandwidth_rad_s, -3),
                        textcoords="offset points",
                        xytext=(4, -14 if name == "full_state" else 4), fontsize=7.5,
                        color=color)
        mg = getattr(a, "margins", None)
        if loop and not phase and math.isfinite(mg.gain_crossover_rad_s):
            ax.plot([mg.gain_crossover_rad_s], [0], "o", color=color, ms=5)
        if loop and phase:
            gm, pm = mg.gain_margin_dB, mg.phase_margin_deg
            ax.text(0.98, 0.16 + 0.12 * row,
                    f"{a.label}: PM = {'∞' if math.isinf(pm) else f'{pm:.1f}°'} at "
                    f"{mg.gain_crossover_rad_s:.1f} rad/s, GM = "
                    f"{'∞' if math.isinf(gm) else f'{gm:.1f} dB'}",
                    transform=ax.transAxes, ha="right", fontsize=7.5, color=color)
    if phase:
        if loop:
            ax.axhline(-180, color="0.5", ls="--", lw=0.8, label="-180°")
        ax.set_ylabel("phase (deg)")
    else:
        ref = 0.0 if loop else -3.0
        ax.axhline(ref, color="0.5", ls="--", lw=0.8, label=f"{ref:g} dB")
        ax.set_ylabel("magnitude (dB)")
    if titled:
        ax.set_title({"closed": "closed loop θ_d → θ", "loop": "loop L(jω): magnitude",
                      "loop phase": "loop L(jω): phase"}[panel], fontsize=8, loc="left")
    ax.xaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    ax.grid(True, which="major", alpha=0.3)
    ax.grid(True, which="minor", alpha=0.12)
    if not titled or panel == "closed":  # one legend: the panels show the same two loops
        ax.legend(loc="upper left" if phase else "lower left")
