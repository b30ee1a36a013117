"""A linear model (exact zero-order hold) with a controller form in the loop, compiled.

The plant of :class:`flexlab.rigs.model_rig.LinearModelRig`: ``x[k+1] = Ad x[k] + Bd
sat(u[k])``, readings ``C x[k]``.  :func:`model_run` records one experiment;
:func:`model_batch` runs many (plant, controller) pairs on the cores and accumulates the
step metrics of a tracking run (what the tuners score).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexlab.sim.form_kernels import control_step, metrics_close
from flexlab.sim.jit import jit, prange

__all__ = ["ModelPlant", "model_batch", "model_run"]


class ModelPlant(NamedTuple):
    """``V`` discrete plants of one size (leading axis)."""

    Ad: np.ndarray  # (V, n, n)
    Bd: np.ndarray  # (V, n)
    C: np.ndarray  # (V, ny, n)


@jit()
def _model_one(P, F, M, v, c, x, n, limit, rec, rec_y, rec_u, rec_a, rec_s, mout, run, res
               ):  # pragma: no cover - compiled
    nx, ny = P.Ad.shape[1], P.C.shape[1]
    p, m = F.pos.shape[0], F.A.shape[1]
    yr = np.empty(ny)
    y = np.empty(p)
    zero = np.zeros(p)
    z = np.empty(m)
    zn = np.empty(m)
    xn = np.empty(nx)
    acc = np.zeros(7)
    state = np.full(1, -1, dtype=np.int64)
    done, stop, kind = n, -1, 0
    for k in range(n):
        for i in range(ny):
            a = 0.0
            for j in range(nx):
                a += P.C[v, i, j] * x[j]
            yr[i] = a
        ap, kind = control_step(F, M, c, k, yr, limit, rec, rec_y, rec_u, rec_a, rec_s, y, zero,
                                z, zn, acc, state, mout, run)
        if kind:
            done, stop = k + 1, k
            break
        for i in range(nx):
            a = 0.0
            for j in range(nx):
                a += P.Ad[v, i, j] * x[j]
            xn[i] = a + P.Bd[v, i] * ap
        for i in range(nx):
            x[i] = xn[i]
    metrics_close(acc, state, mout, run)
    res[run, 0], res[run, 1], res[run, 2] = done, stop, kind


@jit()
def model_run(P, F, M, x, n, limit, rec_y, rec_u, rec_a, rec_s, mout, res
              ):  # pragma: no cover - compiled
    """One recorded experiment (plant 0, controller 0); ``limit`` is ``(ny + 1,)``: the
    readings' limits and, last, the voltage clip.  See :func:`twin_link.link_run`."""
    _model_one(P, F, M, 0, 0, x, n, limit, True, rec_y, rec_u, rec_a, rec_s, mout, 0, res)


@jit(parallel=True)
def model_batch(P, F, M, x0, variant, controller, n, limit, mout, res
                ):  # pragma: no cover - compiled
    """Runs (``variant[r]``, ``controller[r]``) on the cores, metrics only."""
    dummy2 = np.zeros((1, 1))
    dummy1 = np.zeros(1)
    for r in prange(variant.shape[0]):
        v = variant[r]
        x = x0[v].copy()
        _model_one(P, F, M, v, controller[r], x, n, limit, False, dummy2, dummy1, dummy1,
                   dummy2, mout, r, res)
