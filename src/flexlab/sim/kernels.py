"""The inner loops of the closed-loop engine: numba kernels and a pure-numpy fallback.

Each steps a batch of ``P x G`` closed loops: at each sample ``k`` every member reads
its positions, estimates the velocities with the Tustin filtered derivative, computes
``u = K (x_d - x) + ki z``, clips it, records the metrics it needs and advances its
exact-ZOH plant.  The arguments are five named tuples:

* :class:`EnginePlant` ``Ad (P, n, n)``, ``Bd (P, n)``, ``Cp (P, p, n)``, ``x0 (P, n, G)``;
* :class:`EngineControl` ``gain (2p, G)``, ``ki (G,)``, ``zero_mask (p,)`` (1 for a
  position zeroed on its first reading), ``fa, fb (p,)`` the filter coefficients,
  ``limit (p,)`` the safety limit of each raw reading (``inf`` for none),
  ``setpoint (N,)``, ``vmax``, ``dt``;
* :class:`EngineWindows` ``win (N,)`` the metric window of each sample (-1 for none),
  per window ``tail`` (first sample of its tail), ``final``, ``size`` and ``band_abs``
  (the absolute settling band), ``defl`` the index of the deflection position (-1: none);
* :class:`EngineOutputs` ``last (W, P, G)`` last sample outside the band (-1 for none),
  ``e0, e1`` the error there and one sample later, ``over``, ``defl``, ``volt``,
  ``tail`` (largest signed excursion past the target, ``|deflection|``, ``|demand|``,
  sum of the tail), ``stop (P, G)`` the sample a safety limit stopped the run (-1);
* :class:`EngineRecord` ``record`` (bool) and the trajectories ``pos, vel (N, P, p, G)``,
  ``u (N, P, G)``, ``x (N, P, n, G)`` (written when ``record``).

The general kernel runs one loop after the other (run-major).  For 4 states with the
two positions as the first two (the rotary labs) the kernels of
:mod:`flexlab.sim.kernels42` take the same arguments: the filters and the gain folded
into one linear update of the demand, the batch vectorized over blocks of gains and
spread over the cores.  Every kernel is compiled where it is defined (numba, cached
on disk); :func:`kernel` picks one.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from flexlab.sim import kernels42
from flexlab.sim.jit import have_numba, jit
from flexlab.sim.kernel_windows import fresh_metrics, next_window, store_window, window_sample

#: numba is importable (the compiled kernels can be tried; each call decides on its own).
HAVE_NUMBA = have_numba()

#: Batches with fewer gains than this use the run-major 4x2 kernel, larger ones the
#: vectorized batch kernel.
SCALAR_BELOW = 8


class EnginePlant(NamedTuple):
    """Plants of a batch."""

    Ad: np.ndarray
    Bd: np.ndarray
    Cp: np.ndarray
    x0: np.ndarray


class EngineControl(NamedTuple):
    """Controllers of a batch (gains along the last axis) and the command."""

    gain: np.ndarray
    ki: np.ndarray
    zero_mask: np.ndarray
    fa: np.ndarray
    fb: np.ndarray
    limit: np.ndarray
    setpoint: np.ndarray
    vmax: float
    dt: float


class EngineWindows(NamedTuple):
    """The metric windows."""

    win: np.ndarray
    tail: np.ndarray
    final: np.ndarray
    size: np.ndarray
    band_abs: np.ndarray
    defl: int


class EngineOutputs(NamedTuple):
    """The accumulated metrics (all set by the kernels)."""

    last: np.ndarray
    e0: np.ndarray
    e1: np.ndarray
    over: np.ndarray
    defl: np.ndarray
    volt: np.ndarray
    tail: np.ndarray
    stop: np.ndarray


class EngineRecord(NamedTuple):
    """The trajectories, written when ``record``."""

    record: bool
    pos: np.ndarray
    vel: np.ndarray
    u: np.ndarray
    x: np.ndarray


@jit()
def kernel_scalar(Pl, Ct, Wn, Out, Rec):  # pragma: no cover - compiled by numba
    """One run after the other (run-major), any number of states and positions."""
    Ad, Bd, Cp, x0 = Pl
    gain, ki, zero_mask, fa, fb, limit, setpoint, vmax, dt = Ct
    win, defl = Wn.win, Wn.defl
    record, rec_pos, rec_vel, rec_u, rec_x = Rec
    n_plants, n = Ad.shape[0], Ad.shape[1]
    p, ng = Cp.shape[1], gain.shape[1]
    nk = setpoint.shape[0]
    x = np.empty(n)
    xn = np.empty(n)
    raw = np.empty(p)
    pos = np.empty(p)
    zero = np.empty(p)
    prev = np.empty(p)
    vel = np.empty(p)
    for pl in range(n_plants):
        A = Ad[pl]
        Bv = Bd[pl]
        C = Cp[pl]
        for g in range(ng):
            for j in range(n):
                x[j] = x0[pl, j, g]
            zint = 0.0
            st = -1
            cw = -1
            m = fresh_metrics()
            tg = (0.0, 0.0, 1.0, 0)
            for k in range(nk):
                ref = setpoint[k]
                for i in range(p):
                    acc = 0.0
                    for j in range(n):
                        c = C[i, j]
                        if c != 0.0:
                            acc += c * x[j]
                    raw[i] = acc
                if k == 0:
                    for i in range(p):
                        zero[i] = raw[i] if zero_mask[i] else 0.0
                for i in range(p):
                    pos[i] = raw[i] - zero[i]
                if k == 0:
                    for i in range(p):
                        vel[i] = 0.0
                        prev[i] = pos[i]
                else:
                    for i in range(p):
                        vel[i] = fa[i] * vel[i] + fb[i] * (pos[i] - prev[i])
                        prev[i] = pos[i]
                u = gain[0, g] * (ref - pos[0]) + ki[g] * zint
                for i in range(1, p):
                    u -= gain[i, g] * pos[i]
                for i in range(p):
                    u -= gain[p + i, g] * vel[i]
                zint += dt * (ref - pos[0])
                bad = st >= 0
                if not bad:
                    for i in range(p):
                        if not abs(raw[i]) <= limit[i]:
                            bad = True
                    if not np.isfinite(u):
                        bad = True
                    if bad:
                        st = k
                applied = 0.0 if bad else min(max(u, -vmax), vmax)
                if record:
                    rec_u[k, pl, g] = u
                    for i in range(p):
                        rec_pos[k, pl, i, g] = raw[i]
                        rec_vel[k, pl, i, g] = vel[i]
                    for j in range(n):
                        rec_x[k, pl, j, g] = x[j]
                w = win[k]
                if w != cw:  # a new window: store the finished one, start the next
                    m, tg = next_window(Out, Wn, cw, w, pl, g, m, tg)
                    cw = w
                if w >= 0:
                    m = window_sample(m, tg, k, raw[0], abs(raw[defl]) if defl >= 0 else 0.0, u)
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += A[i, j] * x[j]
                    xn[i] = acc + Bv[i] * applied
                for i in range(n):
                    x[i] = xn[i]
            if cw >= 0:
                store_window(Out, cw, pl, g, m)
            Out.stop[pl, g] = st


def kernel_numpy(Pl, Ct, Wn, Out, Rec) -> None:
    """The same loop with numpy operations across the batch (no numba needed)."""
    Ad, Bd, Cp, x0 = Pl
    gain, ki, zero_mask, fa, fb, limit, setpoint, vmax, dt = Ct
    win, tail, final, size, band_abs, defl = Wn
    out_last, out_e0, out_e1, out_over, out_defl, out_volt, out_tail, stop = Out
    record, rec_pos, rec_vel, rec_u, rec_x = Rec
    out_last[:] = -1
    out_over[:] = -np.inf
    stop[:] = -1
    for a in (out_e0, out_e1, out_defl, out_volt, out_tail):
        a[:] = 0.0
    p = Cp.shape[1]
    x = x0.copy()
    zero = prev = None
    vel = np.zeros((Ad.shape[0], p, gain.shape[1]))
    zint = np.zeros((Ad.shape[0], gain.shape[1]))
    fa_c, fb_c = fa[None, :, None], fb[None, :, None]
    lim_c = limit[None, :, None]
    zm = zero_mask.astype(bool)[None, :, None]
    gp, gv = gain[:p], gain[p:]
    Bd3 = Bd[:, :, None]
    for k in range(setpoint.shape[0]):
        ref = setpoint[k]
        raw = np.einsum("aij,ajg->aig", Cp, x)
        if k == 0:
            zero = np.where(zm, raw, 0.0)
        pos = raw - zero
        if k == 0:
            vel[:] = 0.0
            prev = pos.copy()
        else:
            vel = fa_c * vel + fb_c * (pos - prev)
            prev = pos
        u = gp[0] * (ref - pos[:, 0]) + ki * zint
        for i in range(1, p):
            u = u - gp[i] * pos[:, i]
        for i in range(p):
            u = u - gv[i] * vel[:, i]
        zint = zint + dt * (ref - pos[:, 0])
        with np.errstate(invalid="ignore"):
            bad_now = ~np.all(np.abs(raw) <= lim_c, axis=1) | ~np.isfinite(u)
        stop[bad_now & (stop < 0)] = k
        applied = np.where(stop >= 0, 0.0, np.clip(u, -vmax, vmax))
        if record:
            rec_u[k] = u
            rec_pos[k] = raw
            rec_vel[k] = vel
            rec_x[k] = x
        w = win[k]
        if w >= 0:
            err = raw[:, 0] - final[w]
            aerr = np.abs(err)
            outside = aerr > band_abs[w]
            after = ~outside & (out_last[w] == k - 1)
            out_e1[w] = np.where(after, aerr, out_e1[w])
            out_last[w] = np.where(outside, k, out_last[w])
            out_e0[w] = np.where(outside, aerr, out_e0[w])
            out_over[w] = np.maximum(out_over[w], err if size[w] > 0 else -err)
            if defl >= 0:
                out_defl[w] = np.maximum(out_defl[w], np.abs(raw[:, defl]))
            out_volt[w] = np.maximum(out_volt[w], np.abs(u))
            if k >= tail[w]:
                out_tail[w] += raw[:, 0]
        x = np.einsum("aij,ajg->aig", Ad, x) + Bd3 * applied[:, None, :]


def kernel(use_numba: bool | None = None, *, n_gains: int = SCALAR_BELOW,
           shape: tuple[int, int] | None = None):
    """The loop to use: a compiled one when numba is there (``use_numba=None``) or asked for.

    ``shape`` is ``(states, positions)``: ``(4, 2)`` (the rotary labs) selects the
    kernels of :mod:`flexlab.sim.kernels42` (the run-major one below
    :data:`SCALAR_BELOW` gains, the vectorized batch one from there); other shapes run
    :func:`kernel_scalar`.  Without numba (or ``use_numba=False``): :func:`kernel_numpy`.

    Raises
    ------
    RuntimeError
        When the compiled kernel is asked for and numba is not installed.
    """
    if use_numba is None:
        use_numba = HAVE_NUMBA
    if not use_numba:
        return kernel_numpy
    if not HAVE_NUMBA:
        raise RuntimeError("numba is not available; use the numpy kernel")
    if shape == (4, 2):
        return kernels42.kernel42_scalar if n_gains < SCALAR_BELOW else kernels42.kernel42_batch
    return kernel_scalar
