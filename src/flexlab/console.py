"""The edges of a command-line run: a closed output pipe and warnings, each one line.

:func:`run_guarded` runs the command's entry function so that

* a reader that stops reading (``flexlab labs | head -0``) ends the command quietly
  with status :data:`EXIT_BROKEN_PIPE` (what a shell reports for a program ended by
  ``SIGPIPE``), without a ``BrokenPipeError`` traceback or an "Exception ignored"
  line when Python flushes stdout at exit;
* every warning (a :class:`~flexlab.errors.FlexlabWarning` such as an unstable loop,
  or one from a library) is one line on stderr, ``flexlab: warning: ...``, never a
  file name and a source line.

Examples
--------
>>> import warnings
>>> from flexlab.errors import FlexlabWarning
>>> def command():
...     warnings.warn("the closed loop is unstable", FlexlabWarning)
...     return 0
>>> run_guarded(command)  # prints "flexlab: warning: the closed loop is unstable" on stderr
0
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["EXIT_BROKEN_PIPE", "one_line_warnings", "run_guarded"]

#: Exit status after the reader of stdout went away (128 + SIGPIPE).
EXIT_BROKEN_PIPE = 141


@contextlib.contextmanager
def one_line_warnings() -> Iterator[None]:
    """Show each warning as ``flexlab: warning: <first line of the message>`` on stderr."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message).strip().splitlines()
        out = file if file is not None else sys.stderr
        try:
            out.write(f"flexlab: warning: {text[0] if text else category.__name__}\n")
        except (OSError, ValueError):
            pass

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def run_guarded(func: Callable[..., int], *args: Any) -> int:
    """Call ``func(*args)`` with one-line warnings and a quiet end on a closed stdout.

    Returns
    -------
    int
        What ``func`` returned, or :data:`EXIT_BROKEN_PIPE`.  A ``SystemExit`` (from
        argparse) passes through, after stdout was flushed.
    """
    with one_line_warnings():
        try:
            code = func(*args)
            sys.stdout.flush()
            return code
        except BrokenPipeError:
            _silence_stdout()
            return EXIT_BROKEN_PIPE
        except SystemExit:
            try:
                sys.stdout.flush()
            except BrokenPipeError:
                _silence_stdout()
                raise SystemExit(EXIT_BROKEN_PIPE) from None
            raise


def _silence_stdout() -> None:
    """Point stdout at the null device so that the flush at exit cannot fail again."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return  # not a real file (e.g. captured by a test): nothing is flushed at exit
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
    finally:
        os.close(devnull)
