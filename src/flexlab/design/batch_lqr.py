"""LQR gains for many weights at once, from the stable eigenvectors of the Hamiltonian.

For ``x' = Ax + Bu`` and ``J = integral(x'Qx + u'Ru) dt`` the Hamiltonian matrix

    H = [[A, -B R^-1 B'], [-Q, -A']]

has ``n`` eigenvalues in the open left half-plane when a stabilizing solution of the
Riccati equation exists; with ``[X1; X2]`` their eigenvectors, ``S = X2 X1^-1`` and
``K = R^-1 B' S``.  numpy's ``eig`` works on a stack of matrices, so a batch of weights
costs one LAPACK call per matrix and no Python loop.  Each solution is verified:
exactly ``n`` stable eigenvalues, ``X1`` well conditioned, ``S`` symmetric, ``A - B K``
stable and the Riccati residual small relative to the size of its terms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model

#: Largest accepted relative Riccati residual.
RESIDUAL_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class BatchLQR:
    """Gains of a batch of weights.

    Attributes
    ----------
    K : ndarray, shape (N, m, n)
        Gains (``u = K (x_d - x)``); NaN where a design failed.
    S : ndarray, shape (N, n, n)
        Riccati solutions.
    poles : ndarray, shape (N, n)
        Closed-loop poles (eigenvalues of ``A - B K``), sorted by real part.
    residual : ndarray, shape (N,)
        ``|A'S + SA - S B R^-1 B' S + Q| / (|A'S| + |SA| + |S B R^-1 B' S| + |Q|)``
        (Frobenius norms).
    ok : ndarray of bool, shape (N,)
        The design is stabilizing and its residual is below :data:`RESIDUAL_TOLERANCE`.
    model : LinearModel or None
        The model the gains were designed on (for :meth:`closed_loop`).
    """

    K: np.ndarray
    S: np.ndarray
    poles: np.ndarray
    residual: np.ndarray
    ok: np.ndarray
    model: LinearModel | None = None

    def __repr__(self) -> str:
        return short_repr(self, n_designs=int(self.ok.size), n_ok=int(np.sum(self.ok)),
                          max_residual=float(np.nanmax(self.residual)) if self.residual.size
                          else float("nan"))

    def closed_loop(self, i: int, *, reference_states=None) -> LinearModel:
        """The loop closed by design ``i`` (see :meth:`LinearModel.closed_loop`).

        Raises
        ------
        DesignError
            When design ``i`` failed or the batch does not know its model.
        """
        if self.model is None:
            raise DesignError("this BatchLQR does not know its model")
        if not self.ok[i]:
            raise DesignError(f"design #{i} failed (relative Riccati residual "
                              f"{self.residual[i]:.3g}); it has no closed loop")
        return self.model.closed_loop(self.K[i], reference_states=reference_states)

    def to_frame(self):
        """One row per weight set: the gains ``K_<state>``, ``ok`` and ``residual`` (pandas).

        The column names use the model's state names when known (``K1..Kn`` otherwise);
        multi-input gains are flattened row by row.
        """
        flat = self.K.reshape(self.K.shape[0], -1)
        if self.model is not None and self.K.shape[1] == 1:
            names = [f"K_{s}" for s in self.model.states]
        else:
            names = [f"K{j + 1}" for j in range(flat.shape[1])]
        cols = {name: flat[:, j] for j, name in enumerate(names)}
        cols.update(ok=self.ok, residual=self.residual,
                    slowest_pole_real=self.poles.real.max(axis=1))
        return frame(cols)

    @property
    def gains(self) -> np.ndarray:
        """``(N, n)`` gains of single-input plants."""
        return self.K[:, 0, :] if self.K.shape[1] == 1 else self.K

    def require_all(self) -> None:
        """Raise :class:`DesignError` naming the first weight set that failed."""
        bad = np.nonzero(~self.ok)[0]
        if bad.size:
            i = int(bad[0])
            raise DesignError(f"{bad.size} of {self.ok.size} LQR designs failed (first: #{i}, "
                              f"relative Riccati residual {self.residual[i]:.3g}); a weight set "
                              "leaves an unstable mode unseen by the cost (give q1 a positive "
                              "value)")


def _as_stack(W, N: int, k: int, name: str) -> np.ndarray:
    """``(N, k)`` diagonals or ``(N, k, k)`` matrices as an ``(N, k, k)`` stack."""
    W = np.asarray(W, dtype=float)
    if W.ndim == 2 and W.shape == (N, k):
        return np.einsum("ij,jk->ijk", W, np.eye(k))
    if W.ndim == 3 and W.shape == (N, k, k):
        return W
    raise DesignError(f"{name} must be {N} diagonals of {k} ({N}, {k}) or {N} matrices "
                      f"({N}, {k}, {k}); got shape {W.shape}")


def batch_lqr(model: LinearModel | Any, *, Q, R) -> BatchLQR:
    """LQR gains of ``model`` for a batch of weights.

    Parameters
    ----------
    model : LinearModel or control.StateSpace
        Continuous-time plant (``n`` states, ``m`` inputs; ``dt == 0`` for a ``StateSpace``).
    Q : array_like
        ``(N, n)`` diagonals (one row per design) or ``(N, n, n)`` matrices.
    R : array_like
        One scalar for all, ``(N,)`` (single input) or ``(N, m)`` diagonals, or
        ``(N, m, m)`` matrices.

    Returns
    -------
    BatchLQR
        Gains, Riccati solutions, closed-loop poles, residuals and an ``ok`` flag per
        weight set.  Failed sets have NaN gains; :meth:`BatchLQR.require_all` raises.

    Raises
    ------
    DesignError
        For malformed or negative weights, or a discrete model.
    """
    model = as_linear_model(model)
    if model.dt is not None:
        raise DesignError("batch_lqr() designs continuous-time gains; pass the continuous model")
    A, B = model.A, model.B
    n, m = B.shape
    Qa = np.asarray(Q, dtype=float)
    if Qa.ndim not in (2, 3):
        raise DesignError(f"Q must be (N, {n}) diagonals or (N, {n}, {n}) matrices; got shape "
                          f"{Qa.shape}")
    N = Qa.shape[0]
    Qs = _as_stack(Qa, N, n, "Q")
    Ra = np.asarray(R, dtype=float)
    if Ra.ndim == 0:
        Ra = np.full((N, m), float(Ra))
    elif Ra.ndim == 1 and m == 1 and Ra.shape == (N,):
        Ra = Ra[:, None]
    Rs = _as_stack(Ra, N, m, "R")
    if not (np.all(np.isfinite(Qs)) and np.all(np.isfinite(Rs))):
        raise DesignError("the weights must be finite")
    if np.any(np.linalg.eigvalsh(Qs) < -1e-10 * np.maximum(1.0, np.abs(Qs).max())):
        raise DesignError("every Q must be positive semidefinite (state weights >= 0)")
    if np.any(np.linalg.eigvalsh(Rs) <= 0):
        raise DesignError("every R must be positive definite (input weight > 0)")
    Rinv_Bt = np.linalg.solve(Rs, np.broadcast_to(B.T, (N, m, n)))  # (N, m, n)
    G = B @ Rinv_Bt  # (N, n, n): B R^-1 B'
    H = np.empty((N, 2 * n, 2 * n))
    H[:, :n, :n] = A
    H[:, :n, n:] = -G
    H[:, n:, :n] = -Qs
    H[:, n:, n:] = -A.T
    w, V = np.linalg.eig(H)
    order = np.argsort(w.real, axis=1)[:, :n]
    n_stable = np.sum(w.real < 0, axis=1)
    Vs = np.take_along_axis(V, order[:, None, :], axis=2)  # (N, 2n, n)
    X1, X2 = Vs[:, :n, :], Vs[:, n:, :]
    cond_ok = np.linalg.cond(X1) < 1e12
    X1 = np.where(cond_ok[:, None, None], X1, np.eye(n))
    # S = X2 X1^-1  <=>  X1' S' = X2'
    S = np.linalg.solve(np.swapaxes(X1, 1, 2), np.swapaxes(X2, 1, 2))
    S = np.swapaxes(S, 1, 2)
    imag = np.abs(S.imag).max(axis=(1, 2))
    S = S.real
    S = 0.5 * (S + np.swapaxes(S, 1, 2))
    K = Rinv_Bt @ S  # (N, m, n)
    AtS = A.T @ S
    SA = S @ A
    SGS = S @ G @ S
    res = AtS + SA - SGS + Qs
    scale = (np.linalg.norm(AtS, axis=(1, 2)) + np.linalg.norm(SA, axis=(1, 2))
             + np.linalg.norm(SGS, axis=(1, 2)) + np.linalg.norm(Qs, axis=(1, 2)))
    residual = np.linalg.norm(res, axis=(1, 2)) / np.where(scale > 0, scale, 1.0)
    poles = np.linalg.eigvals(A - B @ K)
    poles = np.take_along_axis(poles, np.argsort(poles.real, axis=1), axis=1)
    pmax = np.abs(poles).max(axis=1)
    stable = np.all(poles.real < -1e-9 * np.maximum(1.0, pmax)[:, None], axis=1)
    ok = ((n_stable == n) & cond_ok & stable & (residual < RESIDUAL_TOLERANCE)
          & (imag < 1e-8 * np.maximum(1.0, np.abs(S).max(axis=(1, 2)))))
    K = np.where(ok[:, None, None], K, np.nan)
    return BatchLQR(K=K, S=S, poles=poles, residual=residual, ok=ok, model=model)


def hamiltonian_lqr(A, B, q, r) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """One single-input LQR gain with diagonal weights, with as little overhead as possible.

    The same method and the same checks as :func:`batch_lqr` (``n`` stable eigenvalues of
    the Hamiltonian, a well-conditioned eigenvector basis, relative Riccati residual below
    :data:`RESIDUAL_TOLERANCE`; the closed-loop poles are the stable eigenvalues), for
    interactive tuning where one gain is wanted at a time.

    Parameters
    ----------
    A, B : ndarray
        ``(n, n)`` and ``(n, 1)`` continuous-time matrices.
    q : sequence of float
        Diagonal of ``Q`` (>= 0).
    r : float
        ``R`` (> 0).

    Returns
    -------
    K, S, poles, residual
        The gain ``(n,)``, the Riccati solution, the closed-loop poles and the relative
        residual.

    Raises
    ------
    DesignError
        For negative weights or when the solution fails a check.
    """
    q = np.asarray(q, dtype=float)
    n = A.shape[0]
    if q.shape != (n,) or not np.all(q >= 0) or not (np.isfinite(r) and r > 0):
        raise DesignError(f"need {n} state weights >= 0 and R > 0; got q={q.tolist()}, R={r}")
    b = B[:, 0]
    G = np.outer(b, b) / r
    H = np.empty((2 * n, 2 * n))
    H[:n, :n] = A
    H[:n, n:] = -G
    H[n:, :n] = -np.diag(q)
    H[n:, n:] = -A.T
    w, V = np.linalg.eig(H)
    stable = w.real < 0
    if int(stable.sum()) != n:
        raise DesignError("no stabilizing LQR solution: the weights leave an unstable or "
                          "marginal mode unobserved by the cost (give q1 a positive value)")
    X = V[:, stable]
    X1, X2 = X[:n], X[n:]
    try:
        S = np.linalg.solve(X1.T, X2.T).T.real
    except np.linalg.LinAlgError:
        raise DesignError("no stabilizing LQR solution: singular eigenvector basis") from None
    S = 0.5 * (S + S.T)
    K = (b @ S) / r
    AtS = A.T @ S
    SGS = S @ G @ S
    res = AtS + AtS.T - SGS
    res[np.diag_indices(n)] += q
    scale = 2 * np.sqrt(np.sum(AtS * AtS)) + np.sqrt(np.sum(SGS * SGS)) + np.sqrt(np.sum(q * q))
    residual = float(np.sqrt(np.sum(res * res)) / scale) if scale > 0 else 0.0
    if not residual < RESIDUAL_TOLERANCE:
        raise DesignError(f"the LQR solution failed its check (relative Riccati residual "
                          f"{residual:.3g})")
    poles = w[stable]
    return K, S, poles[np.argsort(poles.real)], residual
