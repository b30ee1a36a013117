"""The min/max envelope: every sample inside its column's band, against a brute force."""

import numpy as np
import pytest

from flexlab.plotting.envelope import envelope, needs_envelope


def brute_force(t, y, columns):
    edges = np.linspace(t[0], t[-1], columns + 1)
    out = []
    for i in range(columns):
        last = i == columns - 1
        sel = (t >= edges[i]) & ((t <= edges[i + 1]) if last else (t < edges[i + 1]))
        sel &= np.isfinite(y)
        out.append((y[sel].min(), y[sel].max(), y[sel].mean()) if sel.any() else
                   (np.nan, np.nan, np.nan))
    return np.array(out)


def test_matches_a_brute_force_bin_by_bin():
    rng = np.random.default_rng(3)
    t = np.arange(60_000) * 1e-3
    y = np.sin(2 * np.pi * 0.5 * t) + 0.2 * rng.standard_normal(t.size)  # chatter
    env = envelope(t, y, columns=997)
    ref = brute_force(t, y, 997)
    np.testing.assert_allclose(env.low, ref[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(env.high, ref[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(env.mean, ref[:, 2], rtol=0, atol=1e-12)
    assert env.counts.sum() == t.size


def test_every_sample_lies_inside_the_band_of_its_column():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 10, 20_000))
    y = np.cumsum(rng.standard_normal(t.size))
    env = envelope(t, y, columns=300)
    col = np.clip(np.searchsorted(env.edges, t, side="right") - 1, 0, 299)
    assert np.all(env.low[col] <= y) and np.all(y <= env.high[col])
    assert np.all(env.edges[col] <= t) and np.all(t <= env.edges[col + 1])


def test_a_single_spike_keeps_its_height():
    t = np.arange(10_000) * 1e-3
    y = np.zeros_like(t)
    y[4321] = 7.5
    env = envelope(t, y, columns=100)
    assert env.high.max() == 7.5 and env.mean.max() == pytest.approx(0.075)


def test_unsorted_times_and_nan_samples():
    t = np.array([0.0, 3.0, 1.0, 2.0, 4.0, 3.5])
    y = np.array([1.0, 5.0, np.nan, -2.0, 0.0, 4.0])
    env = envelope(t, y, columns=2)  # bins [0, 2) and [2, 4]
    assert env.low.tolist() == [1.0, -2.0] and env.high.tolist() == [1.0, 5.0]
    empty = envelope(np.arange(4.0), np.array([1.0, np.nan, np.nan, 2.0]), columns=3)
    assert np.isnan(empty.mean[1]) and empty.counts.tolist() == [1, 0, 1]


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="columns must be at least 1; got 0"):
        envelope(np.arange(3.0), np.arange(3.0), columns=0)
    with pytest.raises(ValueError, match="1-D of one length"):
        envelope(np.arange(3.0), np.arange(4.0), columns=2)


def test_only_long_traces_are_enveloped():
    assert needs_envelope(60_000, 1200) and not needs_envelope(2_000, 1200)
