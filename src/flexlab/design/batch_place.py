"""Pole placement for many pole sets at once, through the companion form.

:func:`~flexlab.design.place.place` places one set of poles and reports every matrix of
the workbook's derivation.  A tuner that scores hundreds of pole sets needs only the
gains: with ``T`` the controllability matrix, ``Tc`` that of the companion form and
``a`` the open-loop characteristic polynomial, ``K = (d - a) Tc T^-1`` for each desired
polynomial ``d`` (Ackermann's formula in the companion coordinates), one matrix product
for the whole batch.  Each gain is verified: the eigenvalues of ``A - B K`` must match
the requested poles.

Examples
--------
>>> from flexlab.linear import LinearModel
>>> m = LinearModel([[0, 1, 0], [0, 0, 1], [3, -1, -5]], [[0], [0], [1]],
...                 [[1, 0, 0]], [[0]], ("x1", "x2", "x3"), ("u",), ("y",))
>>> b = batch_place(m, [[-1, -2, -3], [-2, -3, -4]])
>>> b.K.round(9).tolist()
[[9.0, 10.0, 1.0], [27.0, 25.0, 4.0]]
>>> b.ok.tolist()
[True, True]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model

__all__ = ["BatchPlacement", "batch_place"]

#: Largest accepted distance of a placed pole from the requested one, relative to the
#: largest requested pole's magnitude.
POLE_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class BatchPlacement:
    """Gains of a batch of pole sets.

    Attributes
    ----------
    K : ndarray, shape (N, n)
        Gains (``u = K (x_d - x)``); NaN where a set could not be placed.
    desired, poles : ndarray, shape (N, n)
        The requested poles and the eigenvalues of ``A - B K``, each sorted by real part
        then imaginary part.
    ok : ndarray of bool, shape (N,)
        Every requested pole stable, complex ones in conjugate pairs, and placed to
        :data:`POLE_TOLERANCE`.
    """

    K: np.ndarray
    desired: np.ndarray
    poles: np.ndarray
    ok: np.ndarray


def _sorted(p: np.ndarray) -> np.ndarray:
    order = np.lexsort((p.imag, p.real), axis=-1)
    return np.take_along_axis(p, order, axis=-1)


def _polynomials(poles: np.ndarray) -> np.ndarray:
    """``(N, n + 1)`` monic characteristic polynomials (highest power first), real part."""
    N, n = poles.shape
    c = np.zeros((N, n + 1), dtype=complex)
    c[:, 0] = 1.0
    for j in range(n):  # multiply by (s - p_j)
        c[:, 1:j + 2] = c[:, 1:j + 2] - poles[:, j:j + 1] * c[:, 0:j + 1]
    return c.real


def batch_place(model: LinearModel | Any, poles) -> BatchPlacement:
    """Place each row of ``poles`` on a single-input continuous model.

    Parameters
    ----------
    model : LinearModel or control.StateSpace
        Continuous-time, single-input and controllable.
    poles : array_like, shape (N, n)
        The requested closed-loop poles of each design (complex ones in conjugate pairs).

    Returns
    -------
    BatchPlacement
        A failed row (a pole not in the open left half-plane, a complex pole without its
        conjugate, a gain that does not place them) has ``ok`` False and NaN gains.

    Raises
    ------
    DesignError
        For a discrete or multi-input model, an uncontrollable one, or a pole array of
        the wrong shape.
    """
    model = as_linear_model(model)
    if model.dt is not None:
        raise DesignError("batch_place() designs continuous-time gains; pass the continuous "
                          "model")
    A, B = np.asarray(model.A, float), np.asarray(model.B, float)
    n, m = B.shape
    if m != 1:
        raise DesignError(f"the companion form needs a single input; the model has {m}")
    P = np.atleast_2d(np.asarray(poles, dtype=complex))
    if P.ndim != 2 or P.shape[1] != n:
        raise DesignError(f"the model has {n} states, so give {n} poles per design; got "
                          f"shape {np.shape(poles)}")
    model.require_controllable()
    T = model.controllability_matrix()
    a = np.real(np.poly(A))
    Ac = np.zeros((n, n))
    Ac[:-1, 1:] = np.eye(n - 1)
    Ac[-1, :] = -a[:0:-1]
    Bc = np.zeros((n, 1))
    Bc[-1, 0] = 1.0
    blocks = [Bc]
    for _ in range(n - 1):
        blocks.append(Ac @ blocks[-1])
    W = np.hstack(blocks) @ np.linalg.inv(T)
    finite = np.all(np.isfinite(P), axis=1)
    Pf = np.where(finite[:, None], P, -1.0)
    d = _polynomials(Pf)
    K = (d[:, :0:-1] - a[:0:-1]) @ W
    desired = _sorted(Pf)
    placed = _sorted(np.linalg.eigvals(A[None] - B[None] @ K[:, None, :]))
    scale = np.maximum(1.0, np.abs(desired).max(axis=1))
    conj = np.all(np.abs(_sorted(np.conj(Pf)) - desired) <= 1e-9 * scale[:, None], axis=1)
    # every requested pole has a placed one next to it, and the other way round
    gap = np.abs(placed[:, :, None] - desired[:, None, :])
    close = np.maximum(gap.min(axis=1).max(axis=1), gap.min(axis=2).max(axis=1)) \
        <= POLE_TOLERANCE * scale
    ok = finite & conj & np.all(Pf.real < 0, axis=1) & close
    return BatchPlacement(K=np.where(ok[:, None], K, np.nan), desired=desired, poles=placed,
                          ok=ok)
