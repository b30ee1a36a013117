"""A lab cut short on the fake Quanser board: what is on disk, what results.json says, the exit.

Signals go to a real ``flexlab`` process (the fake board sends them itself, mid-stage,
from ``FAKE_QUANSER_BENCH``); the stall, the HIL error and the refusals run in-process.
In every case: 0 V on the motor, the stages that ended on disk, the samples of the stage
that was cut, a results.json that names it and claims no pass, and one line saying so.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flexlab.cli import main
from flexlab.datafiles import read_run
from flexlab.report.outputs import OutputFolder
from flexlab.rigs.hil import rig_init
from flexlab.rigs.sink import read_stream

FAKES = Path(__file__).parents[1] / "fakes"
FLEXLAB = [sys.executable, "-m", "flexlab"]
LINK, JOINT = "rotary-flexible-link", "rotary-flexible-joint"
QUANSER = ["--rig", "quanser", "--yes", "--responder", "fakebench:respond"]


def _env(bench: dict) -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(FAKES),
                                                         os.environ.get("PYTHONPATH", "")]),
            "FAKE_QUANSER_BENCH": json.dumps(bench)}


def _kept_line(out, *, stages, cut, samples):
    return (f"kept {len(stages)} stage{'' if len(stages) == 1 else 's'} ({', '.join(stages)}) "
            f"and the {samples} samples of the stage {cut!r} cut at {samples / 1000:.3f} s "
            f"(data/{cut}.partial.csv) in {out}, with a results.json that says so")


@pytest.mark.parametrize(("signum", "code", "reason", "said"), [
    (signal.SIGTERM, 143, "stopped by SIGTERM; output set to 0 V", "interrupted by SIGTERM"),
    (signal.SIGHUP, 129, "stopped by SIGHUP; output set to 0 V", "interrupted by SIGHUP"),
    (signal.SIGINT, 130, "interrupted by the user; output set to 0 V", "interrupted (Ctrl-C)"),
])
def test_a_signal_mid_stage(tmp_path, signum, code, reason, said):
    log, out = tmp_path / "motor.log", tmp_path / "out"
    # the link lab's second experiment (the validation step) is cut at its 601st sample
    bench = {"lab": LINK, "seed": 1, "log_path": str(log),
             "faults": [{"kind": "signal", "task": 1, "at_sample": 600, "signum": int(signum)}]}
    proc = subprocess.run([*FLEXLAB, "run", LINK, *QUANSER, "--out", str(out)], env=_env(bench),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
    assert proc.stdout == ""
    assert float(log.read_text().splitlines()[-1].split(",")[2]) == 0.0  # last write: 0 V
    assert proc.stderr.splitlines()[-1] == (
        f"flexlab: {said} during the stage 'validation_step'; motor at 0 V; "
        + _kept_line(out, stages=["free_oscillation"], cut="validation_step", samples=601))
    results = json.loads((out / "results.json").read_text())
    assert results["status"] == "interrupted" and results["error"] == said
    assert "summary" not in results and "identification" not in results  # nothing judged
    assert results["stages_written"] == ["free_oscillation"]
    assert results["stage_cut"] == {"stage": "validation_step", "reason": reason,
                                    "samples": 601, "recorded_s": 0.601, "files": [
                                        "data/validation_step.partial.csv",
                                        "data/validation_step.partial.mat"]}
    assert read_run(out / "data" / "free_oscillation.csv").time.size == 5000
    assert (out / "data" / "free_oscillation.mat").exists()
    assert read_run(out / "data" / "validation_step.partial.csv").time.size == 601
    assert not list((out / "data").glob("*.stream.*"))  # the partial files hold the samples
    marker = json.loads((out / ".flexlab-output").read_text())
    assert marker["state"] == "interrupted"
    assert marker["stage_cut"]["stage"] == "validation_step"


def test_a_kill_minus_9_keeps_the_samples_streamed_so_far(tmp_path):
    """No handler runs on SIGKILL: the stage's stream in data/ is what is left, listed with
    the interrupted result (the board's watchdog sets 0 V on a real one)."""
    wiring = tmp_path / "bench.toml"  # a relaxed policy: the board keeps wall-clock time here
    text = rig_init(JOINT, wiring).read_text()
    wiring.write_text(text.replace("max_late_ms = 20.0", "max_late_ms = 500.0").replace(
        "max_consecutive_misses = 10 ", "max_consecutive_misses = 10000 ").replace(
        "timeout_ms = 50.0", "timeout_ms = 500.0"))
    out = tmp_path / "out"
    proc = subprocess.Popen([*FLEXLAB, "run", JOINT, *QUANSER, "--wiring", str(wiring),
                             "--out", str(out)], env=_env({"lab": JOINT, "seed": 1,
                                                          "clock": "realtime"}),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    stream = out / "data" / "sine_sweep.stream.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and not (
            stream.exists() and stream.stat().st_size > 60_000):
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    kept = read_stream(stream)
    assert kept.time.size > 500 and kept.meta["status"] == "recording"
    assert kept.meta["stage"] == "sine_sweep" and kept.meta["experiment"] == "sine_sweep"
    assert not (out / "data" / "sine_sweep.csv").exists()  # the stage never ended
    marker = json.loads((out / ".flexlab-output").read_text())
    assert marker["state"] == "running" and "data/sine_sweep.stream.csv" in marker["files"]
    assert OutputFolder(out).check().state == "interrupted result"  # the next run keeps it


def test_a_50_ms_stall_stops_the_lab_under_the_default_policy(fake_quanser, tmp_path, capsys):
    fake_quanser.install(lab=LINK, seed=1, faults=[
        {"kind": "stall", "task": 1, "at_sample": 300, "seconds": 0.05}])
    out = tmp_path / "out"
    assert main(["run", LINK, *QUANSER, "--out", str(out), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    errors = [line for line in captured.err.splitlines() if line.startswith("flexlab:")]
    assert errors == [
        "flexlab: error: the stage 'validation_step' stopped at t = 0.300 s: sample 300 was "
        "handed over 50.0 ms late (policy: stop after 10 late samples in a row or one sample "
        "more than 20 ms late); the board's watchdog (50 ms) had expired and set the motor to "
        "0 V; output set to 0 V; "
        + _kept_line(out, stages=["free_oscillation"], cut="validation_step", samples=301)]
    results = json.loads((out / "results.json").read_text())
    assert results["status"] == "failed" and "summary" not in results
    assert results["stage_cut"]["stage"] == "validation_step"
    assert results["stage_cut"]["samples"] == 301
    assert fake_quanser.current().motor_writes[-1][2] == 0.0


def test_a_hil_error_mid_stage_is_one_line_with_quanser_s_message(fake_quanser, tmp_path,
                                                                  capsys):
    fake_quanser.install(lab=JOINT, seed=1, faults=[
        {"kind": "error", "call": "task_read", "task": 2, "at_sample": 500, "code": -41}])
    out = tmp_path / "out"
    assert main(["run", JOINT, *QUANSER, "--out", str(out), "--json"]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines()
              if line.startswith("flexlab:")]
    assert errors == [
        "flexlab: error: cannot read the next sample (q2_usb:0): Unable to receive data over a "
        "connection. (HIL error -41) (during the stage 'validation_pulse'); "
        + _kept_line(out, stages=["sine_sweep", "validation_step"], cut="validation_pulse",
                     samples=500)]
    results = json.loads((out / "results.json").read_text())
    assert results["stages_written"] == ["sine_sweep", "validation_step"]
    assert fake_quanser.current().motor_writes[-1][2] == 0.0


@pytest.mark.parametrize(("extra", "fragment"), [
    (["--wiring", "{other}"], "is the wiring of the rotary-flexible-joint lab, not of "
                              "rotary-flexible-link"),
    (["--wiring", "{missing}"], "not found; write one with 'flexlab rig init --lab "
                                "rotary-flexible-link"),
    (["--responder", "no_such_module_here:f"], "--responder no_such_module_here:f: cannot "
                                               "import no_such_module_here"),
    (["--responder", "fakebench:nothing"], "fakebench has no callable 'nothing'"),
])
def test_bad_bench_input_is_refused_before_anything_moves(fake_quanser, tmp_path, capsys,
                                                          extra, fragment):
    other = rig_init(JOINT, tmp_path / "joint.toml")
    argv = [a.format(other=other, missing=tmp_path / "none.toml") for a in extra]
    out = tmp_path / "out"
    assert main(["run", LINK, *QUANSER, *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert not out.exists() and fake_quanser.current().open_cards == {}
    assert fake_quanser.current().tasks_started == 0


def test_no_terminal_and_no_yes_is_refused_up_front(fake_quanser, tmp_path, capsys,
                                                   monkeypatch):
    import io

    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    out = tmp_path / "out"
    assert main(["run", JOINT, "--rig", "quanser", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == ("flexlab: error: flexlab needs a person at the rig (the motor moves, and "
                   "some steps are done by hand) but standard input is not a terminal; run it "
                   "from a terminal, or pass --yes for an unattended run (the virtual rig or a "
                   "scripted bench)\n")
    assert not out.exists() and fake_quanser.current().tasks_started == 0


def test_sigterm_between_two_stages_of_the_twin_keeps_what_ended(tmp_path):
    """Between experiments (here: the LQR being tuned) a stop signal ends the run at once."""
    out = tmp_path / "out"
    proc = subprocess.Popen([*FLEXLAB, "run", LINK, "--out", str(out)], env=os.environ.copy(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and not (
            out / "data" / "validation_pulse.mat").exists():
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert err.splitlines()[-1].startswith("flexlab: interrupted by SIGTERM")
    results = json.loads((out / "results.json").read_text())
    assert results["status"] == "interrupted" and "summary" not in results
    assert results["stages_written"][:3] == ["free_oscillation", "validation_step",
                                             "validation_pulse"]
    for name in results["stages_written"]:
        assert read_run(out / "data" / f"{name}.csv").time.size > 1000
