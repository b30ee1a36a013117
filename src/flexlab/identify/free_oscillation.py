"""Stiffness and damping from a free oscillation (log decrement).

A flexible link (or a spring-coupled cart) that is bent and released oscillates
as a lightly damped second-order system ``J x'' + B x' + K x = 0``.  From the
positive peaks of the record after release:

* period ``T = (t_last - t_first) / n_periods``, where ``n_periods`` counts the
  periods **between** the chosen peaks (``n`` positive peaks span ``n - 1``
  periods);
* log decrement ``delta = ln(O_first / O_last) / n_periods`` (or the slope of a
  least-squares line through ``ln O_k`` against the period index);
* damping ratio ``zeta = 1 / sqrt(1 + (2 pi / delta)**2)``;
* ``omega_d = 2 pi / T``, ``omega_n = omega_d / sqrt(1 - zeta**2)``;
* stiffness ``K = J omega_n**2`` and viscous damping ``B = 2 zeta omega_n J``.

All quantities are SI; a rotary record is in radians, a translational one in
metres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.errors import DataError, ParameterError, SpecificationError
from flexlab.identify.checks import MAX_PERIOD_S, check_period, check_record
from flexlab.timebase import Timebase, resample_to_grid

Polarity = Literal["positive", "negative", "both"]
Kind = Literal["rotary", "translational"]

__all__ = [
    "FreeOscillationResult",
    "OscillationPeaks",
    "damping_ratio_from_log_decrement",
    "find_oscillation_peaks",
    "identify_free_oscillation",
    "identify_two_peaks",
]


@dataclass(frozen=True, eq=False)
class OscillationPeaks:
    """Peaks of a free oscillation found by :func:`find_oscillation_peaks`.

    ``values`` are offset-removed and signed (negative for minima);
    ``release_time_s`` is where the free decay was taken to start (peaks are
    searched after it); ``dominant_period_s`` is the coarse spectral estimate;
    ``stop_reason`` says why the search ended (``"end of record"``, ``"below
    noise"``, ``"irregular spacing"``, ``"amplitude grew"``, ``"n_peaks
    reached"``, ``"flat record"``, ...).
    """

    indices: np.ndarray
    times_s: np.ndarray
    values: np.ndarray
    offset: float
    noise_std: float
    dominant_period_s: float
    release_time_s: float
    polarity: str
    stop_reason: str
    #: How an unevenly sampled record was put on a grid (``None``: it was even).
    timebase: Timebase | None = None

    @property
    def n_periods(self) -> float:
        """Periods spanned by the peaks (an int; a half-integer possible with ``"both"``)."""
        return _count(max(len(self.times_s) - 1, 0) / (2 if self.polarity == "both" else 1))

    def __repr__(self) -> str:
        return short_repr(self, n_peaks=len(self.times_s), n_periods=self.n_periods,
                          dominant_period_s=self.dominant_period_s, polarity=self.polarity,
                          stop_reason=self.stop_reason)

    def to_frame(self):
        """The peaks as a table: ``index``, ``time_s``, ``value`` (offset removed; pandas)."""
        return frame({"index": self.indices, "time_s": self.times_s, "value": self.values})


@dataclass(frozen=True, eq=False)
class FreeOscillationResult:
    """Second-order parameters identified from a free oscillation.

    ``stiffness`` and ``damping`` are in N m/rad and N m s/rad when ``inertia``
    is a moment of inertia (kg m^2, ``kind="rotary"``), and in N/m and N s/m when
    it is a mass (kg, ``kind="translational"``).  ``method`` says how the log
    decrement was obtained: ``"least-squares"`` (line through ln peak against the
    period index, 3 or more peaks), ``"endpoints"`` (first and last peak only) or
    ``"two-peaks"`` (:func:`identify_two_peaks`).
    """

    natural_frequency_rad_s: float
    natural_frequency_Hz: float
    damped_frequency_rad_s: float
    damping_ratio: float
    log_decrement: float
    period_s: float
    n_periods: float
    peak_times_s: np.ndarray
    peak_values: np.ndarray
    offset: float
    stiffness: float
    damping: float
    inertia: float
    method: str
    kind: str = "rotary"
    polarity: str = "positive"
    #: How an unevenly sampled record was put on a grid (``None``: it was even).
    timebase: Timebase | None = None

    # unit-named views; the unit follows from what ``inertia`` was (kg m^2 or kg)
    stiffness_Nm_per_rad = property(lambda self: self.stiffness, doc="J omega_n^2 (N m/rad).")
    damping_Nms_per_rad = property(lambda self: self.damping, doc="2 zeta omega_n J (N m s/rad).")
    stiffness_N_per_m = property(lambda self: self.stiffness, doc="m omega_n^2 (N/m).")
    damping_Ns_per_m = property(lambda self: self.damping, doc="2 zeta omega_n m (N s/m).")

    def __repr__(self) -> str:
        return short_repr(self, kind=self.kind,
                          natural_frequency_rad_s=self.natural_frequency_rad_s,
                          damping_ratio=self.damping_ratio, stiffness=self.stiffness,
                          damping=self.damping, n_periods=self.n_periods, method=self.method)

    def to_frame(self):
        """The peaks used: ``time_s`` and ``value_rad`` (or ``value_m``) as recorded (pandas)."""
        unit = "m" if self.kind == "translational" else "rad"
        return frame({"time_s": self.peak_times_s, f"value_{unit}": self.peak_values})

    def to_dict(self, kind: Kind | None = None) -> dict[str, Any]:
        """Plain JSON-ready dictionary with unit-suffixed names.

        Parameters
        ----------
        kind : {"rotary", "translational"}, optional
            Naming of the stiffness, damping, inertia and peak fields; defaults
            to the ``kind`` the result was identified with.

        Examples
        --------
        >>> r = identify_two_peaks(2.0, 1.6, 0.35, mass_or_inertia=1.1)
        >>> sorted(r.to_dict(kind="translational"))[:3]
        ['damped_frequency_rad_s', 'damping_Ns_per_m', 'damping_ratio']
        """
        kind = self.kind if kind is None else kind
        names = {"rotary": ("inertia_kg_m2", "stiffness_Nm_per_rad", "damping_Nms_per_rad", "rad"),
                 "translational": ("mass_kg", "stiffness_N_per_m", "damping_Ns_per_m", "m")}
        if kind not in names:
            raise SpecificationError(f"unknown kind {kind!r}; use 'rotary' or 'translational'")
        inertia_name, stiffness_name, damping_name, unit = names[kind]
        out = {"kind": kind, "method": self.method, "polarity": self.polarity}
        for key in ("n_periods", "period_s", "damped_frequency_rad_s", "natural_frequency_rad_s",
                    "natural_frequency_Hz", "log_decrement", "damping_ratio"):
            out[key] = getattr(self, key)
        out.update({inertia_name: self.inertia, stiffness_name: self.stiffness,
                    damping_name: self.damping, f"offset_{unit}": self.offset,
                    "peak_times_s": self.peak_times_s.tolist(),
                    f"peak_values_{unit}": self.peak_values.tolist()})
        if self.timebase is not None:
            out["timebase"] = self.timebase.to_dict()
        return out


def damping_ratio_from_log_decrement(delta: float) -> float:
    """Damping ratio from the log decrement per period.

    Inverts ``delta = 2 pi zeta / sqrt(1 - zeta**2)`` exactly:
    ``zeta = 1 / sqrt(1 + (2 pi / delta)**2)``.

    Examples
    --------
    >>> round(damping_ratio_from_log_decrement(0.1257), 4)
    0.02
    """
    if delta <= 0:
        raise DataError(f"log decrement must be positive for a decaying oscillation, got {delta}")
    return float(1.0 / np.sqrt(1.0 + (2.0 * np.pi / delta) ** 2))


def find_oscillation_peaks(
    time, signal, *, polarity: Polarity = "positive", n_peaks: int | None = None,
    offset: float | None = None, start_s: float | None = None, stop_s: float | None = None,
    min_fraction: float = 0.05, noise_factor: float = 5.0, cutoff_Hz: float | None = None,
    smooth: bool = True, name: str = "alpha",
) -> OscillationPeaks:
    """Find the decaying peaks of a free oscillation.

    The rest value is the mean of the record's tail over whole periods (not the
    mean of the decaying record).  The dominant period comes from the spectrum
    after the largest excursion; a zero-phase low-pass at three times that
    frequency keeps noise and quantization from creating peaks without shifting
    them.  Everything up to the end of the largest excursion (the bend, the hold
    and the release) is skipped: the link is not free there.  Peaks are kept at
    least 0.6 period apart, refined with a parabola, and the search stops at the
    first peak below ``max(noise_factor * noise_std, min_fraction * first
    peak)``, at a gap that does not match the period, or at a peak that grows (a
    new perturbation).

    Parameters
    ----------
    time, signal : array_like
        Sample times (s, increasing) and the record (rad or m).
    polarity : {"positive", "negative", "both"}
        Extrema to use; ``"both"`` alternates maxima and minima.
    n_peaks : int, optional
        Keep at most this many peaks.
    offset : float, optional
        Rest value to remove instead of estimating it.
    start_s, stop_s : float, optional
        Analyse only ``start_s <= t < stop_s``.
    min_fraction, noise_factor : float
        Stopping thresholds relative to the first peak and to the noise.
    cutoff_Hz : float, optional
        Low-pass cut-off (default three times the dominant frequency); ``smooth``
        switches the low-pass off.
    name : str
        Signal name for messages.

    Returns
    -------
    OscillationPeaks
        Possibly fewer than two peaks (then :func:`identify_free_oscillation`
        raises :class:`~flexlab.errors.DataError`).

    Examples
    --------
    >>> t = np.arange(0, 5, 1e-3)
    >>> x = np.exp(-0.3 * t) * np.cos(2 * np.pi * 2.8 * t)
    >>> p = find_oscillation_peaks(t, x, offset=0.0)
    >>> p.n_periods >= 10
    True
    """
    from scipy import signal as sps  # imported here: it is slow to import
    if polarity not in ("positive", "negative", "both"):
        raise SpecificationError(
            f"unknown polarity {polarity!r}; use 'positive', 'negative' or 'both'")
    # plausibility here, even sampling by the one rule below (resampled or refused)
    t, x, _step = check_record(time, signal, name=name, even=False)
    keep = np.ones(t.shape, dtype=bool)
    if start_s is not None:
        keep &= t >= start_s
    if stop_s is not None:
        keep &= t < stop_s
    t, x = t[keep], x[keep]
    # a real clock's jitter or a few lost samples: back onto the grid (flexlab.timebase)
    t, (x,), timebase = resample_to_grid(t, x, what=repr(name))
    timebase = timebase if timebase.resampled else None

    def none_found(reason: str, off: float = np.nan) -> OscillationPeaks:
        nothing = np.array([], dtype=int)
        return OscillationPeaks(nothing, _frozen([]), _frozen([]), float(off), np.nan, np.nan,
                                np.nan, polarity, reason)

    span = float(np.ptp(x)) if t.size else 0.0
    if t.size < 10:
        return none_found("too few samples")
    if span <= 1e-12 * max(1.0, float(np.max(np.abs(x)))):
        return none_found("flat record")
    dt = float(np.median(np.diff(t)))
    uniform = bool(np.max(np.abs(np.diff(t) - dt)) <= 0.01 * dt)

    tail = x[-max(t.size // 5, 1):]
    center = float(np.median(tail)) if offset is None else float(offset)
    largest = int(np.argmax(np.abs(x - center)))
    period = _dominant_period(x[largest:] - center, dt)
    if not np.isfinite(period):
        return none_found("no oscillation after the largest excursion", center)
    if offset is None:
        center = _rest_value(x[largest:], period, dt)
    y = x - center

    fc = 3.0 / period if cutoff_Hz is None else float(cutoff_Hz)
    can_filter = uniform and t.size > 30
    z, gain = y, 1.0
    if smooth and can_filter and fc < 0.45 / dt:
        b, a = sps.butter(2, fc * 2.0 * dt)
        z = sps.filtfilt(b, a, y, padlen=min(t.size - 1, int(period / dt)))
        # filtfilt applies |H|^2 at the oscillation frequency to every peak; undo it
        # so the reported peak values are the signal's own (ratios are unaffected)
        gain = float(np.abs(sps.freqz(b, a, [1.0 / period], fs=1.0 / dt)[1][0]) ** 2)
    noise = _noise_std(x, y, period, dt, can_filter, span)

    # The link is held near its largest excursion and released at the end of that
    # stretch; nothing before it (nor the release point itself) is a free peak.
    top = float(np.max(np.abs(z[largest:])))
    big = np.abs(z[largest:]) >= top - max(3.0 * noise, 0.005 * top)
    release = largest + int(np.flatnonzero(big)[-1]) if np.any(big) else largest
    idx = _extrema(z, polarity, period, dt, noise_factor * noise)
    # ... and the last quarter period is left out: the filter and the parabola
    # lack samples beyond the end of the record there
    quarter = 0.25 * period / dt
    idx = idx[(idx > release + quarter) & (idx < t.size - 1 - quarter)]
    spacing = period / 2.0 if polarity == "both" else period
    half = max(1, int(round(period / 32.0 / dt)))  # parabola error ~ (window phase)^4
    times, values, kept = [], [], []
    reason = "end of record"
    threshold = noise_factor * noise
    same = -2 if polarity == "both" else -1
    for i in idx:
        tp, vp = _refine(t, z, int(i), half)
        vp /= gain
        if values:
            threshold = max(noise_factor * noise, min_fraction * abs(values[0]))
        if abs(vp) < threshold:
            reason = "below noise"
        elif values and abs((tp - times[-1]) / spacing - 1.0) > 0.35:
            reason = "irregular spacing"
        elif len(values) >= -same and abs(vp) > abs(values[same]) + 3.0 * noise:
            # a peak that outgrows its predecessor of the same sign: touched again
            reason = "amplitude grew"
        elif n_peaks is not None and len(values) >= n_peaks:
            reason = "n_peaks reached"
        else:
            kept.append(int(i))
            times.append(tp)
            values.append(vp)
            continue
        break
    return OscillationPeaks(np.asarray(kept, dtype=int), _frozen(times), _frozen(values),
                            center, noise, period, float(t[release]), polarity, reason, timebase)


def identify_free_oscillation(
    time, signal, *, inertia: float, n_peaks: int | None = None,
    polarity: Polarity = "positive",
    decrement: Literal["auto", "least-squares", "endpoints"] = "auto",
    kind: Kind = "rotary", offset: float | None = None, start_s: float | None = None,
    stop_s: float | None = None, min_fraction: float = 0.05, noise_factor: float = 5.0,
    name: str = "alpha", max_period_s: float | None = MAX_PERIOD_S,
) -> FreeOscillationResult:
    """Identify natural frequency, damping ratio, stiffness and damping.

    Peaks come from :func:`find_oscillation_peaks`.  The period is
    ``(t_last - t_first) / n_periods`` with ``n_periods`` counted between the
    chosen peaks.  With ``decrement="auto"`` the log decrement is the slope of a
    weighted least-squares line through ``ln |peak|`` against the period index
    when there are 3 or more peaks (it uses every peak, so it is less sensitive
    to noise on any one of them), and ``ln(O_first / O_last) / n_periods`` with
    two; ``method`` in the result records which.

    Parameters
    ----------
    time, signal : array_like
        The record (s; rad for ``kind="rotary"``, m for ``"translational"``).
    inertia : float
        Moment of inertia about the pivot (kg m^2), or the mass (kg).
    n_peaks : int, optional
        Use the first ``n_peaks`` (>= 2) usable peaks instead of all of them.
    decrement : {"auto", "least-squares", "endpoints"}
        How to obtain the log decrement.
    kind : {"rotary", "translational"}
        Naming in :meth:`FreeOscillationResult.to_dict` and in messages.
    polarity, offset, start_s, stop_s, min_fraction, noise_factor, name
        As in :func:`find_oscillation_peaks`.
    max_period_s : float or None
        Longest plausible period (s); a longer one is refused as a time unit mix-up
        (milliseconds under a seconds header).  None accepts any.

    Raises
    ------
    DataError
        No usable decaying oscillation, a malformed or unevenly sampled record
        (:func:`flexlab.identify.checks.check_record`), or an implausible period.
    ParameterError
        ``inertia`` not positive and finite.

    Examples
    --------
    >>> t = np.arange(0, 5, 1e-3)
    >>> wn, z = 17.8, 0.02
    >>> x = np.exp(-z * wn * t) * np.cos(wn * np.sqrt(1 - z**2) * t)
    >>> r = identify_free_oscillation(t, x, inertia=3.8e-3)
    >>> round(r.natural_frequency_rad_s, 1), round(r.damping_ratio, 3)
    (17.8, 0.02)
    """
    inertia = _positive_inertia(inertia, kind)
    if n_peaks is not None and n_peaks < 2:
        raise SpecificationError(f"n_peaks must be at least 2, got {n_peaks}")
    if decrement not in ("auto", "least-squares", "endpoints"):
        raise SpecificationError(
            f"unknown decrement method {decrement!r}; use 'auto', 'least-squares' or 'endpoints'")
    peaks = find_oscillation_peaks(
        time, signal, polarity=polarity, n_peaks=n_peaks, offset=offset, start_s=start_s,
        stop_s=stop_s, min_fraction=min_fraction, noise_factor=noise_factor, name=name)
    advice = ("perturb the link further" if kind == "rotary" else "displace the cart further")
    advice += " and record at least 3 s"
    n = len(peaks.times_s)
    if peaks.stop_reason == "flat record":
        raise DataError(f"no free oscillation found in {name!r}: the record is flat; {advice}")
    if n < 2:
        raise DataError(f"no free oscillation found in {name!r}: fewer than 2 decaying peaks "
                        f"above the noise (found {n}); {advice}")
    if n_peaks is not None and n < n_peaks:
        raise DataError(f"only {n} usable peaks in {name!r}, {n_peaks} requested "
                        f"(search stopped: {peaks.stop_reason}); ask for fewer peaks or {advice}")
    amplitude = np.abs(peaks.values)
    n_periods = peaks.n_periods
    step = 0.5 if polarity == "both" else 1.0
    index = step * np.arange(n)
    total = float(np.log(amplitude[0] / amplitude[-1]))
    use_fit = decrement == "least-squares" or (decrement == "auto" and n >= 3)
    if use_fit and n >= 3:
        # weights ~ 1/std(ln O) = O/noise: small late peaks count less
        delta = -float(np.polyfit(index, np.log(amplitude), 1, w=amplitude)[0])
        method = "least-squares"
    else:
        delta = total / n_periods
        method = "endpoints"
    if delta <= 0 or total <= max(0.01, 3.0 * peaks.noise_std / amplitude[-1]):
        raise DataError(
            f"no free oscillation found in {name!r}: the peaks do not decay (first/last "
            f"amplitude ratio {amplitude[0] / amplitude[-1]:.4f} over {n_periods:g} periods); "
            "make sure the system was released and nothing drives it, then record again")
    period = float(peaks.times_s[-1] - peaks.times_s[0]) / n_periods
    check_period(period, name=name, max_period_s=max_period_s)
    result = _result(delta, period, inertia, n_periods, peaks.times_s, peaks.values,
                     peaks.offset, method, kind, polarity)
    return replace(result, timebase=peaks.timebase) if peaks.timebase else result


def identify_two_peaks(p1: float, p2: float, period_s: float, *,
                       mass_or_inertia: float,
                       kind: Kind = "translational") -> FreeOscillationResult:
    """Identify from two consecutive positive peaks and the period.

    Counterpart of the linear flexible joint lab's ``Identify(p1, p2, Period)``:
    ``p1`` and ``p2`` are the amplitudes (offset removed) of the first two
    positive peaks, one period apart, so ``delta = ln(p1 / p2)``.

    Parameters
    ----------
    p1, p2 : float
        Consecutive positive peak amplitudes, ``p1 > p2 > 0`` (m or rad).
    period_s : float
        Damped oscillation period (s).
    mass_or_inertia : float
        Mass (kg) or moment of inertia (kg m^2).
    kind : {"translational", "rotary"}
        Naming of the result fields.

    Examples
    --------
    >>> r = identify_two_peaks(0.02, 0.016, 0.35, mass_or_inertia=1.1)
    >>> round(r.stiffness_N_per_m, 1), round(r.damping_Ns_per_m, 3)
    (354.9, 1.403)
    """
    inertia = _positive_inertia(mass_or_inertia, kind)
    p1, p2, period_s = float(p1), float(p2), float(period_s)
    if not (np.isfinite(period_s) and period_s > 0):
        raise DataError(f"the period must be positive and finite, got {period_s}")
    if not (np.isfinite(p1) and np.isfinite(p2) and p1 > 0 and p2 > 0):
        raise DataError(f"peak amplitudes must be positive (offset removed), got p1={p1}, p2={p2}")
    if p2 >= p1:
        raise DataError(f"the peaks do not decay (p1={p1}, p2={p2}); p1 must be the larger, "
                        "earlier peak of a decaying oscillation")
    return _result(float(np.log(p1 / p2)), period_s, inertia, 1.0, np.array([0.0, period_s]),
                   np.array([p1, p2]), 0.0, "two-peaks", kind, "positive")


# --- internals ----------------------------------------------------------------
def _result(delta, period, inertia, n_periods, times, values, offset, method, kind,
            polarity) -> FreeOscillationResult:
    zeta = damping_ratio_from_log_decrement(delta)
    wd = 2.0 * np.pi / period
    wn = wd / np.sqrt(1.0 - zeta**2)
    return FreeOscillationResult(
        natural_frequency_rad_s=float(wn), natural_frequency_Hz=float(wn / (2 * np.pi)),
        damped_frequency_rad_s=float(wd), damping_ratio=zeta, log_decrement=float(delta),
        period_s=float(period), n_periods=_count(n_periods), peak_times_s=_frozen(times),
        peak_values=_frozen(values), offset=float(offset), stiffness=float(inertia * wn**2),
        damping=float(2.0 * zeta * wn * inertia), inertia=inertia, method=method, kind=kind,
        polarity=polarity)


def _positive_inertia(value, kind: str) -> float:
    what = "moment of inertia (kg m^2)" if kind == "rotary" else "mass (kg)"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"the {what} must be a number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(f"the {what} must be positive and finite, got {value!r}")
    return v


def _dominant_period(seg: np.ndarray, dt: float) -> float:
    """Period of the strongest spectral line having at least 2 cycles in ``seg``."""
    n = seg.size
    if n < 16:
        return float("nan")
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    spec = np.abs(np.fft.rfft((seg - seg.mean()) * np.hanning(n), nfft))
    freqs = np.fft.rfftfreq(nfft, dt)
    valid = freqs >= 2.0 / (n * dt)
    if not np.any(valid) or not np.any(spec[valid] > 0):
        return float("nan")
    k = int(np.flatnonzero(valid)[np.argmax(spec[valid])])
    return float(1.0 / freqs[k])


def _rest_value(x: np.ndarray, period: float, dt: float) -> float:
    """Mean of the tail over whole periods (the median if less than one fits)."""
    per = period / dt
    n_tail = min(x.size, max(x.size // 4, int(round(per))))
    cycles = int(n_tail // per)
    if cycles >= 1:
        n_tail = min(x.size, int(round(cycles * per)))
        return float(np.mean(x[-n_tail:]))
    return float(np.median(x[-n_tail:]))


def _noise_std(x, y, period: float, dt: float, can_filter: bool, span: float) -> float:
    """Robust noise level, never below the quantization step's.

    The residual is taken against a low-pass at ten times the oscillation
    frequency, high enough that the oscillation itself does not leak into it.
    """
    from scipy import signal as sps  # imported here: it is slow to import
    fc = 10.0 / period
    if can_filter and fc < 0.45 / dt:
        b, a = sps.butter(2, fc * 2.0 * dt)
        r = y - sps.filtfilt(b, a, y)
        sigma = 1.4826 * float(np.median(np.abs(r - np.median(r))))
    else:
        d2 = np.diff(y, 2)
        sigma = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / np.sqrt(6.0)
    steps = np.abs(np.diff(x))
    steps = steps[steps > 1e-12 * span]
    floor = float(steps.min()) / np.sqrt(12.0) if steps.size else 0.0
    return max(sigma, floor, 1e-9 * span)


def _extrema(z, polarity: str, period: float, dt: float, prominence: float) -> np.ndarray:
    """Indices of maxima (of ``z`` or ``-z``) at least ~0.6 period apart."""
    from scipy import signal as sps  # imported here: it is slow to import
    dist = max(1, int(0.6 * period / dt))
    found = []
    if polarity in ("positive", "both"):
        found.append(sps.find_peaks(z, height=0.0, distance=dist, prominence=prominence)[0])
    if polarity in ("negative", "both"):
        found.append(sps.find_peaks(-z, height=0.0, distance=dist, prominence=prominence)[0])
    return np.sort(np.concatenate(found)) if found else np.array([], dtype=int)


def _refine(t: np.ndarray, z: np.ndarray, i: int, half: int) -> tuple[float, float]:
    """Peak time and value from a least-squares parabola over ``i +- half`` samples."""
    lo, hi = max(0, i - half), min(z.size, i + half + 1)
    if hi - lo < 3:
        return float(t[i]), float(z[i])
    tc = t[lo:hi] - t[i]
    c2, c1, c0 = np.polyfit(tc, z[lo:hi], 2)
    if c2 == 0:
        return float(t[i]), float(z[i])
    tv = -c1 / (2.0 * c2)
    if not (tc[0] <= tv <= tc[-1]):
        return float(t[i]), float(z[i])
    return float(t[i] + tv), float(c0 - c1**2 / (4.0 * c2))


def _count(n: float) -> float:
    """Whole counts as ``int`` so that they print as "4 periods", not "4.0 periods"."""
    return int(n) if float(n).is_integer() else float(n)


def _frozen(values) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.flags.writeable = False
    return arr
