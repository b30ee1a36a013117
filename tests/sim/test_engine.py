"""The closed-loop engine against the reference loop and python-control."""

import numpy as np
import pytest

import control
from flexlab.design.lqr import lqr
from flexlab.errors import DesignError
from flexlab.labs import rotary_flexible_link as lab
from flexlab.linear import LinearModel
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.signals import SquareWave
from flexlab.sim import engine as engine_module
from flexlab.sim import kernels
from flexlab.sim.engine import ClosedLoopEngine, MetricWindows, tracking_engine
from flexlab.sim.jit import CompileFailed
from flexlab.tracking import TrackingSetup, run_tracking

KERNELS = [False] + ([True] if kernels.HAVE_NUMBA else [])
POS = ("theta", "alpha")


@pytest.fixture(scope="module")
def link():
    config = lab.LabConfig()
    model = lab.linear_model(lab.nominal_parameters())
    gain = lqr(model, Q=np.diag(lab.DEFAULT_Q), R=1.0).gain
    return config, model, gain


def _engine(model, setup, config):
    return tracking_engine(model, setup, positions=POS, sample_time_s=1e-3,
                           derivative_cutoff_rad_s=config.derivative_cutoff_rad_s,
                           zero_at_start=("alpha",))


def _reference(model, gain, setup, config, partial=False):
    controller = lab.feedback(gain, setup, sample_time_s=1e-3,
                              derivative_cutoff_rad_s=config.derivative_cutoff_rad_s,
                              partial=partial)
    return run_tracking("s", LinearModelRig(model, lab=lab.LAB.id), controller, setup)


def _compare(res, stage):
    run, tr = stage.run, res.trajectories
    np.testing.assert_allclose(tr["positions"][:, 0, 0, 0], run["theta"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr["positions"][:, 1, 0, 0], run["alpha"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr["velocities"][:, 0, 0, 0], run["theta_dot"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr["velocities"][:, 1, 0, 0], run["alpha_dot"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr["voltage_demand"][:, 0, 0], run["voltage_demand"], rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(tr["voltage"][:, 0, 0], run["voltage"], rtol=0, atol=1e-9)
    m = stage.metrics
    assert res.settling_time_s[0, 0] == pytest.approx(m.settling_time_s, abs=1e-9)
    assert res.overshoot_percent[0, 0] == pytest.approx(m.overshoot_percent, abs=1e-9)
    assert res.max_abs_deflection[0, 0] == pytest.approx(m.max_abs_deflection, abs=1e-12)
    assert res.max_abs_voltage_V[0, 0] == pytest.approx(m.max_abs_voltage_V, abs=1e-9)
    assert res.steady_state_error[0, 0] == pytest.approx(m.steady_state_error, abs=1e-12)
    for w, step in enumerate(m.steps):
        assert res.steps["settling_time_s"][w, 0, 0] == pytest.approx(step.settling_time_s,
                                                                     abs=1e-9)


@pytest.mark.parametrize("use_numba", KERNELS)
@pytest.mark.parametrize("partial", [False, True])
def test_engine_matches_the_reference_loop_of_the_lab(link, use_numba, partial):
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, win = _engine(model, setup, config)
    res = engine.run(gain, setpoint=sp, windows=win, partial=partial, record=True,
                     use_numba=use_numba)
    stage = _reference(model, gain, setup, config, partial=partial)
    _compare(res, stage)
    assert res.kernel.startswith("numba" if use_numba else "numpy")
    assert res.stopped_at[0, 0] == -1


@pytest.mark.parametrize("use_numba", KERNELS)
def test_saturated_sharp_square_wave_matches_the_reference(link, use_numba):
    config, model, gain = link
    setup = config.tracking_setup()
    sharp = TrackingSetup(setpoint=SquareWave(amplitude=np.radians(30), frequency_Hz=0.33),
                          duration_s=setup.duration_s, settling_band=0.02, specs=setup.specs,
                          limits=setup.limits)
    engine, sp, win = _engine(model, sharp, config)
    res = engine.run(gain, setpoint=sp, windows=win, record=True, use_numba=use_numba)
    stage = _reference(model, gain, sharp, config)
    assert np.max(np.abs(stage.run["voltage_demand"])) > 10.0  # the clip is exercised
    _compare(res, stage)


@pytest.mark.parametrize("use_numba", KERNELS)
def test_safety_limit_stops_the_run_and_fails_the_metrics(link, use_numba):
    config, model, gain = link
    setup = config.tracking_setup()
    tight = TrackingSetup(setpoint=setup.setpoint, duration_s=setup.duration_s,
                          settling_band=0.02, specs=setup.specs,
                          limits=SafetyLimits({"alpha": np.radians(2.0)}))
    engine, sp, win = _engine(model, tight, config)
    res = engine.run(gain, setpoint=sp, windows=win, use_numba=use_numba)
    stage = _reference(model, gain, tight, config)
    assert stage.run.meta["stop_reason"]
    assert res.stopped_at[0, 0] == stage.run.time.size - 1
    assert np.isinf(res.settling_time_s[0, 0]) and np.isinf(res.max_abs_voltage_V[0, 0])


@pytest.mark.parametrize("use_numba", KERNELS)
def test_unsaturated_exact_state_feedback_matches_python_control(link, use_numba):
    _, model, gain = link
    full = model.with_outputs(np.eye(4), np.zeros((4, 1)), model.states)
    engine = ClosedLoopEngine(full, positions=model.states, sample_time_s=1e-3,
                              derivative_cutoff_rad_s=100.0, max_voltage_V=1e9)
    n = 3000
    t = np.arange(n) * 1e-3
    ref = np.radians(5.0) * np.sin(2 * np.pi * 0.7 * t)
    steps = SquareWave(amplitude=1.0, frequency_Hz=1.0).steps(3.0)
    win = MetricWindows.from_steps(t, steps, band=0.02)
    k8 = np.concatenate([gain, np.zeros(4)])  # no weight on the velocity estimates
    res = engine.run(k8, setpoint=ref, windows=win, record=True, use_numba=use_numba)
    disc = model.discretize(1e-3)
    K = gain[None, :]
    cl = control.ss(disc.A - disc.B @ K, disc.B * gain[0], np.eye(4), np.zeros((4, 1)), 1e-3)
    y = control.forced_response(cl, T=t, U=ref).outputs
    np.testing.assert_allclose(res.trajectories["states"][:, :, 0, 0], y.T, rtol=0, atol=1e-9)
    assert np.max(np.abs(y[0])) > np.radians(2.0)


@pytest.mark.parametrize("use_numba", KERNELS)
def test_batch_of_gains_and_plants_equals_single_runs(link, use_numba):
    config, model, gain = link
    setup = config.tracking_setup()
    p = lab.nominal_parameters()
    models = [lab.linear_model(p.replace(Ks=p.Ks * f)) for f in (0.8, 1.0, 1.2)]
    gains = gain[None, :] * np.array([0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6])[:, None]
    engine, sp, win = tracking_engine(models, setup, positions=POS, sample_time_s=1e-3,
                                      derivative_cutoff_rad_s=config.derivative_cutoff_rad_s,
                                      zero_at_start=("alpha",))
    batch = engine.run(gains, setpoint=sp, windows=win, use_numba=use_numba)
    assert batch.shape == (3, 9)
    for i, m in enumerate(models):
        single_engine, _, _ = _engine(m, setup, config)
        for j in (0, 4, 8):
            one = single_engine.run(gains[j], setpoint=sp, windows=win, use_numba=use_numba)
            for key, v in one.spec_values().items():
                assert batch.spec_values()[key][i, j] == pytest.approx(v[0, 0], abs=1e-12), key
    # a stiffer link deflects less under the same gain
    d = batch.max_abs_deflection[:, 4]
    assert d[0] > d[1] > d[2]


def test_numba_and_numpy_kernels_agree_with_integral_action(link):
    if not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, win = _engine(model, setup, config)
    gains = np.vstack([gain, 1.1 * gain])
    a = engine.run(gains, setpoint=sp, windows=win, integral_gain=[5.0, 0.0], record=True,
                   use_numba=True)
    b = engine.run(gains, setpoint=sp, windows=win, integral_gain=[5.0, 0.0], record=True,
                   use_numba=False)
    np.testing.assert_allclose(a.trajectories["states"], b.trajectories["states"], atol=1e-12)
    c = engine.run(gains, setpoint=sp, windows=win, record=True, use_numba=False)
    # the integral term changes the first design only
    assert np.max(np.abs(a.trajectories["states"][:, 0, 0, 0]
                         - c.trajectories["states"][:, 0, 0, 0])) > 1e-4
    np.testing.assert_allclose(a.trajectories["states"][:, :, 0, 1],
                               c.trajectories["states"][:, :, 0, 1], atol=1e-12)


def test_bad_inputs_are_refused(link):
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, win = _engine(model, setup, config)
    with pytest.raises(DesignError, match="gains need 4 entries"):
        engine.run(gain[:3], setpoint=sp, windows=win)
    with pytest.raises(DesignError, match="not outputs of the model"):
        ClosedLoopEngine(model, positions=("theta", "phi"), sample_time_s=1e-3,
                         derivative_cutoff_rad_s=10.0)
    with pytest.raises(DesignError, match="cut-offs"):
        ClosedLoopEngine(model, positions=POS, sample_time_s=1e-3, derivative_cutoff_rad_s=5e3)
    with pytest.raises(DesignError, match="continuous"):
        ClosedLoopEngine(model.discretize(1e-3), positions=POS, sample_time_s=1e-3,
                         derivative_cutoff_rad_s=10.0)
    assert isinstance(model, LinearModel)


def test_without_numba_the_numpy_kernel_runs(link, monkeypatch):
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, win = _engine(model, setup, config)
    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)
    res = engine.run(gain, setpoint=sp, windows=win)
    assert res.kernel == "numpy"
    with pytest.raises(RuntimeError, match="numba is not available"):
        kernels.kernel(True)


def test_a_kernel_that_cannot_compile_falls_back_for_that_call_only(link, monkeypatch):
    if not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, win = _engine(model, setup, config)
    real, failed = engine_module.call_compiled, []

    def fails_once(fn, *args, key=None):
        if not failed:
            failed.append(key)
            raise CompileFailed("numba could not compile it here")
        return real(fn, *args, key=key)

    monkeypatch.setattr(engine_module, "call_compiled", fails_once)
    a = engine.run(gain, setpoint=sp, windows=win)
    b = engine.run(gain, setpoint=sp, windows=win)
    assert a.kernel == "numpy (numba failed to compile)" and b.kernel.startswith("numba")
    assert kernels.HAVE_NUMBA  # nothing was switched off
    for key, v in a.spec_values().items():
        assert b.spec_values()[key][0, 0] == pytest.approx(v[0, 0], abs=1e-9), key


@pytest.mark.parametrize("use_numba", KERNELS)
def test_the_level_band_rule_settles_against_the_commanded_level(link, use_numba):
    config, model, gain = link
    setup = config.tracking_setup()
    engine, sp, _ = _engine(model, setup, config)
    t = np.arange(sp.size) * 1e-3
    steps = setup.setpoint.steps(setup.duration_s)
    step_rule = MetricWindows.from_steps(t, steps, band=0.04)
    level = MetricWindows.from_steps(t, steps, band=0.04, band_rule="level")
    # 0 -> 30 deg first (both rules agree), then +-30 deg steps of 60 deg: half the band
    np.testing.assert_allclose(level.band_abs[0], step_rule.band_abs[0])
    np.testing.assert_allclose(level.band_abs[1:], 0.5 * step_rule.band_abs[1:])
    np.testing.assert_allclose(np.degrees(level.band_abs), 1.2)
    a = engine.run(gain, setpoint=sp, windows=step_rule, use_numba=use_numba)
    b = engine.run(gain, setpoint=sp, windows=level, use_numba=use_numba)
    assert b.settling_time_s[0, 0] > a.settling_time_s[0, 0]  # a narrower band settles later
    with pytest.raises(ValueError, match="band_rule must be one of step, level"):
        MetricWindows.from_steps(t, steps, band=0.04, band_rule="workbook")
