"""Missed deadlines of a loop paced by the board's clock: the policy and its monitor.

The board samples its inputs on its own clock; ``task_read`` hands the program the
next sample, at once if it is already waiting.  A program that falls behind therefore
works on old samples and sends its outputs late.  :class:`DeadlineMonitor` measures,
with the host's clock, how late each sample is handed over, against the grid the
on-time samples define, and counts a sample whose output cannot have gone out before
the next sample was taken (late by more than one period) as a miss.  The grid's
origin follows the on-time samples and may creep forward by 200 ppm of the period per
sample, so a host clock a little faster than the board's is not read as lateness,
while a stall (milliseconds at once) is.

:class:`DeadlinePolicy` says when the run stops: after ``max_consecutive_misses``
late samples in a row, or at one sample later than ``max_late_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["DeadlineMonitor", "DeadlinePolicy"]

#: How fast (fraction of a period per sample) the grid origin may follow the host clock.
_CREEP = 2e-4


@dataclass(frozen=True)
class DeadlinePolicy:
    """When late samples stop a run.

    Attributes
    ----------
    max_consecutive_misses : int
        Stop after this many late samples in a row (a loop steadily too slow).
    max_late_s : float
        Stop at one sample handed over later than this (a stall).

    Examples
    --------
    >>> DeadlinePolicy().describe()
    'stop after 10 late samples in a row or one sample more than 20 ms late'
    """

    max_consecutive_misses: int = 10
    max_late_s: float = 0.02

    def __post_init__(self) -> None:
        n = self.max_consecutive_misses
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"max_consecutive_misses must be an integer >= 1; got {n!r}")
        if not (math.isfinite(self.max_late_s) and self.max_late_s > 0):
            raise ValueError(f"max_late_s must be positive; got {self.max_late_s!r}")

    def describe(self) -> str:
        """The policy in words."""
        return (f"stop after {self.max_consecutive_misses} late samples in a row or one sample "
                f"more than {self.max_late_s * 1e3:g} ms late")

    def to_dict(self) -> dict[str, Any]:
        """Plain description (recorded with every run)."""
        return {"max_consecutive_misses": self.max_consecutive_misses,
                "max_late_s": self.max_late_s, "rule": self.describe()}


class DeadlineMonitor:
    """Lateness of each sample of one run, and the policy's verdict.

    Parameters
    ----------
    policy : DeadlinePolicy
        When to stop.
    sample_time_s : float
        The board's period.

    Examples
    --------
    >>> m = DeadlineMonitor(DeadlinePolicy(), 1e-3)
    >>> [m.observe(k, 5.0 + k * 1e-3) for k in range(3)]
    [None, None, None]
    >>> m.observe(3, 5.0 + 3e-3 + 0.05).split(" (policy")[0]
    'sample 3 was handed over 50.0 ms late'
    """

    def __init__(self, policy: DeadlinePolicy, sample_time_s: float) -> None:
        self.policy = policy
        self.sample_time_s = float(sample_time_s)
        self.reset()

    def reset(self) -> None:
        """Forget the previous run."""
        self._origin: float | None = None
        self.samples = 0
        self.late_samples = 0
        self.consecutive = 0
        self.longest_run = 0
        self.max_lateness_s = 0.0
        self.last_lateness_s = 0.0
        self.worst_sample = -1

    def lateness(self, k: int, now: float) -> float:
        """How late sample ``k``, handed over at host time ``now``, is (s; 0 when on time)."""
        base = now - k * self.sample_time_s
        if self._origin is None:
            self._origin = base
        else:  # on-time samples pull the origin back; it creeps forward only slowly
            self._origin = min(base, self._origin + _CREEP * self.sample_time_s)
        return max(0.0, base - self._origin)

    def observe(self, k: int, now: float) -> str | None:
        """Record sample ``k``; the reason to stop, or ``None``."""
        late = self.last_lateness_s = self.lateness(k, now)
        self.samples += 1
        if late > self.max_lateness_s:
            self.max_lateness_s, self.worst_sample = late, k
        if late > self.sample_time_s:
            self.late_samples += 1
            self.consecutive += 1
            self.longest_run = max(self.longest_run, self.consecutive)
        else:
            self.consecutive = 0
        p = self.policy
        if late > p.max_late_s:
            return (f"sample {k} was handed over {late * 1e3:.1f} ms late (policy: "
                    f"{p.describe()})")
        if self.consecutive >= p.max_consecutive_misses:
            return (f"{self.consecutive} samples in a row were late, the last by "
                    f"{late * 1e3:.2f} ms (policy: {p.describe()})")
        return None

    def stats(self) -> dict[str, Any]:
        """What happened, for the run's provenance."""
        return {"samples": self.samples, "late_samples": self.late_samples,
                "longest_run_of_late_samples": self.longest_run,
                "max_lateness_s": self.max_lateness_s,
                "worst_sample": self.worst_sample if self.worst_sample >= 0 else None,
                "late_means": "handed over more than one period after its sampling instant"}
