import numpy as np
import pytest
import scipy.linalg

import control
from flexlab.design import diagonal_weights, lqr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.params import rotary_flexible_link_nominal
from flexlab.plants.rotary_flexible_link import linear_model


@pytest.fixture
def model():
    return linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))


@pytest.mark.parametrize("q, r", [((1, 1, 1, 1), 1.0), ((400, 1000, 3, 0), 1.0),
                                  ((200, 50, 2, 0.5), 0.3)])
def test_gain_against_independent_riccati_solvers(model, q, r):
    d = lqr(model, Q=np.diag(q), R=r)
    K_ctrl, S_ctrl, _ = control.lqr(model.A, model.B, np.diag(q), r)
    np.testing.assert_allclose(d.K, K_ctrl, rtol=1e-7, atol=1e-9)
    # Hamiltonian eigenvector solution, written independently
    A, B = model.A, model.B
    H = np.block([[A, -B @ B.T / r], [-np.diag(q).astype(float), -A.T]])
    w, V = np.linalg.eig(H)
    stable = V[:, w.real < 0]
    S = np.real(stable[4:] @ np.linalg.inv(stable[:4]))
    np.testing.assert_allclose(d.riccati_solution, S, rtol=1e-6, atol=1e-9)
    residual = A.T @ S + S @ A - S @ B @ B.T @ S / r + np.diag(q)
    assert np.abs(residual).max() < 1e-6 * np.abs(S).max() * np.abs(A).max()
    assert np.all(d.closed_loop_poles.real < 0)
    np.testing.assert_allclose(np.sort_complex(d.closed_loop_poles),
                               np.sort_complex(np.linalg.eigvals(A - B @ d.K)), rtol=1e-9)


def test_workbook_default_weights_give_unit_theta_gain(model):
    # with Q = I, R = 1 the first gain is sqrt(q1/R) = 1 (integrator state)
    assert lqr(model, Q=np.eye(4), R=1).gain[0] == pytest.approx(1.0, rel=1e-9)


def test_q_not_symmetric(model):
    Q = np.eye(4)
    Q[0, 1] = 0.5
    with pytest.raises(DesignError, match="^Q must be symmetric$"):
        lqr(model, Q=Q, R=1)


def test_q_not_psd(model):
    with pytest.raises(DesignError, match="Q must be positive semidefinite; its smallest "
                       "eigenvalue is -1"):
        lqr(model, Q=np.diag([1, -1, 1, 1]), R=1)


@pytest.mark.parametrize("R", [0.0, -1.0])
def test_r_not_positive_definite(model, R):
    with pytest.raises(DesignError, match="R must be positive definite"):
        lqr(model, Q=np.eye(4), R=R)


def test_uncontrollable_model_is_refused():
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1
    m = LinearModel(A, [[0], [0], [1], [0]], np.eye(4)[:2], np.zeros((2, 1)),
                    ("theta", "alpha", "theta_dot", "alpha_dot"), ("Vm",), ("theta", "alpha"))
    with pytest.raises(DesignError, match="the model is not controllable: the controllability "
                       "matrix has rank 2, not 4"):
        lqr(m, Q=np.eye(4), R=1)


def test_zero_theta_weight_has_no_stabilizing_solution(model):
    with pytest.raises(DesignError, match="no stabilizing LQR solution"):
        lqr(model, Q=np.diag([0, 1, 1, 1]), R=1)


def test_diagonal_weight_messages():
    with pytest.raises(DesignError, match="expected 4 state weights q1..q4, got 3: 1,2,3"):
        diagonal_weights([1, 2, 3], 1, 4)
    with pytest.raises(DesignError, match="state weight q2 must be zero or positive; got -5"):
        diagonal_weights([1, -5, 3, 4], 1, 4)
    with pytest.raises(DesignError, match="input weight R must be positive; got 0"):
        diagonal_weights([1, 1, 1, 1], 0, 4)


def test_result_is_named_not_a_tuple(model):
    d = lqr(model, Q=np.eye(4), R=1)
    assert d.cost_matrix is d.riccati_solution
    assert d.to_dict()["K"] == pytest.approx(d.gain.tolist())
    with pytest.raises(TypeError):
        K, S, E = d  # noqa: F841


def test_care_with_scipy_directly(model):
    S = scipy.linalg.solve_continuous_are(model.A, model.B, np.eye(4), np.eye(1))
    np.testing.assert_allclose(lqr(model, Q=np.eye(4), R=1).riccati_solution, S)


def test_discrete_design_at_the_sample_time():
    import scipy.linalg

    from flexlab.design.lqr import lqr as design
    from flexlab.params import rotary_flexible_link_nominal
    from flexlab.plants.rotary_flexible_link import linear_model

    m = linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))
    Q, R = np.diag([400.0, 700.0, 3.0, 0.5]), np.array([[1.0]])
    cont = design(m, Q=Q, R=R)
    dt = 1e-3
    disc = design(m, Q=Q, R=R, sample_time_s=dt)
    # independently: iterate the discrete Riccati recursion of the ZOH model to its limit
    d = m.discretize(dt)
    A, B = np.asarray(d.A), np.asarray(d.B)
    S = np.eye(4)
    for _ in range(20000):
        K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
        S = Q + A.T @ S @ (A - B @ K)
    np.testing.assert_allclose(disc.K, K, rtol=1e-7)
    np.testing.assert_allclose(disc.riccati_solution,
                               scipy.linalg.solve_discrete_are(A, B, Q, R), rtol=1e-9)
    # at 1 kHz the discrete gain is near the continuous one (a fast pole near -300 rad/s
    # makes the difference several per cent), and it tends to it as the sample time shrinks
    rel = np.abs(disc.gain - cont.gain) / np.abs(cont.gain)
    fine = design(m, Q=Q, R=R, sample_time_s=1e-5)
    rel_fine = np.abs(fine.gain - cont.gain) / np.abs(cont.gain)
    assert rel.max() < 0.1 and rel_fine.max() < rel.max() / 50
    assert "discrete-time ARE at 0.001 s" in disc.method
    assert np.all(disc.closed_loop_poles.real < 0)
