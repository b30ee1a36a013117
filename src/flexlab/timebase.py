"""One rule for records taken on a real clock: evenly sampled, resampled, or refused.

Spectra and peak searches assume samples ``t0 + k dt``.  A record from a rig whose
host clock jitters, or that lost a few samples, is put back on that grid here, and
the result says so; a record too irregular for that is refused with the reason.

The rule (:func:`resample_to_grid`):

1. the nominal step ``dt`` is the one given (the rig's sample time) or the median
   step of the record;
2. a record whose steps all lie within ``1e-6 dt`` of ``dt`` is even: it is returned
   unchanged;
3. otherwise each sample is assigned to its nearest grid point
   ``round((t - t0) / dt)``; two samples on one point (a step under half the nominal
   one), more than :data:`MAX_MISSING_FRACTION` of the grid points without a sample,
   or one gap longer than :data:`MAX_GAP_SAMPLES` steps make the record unusable;
4. an accepted record is linearly interpolated onto ``t0 + k dt``, one point per grid
   point from the first sample's to the last one's, and the :class:`Timebase`
   records the jitter, the missing samples and the largest gap.

The grid points of step 3 come from the record's own step, fitted by least squares
(a host clock runs a few ppm off the board's: over a minute at 1 kHz that is a few
samples), with the nominal step only as the starting guess.

:func:`check_even_sampling` is the strict test (every step within
:data:`EVEN_SAMPLING_RTOL` of the median) for code that cannot resample;
:func:`sampling_step` describes a record's steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.errors import DataError

__all__ = ["EVEN_SAMPLING_RTOL", "EVEN_TOLERANCE", "MAX_GAP_SAMPLES", "MAX_MISSING_FRACTION",
           "SamplingStep", "Timebase", "check_even_sampling", "resample_to_grid", "sampling_step"]

#: Steps within this fraction of the nominal one count as even.
EVEN_TOLERANCE = 1e-6
#: At most this fraction of the grid points may lack a sample.
MAX_MISSING_FRACTION = 0.01
#: No gap may span more than this many nominal steps.
MAX_GAP_SAMPLES = 10


@dataclass(frozen=True)
class Timebase:
    """How a record's sample times were put on the nominal grid.

    Attributes
    ----------
    sample_time_s : float
        The nominal step.
    n_samples_in, n_samples_out : int
        Samples before and after.
    resampled : bool
        ``False`` when the record was already even (returned unchanged).
    max_jitter_s, rms_jitter_s : float
        Largest and RMS distance of a sample from its grid point.
    missing_samples : int
        Grid points between the first and the last sample without a sample.
    largest_gap_s : float
        Longest interval between two consecutive samples.
    """

    sample_time_s: float
    n_samples_in: int
    n_samples_out: int
    resampled: bool
    max_jitter_s: float
    rms_jitter_s: float
    missing_samples: int
    largest_gap_s: float

    @property
    def rule(self) -> str:
        """What was done, for people."""
        if not self.resampled:
            return "evenly sampled; used as recorded"
        return (f"resampled by linear interpolation onto t0 + k*{self.sample_time_s:g} s "
                f"({self.n_samples_in} samples -> {self.n_samples_out}; jitter up to "
                f"{self.max_jitter_s * 1e3:.3g} ms, {self.missing_samples} missing, largest gap "
                f"{self.largest_gap_s * 1e3:.3g} ms)")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready description."""
        return {"sample_time_s": self.sample_time_s, "n_samples_in": self.n_samples_in,
                "n_samples_out": self.n_samples_out, "resampled": self.resampled,
                "max_jitter_s": self.max_jitter_s, "rms_jitter_s": self.rms_jitter_s,
                "missing_samples": self.missing_samples, "largest_gap_s": self.largest_gap_s,
                "rule": self.rule}


def resample_to_grid(time, *signals, sample_time_s: float | None = None,
                     what: str = "the record",
                     max_missing_fraction: float = MAX_MISSING_FRACTION,
                     max_gap_samples: int = MAX_GAP_SAMPLES
                     ) -> tuple[np.ndarray, tuple[np.ndarray, ...], Timebase]:
    """Put a record on the even grid of its nominal step (see the module doc for the rule).

    Parameters
    ----------
    time : array_like
        Sample times (s), strictly increasing.
    *signals : array_like
        Signals of the same length as ``time``.
    sample_time_s : float, optional
        The nominal step (default the median step).
    what : str
        Name of the record in messages.
    max_missing_fraction, max_gap_samples : float, int
        Limits of an acceptable record.

    Returns
    -------
    time, signals, timebase
        The even time vector, the signals on it (the inputs themselves when already
        even) and how it was done.

    Raises
    ------
    DataError
        For times that do not increase or a record too irregular to resample.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(2000) * 1e-3
    >>> jittered = t + 2e-4 * np.sin(7.0 * np.arange(2000))
    >>> t2, (y,), tb = resample_to_grid(jittered, np.sin(2 * np.pi * 5 * jittered))
    >>> tb.resampled, float(np.ptp(np.diff(t2))) < 1e-12, round(tb.max_jitter_s * 1e3, 1)
    (True, True, 0.2)
    """
    t = np.asarray(time, dtype=float)
    ys = tuple(np.asarray(s, dtype=float) for s in signals)
    if t.ndim != 1 or any(y.shape != t.shape for y in ys):
        raise DataError(f"{what}: time and signals must be 1-D arrays of the same length")
    n = t.size
    if n < 2:
        return t, ys, Timebase(float(sample_time_s or np.nan), n, n, False, 0.0, 0.0, 0, 0.0)
    if not np.all(np.isfinite(t)):
        raise DataError(f"{what}: time contains NaN or infinite values")
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise DataError(f"{what}: time is not strictly increasing (sample {i + 1}: {t[i]:g} s "
                        f"then {t[i + 1]:g} s)")
    median = float(np.median(steps))
    dt = median if sample_time_s is None else float(sample_time_s)
    if not (np.isfinite(dt) and dt > 0):
        raise DataError(f"{what}: the nominal sample time must be positive; got {sample_time_s!r}")
    if sample_time_s is not None and abs(median / dt - 1.0) > 0.25:
        raise DataError(f"{what}: its median step is {median * 1e3:.4g} ms but the nominal one is "
                        f"{dt * 1e3:.4g} ms; is the time column in the right unit?")
    if float(np.max(np.abs(steps - dt))) <= EVEN_TOLERANCE * dt + 1e-12:
        return t, ys, Timebase(dt, n, n, False, 0.0, 0.0, 0, float(steps.max()))
    step, origin = _fitted_step(t, dt)
    index = np.rint((t - origin) / step).astype(np.int64)
    jumps = np.diff(index)
    if np.any(jumps == 0):
        i = int(np.flatnonzero(jumps == 0)[0])
        raise DataError(f"{what}: samples {i} and {i + 1} are {steps[i] * 1e3:.4g} ms apart, less "
                        f"than half the {dt * 1e3:.4g} ms step; the record is too irregular to "
                        "resample")
    missing = int(np.sum(jumps - 1))
    grid_points = int(index[-1] - index[0]) + 1
    largest = int(jumps.max())
    if largest - 1 > max_gap_samples:
        i = int(np.argmax(jumps))
        raise DataError(f"{what}: a gap of {steps[i] * 1e3:.4g} ms at t = {t[i]:.4g} s "
                        f"({largest - 1} missing samples, at most {max_gap_samples} allowed); "
                        "the record is too irregular to resample")
    if missing > max_missing_fraction * grid_points:
        raise DataError(f"{what}: {missing} of {grid_points} samples are missing (more than "
                        f"{100 * max_missing_fraction:g} %); the record is too irregular to "
                        "resample")
    jitter = t - origin - index * step
    grid = t[0] + np.arange(grid_points) * dt
    out = tuple(_interpolate(grid, t, y) for y in ys)
    return grid, out, Timebase(dt, n, grid.size, True, float(np.max(np.abs(jitter))),
                               float(np.sqrt(np.mean(jitter**2))), missing, float(steps.max()))


def _interpolate(grid: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Linear interpolation; the last grid point may lie past the last sample (under half
    a step): the last interval's line is extended to it."""
    out = np.interp(grid, t, y)
    past = grid > t[-1]
    if np.any(past):
        slope = (y[-1] - y[-2]) / (t[-1] - t[-2])
        out[past] = y[-1] + (grid[past] - t[-1]) * slope
    return out


def _fitted_step(t: np.ndarray, guess: float) -> tuple[float, float]:
    """Step and origin of the grid the samples lie on, by least squares on growing spans.

    Rounding ``(t - t0) / dt`` to grid indices needs ``dt`` far more precisely than a
    median step gives it over a long record (an error of 0.1 % misplaces every sample
    after the 500th).  The step is therefore fitted on the first 64 samples, where the
    guess is good enough, and refitted on spans eight times longer until the whole
    record is covered; each fit makes the next span's indices exact.
    """
    step, origin = guess, float(t[0])
    span = min(t.size, 64)
    while True:
        index = np.rint((t[:span] - origin) / step)
        if np.any(np.diff(index) == 0):  # left to the caller's message
            return step, origin
        step, origin = (float(v) for v in np.polyfit(index, t[:span], 1))
        if span == t.size:
            return step, origin
        span = min(t.size, span * 8)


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
