"""Matplotlib figures of runs and results; never ``plt.show()`` inside the library.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot
state, no GUI backend needed), so they render the same on a headless machine.
"""

from flexlab.plotting.envelope import Envelope, envelope
from flexlab.plotting.figures import (
    Trace,
    free_oscillation_figure,
    overlay_figure,
    save_png,
    setpoint_trace,
    stacked_figure,
    tracking_figure,
    validation_figure,
)
from flexlab.plotting.render import FigureRenderer, PendingFigure, RenderedFigure, render_figure
from flexlab.plotting.style import styled, styled_figure
from flexlab.plotting.traces import draw_trace

__all__ = ["Envelope", "FigureRenderer", "PendingFigure", "RenderedFigure", "Trace",
           "draw_trace", "envelope", "free_oscillation_figure", "overlay_figure",
           "render_figure", "save_png", "setpoint_trace", "stacked_figure", "styled",
           "styled_figure", "tracking_figure", "validation_figure"]
