"""The compiled twin of the rotary flexible joint, with a controller form in the loop.

The same model as :class:`flexlab.rigs.virtual_joint.VirtualFlexibleJointRig`, operation
for operation: two preloaded extension springs with the exact geometry (slack allowed),
viscous and ``tanh``-smoothed Coulomb friction on the load gear and across the joint,
classical Runge-Kutta over the substeps, two quantized encoders with their edge
phases; the loop's clip, limits and stop rules as in
:func:`flexlab.rigs.loop.run_experiment`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexlab.sim.form_kernels import LoopRecords, loop_close, loop_scratch, loop_stops, no_records
from flexlab.sim.jit import jit, prange
from flexlab.sim.twin_formulas import spring_pair_torque

__all__ = ["JointPlant", "joint_batch", "joint_run"]


class JointPlant(NamedTuple):
    """The arrays of ``V`` twin variants (leading axis) with one sample time."""

    torque_per_volt: np.ndarray
    servo_damping: np.ndarray
    coulomb: np.ndarray
    arm_coulomb: np.ndarray
    inv_eps: np.ndarray
    B: np.ndarray
    Jeq: np.ndarray
    Jarm: np.ndarray
    k1: np.ndarray
    k2: np.ndarray
    r: np.ndarray
    d: np.ndarray
    l0: np.ndarray
    rest: np.ndarray
    phase_theta: np.ndarray
    phase_alpha: np.ndarray
    substep_s: float
    substeps: int
    encoder_step: float


_spring_pair_torque = jit()(spring_pair_torque)


@jit()
def joint_spring_torque(P, v, alpha):  # pragma: no cover - compiled
    """Torque of the two springs at deflection ``alpha`` (as ``spring_torque``)."""
    return _spring_pair_torque(P.k1[v], P.k2[v], P.r[v], P.d[v], P.l0[v], alpha)


@jit()
def _derivative(P, v, th_d, al, al_d, tau_v):  # pragma: no cover - compiled
    inv_eps = P.inv_eps[v]
    q1 = (tau_v - P.servo_damping[v] * th_d - P.coulomb[v] * math.tanh(th_d * inv_eps))
    q2 = (joint_spring_torque(P, v, al) - P.B[v] * al_d
          - P.arm_coulomb[v] * math.tanh(al_d * inv_eps))
    jeq = P.Jeq[v]
    return (q1 - q2) / jeq, -q1 / jeq + q2 * (1.0 / jeq + 1.0 / P.Jarm[v])


@jit()
def joint_advance(P, v, x, applied):  # pragma: no cover - compiled
    """One sample of RK4 substeps with ``applied`` volts held."""
    tau_v = P.torque_per_volt[v] * applied
    th, al, thd, ald = x[0], x[1], x[2], x[3]
    if not np.isfinite(tau_v):
        for i in range(4):
            x[i] = np.nan
        return
    h = P.substep_s
    for _ in range(P.substeps):
        a1, b1 = _derivative(P, v, thd, al, ald, tau_v)
        a2, b2 = _derivative(P, v, thd + 0.5 * h * a1, al + 0.5 * h * ald, ald + 0.5 * h * b1,
                             tau_v)
        a3, b3 = _derivative(P, v, thd + 0.5 * h * a2, al + 0.5 * h * (ald + 0.5 * h * b1),
                             ald + 0.5 * h * b2, tau_v)
        a4, b4 = _derivative(P, v, thd + h * a3, al + h * (ald + 0.5 * h * b2), ald + h * b3,
                             tau_v)
        th += h * (thd + h * (a1 + a2 + a3) / 6.0)
        al += h * (ald + h * (b1 + b2 + b3) / 6.0)
        thd += h * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0
        ald += h * (b1 + 2 * b2 + 2 * b3 + b4) / 6.0
    x[0], x[1], x[2], x[3] = th, al, thd, ald


@jit()
def joint_sense(P, v, x, out):  # pragma: no cover - compiled
    """Both encoder readings of state ``x`` (``alpha`` from rest) into ``out[0:2]``."""
    th, al = x[0], x[1] - P.rest[v]
    if not (np.isfinite(th) and np.isfinite(al)):
        out[0] = np.nan
        out[1] = np.nan
        return
    q = P.encoder_step
    out[0] = np.floor(th / q + P.phase_theta[v]) * q
    out[1] = np.floor(al / q + P.phase_alpha[v]) * q


@jit()
def _joint_one(P, F, M, v, c, x, n, limit, R, mout, run, res):  # pragma: no cover - compiled
    S = loop_scratch(F, 2, n, run, res)
    for k in range(n):
        joint_sense(P, v, x, S.yr)
        if loop_stops(F, M, c, k, S, limit, R, mout, run, res):
            break
        joint_advance(P, v, x, S.applied[0])
    loop_close(S, mout, run)


@jit()
def joint_run(P, F, M, x, n, limit, rec_y, rec_u, rec_a, rec_s, mout, res
              ):  # pragma: no cover - compiled
    """One recorded experiment (variant 0, controller 0); see :func:`twin_link.link_run`."""
    _joint_one(P, F, M, 0, 0, x, n, limit, LoopRecords(True, rec_y, rec_u, rec_a, rec_s), mout,
               0, res)


@jit(parallel=True)
def joint_batch(P, F, M, x0, variant, controller, n, limit, mout, res
                ):  # pragma: no cover - compiled
    """Runs (``variant[r]``, ``controller[r]``) on the cores, metrics only."""
    for r in prange(variant.shape[0]):
        R = no_records()  # made per run: a parallel loop takes no tuple in from outside
        _joint_one(P, F, M, variant[r], controller[r], x0[variant[r]].copy(), n, limit, R, mout,
                   r, res)
