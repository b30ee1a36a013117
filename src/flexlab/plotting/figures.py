"""Figures for the lab reports: time responses in stacked panels with units.

Every figure uses the house style (:mod:`flexlab.plotting.style`); long traces are
drawn as min/max envelopes (:mod:`flexlab.plotting.envelope`); a simulated trace is
drawn dashed above the measured one so that neither hides the other.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexlab.plotting.render import freeze_layout
from flexlab.plotting.style import (
    COLORS,
    LINESTYLES,
    PNG_DPI,
    ZORDER,
    figure_style,
    styled,
    styled_figure,
)
from flexlab.plotting.traces import Trace, draw_trace
from flexlab.runs import Run
from flexlab.units import DEG_PER_RAD

__all__ = ["LINK_ANGLE_LABEL", "Trace", "free_oscillation_figure", "is_simulated",
           "overlay_figure", "save_png", "setpoint_trace", "stacked_figure", "tracking_figure",
           "validation_figure"]

_COLORS = COLORS


@styled
def stacked_figure(panels: Sequence[tuple[str, Sequence[Trace], Sequence[float]]], *,
                   title: str, xlabel: str = "time (s)", height_per_panel: float = 2.2,
                   height_ratios: Sequence[float] | None = None,
                   legends: str = "each") -> Figure:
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
    legends : {"each", "first"}
        A legend in every panel with more than one line, or only in the first (when the
        panels show the same runs: a legend costs as much to draw as a panel's traces).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 101)
    >>> fig = stacked_figure([("y (m)", [Trace(t, t, "y")], [0.5])], title="demo")
    >>> len(fig.axes)
    1
    """
    fig, axes = styled_figure(nrows=len(panels), panel_height_in=height_per_panel * 0.7,
                              height_ratios=height_ratios, title=title)
    for i, (ax, (ylabel, traces, limits)) in enumerate(zip(axes, panels, strict=True)):
        handles, labels = [], []
        for tr in traces:
            handles.append(draw_trace(ax, tr))
            labels.append(tr.label)
        for i, lim in enumerate(limits):
            line = ax.axhline(lim, color=COLORS["limit"], ls=LINESTYLES["limit"], lw=0.9,
                              zorder=ZORDER["limit"])
            if i == 0:
                handles.append(line)
                labels.append("spec limit")
        ax.set_ylabel(ylabel)
        if (len(traces) > 1 or limits) and (legends == "each" or i == 0):
            ax.legend(handles, labels, loc="upper right")
    axes[-1].set_xlabel(xlabel)
    return fig


#: Kinds of rig whose runs are simulations (``run.meta["rig"]["kind"]``).
SIMULATED_KINDS = ("linear model",)


def is_simulated(run: Run) -> bool:
    """Whether ``run`` comes from a model (a simulation) rather than a rig."""
    rig = run.meta.get("rig")
    return isinstance(rig, dict) and rig.get("kind") in SIMULATED_KINDS


@styled
def free_oscillation_figure(run: Run, ident) -> Figure:
    """The free-oscillation record with the peaks used for identification.

    ``ident`` is the identification as results.json has it (``peak_times_s``,
    ``peak_values_rad``, ``offset_rad``, ``n_periods``, ``natural_frequency_rad_s``,
    ``damping_ratio``).
    """
    t = run.time
    a = run["alpha"] * DEG_PER_RAD
    offset = float(ident["offset_rad"])
    fig, (ax,) = styled_figure(panel_height_in=2.5, title=(
        f"Free oscillation, servo held: ωn = {ident['natural_frequency_rad_s']:.2f} "
        f"rad/s, ζ = {ident['damping_ratio']:.4f}"))
    h = [draw_trace(ax, Trace(t, a, "measured link angle", COLORS["measured"], width=1.0))]
    peaks_t = np.asarray(ident["peak_times_s"], dtype=float)
    peaks_y = (np.asarray(ident["peak_values_rad"], dtype=float) + offset) * DEG_PER_RAD
    h += ax.plot(peaks_t, peaks_y, "v", color=COLORS["model"], ms=5, zorder=4)
    h.append(ax.axhline(offset * DEG_PER_RAD, color=COLORS["limit"], ls=":", lw=0.9))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("link angle α (deg)")
    ax.legend(h, ["measured link angle",
                  f"peaks used ({len(peaks_t)} peaks, {ident['n_periods']} periods)",
                  "rest offset"], loc="upper right")
    return fig


#: The y label of the deflection panel: the link's, or the joint arm's.
LINK_ANGLE_LABEL = "link angle α (deg)"


def setpoint_trace(t, values, label: str = "setpoint") -> Trace:
    """A setpoint in the house style: grey, dash-dotted, under the measurement."""
    return Trace(t, values, label, COLORS["setpoint"], LINESTYLES["setpoint"], 1.0,
                 zorder=ZORDER["setpoint"])


def validation_figure(run: Run, *, title: str, alpha_offset: float = 0.0,
                      alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Rig and model side by side for an open-loop voltage input.

    ``alpha_offset`` (rad) is subtracted from the measured link angle (a gauge offset).
    The model is drawn dashed above the measurement.
    """
    t = run.time
    model = LINESTYLES["model"]
    return stacked_figure([
        ("servo angle θ (deg)", [
            Trace(t, run["theta"] * DEG_PER_RAD, "measured (rig)", COLORS["measured"]),
            Trace(t, run["theta_model"] * DEG_PER_RAD, "model", COLORS["model"], model)], []),
        (alpha_label, [
            Trace(t, (run["alpha"] - alpha_offset) * DEG_PER_RAD, "measured (rig)",
                  COLORS["measured"], width=1.1),
            Trace(t, run["alpha_model"] * DEG_PER_RAD, "model", COLORS["model"], model)], []),
        ("Vm (V)", [Trace(t, run["voltage"], "input", COLORS["input"], width=1.0)], []),
    ], title=title, height_ratios=(1.0, 1.0, 0.55))


def _voltage_traces(run: Run, label: str = "applied") -> list[Trace]:
    t = run.time
    volts = [Trace(t, run["voltage"], label, COLORS["input"], width=1.0)]
    if "voltage_demand" in run and not np.allclose(run["voltage_demand"], run["voltage"],
                                                   equal_nan=True):
        volts.append(Trace(t, run["voltage_demand"], "controller demand", COLORS["demand"],
                           LINESTYLES["demand"], 1.0, zorder=ZORDER["demand"]))
    return volts


def tracking_figure(run: Run, *, title: str, deflection_limit_deg: float,
                    voltage_limit_V: float, alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Setpoint and servo angle, link angle, and voltage of a tracking run."""
    t = run.time
    return stacked_figure([
        ("servo angle θ (deg)", [
            setpoint_trace(t, run["setpoint"] * DEG_PER_RAD),
            Trace(t, run["theta"] * DEG_PER_RAD, "θ", COLORS["measured"])], []),
        (alpha_label, [Trace(t, run["alpha"] * DEG_PER_RAD, "α", COLORS["measured"],
                             width=1.1)],
         [deflection_limit_deg, -deflection_limit_deg]),
        ("motor voltage Vm (V)", _voltage_traces(run), [voltage_limit_V, -voltage_limit_V]),
    ], title=title)


def overlay_styles(runs: Sequence[tuple[str, Run, str]]) -> list[tuple[str | tuple, float]]:
    """Line style and drawing order of each run of an overlay.

    Simulations are dashed and drawn above every measurement; the first measured run
    is solid at the bottom, later ones dash-dotted above it.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(3.0)
    >>> sim = Run(t, {"theta": t}, {"rig": {"kind": "linear model"}})
    >>> rig = Run(t, {"theta": t}, {"rig": {"kind": "virtual"}})
    >>> [z > 2.5 for _, z in overlay_styles([("sim", sim, "g"), ("rig", rig, "b")])]
    [True, False]
    """
    out, measured = [], 0
    for i, (_, run, _) in enumerate(runs):
        if is_simulated(run):
            out.append((LINESTYLES["model"], ZORDER["model"] + 0.05 * i))
        else:
            out.append(("-" if measured == 0 else LINESTYLES["second"],
                        ZORDER["measured"] + 0.2 * measured))
            measured += 1
    return out


def overlay_figure(runs: Sequence[tuple[str, Run, str]], *, title: str,
                   deflection_limit_deg: float | None = None,
                   alpha_label: str = LINK_ANGLE_LABEL) -> Figure:
    """Several tracking runs overlaid: servo angle, link angle and voltage.

    Line styles and order follow :func:`overlay_styles`, so a simulation stays visible
    over a chattering measurement.
    """
    first = runs[0][1]
    theta = [setpoint_trace(first.time, first["setpoint"] * DEG_PER_RAD)]
    alpha, volt = [], []
    for (label, run, color), (style, z) in zip(runs, overlay_styles(runs), strict=True):
        theta.append(Trace(run.time, run["theta"] * DEG_PER_RAD, label, color, style, 1.3, z))
        alpha.append(Trace(run.time, run["alpha"] * DEG_PER_RAD, label, color, style, 1.1, z))
        volt.append(Trace(run.time, run["voltage"], label, color, style, 1.0, z))
    limits = [] if deflection_limit_deg is None else [deflection_limit_deg, -deflection_limit_deg]
    return stacked_figure([("servo angle θ (deg)", theta, []),
                           (alpha_label, alpha, limits),
                           ("motor voltage Vm (V)", volt, [])], title=title, legends="first")


def save_png(fig: Figure, path: str | Path, *, dpi: int = PNG_DPI) -> bytes:
    """Render ``fig`` to PNG, write it to ``path`` and return the bytes.

    Kept for callers that want only the PNG; reports use
    :func:`flexlab.plotting.render.render_figure` (PNG and SVG in one go).
    """
    freeze_layout(fig)
    buf = io.BytesIO()
    with figure_style():
        fig.savefig(buf, format="png", dpi=dpi)
    data = buf.getvalue()
    Path(path).write_bytes(data)
    return data
