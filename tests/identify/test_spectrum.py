import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.identify.spectrum import amplitude_spectrum, power_spectrum, spectrum_peaks
from flexlab.signals import Chirp


def test_amplitude_spectrum_scaling_on_bin():
    t = np.arange(2000) * 1e-3
    y = 3 * np.sin(2 * np.pi * 10 * t) + 0.5 * np.sin(2 * np.pi * 50 * t) + 7.0
    s = amplitude_spectrum(t, y)
    peaks = spectrum_peaks(s, count=2)
    assert [round(p.frequency_Hz, 6) for p in peaks] == [10.0, 50.0]
    assert peaks[0].value == pytest.approx(3.0, rel=1e-9)
    assert peaks[1].value == pytest.approx(0.5, rel=1e-9)


def test_power_spectrum_power_of_two_and_parseval():
    rng = np.random.default_rng(3)
    t = np.arange(1500) * 2e-3  # not a power of two
    y = np.sin(2 * np.pi * 2.9 * t) + 0.05 * rng.normal(size=t.size)
    s = power_spectrum(t, y)
    assert s.n_fft == 2048 and s.values.size == 1024
    peak = spectrum_peaks(s, count=1)[0]
    assert peak.frequency_Hz == pytest.approx(2.9, abs=0.5 * s.resolution_Hz)
    # Parseval: sum over all bins of |Y|^2 / n_fft equals the signal energy
    y0 = y - y.mean()
    energy = np.sum(s.values) * s.n_samples / s.n_fft
    assert energy == pytest.approx(np.sum(y0**2), rel=0.02)


def test_peak_refined_between_bins():
    t = np.arange(4096) * 1e-3
    df = 1 / 4.096  # bin spacing (Hz)
    f0 = 71.5 * df  # half-way between two bins: the nearest bin is 0.12 Hz off
    s = amplitude_spectrum(t, np.sin(2 * np.pi * f0 * t) * np.hanning(t.size))
    assert s.resolution_Hz == pytest.approx(df)
    assert spectrum_peaks(s, count=1)[0].frequency_Hz == pytest.approx(f0, abs=0.05 * df)


def test_chirp_instantaneous_frequency():
    c = Chirp(amplitude=1.0, start_Hz=1.0, stop_Hz=5.0, duration_s=15.0)
    t = np.arange(15000) * 1e-3
    y = c(t)
    # zero crossings near t = 7.5 s are spaced by half a period of 3 Hz
    s = np.nonzero(np.diff(np.signbit(y)))[0]
    near = s[(t[s] > 7.3) & (t[s] < 7.7)]
    half_periods = np.diff(t[near])
    assert np.mean(half_periods) == pytest.approx(1 / 6, rel=0.02)
    assert c(20.0)[0] == 0.0


def test_bad_records():
    with pytest.raises(DataError, match="at least 16 samples"):
        amplitude_spectrum(np.arange(5.0), np.arange(5.0))
    t = np.arange(100) * 1e-3
    t[50:] += 1e-4  # one late sample: resampled onto the grid, and the spectrum says so
    assert power_spectrum(t, np.sin(t)).timebase.missing_samples == 0
    t = np.delete(np.arange(200) * 1e-3, np.arange(60, 80))  # 20 samples lost in a row
    with pytest.raises(DataError, match="a gap of 21 ms at t = 0.059 s .20 missing samples"):
        power_spectrum(t, np.sin(t))
    with pytest.raises(DataError, match="n_fft must be a power of two"):
        power_spectrum(np.arange(100) * 1e-3, np.sin(np.arange(100.0)), n_fft=100)
