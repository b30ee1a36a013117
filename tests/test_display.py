"""Short reprs of the results and their pandas frames."""

import sys

import numpy as np
import pandas as pd
import pytest

from flexlab.analysis.step_metrics import tracking_metrics
from flexlab.design.batch_lqr import batch_lqr
from flexlab.design.lqi import lqi
from flexlab.design.lqr import lqr
from flexlab.design.place import place
from flexlab.display import frame, short_repr, short_value
from flexlab.errors import MissingDependencyError
from flexlab.identify.free_oscillation import (
    find_oscillation_peaks,
    identify_free_oscillation,
    identify_two_peaks,
)
from flexlab.identify.repeated import average_free_oscillations
from flexlab.identify.sweep import identify_sweep
from flexlab.labs import linear_flexible_joint as cart
from flexlab.labs import rotary_flexible_joint as joint
from flexlab.labs import rotary_flexible_link as link
from flexlab.runs import Run
from flexlab.signals import SquareWave

#: A repr is one line and short enough to read at the prompt.
MAX_REPR = 320


def _check_short(text: str) -> None:
    assert "\n" not in text
    assert len(text) <= MAX_REPR, text


@pytest.fixture(scope="module")
def link_model():
    return link.linear_model(link.nominal_parameters())


@pytest.fixture(scope="module")
def decay():
    t = np.arange(0, 4, 1e-3)
    wn, zeta = 2 * np.pi * 3.0, 0.02
    wd = wn * np.sqrt(1 - zeta**2)
    return t, 0.1 * np.exp(-zeta * wn * t) * np.cos(wd * t), wn, zeta


def test_short_value_rules():
    gain = np.array([[22.36, -19.51, 2.259, 0.5514]])
    assert short_value(gain) == "[22.36, -19.51, 2.259, 0.5514]"
    assert short_value(np.zeros((4, 4))) == "<4x4 array>"
    assert short_value(np.array([-12 + 16j, -12 - 16j])) == "[-12+16j, -12-16j]"
    assert short_value(("a", "b")) == "(a, b)"
    assert short_value(tuple("abcdefgh")) == "(a, b, c, ..., h)"
    assert short_value({"x": 1, "y": 2}) == "{2 keys}"
    assert short_value(None) == "None" and short_value("s") == "'s'"
    assert short_value(True) == "True" and short_value(7) == "7"


def test_short_repr_names_the_class():
    assert short_repr(Run(np.zeros(1), {}), n=3) == "Run(n=3)"


def test_linear_model_and_designs_have_short_reprs(link_model):
    _check_short(repr(link_model))
    assert repr(link_model).startswith("LinearModel(name='rotary flexible link', states=(theta,")
    d = lqr(link_model, Q=np.diag(link.DEFAULT_Q), R=1.0)
    text = repr(d)
    _check_short(text)
    assert text.startswith("LQRDesign(K=[") and "riccati" not in text
    # the gain printed is the gain, to 4 digits
    assert f"{d.gain[0]:.4g}" in text
    cm = cart.linear_model(cart.nominal_parameters())
    _check_short(repr(lqi(cm, Q=np.diag(cart.DEFAULT_LQI_Q), R=cart.DEFAULT_LQI_R)))
    jm = joint.linear_model(joint.nominal_parameters())
    p = place(jm, poles=[-12 + 16j, -12 - 16j, -30, -40])
    _check_short(repr(p))
    assert "desired_poles=[-40, -30, -12-16j, -12+16j]" in repr(p)
    _check_short(repr(batch_lqr(link_model, Q=np.ones((3, 4)), R=1.0)))


def test_run_repr_and_frame():
    t = np.arange(5) * 1e-3
    run = Run(t, {"theta": np.linspace(0, 1, 5), "voltage": np.ones(5)},
              {"lab": "rotary-flexible-link", "stage": "full_state", "stop_reason": None})
    text = repr(run)
    _check_short(text)
    assert text == ("Run(lab='rotary-flexible-link', stage='full_state', experiment=None, "
                    "n_samples=5, duration_s=0.004, sample_time_s=0.001, "
                    "signals=(theta, voltage), stop_reason=None)")
    df = run.to_frame()
    assert df.index.name == "time_s"
    assert list(df.columns) == ["theta_rad", "voltage_V"]
    np.testing.assert_array_equal(df.index.to_numpy(), t)
    np.testing.assert_array_equal(df["theta_rad"].to_numpy(), run["theta"])


def test_long_run_repr_stays_short():
    n = 100_000
    run = Run(np.arange(n) * 1e-3, {f"s{i}": np.zeros(n) for i in range(12)})
    _check_short(repr(run))


def test_tracking_metrics_frame_has_a_row_per_step():
    dt = 1e-3
    wave = SquareWave(amplitude=0.5, frequency_Hz=0.5)
    t = np.arange(0, 4.0, dt)
    y = np.zeros_like(t)
    steps = wave.steps(4.0)
    for s in steps:  # first-order response to each step
        on = t >= s.time_s
        y[on] = s.final + (s.initial - s.final) * np.exp(-(t[on] - s.time_s) / 0.05)
    m = tracking_metrics(t, y, steps=steps, band=0.02)
    _check_short(repr(m))
    df = m.to_frame()
    assert len(df) == len(m.steps)
    assert list(df.columns)[:3] == ["start_s", "initial", "final"]
    np.testing.assert_allclose(df["settling_time_s"], [s.settling_time_s for s in m.steps])
    # 2 % of a first-order step with tau = 50 ms: tau ln 50
    assert df["settling_time_s"].iloc[1] == pytest.approx(0.05 * np.log(50), abs=2e-3)


def test_identification_reprs_and_frames(decay):
    t, y, wn, zeta = decay
    r = identify_free_oscillation(t, y, inertia=1e-3)
    _check_short(repr(r))
    assert f"natural_frequency_rad_s={r.natural_frequency_rad_s:.4g}" in repr(r)
    df = r.to_frame()
    np.testing.assert_array_equal(df["time_s"].to_numpy(), r.peak_times_s)
    np.testing.assert_array_equal(df["value_rad"].to_numpy(), r.peak_values)
    peaks = find_oscillation_peaks(t, y)
    _check_short(repr(peaks))
    assert len(peaks.to_frame()) == len(peaks.times_s)
    a = identify_two_peaks(2.0, 1.8, 0.36, mass_or_inertia=0.5, kind="translational")
    assert list(a.to_frame().columns) == ["time_s", "value_m"]
    rep = average_free_oscillations([r, identify_free_oscillation(t, 0.5 * y, inertia=1e-3)],
                                    labels=("tip", "middle"))
    _check_short(repr(rep))
    table = rep.to_frame()
    assert list(table.index) == ["tip", "middle", "average"]
    assert table.loc["average", "stiffness"] == pytest.approx(rep.average.stiffness)


def test_sweep_repr_and_spectrum_frame():
    dt = 1e-3
    t = np.arange(0, 8, dt)
    y = np.sin(2 * np.pi * 2.5 * t) * 0.01
    s = identify_sweep(t, y, inertia=1e-3, band_Hz=(1.0, 5.0))
    _check_short(repr(s))
    df = s.to_frame()
    assert df["frequency_Hz"].between(1.0, 5.0).all()
    assert df.loc[df["power"].idxmax(), "frequency_Hz"] == pytest.approx(2.5, abs=0.2)
    _check_short(repr(s.spectrum))


def test_batch_lqr_frame(link_model):
    q = np.array([[400.0, 700, 3, 0.5], [1, 1, 1, 1]])
    b = batch_lqr(link_model, Q=q, R=1.0)
    df = b.to_frame()
    assert list(df.columns[:4]) == ["K_theta", "K_alpha", "K_theta_dot", "K_alpha_dot"]
    np.testing.assert_allclose(df.iloc[1, :4].to_numpy(),
                               lqr(link_model, Q=np.eye(4), R=1.0).gain, rtol=1e-8)
    assert df["ok"].all()


def test_frame_without_pandas_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now fails
    with pytest.raises(MissingDependencyError, match=r'^to_frame\(\) needs pandas: pip install '
                       r'pandas \(or pip install "flexlab\[pandas\]"\)$'):
        Run(np.zeros(2), {}).to_frame()


def test_frame_index():
    df = frame({"a": [1, 2], "b": [3, 4]}, index="a")
    assert isinstance(df, pd.DataFrame) and df.index.name == "a"
