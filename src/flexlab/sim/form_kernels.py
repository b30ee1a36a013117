"""Compiled pieces shared by every loop that runs a :class:`LinearControllerForm`.

:func:`pack_forms` turns one or more forms (the controllers of a batch, equal in size)
into the arrays of a :class:`FormArrays`; the compiled helpers step one controller of
it: :func:`form_start` (the state from the first reading), :func:`form_demand`,
:func:`form_signal` and :func:`form_advance` (with the applied voltage).  The step
metrics of a tracking run are accumulated while the loop runs by
:func:`metrics_update` and :func:`metrics_close`, with the rules of
:func:`flexlab.analysis.step_metrics.tracking_metrics` (as in the engine's kernels).
A plant's loop (:mod:`flexlab.sim.form_model` and the twins) keeps its run's work arrays
in a :class:`LoopScratch` (:func:`loop_scratch`), its records in a :class:`LoopRecords`
(:func:`no_records` in a batch), steps the controller with :func:`loop_stops` and
ends with :func:`loop_close`.

The helpers loop over the form's small sizes (``m <= ~12``) in the order of the
reference executor :func:`flexlab.control.linear_form.execute_form`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from flexlab.control.linear_form import LinearControllerForm
from flexlab.sim.jit import jit

__all__ = ["FormArrays", "LoopRecords", "LoopScratch", "MetricArrays", "control_step",
           "form_advance", "form_demand", "form_signal", "form_start", "loop_close", "loop_scratch",
           "loop_stops", "metric_arrays", "metrics_close", "metrics_update", "no_records",
           "pack_forms"]


class FormArrays(NamedTuple):
    """The matrices of ``R`` controllers of equal size (leading axis: the controller).

    ``ref`` is ``(1, N, q)`` when every controller has the same reference, else
    ``(R, N, q)``; ``pos`` are the positions' indices in the rig's readings and
    ``zero`` their zero-at-start flags.
    """

    A: np.ndarray  # (R, m, m)
    By: np.ndarray  # (R, m, p)
    Br: np.ndarray  # (R, m, q)
    Bu: np.ndarray  # (R, m)
    C: np.ndarray  # (R, m)
    Dy: np.ndarray  # (R, p)
    Dr: np.ndarray  # (R, q)
    z0: np.ndarray  # (R, m)
    Z0y: np.ndarray  # (R, m, p)
    ref: np.ndarray  # (1 or R, N, q)
    Sz: np.ndarray  # (R, s, m)
    Sy: np.ndarray  # (R, s, p)
    Sr: np.ndarray  # (R, s, q)
    pos: np.ndarray  # (p,) int64
    zero: np.ndarray  # (p,) bool


def pack_forms(forms: Sequence[LinearControllerForm], sensor_names: Sequence[str], *,
               n_samples: int) -> FormArrays:
    """Stack ``forms`` (same positions, sizes and signal names) for a compiled loop.

    Raises
    ------
    ValueError
        When the forms differ in shape, name a reading the rig does not have, or
        cover fewer than ``n_samples`` samples.
    """
    forms = list(forms)
    if not forms:
        raise ValueError("need at least one controller form")
    f0 = forms[0]
    for f in forms:
        if (f.positions != f0.positions or f.zero_at_start != f0.zero_at_start
                or f.A.shape != f0.A.shape or f.reference.shape[1] != f0.reference.shape[1]
                or list(f.signals) != list(f0.signals)):
            raise ValueError("the controller forms of a batch must have the same positions, "
                             "zeroing, sizes and signals")
        if f.n_samples < n_samples:
            raise ValueError(f"a controller form covers {f.n_samples} samples; the run needs "
                             f"{n_samples}")
    missing = [p for p in f0.positions if p not in sensor_names]
    if missing:
        raise ValueError(f"the controller reads {', '.join(missing)}, which the rig does not "
                         f"measure ({', '.join(sensor_names)})")

    def stack(name):
        return np.ascontiguousarray(np.array([getattr(f, name) for f in forms], dtype=float))

    same_ref = all(f.reference is f0.reference or np.array_equal(f.reference[:n_samples],
                                                                  f0.reference[:n_samples])
                   for f in forms)
    refs = [f0] if same_ref else forms
    ref = np.ascontiguousarray(np.array([f.reference[:n_samples] for f in refs]))
    sig = [f.signal_matrices() for f in forms]
    Sz, Sy, Sr = (np.ascontiguousarray(np.array([s[i] for s in sig], dtype=float))
                  for i in range(3))
    pos = np.array([list(sensor_names).index(p) for p in f0.positions], dtype=np.int64)
    return FormArrays(stack("A"), stack("By"), stack("Br"), stack("Bu"), stack("C"),
                      stack("Dy"), stack("Dr"), stack("z0"), stack("Z0y"), ref, Sz, Sy, Sr,
                      pos, np.array(f0.zero_at_start, dtype=np.bool_))


@jit()
def form_start(F, c, y, z):  # pragma: no cover - compiled
    """``z = z0 + Z0y y`` for controller ``c``."""
    for i in range(z.shape[0]):
        acc = F.z0[c, i]
        for j in range(y.shape[0]):
            acc += F.Z0y[c, i, j] * y[j]
        z[i] = acc


@jit()
def form_demand(F, c, k, z, y):  # pragma: no cover - compiled
    """``u = C z + Dy y + Dr r[k]`` for controller ``c``."""
    rc = c if F.ref.shape[0] > 1 else 0
    u = 0.0
    for i in range(z.shape[0]):
        u += F.C[c, i] * z[i]
    for j in range(y.shape[0]):
        u += F.Dy[c, j] * y[j]
    for j in range(F.ref.shape[2]):
        u += F.Dr[c, j] * F.ref[rc, k, j]
    return u


@jit()
def form_signal(F, c, s, k, z, y):  # pragma: no cover - compiled
    """Recorded signal ``s``: ``Sz z + Sy y + Sr r[k]``."""
    rc = c if F.ref.shape[0] > 1 else 0
    v = 0.0
    for i in range(z.shape[0]):
        v += F.Sz[c, s, i] * z[i]
    for j in range(y.shape[0]):
        v += F.Sy[c, s, j] * y[j]
    for j in range(F.ref.shape[2]):
        v += F.Sr[c, s, j] * F.ref[rc, k, j]
    return v


@jit()
def form_advance(F, c, k, z, y, applied, zn):  # pragma: no cover - compiled
    """``z = A z + By y + Br r[k] + Bu applied`` (``zn`` is scratch of the same size)."""
    rc = c if F.ref.shape[0] > 1 else 0
    m = z.shape[0]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += F.A[c, i, j] * z[j]
        for j in range(y.shape[0]):
            acc += F.By[c, i, j] * y[j]
        for j in range(F.ref.shape[2]):
            acc += F.Br[c, i, j] * F.ref[rc, k, j]
        zn[i] = acc + F.Bu[c, i] * applied
    for i in range(m):
        z[i] = zn[i]


class MetricArrays(NamedTuple):
    """The metric windows of a tracking run as the compiled loops use them.

    ``win (N,)`` the window of each sample (-1: none); per window ``tail`` (first
    sample of the last 10 %), ``final`` and ``size`` of the step, ``band_abs`` (the
    absolute settling band); ``signal``, ``deflection`` the readings measured (index
    into the rig's readings; ``deflection`` -1 for none); ``deflection_ref`` a reading
    subtracted from the deflection (-1 for none: the cart's ``dx = x_2 - x_c``).
    """

    win: np.ndarray
    tail: np.ndarray
    final: np.ndarray
    size: np.ndarray
    band_abs: np.ndarray
    signal: int
    deflection: int
    deflection_ref: int


def metric_arrays(windows, signal: int, deflection: int, deflection_ref: int = -1
                  ) -> MetricArrays:
    """:class:`MetricArrays` of a :class:`flexlab.sim.engine.MetricWindows`.

    The deflection measured is reading ``deflection`` less reading ``deflection_ref``
    when that is given (``>= 0``).
    """
    return MetricArrays(np.ascontiguousarray(windows.sample_window(), dtype=np.int64),
                        np.ascontiguousarray(windows.tail, dtype=np.int64),
                        np.ascontiguousarray(windows.final, dtype=float),
                        np.ascontiguousarray(windows.final - windows.initial, dtype=float),
                        np.ascontiguousarray(windows.band_limits(), dtype=float),
                        int(signal), int(deflection), int(deflection_ref))


@jit()
def metrics_update(M, acc, state, k, readings, u, out, run):  # pragma: no cover - compiled
    """Accumulate sample ``k`` of run ``run``.

    ``acc (7,)``: last-outside sample (as float), e0, e1, overshoot, deflection,
    voltage, tail sum of the open window; ``state (1,)`` int: the open window (-1:
    none).  ``out (7, W, R)`` receives a window's values when it closes.
    """
    w = M.win[k]
    if w != state[0]:
        metrics_close(acc, state, out, run)
        state[0] = w
        acc[0], acc[1], acc[2], acc[3] = -1.0, 0.0, 0.0, -np.inf
        acc[4], acc[5], acc[6] = 0.0, 0.0, 0.0
    if w < 0:
        return
    value = readings[M.signal]
    err = value - M.final[w]
    aerr = abs(err)
    if aerr > M.band_abs[w]:
        acc[0] = k
        acc[1] = aerr
    elif acc[0] == k - 1:
        acc[2] = aerr
    sgn = 1.0 if M.size[w] > 0 else -1.0
    acc[3] = max(acc[3], sgn * err)
    if M.deflection >= 0:
        d = readings[M.deflection]
        if M.deflection_ref >= 0:
            d -= readings[M.deflection_ref]
        acc[4] = max(acc[4], abs(d))
    acc[5] = max(acc[5], abs(u))
    if k >= M.tail[w]:
        acc[6] += value


@jit()
def metrics_close(acc, state, out, run):  # pragma: no cover - compiled
    """Store the open window's values (if any) into ``out[:, w, run]``."""
    w = state[0]
    if w >= 0:
        for i in range(7):
            out[i, w, run] = acc[i]
    state[0] = -1


@jit()
def control_step(F, M, c, k, yr, limit, rec, rec_y, rec_u, rec_a, rec_s, y, zero, z, zn, acc,
                 state, mout, run):  # pragma: no cover - compiled
    """One sample of :func:`flexlab.rigs.loop.run_experiment` after the rig's readings ``yr``.

    The limits (``limit``: one per reading, then the voltage clip) and finiteness of the
    readings, the zeroing, controller ``c``'s demand, the clip, the records (``rec``),
    the metrics and the controller's advance.  ``y, zero, z, zn, acc, state`` are the
    run's scratch (positions, zeros, form state and scratch, metric sums).  Returns
    ``(applied, kind)``: ``kind`` 0 goes on, 1 stops at this sample for a reading, 2 for a
    non-finite demand (the voltage is then 0).
    """
    ny, p, ns = yr.shape[0], F.pos.shape[0], F.Sz.shape[1]
    bad = False
    for i in range(ny):
        if not (np.isfinite(yr[i]) and abs(yr[i]) <= limit[i]):
            bad = True
    if rec:
        for i in range(ny):
            rec_y[k, i] = yr[i]
    if bad:
        if rec:
            rec_a[k] = 0.0
            rec_u[k] = np.nan
            for s in range(ns):
                rec_s[k, s] = np.nan
        return 0.0, 1
    for i in range(p):
        if k == 0 and F.zero[i]:
            zero[i] = yr[F.pos[i]]
        y[i] = yr[F.pos[i]] - zero[i]
    if k == 0:
        form_start(F, c, y, z)
    u = form_demand(F, c, k, z, y)
    ok = np.isfinite(u)
    ap = min(max(u, -limit[ny]), limit[ny]) if ok else 0.0
    if rec:
        rec_u[k] = u
        rec_a[k] = ap
        for s in range(ns):
            rec_s[k, s] = form_signal(F, c, s, k, z, y)
    if not ok:
        return 0.0, 2
    if M.win.shape[0] > 0:
        metrics_update(M, acc, state, k, yr, u, mout, run)
    form_advance(F, c, k, z, y, ap, zn)
    return ap, 0


class LoopRecords(NamedTuple):
    """What a recorded run writes per sample (``rec`` False: nothing; the arrays are then
    placeholders): the readings ``y (N, ny)``, the demand ``u (N,)``, the applied
    voltage ``a (N,)`` and the form's signals ``s (N, ns)``."""

    rec: bool
    y: np.ndarray
    u: np.ndarray
    a: np.ndarray
    s: np.ndarray


class LoopScratch(NamedTuple):
    """The work arrays of one run of a plant's loop: the readings ``yr (ny,)``, the
    positions ``y`` and their zeros, the form's state ``z`` and its scratch ``zn``, the
    metric sums ``acc (7,)`` and open window ``state (1,)``, and ``applied (1,)``, the
    voltage the last step applied."""

    yr: np.ndarray
    y: np.ndarray
    zero: np.ndarray
    z: np.ndarray
    zn: np.ndarray
    acc: np.ndarray
    state: np.ndarray
    applied: np.ndarray


@jit()
def no_records():  # pragma: no cover - compiled
    """The records of a run that keeps none."""
    return LoopRecords(False, np.zeros((1, 1)), np.zeros(1), np.zeros(1), np.zeros((1, 1)))


@jit()
def loop_scratch(F, ny, n, run, res):  # pragma: no cover - compiled
    """A run's :class:`LoopScratch` for ``ny`` readings; ``res[run]`` starts as ``(n, -1,
    0)``: all ``n`` samples run, no stop."""
    p, m = F.pos.shape[0], F.A.shape[1]
    res[run, 0], res[run, 1], res[run, 2] = n, -1, 0
    return LoopScratch(np.empty(ny), np.empty(p), np.zeros(p), np.empty(m), np.empty(m),
                       np.zeros(7), np.full(1, -1, dtype=np.int64), np.zeros(1))


@jit()
def loop_stops(F, M, c, k, S, limit, R, mout, run, res):  # pragma: no cover - compiled
    """:func:`control_step` of sample ``k`` on the readings in ``S.yr``: ``True`` when the
    run stops there (``res[run]`` then says where and why), else the voltage to apply is
    ``S.applied[0]``."""
    ap, kind = control_step(F, M, c, k, S.yr, limit, R.rec, R.y, R.u, R.a, R.s, S.y, S.zero,
                            S.z, S.zn, S.acc, S.state, mout, run)
    S.applied[0] = ap
    if kind:
        res[run, 0], res[run, 1], res[run, 2] = k + 1, k, kind
        return True
    return False


@jit()
def loop_close(S, mout, run):  # pragma: no cover - compiled
    """The end of a run: its open metric window stored (:func:`metrics_close`)."""
    metrics_close(S.acc, S.state, mout, run)
