"""Plausibility of records: sizes, units, bands and periods every identification checks."""

from __future__ import annotations

import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.identify.checks import MAX_ABS_VALUE, check_band, check_period, check_record
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.identify.spectrum import power_spectrum
from flexlab.identify.sweep import identify_sweep

T = np.arange(5000) * 1e-3
X = 0.1 * np.exp(-0.36 * T) * np.cos(17.8 * T)


@pytest.mark.parametrize("time, signal, fragment", [
    (T, X + 1j * X, "'alpha' holds complex numbers"),
    (T, X[:-1], "time has 5000 samples but 'alpha' has 4999"),
    (T, np.where(T >= 1, np.nan, X), "'alpha' contains 4000 NaN or infinite values"),
    (T[::-1], X, "time is not strictly increasing (at sample 1"),
    (T, X * 1e300, "'alpha' reaches 1e+299 (SI units: rad, m, V)"),
    (T * 1e12, X, "time reaches 5e+12 s"),
    (np.delete(T, range(2000, 3000)), np.delete(X, range(2000, 3000)),
         "a gap of 1001 ms at t = 1.999 s (1000 missing samples"),
])
def test_bad_records(time, signal, fragment):
    with pytest.raises(DataError) as exc:
        check_record(time, signal)
    assert fragment in str(exc.value)


def test_the_amplitude_guard_protects_every_identification():
    """Near 1e300 the squares overflow and LAPACK complains on stdout; refused before."""
    with pytest.raises(DataError, match="reaches"):
        identify_free_oscillation(T, X * 1e300, inertia=3.8e-3)
    with pytest.raises(DataError, match="reaches"):
        power_spectrum(T, X * 1e300)
    assert MAX_ABS_VALUE == 1e6


def test_bands_beyond_nyquist_are_refused():
    assert check_band(0.5, 500.0, sample_time_s=1e-3) == 500.0
    with pytest.raises(DataError) as exc:
        check_band(100, 1000, sample_time_s=1e-3)
    assert str(exc.value) == ("the band 100-1000 Hz reaches beyond the Nyquist frequency 500 Hz "
                              "of the record (sample step 0.001 s): nothing above it was "
                              "measured; give --max-hz 500 or less")
    with pytest.raises(DataError, match="is the time column in milliseconds"):
        check_band(0.5, 7.5, sample_time_s=1.0)
    with pytest.raises(DataError, match="0 <= low < high"):
        check_band(5, 1, sample_time_s=1e-3)
    rng = np.random.default_rng(0)
    with pytest.raises(DataError, match="beyond the Nyquist frequency 500 Hz"):
        identify_sweep(T, rng.standard_normal(T.size), inertia=1e-3, band_Hz=(100, 1000))


def test_time_in_milliseconds_under_a_seconds_header_is_caught_by_the_period():
    r = identify_free_oscillation(T, X, inertia=3.8e-3)  # the same data in seconds
    assert r.period_s == pytest.approx(2 * np.pi / 17.8, rel=1e-3)
    with pytest.raises(DataError, match=r"period of 353 s; .* is the time column in "
                       r"milliseconds under a seconds header \(time_s\)\? rename it time_ms"):
        identify_free_oscillation(T * 1000, X, inertia=3.8e-3)
    slow = identify_free_oscillation(T * 1000, X, inertia=3.8e-3, max_period_s=None)
    assert slow.period_s == pytest.approx(1000 * r.period_s, rel=1e-9)
    assert check_period(1.0) == 1.0


def test_uneven_sampling_changes_the_answer_so_it_is_refused():
    """Rows removed from a record move the peaks: refused rather than a wrong stiffness."""
    keep = (T < 2.0) | (T >= 3.0)
    with pytest.raises(DataError, match="1000 missing samples, at most 10 allowed"):
        identify_free_oscillation(T[keep], X[keep], inertia=3.8e-3)
