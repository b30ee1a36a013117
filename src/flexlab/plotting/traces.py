"""One line of a figure (:class:`Trace`) and how it is drawn: in full, or as an envelope.

Examples
--------
>>> import numpy as np
>>> from flexlab.plotting.style import styled_figure
>>> fig, (ax,) = styled_figure()
>>> t = np.linspace(0, 10, 20_001)
>>> chatter = np.sin(t) + 0.3 * np.sign(np.sin(800 * t))
>>> isinstance(draw_trace(ax, Trace(t, chatter, "chatter")), tuple)  # band + mean line
True
>>> isinstance(draw_trace(ax, Trace(t, np.sin(t), "smooth")), tuple)  # the line alone
False
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.patches import Patch

from flexlab.plotting.envelope import envelope, needs_envelope
from flexlab.plotting.style import PNG_DPI, ZORDER

#: Opacity of the min/max band of an enveloped trace.
BAND_ALPHA = 0.35
#: The legend shows the band when it covers at least this fraction of the columns.
LEGEND_BAND_FRACTION = 0.05


@dataclass(frozen=True)
class Trace:
    """One line: time, values (already in display units), label and style.

    ``style`` is a matplotlib line style (``"-"``, ``"--"``, ``":"`` or a dash tuple);
    dashed and dotted traces are drawn above solid ones unless ``zorder`` is given, so
    a simulated (dashed) line stays visible over a measured one. ``alpha`` is the
    line's opacity.
    """

    time: np.ndarray
    values: np.ndarray
    label: str
    color: str | None = None
    style: str | tuple = "-"
    width: float = 1.3
    zorder: float | None = None
    alpha: float = 1.0


def trace_zorder(trace: Trace) -> float:
    """Drawing order of ``trace``: its own, or solid below dashed."""
    if trace.zorder is not None:
        return trace.zorder
    return ZORDER["measured"] if trace.style in ("-", "solid") else ZORDER["model"]


def columns_of(ax: Axes, dpi: float = PNG_DPI) -> int:
    """Pixel columns of ``ax`` in the PNG at ``dpi``."""
    fig = ax.get_figure()
    return max(int(ax.get_position().width * fig.get_figwidth() * dpi), 1)


def band_columns(ax: Axes, env, *, line_width_pt: float) -> tuple[np.ndarray, np.ndarray]:
    """The band's low and high per column, NaN where the line alone covers every sample.

    A column whose samples spread less than the line's own width is drawn by the line;
    the panel's height in points is set against this trace's own span, which can only
    overstate the scale, so the band is kept wherever it could be seen.
    """
    fig = ax.get_figure()
    panel_pt = ax.get_position().height * fig.get_figheight() * 72.0
    span = float(np.nanmax(env.high) - np.nanmin(env.low)) if np.any(np.isfinite(env.low)) \
        else 0.0
    if not span > 0:
        return np.full_like(env.low, np.nan), np.full_like(env.high, np.nan)
    spread_pt = (env.high - env.low) * (panel_pt / span)
    keep = spread_pt > line_width_pt
    # a column next to a kept one is kept too, so that the band has no ragged gaps
    keep[1:] |= keep[:-1].copy()
    keep[:-1] |= keep[1:].copy()
    return np.where(keep, env.low, np.nan), np.where(keep, env.high, np.nan)


def band_polygons(edges: np.ndarray, low: np.ndarray, high: np.ndarray) -> list[np.ndarray]:
    """The band as polygons, one per run of columns that have one (NaN: no band there).

    Each column spans its own bin ``[edges[i], edges[i + 1]]`` from ``low[i]`` to
    ``high[i]`` (a step outline, as ``fill_between`` with repeated points draws it, at a
    fraction of its cost).

    Examples
    --------
    >>> p = band_polygons(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, np.nan, 1.0]),
    ...                   np.array([1.0, np.nan, 2.0]))
    >>> [q.shape for q in p]
    [(4, 2), (4, 2)]
    """
    finite = np.isfinite(low) & np.isfinite(high)
    flips = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(np.int8), [0]])))
    out = []
    for a, b in zip(flips[::2], flips[1::2], strict=True):
        x = np.repeat(edges[a:b + 1], 2)[1:-1]
        top, bottom = np.repeat(high[a:b], 2), np.repeat(low[a:b], 2)
        out.append(np.column_stack([np.concatenate([x, x[::-1]]),
                                    np.concatenate([top, bottom[::-1]])]))
    return out


def draw_trace(ax: Axes, trace: Trace, *, columns: int | None = None):
    """Draw ``trace`` on ``ax``; long traces as a min/max band with the mean line.

    Parameters
    ----------
    ax : Axes
    trace : Trace
    columns : int, optional
        Pixel columns to bin into (default: the panel's width in the PNG).

    Returns
    -------
    Line2D or (Patch, Line2D)
        The legend handle: the line, or the band and the line together when the band
        covers at least :data:`LEGEND_BAND_FRACTION` of the columns.
    """
    t = np.asarray(trace.time, dtype=float)
    y = np.asarray(trace.values, dtype=float)
    z = trace_zorder(trace)
    cols = columns_of(ax) if columns is None else columns
    if t.size < 2 or not needs_envelope(t.size, cols):
        (line,) = ax.plot(t, y, linestyle=trace.style, color=trace.color, lw=trace.width,
                          label=trace.label, zorder=z, alpha=trace.alpha)
        return line
    env = envelope(t, y, columns=cols)
    (line,) = ax.plot(env.time, env.mean, linestyle=trace.style, color=trace.color,
                      lw=trace.width, label=trace.label, zorder=z + 0.01, alpha=trace.alpha)
    color = line.get_color()
    low, high = band_columns(ax, env, line_width_pt=trace.width)
    # each column's band spans exactly its own bin, so every sample lies inside it
    if not np.any(np.isfinite(low)):  # the line covers every sample
        return line
    # the outline, as wide as the line, covers what the line's own stroke would cover
    # beyond the extreme samples
    ax.add_collection(PolyCollection(band_polygons(env.edges, low, high), facecolors=color,
                                     edgecolors=color, alpha=BAND_ALPHA, linewidths=trace.width,
                                     zorder=z, label="_band"), autolim=False)
    # the limits grow to the band lazily, with the line's own request: asking the axes to
    # autoscale now would compute the view once per trace
    ax.update_datalim([(env.edges[0], np.nanmin(low)), (env.edges[-1], np.nanmax(high))])
    if np.mean(np.isfinite(low)) < LEGEND_BAND_FRACTION:  # a few steep columns only
        return line
    return (Patch(facecolor=color, alpha=BAND_ALPHA, lw=0), line)
