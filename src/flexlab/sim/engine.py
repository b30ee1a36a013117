"""A fast closed-loop engine: many exact-ZOH state-feedback runs stepped together.

The engine simulates what :func:`flexlab.tracking.run_tracking` does on a
:class:`~flexlab.rigs.model_rig.LinearModelRig`, sample for sample:

* the plant is the exact zero-order-hold discretization of a
  :class:`~flexlab.linear.LinearModel` at the controller's sample time;
* the controller is :class:`~flexlab.control.state_feedback.StateFeedback`:
  positions from the outputs (optionally zeroed on their first reading), velocities
  from the Tustin filtered derivative with one cut-off per position, ``u = K (x_d - x)``
  with ``x_d = [setpoint, 0, ...]``, optionally partial-state, optionally plus integral
  action ``ki z`` with ``z[k+1] = z[k] + T (setpoint[k] - pos_1[k])``;
* the command is clipped to ``+-max_voltage_V``; a reading beyond a safety limit, or a
  non-finite demand, sets the output to 0 V and marks the run stopped (its metrics fail);
* the metrics are those of :func:`~flexlab.analysis.step_metrics.tracking_metrics`,
  accumulated while the loop runs, so a batch needs no trajectory memory.

A batch is many gains and/or many plants (e.g. ``Ks`` from -20 % to +20 %): with
``P`` plants and ``G`` gains every gain runs on every plant (``P x G`` runs).  The loop
is a numba kernel when numba is installed (compiled once, cached on disk) and a
numpy loop otherwise; both give the same numbers.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from flexlab.analysis.step_metrics import complete_steps
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.sim import kernels, kernels42
from flexlab.sim.jit import FIRST_CALL_S as jit_first_call_s
from flexlab.sim.jit import CompileFailed, call_compiled
from flexlab.units import DEG_PER_RAD

#: Seconds the first numba call of each kernel took in this process (compilation or cache
#: load); NaN for a kernel that could not be compiled.
FIRST_CALL_S = jit_first_call_s

#: The rules for the absolute settling band of a step (see :class:`MetricWindows`).
BAND_RULES = ("step", "level")


def batch_models(models) -> list[LinearModel]:
    """``models`` (one :class:`LinearModel` or several) as the list a batch steps.

    Raises
    ------
    DesignError
        For no model, models whose states or outputs differ, or one with feedthrough.
    """
    models = [models] if isinstance(models, LinearModel) else list(models)
    if not models:
        raise DesignError("the engine needs at least one plant model")
    ref = models[0]
    for m in models:
        if m.states != ref.states or m.outputs != ref.outputs:
            raise DesignError("the plants of a batch must have the same states and outputs")
        if np.any(m.D != 0):
            raise DesignError("the engine needs plants without feedthrough (D = 0)")
    return models


def discretize_batch(models: Sequence[LinearModel], sample_time_s: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of single-input models: ``Ad (P, n, n)``, ``Bd (P, n)``."""
    if not sample_time_s > 0:
        raise DesignError(f"sample time must be positive; got {sample_time_s}")
    Ads, Bds = [], []
    for m in models:
        if m.dt is not None:
            raise DesignError("the engine discretizes continuous models; pass the continuous one")
        if m.B.shape[1] != 1:
            raise DesignError(f"the engine simulates single-input plants; {m.name!r} has "
                              f"{m.B.shape[1]} inputs")
        n = m.n_states
        blk = np.zeros((n + 1, n + 1))
        blk[:n, :n], blk[:n, n:] = m.A, m.B
        e = expm(blk * sample_time_s)
        Ads.append(e[:n, :n])
        Bds.append(e[:n, n])
    return np.array(Ads), np.array(Bds)


@dataclass(frozen=True)
class MetricWindows:
    """The steps a tracking run is measured on, as sample ranges.

    The same choice as :func:`~flexlab.analysis.step_metrics.tracking_metrics`: only
    complete steps; the first listed but not counted when ``skip_first``.  Each window
    has an absolute settling band ``band_abs`` chosen by ``band_rule``: ``"step"``,
    ``band x |step size|`` (flexlab 0.1.0's rule), or ``"level"``, ``band x |commanded
    level of that step|`` (the workbooks' rule: 4 % of 20 deg is +-0.8 deg).
    """

    time: np.ndarray
    start: np.ndarray  # first sample of each window
    stop: np.ndarray  # one past the last sample
    tail: np.ndarray  # first sample of the tail (last 10 %)
    step_time: np.ndarray
    initial: np.ndarray
    final: np.ndarray
    band: float
    counted: np.ndarray  # bool per window
    window_of_sample: np.ndarray | None = None  # filled by from_steps
    band_rule: str = "step"
    band_abs: np.ndarray | None = None  # filled by from_steps

    @classmethod
    def from_steps(cls, time_s, steps, *, band: float = 0.02, skip_first: bool = True,
                   band_rule: str = "step") -> MetricWindows:
        """Windows of ``steps`` (``Step`` objects) over the sample instants ``time_s``.

        Examples
        --------
        >>> from flexlab.signals import SquareWave
        >>> import numpy as np
        >>> t = np.arange(6000) * 1e-3
        >>> steps = SquareWave(amplitude=np.radians(20), frequency_Hz=0.33).steps(6.0)
        >>> w = MetricWindows.from_steps(t, steps, band=0.04, band_rule="level")
        >>> round(float(np.degrees(w.band_abs[1])), 3), w.band_rule
        (0.8, 'level')
        >>> round(float(np.degrees(MetricWindows.from_steps(t, steps, band=0.04).band_abs[1])), 3)
        1.6
        """
        if not 0 < band < 1:
            raise ValueError(f"settling band must be a fraction in (0, 1), e.g. 0.02; got {band}")
        if band_rule not in BAND_RULES:
            raise ValueError(f"band_rule must be one of {', '.join(BAND_RULES)}; got "
                             f"{band_rule!r}")
        t = np.asarray(time_s, dtype=float)
        rows = []
        for st, end in complete_steps(t, steps):
            idx = np.nonzero((t >= st.time_s - 1e-12) & (t < end))[0]
            if idx.size < 2 or st.size == 0:
                raise ValueError("a step needs a non-zero size and at least two samples")
            rows.append((idx[0], idx[-1] + 1, idx[0] + int(0.9 * idx.size), st.time_s,
                         st.initial, st.final))
        if not rows:
            raise ValueError("the run contains no complete step to measure; record longer")
        cols = list(zip(*rows, strict=True))
        counted = np.ones(len(rows), dtype=bool)
        if skip_first and len(rows) > 1:
            counted[0] = False
        out = cls(t, np.array(cols[0]), np.array(cols[1]), np.array(cols[2]),
                  np.array(cols[3], float), np.array(cols[4], float), np.array(cols[5], float),
                  band, counted, band_rule=band_rule)
        object.__setattr__(out, "window_of_sample", out.sample_window())
        object.__setattr__(out, "band_abs", out.band_limits())
        return out

    def band_limits(self) -> np.ndarray:
        """The absolute settling band of each window (by :attr:`band_rule`)."""
        if self.band_abs is not None:
            return self.band_abs
        ref = self.final if self.band_rule == "level" else self.final - self.initial
        return self.band * np.abs(ref)

    def sample_window(self) -> np.ndarray:
        """Window index of every sample (-1 outside all windows)."""
        if self.window_of_sample is not None:
            return self.window_of_sample
        win = np.full(self.time.size, -1, dtype=np.int64)
        for w, (a, b) in enumerate(zip(self.start, self.stop, strict=True)):
            if np.any(win[a:b] >= 0):
                raise ValueError("metric windows overlap")
            win[a:b] = w
        return win


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Metrics of every run of a batch (shape ``(P, G)``: plants x gains) and, if recorded,
    the trajectories (shape ``(N, P, G)``; ``positions``/``velocities`` ``(N, p, P, G)``).

    Angles in radians; :meth:`spec_values` gives the names and units of the lab specs.
    """

    settling_time_s: np.ndarray
    overshoot_percent: np.ndarray
    steady_state_error: np.ndarray
    max_abs_deflection: np.ndarray
    max_abs_voltage_V: np.ndarray
    stopped_at: np.ndarray  # sample index, -1 when the run was not stopped
    steps: dict[str, np.ndarray]  # per-window metrics, (W, P, G)
    time: np.ndarray
    trajectories: dict[str, np.ndarray] = field(default_factory=dict)
    elapsed_s: float = 0.0
    kernel: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        """``(plants, gains)``."""
        return self.settling_time_s.shape

    def spec_values(self, setup=None) -> dict[str, np.ndarray]:
        """The values a tracking setup's specifications check (display units).

        ``setup`` (a :class:`~flexlab.tracking.TrackingSetup`) names the deflection and
        the position with their units; without it the deflection is an angle in degrees.
        """
        if setup is None:
            defl_key, defl_scale, err_key, err_scale = ("max_abs_deflection_deg", DEG_PER_RAD,
                                                        "steady_state_error_deg", DEG_PER_RAD)
        else:
            defl_key, defl_scale = setup.deflection_key, setup.deflection.scale
            err_key, err_scale = setup.error_key, setup.position.scale
        return {"settling_time_s": self.settling_time_s,
                "overshoot_percent": self.overshoot_percent,
                defl_key: self.max_abs_deflection * defl_scale,
                "max_abs_voltage_V": self.max_abs_voltage_V,
                err_key: np.abs(self.steady_state_error) * err_scale}


class ClosedLoopEngine:
    """Exact-ZOH state-feedback loops of one or more plants, stepped as a batch.

    Parameters
    ----------
    models : LinearModel or sequence of LinearModel
        Continuous single-input plants with the same states and outputs.
    positions : sequence of str
        Measured positions in state order (outputs of the models), e.g. ``("theta", "alpha")``.
    sample_time_s : float
        Controller sample time.
    derivative_cutoff_rad_s : float or sequence of float
        Velocity-filter bandwidths, one for all or one per position.
    zero_at_start : sequence of str
        Positions whose first reading is their zero.
    max_voltage_V : float
        Saturation of the command.
    limits : mapping, optional
        ``{output name: max |reading|}``: a reading beyond it stops the run.
    deflection : str, optional
        The position whose largest magnitude is a metric (default: the second one).
    x0 : array_like, optional
        Initial state of every plant.
    """

    def __init__(self, models, *, positions: Sequence[str], sample_time_s: float,
                 derivative_cutoff_rad_s, zero_at_start: Sequence[str] = (),
                 max_voltage_V: float = 10.0, limits: Mapping[str, float] | None = None,
                 deflection: str | None = None, x0=None) -> None:
        models = batch_models(models)
        ref = models[0]
        self.positions = tuple(positions)
        unknown = [p for p in self.positions if p not in ref.outputs]
        if unknown:
            raise DesignError(f"positions {unknown} are not outputs of the model "
                              f"({', '.join(ref.outputs)})")
        bad_zero = set(zero_at_start) - set(self.positions)
        if bad_zero:
            raise ValueError("zero_at_start names unknown positions: "
                             f"{', '.join(sorted(bad_zero))}")
        self.models = models
        self.dt = float(sample_time_s)
        p = len(self.positions)
        rows = [ref.outputs.index(name) for name in self.positions]
        self.Ad, self.Bd = discretize_batch(models, self.dt)
        self.Cp = np.array([m.C[rows] for m in models])  # (P, p, n)
        cut = np.broadcast_to(np.asarray(derivative_cutoff_rad_s, dtype=float), (p,)).copy()
        if np.any(~(cut > 0)) or np.any(cut * self.dt >= 2.0):
            raise DesignError(f"derivative filter cut-offs must be in (0, {2 / self.dt:g}) rad/s; "
                              f"got {cut.tolist()}")
        wt = cut * self.dt
        self.cutoffs = cut
        self.fa = (2.0 - wt) / (2.0 + wt)
        self.fb = 2.0 * cut / (2.0 + wt)
        self.zero_mask = np.array([name in zero_at_start for name in self.positions], np.int64)
        self.vmax = float(max_voltage_V)
        lim = dict(limits or {})
        extra = set(lim) - set(ref.outputs)
        if extra:
            raise DesignError(f"limits on unknown outputs: {', '.join(sorted(extra))}")
        unmeasured = set(lim) - set(self.positions)
        if unmeasured:
            raise DesignError(f"the engine checks limits on the measured positions only; "
                              f"got {', '.join(sorted(unmeasured))}")
        self.limit = np.array([float(lim.get(name, np.inf)) for name in self.positions])
        defl = deflection if deflection is not None else (self.positions[1] if p > 1 else None)
        self.deflection = defl
        self.defl_index = self.positions.index(defl) if defl is not None else -1
        n = ref.n_states
        self.x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
        self._plant_arrays = tuple(np.ascontiguousarray(a) for a in (self.Ad, self.Bd, self.Cp))
        # the rotary labs (4 states, the two positions are the first two) have their own
        # kernels: the filters folded into one linear update, unrolled
        sel = np.zeros((p, n))
        sel[:, :p] = np.eye(p)
        self._shape = (4, 2) if (n, p) == (4, 2) and np.array_equal(
            self.Cp, np.broadcast_to(sel, self.Cp.shape)) else None
        self._window_cache: tuple = (None, None)
        self._no_record = (np.zeros((1, len(models), p, 1)), np.zeros((1, len(models), p, 1)),
                           np.zeros((1, len(models), 1)), np.zeros((1, len(models), n, 1)))

    @property
    def n_plants(self) -> int:
        """Number of plants ``P``."""
        return len(self.models)

    def run(self, gains, *, setpoint, windows: MetricWindows, partial: bool = False,
            integral_gain=0.0, record: bool = False, use_numba: bool | None = None
            ) -> BatchResult:
        """Run every gain on every plant.

        Parameters
        ----------
        gains : array_like, shape (2p,) or (G, 2p)
            State-feedback gains ``K`` (``u = K (x_d - x)``).
        setpoint : array_like, shape (N,)
            Setpoint of the first position at each sample (``N`` samples are run).
        windows : MetricWindows
            The steps to measure (from the same sample instants).
        partial : bool
            Keep only the gains of the first position and its velocity.
        integral_gain : float or array_like (G,)
            ``ki`` of the integral action (0: none).
        record : bool
            Also return the trajectories (``N x P x G`` per signal).
        use_numba : bool, optional
            Force the numba (True) or numpy (False) kernel; default numba if available.
        """
        p = len(self.positions)
        K = np.asarray(gains, dtype=float)
        if K.ndim == 1:
            K = K[None, :]
        if K.ndim != 2 or K.shape[1] != 2 * p:
            raise DesignError(f"gains need {2 * p} entries each for positions {self.positions}; "
                              f"got shape {np.shape(gains)}")
        if partial:
            from flexlab.control.state_feedback import partial_state_gain

            K = np.array([partial_state_gain(k) for k in K])
        G, P, n = K.shape[0], self.n_plants, self.x0.size
        sp = np.ascontiguousarray(setpoint, dtype=float)
        N = sp.size
        if windows.time.size != N:
            raise ValueError(f"metric windows cover {windows.time.size} samples, the setpoint {N}")
        # per-window arrays, kept while the same windows are passed again
        cached, warr = self._window_cache
        if cached is not windows:
            warr = (windows.sample_window(), np.ascontiguousarray(windows.tail, dtype=np.int64),
                    np.ascontiguousarray(windows.final, dtype=float),
                    np.ascontiguousarray(windows.final - windows.initial, dtype=float),
                    np.ascontiguousarray(windows.stop, dtype=np.int64),
                    np.ascontiguousarray(windows.step_time, dtype=float),
                    np.ascontiguousarray(windows.initial, dtype=float),
                    np.ascontiguousarray(windows.counted, dtype=np.bool_),
                    np.ascontiguousarray(windows.time, dtype=float),
                    np.ascontiguousarray(windows.band_limits(), dtype=float))
            self._window_cache = (windows, warr)
        win_of, tail, final, size = warr[:4]
        # the gains are the last (contiguous) axis of every batch array
        Ad, Bd, Cp = self._plant_arrays
        x0 = np.empty((P, n, G))
        x0[...] = self.x0[None, :, None]
        ki = np.empty(G)
        ki[...] = np.asarray(integral_gain, float)
        W = windows.start.size
        acc = np.empty((6, W, P, G))
        out = kernels.EngineOutputs(np.empty((W, P, G), dtype=np.int64), *acc,
                                    np.empty((P, G), dtype=np.int64))
        if record:
            rec = kernels.EngineRecord(True, np.zeros((N, P, p, G)), np.zeros((N, P, p, G)),
                                       np.zeros((N, P, G)), np.zeros((N, P, n, G)))
        else:  # placeholders the kernels do not touch
            rec = kernels.EngineRecord(False, self._no_record[0], self._no_record[1],
                                       self._no_record[2], self._no_record[3])
        args = (kernels.EnginePlant(Ad, Bd, Cp, x0),
                kernels.EngineControl(np.ascontiguousarray(K.T), ki, self.zero_mask, self.fa,
                                      self.fb, self.limit, sp, self.vmax, self.dt),
                kernels.EngineWindows(win_of, tail, final, size, warr[9], int(self.defl_index)),
                out, rec)
        start = time.perf_counter()
        name = _run_kernel(args, use_numba, G, self._shape)
        elapsed = time.perf_counter() - start
        stop = out.stop
        res = None
        if name.startswith("numba"):
            try:
                res = _metrics_numba(windows, warr, *out)
            except CompileFailed:  # this call only: the numpy metrics
                res = None
        if res is None:
            res = _metrics(windows, *out)
        rec_pos, rec_vel, rec_u, rec_x = rec.pos, rec.vel, rec.u, rec.x
        traj = {}
        if record:
            stopped = (stop[None] >= 0) & (np.arange(N)[:, None, None] >= stop[None])
            traj = {"voltage_demand": rec_u,
                    "voltage": np.where(stopped, 0.0, np.clip(rec_u, -self.vmax, self.vmax)),
                    "positions": rec_pos.transpose(0, 2, 1, 3),
                    "velocities": rec_vel.transpose(0, 2, 1, 3),
                    "states": rec_x.transpose(0, 2, 1, 3),
                    "setpoint": sp}
        return BatchResult(**res, stopped_at=stop, time=windows.time, trajectories=traj,
                           elapsed_s=elapsed, kernel=name)


def _run_kernel(args, use_numba: bool | None, n_gains: int, shape=None) -> str:
    """Run a compiled kernel (the numpy one for this call if it cannot compile) or numpy's."""
    if use_numba is None:
        use_numba = kernels.HAVE_NUMBA
    if use_numba:
        fn = kernels.kernel(True, n_gains=n_gains, shape=shape)
        key = "numba" if n_gains >= kernels.SCALAR_BELOW else "numba-scalar"
        if shape is not None:
            key += " (4x2)"
        try:
            call_compiled(fn, *args, key=key)
        except CompileFailed:  # this call runs numpy; the next one tries numba again
            kernels.kernel_numpy(*args)
            return "numpy (numba failed to compile)"
        return key
    kernels.kernel_numpy(*args)
    return "numpy"


def _metrics_numba(win: MetricWindows, warr, last, e0, e1, over, defl, volt, tail_sum, stop):
    """:func:`_metrics` in one compiled pass (the same numbers)."""
    win_of, tail, final, size, wstop, step_time, initial, counted, t, band_abs = warr
    shape = last.shape
    settle, po, sse = np.empty((3, *shape))
    agg = np.empty((5, *shape[1:]))
    call_compiled(kernels42.finish_metrics, t, step_time, initial, final, wstop, tail, counted,
                  band_abs, last, e0, e1, over, defl, volt, tail_sum, stop, settle, po, sse, agg,
                  key="finish")
    return {"settling_time_s": agg[0], "overshoot_percent": agg[1],
            "steady_state_error": agg[2], "max_abs_deflection": agg[3],
            "max_abs_voltage_V": agg[4],
            "steps": {"settling_time_s": settle, "overshoot_percent": po,
                      "steady_state_error": sse, "max_abs_deflection": defl,
                      "max_abs_voltage_V": volt}}


def finish_metrics(win: MetricWindows, last, e0, e1, over, defl, volt, tail_sum, stop
                   ) -> dict[str, np.ndarray]:
    """The step metrics from the sums a compiled loop accumulated (shapes ``(W, P, G)``).

    ``last`` is each window's last sample outside the band (-1: none), ``e0, e1`` the
    error there and one sample later, ``over`` the largest signed excursion past the
    target, ``defl`` and ``volt`` the largest ``|deflection|`` and ``|demand|``,
    ``tail_sum`` the sum over the window's tail; ``stop (P, G)`` the sample a run was
    stopped (-1: not).  Returns the :class:`BatchResult` metric fields and ``steps``.
    """
    return _metrics(win, last, e0, e1, over, defl, volt, tail_sum, stop)


def _metrics(win: MetricWindows, last, e0, e1, over, defl, volt, tail_sum, stop):
    t = win.time
    size = (win.final - win.initial)[:, None, None]
    lim = win.band_limits()[:, None, None]
    end_last = (win.stop - 1)[:, None, None]
    safe = np.clip(last, 0, t.size - 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(e0 != e1, (e0 - lim) / (e0 - e1), 0.0)
    settle = t[safe] + frac * (t[safe + 1] - t[safe]) - win.step_time[:, None, None]
    settle = np.where(last < 0, 0.0, np.where(last == end_last, np.inf, settle))
    po = np.maximum(0.0, over) / np.abs(size) * 100.0
    count = (win.stop - win.tail)[:, None, None]
    sse = win.final[:, None, None] - tail_sum / count
    c = win.counted
    bad = stop >= 0
    worst_sse = np.take_along_axis(sse[c], np.argmax(np.abs(sse[c]), axis=0)[None], 0)[0]
    out = {
        "settling_time_s": np.where(bad, np.inf, settle[c].max(axis=0)),
        "overshoot_percent": np.where(bad, np.inf, po[c].max(axis=0)),
        "steady_state_error": np.where(bad, np.nan, worst_sse),
        "max_abs_deflection": np.where(bad, np.inf, defl[c].max(axis=0)),
        "max_abs_voltage_V": np.where(bad, np.inf, volt[c].max(axis=0)),
    }
    steps = {"settling_time_s": settle, "overshoot_percent": po, "steady_state_error": sse,
             "max_abs_deflection": defl, "max_abs_voltage_V": volt}
    out["steps"] = steps
    return out


def tracking_engine(models, setup, *, positions: Sequence[str], sample_time_s: float,
                    derivative_cutoff_rad_s, zero_at_start: Sequence[str] = (),
                    max_voltage_V: float = 10.0) -> tuple[ClosedLoopEngine, np.ndarray,
                                                          MetricWindows]:
    """An engine, the setpoint samples and the metric windows of a lab's tracking setup.

    ``setup`` is a :class:`~flexlab.tracking.TrackingSetup`: its setpoint, duration,
    settling band, safety limits and deflection signal are used as ``run_tracking`` uses
    them on a linear-model rig.
    """
    from flexlab.signals import sample_times

    t = sample_times(setup.duration_s, sample_time_s)
    engine = ClosedLoopEngine(models, positions=positions, sample_time_s=sample_time_s,
                              derivative_cutoff_rad_s=derivative_cutoff_rad_s,
                              zero_at_start=zero_at_start, max_voltage_V=max_voltage_V,
                              limits=dict(setup.limits.max_abs),
                              deflection=setup.deflection.signal)
    windows = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s),
                                       band=setup.settling_band,
                                       band_rule=setup.band_rule)
    return engine, setup.setpoint(t), windows
