"""The studio's state and computations, without a page: design, simulate, band, log, rig.

A :class:`TuningSession` holds one lab's design loop: the current knob values, the last
good design with its simulated tracking stage, the errors of bad entries (by knob),
the uncertainty band, the runs on a rig and the tuning log.  The page
(:mod:`flexlab.interactive.page`) only draws what a session computes, so everything the
page shows can be checked here, and the benchmark times exactly what a slider move costs.

Examples
--------
>>> s = TuningSession("rotary-flexible-link", band=False)
>>> s.set(q1=400, q2=700, q3=3, q4=0.5).ok
True
>>> bad = s.set(r=-1)
>>> bad.ok, bad.knob, bad.message
(False, 'r', 'input weight R must be positive; got -1')
>>> s.values["r"], len(s.log)        # the last good design stays
(1.0, 2)
"""

from __future__ import annotations

import contextlib
import csv
import io
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.design.tuning_log import append_tuning_log, tuning_row
from flexlab.errors import DesignError, FlexlabError
from flexlab.labs.design_space import WEIGHT_GROUPS
from flexlab.labs.parts import LabDesign
from flexlab.simulation import simulate_batch
from flexlab.tracking import TrackingStage, run_tracking

__all__ = ["Band", "Evaluation", "Outcome", "TuningSession", "blas_single_thread",
           "plot_stride"]

#: Largest number of points a plotted trace gets (the runs are decimated by a stride).
MAX_PLOT_POINTS = 2000


def plot_stride(n_samples: int) -> int:
    """Every how many samples a plotted trace keeps one (``ceil(n / MAX_PLOT_POINTS)``).

    Examples
    --------
    >>> plot_stride(6060), plot_stride(1500)
    (4, 1)
    """
    return max(1, -(-int(n_samples) // MAX_PLOT_POINTS))


_BLAS = None


def blas_single_thread():
    """A context in which numpy's and scipy's BLAS use one thread (when threadpoolctl is
    installed; it comes with the ``studio`` extra).

    The studio's matrices are 4x4 or 5x5: a multi-threaded OpenBLAS makes each product
    10-20 times slower on a busy machine, which alone would cost the 50 ms a slider move
    may take.
    """
    global _BLAS
    if _BLAS is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:
            _BLAS = False
        else:
            _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas") if _BLAS else contextlib.nullcontext()


@dataclass(frozen=True, eq=False)
class Band:
    """The response of one design over the plants of the uncertainty band.

    Attributes
    ----------
    stages : tuple of TrackingStage
        One per plant (named by the plant's label).
    worst : dict
        The largest value of every specification's metric over the plants (display
        units), by spec key.
    passed : bool
        Whether every plant meets every specification.
    elapsed_s : float
        Time the batch took.
    """

    stages: tuple[TrackingStage, ...]
    worst: dict[str, float]
    passed: bool
    elapsed_s: float

    @property
    def labels(self) -> tuple[str, ...]:
        """The plants' labels."""
        return tuple(s.name for s in self.stages)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One good design and its simulation.

    Attributes
    ----------
    values : dict
        The knob and choice values it was designed from.
    design : LabDesign
        The lab's design and controller.
    stage : TrackingStage
        The tracking experiment simulated on the design model.
    timings_s : dict
        ``design``, ``simulation`` (and ``band`` once computed) in seconds.
    number : int
        Its place in the session (1, 2, ...).
    """

    values: dict[str, Any]
    design: LabDesign
    stage: TrackingStage
    timings_s: dict[str, float]
    number: int

    @property
    def path(self) -> str:
        """Which simulation path ran (``compiled engine`` or ``Python loop``)."""
        return str(self.stage.run.meta.get("simulation_path", ""))

    @property
    def poles(self) -> np.ndarray:
        """The closed-loop poles of the design model."""
        return np.asarray(self.design.design.closed_loop_poles)

    @property
    def integral_gain(self) -> float:
        """``Ki`` of a design with integral action, else 0."""
        return float(self.design.controller.get("integral_gain", 0.0))


@dataclass(frozen=True)
class Outcome:
    """What a change did: a new evaluation, or the error and the control it belongs to."""

    ok: bool
    evaluation: Evaluation | None
    knob: str | None = None
    message: str | None = None


@dataclass
class _RigRun:
    label: str
    stage: TrackingStage
    number: int
    values: dict[str, Any] = field(default_factory=dict)


class TuningSession:
    """One lab's design loop: knob values -> design -> simulation (+ band, log, rig).

    Parameters
    ----------
    lab : Lab or str
        A lab with a design space (``Lab.design_space``).
    params : ParameterSet, optional
        The design model's parameters (default: nominal).
    values : mapping, optional
        Starting knob values (default: the design space's).
    band : bool
        Compute the uncertainty band with every design (``False``: on request,
        :meth:`compute_band`).
    sample_time_s : float
        The loop's sample time.
    log_path : path, optional
        Also append every design to this CSV tuning log (as ``design lqr --log``).

    Raises
    ------
    DesignError
        For a lab without a design space, or bad starting values.
    """

    def __init__(self, lab, *, params=None, values: Mapping[str, Any] | None = None,
                 band: bool = True, sample_time_s: float = 1e-3, log_path=None) -> None:
        if isinstance(lab, str):
            from flexlab.labs.registry import load_lab

            lab = load_lab(lab)
        if lab.design_space is None:
            raise DesignError(f"{lab.id} has no design space for the studio "
                              "(Lab.design_space)")
        self.lab = lab
        self.space = lab.design_space()
        self.params = params if params is not None else lab.nominal_parameters()
        self.setup = lab.config_type().tracking_setup()
        self.sample_time_s = float(sample_time_s)
        self.with_band = bool(band)
        self.log_path = log_path
        self.errors: dict[str, str] = {}
        self.log: list[dict[str, str]] = []
        self.rig_runs: list[_RigRun] = []
        self.band: Band | None = None
        self._lock = threading.Lock()
        self._count = 0
        self.current: Evaluation | None = None
        first = self._evaluate(self.space.check(values or {}))
        self.values = dict(first.values)

    # -- the design loop ------------------------------------------------------------------

    def _evaluate(self, values: dict[str, Any]) -> Evaluation:
        with blas_single_thread():
            t0 = time.perf_counter()
            design = self.space.design(self.params, values)
            t1 = time.perf_counter()
            stage = simulate_batch(self.lab, design, plants=[("simulation", design.parameters)],
                                   setup=self.setup, sample_time_s=self.sample_time_s)[0]
            t2 = time.perf_counter()
        with self._lock:
            self._count += 1
            ev = Evaluation(dict(values), design, stage,
                            {"design": t1 - t0, "simulation": t2 - t1}, self._count)
            self.current, self.band = ev, None
        self._log(ev)
        if self.with_band:
            self.compute_band(ev)
        return ev

    def set(self, **changes: Any) -> Outcome:
        """Change knobs or choices, redesign and re-simulate.

        A bad entry leaves the last good design in place and returns the lab's own
        message with the control it belongs to (the one changed; for a design error
        with several changes, the first).
        """
        if not changes:
            return Outcome(True, self.current)
        return self._try({**self.values, **changes}, next(iter(changes)))

    def apply_preset(self, name: str) -> Outcome:
        """The values of a preset (see ``DesignSpace.presets``)."""
        try:
            values = self.space.preset(name)
        except DesignError as exc:
            return self._fail("preset", exc)
        return self._try(values, "preset")

    def apply_bryson(self, maxima: Mapping[str, float]) -> Outcome:
        """Q and R from Bryson's rule for ``maxima`` (largest ``|x_i|``, ``|Vm|``, SI)."""
        from flexlab.design.bryson import bryson_weights

        try:
            model = self.lab.linear_model(self.params)
            w = bryson_weights(maxima, model=model)
        except DesignError as exc:
            return self._fail("bryson", exc)
        q_knobs = [k.name for k in self.space.knobs if k.group == "Q"][:len(w.q)]
        r_knobs = [k.name for k in self.space.knobs if k.group == "R"]
        values = {**self.values, **dict(zip(q_knobs, w.q, strict=True)), r_knobs[0]: w.r}
        return self._try(values, "bryson")

    def _try(self, values: dict[str, Any], knob: str) -> Outcome:
        try:
            checked = self.space.check(values)
            ev = self._evaluate(checked)
        except DesignError as exc:
            return self._fail(getattr(exc, "knob", None) or knob, exc)
        self.values = dict(ev.values)
        self.errors.clear()
        return Outcome(True, ev)

    def _fail(self, knob: str, exc: Exception) -> Outcome:
        self.errors = {knob: str(exc)}
        return Outcome(False, self.current, knob, str(exc))

    # -- the band ------------------------------------------------------------------------

    def plants(self) -> tuple[tuple[str, Mapping[str, float]], ...]:
        """The uncertainty band's plants (label, parameter overrides)."""
        family = self.space.plant_family
        return tuple(family(self.params)) if family else ()

    def compute_band(self, evaluation: Evaluation | None = None) -> Band | None:
        """The current (or ``evaluation``'s) design on every plant of the band.

        Stored as :attr:`band` only while ``evaluation`` is still the current one.
        """
        ev = evaluation or self.current
        plants = self.plants()
        if ev is None or not plants:
            return None
        with blas_single_thread():
            t0 = time.perf_counter()
            stages = simulate_batch(self.lab, ev.design, plants=plants, setup=self.setup,
                                    sample_time_s=self.sample_time_s)
            elapsed = time.perf_counter() - t0
        worst = {key: max(s.specs[key].value for s in (ev.stage, *stages))
                 for key in ev.stage.specs}
        band = Band(stages, worst, all(s.passed for s in stages), elapsed)
        with self._lock:
            if self.current is ev:
                self.band = band
                ev.timings_s["band"] = elapsed
        return band

    # -- the rigs ------------------------------------------------------------------------

    def real_rig_available(self) -> tuple[bool, str]:
        """Whether a real rig can be opened, and the lab's own message when it cannot."""
        try:
            self.lab.real_rig_factory()
        except FlexlabError as exc:
            return False, str(exc)
        return True, "a real rig is configured"

    def run_on_rig(self, kind: str = "virtual", *, seed: int = 0) -> TrackingStage:
        """The lab's tracking experiment with the current design on a rig.

        ``kind`` is ``"virtual"`` (the twin of ``seed``) or ``"real"`` (the lab's HIL rig;
        the caller asks the person first).  The loop's safety applies as in ``flexlab
        run``.  Raises the lab's one-line error when the rig cannot be opened.
        """
        ev = self.current
        if kind == "virtual":
            rig, label = self.lab.make_virtual_rig(int(seed), self.sample_time_s), \
                f"virtual rig (seed {int(seed)})"
        elif kind == "real":
            rig, label = self.lab.real_rig_factory()(), "real rig"
        else:
            raise DesignError(f"kind must be 'virtual' or 'real'; got {kind!r}")
        dt = rig.sample_time_s
        ctrl = ev.design.make_controller(self.setup.setpoint_samples(dt), sample_time_s=dt,
                                         max_voltage_V=rig.max_voltage_V)
        stage = run_tracking(label, rig, ctrl, self.setup, meta={"design": ev.design.rule})
        with self._lock:
            self.rig_runs.append(_RigRun(label, stage, ev.number, dict(ev.values)))
        return stage

    # -- the tuning log ------------------------------------------------------------------

    def _log(self, ev: Evaluation) -> None:
        """Append ``ev`` to the log: ``design lqr --log``'s columns (the active Q and R
        knobs as ``q`` and ``r``), then the lab's other knobs (empty when inactive) and
        choices, ``Ki`` for a design with integral action, the specifications' metrics and
        ``all_specs_pass``."""
        q, r = self.space.weights(ev.values)
        active = self.space.active_knobs(ev.values)
        details: dict[str, Any] = {k.name: (ev.values[k.name] if k.name in active else "")
                                   for k in self.space.knobs if k.group not in WEIGHT_GROUPS}
        details.update({c.name: ev.values[c.name] for c in self.space.choices})
        if "integral_gain" in ev.design.controller:
            details["Ki"] = ev.integral_gain
        values = self.setup.spec_values(ev.stage.metrics)
        details.update({s.metric: float(values[s.metric]) for s in self.setup.specs})
        details["all_specs_pass"] = ev.stage.passed
        row = tuning_row(lab=self.lab.id, q=q, r=r, gain=ev.design.gain, metrics=details)
        with self._lock:
            self.log.append(row)
        if self.log_path is not None:
            append_tuning_log(self.log_path, row)

    def log_csv(self) -> str:
        """The tuning log as CSV text, in the layout ``append_tuning_log`` writes."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        with self._lock:
            rows = list(self.log)
        if not rows:
            return ""
        columns = list(rows[0])
        buf.write(",".join(columns) + "\n")
        for row in rows:
            writer.writerow([row[c] for c in columns])
        return buf.getvalue()
