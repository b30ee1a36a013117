"""The time base of a record: is it evenly sampled?

Every identification (free oscillation, sweep, spectra) assumes samples at a fixed
step: peak times, periods and FFT bins are read off the sample index.  One rule
decides for all of them, :func:`check_even_sampling`: every step lies within
:data:`EVEN_SAMPLING_RTOL` of the median step.  A record with missing rows (a second
cut out of a free oscillation) or a clock that jumps is refused with the place of the
first bad step, instead of an answer that is silently wrong; resample such a record to
a fixed step first, then check it again.

Examples
--------
>>> import numpy as np
>>> t = np.arange(1000) * 1e-3
>>> check_even_sampling(t)
0.001
>>> round(sampling_step(np.delete(t, range(300, 400))).max_step_s, 6)
0.101
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlab.errors import DataError

__all__ = ["EVEN_SAMPLING_RTOL", "SamplingStep", "check_even_sampling", "sampling_step"]

#: Largest relative deviation of a step from the median step of an "evenly sampled" record.
EVEN_SAMPLING_RTOL = 0.01


@dataclass(frozen=True)
class SamplingStep:
    """The steps of a time vector.

    Attributes
    ----------
    step_s : float
        Median step.
    mean_step_s : float
        ``(t[-1] - t[0]) / (n - 1)``: the step of an evenly sampled record, free of the
        rounding of single differences.
    min_step_s, max_step_s : float
        Shortest and longest step.
    worst_index : int
        Index ``i`` of the step ``t[i+1] - t[i]`` farthest from the median.
    relative_deviation : float
        ``|worst step - median| / median``.
    """

    step_s: float
    mean_step_s: float
    min_step_s: float
    max_step_s: float
    worst_index: int
    relative_deviation: float

    def even(self, rtol: float = EVEN_SAMPLING_RTOL) -> bool:
        """True when every step is within ``rtol`` of the median."""
        return self.relative_deviation <= rtol


def sampling_step(time) -> SamplingStep:
    """Median, extreme and worst steps of an increasing time vector (at least 2 samples)."""
    t = np.asarray(time, dtype=float).ravel()
    if t.size < 2:
        raise DataError(f"a time base needs at least 2 samples; got {t.size}")
    d = np.diff(t)
    step = float(np.median(d))
    if not (np.isfinite(step) and step > 0):
        raise DataError("time is not increasing")
    dev = np.abs(d - step)
    worst = int(np.argmax(dev))
    mean = float((t[-1] - t[0]) / (t.size - 1))
    return SamplingStep(step, mean, float(d.min()), float(d.max()), worst,
                        float(dev[worst] / step))


def check_even_sampling(time, *, rtol: float = EVEN_SAMPLING_RTOL, name: str = "the record"
                        ) -> float:
    """The sample step of an evenly sampled record, or a :class:`DataError` saying where not.

    Parameters
    ----------
    time : array_like
        Increasing sample times (s).
    rtol : float
        Largest accepted ``|step - median step| / median step``.
    name : str
        What the record is, for the message (a file name).

    Returns
    -------
    float
        The step (s), ``(t[-1] - t[0]) / (n - 1)``.

    Raises
    ------
    DataError
        A step deviates more than ``rtol``; the message gives where, by how much, and
        how many samples a gap would have held.
    """
    t = np.asarray(time, dtype=float).ravel()
    s = sampling_step(t)
    if s.even(rtol):
        return s.mean_step_s
    i = s.worst_index
    d = float(t[i + 1] - t[i])
    missing = int(round(d / s.step_s)) - 1
    gap = f" (about {missing} missing samples)" if missing >= 1 else ""
    raise DataError(
        f"{name} is not evenly sampled: the step at t = {t[i]:.6g} s is {d:.6g} s against a "
        f"median of {s.step_s:.6g} s{gap}; identification needs a fixed step (within "
        f"{100 * rtol:g} %): record again or resample it to a fixed step first")
