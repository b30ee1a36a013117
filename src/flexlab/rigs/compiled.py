"""Experiments on the virtual rigs compiled: the twins' models with a controller form.

:func:`run_on_twin` runs one prepared experiment of a virtual rig (or of a
:class:`~flexlab.rigs.model_rig.LinearModelRig`) with a
:class:`~flexlab.control.linear_form.LinearControllerForm` in the loop, in the
compiled twin of :mod:`flexlab.sim` (``twin_link``, ``twin_joint``, ``twin_linear``,
``form_model``), and leaves the rig where the Python loop would have left it (state,
sample counter, noise stream, end-stop record).  :func:`run_twin_batch` runs many twin
variants and controllers at once and measures each tracking run's step metrics.

The Python twins stay the readable reference (and the rigs behind the Rig protocol):
``FLEXLAB_TWIN=python`` in the environment, or a rig made with ``compiled=False``,
keeps every experiment on the Python path.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.control.linear_form import LinearControllerForm
from flexlab.params.catalog import SRV02_IO
from flexlab.sim import form_model, twin_joint, twin_linear, twin_link
from flexlab.sim.engine import MetricWindows, finish_metrics
from flexlab.sim.form_kernels import MetricArrays, metric_arrays, pack_forms
from flexlab.sim.jit import CompileFailed, call_compiled, have_numba

__all__ = ["ENV_VAR", "CompiledRun", "TwinBatchResult", "compiled_enabled", "run_on_twin",
           "run_twin_batch", "twin_plant"]

#: ``FLEXLAB_TWIN=python`` keeps every experiment on the Python twins.
ENV_VAR = "FLEXLAB_TWIN"
#: One parallel batch at a time per process: each spreads over every core already, and
#: numba's default threading layer does not take launches from several threads at once.
_BATCH_LOCK = threading.Lock()


def compiled_enabled(rig: Any) -> bool:
    """Whether ``rig`` runs experiments compiled (its ``compiled`` flag, numba, the env)."""
    if os.environ.get(ENV_VAR, "").strip().lower() == "python":
        return False
    return (bool(getattr(rig, "compiled", False)) and hasattr(rig, "TWIN_KIND")
            and have_numba())


@dataclass(frozen=True, eq=False)
class CompiledRun:
    """One compiled experiment: readings, demand, applied voltage and the form's signals."""

    readings: np.ndarray  # (n, readings)
    demand: np.ndarray
    applied: np.ndarray
    signals: dict[str, np.ndarray]
    stop_sample: int  # -1: ran to the end
    stop_kind: int  # 0 none, 1 a reading broke a limit or was not finite, 2 demand not finite
    zeros: dict[str, float]
    kernel: str
    elapsed_s: float


def _stack(values, dtype=float) -> np.ndarray:
    return np.ascontiguousarray(np.array(values, dtype=dtype))


def twin_plant(rigs: Sequence[Any]):
    """The compiled plant arrays of prepared rigs of one kind, one variant per rig."""
    kind = rigs[0].TWIN_KIND
    if any(r.TWIN_KIND != kind for r in rigs):
        raise ValueError("a batch needs rigs of one kind")
    if any(r.sample_time_s != rigs[0].sample_time_s or np.shape(r._x) != np.shape(rigs[0]._x)
           for r in rigs):
        raise ValueError("a batch needs twins of one size (n_modes) and one sample time")
    if kind == "link":
        tps = [r.true_parameters for r in rigs]
        return twin_link.LinkPlant(
            _stack([r._S for r in rigs]), _stack([r._G for r in rigs]),
            _stack([r._g_sum for r in rigs]),
            _stack([np.append(r._e_rows[-1][::-1], 0.0) for r in rigs]),
            _stack([r._torque_per_volt for r in rigs]), _stack([t.coulomb_torque for t in tps]),
            _stack([1.0 / t.coulomb_velocity for t in tps]),
            _stack([r._gauge_weights for r in rigs]), _stack([t.gauge_gain for t in tps]),
            _stack([t.gauge_offset for t in tps]), _stack([t.gauge_noise_V for t in tps]),
            _stack([t.encoder_phase for t in tps]), _stack([r._Ad_clamped for r in rigs]),
            _stack([r._eta_release for r in rigs]), float(rigs[0]._encoder_step),
            float(rigs[0]._adc_lsb), float(rigs[0]._adc_codes),
            float(SRV02_IO["adc_range_V"]), float(SRV02_IO["gauge_rad_per_V"]))
    if kind == "joint":
        tps = [r.true_parameters for r in rigs]
        return twin_joint.JointPlant(
            _stack([r._tau_per_volt for r in rigs]), _stack([r._servo_damping for r in rigs]),
            _stack([t.coulomb_torque for t in tps]), _stack([t.arm_coulomb_torque for t in tps]),
            _stack([1.0 / t.coulomb_velocity for t in tps]), _stack([t.B for t in tps]),
            _stack([t.Jeq for t in tps]), _stack([t.Jarm for t in tps]),
            _stack([t.k1 for t in tps]), _stack([t.k2 for t in tps]), _stack([t.r for t in tps]),
            _stack([t.d for t in tps]), _stack([t.l0 for t in tps]),
            _stack([r._rest for r in rigs]), _stack([t.encoder_phase[0] for t in tps]),
            _stack([t.encoder_phase[1] for t in tps]), float(rigs[0]._h),
            int(rigs[0]._substeps), float(rigs[0]._step))
    if kind == "linear":
        from flexlab.params.ip02 import IP02_IO

        tps = [r.true_parameters for r in rigs]
        return twin_linear.LinearPlant(
            _stack([r._Ad for r in rigs]), _stack([r._Bd for r in rigs]),
            _stack([r._A2d for r in rigs]), _stack([r._B2d[:, 0] for r in rigs]),
            _stack([t.Ks for t in tps]), _stack([t.Beq2 for t in tps]),
            _stack([t.Fc1 for t in tps]), _stack([t.Fc2 for t in tps]),
            _stack([t.force_per_volt for t in tps]),
            _stack([t.Beq + t.back_emf_damping for t in tps]),
            _stack([t.end_stop_m for t in tps]), _stack([r._vtol[0] for r in rigs]),
            _stack([r._vtol[1] for r in rigs]), _stack([t.phase_c for t in tps]),
            _stack([t.phase_2 for t in tps]),
            int(round(rigs[0].sample_time_s / rigs[0]._h)),
            float(IP02_IO["K_EC_m_per_count"]))
    if kind == "model":
        return form_model.ModelPlant(_stack([r._Ad for r in rigs]), _stack([r._Bd for r in rigs]),
                                     _stack([r._C for r in rigs]))
    raise ValueError(f"no compiled twin for rigs of kind {kind!r}")


def _experiment(rig: Any):
    kind = rig.TWIN_KIND
    if kind == "link":
        return twin_link.LinkExperiment(bool(rig._clamped), int(rig._release_sample),
                                        float(rig._ramp_time), float(rig.sample_time_s),
                                        bool(rig.noise), int(rig._k))
    if kind == "linear":
        free = rig.experiment == "free_oscillation"
        f, t0, t1 = (0.0, 0.0, 0.0) if free else rig._dist
        return twin_linear.LinearExperiment(free, int(rig._release_k) if free else 0, float(f),
                                            float(t0), float(t1), float(rig.sample_time_s),
                                            int(rig._k))
    return None


def _state(rig: Any) -> np.ndarray:
    return np.array(rig._x, dtype=float)


_NO_METRICS = MetricArrays(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                           np.zeros(0), np.zeros(0), 0, -1, -1)


def run_on_twin(rig: Any, form: LinearControllerForm, n_samples: int,
                limits: Mapping[str, float]) -> CompiledRun | None:
    """Run the experiment ``rig`` was prepared for, compiled, with ``form`` in the loop.

    ``limits`` are the software limits ``{reading: max |value|}``.  Returns ``None``
    (nothing run, the rig untouched) when the compiled code is not available here.
    """
    if not compiled_enabled(rig):
        return None
    n = int(n_samples)
    names = tuple(rig.sensor_names)
    F = pack_forms([form], names, n_samples=n)
    ny, ns = len(names), F.Sz.shape[1]
    limit = np.array([float(limits.get(nm, math.inf)) for nm in names]
                     + [float(rig.max_voltage_V)])
    rec_y, rec_s = np.zeros((n, ny)), np.zeros((n, max(ns, 1)))
    rec_u, rec_a = np.zeros(n), np.zeros(n)
    mout, res = np.zeros((7, 0, 1)), np.zeros((1, 3), dtype=np.int64)
    kind = rig.TWIN_KIND
    P, E, x = twin_plant([rig]), _experiment(rig), _state(rig)
    hits = np.full(2, -1, dtype=np.int64)
    noise = None
    t0 = time.perf_counter()
    try:
        if kind == "link":
            noise = rig.noise_values(n)[None, :]
            log = getattr(rig, "true_state_log", None)
            rec_x = np.zeros((n if log is not None else 0, x.size))
            call_compiled(twin_link.link_run, P, E, F, _NO_METRICS, x, noise, n, limit, rec_y,
                          rec_u, rec_a, rec_s, rec_x, mout, res, key="twin_link")
        elif kind == "joint":
            call_compiled(twin_joint.joint_run, P, F, _NO_METRICS, x, n, limit, rec_y, rec_u,
                          rec_a, rec_s, mout, res, key="twin_joint")
        elif kind == "linear":
            call_compiled(twin_linear.linear_run, P, E, F, _NO_METRICS, x, n, limit, rec_y,
                          rec_u, rec_a, rec_s, mout, res, hits, key="twin_linear")
        else:
            call_compiled(form_model.model_run, P, F, _NO_METRICS, x, n, limit, rec_y, rec_u,
                          rec_a, rec_s, mout, res, key="form_model")
    except CompileFailed:
        return None
    elapsed = time.perf_counter() - t0
    done, stop, stop_kind = (int(v) for v in res[0])
    waits = n if stop < 0 else stop
    if kind == "link" and getattr(rig, "true_state_log", None) is not None:
        rig.true_state_log.extend(rec_x[:waits])
    _write_back(rig, x, waits, hits, done)
    zeros = {form.positions[i]: float(rec_y[0, F.pos[i]])
             for i in range(len(form.positions)) if form.zero_at_start[i]}
    signals = {name: rec_s[:done, j] for j, name in enumerate(form.signals)}
    return CompiledRun(rec_y[:done], rec_u[:done], rec_a[:done], signals, stop, stop_kind, zeros,
                       f"twin_{kind}" if kind != "model" else "form_model", elapsed)


def _write_back(rig: Any, x: np.ndarray, waits: int, hits: np.ndarray, reads: int) -> None:
    """Leave the rig where the Python loop leaves it after ``reads`` reads, ``waits`` steps."""
    kind = rig.TWIN_KIND
    if kind == "link":
        rig._x = x
        rig._k += waits
        rig._reading = None
        rig.noise_values(reads, waits=waits, use=True)
    elif kind == "joint":
        rig._x = [float(v) for v in x]
        rig._k += waits
    elif kind == "linear":
        rig._x = x
        rig._k += waits
        for i in np.argsort(np.where(hits < 0, np.iinfo(np.int64).max, hits), kind="stable"):
            name = ("x_c", "x_2")[i]
            if hits[i] >= 0 and name not in rig._stopped_at:
                rig._stopped_at.append(name)
    else:
        rig._x = x


@dataclass(frozen=True, eq=False)
class TwinBatchResult:
    """Step metrics of every run of a compiled batch (one entry per run)."""

    settling_time_s: np.ndarray
    overshoot_percent: np.ndarray
    steady_state_error: np.ndarray
    max_abs_deflection: np.ndarray
    max_abs_voltage_V: np.ndarray
    stopped_at: np.ndarray  # sample, -1 when the run was not stopped
    variant: np.ndarray
    controller: np.ndarray
    steps: dict[str, np.ndarray] = field(default_factory=dict)  # per window, (W, R)
    elapsed_s: float = 0.0

    @property
    def runs(self) -> int:
        """Number of runs."""
        return int(self.variant.size)

    def to_dict(self) -> dict[str, Any]:
        """Per-run metrics as lists (angles in radians), and the kernel time."""
        keys = ("settling_time_s", "overshoot_percent", "steady_state_error",
                "max_abs_deflection", "max_abs_voltage_V", "stopped_at", "variant",
                "controller")
        return {**{k: getattr(self, k).tolist() for k in keys}, "elapsed_s": self.elapsed_s}


def run_twin_batch(rigs: Sequence[Any], forms: Sequence[LinearControllerForm], *,
                   windows: MetricWindows, signal: str, deflection: str | None,
                   limits: Mapping[str, float] | None = None, experiment: str = "closed_loop",
                   prepare_options: Mapping[str, Any] | None = None,
                   pairs: tuple[Sequence[int], Sequence[int]] | None = None,
                   derived: Mapping[str, tuple[str, str]] | None = None) -> TwinBatchResult:
    """Run every form on every rig (or the given ``(variant, controller)`` pairs), compiled.

    Each rig is prepared for ``experiment`` here; its noise (the link's gauge) is the
    stream its next experiment would read, and is left unused.  The metrics are those
    of :func:`~flexlab.analysis.step_metrics.tracking_metrics` on ``signal`` over
    ``windows``, with ``deflection``'s largest magnitude and the demand's.  A
    ``deflection`` that is not a reading is one of ``derived`` (``{name: (a, b)}`` for
    ``name = a - b``, as :class:`~flexlab.tracking.TrackingSetup` has them).

    Raises
    ------
    CompileFailed
        When the compiled code cannot run here.
    """
    rigs = list(rigs)
    if not rigs:
        raise ValueError("a batch needs at least one rig")
    n = int(windows.time.size)
    names = tuple(rigs[0].sensor_names)
    F = pack_forms(forms, names, n_samples=n)
    for r in rigs:
        r.prepare(experiment, **dict(prepare_options or {}))
    if pairs is None:
        v_idx = np.repeat(np.arange(len(rigs)), len(forms))
        c_idx = np.tile(np.arange(len(forms)), len(rigs))
    else:
        v_idx, c_idx = (np.asarray(a, dtype=np.int64) for a in pairs)
    v_idx, c_idx = np.ascontiguousarray(v_idx, np.int64), np.ascontiguousarray(c_idx, np.int64)
    R, W = v_idx.size, windows.start.size
    defl, ref = -1, -1
    if deflection is not None:
        if deflection in names:
            defl = names.index(deflection)
        elif deflection in (derived or {}):
            a, b = derived[deflection]
            defl, ref = names.index(a), names.index(b)
        else:
            raise ValueError(f"the deflection {deflection!r} is neither a reading of the rig "
                             f"({', '.join(names)}) nor a derived signal")
    M = metric_arrays(windows, names.index(signal), defl, ref)
    lim = dict(limits or {})
    limit = np.array([float(lim.get(nm, math.inf)) for nm in names]
                     + [float(rigs[0].max_voltage_V)])
    mout = np.zeros((7, W, R))
    mout[0] = -1.0
    mout[3] = -np.inf
    res = np.zeros((R, 3), dtype=np.int64)
    kind = rigs[0].TWIN_KIND
    P, E = twin_plant(rigs), _experiment(rigs[0])
    x0 = _stack([_state(r) for r in rigs])
    noise = _stack([r.noise_values(n) for r in rigs]) if kind == "link" else None
    with _BATCH_LOCK:
        t0 = time.perf_counter()
        _batch_kernel(kind, P, E, F, M, x0, noise, v_idx, c_idx, n, limit, mout, res)
        elapsed = time.perf_counter() - t0
    stop = res[:, 1].copy()
    last = mout[0].astype(np.int64)
    m = finish_metrics(windows, last[:, :, None], *(mout[i][:, :, None] for i in range(1, 7)),
                       stop[:, None])
    steps = {k: v[:, :, 0] for k, v in m.pop("steps").items()}
    return TwinBatchResult(**{k: v[:, 0] for k, v in m.items()}, stopped_at=stop,
                           variant=v_idx, controller=c_idx, steps=steps, elapsed_s=elapsed)


def _batch_kernel(kind, P, E, F, M, x0, noise, v_idx, c_idx, n, limit, mout, res) -> None:
    if kind == "link":
        call_compiled(twin_link.link_batch, P, E, F, M, x0, noise, v_idx, c_idx, n, limit, mout,
                      res, key="twin_link_batch")
    elif kind == "joint":
        call_compiled(twin_joint.joint_batch, P, F, M, x0, v_idx, c_idx, n, limit, mout, res,
                      key="twin_joint_batch")
    elif kind == "linear":
        call_compiled(twin_linear.linear_batch, P, E, F, M, x0, v_idx, c_idx, n, limit, mout,
                      res, key="twin_linear_batch")
    else:
        call_compiled(form_model.model_batch, P, F, M, x0, v_idx, c_idx, n, limit, mout, res,
                      key="form_model_batch")
