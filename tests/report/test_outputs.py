"""OutputFolder: what it refuses, what it keeps, how it fails, and the lock."""

from __future__ import annotations

import errno
import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from flexlab.datafiles import read_run
from flexlab.errors import OutputError
from flexlab.report.outputs import EARLIER, LOCK, MARKER, RESERVE, OutputFolder
from flexlab.runs import Run

IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def small_run(n=200, value=0.1):
    t = np.arange(n) * 1e-3
    return Run(t, {"theta": value * np.sin(20 * t), "voltage": np.cos(20 * t)})


def notes_list():
    notes = []
    return notes, notes.append


def write_one(path, *, lab="demo", stage="step", results=None, notify=None):
    folder = OutputFolder(path, lab=lab, notify=notify or (lambda m: None))
    folder.check()
    with folder:
        folder.stage_written(stage, small_run())
        folder.write_results(results or {"lab": lab, "value": 1.0})
    return folder


def marker(path):
    return json.loads((path / MARKER).read_text())


# --- fresh, empty, earlier ---------------------------------------------------------------
def test_a_new_folder_gets_the_data_results_and_a_marker_listing_them(tmp_path):
    out = tmp_path / "a" / "b"  # parents are created for --out
    write_one(out)
    m = marker(out)
    assert m["state"] == "complete" and m["lab"] == "demo" and m["kind"] == "lab-run"
    assert m["files"] == ["data/step.csv", "data/step.mat", "results.json"]
    assert m["stages"] == ["step"]
    assert not (out / LOCK).exists() and not (out / RESERVE).exists()
    np.testing.assert_allclose(read_run(out / "data" / "step.csv")["theta"],
                               small_run()["theta"], rtol=1e-9)


def test_results_json_keeps_infinities_as_text(tmp_path):
    write_one(tmp_path / "out", results={"lab": "demo", "gm": float("inf"), "x": float("-inf")})
    saved = json.loads((tmp_path / "out" / "results.json").read_text())
    assert saved == {"lab": "demo", "gm": "inf", "x": "-inf"}


def test_a_rerun_keeps_the_earlier_result_and_never_touches_the_users_files(tmp_path):
    out = tmp_path / "out"
    write_one(out, results={"lab": "demo", "run": 1})
    (out / "my notes.txt").write_text("precious")
    (out / "data" / "my_extra.csv").write_text("mine")
    first = marker(out)
    notes, note = notes_list()
    plan = OutputFolder(out).check()
    assert plan.state == "earlier result" and plan.earlier_lab == "demo"
    write_one(out, results={"lab": "demo", "run": 2}, notify=note)
    kept = out / EARLIER / first["started_utc"].replace(":", "-").replace("+00-00", "Z")
    assert plan.keep_earlier_in == kept
    assert json.loads((kept / "results.json").read_text()) == {"lab": "demo", "run": 1}
    assert sorted(p.name for p in (kept / "data").iterdir()) == ["step.csv", "step.mat"]
    assert json.loads((out / "results.json").read_text()) == {"lab": "demo", "run": 2}
    assert (out / "my notes.txt").read_text() == "precious"
    assert (out / "data" / "my_extra.csv").read_text() == "mine"  # stays beside the new data
    assert notes == [f"kept the earlier result (4 files) in {kept}"]
    assert marker(out)["earlier_runs"] == [kept.relative_to(out).as_posix()]
    # a third run keeps both earlier results
    write_one(out, results={"lab": "demo", "run": 3})
    assert len(list((out / EARLIER).iterdir())) == 2


@pytest.mark.parametrize("content, fragment", [
    ({"results.json": "{}"}, "holds an older flexlab result without the .flexlab-output marker"),
    ({"results.json": "{}", "thesis.tex": "x"}, "is not empty and holds no earlier flexlab "
     "results (no .flexlab-output marker; it has results.json, thesis.tex)"),
    ({MARKER: "{not json"}, "has a damaged or unknown flexlab marker"),
    ({MARKER: '{"flexlab_output": 1, "kind": "tuning"}'}, "damaged or unknown flexlab marker"),
])
def test_folders_flexlab_did_not_make_are_refused_untouched(tmp_path, content, fragment):
    out = tmp_path / "out"
    out.mkdir()
    for name, text in content.items():
        (out / name).write_text(text)
    before = {p.name: p.read_text() for p in out.iterdir()}
    with pytest.raises(OutputError, match="choose another --out") as exc:
        OutputFolder(out).open()
    assert fragment in str(exc.value) and "(nothing was written)" in str(exc.value)
    assert {p.name: p.read_text() for p in out.iterdir()} == before


def test_an_unknown_earlier_runs_entry_is_not_taken_for_ours(tmp_path):
    out = tmp_path / "out"
    write_one(out)
    (out / EARLIER).mkdir()
    with pytest.raises(OutputError, match="has a earlier-runs entry that flexlab did not make"):
        OutputFolder(out).check()


def test_current_folder_its_parents_and_home_are_refused(tmp_path, monkeypatch):
    inner = tmp_path / "work" / "here"
    inner.mkdir(parents=True)
    monkeypatch.chdir(inner)
    for given, what in ((".", "the current folder"), ("..", "a folder that contains the "
                                                      "current one"), (str(inner), "the current")):
        with pytest.raises(OutputError, match=f"--out {given} is {what}"):
            OutputFolder(given).check()
    monkeypatch.setenv("HOME", str(tmp_path / "work"))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError, match="is your home folder"):
        OutputFolder(tmp_path / "work").check()


def test_a_file_and_a_broken_link_are_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        OutputFolder(tmp_path / "f").check()
    with pytest.raises(OutputError, match="is a file, not a folder"):
        OutputFolder(tmp_path / "f" / "out").check()
    (tmp_path / "link").symlink_to(tmp_path / "missing")
    with pytest.raises(OutputError, match="is a broken symbolic link"):
        OutputFolder(tmp_path / "link").check()


def test_read_only_folders_are_refused_even_for_the_superuser(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(OutputError, match=r"cannot create the output folder .*ro/out: .*ro "
                           r"is read-only \(mode 0555\)"):
            OutputFolder(ro / "out").check()
        with pytest.raises(OutputError, match=r"output folder .*ro is read-only \(mode 0555\)"):
            OutputFolder(ro).check()
    finally:
        ro.chmod(0o755)
    assert list(ro.iterdir()) == []


@pytest.mark.skipif(not IS_ROOT, reason="giving a folder to another user needs root")
def test_a_folder_of_another_user_is_refused(tmp_path):
    other = tmp_path / "theirs"
    other.mkdir()
    os.chown(other, 65534, 65534)
    with pytest.raises(OutputError, match=r"belongs to another user \(uid 65534\)"):
        OutputFolder(other).check()


def test_too_little_free_space_is_refused(tmp_path):
    with pytest.raises(OutputError, match=r"only [0-9.]+ MB free on the disk of .*; a lab run "
                       r"writes up to about 1000000000 MB"):
        OutputFolder(tmp_path / "out", required_bytes=10**15).check()
    assert not (tmp_path / "out").exists()


def test_stale_temporary_folders_of_older_runs_are_reported_not_deleted(tmp_path):
    stale = tmp_path / ".out.abcd1234.part"
    (stale / "data").mkdir(parents=True)
    (stale / "data" / "x.csv").write_text("t\n" * 1000)
    notes, note = notes_list()
    plan = OutputFolder(tmp_path / "out").check()
    assert len(plan.notes) == 1 and str(stale) in plan.notes[0]
    assert "may hold that run's data" in plan.notes[0]
    write_one(tmp_path / "out", notify=note)
    assert notes == list(plan.notes) and (stale / "data" / "x.csv").exists()


# --- the modes of the files --------------------------------------------------------------
@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_files_get_the_mode_the_umask_allows(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        write_one(tmp_path / "out")
    finally:
        os.umask(old)
    out = tmp_path / "out"
    for p in (out / "results.json", out / "data" / "step.csv", out / "data" / "step.mat",
              out / MARKER):
        assert stat.S_IMODE(p.stat().st_mode) == mode, p
    assert stat.S_IMODE((out / "data").stat().st_mode) == 0o777 & ~umask


# --- failures ----------------------------------------------------------------------------
def test_a_report_failure_keeps_the_data_and_results_json_names_it(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")

    def build(figures):
        (figures / "fig1.png").write_bytes(b"png")
        raise ValueError("Unknown format code 'f' for object of type 'str'")

    with pytest.raises(OutputError, match=r"the report could not be built \(ValueError: "
                       r"Unknown format code"):
        with folder:
            folder.stage_written("step", small_run())
            folder.write_results({"lab": "demo"})
            folder.write_report(build)
    saved = json.loads((out / "results.json").read_text())
    assert saved["output_failures"] == [{"what": "report", "error": "ValueError: Unknown "
                                         "format code 'f' for object of type 'str'"}]
    m = marker(out)
    assert m["state"] == "failed" and "figures/fig1.png" in m["files"]
    assert (out / "data" / "step.csv").exists() and not (out / LOCK).exists()


def test_a_failure_during_the_run_leaves_the_stages_and_a_results_json_that_says_so(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    with pytest.raises(RuntimeError, match="rig lost"):
        with folder:
            folder.stage_written("free_oscillation", small_run())
            raise RuntimeError("rig lost")
    saved = json.loads((out / "results.json").read_text())
    assert saved["status"] == "failed" and saved["error"] == "RuntimeError: rig lost"
    assert saved["stages_written"] == ["free_oscillation"]
    assert marker(out)["state"] == "failed"


def test_an_interrupt_after_a_stage_keeps_it(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    with pytest.raises(KeyboardInterrupt):
        with folder:
            folder.stage_written("free_oscillation", small_run())
            raise KeyboardInterrupt
    assert json.loads((out / "results.json").read_text())["status"] == "interrupted"
    assert marker(out)["state"] == "interrupted"
    assert (out / "data" / "free_oscillation.mat").exists()


def test_an_interrupt_before_any_write_leaves_nothing(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(out):
            raise KeyboardInterrupt
    assert not out.exists()
    write_one(tmp_path / "old")
    before = sorted(p.relative_to(tmp_path).as_posix() for p in (tmp_path / "old").rglob("*"))
    with pytest.raises(KeyboardInterrupt):
        with OutputFolder(tmp_path / "old"):
            raise KeyboardInterrupt
    after = sorted(p.relative_to(tmp_path).as_posix() for p in (tmp_path / "old").rglob("*"))
    assert after == before  # the earlier result is moved only when something new is written


def test_a_failed_write_keeps_what_was_written_and_says_why(tmp_path, monkeypatch):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    real_fsync = os.fsync
    calls = {"n": 0}

    def fsync(fd):  # the disk fills up on the second file of the second stage
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_fsync(fd)

    with pytest.raises(OutputError) as exc:
        with folder:
            folder.stage_written("first", small_run())
            monkeypatch.setattr(os, "fsync", fsync)
            folder.stage_written("second", small_run())
    monkeypatch.undo()
    assert str(exc.value).startswith(f"could not write data/second.mat into {out}: no space "
                                     "left on the disk; the 3 files written before are kept")
    assert exc.value.errno == errno.ENOSPC
    assert sorted(p.name for p in (out / "data").iterdir()) == ["first.csv", "first.mat",
                                                                 "runs.json", "second.csv"]
    assert list(json.loads((out / "data" / "runs.json").read_text())) == ["first"]
    m = marker(out)
    assert m["state"] == "failed" and m["failures"][0]["what"] == "data/second.mat"
    saved = json.loads((out / "results.json").read_text())
    assert saved["output_failures"][0]["what"] == "data/second.mat"


def test_stage_names_are_plain_and_written_once(tmp_path):
    with OutputFolder(tmp_path / "out") as folder:
        with pytest.raises(ValueError, match="not a plain file name"):
            folder.stage_written("../escape", small_run())
        folder.stage_written("a", small_run())
        with pytest.raises(ValueError, match="written already"):
            folder.stage_written("a", small_run())


def test_writing_needs_an_open_folder(tmp_path):
    with pytest.raises(RuntimeError, match="open the OutputFolder"):
        OutputFolder(tmp_path / "out").stage_written("a", small_run())


# --- the lock ----------------------------------------------------------------------------
def test_a_second_run_into_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, lab="demo"):
        with pytest.raises(OutputError, match=rf"another flexlab run \(pid {os.getpid()} on "
                           rf".*\) is writing into {out}; wait for it to finish or choose "
                           "another --out"):
            OutputFolder(out).check()
        with pytest.raises(OutputError, match="another flexlab run"):
            OutputFolder(out).open()
    OutputFolder(out).check()  # free again


_KILLED_WRITER = textwrap.dedent("""
    import sys, time
    import numpy as np
    from flexlab.report.outputs import OutputFolder
    from flexlab.runs import Run
    t = np.arange(200000) * 1e-3
    run = Run(t, {"theta": np.sin(t), "alpha": np.cos(t), "voltage": np.sin(2 * t)})
    folder = OutputFolder(sys.argv[1], lab="demo")
    folder.open()
    for i in range(1000):  # until killed
        folder.stage_written(f"stage{i}", run)
""")


def test_a_run_killed_while_writing_leaves_its_data_and_the_next_run_keeps_it(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(out)],
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (out / "data" / "stage1.mat").exists():
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (out / "data" / "stage1.mat").exists(), proc.stderr.read().decode()
    assert (out / LOCK).exists()  # left behind, but no longer held
    left = marker(out)
    assert left["state"] == "running"
    assert OutputFolder(out).check().state == "interrupted result"
    notes, note = notes_list()
    write_one(out, notify=note)
    kept = next((out / EARLIER).iterdir())
    assert kept.name.endswith("-interrupted")
    assert notes[0].startswith("kept the result of an interrupted earlier run (")
    for rel in left["files"]:  # every complete file of the killed run is kept, readable
        assert (kept / rel).is_file()
        if rel.endswith(".csv"):
            assert read_run(kept / rel).time.size == 200000
    assert not list((out / "data").glob(".*.part"))  # a partial file went with it


# --- a stage streamed while it runs, a stage cut short ------------------------------------
def test_a_stream_file_is_listed_while_the_stage_runs_and_goes_when_the_stage_is_written(
        tmp_path):
    out = tmp_path / "out"
    with OutputFolder(out, lab="demo") as folder:
        path = folder.stream_file("chirp")
        assert path == out / "data" / "chirp.stream.csv"
        assert marker(out)["files"] == ["data/chirp.stream.csv", "data/chirp.stream.json"]
        path.write_text("time_s,theta_rad\n0,0\n")
        path.with_suffix(".json").write_text("{}")
        folder.stage_written("chirp", small_run())
        assert sorted(p.name for p in (out / "data").iterdir()) == ["chirp.csv", "chirp.mat"]
        assert marker(out)["files"] == ["data/chirp.csv", "data/chirp.mat"]


def test_a_cut_stage_is_written_as_partial_and_named_in_the_results_json(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    cut = small_run(601)
    cut.meta.update(stage="validation_step", stop_reason="stopped by SIGTERM; output set to "
                    "0 V", sample_time_s=1e-3)
    with pytest.raises(KeyboardInterrupt):
        with folder:
            folder.stage_written("free_oscillation", small_run())
            folder.stream_file("validation_step").write_text("time_s,theta_rad\n")
            folder.partial_written("validation_step", cut)
            raise KeyboardInterrupt
    saved = json.loads((out / "results.json").read_text())
    assert saved["status"] == "interrupted" and "summary" not in saved
    assert saved["stages_written"] == ["free_oscillation"]
    assert saved["stage_cut"] == {"stage": "validation_step",
                                  "reason": "stopped by SIGTERM; output set to 0 V",
                                  "samples": 601, "recorded_s": pytest.approx(0.601),
                                  "files": ["data/validation_step.partial.csv",
                                            "data/validation_step.partial.mat"]}
    assert read_run(out / "data" / "validation_step.partial.csv").time.size == 601
    assert not (out / "data" / "validation_step.stream.csv").exists()
    # the provenance of what was written, for whoever reads the folder later
    assert set(json.loads((out / "data" / "runs.json").read_text())) == {
        "free_oscillation", "validation_step.partial"}
    assert marker(out)["stage_cut"]["stage"] == "validation_step"


def test_an_exception_carrying_a_partial_run_keeps_it_even_without_a_bench(tmp_path):
    from flexlab.rigs.interrupts import Interrupted

    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    exc = Interrupted(signal.SIGHUP)
    exc.run = small_run(50)
    exc.run.meta["stage"] = "first"
    with pytest.raises(Interrupted):
        with folder:
            raise exc
    saved = json.loads((out / "results.json").read_text())
    assert saved["error"] == "interrupted by SIGHUP" and saved["stages_written"] == []
    assert saved["stage_cut"]["stage"] == "first" and saved["stage_cut"]["samples"] == 50


def test_a_killed_run_s_stream_is_kept_with_its_result_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder(out, lab="demo")
    folder.open()
    folder.stage_written("first", small_run())
    folder.stream_file("second").write_text("time_s,theta_rad\n0,0\n0.001,0.1\n")
    folder._lock.release()  # what a kill -9 leaves: the marker in state "running"
    notes, note = notes_list()
    write_one(out, notify=note)
    kept = next((out / EARLIER).iterdir())
    assert kept.name.endswith("-interrupted")
    assert (kept / "data" / "second.stream.csv").read_text().endswith("0.001,0.1\n")
    assert not (out / "data" / "second.stream.csv").exists()
