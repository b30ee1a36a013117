"""The compiled twins against the Python twins, sample by sample, for every experiment."""

import math

import numpy as np
import pytest

from flexlab.analysis.step_metrics import tracking_metrics
from flexlab.control.integral import IntegralStateFeedback
from flexlab.control.observer import HighGainObserver
from flexlab.control.pd import PDTracker
from flexlab.control.state_feedback import OpenLoop, StateFeedback
from flexlab.labs import rotary_flexible_link as link_lab
from flexlab.rigs import compiled
from flexlab.rigs.loop import SafetyLimits, run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig
from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig
from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig
from flexlab.signals import Chirp, SquareWave, sample_times
from flexlab.sim.engine import MetricWindows
from flexlab.sim.jit import have_numba

pytestmark = pytest.mark.skipif(not have_numba(), reason="the compiled twins need numba")

DT = 1e-3
LINK_K = [22.0, -45.0, 1.6, 0.4]
WAVE = SquareWave(amplitude=math.radians(30), frequency_Hz=0.33,
                  rate_limit_per_s=math.radians(286.5))


def _link_controller(duration=4.0, partial=False):
    return StateFeedback(LINK_K, positions=("theta", "alpha"),
                         setpoint=WAVE(sample_times(duration, DT)), sample_time_s=DT,
                         derivative_cutoff_rad_s=(2 * np.pi * 50, 2 * np.pi * 5),
                         zero_at_start=("alpha",), partial=partial)


def _both(make_rig, make_controller, duration, **kw):
    """The same experiment on the Python twin and compiled; both runs and rigs."""
    rp, rc = make_rig(False), make_rig(True)
    a = run_experiment(rp, make_controller(), duration_s=duration, **kw)
    b = run_experiment(rc, make_controller(), duration_s=duration, **kw)
    return a, b, rp, rc


def _same(a, b, atol=1e-9):
    assert list(a.signals) == list(b.signals)
    assert a.time.size == b.time.size
    np.testing.assert_array_equal(a.time, b.time)
    for name in a.signals:
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=atol, err_msg=name)
    assert a.meta == b.meta


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("partial", [False, True])
def test_link_closed_loop_matches_the_python_twin(noise, partial):
    def rig(c):
        return VirtualFlexibleLinkRig(seed=3, noise=noise, compiled=c)

    a, b, rp, rc = _both(rig, lambda: _link_controller(partial=partial), 4.0,
                         limits=SafetyLimits({"alpha": math.radians(25)}))
    _same(a, b)
    assert a.meta["stop_reason"] is None
    # the noise is the Python twin's own stream: the gauge readings agree exactly
    np.testing.assert_array_equal(a["alpha"], b["alpha"])
    assert rp.time_s == rc.time_s and rp._noise_i == rc._noise_i
    np.testing.assert_allclose(rc.true_state()["modal_coordinates"],
                               rp.true_state()["modal_coordinates"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("location", ["tip", "middle", "base"])
def test_link_free_oscillation_matches_at_every_location(location):
    n = 3000
    a, b, _, _ = _both(lambda c: VirtualFlexibleLinkRig(seed=5, compiled=c),
                       lambda: OpenLoop(np.zeros(n)), 3.0, experiment="free_oscillation",
                       prepare_options={"location": location})
    _same(a, b)
    assert a.meta["rig"]["free_oscillation"]["location"] == location
    assert np.ptp(b["alpha"]) > math.radians(5)  # it did oscillate


def test_link_open_loop_chirp_and_the_noise_stream_continues():
    chirp = Chirp(amplitude=1.5, start_Hz=0.1, stop_Hz=20.0, duration_s=5.0)
    u = chirp(sample_times(5.0, DT))
    rp = VirtualFlexibleLinkRig(seed=2, compiled=False)
    rc = VirtualFlexibleLinkRig(seed=2)
    runs = {}
    for name, rig in (("python", rp), ("compiled", rc)):
        first = run_experiment(rig, OpenLoop(u), duration_s=5.0, experiment="open_loop")
        rig.compiled = False  # the next experiment on the Python loop, after a compiled one
        second = run_experiment(rig, OpenLoop(np.zeros(500)), duration_s=0.5,
                                experiment="open_loop")
        runs[name] = (first, second)
    _same(runs["python"][0], runs["compiled"][0])
    np.testing.assert_array_equal(runs["python"][1]["alpha"], runs["compiled"][1]["alpha"])


def test_link_limit_stops_the_run_as_the_python_loop_does():
    lim = SafetyLimits({"alpha": math.radians(2.0)})
    a, b, rp, rc = _both(lambda c: VirtualFlexibleLinkRig(seed=1, compiled=c),
                         lambda: OpenLoop(np.full(3000, 6.0)), 3.0, limits=lim,
                         experiment="open_loop")
    _same(a, b)
    assert "exceeded the 2.0 deg limit" in b.meta["stop_reason"]
    assert b["voltage"][-1] == 0.0 and b.time.size < 3000
    assert rp._k == rc._k == b.time.size - 1


def test_limit_at_the_first_sample_and_a_non_finite_demand():
    # a limit broken at once: no controller signal is recorded at all
    lim = SafetyLimits({"theta": -1.0})
    a, b, _, _ = _both(lambda c: VirtualFlexibleJointRig(seed=1, compiled=c),
                       lambda: OpenLoop(np.ones(100)), 0.1, limits=lim, experiment="open_loop")
    _same(a, b)
    assert list(b.signals) == ["theta", "alpha", "voltage"] and b.time.size == 1
    volts = np.ones(200)
    volts[50] = math.nan
    a, b, _, _ = _both(lambda c: VirtualFlexibleJointRig(seed=1, compiled=c),
                       lambda: OpenLoop(volts), 0.2, experiment="open_loop")
    _same(a, b)
    assert "output is not finite (nan)" in b.meta["stop_reason"] and b.time.size == 51


def test_joint_sweep_with_the_pd_tracker_and_closed_loop_with_observers():
    chirp = Chirp(amplitude=math.radians(0.5), start_Hz=1.0, stop_Hz=5.0, duration_s=4.0)
    sp = chirp(sample_times(4.0, DT))
    a, b, _, _ = _both(lambda c: VirtualFlexibleJointRig(seed=4, compiled=c),
                       lambda: PDTracker(sp, kp=300.0, kd=4.0, sample_time_s=DT,
                                         cutoff_rad_s=314.0), 4.0, experiment="sine_sweep")
    _same(a, b)

    def ctrl():
        obs = [HighGainObserver(sample_time_s=DT, cutoff_rad_s=314.0) for _ in range(2)]
        return StateFeedback([30.0, -25.0, 1.2, 0.1], positions=("theta", "alpha"),
                             setpoint=WAVE(sample_times(4.0, DT)) * 2 / 3, sample_time_s=DT,
                             velocity_estimators=obs)

    a, b, rp, rc = _both(lambda c: VirtualFlexibleJointRig(seed=4, compiled=c), ctrl, 4.0,
                         limits=SafetyLimits({"alpha": math.radians(30)}))
    _same(a, b)
    assert rp.true_state() == pytest.approx(rc.true_state(), abs=1e-12)


def test_linear_disturbance_end_stops_and_free_response():
    def ctrl():
        return IntegralStateFeedback([900.0, 2500.0, 30.0, 5.0], setpoint=np.zeros(2000),
                                     sample_time_s=DT)

    opts = {"disturbance_N": 3.0, "disturbance_start_s": 0.5, "disturbance_width_s": 0.3}
    a, b, _, _ = _both(lambda c: VirtualLinearFlexibleJointRig(seed=2, compiled=c), ctrl, 2.0,
                       prepare_options=opts, limits=SafetyLimits({"x_c": 0.15}))
    _same(a, b)
    assert np.max(np.abs(b["x_2"])) > 1e-3  # the pulse moved the load cart
    # full voltage into the end stop (no software limit): both carts stop there
    a, b, rp, rc = _both(lambda c: VirtualLinearFlexibleJointRig(seed=2, compiled=c),
                         lambda: OpenLoop(np.full(3000, 10.0)), 3.0, experiment="open_loop")
    _same(a, b)
    assert rp.true_state()["end_stop_hit"] == rc.true_state()["end_stop_hit"] != []
    a, b, _, _ = _both(lambda c: VirtualLinearFlexibleJointRig(seed=2, compiled=c),
                       lambda: OpenLoop(np.zeros(2000)), 2.0, experiment="free_oscillation",
                       prepare_options={"initial_x2_m": -0.02})
    _same(a, b)
    assert b["x_c"].max() == 0.0 and b["x_2"].min() < -0.019


def test_linear_model_rig_runs_compiled_too():
    model = link_lab.linear_model(link_lab.nominal_parameters())
    a, b, _, _ = _both(lambda c: LinearModelRig(model, lab="x", compiled=c),
                       lambda: _link_controller(6.0), 6.0)
    _same(a, b)


def test_the_python_path_can_be_forced(monkeypatch):
    form = _link_controller().linear_form(100)
    rig = VirtualFlexibleLinkRig(seed=1)
    rig.prepare("closed_loop")
    assert rig.run_compiled(form, 100, {}) is not None
    monkeypatch.setenv(compiled.ENV_VAR, "python")
    assert rig.run_compiled(form, 100, {}) is None
    monkeypatch.delenv(compiled.ENV_VAR)
    assert VirtualFlexibleLinkRig(seed=1, compiled=False).run_compiled(form, 100, {}) is None


def test_a_subclass_that_changes_step_is_not_run_from_its_parents_form():
    class Doubled(OpenLoop):
        def step(self, k, readings):
            u, extra = super().step(k, readings)
            return 2 * u, extra

    run = run_experiment(VirtualFlexibleJointRig(seed=1), Doubled(np.ones(10)), duration_s=0.01,
                         experiment="open_loop")
    assert run["voltage"].tolist() == [2.0] * 10


def test_batch_metrics_equal_the_single_runs():
    setup = link_lab.LabConfig(tracking_duration_s=4.0).tracking_setup()
    t = sample_times(4.0, DT)
    windows = MetricWindows.from_steps(t, setup.setpoint.steps(4.0), band=0.02)
    forms = [_link_controller().linear_form(t.size),
             _link_controller(partial=True).linear_form(t.size)]
    rigs = [VirtualFlexibleLinkRig(seed=s) for s in (1, 2, 3)]
    res = compiled.run_twin_batch(rigs, forms, windows=windows, signal="theta",
                                  deflection="alpha", limits=dict(setup.limits.max_abs))
    assert res.runs == 6
    for r in range(res.runs):
        rig = VirtualFlexibleLinkRig(seed=(1, 2, 3)[res.variant[r]])
        run = run_experiment(rig, _link_controller(partial=bool(res.controller[r])),
                             duration_s=4.0, limits=setup.limits)
        m = tracking_metrics(run.time, run["theta"], steps=setup.setpoint.steps(4.0), band=0.02,
                             deflection=run["alpha"], voltage=run["voltage_demand"])
        assert res.settling_time_s[r] == pytest.approx(m.settling_time_s, abs=1e-9)
        assert res.overshoot_percent[r] == pytest.approx(m.overshoot_percent, abs=1e-9)
        assert res.max_abs_deflection[r] == pytest.approx(m.max_abs_deflection, abs=1e-12)
        assert res.max_abs_voltage_V[r] == pytest.approx(m.max_abs_voltage_V, abs=1e-9)
        assert res.steady_state_error[r] == pytest.approx(m.steady_state_error, abs=1e-12)
    assert res.to_dict()["variant"] == res.variant.tolist()
    with pytest.raises(ValueError, match="twins of one size"):
        compiled.run_twin_batch([VirtualFlexibleLinkRig(seed=1),
                                 VirtualFlexibleLinkRig(seed=1, n_modes=2)], forms[:1],
                                windows=windows, signal="theta", deflection="alpha")


def test_ctrl_c_during_a_compiled_run_keeps_the_loop_contract(monkeypatch):
    from flexlab.rigs.loop import ExperimentInterrupted

    rig = VirtualFlexibleJointRig(seed=1)

    def interrupted(form, n, limits):
        raise KeyboardInterrupt

    monkeypatch.setattr(rig, "run_compiled", interrupted)
    with pytest.raises(ExperimentInterrupted) as info:
        run_experiment(rig, OpenLoop(np.ones(100)), duration_s=0.1, experiment="open_loop")
    assert info.value.run.meta["stop_reason"] == "interrupted by the user; output set to 0 V"
    assert rig.voltage_V == 0.0
