"""The one even-sampling rule of every identification."""

from __future__ import annotations

import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.timebase import EVEN_SAMPLING_RTOL, check_even_sampling, sampling_step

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
