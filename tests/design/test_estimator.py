import math

import numpy as np
import pytest

from flexlab.design.estimator import (
    encoder_noise_rad,
    gauge_noise_rad,
    kalman_filter,
)
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.params import rotary_flexible_link_nominal
from flexlab.plants.rotary_flexible_link import linear_model


def link_model():
    return linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))


def test_sensor_noises_from_their_specifications():
    # one count of a 4096-count encoder, uniform: 2 pi / 4096 / sqrt(12) = 4.4282e-4 rad
    assert encoder_noise_rad(4096) == pytest.approx(1.5339808e-3 / math.sqrt(12), rel=1e-7)
    # 7 mV RMS on the gauge channel at 0.0606 rad/V; the 16-bit ADC adds 0.3 mV / sqrt(12)
    assert gauge_noise_rad() == pytest.approx(0.0606 * 0.007, rel=2e-4)
    assert gauge_noise_rad(noise_V=0.0) == pytest.approx(0.0606 * 20 / 2**16 / math.sqrt(12))


def test_gain_is_the_limit_of_the_kalman_recursion():
    # an independent route: iterate the filter's covariance recursion until it stops moving
    dt = 1e-3
    kf = kalman_filter(link_model(), sample_time_s=dt,
                       measurement_noise=[encoder_noise_rad(), gauge_noise_rad()],
                       input_noise=0.7, acceleration_noise=[0.0, 3.0])
    A, B, C = kf.Ad, kf.Bd, kf.C
    g = np.array([0.0, 0.5 * dt**2, 0.0, dt])
    Q = 0.49 * np.outer(B, B) + 9.0 * np.outer(g, g)
    R = np.diag([encoder_noise_rad() ** 2, gauge_noise_rad() ** 2])
    P = np.eye(4) * 1e-2
    for _ in range(200000):
        S = C @ P @ C.T + R
        Pn = A @ (P - P @ C.T @ np.linalg.solve(S, C @ P)) @ A.T + Q
        if np.max(np.abs(Pn - P)) < 1e-18:
            break
        P = Pn
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    np.testing.assert_allclose(kf.P, P, rtol=1e-5, atol=1e-14)
    np.testing.assert_allclose(kf.L, L, rtol=1e-5, atol=1e-9)
    assert np.all(np.abs(kf.poles) < 1)
    d = kf.to_dict()
    assert d["measurement_noise"]["alpha"] == pytest.approx(gauge_noise_rad())
    assert d["acceleration_noise_rad_s2"] == [0.0, 3.0]


def test_more_measurement_noise_makes_a_slower_filter():
    m = link_model()
    fast = kalman_filter(m, sample_time_s=1e-3, measurement_noise=[4e-4, 4e-4], input_noise=1.0)
    slow = kalman_filter(m, sample_time_s=1e-3, measurement_noise=[4e-3, 4e-3], input_noise=1.0)
    # the fast pair (the one the readings set) slows from about 467 to 148 rad/s
    assert np.abs(fast.poles_rad_s).max() == pytest.approx(467, rel=0.01)
    assert np.abs(slow.poles_rad_s).max() == pytest.approx(148, rel=0.01)
    assert np.abs(slow.L).max() < np.abs(fast.L).max() / 5


def test_bad_estimator_inputs():
    m = link_model()
    with pytest.raises(DesignError, match="measurement_noise needs 2 values; got 1"):
        kalman_filter(m, sample_time_s=1e-3, measurement_noise=[1e-3], input_noise=1.0)
    with pytest.raises(DesignError, match="measurement_noise must be positive standard"):
        kalman_filter(m, sample_time_s=1e-3, measurement_noise=[0.0, 1e-3], input_noise=1.0)
    with pytest.raises(DesignError, match="input_noise must be positive"):
        kalman_filter(m, sample_time_s=1e-3, measurement_noise=[1e-3, 1e-3], input_noise=-1)
    with pytest.raises(DesignError, match="sample time must be positive"):
        kalman_filter(m, sample_time_s=0.0, measurement_noise=[1e-3, 1e-3], input_noise=1)
    with pytest.raises(DesignError, match="pass the continuous one"):
        kalman_filter(m.discretize(1e-3), sample_time_s=1e-3, measurement_noise=[1e-3, 1e-3],
                      input_noise=1)
    two = LinearModel(m.A, np.hstack([m.B, m.B]), m.C, np.zeros((2, 2)), m.states,
                      ("a", "b"), m.outputs)
    with pytest.raises(DesignError, match="single input; the model has 2"):
        kalman_filter(two, sample_time_s=1e-3, measurement_noise=[1e-3, 1e-3], input_noise=1)
    with pytest.raises(DesignError, match="counts per revolution"):
        encoder_noise_rad(0)
