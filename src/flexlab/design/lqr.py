"""Linear-quadratic regulator design (workbook 000, sec. 3.2.3).

The regulator minimises ``J = integral(x'Qx + u'Ru) dt`` for ``x' = Ax + Bu``;
the gain ``K = R^-1 B' S`` comes from the stabilizing solution ``S`` of the
continuous algebraic Riccati equation.  The lab applies it as ``u = K (x_d - x)``
with ``x_d = [theta_d, 0, 0, 0]`` (eq. 3.6).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from flexlab.design.feedback_design import FeedbackDesign, require_model
from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model, poles_to_pairs


@dataclass(frozen=True, eq=False)
class LQRDesign(FeedbackDesign):
    """The result of an LQR design.

    Attributes
    ----------
    K : ndarray
        State-feedback gain, shape ``(inputs, states)``; ``u = K (x_d - x)``.
    riccati_solution : ndarray
        Stabilizing solution ``S`` of the Riccati equation (the cost matrix:
        the optimal cost from ``x0`` is ``x0' S x0``).
    closed_loop_poles : ndarray
        Eigenvalues of ``A - B K``.
    Q, R : ndarray
        The weights used.
    states : tuple of str
        Names of the states the gain multiplies.
    method : str
        How the gain was computed.
    model : LinearModel or None
        The model the gain was designed on (for :meth:`closed_loop`).
    """

    K: np.ndarray
    riccati_solution: np.ndarray
    closed_loop_poles: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    states: tuple[str, ...]
    method: str = "continuous-time ARE (scipy.linalg.solve_continuous_are)"
    meta: dict = field(default_factory=dict)
    model: LinearModel | None = None

    def __repr__(self) -> str:
        return short_repr(self, K=self.gain, closed_loop_poles=self.closed_loop_poles,
                          q=np.diag(self.Q), R=np.diag(self.R), states=self.states)

    def closed_loop(self, *, reference_states: Sequence[str] | None = None) -> LinearModel:
        """The design model with the loop closed by ``u = K (x_d - x)``.

        See :meth:`flexlab.linear.LinearModel.closed_loop` for ``reference_states``
        (``("theta",)`` gives the rotary labs' loop from the servo setpoint).
        """
        return require_model(self).closed_loop(self.K, reference_states=reference_states)

    @property
    def cost_matrix(self) -> np.ndarray:
        """Alias of :attr:`riccati_solution`."""
        return self.riccati_solution

    @property
    def gain(self) -> np.ndarray:
        """The gain as a 1-D array for single-input plants."""
        return self.K.ravel() if self.K.shape[0] == 1 else self.K

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {
            "Q": self.Q.tolist(), "R": self.R.tolist(), "K": self.gain.tolist(),
            "closed_loop_poles": poles_to_pairs(self.closed_loop_poles),
            "riccati_solution": self.riccati_solution.tolist(), "states": list(self.states),
            "method": self.method,
        }


#: Largest ratio of the largest weight to R's smallest eigenvalue that is solved reliably.
MAX_WEIGHT_SPREAD = 1e12


def diagonal_weights(q: Sequence[float], r: float | Sequence[float], n_states: int,
                     n_inputs: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Build ``Q = diag(q)`` and ``R = diag(r)`` with checks on the counts and signs.

    Raises
    ------
    DesignError
        For the wrong number of weights, a negative state weight or a non-positive
        input weight.
    """
    q = [float(v) for v in q]
    r = [float(r)] if np.isscalar(r) else [float(v) for v in r]
    if len(q) != n_states:
        raise DesignError(f"expected {n_states} state weights q1..q{n_states}, got {len(q)}: "
                          f"{','.join(f'{v:g}' for v in q)}")
    if len(r) != n_inputs:
        raise DesignError(f"expected {n_inputs} input weight(s) R, got {len(r)}")
    for i, v in enumerate(q, start=1):
        if not np.isfinite(v) or v < 0:
            raise DesignError(f"state weight q{i} must be zero or positive; got {v:g}")
    for v in r:
        if not np.isfinite(v) or v <= 0:
            raise DesignError(f"input weight R must be positive; got {v:g}")
    return np.diag(q), np.diag(r)


def _check_weights(Q: np.ndarray, R: np.ndarray, n: int, m: int) -> None:
    if Q.shape != (n, n):
        raise DesignError(f"Q must be {n}x{n}; got shape {Q.shape}")
    if R.shape != (m, m):
        raise DesignError(f"R must be {m}x{m}; got shape {R.shape}")
    for name, M in (("Q", Q), ("R", R)):
        if not np.all(np.isfinite(M)):
            raise DesignError(f"{name} must be finite")
        if not np.allclose(M, M.T, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(M).max())):
            raise DesignError(f"{name} must be symmetric")
    q_eig = np.linalg.eigvalsh(Q)
    if q_eig.min() < -1e-10 * max(1.0, np.abs(q_eig).max()):
        raise DesignError(f"Q must be positive semidefinite; its smallest eigenvalue is "
                          f"{q_eig.min():.3g}")
    r_eig = np.linalg.eigvalsh(R)
    if r_eig.min() <= 0:
        raise DesignError(f"R must be positive definite; its smallest eigenvalue is "
                          f"{r_eig.min():.3g}")
    spread = max(float(q_eig.max()), float(r_eig.max())) / float(r_eig.min())
    if spread > MAX_WEIGHT_SPREAD:
        raise DesignError(f"the weights span {spread:.3g} from R's smallest eigenvalue "
                          f"({r_eig.min():.3g}) to the largest weight; beyond "
                          f"{MAX_WEIGHT_SPREAD:g} the Riccati equation cannot be solved "
                          "reliably: bring Q and R closer (only their ratio matters)")


def _no_solution(model: LinearModel) -> str:
    return ("no stabilizing LQR solution: the weights leave an unstable or marginal mode "
            f"unobserved by the cost (give q1, the weight of {model.states[0]}, a positive "
            "value)")


def lqr(model: LinearModel | Any, *, Q, R, sample_time_s: float | None = None) -> LQRDesign:
    """Design an LQR gain for ``model``, in continuous time or at the loop's sample time.

    Parameters
    ----------
    model : LinearModel or control.StateSpace
        Continuous-time plant model (a ``StateSpace`` with ``dt == 0``).
    Q : array_like
        State weight, symmetric positive semidefinite, ``n x n``.
    R : array_like or float
        Input weight, symmetric positive definite, ``m x m``.
    sample_time_s : float, optional
        Design in discrete time instead: the exact ZOH model at this sample time and
        the cost ``sum(x'Qx + u'Ru)`` per sample (``scipy.linalg.solve_discrete_are``).
        Scaling both weights by the sample time leaves the gain unchanged, so the same
        ``Q, R`` give the continuous gain as the sample time goes to zero; the closed-loop
        poles are reported in the s-plane (``ln(z) / T``).

    Returns
    -------
    LQRDesign
        Gain, Riccati solution and closed-loop poles.

    Raises
    ------
    DesignError
        If the weights are malformed, ``(A, B)`` is not controllable, or no
        stabilizing solution exists (a state the cost cannot see is unstable).

    Examples
    --------
    >>> from flexlab.params import rotary_flexible_link_nominal
    >>> from flexlab.plants.rotary_flexible_link import linear_model
    >>> m = linear_model(rotary_flexible_link_nominal())
    >>> d = lqr(m, Q=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], R=1)
    >>> bool(all(d.closed_loop_poles.real < 0))
    True

    The same from python-control:

    >>> import control
    >>> d2 = lqr(control.ss(m.A, m.B, m.C, m.D), Q=np.eye(4), R=1)
    >>> bool(np.allclose(d2.K, d.K, rtol=1e-12))
    True
    """
    model = as_linear_model(model)
    if model.dt is not None:
        raise DesignError("lqr() designs from the continuous model (give sample_time_s for a "
                          "discrete design); pass the continuous model")
    A, B = model.A, model.B
    n, m = B.shape
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    _check_weights(Q, R, n, m)
    model.require_controllable()
    if sample_time_s is not None:
        return _discrete_lqr(model, Q, R, sample_time_s)
    try:
        S = scipy.linalg.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(_no_solution(model)) from exc
    K = np.linalg.solve(R, B.T @ S)
    poles = np.linalg.eigvals(A - B @ K)
    margin = -1e-9 * max(1.0, float(np.abs(poles).max())) if np.all(np.isfinite(poles)) else 0
    if not np.all(np.isfinite(K)) or np.any(poles.real >= margin):
        raise DesignError(_no_solution(model))
    poles = poles[np.lexsort((poles.imag, poles.real))]
    return LQRDesign(K=K, riccati_solution=S, closed_loop_poles=poles, Q=Q, R=R,
                     states=model.states, model=model)


def _discrete_lqr(model: LinearModel, Q: np.ndarray, R: np.ndarray,
                  sample_time_s: float) -> LQRDesign:
    if not (np.isfinite(sample_time_s) and sample_time_s > 0):
        raise DesignError(f"sample time must be positive; got {sample_time_s!r}")
    disc = model.discretize(float(sample_time_s))
    Ad, Bd = np.asarray(disc.A), np.asarray(disc.B)
    try:
        S = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            "no stabilizing discrete LQR solution: " + _no_solution(model)[29:]) from exc
    K = np.linalg.solve(R + Bd.T @ S @ Bd, Bd.T @ S @ Ad)
    z = np.linalg.eigvals(Ad - Bd @ K)
    if not np.all(np.isfinite(K)) or np.any(np.abs(z) >= 1.0 - 1e-12):
        raise DesignError("no stabilizing discrete LQR solution: " + _no_solution(model)[29:])
    poles = np.log(z.astype(complex)) / float(sample_time_s)
    poles = poles[np.lexsort((poles.imag, poles.real))]
    return LQRDesign(K=K, riccati_solution=S, closed_loop_poles=poles, Q=Q, R=R,
                     states=model.states, model=model,
                     method=f"discrete-time ARE at {float(sample_time_s):g} s on the exact ZOH "
                            "model (scipy.linalg.solve_discrete_are); poles ln(z)/T",
                     meta={"sample_time_s": float(sample_time_s)})
