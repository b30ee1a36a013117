import numpy as np
import pytest
from scipy.optimize import brentq

from flexlab.analysis import check_specs, fit_percent, step_metrics, tracking_metrics
from flexlab.analysis.specs import Spec
from flexlab.signals import SquareWave, Step


def second_order(t, zeta, wn):
    """Unit step response of wn^2/(s^2 + 2 zeta wn s + wn^2), t >= 0."""
    wd = wn * np.sqrt(1 - zeta**2)
    phi = np.arccos(zeta)
    return 1 - np.exp(-zeta * wn * t) / np.sqrt(1 - zeta**2) * np.sin(wd * t + phi)


def exact_settling(zeta, wn, band, t_max=20.0):
    """Last exit from the band, found from the analytic response (not from samples)."""
    f = lambda t: abs(second_order(t, zeta, wn) - 1) - band  # noqa: E731
    grid = np.linspace(1e-6, t_max, 200001)
    vals = np.array([f(t) for t in grid])
    idx = np.nonzero(vals > 0)[0][-1]
    return brentq(f, grid[idx], grid[idx + 1], xtol=1e-12)


@pytest.mark.parametrize("zeta, wn", [(0.3, 10.0), (0.6, 20.0), (0.8, 8.0)])
@pytest.mark.parametrize("y0, y1", [(0.0, 1.0), (-0.5236, 0.5236), (0.5236, -0.5236)])
def test_second_order_metrics_including_nonzero_start(zeta, wn, y0, y1):
    dt = 1e-3
    t0 = 0.7  # the step begins part-way through the record
    t = np.arange(0, t0 + 6.0, dt)
    y = np.where(t < t0, y0, y0 + (y1 - y0) * second_order(np.clip(t - t0, 0, None), zeta, wn))
    m = step_metrics(t, y, step=Step(t0, y0, y1), band=0.02)
    po = 100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert m.overshoot_percent == pytest.approx(po, abs=0.02)
    assert m.settling_time_s == pytest.approx(exact_settling(zeta, wn, 0.02), abs=1.5e-3)
    assert abs(m.steady_state_error) < 1e-6


def test_band_is_an_option():
    t = np.arange(0, 5, 1e-3)
    y = second_order(t, 0.6, 20.0)
    m2 = step_metrics(t, y, step=Step(0, 0, 1), band=0.02)
    m5 = step_metrics(t, y, step=Step(0, 0, 1), band=0.05)
    assert m5.settling_time_s == pytest.approx(exact_settling(0.6, 20.0, 0.05), abs=1.5e-3)
    assert m5.settling_time_s < m2.settling_time_s


def test_first_order_settling_is_ln50_over_a():
    t = np.arange(0, 3, 1e-4)
    y = 1 - np.exp(-4.0 * t)
    m = step_metrics(t, y, step=Step(0, 0, 1))
    assert m.settling_time_s == pytest.approx(np.log(50) / 4.0, abs=2e-4)
    assert m.overshoot_percent == 0.0


def test_steady_state_error_never_settles():
    t = np.arange(0, 3, 1e-3)
    y = 0.9 * (1 - np.exp(-10 * t))  # ends 10 % short
    m = step_metrics(t, y, step=Step(0, 0, 1))
    assert m.settling_time_s == float("inf")
    assert m.steady_state_error == pytest.approx(0.1, abs=1e-6)


def test_tracking_metrics_cuts_square_wave_into_steps():
    w = SquareWave(amplitude=0.5, frequency_Hz=0.5)  # levels of 1 s
    t = np.arange(0, 4.0, 1e-3)
    y = np.zeros_like(t)
    for st in w.steps(4.0):
        k = t >= st.time_s
        y[k] = st.initial + st.size * second_order(t[k] - st.time_s, 0.6, 20.0)
    tm = tracking_metrics(t, y, steps=w.steps(4.0), band=0.02)
    assert len(tm.steps) == 4  # the last level lasts a whole second too
    assert tm.steps[0].initial == 0.0 and tm.steps[1].initial == 0.5 and tm.steps[1].final == -0.5
    po = 100 * np.exp(-np.pi * 0.6 / 0.8)
    assert tm.overshoot_percent == pytest.approx(po, abs=0.05)
    assert tm.settling_time_s == pytest.approx(exact_settling(0.6, 20.0, 0.02), abs=2e-3)
    assert "first step, from rest, is listed but not counted" in tm.rule


def test_fit_percent():
    y = np.sin(np.linspace(0, 10, 500))
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full_like(y, y.mean())) == pytest.approx(0.0, abs=1e-12)
    assert fit_percent(y, 0.5 * y) == pytest.approx(
        100 * (1 - np.linalg.norm(0.5 * y) / np.linalg.norm(y - y.mean())))


def test_spec_check():
    specs = [Spec("settling_time", "ts", "settling_time_s", 0.5, "s")]
    res = check_specs(specs, {"settling_time_s": 0.51})
    assert res["settling_time"].to_dict()["pass"] is False
    assert check_specs(specs, {"settling_time_s": 0.5})["settling_time"].passed
    assert not check_specs(specs, {"settling_time_s": float("nan")})["settling_time"].passed


def test_last_step_cut_short_is_not_measured():
    w = SquareWave(amplitude=0.5, frequency_Hz=0.5)
    t = np.arange(0, 3.5, 1e-3)  # the step at 3 s lasts only 0.5 s
    y = w(t)
    tm = tracking_metrics(t, y, steps=w.steps(3.5))
    assert [s.start_s for s in tm.steps] == [0.0, 1.0, 2.0]


def test_level_band_is_a_fraction_of_the_commanded_level():
    # a -20 -> +20 deg step of a first-order lag with time constant 1/a: the 4 % level band
    # is +-0.8 deg (workbook 001 sec. 3.1); the error 40 exp(-a t) enters it at
    # ln(40 / 0.8) / a, the step-size band (+-1.6 deg) at ln(40 / 1.6) / a.
    a, t0 = 8.0, 0.3
    t = np.arange(0, 3.0, 1e-4)
    y0, y1 = np.radians(-20.0), np.radians(20.0)
    y = np.where(t < t0, y0, y1 - (y1 - y0) * np.exp(-a * np.clip(t - t0, 0, None)))
    step = Step(t0, y0, y1)
    level = step_metrics(t, y, step=step, band=0.04, band_rule="level")
    size = step_metrics(t, y, step=step, band=0.04, band_rule="step")
    assert level.settling_time_s == pytest.approx(np.log(50.0) / a, abs=2e-4)
    assert size.settling_time_s == pytest.approx(np.log(25.0) / a, abs=2e-4)
    assert np.degrees(level.band_half_width) == pytest.approx(0.8)
    assert np.degrees(size.band_half_width) == pytest.approx(1.6)
    assert (level.band_rule, size.band_rule) == ("level", "step")
    # overshoot stays relative to the step size under either rule
    assert level.overshoot_percent == size.overshoot_percent == 0.0


def test_level_band_is_timed_from_the_switching_instant_of_a_rate_limited_wave():
    # the output follows the rate-limited setpoint exactly: it settles when the ramp ends,
    # 2 / 100 s after the edge minus the band's share of the ramp
    w = SquareWave(amplitude=np.radians(30), frequency_Hz=0.33, slew_per_s=100.0)
    t = np.arange(0, 6.06, 1e-3)
    y = w(t)
    m = tracking_metrics(t, y, steps=w.steps(6.06), band=0.02, band_rule="level")
    # 60 deg at 3000 deg/s; the band (0.6 deg) is entered 0.2 ms before the ramp ends
    assert m.settling_time_s == pytest.approx(0.02 - 0.6 / 3000, abs=1.1e-3)
    assert m.band_rule == "level" and "of the commanded level" in m.rule
    assert "switching instant" in m.rule
    assert all(s.band_rule == "level" for s in m.steps)


def test_bad_band_rules():
    t = np.arange(0, 1, 1e-3)
    with pytest.raises(ValueError, match="unknown band rule 'final'; choose 'level'"):
        step_metrics(t, t, step=Step(0, 0, 1), band_rule="final")
    with pytest.raises(ValueError, match="the level band rule needs a non-zero commanded level"):
        step_metrics(t, 1 - t, step=Step(0, 1, 0), band_rule="level")
