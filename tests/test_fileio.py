"""Atomic writes with the user's umask, and the folder lock."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys

import pytest

from flexlab.errors import OutputError
from flexlab.fileio import (
    TEMP_FILE_PATTERN,
    FolderLock,
    atomic_write,
    current_umask,
    file_mode,
    hold_space,
    writable_folder,
)


def test_umask_is_read_without_changing_it():
    old = os.umask(0o027)
    try:
        assert current_umask() == 0o027
        assert current_umask() == 0o027  # unchanged by reading it
        assert file_mode() == 0o640 and file_mode(directory=True) == 0o750
    finally:
        os.umask(old)


def test_atomic_write_gives_an_ordinary_mode_and_leaves_no_temporary_file(tmp_path):
    p = atomic_write(tmp_path / "a.txt", lambda f: f.write("x"))
    assert p.read_text() == "x"
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~current_umask()
    assert [q.name for q in tmp_path.iterdir()] == ["a.txt"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")

    def writer(f):
        f.write("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError, match=r"cannot write .*a.txt: no space left on the disk") \
            as exc:
        atomic_write(p, writer)
    assert exc.value.errno == errno.ENOSPC
    assert p.read_text() == "old" and [q.name for q in tmp_path.iterdir()] == ["a.txt"]


def test_a_missing_folder_is_not_created(tmp_path):
    with pytest.raises(OutputError, match="the folder .*missing does not exist"):
        atomic_write(tmp_path / "missing" / "a.txt", lambda f: f.write("x"))
    assert not (tmp_path / "missing").exists()


def test_the_temporary_name_matches_the_pattern_used_to_find_leftovers(tmp_path):
    seen = []

    def writer(f):
        seen.extend(os.listdir(tmp_path))  # the temporary file, while it is written
        f.write("x")

    atomic_write(tmp_path / "results.json", writer)
    assert TEMP_FILE_PATTERN.match(seen[0]) and seen[0].startswith(".results.json.")
    assert not TEMP_FILE_PATTERN.match("results.json")


def test_writable_folder_reads_the_mode_bits(tmp_path):
    assert writable_folder(tmp_path) is None
    tmp_path.chmod(0o500)
    try:
        assert writable_folder(tmp_path) == "is read-only (mode 0500)"
    finally:
        tmp_path.chmod(0o700)


def test_hold_space_writes_the_bytes(tmp_path):
    p = hold_space(tmp_path / "reserve", 100_000)
    assert p.stat().st_size == 100_000


_HOLDER = "import sys, time; from flexlab.fileio import FolderLock; " \
          "FolderLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(60)"


def test_the_lock_is_exclusive_across_processes_and_freed_when_the_holder_dies(tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(tmp_path)],
                            stdout=subprocess.PIPE)
    try:
        assert proc.stdout.readline().strip() == b"held"
        lock = FolderLock(tmp_path)
        assert lock.holder()["pid"] == proc.pid
        with pytest.raises(BlockingIOError) as exc:
            lock.acquire()
        assert exc.value.holder["pid"] == proc.pid
    finally:
        proc.kill()
        proc.wait()
    assert lock.holder() is None  # the system released it with the process
    previous = lock.acquire()
    assert previous["pid"] == proc.pid  # who held it last is known
    lock.release()
    assert not lock.path.exists()
