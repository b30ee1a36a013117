"""The one figure style of the three labs: sizes, fonts, colours, line styles, margins.

Figures get fixed margins measured in inches instead of a layout engine: the
constrained layout measures every tick label of every axis at each draw and cost
about half of the drawing time of a lab's figures; fixed margins cost nothing and
keep the panels of all the labs aligned the same way.

Examples
--------
>>> fig, axes = styled_figure(nrows=2, title="Two panels")
>>> len(axes), fig.get_layout_engine() is None
(2, True)
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import matplotlib
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

#: Width of every report figure (inches): the text width of an A4 page with 2 cm margins.
FIGURE_WIDTH_IN = 7.0
#: Resolution of the PNG files written to ``figures/`` (dots per inch).
PNG_DPI = 200

#: Colours by role, the same in the three labs (matplotlib's tab10, colour-blind tested).
COLORS = {
    "measured": "#1f77b4", "model": "#d62728", "simulation": "#2ca02c",
    "setpoint": "#4d4d4d", "full": "#1f77b4", "partial": "#ff7f0e", "demand": "#9467bd",
    "limit": "#737373", "input": "#000000",
}
#: Line styles by role: measurements solid, models dashed, setpoints dash-dotted.
LINESTYLES = {
    "measured": "-", "model": (0, (5.0, 2.0)), "setpoint": (0, (6.0, 2.0, 1.5, 2.0)),
    "demand": (0, (1.5, 1.5)), "limit": (0, (3.0, 2.5)), "second": (0, (7.0, 2.0, 1.5, 2.0)),
}
#: Drawing order by role (higher on top): setpoints under the measurement, models above it.
ZORDER = {"limit": 1.5, "setpoint": 1.8, "measured": 2.0, "model": 3.0, "demand": 3.2}

#: Matplotlib settings of every report figure (applied while a figure is built and drawn).
RC = {
    "font.family": ["DejaVu Sans", "sans-serif"],
    "font.size": 8.5, "axes.titlesize": 8.5, "axes.labelsize": 8.5,
    "xtick.labelsize": 7.5, "ytick.labelsize": 7.5, "legend.fontsize": 7.5,
    "figure.titlesize": 9.5, "lines.linewidth": 1.2, "axes.linewidth": 0.7,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.6,
    "legend.framealpha": 0.85, "legend.borderaxespad": 0.3, "legend.handlelength": 2.6,
    "axes.xmargin": 0.01, "figure.dpi": 100,
    "svg.fonttype": "none",  # text stays text in the SVG: small, searchable, selectable
    "svg.hashsalt": "flexlab",  # identical figures give identical SVG ids
    "path.simplify": True, "agg.path.chunksize": 20000,
}

# Fixed margins (inches) around the panels.
_LEFT_IN, _RIGHT_IN, _BOTTOM_IN = 0.75, 0.15, 0.45
_TOP_IN, _TOP_TITLE_IN, _GAP_IN, _GAP_TITLED_IN = 0.12, 0.38, 0.12, 0.34


@contextmanager
def figure_style() -> Iterator[None]:
    """Apply :data:`RC` for the duration of a ``with`` block (figure building and drawing)."""
    with matplotlib.rc_context(RC):
        yield


def styled_figure(*, nrows: int = 1, height_in: float | None = None,
                  panel_height_in: float = 1.9, width_in: float = FIGURE_WIDTH_IN,
                  sharex: bool = True, height_ratios: Sequence[float] | None = None,
                  title: str | None = None, panel_titles: bool = False
                  ) -> tuple[Figure, list]:
    """A figure of ``nrows`` panels above each other, with the house style and fixed margins.

    Parameters
    ----------
    nrows : int
        Number of panels.
    height_in : float, optional
        Total height; default: ``panel_height_in`` per panel plus the margins.
    panel_height_in : float
        Height of a panel of ratio 1 when ``height_in`` is not given.
    width_in : float
        Figure width (default :data:`FIGURE_WIDTH_IN`).
    sharex : bool
        Panels share the x axis (tick labels only on the lowest).
    height_ratios : sequence of float, optional
        Relative panel heights.
    title : str, optional
        Figure title (``suptitle``), with room kept for it.
    panel_titles : bool
        Keep room between panels for their own titles.

    Returns
    -------
    (Figure, list of Axes)
    """
    ratios = [1.0] * nrows if height_ratios is None else [float(r) for r in height_ratios]
    if len(ratios) != nrows:
        raise ValueError(f"height_ratios has {len(ratios)} entries for {nrows} panels")
    gap = _GAP_TITLED_IN if panel_titles else _GAP_IN
    top = (_TOP_TITLE_IN if title else _TOP_IN) + (0.2 if panel_titles else 0.0)
    if height_in is None:
        height_in = top + _BOTTOM_IN + panel_height_in * sum(ratios) + gap * (nrows - 1)
    with figure_style():
        fig = Figure(figsize=(width_in, height_in))
        panels_in = height_in - top - _BOTTOM_IN - gap * (nrows - 1)
        mean_panel = max(panels_in / nrows, 0.3)
        axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False, gridspec_kw={
            "height_ratios": ratios, "left": _LEFT_IN / width_in,
            "right": 1 - _RIGHT_IN / width_in, "bottom": _BOTTOM_IN / height_in,
            "top": 1 - top / height_in, "hspace": gap / mean_panel})[:, 0]
        for ax in axes:  # five values are enough to read a panel; ticks cost drawing time
            ax.yaxis.set_major_locator(MaxNLocator(5))
        if title:
            fig.suptitle(title, y=1 - 0.1 / height_in, va="top")
    return fig, list(axes)


def styled(func):
    """Decorator: build the figure of ``func`` under :func:`figure_style`.

    Text sizes are taken from the style when a label is made, so the whole figure
    function runs inside the style, not only the call that makes the figure.

    Examples
    --------
    >>> @styled
    ... def empty():
    ...     fig, (ax,) = styled_figure()
    ...     ax.set_ylabel("y")
    ...     return fig
    >>> empty().axes[0].yaxis.label.get_fontsize() == RC["axes.labelsize"]
    True
    """
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with figure_style():
            return func(*args, **kwargs)

    return wrapper
