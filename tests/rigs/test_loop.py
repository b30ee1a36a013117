import math
import os
import signal
import threading

import numpy as np
import pytest

from flexlab.control import OpenLoop
from flexlab.errors import RigError, RigStop
from flexlab.params import rotary_flexible_link_nominal
from flexlab.plants.rotary_flexible_link import linear_model
from flexlab.rigs.loop import (
    ExperimentFailed,
    ExperimentInterrupted,
    SafetyLimits,
    run_experiment,
)
from flexlab.rigs.model_rig import LinearModelRig


class ScriptedRig:
    """A rig whose alpha reading follows a script; logs every voltage written."""

    lab = "test"
    sample_time_s = 1e-3
    sensor_names = ("theta", "alpha")
    max_voltage_V = 10.0

    def __init__(self, alpha, *, interrupt_at=None):
        self.alpha = list(alpha)
        self.k = 0
        self.written = []
        self.voltage_V = None
        self.interrupt_at = interrupt_at

    def __enter__(self):
        self.voltage_V = 0.0
        return self

    def __exit__(self, *exc):
        self.voltage_V = 0.0
        self.written.append(("exit", 0.0))

    def prepare(self, experiment, **options):
        self.k = 0

    def read(self):
        if self.interrupt_at is not None and self.k == self.interrupt_at:
            raise KeyboardInterrupt
        return {"theta": 0.0, "alpha": self.alpha[min(self.k, len(self.alpha) - 1)]}

    def write(self, v):
        self.voltage_V = v
        self.written.append((self.k, v))

    def wait(self):
        self.k += 1

    def provenance(self):
        return {"kind": "scripted"}


LIMIT = SafetyLimits({"alpha": math.radians(25)})


def test_limit_sets_zero_volts_from_that_sample_and_keeps_data():
    alpha = [0.0] * 50 + [math.radians(26)] * 50
    rig = ScriptedRig(alpha)
    run = run_experiment(rig, OpenLoop(np.full(100, 5.0)), duration_s=0.1, limits=LIMIT)
    assert run.time.size == 51  # 50 normal samples + the one that tripped
    assert np.all(run["voltage"][:50] == 5.0)
    assert run["voltage"][50] == 0.0
    assert (50, 0.0) in rig.written and (50, 5.0) not in rig.written
    assert rig.voltage_V == 0.0
    assert run.meta["stop_reason"] == ("stopped at t = 0.050 s: |alpha| = 26.0 deg exceeded the "
                                       "25.0 deg limit; output set to 0 V")


def test_non_finite_reading_stops_the_run():
    rig = ScriptedRig([0.0] * 10 + [float("nan")])
    run = run_experiment(rig, OpenLoop(np.ones(100)), duration_s=0.1, limits=LIMIT)
    assert run.time.size == 11
    assert run["voltage"][-1] == 0.0
    assert "reading 'alpha' is not finite" in run.meta["stop_reason"]


def test_command_clipped_and_demand_recorded():
    rig = ScriptedRig([0.0])
    run = run_experiment(rig, OpenLoop(np.full(10, 24.0)), duration_s=0.01)
    assert np.all(run["voltage"] == 10.0) and np.all(run["voltage_demand"] == 24.0)
    assert run.meta["stop_reason"] is None


def test_ctrl_c_leaves_motor_at_zero_and_keeps_partial_run():
    rig = ScriptedRig([0.0], interrupt_at=30)
    with pytest.raises(ExperimentInterrupted) as err:
        run_experiment(rig, OpenLoop(np.full(100, 3.0)), duration_s=0.1)
    assert rig.voltage_V == 0.0 and rig.written[-1] == ("exit", 0.0)
    assert err.value.run.time.size == 30
    assert err.value.run.meta["stop_reason"] == "interrupted by the user; output set to 0 V"
    assert isinstance(err.value, KeyboardInterrupt)


def test_model_rig_open_loop_matches_analytic_speed():
    p = rotary_flexible_link_nominal().replace(Ks=1.2)
    m = linear_model(p)
    rig = LinearModelRig(m, lab="rotary-flexible-link")
    run = run_experiment(rig, OpenLoop(np.full(3000, 1.0)), duration_s=3.0,
                         experiment="open_loop")
    # steady speed for 1 V: torque gain / (Beq + back-emf damping)
    g = p.eta_g * p.Kg * p.eta_m * p.kt / p.Rm
    speed = g / (p.Beq + g * p.Kg * p.km)
    measured = np.diff(run["theta"][-200:]).mean() / 1e-3
    assert measured == pytest.approx(speed, rel=1e-3)


class NanController:
    def reset(self):
        pass

    def step(self, k, readings):
        return (float("nan") if k == 5 else 1.0), {}


def test_non_finite_controller_output_stops_with_zero_volts():
    rig = ScriptedRig([0.0])
    run = run_experiment(rig, NanController(), duration_s=0.1)
    assert run.time.size == 6 and run["voltage"][-1] == 0.0
    assert run.meta["stop_reason"].startswith("stopped at t = 0.005 s: the controller's output "
                                              "is not finite")


# --- stop signals, rig stops and failures, streaming -------------------------------------
class SignallingRig(ScriptedRig):
    """Sends itself a signal while reading sample ``at`` (as a kill from a shell would)."""

    def __init__(self, signum, at):
        super().__init__([0.0])
        self.signum, self.at = signum, at

    def read(self):
        if self.k == self.at:
            os.kill(os.getpid(), self.signum)
        return super().read()


@pytest.mark.parametrize(("signum", "code", "reason"), [
    (signal.SIGINT, 130, "interrupted by the user; output set to 0 V"),
    (signal.SIGTERM, 143, "stopped by SIGTERM; output set to 0 V"),
    (signal.SIGHUP, 129, "stopped by SIGHUP; output set to 0 V"),
])
def test_a_stop_signal_is_a_flag_read_every_sample(signum, code, reason):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    rig = SignallingRig(signum, at=30)
    with pytest.raises(ExperimentInterrupted) as err:
        run_experiment(rig, OpenLoop(np.full(100, 3.0)), duration_s=0.1)
    # sample 30 was finished with its voltage; before sample 31 the loop set 0 V
    assert err.value.run.time.size == 31 and rig.written[-2:] == [(31, 0.0), ("exit", 0.0)]
    assert err.value.exit_code == code and err.value.signum == signum
    assert err.value.run.meta["stop_reason"] == reason
    assert {s: signal.getsignal(s) for s in before} == before  # handlers given back


def test_no_interrupt_is_lost_or_printed_as_ignored(capfd):
    """Ctrl-C from outside, landing anywhere (a destructor run by the collector), stops the run."""

    class Litter:
        def __init__(self):
            self.me = self  # a cycle: freed by the collector, which calls __del__

        def __del__(self):
            sum(range(300))  # most of the loop's time is spent here

    class Littering(OpenLoop):
        def step(self, k, readings):
            for _ in range(60):
                Litter()
            return super().step(k, readings)

    for delay in (0.03, 0.05, 0.07, 0.09, 0.11, 0.13, 0.15, 0.17):
        rig = ScriptedRig([0.0])
        timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            with pytest.raises(ExperimentInterrupted):
                run_experiment(rig, Littering(np.ones(100_000)), duration_s=100.0)
        finally:
            timer.join()
        assert rig.voltage_V == 0.0
    assert "Exception ignored" not in capfd.readouterr().err


class FailingRig(ScriptedRig):
    def __init__(self, error, at):
        super().__init__([0.0])
        self.error, self.at = error, at

    def read(self):
        if self.k == self.at:
            raise self.error
        return super().read()


def test_a_rig_stop_ends_the_run_like_a_limit_and_keeps_the_data():
    rig = FailingRig(RigStop("a sample was 51.0 ms late"), at=40)
    run = run_experiment(rig, OpenLoop(np.full(100, 2.0)), duration_s=0.1)
    assert run.time.size == 40 and np.all(run["voltage"] == 2.0)
    assert run.meta["stop_reason"] == ("stopped at t = 0.040 s: a sample was 51.0 ms late; "
                                       "output set to 0 V")
    assert rig.written[-1] == ("exit", 0.0)


def test_a_rig_error_mid_run_carries_the_partial_run():
    rig = FailingRig(RigError("cannot read the board: USB device removed"), at=25)
    with pytest.raises(ExperimentFailed, match="^cannot read the board: USB device removed$") as e:
        run_experiment(rig, OpenLoop(np.full(100, 2.0)), duration_s=0.1)
    assert isinstance(e.value, RigError) and e.value.run.time.size == 25
    assert rig.written[-1] == ("exit", 0.0)


class ListSink:
    def __init__(self, fail_at=None):
        self.begun, self.rows, self.ended, self.fail_at = None, [], None, fail_at

    def begin(self, info):
        self.begun = dict(info)

    def append(self, time_s, values):
        if self.fail_at is not None and len(self.rows) == self.fail_at:
            raise OSError("No space left on device")
        self.rows.append((time_s, dict(values)))

    def end(self, info):
        self.ended = dict(info)


def test_every_sample_goes_to_the_sink_and_the_sink_hears_how_the_run_ended():
    sink = ListSink()
    run = run_experiment(ScriptedRig([0.0]), OpenLoop(np.full(50, 1.5)), duration_s=0.05,
                         sink=sink, meta={"stage": "demo"})
    assert sink.begun["stage"] == "demo" and sink.begun["sample_time_s"] == 1e-3
    assert [t for t, _ in sink.rows] == run.time.tolist()
    assert all(v["voltage"] == 1.5 for _, v in sink.rows)
    assert sink.ended == {"status": "complete", "stop_reason": None}
    sink = ListSink()
    with pytest.raises(ExperimentInterrupted):
        run_experiment(SignallingRig(signal.SIGTERM, at=10), OpenLoop(np.ones(50)),
                       duration_s=0.05, sink=sink)
    assert len(sink.rows) == 11 and sink.ended["status"] == "interrupted"
    sink = ListSink()
    run_experiment(ScriptedRig([0.0] * 20 + [1.0]), OpenLoop(np.ones(50)), duration_s=0.05,
                   sink=sink, limits=LIMIT)
    assert sink.ended["status"] == "stopped"


def test_a_failing_sink_does_not_stop_the_run():
    run = run_experiment(ScriptedRig([0.0]), OpenLoop(np.ones(50)), duration_s=0.05,
                         sink=ListSink(fail_at=7))
    assert run.time.size == 50 and run.meta["stream_error"] == "No space left on device"
