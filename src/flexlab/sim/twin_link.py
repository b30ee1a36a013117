"""The compiled twin of the rotary flexible link, with a controller form in the loop.

The same model as :class:`flexlab.rigs.virtual_link.VirtualFlexibleLinkRig`, step for
step: the hub and the assumed link modes propagated exactly over substeps with the
Coulomb torque (``tanh``-smoothed) held per substep, the hub held for a free
oscillation (bent by hand along a cosine ramp, then released), the encoder
quantization with its edge phase, the gauge's calibration weights, gain error,
offset, white noise (drawn by the Python twin from its own generator, in its order)
and 16-bit ADC; the loop's clip, limits and stop rules as in
:func:`flexlab.rigs.loop.run_experiment`.

:func:`link_run` runs one experiment and records it; :func:`link_batch` runs many
(twin variant, controller) pairs on both cores and accumulates the step metrics of a
tracking run instead of recording.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexlab.sim.form_kernels import (
    LoopRecords,
    control_step,
    loop_close,
    loop_scratch,
    loop_stops,
    metrics_close,
)
from flexlab.sim.jit import jit, prange
from flexlab.sim.twin_formulas import smooth_ramp

__all__ = ["LinkExperiment", "LinkPlant", "link_batch", "link_run"]


class LinkPlant(NamedTuple):
    """The arrays of ``V`` twin variants (leading axis) of one size and sample time."""

    S: np.ndarray  # (V, nx + Ns, nx): free response and substep hub speeds
    G: np.ndarray  # (V, nx, Ns): effect of each substep's torque
    gsum: np.ndarray  # (V, nx)
    e: np.ndarray  # (V, Ns): speed response to a substep's torque, by lag
    torque_per_volt: np.ndarray  # (V,)
    coulomb: np.ndarray  # (V,)
    inv_eps: np.ndarray  # (V,)
    gauge_weights: np.ndarray  # (V, n)
    gauge_gain: np.ndarray  # (V,)
    gauge_offset: np.ndarray  # (V,)
    gauge_noise_V: np.ndarray  # (V,)
    encoder_phase: np.ndarray  # (V,)
    Ad_clamped: np.ndarray  # (V, nx, nx)
    eta_release: np.ndarray  # (V, n): the hand-held shape at release
    encoder_step: float
    adc_lsb: float
    adc_codes: float
    adc_range_V: float
    gauge_rad_per_V: float


class LinkExperiment(NamedTuple):
    """What ``prepare`` set up: the hub held (free oscillation) and its timing, the noise."""

    clamped: bool
    release_sample: int
    ramp_time_s: float
    sample_time_s: float
    noise: bool
    first_sample: int  # the rig's sample counter at the start (0 after prepare)


_ramp = jit()(smooth_ramp)


@jit()
def link_sense(P, v, x, noise_value, noise_on, out):  # pragma: no cover - compiled
    """Encoder and gauge readings of state ``x`` into ``out[0:2]``."""
    n = P.gauge_weights.shape[1]
    theta = x[0]
    alpha = 0.0
    for i in range(n):
        alpha += P.gauge_weights[v, i] * x[1 + i]
    if not (np.isfinite(theta) and np.isfinite(alpha)):
        out[0] = np.nan
        out[1] = np.nan
        return
    q = P.encoder_step
    counts = np.floor(theta / q + P.encoder_phase[v])
    volts = (P.gauge_gain[v] * alpha + P.gauge_offset[v]) / P.gauge_rad_per_V
    if noise_on:
        volts += P.gauge_noise_V[v] * noise_value
    code = min(max(np.rint((volts + P.adc_range_V) / P.adc_lsb), 0.0), P.adc_codes)
    out[0] = counts * q
    out[1] = (code * P.adc_lsb - P.adc_range_V) * P.gauge_rad_per_V


@jit()
def link_hold(P, v, E, k, x):  # pragma: no cover - compiled
    """The hand-held shape at sample ``k`` (before the release)."""
    s, sdot = _ramp(k * E.sample_time_s, E.ramp_time_s)
    n = P.eta_release.shape[1]
    nq = n + 1
    for i in range(x.shape[0]):
        x[i] = 0.0
    for i in range(n):
        x[1 + i] = s * P.eta_release[v, i]
        x[nq + 1 + i] = sdot * P.eta_release[v, i]


@jit()
def link_advance(P, v, E, k_next, x, applied, work, torques):  # pragma: no cover - compiled
    """One sample with ``applied`` volts held; ``k_next`` is the sample reached."""
    nx = x.shape[0]
    if E.clamped:
        if k_next <= E.release_sample:
            link_hold(P, v, E, k_next, x)
            return
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += P.Ad_clamped[v, i, j] * x[j]
            work[i] = acc
        for i in range(nx):
            x[i] = work[i]
        return
    tau_v = P.torque_per_volt[v] * applied
    tc = P.coulomb[v]
    if tc == 0.0:
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += P.S[v, i, j] * x[j]
            work[i] = acc + P.gsum[v, i] * tau_v
        for i in range(nx):
            x[i] = work[i]
        return
    ns = P.e.shape[1]
    for i in range(nx + ns):
        acc = 0.0
        for j in range(nx):
            acc += P.S[v, i, j] * x[j]
        work[i] = acc
    inv_eps = P.inv_eps[v]
    for j in range(ns):
        acc = 0.0
        for i in range(j):
            acc += P.e[v, j - 1 - i] * torques[i]
        speed = work[nx + j] + acc
        torques[j] = tau_v - tc * math.tanh(speed * inv_eps)
    for i in range(nx):
        acc = 0.0
        for j in range(ns):
            acc += P.G[v, i, j] * torques[j]
        x[i] = work[i] + acc


@jit()
def _link_one(P, E, F, M, v, c, x, noise, nr, n, limit, R, rec_x, mout, run, res
              ):  # pragma: no cover - compiled
    # one experiment: read, check, control, clip, record, advance (run_experiment's order)
    S = loop_scratch(F, 2, n, run, res)
    work = np.empty(x.shape[0] + P.e.shape[1])
    torques = np.empty(P.e.shape[1])
    for k in range(n):
        link_sense(P, v, x, noise[nr, k], E.noise, S.yr)
        if loop_stops(F, M, c, k, S, limit, R, mout, run, res):
            break
        if rec_x.shape[0] > 0:  # the rig's true-state log: the state before the step
            rec_x[k, :] = x
        link_advance(P, v, E, E.first_sample + k + 1, x, S.applied[0], work, torques)
    loop_close(S, mout, run)


@jit()
def link_run(P, E, F, M, x, noise, n, limit, rec_y, rec_u, rec_a, rec_s, rec_x, mout, res
             ):  # pragma: no cover - compiled
    """One recorded experiment of variant 0 with controller 0; ``x`` is updated in place.

    ``limit`` holds the two readings' limits and, last, the voltage clip; ``res[0]``
    receives ``(samples run, stop sample or -1, stop kind)`` (1: a reading broke a
    limit or was not finite, 2: the demand was not finite).  ``rec_x (n, states)``
    receives the state before each step (shape ``(0, states)``: not kept).
    """
    _link_one(P, E, F, M, 0, 0, x, noise, 0, n, limit,
              LoopRecords(True, rec_y, rec_u, rec_a, rec_s), rec_x, mout, 0, res)


#: Runs stepped together by the batch kernel: their friction recurrences (a chain of
#: ``tanh`` per sample) interleave, so the core overlaps them instead of waiting on each.
GROUP = 4


@jit()
def _advance_group(P, E, k_next, vs, X, ap, active, work, torques):  # pragma: no cover
    # link_advance for the runs of a group, operation for operation, the substep
    # recurrence of the runs interleaved (the same numbers as one run at a time)
    ng, nx = X.shape[0], X.shape[1]
    ns = P.e.shape[1]
    for g in range(ng):
        if active[g] and (E.clamped or P.coulomb[vs[g]] == 0.0):
            link_advance(P, vs[g], E, k_next, X[g], ap[g], work[g], torques[g])
    if E.clamped:
        return
    for g in range(ng):
        v = vs[g]
        if active[g] and P.coulomb[v] != 0.0:
            for i in range(nx + ns):
                acc = 0.0
                for j in range(nx):
                    acc += P.S[v, i, j] * X[g, j]
                work[g, i] = acc
    for j in range(ns):
        for g in range(ng):
            v = vs[g]
            if active[g] and P.coulomb[v] != 0.0:
                acc = 0.0
                for i in range(j):
                    acc += P.e[v, j - 1 - i] * torques[g, i]
                speed = work[g, nx + j] + acc
                tau_v = P.torque_per_volt[v] * ap[g]
                torques[g, j] = tau_v - P.coulomb[v] * math.tanh(speed * P.inv_eps[v])
    for g in range(ng):
        v = vs[g]
        if active[g] and P.coulomb[v] != 0.0:
            for i in range(nx):
                acc = 0.0
                for j in range(ns):
                    acc += P.G[v, i, j] * torques[g, j]
                X[g, i] = work[g, i] + acc


@jit()
def _link_group(P, E, F, M, x0, noise, variant, controller, n, limit, mout, res, r0, ng
                ):  # pragma: no cover - compiled
    # runs r0 .. r0 + ng - 1 stepped together, each as _link_one steps it
    p, m = F.pos.shape[0], F.A.shape[1]
    nx, ns = x0.shape[1], P.e.shape[1]
    vs = variant[r0:r0 + ng]
    X = np.empty((ng, nx))
    for g in range(ng):
        X[g] = x0[vs[g]]
    yr = np.empty(2)
    y = np.empty(p)
    zero = np.zeros((ng, p))
    z = np.empty((ng, m))
    zn = np.empty(m)
    work = np.empty((ng, nx + ns))
    torques = np.empty((ng, ns))
    acc = np.zeros((ng, 7))
    state = np.full(ng, -1, dtype=np.int64)
    active = np.ones(ng, dtype=np.bool_)
    ap = np.zeros(ng)
    for g in range(ng):
        res[r0 + g, 0], res[r0 + g, 1], res[r0 + g, 2] = n, -1, 0
    no_rec2, no_rec1 = np.zeros((1, 2)), np.zeros(1)
    for k in range(n):
        for g in range(ng):
            if not active[g]:
                continue
            v, c, r = vs[g], controller[r0 + g], r0 + g
            link_sense(P, v, X[g], noise[v if noise.shape[0] > 1 else 0, k], E.noise, yr)
            ap[g], kind = control_step(F, M, c, k, yr, limit, False, no_rec2, no_rec1, no_rec1,
                                       no_rec2, y, zero[g], z[g], zn, acc[g], state[g:g + 1],
                                       mout, r)
            if kind:
                res[r, 0], res[r, 1], res[r, 2] = k + 1, k, kind
                active[g] = False
        _advance_group(P, E, E.first_sample + k + 1, vs, X, ap, active, work, torques)
    for g in range(ng):
        metrics_close(acc[g], state[g:g + 1], mout, r0 + g)


@jit(parallel=True)
def link_batch(P, E, F, M, x0, noise, variant, controller, n, limit, mout, res
               ):  # pragma: no cover - compiled
    """Runs ``r`` = (``variant[r]``, ``controller[r]``) from ``x0[variant[r]]`` on the cores.

    ``noise`` is ``(V, n)`` (one row per variant) or ``(1, n)``; metrics go to
    ``mout (7, W, R)`` and ``res (R, 3)`` as in :func:`link_run`.  Groups of
    :data:`GROUP` runs are stepped together (the same numbers as one at a time).
    """
    R = variant.shape[0]
    n_groups = (R + GROUP - 1) // GROUP
    for gi in prange(n_groups):
        r0 = gi * GROUP
        _link_group(P, E, F, M, x0, noise, variant, controller, n, limit, mout, res, r0,
                    min(GROUP, R - r0))
