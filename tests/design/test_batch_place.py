"""Batched pole placement against scipy's routine and the closed loop's eigenvalues."""

import numpy as np
import pytest
import scipy.signal

from flexlab.design.batch_place import batch_place
from flexlab.design.place import place
from flexlab.errors import DesignError
from flexlab.labs.registry import load_lab


@pytest.fixture(scope="module")
def model():
    lab = load_lab("rotary-flexible-joint")
    return lab.linear_model(lab.nominal_parameters())


def _pair(zeta, wn):
    wd = wn * np.sqrt(1 - zeta**2)
    return [complex(-zeta * wn, wd), complex(-zeta * wn, -wd)]


def test_gains_equal_scipy_and_place_the_requested_poles(model):
    sets = [_pair(0.6, 20.0) + [-30, -40], _pair(0.8, 12.0) + [-25, -60],
            [-5.0, -9.0, -30.0, -41.0], _pair(0.3, 35.0) + _pair(0.9, 50.0)]
    b = batch_place(model, sets)
    assert b.ok.all()
    for K, poles in zip(b.K, sets, strict=True):
        ref = scipy.signal.place_poles(model.A, model.B, poles, method="YT").gain_matrix[0]
        np.testing.assert_allclose(K, ref, rtol=1e-8)
        placed = np.sort_complex(np.linalg.eigvals(model.A - model.B @ K[None, :]))
        np.testing.assert_allclose(placed, np.sort_complex(np.array(poles)), rtol=1e-8)
    np.testing.assert_allclose(b.K[0], place(model, poles=sets[0]).gain, rtol=1e-10)


def test_rows_that_cannot_be_placed_fail_alone(model):
    good = _pair(0.6, 20.0) + [-30, -40]
    b = batch_place(model, [good, [1.0, -2.0, -3.0, -4.0], [-1 + 2j, -1 + 2j, -3, -4],
                            [np.nan, -2.0, -3.0, -4.0], good])
    assert b.ok.tolist() == [True, False, False, False, True]
    assert np.isnan(b.K[1:4]).all() and np.array_equal(b.K[0], b.K[4])


def test_bad_shapes_are_refused(model):
    with pytest.raises(DesignError, match="the model has 4 states, so give 4 poles per design"):
        batch_place(model, [[-1.0, -2.0, -3.0]])
