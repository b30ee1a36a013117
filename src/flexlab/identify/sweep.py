"""Stiffness from a sine sweep: the power spectrum's resonance (workbook 001,
sec. 2.1.5-2.1.6 and 2.3.1).

While the servo tracks a sweep, the arm swings most where the sweep crosses the
joint's natural frequency.  The power spectrum of the measured deflection
(:func:`flexlab.identify.spectrum.power_spectrum`: power-of-two FFT length, ``S =
|Y|^2 / N``, single-sided ``P = 2 S``, in rad^2) peaks there; the damping is light,
so the peak (the damped frequency) is taken as ``wn`` (sec. 2.3.1, step 5) and the
stiffness follows from the arm inertia, ``Ks = J wn^2`` (eq. 2.21).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlab.display import short_repr
from flexlab.errors import DataError
from flexlab.identify.checks import check_band, check_record
from flexlab.identify.spectrum import SpectralPeak, Spectrum, power_spectrum, spectrum_peaks

#: A resonance is "clear" when its peak is this many times the band's median power.
MIN_PEAK_TO_MEDIAN = 20.0


@dataclass(frozen=True, eq=False)
class SweepIdentification:
    """The natural frequency and stiffness found from a sweep record.

    Attributes
    ----------
    natural_frequency_Hz, natural_frequency_rad_s : float
        The spectrum's highest peak in the searched band.
    stiffness : float
        ``J wn^2`` (N*m/rad).
    inertia : float
        ``J`` used (kg*m^2).
    peaks : list of SpectralPeak
        The highest peaks, highest first.
    peak_to_median : float
        Height of the peak over the median power in the band (the clarity test).
    spectrum : Spectrum
        The power spectrum.
    band_Hz : tuple of float
        The band searched.
    signal : str
        Name of the analysed signal.
    """

    natural_frequency_Hz: float
    natural_frequency_rad_s: float
    stiffness: float
    inertia: float
    peaks: list[SpectralPeak]
    peak_to_median: float
    spectrum: Spectrum
    band_Hz: tuple[float, float]
    signal: str = "alpha"
    method: str = ("power spectrum (power-of-two FFT, P = 2|Y|^2/N, workbook 001 sec. 2.1.6); "
                   "highest peak in the band refined between bins; Ks = J wn^2 (eq. 2.21)")

    def __repr__(self) -> str:
        return short_repr(self, natural_frequency_Hz=self.natural_frequency_Hz,
                          natural_frequency_rad_s=self.natural_frequency_rad_s,
                          stiffness=self.stiffness, peak_to_median=self.peak_to_median,
                          band_Hz=self.band_Hz, signal=self.signal)

    def to_frame(self):
        """The power spectrum in the searched band: ``frequency_Hz``, ``power`` (pandas)."""
        return self.spectrum.to_frame(band_Hz=self.band_Hz)

    def to_dict(self) -> dict:
        """Plain-JSON description (without the spectrum arrays)."""
        return {
            "method": self.method, "signal": self.signal,
            "natural_frequency_rad_s": self.natural_frequency_rad_s,
            "natural_frequency_Hz": self.natural_frequency_Hz,
            "stiffness_Nm_per_rad": self.stiffness, "inertia_kg_m2": self.inertia,
            "peak_to_median": self.peak_to_median, "band_Hz": list(self.band_Hz),
            "n_fft": self.spectrum.n_fft, "n_samples": self.spectrum.n_samples,
            "resolution_Hz": self.spectrum.resolution_Hz,
            "spectrum_unit": "rad^2",
            "peaks": [{"frequency_Hz": p.frequency_Hz, "frequency_rad_s": p.frequency_rad_s,
                       "power": p.value} for p in self.peaks],
            "timebase": (self.spectrum.timebase.to_dict() if self.spectrum.timebase else
                         "evenly sampled; used as recorded"),
        }


def identify_sweep(time, signal, *, inertia: float, band_Hz: tuple[float, float] = (0.5, 20.0),
                   n_fft: int | None = None, n_peaks: int = 3,
                   name: str = "alpha") -> SweepIdentification:
    """Natural frequency and stiffness from the deflection recorded during a sweep.

    Parameters
    ----------
    time, signal : array_like
        Evenly sampled record of the deflection (rad).
    inertia : float
        Inertia of the swinging body about the pivot (kg*m^2).
    band_Hz : (float, float)
        Where to look for the resonance (the sweep's range, with a margin).
    n_fft : int, optional
        FFT length (a power of two >= the record length; default the next one).
    n_peaks : int
        How many peaks to report.
    name : str
        Name of the signal, for messages.

    Returns
    -------
    SweepIdentification

    Raises
    ------
    DataError
        For an unusable record (too short, uneven, not finite), a band that is
        malformed or reaches beyond the record's Nyquist frequency, a bad inertia, or
        a spectrum without a clear resonance in the band.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(15000) * 1e-3
    >>> y = np.exp(-0.4 * t) * np.sin(2 * np.pi * 2.7 * t)
    >>> r = identify_sweep(t, y, inertia=3.9e-3)
    >>> round(r.natural_frequency_Hz, 2)
    2.7
    """
    if not (np.isfinite(inertia) and inertia > 0):
        raise DataError(f"the inertia must be positive (kg*m^2); got {inertia!r}")
    try:
        lo, hi = (float(v) for v in band_Hz)
    except (TypeError, ValueError):
        raise DataError(f"band_Hz must be (low, high) in Hz; got {band_Hz!r}") from None
    _t, _y, dt = check_record(time, signal, name=name, min_samples=16)
    check_band(lo, hi, sample_time_s=dt)
    spectrum = power_spectrum(time, signal, n_fft=n_fft)
    if np.max(np.abs(np.asarray(signal, dtype=float) - np.mean(signal))) == 0:
        raise DataError(f"{name} is constant: no resonance to find (did the arm move during "
                        "the sweep?)")
    peaks = spectrum_peaks(spectrum, count=max(1, int(n_peaks)), min_frequency_Hz=lo,
                           max_frequency_Hz=hi)
    f, v = spectrum.frequency_Hz, spectrum.values
    inside = (f >= lo) & (f <= hi)
    if not peaks or inside.sum() < 5:
        raise DataError(f"no peak in the power spectrum of {name} between {lo:g} and {hi:g} Hz; "
                        "check that the sweep covers the joint's natural frequency")
    top = peaks[0]
    median = float(np.median(v[inside]))
    ratio = float(top.value / median) if median > 0 else float("inf")
    if ratio < MIN_PEAK_TO_MEDIAN:
        raise DataError(
            f"no clear resonance in {name}: the highest peak ({top.frequency_Hz:.3g} Hz) is only "
            f"{ratio:.3g} times the median power between {lo:g} and {hi:g} Hz (needs "
            f"{MIN_PEAK_TO_MEDIAN:g}); record a sweep through the natural frequency with the "
            "arm free to swing")
    wn = top.frequency_rad_s
    return SweepIdentification(natural_frequency_Hz=top.frequency_Hz, natural_frequency_rad_s=wn,
                               stiffness=float(inertia) * wn**2, inertia=float(inertia),
                               peaks=peaks, peak_to_median=ratio, spectrum=spectrum,
                               band_Hz=(lo, hi), signal=name)
