"""Each controller's linear form reproduces its step() sample by sample."""


import numpy as np
import pytest

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.integral import IntegralStateFeedback
from flexlab.control.linear_form import LinearControllerForm, execute_form
from flexlab.control.observer import HighGainObserver
from flexlab.control.pd import PDTracker
from flexlab.control.state_feedback import OpenLoop, StateFeedback
from flexlab.labs.rotary_flexible_joint import SweepTracker

DT = 1e-3
VMAX = 10.0
N = 600


def _readings(names, seed, scale=0.3):
    rng = np.random.default_rng(seed)
    # a random walk plus an offset: the zeroing and the filters both have work to do
    return {n: scale * (rng.uniform(-1, 1) + np.cumsum(rng.normal(0, 0.05, N)))
            for n in names}


def _python(controller, readings, n=N):
    controller.reset()
    demand, sig = [], {}
    for k in range(n):
        u, extra = controller.step(k, {name: float(v[k]) for name, v in readings.items()})
        demand.append(u)
        for name, v in extra.items():
            sig.setdefault(name, []).append(v)
    return np.array(demand), {k: np.array(v) for k, v in sig.items()}


def _check(controller, readings, *, n=N):
    demand, sig = _python(controller, readings, n)
    form = controller.linear_form(n)
    assert form is not None
    out = execute_form(form, readings, max_voltage_V=VMAX, n_samples=n)
    assert list(out.signals) == list(sig)  # same names, same order
    scale = max(1.0, np.max(np.abs(demand)))
    np.testing.assert_allclose(out.demand, demand, rtol=0, atol=1e-12 * scale)
    for name, values in sig.items():
        np.testing.assert_allclose(out.signals[name], values, rtol=0,
                                   atol=1e-12 * max(1.0, np.max(np.abs(values))), err_msg=name)
    assert np.any(np.abs(demand) > VMAX)  # the clip was exercised
    return out


@pytest.mark.parametrize("estimator", ["derivative", "observer"])
@pytest.mark.parametrize("partial", [False, True])
def test_state_feedback_form_reproduces_step(estimator, partial):
    readings = _readings(("theta", "alpha"), 1)
    est = None
    if estimator == "observer":
        est = [HighGainObserver(sample_time_s=DT, cutoff_rad_s=c) for c in (300.0, 120.0)]
    ctrl = StateFeedback([40.0, -90.0, 2.5, 0.8], positions=("theta", "alpha"),
                         setpoint=np.where(np.arange(N // 2) < 100, 0.0, 0.5),
                         sample_time_s=DT, derivative_cutoff_rad_s=(314.0, 31.4),
                         partial=partial, zero_at_start=("alpha",), velocity_estimators=est)
    out = _check(ctrl, readings)
    assert out.zeros == {"alpha": readings["alpha"][0]}
    ctrl.linear_form_finished(out.zeros)
    assert ctrl.describe()["zeroed_at_start"] == {"alpha": readings["alpha"][0]}


def test_open_loop_form_pads_with_zero_and_clips():
    volts = np.random.default_rng(3).uniform(-15, 15, N - 50)
    out = _check(OpenLoop(volts), {}, n=N)
    assert np.all(out.demand[N - 50:] == 0.0)
    np.testing.assert_array_equal(out.applied[:N - 50], np.clip(volts, -VMAX, VMAX))


@pytest.mark.parametrize("ki", [0.0, 350.0])
def test_plain_integral_state_feedback_form_reproduces_step(ki):
    readings = _readings(("x_c", "x_2"), 2, scale=0.01)
    ctrl = IntegralStateFeedback([900.0, 2500.0, 30.0, 5.0], integral_gain=ki,
                                 setpoint=np.where(np.arange(N) < 200, 0.0, 0.02),
                                 sample_time_s=DT, max_voltage_V=None)
    _check(ctrl, readings)


def test_integral_form_is_none_for_the_nonlinear_options():
    kw = {"sample_time_s": DT, "setpoint": np.where(np.arange(N) < 200, 0.0, 0.02)}
    gain = [900.0, 2500.0, 30.0, 5.0]
    # the workbook's plain integrator is linear, the named options are not
    assert IntegralStateFeedback(gain, integral_gain=10.0, **kw).linear_form(N) is not None
    assert IntegralStateFeedback(gain, integral_gain=10.0, anti_windup=True,
                                 **kw).linear_form(N) is None
    assert IntegralStateFeedback(gain, integral_gain=10.0, integrator="conditional",
                                 integral_band=1e-3, **kw).linear_form(N) is None
    assert IntegralStateFeedback(gain, integral_gain=10.0, integrator="conditional",
                                 integral_band=1e-3, reset_on_setpoint_change=True,
                                 **kw).linear_form(N) is None
    assert IntegralStateFeedback(gain, integral_gain=10.0, integrator="delayed",
                                 integral_delay_s=0.1, **kw).linear_form(N) is None


def test_pd_tracker_is_the_sweep_tracker_and_its_form_matches():
    readings = _readings(("theta",), 4)
    sp = 0.01 * np.sin(np.arange(N) * 0.02)
    pd = PDTracker(sp, kp=300.0, kd=4.0, sample_time_s=DT, cutoff_rad_s=314.0)
    old = SweepTracker(sp, kp=300.0, kd=4.0, sample_time_s=DT, cutoff_rad_s=314.0)
    a, sa = _python(pd, readings)
    b, sb = _python(old, readings)
    np.testing.assert_array_equal(a, b)
    assert sa.keys() == sb.keys() and all(np.array_equal(sa[k], sb[k]) for k in sa)
    assert pd.describe() == old.describe()
    _check(pd, readings)


def test_estimator_forms_give_the_estimators_rates():
    y = _readings(("y",), 5)["y"]
    for est in (FilteredDerivative(sample_time_s=DT, cutoff_rad_s=200.0),
                HighGainObserver(sample_time_s=DT, cutoff_rad_s=200.0)):
        f = est.linear_form()
        z = f.z0 + f.z0y * y[0]
        rates = []
        for v in y:
            rates.append(f.c @ z + f.d * v)
            z = f.A @ z + f.b * v
        est.reset()
        np.testing.assert_allclose(rates, [est(v) for v in y], rtol=0, atol=1e-11)


def test_executor_feeds_the_applied_voltage_back_through_bu():
    # one state integrating the applied voltage: z[k+1] = z[k] + sat(u[k]), u = 6 + z
    e1 = np.ones(1)
    form = LinearControllerForm((), (), np.ones((1, 1)), np.zeros((1, 0)), np.zeros((1, 1)),
                                e1, e1, np.zeros(0), e1 * 6, np.zeros(1), np.zeros((1, 0)),
                                np.ones((3, 1)), {"voltage_demand": (e1, np.zeros(0), e1 * 6)})
    out = execute_form(form, {}, max_voltage_V=10.0)
    # u0 = 6 (applied 6), u1 = 6 + 6 = 12 (applied 10), u2 = 6 + 16 = 22
    assert out.demand.tolist() == [6.0, 12.0, 22.0]
    assert out.applied.tolist() == [6.0, 10.0, 10.0]


def test_form_shapes_are_checked():
    with pytest.raises(ValueError, match=r"linear form: By must have shape \(1, 1\)"):
        LinearControllerForm(("y",), (False,), np.ones((1, 1)), np.ones((1, 2)),
                             np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros(1),
                             np.zeros(1), np.zeros(1), np.zeros((1, 1)), np.zeros((2, 1)), {})
    with pytest.raises(ValueError, match="zero_at_start needs 1 flags"):
        LinearControllerForm(("y",), (), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)),
                             np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1),
                             np.zeros((1, 1)), np.zeros((2, 1)), {})
