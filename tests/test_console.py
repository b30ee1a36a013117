"""A closed stdout and warnings at the command line's edge."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

from flexlab.console import EXIT_BROKEN_PIPE, run_guarded
from flexlab.errors import FlexlabWarning

FLEXLAB = shutil.which("flexlab", path=str(Path(sys.executable).parent)) or "flexlab"


def test_warnings_are_one_line(capsys):
    def command():
        warnings.warn("the closed loop is unstable\nsecond line", FlexlabWarning, stacklevel=1)
        return 3

    assert run_guarded(command) == 3
    assert capsys.readouterr().err == "flexlab: warning: the closed loop is unstable\n"


def test_a_broken_pipe_is_a_quiet_exit(capsys):
    def command():
        raise BrokenPipeError(32, "Broken pipe")

    assert run_guarded(command) == EXIT_BROKEN_PIPE
    assert capsys.readouterr().err == ""


def test_closed_stdout_through_the_command():
    """``flexlab labs | head -0``: the reader is gone before anything is written."""
    for argv in (["labs"], ["labs", "--json"], ["model", "--lab", "rotary-flexible-link"]):
        r, w = os.pipe()
        os.close(r)
        proc = subprocess.run([FLEXLAB, *argv], stdout=w,
                              stderr=subprocess.PIPE, timeout=120)
        os.close(w)
        assert proc.returncode == EXIT_BROKEN_PIPE
        assert proc.stderr == b"", proc.stderr.decode()
