"""Exceptions raised by flexlab.

Every error flexlab raises on purpose derives from :class:`FlexlabError`, so a
caller (the CLI in particular) can tell a user mistake from a bug.  Each also
derives from the builtin class a Python user would expect (``ValueError`` for
bad input, ``RuntimeError`` for a plant that misbehaves), and its message says
what was wrong, with the offending value, and what to do about it.
"""

from __future__ import annotations


class FlexlabError(Exception):
    """Base class of all errors raised deliberately by flexlab."""


class ParameterError(FlexlabError, ValueError):
    """A plant parameter is unknown, malformed or physically impossible."""


class DataError(FlexlabError, ValueError):
    """A data file or record cannot be used (missing, wrong columns, no signal)."""


class DesignError(FlexlabError, ValueError):
    """A controller cannot be designed with the given model or weights."""


class SpecificationError(FlexlabError, ValueError):
    """A specification or analysis request is malformed."""


class RigError(FlexlabError, RuntimeError):
    """A rig could not be opened or stopped an experiment."""


class RigStop(RigError):
    """A rig ended a run for safety (a soft limit, a missed deadline, its watchdog).

    The rig has already left the motor at 0 V when it raises this;
    :func:`flexlab.rigs.loop.run_experiment` ends the run there, keeps the samples
    recorded so far (with ``readings``, the sample that tripped, at 0 V) and sets
    ``meta["stop_reason"]`` from the message, as for a reading beyond a software limit.

    A stop with ``fault=True`` is the bench's own failure (a missed deadline, the
    watchdog, the board's sample buffer), not an outcome of the experiment: the loop
    records it as ``meta["rig_fault"]`` and a lab does not go on after it
    (:class:`flexlab.bench.session.LabBench`).
    """

    def __init__(self, message: str, readings: dict[str, float] | None = None, *,
                 fault: bool = False) -> None:
        super().__init__(message)
        self.readings = readings
        self.fault = bool(fault)


class OutputError(FlexlabError, OSError):
    """An output folder or file is refused (read-only, foreign, busy) or cannot be written.

    ``errno`` is set when an operating-system error caused it (``errno.ENOSPC`` for a
    full disk); what was written before the failure is kept.
    """

    def __init__(self, message: str, *, errno: int | None = None) -> None:
        super().__init__(message)
        self.errno = errno


class FlexlabWarning(UserWarning):
    """Something a user should know that does not stop the command (an unstable loop)."""


class MissingDependencyError(FlexlabError, ImportError):
    """An optional dependency needed for the requested feature is not installed."""
