"""Figures of the design work: several designs' responses, and one knob at a time.

* :func:`designs_figure` -- the simulated responses of a few designs overlaid (the
  workbook's start, Bryson's rule, the tuned design, the one the lab runs), each with
  its own colour and line style so that none hides another;
* :func:`variation_figure` -- small multiples: one column per knob, one row per signal,
  the base design in grey and the knob up (solid) and down (dashed) in colour.

The traces are given as :class:`Signal` descriptions and runs, so this module knows
nothing about the labs.

Examples
--------
>>> import numpy as np
>>> from flexlab.runs import Run
>>> t = np.arange(0, 3, 1e-3)
>>> run = Run(t, {"x": np.tanh(t), "voltage": np.exp(-t), "setpoint": np.ones_like(t)})
>>> sig = [Signal("x", "x (m)", 1.0), Signal("voltage", "V (V)", 1.0)]
>>> fig = variation_figure(run, [("k", run, run)], sig, title="demo")
>>> len(fig.axes)
2
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from flexlab.plotting.style import (
    COLORS,
    FIGURE_WIDTH_IN,
    LINESTYLES,
    ZORDER,
    figure_style,
    styled,
    styled_figure,
)
from flexlab.plotting.traces import Trace, draw_trace
from flexlab.runs import Run

__all__ = ["DESIGN_STYLES", "Signal", "designs_figure", "variation_figure"]


@dataclass(frozen=True)
class Signal:
    """A recorded signal to draw: its name in the run, its axis label, its display scale."""

    name: str
    label: str
    scale: float = 1.0
    limit: float | None = None


#: Colour and line style of each design of a designs figure, in order.
DESIGN_STYLES = (
    ("#7f7f7f", (0, (1.2, 1.6))),  # the workbook's start: grey, dotted
    ("#9467bd", (0, (6.0, 2.0, 1.5, 2.0))),  # Bryson: purple, dash-dot
    ("#2ca02c", (0, (5.0, 2.0))),  # tuned one knob at a time: green, dashed
    ("#1f77b4", "-"),  # the design the lab runs: blue, solid
    ("#d62728", (0, (3.0, 1.5))),
)


def _setpoint(run: Run) -> str | None:
    return next((n for n in ("setpoint", "x_d") if n in run), None)


@styled
def designs_figure(designs: Sequence[tuple[str, Run]], signals: Sequence[Signal], *,
                   title: str) -> Figure:
    """The responses of ``designs`` (label, simulated run) overlaid, one panel per signal.

    The first signal's panel shows the setpoint of the first run.
    """
    fig, axes = styled_figure(nrows=len(signals), panel_height_in=1.45, title=title,
                              height_ratios=[1.2] + [1.0] * (len(signals) - 1))
    first = designs[0][1]
    for i, (ax, sig) in enumerate(zip(axes, signals, strict=True)):
        handles, labels = [], []
        sp = _setpoint(first)
        if i == 0 and sp is not None:
            handles.append(draw_trace(ax, Trace(first.time, first[sp] * sig.scale, "setpoint",
                                                COLORS["setpoint"], LINESTYLES["setpoint"], 0.9,
                                                zorder=ZORDER["setpoint"])))
            labels.append("setpoint")
        for j, (label, run) in enumerate(designs):
            color, style = DESIGN_STYLES[j % len(DESIGN_STYLES)]
            handles.append(draw_trace(ax, Trace(run.time, run[sig.name] * sig.scale, label,
                                                color, style, 1.2 if style == "-" else 1.3,
                                                zorder=ZORDER["measured"] + 0.1 * j)))
            labels.append(label)
        if sig.limit is not None:
            for lim in (sig.limit, -sig.limit):
                ax.axhline(lim, color=COLORS["limit"], ls=LINESTYLES["limit"], lw=0.8,
                           zorder=ZORDER["limit"])
        ax.set_ylabel(sig.label)
        ax.yaxis.set_major_locator(MaxNLocator(4))
        if i == 0:
            ax.legend(handles, labels, loc="upper right", ncol=2)
    axes[-1].set_xlabel("time (s)")
    return fig


def _window(run: Run, seconds: float) -> slice:
    n = int(np.searchsorted(run.time, run.time[0] + seconds, side="right"))
    return slice(0, max(n, 2))


def variation_figure(base: Run, variations: Sequence[tuple[str, Run | None, Run | None]],
                     signals: Sequence[Signal], *, title: str, window_s: float = 3.03,
                     up_label: str = "up", down_label: str = "down") -> Figure:
    """Small multiples: a column per knob (``(title, up run, down run)``), a row per signal.

    Each panel shows the base design (grey), the knob raised (solid) and lowered
    (dashed) over the first ``window_s`` seconds; rows share their y axis, scaled to the
    responses (the signals' limits are not drawn, so that small responses stay visible).
    """
    ncols, nrows = len(variations), len(signals)
    with figure_style():
        left, right, bottom, top, wgap, hgap = 0.62, 0.12, 0.42, 0.62, 0.1, 0.1
        panel_w = (FIGURE_WIDTH_IN - left - right - wgap * (ncols - 1)) / ncols
        panel_h = 1.05
        height = top + bottom + nrows * panel_h + hgap * (nrows - 1)
        fig = Figure(figsize=(FIGURE_WIDTH_IN, height))
        axes = fig.subplots(nrows, ncols, sharex=True, sharey="row", squeeze=False,
                            gridspec_kw={"left": left / FIGURE_WIDTH_IN,
                                         "right": 1 - right / FIGURE_WIDTH_IN,
                                         "bottom": bottom / height, "top": 1 - top / height,
                                         "wspace": wgap / panel_w, "hspace": hgap / panel_h})
        fig.suptitle(title, y=1 - 0.08 / height, va="top")
        cut = _window(base, window_s)
        handles = []
        for c, (name, up, down) in enumerate(variations):
            axes[0, c].set_title(name, fontsize=8)
            for r, sig in enumerate(signals):
                ax = axes[r, c]
                lines = [(base, "base design", COLORS["limit"], "-", 1.0)]
                if up is not None:
                    lines.append((up, up_label, COLORS["full"], "-", 1.1))
                if down is not None:
                    lines.append((down, down_label, COLORS["partial"], (0, (4.0, 1.6)), 1.2))
                for k, (run, label, color, style, width) in enumerate(lines):
                    s = _window(run, window_s) if run is not base else cut
                    h = draw_trace(ax, Trace(run.time[s], run[sig.name][s] * sig.scale, label,
                                             color, style, width, zorder=2.0 + 0.1 * k))
                    if r == 0 and c == 0:
                        handles.append((h, label))
                ax.set_xticks(np.arange(0.0, np.floor(window_s - 0.5) + 1.0))
                ax.yaxis.set_major_locator(MaxNLocator(4))
                ax.tick_params(labelsize=6.5)
                if c == 0:
                    ax.set_ylabel(sig.label, fontsize=7.5)
            axes[-1, c].set_xlabel("time (s)", fontsize=7.5)
        fig.legend([h for h, _ in handles], [lab for _, lab in handles], loc="upper center",
                   ncol=3, bbox_to_anchor=(0.5, 1 - 0.3 / height), frameon=False, fontsize=7.5)
    return fig
