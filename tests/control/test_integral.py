"""The LQR/LQI runtime controller: reference state, the workbook's plain integrator, the
named integrator options, and its linear form against step()."""

import numpy as np
import pytest

from flexlab.control.integral import INTEGRATORS, IntegralStateFeedback

K = [100.0, 50.0, 10.0, 5.0]


def make(**kw):
    kw.setdefault("setpoint", [0.02] * 10)
    return IntegralStateFeedback(K, sample_time_s=1e-3, **kw)


def test_reference_state_is_xd_on_both_carts():
    c = make(integral_gain=0.0)
    u, sig = c.step(0, {"x_c": 0.01, "x_2": 0.005})
    assert u == pytest.approx(100 * 0.01 + 50 * 0.015)
    assert sig["x_d"] == 0.02 and sig["voltage_demand"] == u


def test_integral_accumulates_the_load_cart_error():
    c = make(integral_gain=200.0)
    for k in range(3):
        u, sig = c.step(k, {"x_c": 0.02, "x_2": 0.019})
    assert sig["integral_error"] == pytest.approx(3 * 0.001 * 1e-3)
    assert u == pytest.approx(50 * 0.001 + 200 * 2 * 1e-6, rel=1e-9)  # integral before this step


def test_the_default_is_the_workbooks_plain_integrator_even_when_saturated():
    c = make(integral_gain=1000.0)
    for k in range(5):
        u, _ = c.step(k, {"x_c": -0.2, "x_2": -0.2})  # demand 100*0.22 + 50*0.22 >> 10 V
    assert u > 10 and c.integral == pytest.approx(5 * 0.22e-3)
    d = c.describe()
    assert d["integrator"] == "plain" and d["workbook_integrator"] is True
    assert d["anti_windup"] == "none" and d["held_samples"] == 0 and d["windup_samples"] == 0


def test_anti_windup_is_an_option_that_holds_the_integral_while_saturated():
    c = make(integral_gain=1000.0, anti_windup=True)
    for k in range(5):
        c.step(k, {"x_c": -0.2, "x_2": -0.2})
    assert c.integral == 0.0 and c.windup_samples == 5
    assert c.describe()["workbook_integrator"] is False
    assert c.describe()["anti_windup"].startswith("integral held while |u| >= 10 V")


def test_conditional_band_and_reset_on_a_new_level():
    sp = np.r_[np.full(3, 0.02), np.full(3, -0.02)]
    c = IntegralStateFeedback(K, integral_gain=10.0, setpoint=sp, sample_time_s=1e-3,
                              integrator="conditional", integral_band=0.002,
                              reset_on_setpoint_change=True)
    c.step(0, {"x_c": 0.0, "x_2": 0.0})  # error 20 mm: outside the band, held
    assert c.integral == 0.0 and c.held_samples == 1
    c.step(1, {"x_c": 0.02, "x_2": 0.019})
    assert c.integral == pytest.approx(1e-6)
    c.step(3, {"x_c": -0.02, "x_2": -0.0199})  # the setpoint changed: the integral restarts
    assert c.integral == pytest.approx(-1e-7) and c.resets == 1


def test_delayed_integration_waits_after_each_setpoint_change():
    sp = np.r_[np.full(6, 0.01), np.full(6, -0.01)]
    c = IntegralStateFeedback(K, integral_gain=1.0, setpoint=sp, sample_time_s=1e-3,
                              integrator="delayed", integral_delay_s=0.0035)  # 4 samples
    z = []
    for k in range(12):
        c.step(k, {"x_c": 0.0, "x_2": 0.0})
        z.append(c.integral)
    # level 1: samples 4, 5 integrate +0.01; level 2 restarts at 6, integrates at 10, 11
    expected = [0, 0, 0, 0, 1e-5, 2e-5, 0, 0, 0, 0, -1e-5, -2e-5]
    np.testing.assert_allclose(z, expected, atol=1e-15)
    d = c.describe()
    assert d["integrator"] == "delayed" and d["integral_restarts"] == 1
    assert d["held_samples"] == 8 and d["reset_on_setpoint_change"] is True


def _run_form(form, readings, applied):
    """Execute a LinearControllerForm exactly as LINEAR_FORM.md defines it."""
    y = np.array([[r[p] for p in form.positions] for r in readings])
    y0 = y[0].copy()
    y = y - np.where(form.zero_at_start, y0, 0.0)
    z = form.z0 + form.Z0y @ y[0]
    out = {"u": []} | {name: [] for name in form.signals}
    for k in range(len(readings)):
        r = form.reference[k]
        u = form.C @ z + form.Dy @ y[k] + form.Dr @ r
        out["u"].append(u)
        for name, (sz, sy, sr) in form.signals.items():
            out[name].append(sz @ z + sy @ y[k] + sr @ r)
        z = form.A @ z + form.By @ y[k] + form.Br @ r + form.Bu * applied(u)
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("ki", [0.0, 3.7e3])
def test_linear_form_reproduces_step_sample_by_sample(ki):
    rng = np.random.default_rng(4)
    n = 400
    sp = np.where(np.arange(n) < 170, 0.02, -0.02)
    c = IntegralStateFeedback([231.0, -12.5, 11.0, 42.0], integral_gain=ki, setpoint=sp,
                              sample_time_s=1e-3, derivative_cutoff_rad_s=(300.0, 900.0))
    readings = [{"x_c": v[0], "x_2": v[1]}
                for v in 0.005 + np.cumsum(rng.normal(0, 1e-4, (n, 2)), axis=0)]
    form = c.linear_form(n)
    got = _run_form(form, readings, lambda u: min(max(u, -10.0), 10.0))
    c.reset()
    ref = {"u": []} | {name: [] for name in form.signals}
    for k, r in enumerate(readings):
        u, sig = c.step(k, r)
        ref["u"].append(u)
        for name in form.signals:
            ref[name].append(sig[name])
    assert set(form.signals) == set(sig) and np.max(np.abs(ref["u"])) > 10  # clipped too
    for name, values in ref.items():
        np.testing.assert_allclose(got[name], values, rtol=0, atol=1e-12, err_msg=name)
    assert form.description["integrator"] == ("plain" if ki else "none")


def test_nonlinear_options_have_no_linear_form():
    assert make(integral_gain=5.0, anti_windup=True).linear_form(10) is None
    assert make(integral_gain=5.0, integrator="conditional",
                integral_band=1e-3).linear_form(10) is None
    assert make(integral_gain=5.0, integrator="delayed",
                integral_delay_s=0.3).linear_form(10) is None
    assert set(INTEGRATORS) == {"plain", "conditional", "delayed"}


def test_bad_arguments():
    with pytest.raises(ValueError, match="need 4 gains for two positions; got 3"):
        IntegralStateFeedback([1, 2, 3], setpoint=[0], sample_time_s=1e-3)
    with pytest.raises(ValueError, match="integral_band must be positive"):
        make(integrator="conditional", integral_band=0.0)
    with pytest.raises(ValueError, match="integral_band belongs to the 'conditional' integrator"):
        make(integral_band=1e-3)
    with pytest.raises(ValueError, match="integral_delay_s belongs to the 'delayed' integrator"):
        make(integrator="delayed")
    with pytest.raises(ValueError, match="unknown integrator 'leaky'; choose one of plain, "
                                         "conditional, delayed"):
        make(integrator="leaky")
    with pytest.raises(ValueError, match="reset_on_setpoint_change is an option of the "
                                         "'conditional' integrator"):
        make(reset_on_setpoint_change=True)
    with pytest.raises(ValueError, match="sample time must be positive"):
        IntegralStateFeedback(K, setpoint=[0], sample_time_s=0.0)
