"""LabBench: the person asked, each stage handed over as it ends, a cut stage recorded."""

import io
import signal

import numpy as np
import pytest

from flexlab.bench import steps
from flexlab.bench.prompt import Prompter
from flexlab.bench.session import LabBench
from flexlab.control import OpenLoop
from flexlab.labs import load_lab
from flexlab.rigs.hil import HILRig, default_wiring
from flexlab.rigs.loop import ExperimentFailed, ExperimentInterrupted, SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.rigs.sink import read_stream

LINK = "rotary-flexible-link"


class Recorder:
    """on_stage / on_partial / stream callbacks that remember what they were given."""

    def __init__(self, folder=None):
        self.events = []
        self.folder = folder

    def stage(self, name, run):
        self.events.append(("stage", name, run.time.size))

    def partial(self, name, run):
        self.events.append(("partial", name, run.time.size))

    def stream(self, name):
        self.events.append(("stream", name))
        return self.folder / f"{name}.stream.csv"


def model_rig():
    lab = load_lab("rotary-flexible-joint")
    return LinearModelRig(lab.linear_model(lab.nominal_parameters()), lab=lab.id)


def test_without_a_prompter_nothing_is_asked_and_each_stage_is_handed_over_as_it_ends(tmp_path):
    rec = Recorder(tmp_path)
    bench = LabBench(on_stage=rec.stage, on_partial=rec.partial, stream=rec.stream)
    rig = model_rig()
    bench.run(rig, OpenLoop(np.zeros(50)), stage="a", duration_s=0.05,
              step=steps.motor_stage(rig.lab, "A"), experiment="open_loop")
    run = bench.run(rig, OpenLoop(np.zeros(80)), stage="b", duration_s=0.08, keep=False)
    assert rec.events == [("stage", "a", 50)]  # b is the procedure's to finish
    assert "asked" not in run.meta and run.meta["stage"] == "b"
    bench.keep("b", run.with_signals(extra=np.ones(80)))
    assert rec.events == [("stage", "a", 50), ("stage", "b", 80)]
    assert bench.completed == ["a", "b"] and bench.cut is None
    # a model rig keeps no real time: nothing streamed (the twins run compiled)
    assert not any(e[0] == "stream" for e in rec.events)


def test_on_a_hil_rig_the_step_is_asked_once_the_samples_stream_and_the_stream_goes(
        fake_quanser, tmp_path):
    bench_hw = fake_quanser.install(lab=LINK, seed=1)
    out = io.StringIO()
    prompter = Prompter(yes=True, stdout=out, responders=[bench_hw.person])
    rig = HILRig(default_wiring(LINK), prompter=prompter)  # the fake's simulated host clock
    rec = Recorder(tmp_path)
    bench = LabBench(prompter=prompter, on_stage=rec.stage, stream=rec.stream)
    run = bench.run(rig, OpenLoop(np.zeros(2000)), stage="free_oscillation_middle",
                    duration_s=2.0, step=steps.link_free_oscillation("middle"),
                    experiment="free_oscillation", prepare_options={"location": "middle"})
    assert bench_hw.person.asked == ["link.free_oscillation"]  # the rig did not ask again
    assert out.getvalue().count("[flexlab] ") == 1
    assert run.meta["asked"]["key"] == "link.free_oscillation"
    assert rec.events == [("stream", "free_oscillation_middle"),
                          ("stage", "free_oscillation_middle", 2000)]
    assert not (tmp_path / "free_oscillation_middle.stream.csv").exists()  # kept, then dropped
    assert np.ptp(run["alpha"]) > np.radians(2)  # the person bent the link and let go


def test_a_stall_ends_the_lab_with_the_stage_named_and_its_samples_handed_over(fake_quanser,
                                                                             tmp_path):
    fake_quanser.install(lab=LINK, seed=1,
                         faults=[{"kind": "stall", "at_sample": 300, "seconds": 0.05}])
    rec = Recorder(tmp_path)
    bench = LabBench(on_stage=rec.stage, on_partial=rec.partial, stream=rec.stream)
    with pytest.raises(ExperimentFailed) as err:
        bench.run(HILRig(default_wiring(LINK)), OpenLoop(np.full(1000, 0.5)),
                  stage="validation_step", duration_s=1.0, experiment="open_loop")
    assert str(err.value).startswith("the stage 'validation_step' stopped at t = 0.300 s: "
                                     "sample 300 was handed over 50.0 ms late (policy: stop "
                                     "after 10 late samples in a row or one sample more than "
                                     "20 ms late)")
    assert err.value.run.meta["rig_fault"] is True
    assert rec.events == [("stream", "validation_step"), ("partial", "validation_step", 301)]
    assert bench.completed == [] and bench.cut["stage"] == "validation_step"
    assert bench.cut["samples"] == 301 and bench.cut["recorded_s"] == pytest.approx(0.301)
    # the stream file was left: it holds what was measured up to the stop
    assert read_stream(tmp_path / "validation_step.stream.csv").time.size == 301


def test_a_soft_limit_is_an_outcome_not_a_fault_the_stage_is_kept(fake_quanser, tmp_path):
    fake_quanser.install(lab=LINK, seed=1)
    rec = Recorder(tmp_path)
    bench = LabBench(on_stage=rec.stage, on_partial=rec.partial)
    run = bench.run(HILRig(default_wiring(LINK)), OpenLoop(np.full(3000, 4.0)), stage="push",
                    duration_s=3.0, experiment="open_loop",
                    limits=SafetyLimits({"theta": np.radians(30)}))
    assert run.meta["stop_reason"].startswith("stopped at t = ")
    assert "|theta| = 30." in run.meta["stop_reason"] and "rig_fault" not in run.meta
    assert rec.events == [("stage", "push", run.time.size)] and bench.cut is None


def test_a_signal_mid_stage_hands_over_the_partial_run_and_goes_on(fake_quanser, tmp_path):
    bench_hw = fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "signal", "at_sample": 400, "signum": int(signal.SIGHUP)}])
    rec = Recorder(tmp_path)
    bench = LabBench(on_stage=rec.stage, on_partial=rec.partial, stream=rec.stream)
    with pytest.raises(ExperimentInterrupted) as err:
        bench.run(HILRig(default_wiring(LINK)), OpenLoop(np.full(1000, 0.5)), stage="chirp",
                  duration_s=1.0, experiment="open_loop")
    assert err.value.exit_code == 129 and bench_hw.motor_writes[-1][2] == 0.0
    assert rec.events[-1] == ("partial", "chirp", 401)
    assert bench.cut == {"stage": "chirp", "reason": "stopped by SIGHUP; output set to 0 V",
                         "samples": 401, "recorded_s": pytest.approx(0.401)}


def test_a_failing_partial_write_does_not_hide_the_stop(fake_quanser):
    fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "signal", "at_sample": 100, "signum": int(signal.SIGTERM)}])

    def full_disk(name, run):
        raise OSError("No space left on device")

    bench = LabBench(on_partial=full_disk)
    with pytest.raises(ExperimentInterrupted):
        bench.run(HILRig(default_wiring(LINK)), OpenLoop(np.zeros(500)), stage="s",
                  duration_s=0.5)
    assert bench.cut["partial_error"] == "No space left on device"


def test_writing_to_a_plain_folder_is_run_stage_s_behaviour(tmp_path):
    bench = LabBench.writing_to(tmp_path / "records")
    run = bench.run(model_rig(), OpenLoop(np.zeros(30)), stage="rest", duration_s=0.03,
                    experiment="open_loop")
    assert sorted(p.name for p in (tmp_path / "records").iterdir()) == ["rest.csv", "rest.mat"]
    assert run.meta["files"]["csv"].endswith("rest.csv")
