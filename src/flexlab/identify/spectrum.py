"""Spectra of sampled records: single-sided amplitude and power spectra, and their peaks.

Two conventions from the labs:

* :func:`amplitude_spectrum` — the single-sided amplitude spectrum: a sine of
  amplitude ``A`` that falls on a frequency bin shows a peak of height ``A``
  (``P1 = 2 |FFT(y)| / N`` for the interior bins, the DC and Nyquist bins not doubled).
* :func:`power_spectrum` — the power spectrum of the rotary flexible joint workbook
  (sec. 2.1.6): the FFT over a power-of-two length ``n >= N`` (zero padded),
  ``S = |Y|^2 / N`` and the single-sided ``P = 2 S`` over the first ``n/2`` bins, in the
  record's unit squared.  The mean is removed first so that the DC bin does not hide
  the resonance.

Peaks are refined between bins by fitting a parabola to the logarithm of the three
bins around each maximum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.errors import DataError
from flexlab.identify.checks import check_record
from flexlab.timebase import Timebase, resample_to_grid


@dataclass(frozen=True)
class Spectrum:
    """A single-sided spectrum: frequencies (Hz), values, and how it was computed."""

    frequency_Hz: np.ndarray
    values: np.ndarray
    kind: str
    n_fft: int
    n_samples: int
    sample_time_s: float
    #: How the record was put on an even grid (``None``: it was evenly sampled).
    timebase: Timebase | None = None

    @property
    def resolution_Hz(self) -> float:
        """Spacing of the frequency bins."""
        return float(self.frequency_Hz[1] - self.frequency_Hz[0])

    def __repr__(self) -> str:
        return short_repr(self, kind=self.kind, n_bins=self.frequency_Hz.size, n_fft=self.n_fft,
                          resolution_Hz=self.resolution_Hz, sample_time_s=self.sample_time_s)

    def to_frame(self, *, band_Hz: tuple[float, float] | None = None):
        """``frequency_Hz`` and the values (column named after :attr:`kind`), optionally
        only the bins inside ``band_Hz`` (pandas)."""
        keep = np.ones(self.frequency_Hz.size, dtype=bool) if band_Hz is None else \
            (self.frequency_Hz >= band_Hz[0]) & (self.frequency_Hz <= band_Hz[1])
        return frame({"frequency_Hz": self.frequency_Hz[keep], self.kind: self.values[keep]})


@dataclass(frozen=True)
class SpectralPeak:
    """A peak of a spectrum (frequency refined between bins)."""

    frequency_Hz: float
    value: float
    bin: int

    @property
    def frequency_rad_s(self) -> float:
        """The peak frequency in rad/s."""
        return 2.0 * np.pi * self.frequency_Hz


def _prepare(time, signal) -> tuple[np.ndarray, float, Timebase | None]:
    t, y, _step = check_record(time, signal, name="the signal", min_samples=16, even=False)
    # a real clock's jitter or a few lost samples: back onto the grid (flexlab.timebase)
    t, (y,), timebase = resample_to_grid(t, y, what="the spectrum's record")
    return y - y.mean(), float(np.mean(np.diff(t))), timebase if timebase.resampled else None


def amplitude_spectrum(time, signal) -> Spectrum:
    """Single-sided amplitude spectrum of an evenly sampled record.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) * 1e-3
    >>> s = amplitude_spectrum(t, 2.0 * np.sin(2 * np.pi * 50 * t))
    >>> round(float(s.values.max()), 6), float(s.frequency_Hz[s.values.argmax()])
    (2.0, 50.0)
    """
    y, dt, timebase = _prepare(time, signal)
    n = y.size
    Y = np.fft.rfft(y)
    amp = np.abs(Y) / n
    amp[1:(n + 1) // 2] *= 2.0  # interior bins carry the negative frequencies too
    return Spectrum(np.fft.rfftfreq(n, dt), amp, "amplitude", n, n, dt, timebase)


def power_spectrum(time, signal, *, n_fft: int | None = None) -> Spectrum:
    """Single-sided power spectrum with a power-of-two FFT length (zero padded).

    Parameters
    ----------
    time, signal : array_like
        Evenly sampled record.
    n_fft : int, optional
        FFT length; default the next power of two at or above the record length.
    """
    y, dt, timebase = _prepare(time, signal)
    n = y.size
    if n_fft is None:
        n_fft = 1 << int(np.ceil(np.log2(n)))
    if n_fft < n or n_fft & (n_fft - 1):
        raise DataError(f"n_fft must be a power of two at least the record length {n}; "
                        f"got {n_fft}")
    Y = np.fft.fft(y, n_fft)
    S = np.abs(Y) ** 2 / n
    P = 2.0 * S[: n_fft // 2]
    f = np.arange(n_fft // 2) / (n_fft * dt)
    return Spectrum(f, P, "power", n_fft, n, dt, timebase)


def spectrum_peaks(spectrum: Spectrum, *, count: int = 3, min_frequency_Hz: float = 0.0,
                   max_frequency_Hz: float | None = None,
                   min_relative_height: float = 0.01) -> list[SpectralPeak]:
    """The largest local maxima of a spectrum, highest first.

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`amplitude_spectrum` or :func:`power_spectrum`.
    count : int
        How many peaks to return at most.
    min_frequency_Hz, max_frequency_Hz : float
        Band to search.
    min_relative_height : float
        Ignore maxima below this fraction of the highest one.
    """
    f, v = spectrum.frequency_Hz, spectrum.values
    hi = np.inf if max_frequency_Hz is None else max_frequency_Hz
    inside = (f >= min_frequency_Hz) & (f <= hi)
    idx = np.nonzero(inside)[0]
    idx = idx[(idx > 0) & (idx < f.size - 1)]
    if idx.size == 0:
        return []
    is_max = (v[idx] > v[idx - 1]) & (v[idx] >= v[idx + 1])
    cand = idx[is_max]
    if cand.size == 0:
        return []
    top = v[cand].max()
    cand = cand[v[cand] >= min_relative_height * top]
    cand = cand[np.argsort(v[cand])[::-1]][:count]
    peaks = []
    df = f[1] - f[0]
    for k in cand:
        shift = 0.0
        if min(v[k - 1], v[k + 1]) > 1e-9 * v[k]:  # no leakage at all: the peak is on the bin
            a, b, c = (np.log(v[j]) for j in (k - 1, k, k + 1))
            denom = a - 2 * b + c
            shift = float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5)) if denom < 0 else 0.0
        peaks.append(SpectralPeak(float(f[k] + shift * df), float(v[k]), int(k)))
    return peaks
