"""Plausibility checks every identification applies to its record, in one place.

* :func:`check_record`: one-dimensional, real, finite, increasing time; magnitudes a
  lab record can have (so that nothing overflows inside LAPACK, which would print its
  ``DLASCL`` complaints on the process's stdout); on an even time grid by the one rule
  of :func:`flexlab.timebase.resample_to_grid` (a real clock's jitter or a few lost
  samples are interpolated onto the grid; a gap or a clock that jumps is refused).
* :func:`check_band`: a frequency band inside what the record can show (Nyquist).
* :func:`check_period`: a period that a structure of these labs can have, which
  catches time in milliseconds under a seconds header.

Examples
--------
>>> t = np.arange(2000) * 1e-3
>>> t2, x2, dt = check_record(t, np.sin(20 * t))
>>> dt
0.001
>>> check_band(0.5, 7.5, sample_time_s=dt)
500.0
"""

from __future__ import annotations

import numpy as np

from flexlab.errors import DataError
from flexlab.timebase import resample_to_grid

__all__ = ["MAX_ABS_VALUE", "MAX_PERIOD_S", "check_band", "check_period", "check_record"]

#: Largest magnitude accepted in a record (SI: rad, m, V); lab records stay far below.
MAX_ABS_VALUE = 1e6
#: Longest oscillation period accepted (s); the labs' structures oscillate in under 2 s.
MAX_PERIOD_S = 60.0


def check_record(time, signal, *, name: str = "alpha", min_samples: int = 2,
                 even: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """The record as float arrays and its sample step, or a :class:`DataError`.

    Parameters
    ----------
    time, signal : array_like
        Sample times (s) and values (SI).
    name : str
        Signal name for messages.
    min_samples : int
        Fewest samples accepted.
    even : bool
        Put the record on an even grid by the rule of
        :func:`flexlab.timebase.resample_to_grid` (or refuse it when it is too
        irregular); without it the record is returned as read, with its median step.

    Returns
    -------
    time, signal, step : ndarray, ndarray, float
        The record (on the even grid with ``even``) and its step.
    """
    for what, arr in (("time", time), (repr(name), signal)):
        if np.iscomplexobj(arr):
            raise DataError(f"{what} holds complex numbers; a measured record is real")
    try:
        t = np.asarray(time, dtype=float)
        x = np.asarray(signal, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"time and {name!r} must be numeric arrays") from None
    if t.ndim != 1 or x.ndim != 1:
        raise DataError(f"time and {name!r} must be one-dimensional, got shapes "
                        f"{t.shape} and {x.shape}")
    if t.shape != x.shape:
        raise DataError(f"time has {t.size} samples but {name!r} has {x.size}")
    if t.size < min_samples:
        raise DataError(f"{name!r} has only {t.size} samples; at least {min_samples} samples "
                        "needed")
    if not np.all(np.isfinite(t)):
        raise DataError("time contains NaN or infinite values")
    if not np.all(np.isfinite(x)):
        raise DataError(f"{name!r} contains {int(np.sum(~np.isfinite(x)))} NaN or infinite "
                        "values; remove or fill them first")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(f"time is not strictly increasing (at sample {bad[0] + 1}: "
                        f"{t[bad[0]]:g} s then {t[bad[0] + 1]:g} s)")
    biggest = float(np.max(np.abs(x))) if x.size else 0.0
    if biggest > MAX_ABS_VALUE:
        raise DataError(f"{name!r} reaches {biggest:.3g} (SI units: rad, m, V); a lab record "
                        f"stays far below {MAX_ABS_VALUE:g}: check the file's units and content")
    if float(np.max(np.abs(t))) > 1e9:
        raise DataError(f"time reaches {float(np.max(np.abs(t))):.3g} s; check the time column")
    if t.size < 2:
        return t, x, float("nan")
    if even:
        t, (x,), _timebase = resample_to_grid(t, x, what=f"the record of {name!r}")
        return t, x, float((t[-1] - t[0]) / (t.size - 1))
    return t, x, float(np.median(np.diff(t)))


def check_band(low_Hz: float, high_Hz: float, *, sample_time_s: float,
               options: tuple[str, str] = ("--min-hz", "--max-hz")) -> float:
    """Refuse a band the record cannot show; returns the Nyquist frequency (Hz).

    Raises
    ------
    DataError
        Not ``0 <= low < high``, or ``high`` beyond the Nyquist frequency
        ``1 / (2 sample_time_s)`` (a hint is added when the step looks like
        milliseconds read as seconds).
    """
    lo, hi = float(low_Hz), float(high_Hz)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        raise DataError(f"the band must be (low, high) with 0 <= low < high ({options[0]}, "
                        f"{options[1]} on the command line); got ({lo:g}, {hi:g}) Hz")
    nyquist = 0.5 / sample_time_s
    if hi > nyquist:
        hint = (f"; a step of {sample_time_s:g} s is long for a lab record: is the time column "
                "in milliseconds under a seconds header (time_s)?" if sample_time_s >= 0.1
                else "")
        raise DataError(f"the band {lo:g}-{hi:g} Hz reaches beyond the Nyquist frequency "
                        f"{nyquist:g} Hz of the record (sample step {sample_time_s:g} s): "
                        f"nothing above it was measured; give {options[1]} {nyquist:g} or "
                        f"less{hint}")
    return nyquist


def check_period(period_s: float, *, name: str = "alpha",
                 max_period_s: float | None = MAX_PERIOD_S) -> float:
    """Refuse an oscillation period no structure of these labs has (s).

    A period of hundreds of seconds from a lab record almost always means the time
    column is in milliseconds while its header says seconds.
    """
    if max_period_s is not None and period_s > max_period_s:
        raise DataError(
            f"the oscillation of {name!r} comes out with a period of {period_s:.4g} s; the "
            f"flexible structures of these labs oscillate with periods well under "
            f"{max_period_s:g} s: is the time column in milliseconds under a seconds header "
            "(time_s)? rename it time_ms (or divide it by 1000)")
    return period_s
