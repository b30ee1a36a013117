"""The form engine against the state-feedback engine and against the Python loop."""

import numpy as np
import pytest

from flexlab.control.observer import HighGainObserver
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.lqr import lqr
from flexlab.labs import rotary_flexible_link as lab
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.signals import sample_times
from flexlab.sim.engine import MetricWindows, tracking_engine
from flexlab.sim.form_engine import FormEngine
from flexlab.sim.jit import have_numba
from flexlab.tracking import run_tracking

pytestmark = pytest.mark.skipif(not have_numba(), reason="the form engine is compiled")
POS = ("theta", "alpha")
CUT = lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S


@pytest.fixture(scope="module")
def case():
    config = lab.LabConfig()
    setup = config.tracking_setup()
    p = lab.nominal_parameters()
    models = [lab.linear_model(p.replace(Ks=p.Ks * f)) for f in (0.9, 1.0, 1.1)]
    gain = lqr(models[1], Q=np.diag(lab.DEFAULT_Q), R=1.0).gain
    t = sample_times(setup.duration_s, 1e-3)
    win = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s), band=0.02,
                                 band_rule=setup.band_rule)
    return setup, models, gain, t, win


def _controller(gain, setup, t, *, partial=False, observers=False):
    est = ([HighGainObserver(sample_time_s=1e-3, cutoff_rad_s=c) for c in (314.0, 60.0)]
           if observers else None)
    return StateFeedback(gain, positions=POS, setpoint=setup.setpoint(t), sample_time_s=1e-3,
                         derivative_cutoff_rad_s=CUT, partial=partial, zero_at_start=("alpha",),
                         velocity_estimators=est)


def test_forms_of_the_filtered_derivatives_equal_the_engine(case):
    setup, models, gain, t, win = case
    gains = np.array([gain, 1.2 * gain])
    forms = [_controller(g, setup, t).linear_form(t.size) for g in gains]
    res = FormEngine(models, sample_time_s=1e-3, limits=dict(setup.limits.max_abs)).run(
        forms, windows=win, signal="theta", deflection="alpha")
    engine, sp, _ = tracking_engine(models, setup, positions=POS, sample_time_s=1e-3,
                                    derivative_cutoff_rad_s=CUT, zero_at_start=("alpha",))
    ref = engine.run(gains, setpoint=sp, windows=win)
    assert res.shape == ref.shape == (3, 2)
    for key, v in ref.spec_values().items():
        np.testing.assert_allclose(res.spec_values()[key], v, rtol=0, atol=1e-9, err_msg=key)


def test_observer_forms_equal_the_python_loop(case):
    setup, models, gain, t, win = case
    ctrl = _controller(gain, setup, t, observers=True)
    res = FormEngine(models[1], sample_time_s=1e-3).run([ctrl.linear_form(t.size)], windows=win,
                                                         signal="theta", deflection="alpha")
    est = [HighGainObserver(sample_time_s=1e-3, cutoff_rad_s=c) for c in (314.0, 60.0)]
    python_ctrl = StateFeedback(gain, positions=POS, setpoint=setup.setpoint_samples(1e-3),
                                sample_time_s=1e-3, zero_at_start=("alpha",),
                                derivative_cutoff_rad_s=CUT, velocity_estimators=est)
    stage = run_tracking("s", LinearModelRig(models[1], lab=lab.LAB.id, compiled=False),
                         python_ctrl, setup)
    m = stage.metrics
    assert res.settling_time_s[0, 0] == pytest.approx(m.settling_time_s, abs=1e-9)
    assert res.overshoot_percent[0, 0] == pytest.approx(m.overshoot_percent, abs=1e-9)
    assert res.max_abs_deflection[0, 0] == pytest.approx(m.max_abs_deflection, abs=1e-12)
    assert res.max_abs_voltage_V[0, 0] == pytest.approx(m.max_abs_voltage_V, abs=1e-9)
