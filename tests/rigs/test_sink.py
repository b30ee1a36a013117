"""Streaming a stage's samples to disk while it runs."""

import math
import os
import stat
import time

import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.rigs.sink import StreamSink, read_stream


def test_blocks_reach_the_disk_during_the_run(tmp_path):
    sink = StreamSink(tmp_path / "s.stream.csv", block_samples=100, sync_interval_s=0.05)
    sink.begin({"stage": "demo", "sample_time_s": 1e-3})
    for k in range(250):
        sink.append(k * 1e-3, {"theta": 0.01 * k, "voltage": 1.0})
    def on_disk():
        try:
            return read_stream(tmp_path / "s.stream.csv").time.size
        except DataError:  # the header only, so far
            return 0

    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and on_disk() < 200:
        time.sleep(0.01)
    mid = read_stream(tmp_path / "s.stream.csv")
    assert mid.time.size >= 200 and mid.meta["status"] == "recording"  # before end()
    sink.end({"status": "complete", "stop_reason": None})
    run = read_stream(tmp_path / "s.stream.csv")
    assert run.time.size == 250 and run["theta"][-1] == pytest.approx(2.49)
    assert run.meta == {"stage": "demo", "sample_time_s": 1e-3, "status": "complete",
                        "samples": 250, "csv": "s.stream.csv", "stop_reason": None}
    header = (tmp_path / "s.stream.csv").read_text().splitlines()[0]
    assert header == "time_s,theta_rad,voltage_V"
    umask = os.umask(0)
    os.umask(umask)
    mode = stat.S_IMODE((tmp_path / "s.stream.csv").stat().st_mode)
    assert mode == 0o666 & ~umask  # the user's normal mode, not a temporary file's 0600


def test_a_late_signal_and_a_cut_last_line(tmp_path):
    path = tmp_path / "s.stream.csv"
    sink = StreamSink(path, block_samples=3)
    sink.begin({})
    for k in range(4):
        sink.append(k * 1e-3, {"x_c": 0.001 * k})
    for k in range(4, 6):
        sink.append(k * 1e-3, {"x_c": 0.001 * k, "x_d": 0.02})
    sink.end({"status": "complete"})
    with open(path, "a") as f:
        f.write("0.006,0.00")  # the process died in the middle of a line
    run = read_stream(path)
    assert run.time.size == 6 and math.isnan(run["x_d"][0]) and run["x_d"][5] == 0.02
    sink.discard()
    assert not path.exists() and not path.with_suffix(".json").exists()
    path.write_text("time_s,theta_rad\n")
    with pytest.raises(DataError, match="no complete sample in the stream"):
        read_stream(path)


def test_bad_settings():
    with pytest.raises(ValueError, match="block_samples must be a positive integer"):
        StreamSink("x.csv", block_samples=0)
    with pytest.raises(ValueError, match="sync_interval_s must be positive"):
        StreamSink("x.csv", sync_interval_s=float("nan"))
    assert np.isfinite(StreamSink("x.csv").sync_interval_s)
