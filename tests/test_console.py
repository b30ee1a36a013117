"""A closed stdout and warnings at the command line's edge.

Through the installed command: tests/test_bad_input.py.
"""

from __future__ import annotations

import warnings

from flexlab.console import EXIT_BROKEN_PIPE, run_guarded
from flexlab.errors import FlexlabWarning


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
