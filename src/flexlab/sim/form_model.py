"""A linear model (exact zero-order hold) with a controller form in the loop, compiled.

The plant of :class:`flexlab.rigs.model_rig.LinearModelRig`: ``x[k+1] = Ad x[k] + Bd
sat(u[k])``, readings ``C x[k]``.  :func:`model_run` records one experiment;
:func:`model_batch` runs many (plant, controller) pairs on the cores and accumulates the
step metrics of a tracking run (what the tuners score).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexlab.sim.form_kernels import LoopRecords, loop_close, loop_scratch, loop_stops, no_records
from flexlab.sim.jit import jit, prange

__all__ = ["ModelPlant", "model_batch", "model_run"]


class ModelPlant(NamedTuple):
    """``V`` discrete plants of one size (leading axis)."""

    Ad: np.ndarray  # (V, n, n)
    Bd: np.ndarray  # (V, n)
    C: np.ndarray  # (V, ny, n)


@jit()
def _model_one(P, F, M, v, c, x, n, limit, R, mout, run, res):  # pragma: no cover - compiled
    nx, ny = P.Ad.shape[1], P.C.shape[1]
    S = loop_scratch(F, ny, n, run, res)
    xn = np.empty(nx)
    for k in range(n):
        for i in range(ny):
            a = 0.0
            for j in range(nx):
                a += P.C[v, i, j] * x[j]
            S.yr[i] = a
        if loop_stops(F, M, c, k, S, limit, R, mout, run, res):
            break
        for i in range(nx):
            a = 0.0
            for j in range(nx):
                a += P.Ad[v, i, j] * x[j]
            xn[i] = a + P.Bd[v, i] * S.applied[0]
        x[:] = xn
    loop_close(S, mout, run)


@jit()
def model_run(P, F, M, x, n, limit, rec_y, rec_u, rec_a, rec_s, mout, res
              ):  # pragma: no cover - compiled
    """One recorded experiment (plant 0, controller 0); ``limit`` is ``(ny + 1,)``: the
    readings' limits and, last, the voltage clip.  See :func:`twin_link.link_run`."""
    _model_one(P, F, M, 0, 0, x, n, limit, LoopRecords(True, rec_y, rec_u, rec_a, rec_s), mout,
               0, res)


@jit(parallel=True)
def model_batch(P, F, M, x0, variant, controller, n, limit, mout, res
                ):  # pragma: no cover - compiled
    """Runs (``variant[r]``, ``controller[r]``) on the cores, metrics only."""
    for r in prange(variant.shape[0]):
        R = no_records()  # made per run: a parallel loop takes no tuple in from outside
        _model_one(P, F, M, variant[r], controller[r], x0[variant[r]].copy(), n, limit, R, mout,
                   r, res)
