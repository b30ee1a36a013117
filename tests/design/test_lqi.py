"""LQI: K and Ki from the augmented model; zero steady-state error under a constant push."""

import numpy as np
import pytest

from flexlab.control.integral import IntegralStateFeedback
from flexlab.design.lqi import augment, lqi
from flexlab.design.lqr import lqr
from flexlab.errors import DesignError
from flexlab.params.ip02 import linear_flexible_joint_nominal
from flexlab.plants.linear_flexible_joint import linear_model

Q5 = np.diag([1e4, 1e6, 0, 1e3, 1e8])


@pytest.fixture(scope="module")
def model():
    return linear_model(linear_flexible_joint_nominal())


def test_gains_are_the_augmented_lqr_split(model):
    d = lqi(model, Q=Q5, R=0.5)
    aug = lqr(augment(model, "x_2"), Q=Q5, R=0.5)
    np.testing.assert_allclose(d.gain, aug.gain[:4], rtol=1e-10)
    assert d.Ki == pytest.approx(aug.gain[4], rel=1e-10) and d.Ki > 0
    assert d.Ki == pytest.approx(np.sqrt(1e8 / 0.5), rel=1e-6)  # sqrt(q5 / r) for this plant
    assert len(d.closed_loop_poles) == 5 and np.all(d.closed_loop_poles.real < 0)
    out = d.to_dict()
    assert out["Ki"] == d.Ki and len(out["K"]) == 4 and out["integrated_output"] == "x_2"


def test_bad_inputs(model):
    with pytest.raises(DesignError, match="Q must be 5x5 .*got shape \\(4, 4\\)"):
        lqi(model, Q=np.eye(4), R=1.0)
    with pytest.raises(DesignError, match="unknown output 'x_3'"):
        lqi(model, Q=Q5, R=1.0, output="x_3")
    with pytest.raises(DesignError, match="R must be positive definite"):
        lqi(model, Q=Q5, R=0.0)
    with pytest.raises(DesignError, match="Q must be positive semidefinite"):
        lqi(model, Q=-Q5, R=1.0)
    with pytest.raises(DesignError, match="continuous-time"):
        lqi(model.discretize(1e-3), Q=Q5, R=1.0)


def _simulate(model, K, Ki, force_N, n=6000, dt=1e-3):
    """Closed loop on the exact ZOH model with a constant force on the load cart."""
    fm = linear_model(linear_flexible_joint_nominal(), input="force")
    Bw = np.array([0, 0, 0, 1.0 / linear_flexible_joint_nominal().Mc2])
    A = model.A
    n_s = 4
    M = np.zeros((n_s + 2, n_s + 2))
    M[:4, :4], M[:4, 4], M[:4, 5] = A, model.B[:, 0], Bw
    from scipy.linalg import expm
    E = expm(M * dt)
    Ad, Bu, Bd = E[:4, :4], E[:4, 4], E[:4, 5]
    assert fm.n_states == 4
    c = IntegralStateFeedback(K, integral_gain=Ki, setpoint=np.zeros(n), sample_time_s=dt,
                              max_voltage_V=None)
    x = np.zeros(4)
    for k in range(n):
        u, _ = c.step(k, {"x_c": x[0], "x_2": x[1]})
        x = Ad @ x + Bu * u + Bd * force_N
    return x


def test_lqi_removes_the_error_of_a_constant_disturbance_lqr_does_not(model):
    d = lqi(model, Q=Q5, R=0.5)
    x_lqi = _simulate(model, d.gain, d.Ki, 0.5)
    assert abs(x_lqi[1]) < 1e-7  # the load cart back at zero (m)
    x_lqr = _simulate(model, d.gain, 0.0, 0.5)
    # without the integrator the push leaves the static offset F / (stiffness of the loop)
    assert abs(x_lqr[1]) > 1e-4


def test_gains_against_an_augmentation_written_out_by_hand(model):
    # independent of augment(): the integral of x_2 = [0 1 0 0] x, solved by python-control
    import control

    A = np.zeros((5, 5))
    A[:4, :4] = model.A
    A[4, 1] = 1.0
    B = np.vstack([model.B, [[0.0]]])
    K_ref, _, _ = control.lqr(A, B, Q5, 0.5)
    d = lqi(model, Q=Q5, R=0.5)
    np.testing.assert_allclose(d.gain, K_ref[0, :4], rtol=1e-7)
    assert d.Ki == pytest.approx(K_ref[0, 4], rel=1e-7)


def _step_area(model, K, Ki, n=8000, dt=1e-3, step=0.04):
    """Net error area sum(x_d - x_2) dt of one step from rest, on the exact ZOH model."""
    from flexlab.rigs.loop import run_experiment
    from flexlab.rigs.model_rig import LinearModelRig

    c = IntegralStateFeedback(K, integral_gain=Ki, setpoint=np.full(n, step), sample_time_s=dt)
    run = run_experiment(LinearModelRig(model, lab="linear-flexible-joint", sample_time_s=dt,
                                        max_voltage_V=1e9), c, duration_s=n * dt)
    return float(np.sum(run["x_d"] - run["x_2"]) * dt), run


def test_a_plain_integrator_leaves_zero_net_error_area_so_it_must_overshoot(model):
    # x_ref = [x_d, x_d, 0, 0] and a type-1 plant: at rest u = 0 whatever the level, so the
    # integral ends where it began and the error area of a step is exactly zero; the
    # area of the rise comes back as overshoot.
    d = lqi(model, Q=np.diag([1e3, 1e4, 0, 100, 1e5]), R=1.0)
    area_lqi, run = _step_area(model, d.gain, d.Ki)
    area_lqr, _ = _step_area(model, d.gain, 0.0)
    # the LQR's area by hand: step * mean delay, tau = -G'(0)/G(0) of x_d -> x_2 in closed loop
    Acl = model.A - model.B @ d.K
    Br = model.B[:, 0] * (d.gain[0] + d.gain[1])
    c2 = np.array([0.0, 1.0, 0.0, 0.0])
    g0 = -c2 @ np.linalg.solve(Acl, Br)
    g1 = -c2 @ np.linalg.solve(Acl, np.linalg.solve(Acl, Br))
    assert g0 == pytest.approx(1.0, rel=1e-9)
    assert area_lqr == pytest.approx(-0.04 * g1 / g0, rel=0.02)  # tau = C A^-2 B / G(0)
    assert area_lqr > 2e-3 and abs(area_lqi) < 1e-6 * area_lqr / 1e-3
    overshoot = float(np.max(run["x_2"]) - 0.04)
    assert overshoot > 0.0
