"""Figures for the lab reports: time responses in stacked panels with units."""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexlab.runs import Run
from flexlab.units import DEG_PER_RAD

_COLORS = {"measured": "#1f77b4", "model": "#d62728", "setpoint": "#555555",
           "full": "#1f77b4", "partial": "#ff7f0e", "simulation": "#2ca02c"}


@dataclass(frozen=True)
class Trace:
    """One line: time, values (already in display units), label and style."""

    time: np.ndarray
    values: np.ndarray
    label: str
    color: str | None = None
    style: str = "-"
    width: float = 1.3


def stacked_figure(panels: Sequence[tuple[str, Sequence[Trace], Sequence[float]]], *,
                   title: str, xlabel: str = "time (s)", height_per_panel: float = 2.2,
                   height_ratios: Sequence[float] | None = None) -> Figure:
    """Panels sharing the time axis.

    Parameters
    ----------
    panels : sequence of (ylabel, traces, limit_lines)
        Each panel's y label (with unit), its traces, and horizontal lines to draw
        (e.g. a specification limit; drawn dashed grey and labelled "limit").
    title : str
        Figure title.
    height_ratios : sequence of float, optional
        Relative panel heights (default: all equal).
    """
    ratios = list(height_ratios) if height_ratios is not None else [1.0] * len(panels)
    fig = Figure(figsize=(8.0, 0.8 + height_per_panel * sum(ratios)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False,
                        gridspec_kw={"height_ratios": ratios})[:, 0]
    for ax, (ylabel, traces, limits) in zip(axes, panels, strict=True):
        for tr in traces:
            ax.plot(tr.time, tr.values, tr.style, color=tr.color, lw=tr.width, label=tr.label)
        for i, lim in enumerate(limits):
            ax.axhline(lim, color="0.45", ls="--", lw=0.9, label="spec limit" if i == 0 else None)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if len(traces) > 1 or limits:
            ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=11)
    return fig


def free_oscillation_figure(run: Run, ident) -> Figure:
    """The free-oscillation record with the peaks used for identification.

    ``ident`` is the identification as results.json has it (``peak_times_s``,
    ``peak_values_rad``, ``offset_rad``, ``n_periods``, ``natural_frequency_rad_s``,
    ``damping_ratio``).
    """
    t = run.time
    a = run["alpha"] * DEG_PER_RAD
    fig = Figure(figsize=(8.0, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(t, a, color=_COLORS["measured"], lw=1.0, label="measured link angle")
    offset = float(ident["offset_rad"])
    peaks_t = np.asarray(ident["peak_times_s"], dtype=float)
    peaks_y = (np.asarray(ident["peak_values_rad"], dtype=float) + offset) * DEG_PER_RAD
    ax.plot(peaks_t, peaks_y, "v", color=_COLORS["model"], ms=6,
            label=f"peaks used ({len(peaks_t)} peaks, {ident['n_periods']} periods)")
    ax.axhline(offset * DEG_PER_RAD, color="0.45", ls=":", lw=0.9, label="rest offset")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("link angle α (deg)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"Free oscillation, servo held: $\\omega_n$ = "
                 f"{ident['natural_frequency_rad_s']:.2f} rad/s, ζ = {ident['damping_ratio']:.4f}",
                 fontsize=10)
    return fig


#: The y label of the deflection panel: the link's, or the joint arm's.
LINK_ANGLE_LABEL = "link angle α (deg)"


def validation_figure(run: Run, *, title: str, alpha_offset: float = 0.0,
                      alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Rig and model side by side for an open-loop voltage input.

    ``alpha_offset`` (rad) is subtracted from the measured link angle (a gauge offset).
    """
    t = run.time
    return stacked_figure([
        ("servo angle θ (deg)", [
            Trace(t, run["theta"] * DEG_PER_RAD, "measured (rig)", _COLORS["measured"]),
            Trace(t, run["theta_model"] * DEG_PER_RAD, "model", _COLORS["model"], "--")], []),
        (alpha_label, [
            Trace(t, (run["alpha"] - alpha_offset) * DEG_PER_RAD, "measured (rig)",
                  _COLORS["measured"], width=1.0),
            Trace(t, run["alpha_model"] * DEG_PER_RAD, "model", _COLORS["model"], "--")], []),
        ("motor voltage $V_m$ (V)", [Trace(t, run["voltage"], "input", "k")], []),
    ], title=title, height_ratios=(1.0, 1.0, 0.55))


def tracking_figure(run: Run, *, title: str, deflection_limit_deg: float,
                    voltage_limit_V: float, alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Setpoint and servo angle, link angle, and voltage of a tracking run."""
    t = run.time
    volts = [Trace(t, run["voltage"], "applied", "k")]
    if "voltage_demand" in run and not np.allclose(run["voltage_demand"], run["voltage"],
                                                   equal_nan=True):
        volts.append(Trace(t, run["voltage_demand"], "controller demand", "#9467bd", ":"))
    return stacked_figure([
        ("servo angle θ (deg)", [
            Trace(t, run["setpoint"] * DEG_PER_RAD, "setpoint", _COLORS["setpoint"], "--", 1.0),
            Trace(t, run["theta"] * DEG_PER_RAD, "θ", _COLORS["measured"])], []),
        (alpha_label, [Trace(t, run["alpha"] * DEG_PER_RAD, "α",
                                          _COLORS["measured"], width=1.0)],
         [deflection_limit_deg, -deflection_limit_deg]),
        ("motor voltage $V_m$ (V)", volts, [voltage_limit_V, -voltage_limit_V]),
    ], title=title)


def overlay_figure(runs: Sequence[tuple[str, Run, str]], *, title: str,
                   deflection_limit_deg: float | None = None,
                   alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Several tracking runs overlaid: servo angle, link angle and voltage."""
    first = runs[0][1]
    theta = [Trace(first.time, first["setpoint"] * DEG_PER_RAD, "setpoint", _COLORS["setpoint"],
                   "--", 1.0)]
    alpha, volt = [], []
    for label, run, color in runs:
        theta.append(Trace(run.time, run["theta"] * DEG_PER_RAD, label, color))
        alpha.append(Trace(run.time, run["alpha"] * DEG_PER_RAD, label, color, width=1.0))
        volt.append(Trace(run.time, run["voltage"], label, color, width=1.0))
    limits = [] if deflection_limit_deg is None else [deflection_limit_deg, -deflection_limit_deg]
    return stacked_figure([("servo angle θ (deg)", theta, []),
                           (alpha_label, alpha, limits),
                           ("motor voltage $V_m$ (V)", volt, [])], title=title)


def save_png(fig: Figure, path: str | Path, *, dpi: int = 110) -> bytes:
    """Render ``fig`` to PNG, write it to ``path`` and return the bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    data = buf.getvalue()
    Path(path).write_bytes(data)
    return data
