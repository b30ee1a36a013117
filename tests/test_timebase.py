"""The time base: the resampling rule for records from a real clock, the strict even-sampling
test, and the identifications using them."""

import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.identify.spectrum import amplitude_spectrum, spectrum_peaks
from flexlab.identify.sweep import identify_sweep
from flexlab.timebase import (
    EVEN_SAMPLING_RTOL,
    check_even_sampling,
    resample_to_grid,
    sampling_step,
)

DT = 1e-3


def jittered_times(n, *, jitter_s=3e-4, seed=1):
    rng = np.random.default_rng(seed)
    return np.arange(n) * DT + rng.uniform(-jitter_s, jitter_s, n) * (np.arange(n) > 0)


def test_even_record_is_returned_unchanged():
    t = np.arange(500) * DT
    y = np.sin(t)
    t2, (y2,), tb = resample_to_grid(t, y)
    assert t2 is not None and np.array_equal(t2, t) and np.array_equal(y2, y)
    assert not tb.resampled and tb.rule == "evenly sampled; used as recorded"


def test_jitter_and_lost_samples_are_interpolated_onto_the_grid():
    t = jittered_times(3000)
    keep = np.ones(t.size, bool)
    keep[[700, 1500, 1501, 2400]] = False  # four samples lost, two in a row
    t = t[keep]
    f = 3.0
    t2, (y2,), tb = resample_to_grid(t, np.sin(2 * np.pi * f * t), sample_time_s=DT)
    assert t2.size == 3000 and np.allclose(np.diff(t2), DT, rtol=0, atol=1e-12)
    assert tb.resampled and tb.missing_samples == 4 and tb.n_samples_in == 2996
    assert tb.max_jitter_s == pytest.approx(3e-4, rel=0.05)  # from the fitted grid
    # linear interpolation of a 3 Hz sine: error below (w h)^2 / 8 for the longest interval h
    # (a lost sample and the jitter on both sides: 2.6 ms)
    assert np.max(np.abs(y2 - np.sin(2 * np.pi * f * t2))) < (2 * np.pi * f * 2.6e-3) ** 2 / 8
    assert tb.to_dict()["rule"].startswith("resampled by linear interpolation onto t0 + k*0.001 s")


def test_too_irregular_records_are_refused_with_the_reason():
    t = np.arange(400) * DT
    t[100] = t[99] + 0.4 * DT
    with pytest.raises(DataError, match=r"samples 99 and 100 are 0\.4 ms apart, less than half"):
        resample_to_grid(t, np.zeros(t.size))
    t = np.delete(np.arange(400) * DT, np.arange(100, 400, 50))  # 6 of 400 lost: 1.5 %
    with pytest.raises(DataError, match=r"6 of 400 samples are missing \(more than 1 %\)"):
        resample_to_grid(t, np.zeros(t.size))
    t = np.delete(np.arange(400) * DT, np.arange(200, 212))
    with pytest.raises(DataError, match=r"a gap of 13 ms at t = 0\.199 s \(12 missing"):
        resample_to_grid(t, np.zeros(t.size))
    with pytest.raises(DataError, match="median step is 1 ms but the nominal one is 0.001 ms"):
        resample_to_grid(np.arange(100.0) * 1e-3, np.zeros(100), sample_time_s=1e-6)
    with pytest.raises(DataError, match=r"not strictly increasing \(sample 3"):
        resample_to_grid(np.array([0, 1, 2, 2.0, 3]) * DT, np.zeros(5))


def test_chirp_spectrum_of_a_jittered_record_finds_the_peaks_of_the_clean_one():
    t = jittered_times(20000)
    y = np.sin(2 * np.pi * 2.4 * t) + 0.3 * np.sin(2 * np.pi * 15.1 * t)
    clean = np.arange(20000) * DT
    ref = spectrum_peaks(amplitude_spectrum(clean, np.sin(2 * np.pi * 2.4 * clean)
                                            + 0.3 * np.sin(2 * np.pi * 15.1 * clean)), count=2)
    spec = amplitude_spectrum(t, y)
    got = spectrum_peaks(spec, count=2)
    assert spec.timebase is not None and spec.timebase.resampled
    for a, b in zip(sorted(p.frequency_Hz for p in got), sorted(p.frequency_Hz for p in ref),
                    strict=True):
        assert a == pytest.approx(b, abs=0.01)
    assert max(p.value for p in got) == pytest.approx(1.0, rel=0.01)


def test_sweep_and_free_oscillation_identify_jittered_records_and_say_so():
    t = jittered_times(15000)
    wn, zeta = 2 * np.pi * 2.7, 0.02
    y = np.exp(-zeta * wn * t) * np.cos(wn * np.sqrt(1 - zeta**2) * t)
    sweep = identify_sweep(t, y, inertia=3.9e-3)
    assert sweep.natural_frequency_Hz == pytest.approx(2.7, abs=0.01)
    assert sweep.to_dict()["timebase"]["resampled"] is True
    free = identify_free_oscillation(t[:5000], y[:5000], inertia=3.9e-3)
    clean = identify_free_oscillation(np.arange(5000) * DT, y[:5000], inertia=3.9e-3)
    assert free.natural_frequency_rad_s == pytest.approx(wn, rel=1e-3)
    assert free.damping_ratio == pytest.approx(clean.damping_ratio, rel=0.02)
    assert free.to_dict()["timebase"]["missing_samples"] == 0
    assert "timebase" not in clean.to_dict()


T = np.arange(5000) * 1e-3


def test_an_even_record_gives_its_step():
    assert check_even_sampling(T) == pytest.approx(1e-3, rel=1e-12)
    rng = np.random.default_rng(0)
    jitter = T + rng.uniform(-1, 1, T.size) * 0.4 * EVEN_SAMPLING_RTOL * 1e-3
    assert check_even_sampling(jitter) == pytest.approx(1e-3, rel=1e-3)


def test_missing_rows_are_refused_with_the_place_and_the_count():
    cut = np.delete(T, np.arange(2001, 3001))  # one second of rows removed
    with pytest.raises(DataError) as exc:
        check_even_sampling(cut, name="free.csv")
    assert str(exc.value).startswith("free.csv is not evenly sampled: the step at t = 2 s is "
                                     "1.001 s against a median of 0.001 s (about 1000 missing "
                                     "samples)")


def test_a_jump_smaller_than_a_step_is_refused_without_a_count():
    t = T.copy()
    t[100:] += 3e-4
    with pytest.raises(DataError, match=r"the step at t = 0.099 s is 0.0013 s against a median "
                       r"of 0.001 s; identification needs a fixed step \(within 1 %\)"):
        check_even_sampling(t)


def test_sampling_step_describes_the_worst_step():
    s = sampling_step(np.delete(T, [10, 11]))
    assert (s.step_s, s.max_step_s, s.worst_index) == pytest.approx((1e-3, 3e-3, 9))
    assert not s.even() and s.relative_deviation == pytest.approx(2.0)
    with pytest.raises(DataError, match="at least 2 samples"):
        sampling_step([0.0])
