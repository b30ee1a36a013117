"""The compiled twin of the linear flexible joint, with a controller form in the loop.

The same model as :class:`flexlab.rigs.virtual_linear.VirtualLinearFlexibleJointRig`,
operation for operation: the two carts' linear part propagated exactly over substeps,
Karnopp stick-slip friction on both carts, the track's end stops, a force pulse on the
load cart, the clamped free response of the load cart, the encoders with their edge
phases; the loop's clip, limits and stop rules as in
:func:`flexlab.rigs.loop.run_experiment`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexlab.sim.form_kernels import LoopRecords, loop_close, loop_scratch, loop_stops, no_records
from flexlab.sim.jit import jit, prange

__all__ = ["LinearExperiment", "LinearPlant", "linear_batch", "linear_run"]


class LinearPlant(NamedTuple):
    """The arrays of ``V`` twin variants (leading axis) with one sample time."""

    Ad: np.ndarray  # (V, 4, 4) one substep
    Bd: np.ndarray  # (V, 4, 3) inputs: voltage, force on the motor cart, on the load cart
    A2d: np.ndarray  # (V, 2, 2) the load cart alone
    B2d: np.ndarray  # (V, 2)
    Ks: np.ndarray
    Beq2: np.ndarray
    Fc1: np.ndarray
    Fc2: np.ndarray
    force_per_volt: np.ndarray
    motor_damping: np.ndarray  # Beq + back-emf damping
    end_stop_m: np.ndarray
    vtol1: np.ndarray
    vtol2: np.ndarray
    phase_c: np.ndarray
    phase_2: np.ndarray
    substeps: int
    encoder_step: float


class LinearExperiment(NamedTuple):
    """What ``prepare`` set up: the free response and its release, the force pulse."""

    free: bool
    release_sample: int
    force_N: float
    force_start_s: float
    force_stop_s: float
    sample_time_s: float
    first_sample: int


@jit()
def _friction(speed, applied, coulomb, v_tol):  # pragma: no cover - compiled
    if abs(speed) < v_tol:
        if abs(applied) <= coulomb:
            return -applied, True
        return -math.copysign(coulomb, applied), False
    return -math.copysign(coulomb, speed), False


@jit()
def linear_advance(P, v, E, k, x, applied, xn, hits):  # pragma: no cover - compiled
    """One sample from sample ``k`` with ``applied`` volts; ``hits[i]`` the first substep
    (``k * substeps + j``) cart ``i`` reached an end stop (-1: not yet)."""
    if E.free:
        if k >= E.release_sample:
            s0, s1 = x[1], x[3]
            for _ in range(P.substeps):
                f2, stuck = _friction(s1, -P.Ks[v] * s0 - P.Beq2[v] * s1, P.Fc2[v], P.vtol2[v])
                if stuck:
                    s1 = 0.0
                else:
                    n0 = P.A2d[v, 0, 0] * s0 + P.A2d[v, 0, 1] * s1 + P.B2d[v, 0] * f2
                    n1 = P.A2d[v, 1, 0] * s0 + P.A2d[v, 1, 1] * s1 + P.B2d[v, 1] * f2
                    s0, s1 = n0, n1
            x[1], x[3] = s0, s1
        return
    t = k * E.sample_time_s
    dist = E.force_N if (E.force_N != 0.0 and E.force_start_s <= t < E.force_stop_s) else 0.0
    stop = P.end_stop_m[v]
    g, c1 = P.force_per_volt[v], P.motor_damping[v]
    for j_sub in range(P.substeps):
        spring = P.Ks[v] * (x[1] - x[0])
        f1, st1 = _friction(x[2], g * applied - c1 * x[2] + spring, P.Fc1[v], P.vtol1[v])
        f2, st2 = _friction(x[3], dist - P.Beq2[v] * x[3] - spring, P.Fc2[v], P.vtol2[v])
        u1, u2 = f1, f2 + dist
        for i in range(4):
            acc = 0.0
            for j in range(4):
                acc += P.Ad[v, i, j] * x[j]
            xn[i] = acc + (P.Bd[v, i, 0] * applied + P.Bd[v, i, 1] * u1 + P.Bd[v, i, 2] * u2)
        if st1:
            xn[0], xn[2] = x[0], 0.0
        if st2:
            xn[1], xn[3] = x[1], 0.0
        for i in range(4):
            x[i] = xn[i]
        for i in range(2):
            if abs(x[i]) > stop:
                x[i] = math.copysign(stop, x[i])
                if x[i + 2] * x[i] > 0:
                    x[i + 2] = 0.0
                if hits[i] < 0:
                    hits[i] = k * P.substeps + j_sub


@jit()
def linear_sense(P, v, x, out):  # pragma: no cover - compiled
    """Both encoder readings (m) into ``out[0:2]``."""
    xc, x2 = x[0], x[1]
    if not (np.isfinite(xc) and np.isfinite(x2)):
        out[0] = np.nan
        out[1] = np.nan
        return
    q = P.encoder_step
    pc, p2 = P.phase_c[v], P.phase_2[v]
    out[0] = (np.floor(xc / q + pc) - np.floor(pc)) * q
    out[1] = (np.floor(x2 / q + p2) - np.floor(p2)) * q


@jit()
def _linear_one(P, E, F, M, v, c, x, n, limit, R, mout, run, res, hits
                ):  # pragma: no cover - compiled
    S = loop_scratch(F, 2, n, run, res)
    xn = np.empty(4)
    for k in range(n):
        linear_sense(P, v, x, S.yr)
        if loop_stops(F, M, c, k, S, limit, R, mout, run, res):
            break
        linear_advance(P, v, E, E.first_sample + k, x, S.applied[0], xn, hits)
    loop_close(S, mout, run)


@jit()
def linear_run(P, E, F, M, x, n, limit, rec_y, rec_u, rec_a, rec_s, mout, res, hits
               ):  # pragma: no cover - compiled
    """One recorded experiment (variant 0, controller 0); see :func:`twin_link.link_run`."""
    _linear_one(P, E, F, M, 0, 0, x, n, limit, LoopRecords(True, rec_y, rec_u, rec_a, rec_s),
                mout, 0, res, hits)


@jit(parallel=True)
def linear_batch(P, E, F, M, x0, variant, controller, n, limit, mout, res
                 ):  # pragma: no cover - compiled
    """Runs (``variant[r]``, ``controller[r]``) on the cores, metrics only."""
    for r in prange(variant.shape[0]):
        R = no_records()  # made per run: a parallel loop takes no tuple in from outside
        _linear_one(P, E, F, M, variant[r], controller[r], x0[variant[r]].copy(), n, limit, R,
                    mout, r, res, np.full(2, -1, dtype=np.int64))
