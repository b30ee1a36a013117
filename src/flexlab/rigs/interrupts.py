"""Ctrl-C, SIGTERM and SIGHUP during an experiment: a flag the loop checks every sample.

Python's default Ctrl-C raises :class:`KeyboardInterrupt` wherever the interpreter
happens to be, including inside a garbage-collector callback or a ``__del__``, where
it is printed as "Exception ignored" and lost; SIGTERM and SIGHUP end the process
without running any cleanup.  Inside :func:`stop_signals` the three signals only set
a :class:`StopRequest`; the experiment loop looks at it once per sample, sets 0 V and
raises :class:`Interrupted` itself, so no interrupt is ever lost and every exit path
goes through the rig's own shutdown.

``mode="raise"`` (used while a person is asked something, when no board is open)
also raises :class:`Interrupted` from the handler, so that a blocking read of the
terminal ends at once; the flag is set all the same.

Exit codes follow the shell's convention, ``128 + signal number``: 130 for Ctrl-C,
143 for SIGTERM, 129 for SIGHUP.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["STOP_SIGNALS", "Interrupted", "StopRequest", "exit_code", "interruption",
           "signal_name", "stop_signals"]

#: The signals that stop an experiment (SIGHUP where the platform has it).
STOP_SIGNALS: tuple[int, ...] = tuple(
    s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None)


def signal_name(signum: int) -> str:
    """``"SIGTERM"`` for 15, and so on."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(signum: int) -> int:
    """The process exit status after a stop signal: ``128 + signum`` (130 for Ctrl-C)."""
    return 128 + int(signum)


def interruption(exc: BaseException) -> str:
    """What stopped a run: ``interrupted (Ctrl-C)``, or ``interrupted by SIGTERM`` (SIGHUP ...).

    Examples
    --------
    >>> interruption(KeyboardInterrupt()), interruption(Interrupted(signal.SIGHUP))
    ('interrupted (Ctrl-C)', 'interrupted by SIGHUP')
    """
    signum = getattr(exc, "signum", None)
    if signum is None or signum == signal.SIGINT:
        return "interrupted (Ctrl-C)"
    return f"interrupted by {signal_name(signum)}"


class Interrupted(KeyboardInterrupt):
    """A stop signal ended what was running; ``exit_code`` is the status to exit with."""

    def __init__(self, signum: int = signal.SIGINT, message: str | None = None) -> None:
        self.signum = int(signum)
        super().__init__(message or f"interrupted by {signal_name(self.signum)}")

    @property
    def exit_code(self) -> int:
        """``128 + signum``."""
        return exit_code(self.signum)


class StopRequest:
    """Set by a stop signal; read by whoever runs the loop."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0

    def __bool__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int) -> None:
        """Record a signal (the first one is kept; later ones are counted)."""
        if self.signum is None:
            self.signum = int(signum)
        self.count += 1

    def clear(self) -> None:
        """Forget the request (after it has been acted on)."""
        self.signum = None
        self.count = 0


_lock = threading.Lock()
_active: list[tuple[StopRequest, str]] = []


@contextmanager
def stop_signals(mode: str = "defer") -> Iterator[StopRequest]:
    """Catch SIGINT, SIGTERM and SIGHUP while the block runs.

    Parameters
    ----------
    mode : {"defer", "raise"}
        ``"defer"``: a signal only sets the request.  ``"raise"``: it also raises
        :class:`Interrupted` from the handler.

    Yields
    ------
    StopRequest
        Shared with an enclosing ``stop_signals`` block, so a signal seen by an inner
        block is still visible outside it.  Outside the main thread (where Python
        delivers no signals) the request is never set.

    Examples
    --------
    >>> import os, signal
    >>> with stop_signals() as stop:
    ...     os.kill(os.getpid(), signal.SIGTERM)
    ...     seen = stop.signum
    >>> seen == signal.SIGTERM
    True
    """
    if mode not in ("defer", "raise"):
        raise ValueError(f"mode must be 'defer' or 'raise'; got {mode!r}")
    if threading.current_thread() is not threading.main_thread():
        yield _active[-1][0] if _active else StopRequest()
        return
    with _lock:
        request = _active[-1][0] if _active else StopRequest()
        _active.append((request, mode))

    def handler(signum, frame):  # runs between two bytecodes of the main thread
        request.set(signum)
        if _active and _active[-1][1] == "raise":
            raise Interrupted(signum)

    previous = {}
    try:
        for s in STOP_SIGNALS:
            previous[s] = signal.signal(s, handler)
        yield request
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
        with _lock:
            _active.pop()
