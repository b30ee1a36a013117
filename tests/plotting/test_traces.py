"""Drawing: nothing the full line shows is lost by the envelope; overlays stay visible."""

import io

import numpy as np
from matplotlib.collections import PolyCollection
from PIL import Image

from flexlab.plotting.figures import overlay_figure, overlay_styles, tracking_figure
from flexlab.plotting.style import ZORDER, figure_style, styled_figure
from flexlab.plotting.traces import Trace, columns_of, draw_trace
from flexlab.runs import Run


def _ink(fig, dpi=100):
    buf = io.BytesIO()
    with figure_style():
        fig.savefig(buf, format="png", dpi=dpi)
    return np.asarray(Image.open(buf).convert("L")) < 200


def _panel(trace, *, envelope: bool):
    fig, (ax,) = styled_figure(panel_height_in=2.0)
    ax.set_axis_off()
    ax.set_xlim(0, 10)
    ax.set_ylim(-3, 3)
    cols = columns_of(ax, 100) if envelope else 10**9
    draw_trace(ax, trace, columns=cols)
    return fig


def test_envelope_inks_every_pixel_the_full_line_inks():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 10, 40_000)
    chatter = np.where((t > 3) & (t < 6), 0.8 * rng.standard_normal(t.size), 0.0)
    y = np.sin(t) + chatter
    y[30_000] = 2.7  # a one-sample spike
    trace = Trace(t, y, "y", "#000000", width=1.0)
    full = _ink(_panel(trace, envelope=False))
    env = _ink(_panel(trace, envelope=True))
    # one pixel of slack for antialiasing at the edges of strokes
    grown = env.copy()
    grown[1:, :] |= env[:-1, :]
    grown[:-1, :] |= env[1:, :]
    grown[:, 1:] |= env[:, :-1]
    grown[:, :-1] |= env[:, 1:]
    missed = full & ~grown
    assert full.sum() > 1000
    assert missed.sum() <= 0.001 * full.sum(), missed.sum()


def test_long_trace_is_a_band_with_the_mean_line_short_trace_is_drawn_whole():
    fig, (ax,) = styled_figure()
    t = np.linspace(0, 6, 60_000)
    handle = draw_trace(ax, Trace(t, np.sign(np.sin(900 * t)), "chatter"))
    assert isinstance(handle, tuple)  # band + line in the legend
    line = handle[1]
    assert line.get_xdata().size == columns_of(ax)
    assert any(isinstance(c, PolyCollection) for c in ax.collections)
    short = draw_trace(ax, Trace(t[:500], t[:500], "short"))
    assert short.get_xdata().size == 500


def test_a_smooth_long_trace_needs_no_band():
    fig, (ax,) = styled_figure()
    t = np.linspace(0, 6, 60_000)
    handle = draw_trace(ax, Trace(t, np.sin(t), "smooth"))
    assert not isinstance(handle, tuple) and not ax.collections


def _runs():
    t = np.arange(0, 2, 1e-3)
    sig = {"theta": np.sin(t), "alpha": 0.1 * np.cos(t), "voltage": t, "setpoint": 0 * t,
           "voltage_demand": 1.1 * t}
    sim = Run(t, sig, {"rig": {"kind": "linear model"}})
    rig = Run(t, sig, {"rig": {"kind": "virtual"}})
    return sim, rig


def test_a_simulation_is_dashed_and_drawn_above_the_measurement():
    sim, rig = _runs()
    (s_style, s_z), (r_style, r_z), (p_style, p_z) = overlay_styles(
        [("simulation", sim, "g"), ("rig", rig, "b"), ("rig 2", rig, "o")])
    assert s_style != "-" and r_style == "-" and p_style not in ("-", s_style)
    assert s_z > p_z > r_z
    fig = overlay_figure([("simulation", sim, "g"), ("rig", rig, "b")], title="x")
    lines = {ln.get_label(): ln for ln in fig.axes[0].lines}
    assert lines["simulation"].get_zorder() > lines["rig"].get_zorder()
    assert lines["simulation"].get_linestyle() == "--"
    assert lines["setpoint"].get_zorder() == ZORDER["setpoint"] < lines["rig"].get_zorder()


def test_tracking_figure_shows_the_demand_when_it_differs():
    _, rig = _runs()
    fig = tracking_figure(rig, title="t", deflection_limit_deg=10, voltage_limit_V=10)
    labels = [ln.get_label() for ln in fig.axes[2].lines]
    assert "controller demand" in labels and "applied" in labels
    assert fig.get_layout_engine() is None  # fixed margins, no layout pass
