"""The HIL rig on the fake Quanser board: pacing, watchdog, deadlines, limits, 0 V on every exit."""

import dataclasses
import math
import re
import sys
import time

import numpy as np
import pytest

from flexlab.control import OpenLoop
from flexlab.errors import MissingDependencyError, RigError
from flexlab.rigs.hil.rig import HILRig
from flexlab.rigs.hil.timing import DeadlinePolicy
from flexlab.rigs.hil.wiring import AmplifierWiring, default_wiring
from flexlab.rigs.loop import ExperimentFailed, run_experiment

LINK = "rotary-flexible-link"


def rig_on(bench, lab=LINK, **changes):
    w = dataclasses.replace(default_wiring(lab), **changes)
    return HILRig(w, host_clock=bench.host_clock)


def counting(monkeypatch, hw, name):
    calls = []
    original = getattr(hw.HIL, name)

    def wrapper(self, *args):
        calls.append(args)
        return original(self, *args)

    monkeypatch.setattr(hw.HIL, name, wrapper)
    return calls


class Hand(OpenLoop):
    """Open loop that does something to the bench at sample ``at``."""

    def __init__(self, voltage, at, action):
        super().__init__(voltage)
        self.at, self.action = at, action

    def step(self, k, readings):
        if k == self.at:
            self.action()
        return super().step(k, readings)


def test_open_configures_the_board_and_arms_the_watchdog_before_any_voltage(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1)
    rig = rig_on(bench)
    with rig:
        card = bench.open_cards[("q2_usb", "0")]
        assert card.ao_ranges == {0: (-10.0, 10.0)} and card.quadrature[0] == 4
        assert card.wd_analog == {0: 0.0} and card.wd_timeout == 0.05
    names = [e[1] for e in bench.events]
    assert names[:2] == ["open", "watchdog_start"] and names[-2:] == ["watchdog_stop", "close"]
    assert bench.motor_writes[0][2] == 0.0 and bench.motor_writes[-1][2] == 0.0
    assert bench.violations == []  # every buffer of the right C type and length


def test_the_board_clock_paces_the_loop_one_read_one_reload_one_write_per_sample(
        fake_quanser, monkeypatch):
    bench = fake_quanser.install(lab=LINK, seed=1)
    import quanser.hardware as hw

    reads = counting(monkeypatch, hw, "task_read")
    reloads = counting(monkeypatch, hw, "watchdog_reload")
    monkeypatch.setattr(time, "sleep", lambda s: pytest.fail("the rig slept to pace the loop"))
    u = np.r_[np.zeros(200), np.full(300, 1.0)]
    run = run_experiment(rig_on(bench), OpenLoop(u), duration_s=0.5, experiment="open_loop")
    assert run.time.size == 500 and np.array_equal(run.time, np.arange(500) * 1e-3)
    assert len(reads) == 500 and all(a[1] == 1 for a in reads)  # one sample per task_read
    assert len(reloads) == 1 + 500  # one after the setup, then one per sample
    start = next(d for _, n, d in bench.events if n == "task_start")
    assert start == {"clock": 0, "frequency": 1000.0, "buffer": 100, "steps_asked": 0}
    writes = [v for _, _, v in bench.motor_writes]
    assert len(writes) == 1 + 500 + 1 and writes[201:501] == [1.0] * 300  # open, run, close
    assert run["theta"][-1] > 0.05  # the servo turned counter-clockwise for +1 V
    deadline = run.meta["rig"]["deadline"]
    assert deadline["late_samples"] == 0 and deadline["max_lateness_s"] < 1e-4
    assert run.meta["rig"]["timing"].startswith("HIL reader task on HARDWARE_CLOCK_0 at 1000 Hz")


def test_amplifier_gain_precompensation_and_both_clips(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1, plant={"amplifier_gain": 3.0})
    amp = AmplifierWiring("VoltPAQ-X2 at 3", 3.0, 10.0, ())
    u = np.r_[np.full(5, 1.5), np.full(5, 24.0), np.full(5, -24.0)]
    run_experiment(rig_on(bench, amplifier=amp), OpenLoop(u), duration_s=0.015,
                   experiment="open_loop")
    dac = [v for _, _, v in bench.motor_writes[1:16]]
    assert dac == pytest.approx([0.5] * 5 + [10 / 3] * 5 + [-10 / 3] * 5)
    assert bench.plant.volts[:14] == pytest.approx([1.5] * 5 + [10.0] * 5 + [-10.0] * 4)
    bench = fake_quanser.install(lab=LINK, seed=1)
    tight = AmplifierWiring("VoltPAQ-X1", 1.0, 2.0, ())
    motor = dataclasses.replace(default_wiring(LINK).motor, sign=-1)
    run_experiment(rig_on(bench, amplifier=tight, motor=motor), OpenLoop(np.full(5, 3.0)),
                   duration_s=0.005, experiment="open_loop")
    assert [v for _, _, v in bench.motor_writes[1:6]] == [-2.0] * 5  # sign, then DAC clip


@pytest.mark.parametrize(("lab", "signal", "amount", "shown", "limit"), [
    (LINK, "alpha", math.radians(30), "|alpha|", "25.0 deg"),
    (LINK, "theta", math.radians(185), "|theta|", "180.0 deg"),
    ("rotary-flexible-joint", "alpha", math.radians(-33), "|alpha|", "30.0 deg"),
    ("rotary-flexible-joint", "theta", math.radians(-190), "|theta|", "180.0 deg"),
    ("linear-flexible-joint", "x_c", 0.16, "|x_c|", "150.0 mm"),
    ("linear-flexible-joint", "x_2", 0.055, "|dx|", "50.0 mm"),
])
def test_soft_limits_of_each_lab_stop_in_the_same_sample(fake_quanser, lab, signal, amount,
                                                         shown, limit):
    bench = fake_quanser.install(lab=lab, seed=2)

    def push():
        bench.plant.held[signal] = amount

    run = run_experiment(rig_on(bench, lab=lab), Hand(np.zeros(100), 40, push),
                         duration_s=0.1, experiment="open_loop")
    assert run.time.size == 42  # sample 41 read the pushed sensor: recorded, at 0 V
    assert run["voltage"][-1] == 0.0 and run["voltage"][-2] == 0.0
    reason = run.meta["stop_reason"]
    head = f"stopped at t = 0.041 s: {shown} = "
    tail = f" exceeded the {limit} limit of the wiring file; output set to 0 V"
    assert reason.startswith(head) and reason.endswith(tail)
    value = float(reason[len(head):-len(tail)].split()[0])
    scale = 1e3 if limit.endswith("mm") else 180 / math.pi
    assert value == pytest.approx(abs(amount) * scale, abs=0.5)  # (a gauge has an offset)
    assert bench.motor_writes[-1][2] == 0.0


def test_a_50_ms_stall_stops_the_run_under_the_default_policy(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1,
                                 faults=[{"kind": "stall", "at_sample": 300, "seconds": 0.05}])
    run = run_experiment(rig_on(bench), OpenLoop(np.full(1000, 0.5)), duration_s=1.0,
                         experiment="open_loop")
    reason = run.meta["stop_reason"]
    # the program is held up after reading sample 300: its output would go out 50 ms late
    assert reason.startswith("stopped at t = 0.300 s: sample 300 was handed over 50.0")
    assert reason.endswith("ms late (policy: stop after 10 late samples in a row or one sample "
                           "more than 20 ms late); the board's watchdog (50 ms) had expired and "
                           "set the motor to 0 V; output set to 0 V")
    assert run.time.size == 301 and run["voltage"][-1] == 0.0  # the late sample, at 0 V
    assert bench.plant.volts[300:349] == [0.5] * 49
    # the board's watchdog cut the voltage 50 ms after the last reload, during the stall
    expired = [t for t, name, _ in bench.events if name == "watchdog expired"]
    assert expired == [pytest.approx(0.3 + 0.05, abs=1e-3)]
    assert ("watchdog cleared" in [e[1] for e in bench.events]
            and bench.motor_writes[-1][2] == 0.0)  # writes refused until cleared, then 0 V


def test_shorter_stalls_and_a_slow_loop_are_judged_by_the_policy(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1,
                                 faults=[{"kind": "stall", "at_sample": 200, "seconds": 0.03}])
    run = run_experiment(rig_on(bench), OpenLoop(np.zeros(500)), duration_s=0.5)
    assert run.meta["stop_reason"].startswith("stopped at t = 0.200 s: sample 200 was handed "
                                              "over 30.0 ms late")
    bench = fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "stall", "at_sample": k, "seconds": 0.004} for k in range(100, 900, 100)])
    run = run_experiment(rig_on(bench), OpenLoop(np.zeros(1000)), duration_s=1.0)
    stats = run.meta["rig"]["deadline"]
    # each 4 ms stall makes the stalled sample and the three caught up after it late
    assert run.meta["stop_reason"] is None and stats["longest_run_of_late_samples"] == 4
    assert stats["late_samples"] == 8 * 4 and stats["max_lateness_s"] == pytest.approx(4e-3,
                                                                                       abs=2e-4)

    class Slow(OpenLoop):
        def step(self, k, readings):
            bench.spend(1.2e-3)  # every sample takes 1.2 ms of a 1 ms period
            return super().step(k, readings)

    bench = fake_quanser.install(lab=LINK, seed=1)
    run = run_experiment(rig_on(bench), Slow(np.zeros(500)), duration_s=0.5)
    # 0.2 ms later every sample: late (over 1 ms) from the 5th, stopped at the 10th in a row
    assert re.search(r"^stopped at t = 0\.01[34] s: 10 samples in a row were late, the last by "
                     r"3\.\d\d ms \(policy", run.meta["stop_reason"])


def test_a_watchdog_expiry_stops_the_run_and_the_board_had_set_zero(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1,
                                 faults=[{"kind": "stall", "at_sample": 100, "seconds": 0.08}])
    relaxed = DeadlinePolicy(max_consecutive_misses=1000, max_late_s=0.5)
    run = run_experiment(rig_on(bench, deadline=relaxed), OpenLoop(np.full(400, 1.0)),
                         duration_s=0.4)
    assert run.meta["stop_reason"] == ("stopped at t = 0.100 s: the board's watchdog expired (not "
                                       "reloaded within 50 ms) and had set the motor to 0 V; "
                                       "output set to 0 V")
    assert bench.plant.volts[100:149] == [1.0] * 49 and set(bench.plant.volts[150:]) == {0.0}


def test_a_buffer_overflow_is_a_stop(fake_quanser):
    """The board's own verdict, when the host's clock did not see the stall."""
    fake_quanser.install(lab=LINK, seed=1,
                         faults=[{"kind": "stall", "at_sample": 50, "seconds": 0.15}])
    w = dataclasses.replace(default_wiring(LINK), watchdog_timeout_s=0.5)
    run = run_experiment(HILRig(w, host_clock=lambda: 0.0), OpenLoop(np.zeros(400)),
                         duration_s=0.4)
    assert run.meta["stop_reason"] == ("stopped at t = 0.051 s: the board's sample buffer "
                                       "overflowed: the loop fell too far behind its clock; "
                                       "output set to 0 V")


def test_a_hil_error_mid_stage_is_one_line_with_quanser_s_message_and_keeps_the_data(
        fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "error", "call": "task_read", "at_sample": 300, "code": -41}])
    with pytest.raises(ExperimentFailed) as err:
        run_experiment(rig_on(bench), OpenLoop(np.full(1000, 0.5)), duration_s=1.0)
    assert str(err.value) == ("cannot read the next sample (q2_usb:0): Unable to receive data "
                              "over a connection. (HIL error -41)")
    assert err.value.run.time.size == 300 and bench.motor_writes[-1][2] == 0.0
    assert "shutdown_problems" not in err.value.run.meta


def test_a_board_gone_for_good_reports_that_0_v_could_not_be_written(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "error", "call": "task_read", "at_sample": 300, "code": -41, "sticky": True}])
    with pytest.raises(ExperimentFailed) as err:
        run_experiment(rig_on(bench), OpenLoop(np.full(1000, 0.5)), duration_s=1.0)
    problems = err.value.run.meta["rig"]["shutdown_problems"]
    assert str(err.value).startswith("cannot read the next sample (q2_usb:0): Unable to receive "
                                     "data over a connection. (HIL error -41); then could not "
                                     "write 0 V")
    assert problems[0].startswith("could not write 0 V to the motor in 3 attempts (cannot write "
                                  "the motor voltage (q2_usb:0): Unable to receive data")
    assert problems[0].endswith("the watchdog sets 0 V 50 ms after its last reload: switch the "
                                "amplifier off and check the cable")


def test_the_final_write_is_retried(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1, faults=[{"kind": "fail_writes", "count": 2}])
    run = run_experiment(rig_on(bench), OpenLoop(np.full(100, 2.0)), duration_s=0.1)
    assert run.time.size == 100 and bench.motor_writes[-1][2] == 0.0
    bench = fake_quanser.install(lab=LINK, seed=1, faults=[{"kind": "fail_writes", "count": -1}])
    with pytest.raises(ExperimentFailed, match="^could not write 0 V to the motor in 3 attempts"):
        run_experiment(rig_on(bench), OpenLoop(np.full(100, 2.0)), duration_s=0.1)
    # the watchdog was left running: it takes the output to 0 V by itself
    assert "watchdog_stop" not in [e[1] for e in bench.events]


def test_open_errors_and_a_missing_sdk_are_one_line(fake_quanser, monkeypatch):
    fake_quanser.install(lab=LINK, boards=(("q8_usb", "0"),))
    with pytest.raises(RigError, match=r"^cannot open the Quanser Q2-USB board '0' \(q2_usb:0\): "
                                       r"An operating system .* \(HIL error -108\)$"):
        with HILRig(default_wiring(LINK)):
            pass
    monkeypatch.setitem(sys.modules, "quanser", None)
    monkeypatch.setitem(sys.modules, "quanser.hardware", None)
    with pytest.raises(MissingDependencyError, match="not on PyPI; see docs/hardware.md"):
        with HILRig(default_wiring(LINK)):
            pass


def test_q8_usb_takes_only_tristate_expiration_states(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1, boards=(("q8_usb", "0"),),
                                 plant={"enable_lines": (0,)})
    w = default_wiring(LINK, board="q8_usb", amplifier="VoltPAQ-X2")
    run = run_experiment(HILRig(w, host_clock=bench.host_clock), OpenLoop(np.full(300, 3.0)),
                         duration_s=0.3, experiment="open_loop")
    assert run["theta"][-1] > 0.05  # the amplifier was enabled
    lines = [d for _, n, d in bench.events if n == "write_digital"]
    assert lines[0] == {0: 0} and lines[1] == {0: 1} and lines[-1] == {0: 0}
    bench = fake_quanser.install(lab=LINK, boards=(("q8_usb", "0"),))
    low = dataclasses.replace(w, amplifier=dataclasses.replace(w.amplifier,
                                                               enable_expiration="low"))
    with pytest.raises(RigError, match=r"set amplifier.enable_expiration in the wiring file\) "
                                       r"\(q8_usb:0\): The digital expiration state must be "
                                       r"tristate for this card. \(HIL error -602\)"):
        with HILRig(low):
            pass


def test_a_free_oscillation_keeps_the_motor_at_zero(fake_quanser):
    bench = fake_quanser.install(lab=LINK, seed=1)
    with pytest.raises(ExperimentFailed, match="a free oscillation is done by hand: the motor "
                                               r"stays at 0 V \(asked for 1 V\)"):
        run_experiment(rig_on(bench), OpenLoop(np.ones(10)), duration_s=0.01,
                       experiment="free_oscillation", prepare_options={"location": "tip"})
    with pytest.raises(ValueError, match="unknown option.s. initial_x2_m for 'free_oscillation'"):
        run_experiment(rig_on(bench), OpenLoop(np.zeros(10)), duration_s=0.01,
                       experiment="free_oscillation", prepare_options={"initial_x2_m": -0.02})


@pytest.mark.parametrize(("pause_s", "reason"), [
    # 28 ms less the 5 ms period: 23 ms late at least (more if the computer is busy)
    (0.028, r"^stopped at t = 0\.155 s: sample 31 was handed over [234]\d\.\d ms late \(pol"),
    (0.08, r"^stopped at t = 0\.150 s: the board's watchdog expired \(not reloaded within 50 "
           r"ms: the program was held up 8\d\.\d ms after reading sample 30\) and had set"),
])
def test_real_time_clock_a_stalled_controller_is_stopped(fake_quanser, pause_s, reason):
    """Wall-clock time and the host's perf_counter (200 Hz: the simulated plant keeps up)."""
    bench = fake_quanser.install(lab="rotary-flexible-joint", seed=3, clock="realtime",
                                 sample_time_s=5e-3)

    class Stalling(OpenLoop):
        def step(self, k, readings):
            if k == 30:
                time.sleep(pause_s)  # the program, not the rig, is held up
            return super().step(k, readings)

    w = dataclasses.replace(default_wiring("rotary-flexible-joint"), sample_time_s=5e-3)
    run = run_experiment(HILRig(w), Stalling(np.zeros(80)), duration_s=0.4)  # perf_counter
    assert re.search(reason, run.meta["stop_reason"]), run.meta["stop_reason"]
    assert np.array_equal(run.time, np.arange(run.time.size) * 5e-3)
    assert bench.motor_writes[-1][2] == 0.0


def test_the_rig_never_sleeps_to_pace_the_loop():
    """The board's task paces the loop: no sleep anywhere in the driver's source."""
    from pathlib import Path

    import flexlab.rigs.hil as package

    sources = {p.name: p.read_text() for p in Path(package.__file__).parent.glob("*.py")}
    assert len(sources) >= 6
    assert [name for name, text in sources.items() if re.search(r"\bsleep\s*\(", text)] == []


def test_the_person_may_take_their_time_the_watchdog_holds_zero_meanwhile(fake_quanser):
    import io

    from flexlab.bench.prompt import Prompter

    bench = fake_quanser.install(lab=LINK, seed=1, boards=(("q8_usb", "0"),),
                                 plant={"enable_lines": (0,), "amplifier_gain": 3.0})

    def slow_person(step):
        bench.spend(2.0)  # reads the instruction, gets ready: 2 s with the board open

    prompter = Prompter(yes=True, stdout=io.StringIO(), responders=[slow_person])
    w = default_wiring(LINK, board="q8_usb", amplifier="VoltPAQ-X2")
    rig = HILRig(w, host_clock=bench.host_clock, prompter=prompter)
    run = run_experiment(rig, OpenLoop(np.full(300, 2.0)), duration_s=0.3,
                         experiment="open_loop")
    assert run.meta["stop_reason"] is None and run["theta"][-1] > 0.05  # enabled again
    assert "the watchdog expired before the run" in run.meta["rig"]["notes"][0]
    names = [n for _, n, _ in bench.events]
    assert names.index("watchdog expired") < names.index("watchdog cleared")
    assert names.count("watchdog_start") == 2  # armed on open, re-armed after the wait
    assert set(bench.plant.volts[1:300]) == {2.0}  # the run itself was not cut
