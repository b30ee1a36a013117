import numpy as np
import pytest

from flexlab.errors import DataError
from flexlab.identify.free_oscillation import identify_free_oscillation, identify_two_peaks
from flexlab.identify.repeated import average_free_oscillations, identify_repeated

J = 3.8e-3


def _decay(wn, zeta, amp, t):
    return amp * np.exp(-zeta * wn * t) * np.cos(wn * np.sqrt(1 - zeta**2) * t)


def test_average_of_delta_and_period_then_identification():
    a = identify_two_peaks(2.0, 1.8, 0.36, mass_or_inertia=J, kind="rotary")
    b = identify_two_peaks(2.0, 1.7, 0.34, mass_or_inertia=J, kind="rotary")
    rep = average_free_oscillations([a, b], labels=["tip", "base"])
    delta = 0.5 * (np.log(2 / 1.8) + np.log(2 / 1.7))
    assert rep.log_decrement == pytest.approx(delta)
    assert rep.period_s == pytest.approx(0.35)
    zeta = 1 / np.sqrt(1 + (2 * np.pi / delta) ** 2)
    wn = 2 * np.pi / 0.35 / np.sqrt(1 - zeta**2)
    assert rep.average.damping_ratio == pytest.approx(zeta)
    assert rep.average.stiffness == pytest.approx(J * wn**2)
    assert rep.average.damping == pytest.approx(2 * zeta * wn * J)
    rows = rep.table()
    assert [r["label"] for r in rows] == ["tip", "base", "average"]
    assert rows[-1]["n_peaks"] is None and rows[0]["n_peaks"] == 2


def test_identify_repeated_on_synthetic_records_recovers_the_stiffness():
    t = np.arange(0, 5, 1e-3)
    wn, zeta = 17.8, 0.02
    rng = np.random.default_rng(3)
    recs = [(t, _decay(wn, zeta, a, t) + 1e-4 * rng.standard_normal(t.size))
            for a in (0.17, 0.1, 0.06)]
    rep = identify_repeated(recs, inertia=J, labels=("tip", "middle", "base"))
    assert rep.average.stiffness == pytest.approx(J * wn**2, rel=2e-3)
    assert rep.average.damping_ratio == pytest.approx(zeta, rel=0.03)


def test_bad_records_are_named():
    t = np.arange(0, 5, 1e-3)
    with pytest.raises(DataError, match="^middle: no free oscillation found"):
        identify_repeated([(t, _decay(17.8, 0.02, 0.1, t)), (t, np.zeros_like(t))], inertia=J,
                          labels=("tip", "middle"))
    with pytest.raises(DataError, match="no free-oscillation records"):
        average_free_oscillations([])
    a = identify_two_peaks(2.0, 1.8, 0.36, mass_or_inertia=J, kind="rotary")
    b = identify_two_peaks(2.0, 1.8, 0.36, mass_or_inertia=2 * J, kind="rotary")
    with pytest.raises(DataError, match="same inertia"):
        average_free_oscillations([a, b])
    with pytest.raises(DataError, match="1 labels for 2 records"):
        average_free_oscillations([a, a], labels=["x"])


def test_the_same_record_twice_is_refused():
    t = np.arange(0, 5, 1e-3)
    x = _decay(17.8, 0.02, 0.1, t)
    with pytest.raises(DataError, match="records 'tip' and 'base' hold the same samples"):
        identify_repeated([(t, x), (t, 0.5 * x), (t, x)], inertia=J,
                          labels=("tip", "middle", "base"))
    r = identify_free_oscillation(t, x, inertia=J)
    with pytest.raises(DataError, match="records 'a' and 'b' have the same peaks"):
        average_free_oscillations([r, r], labels=("a", "b"))
