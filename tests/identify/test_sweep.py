import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.identify.spectrum import power_spectrum, spectrum_peaks
from flexlab.identify.sweep import identify_sweep


def _ringing(f_hz, n=15000, dt=1e-3, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    y = np.exp(-0.3 * t) * np.sin(2 * np.pi * f_hz * t) + noise * rng.standard_normal(n)
    return t, y


@pytest.mark.parametrize("n", [15000, 16384, 12345])  # includes non-power-of-two records
def test_peak_frequency_and_stiffness(n):
    t, y = _ringing(2.63, n=n, noise=0.05)
    r = identify_sweep(t, y, inertia=3.89e-3)
    assert r.spectrum.n_fft == 1 << int(np.ceil(np.log2(n)))
    assert r.natural_frequency_Hz == pytest.approx(2.63, abs=0.01)
    assert r.stiffness == pytest.approx(3.89e-3 * (2 * np.pi * 2.63) ** 2, rel=0.01)
    assert r.to_dict()["peaks"][0]["frequency_Hz"] == pytest.approx(r.natural_frequency_Hz)


def test_known_sines_in_noise():
    rng = np.random.default_rng(4)
    t = np.arange(10000) * 1e-3
    y = 3 * np.sin(2 * np.pi * 1 * t) + 2 * np.sin(2 * np.pi * 2 * t) + 1.5 * np.sin(
        2 * np.pi * 5 * t) + 0.3 * rng.standard_normal(t.size)
    peaks = spectrum_peaks(power_spectrum(t, y), count=3, min_frequency_Hz=0.5)
    assert [round(p.frequency_Hz, 2) for p in peaks] == [1.0, 2.0, 5.0]


def test_record_without_resonance_is_refused():
    rng = np.random.default_rng(0)
    t = np.arange(15000) * 1e-3
    with pytest.raises(DataError, match="no clear resonance in alpha"):
        identify_sweep(t, rng.standard_normal(t.size), inertia=1e-3)
    with pytest.raises(DataError, match="alpha is constant"):
        identify_sweep(t, np.zeros(t.size), inertia=1e-3)
    with pytest.raises(DataError, match="inertia must be positive"):
        identify_sweep(t, np.zeros(t.size), inertia=0.0)
    with pytest.raises(DataError, match=r"the band must be \(low, high\)"):
        identify_sweep(t, np.zeros(t.size), inertia=1e-3, band_Hz=(5, 1))
