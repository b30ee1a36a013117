"""SIGTERM, SIGHUP and Ctrl-C mid-stage in a real process on the fake board."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flexlab.rigs.sink import read_stream

FAKES = Path(__file__).parents[2] / "fakes"


def run_program(tmp_path, faults, lab="rotary-flexible-link", clock="virtual"):
    log = tmp_path / "motor.log"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FAKES), os.environ.get(
        "PYTHONPATH", "")]), "FAKE_QUANSER_BENCH": json.dumps(
        {"lab": lab, "seed": 1, "faults": faults, "log_path": str(log), "clock": clock})}
    proc = subprocess.run([sys.executable, str(FAKES / "run_stages.py"), str(tmp_path), lab],
                          env=env, capture_output=True, text=True, timeout=120)
    return proc, log


def last_motor_write(log):
    return float(log.read_text().splitlines()[-1].split(",")[2])


@pytest.mark.parametrize(("signum", "code", "reason"), [
    (signal.SIGTERM, 143, "stopped by SIGTERM; output set to 0 V"),
    (signal.SIGHUP, 129, "stopped by SIGHUP; output set to 0 V"),
    (signal.SIGINT, 130, "interrupted by the user; output set to 0 V"),
])
def test_a_signal_mid_stage_leaves_zero_volts_and_the_stages_on_disk(tmp_path, signum, code,
                                                                     reason):
    faults = [{"kind": "signal", "task": 1, "at_sample": 600, "signum": int(signum)}]  # "second"
    proc, log = run_program(tmp_path, faults)
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
    assert last_motor_write(log) == 0.0
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["completed"] == ["first"]
    assert results["cut"] == {"stage": "second", "reason": reason, "samples": 601}
    assert (tmp_path / "first.csv").exists() and (tmp_path / "first.mat").exists()
    assert read_stream(tmp_path / "second.stream.csv").time.size == 601
    assert (tmp_path / "second.partial.csv").exists()


def test_a_kill_minus_9_keeps_what_was_streamed(tmp_path):
    """No handler runs on SIGKILL: the samples up to the last flush are on disk."""
    log = tmp_path / "motor.log"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(FAKES), os.environ.get(
        "PYTHONPATH", "")]), "FAKE_QUANSER_BENCH": json.dumps(
        {"lab": "rotary-flexible-joint", "seed": 1, "log_path": str(log)})}
    proc = subprocess.Popen([sys.executable, str(FAKES / "run_stages.py"), str(tmp_path),
                             "rotary-flexible-joint", "60", "0"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stream = tmp_path / "first.stream.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (stream.exists() and stream.stat().st_size > 20_000):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    kept = read_stream(stream)
    assert kept.time.size > 500 and kept.meta["status"] == "recording"
    assert not (tmp_path / "first.csv").exists()  # the stage never finished
    assert kept.time[1] - kept.time[0] == pytest.approx(1e-3)
