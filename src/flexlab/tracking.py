"""The tracking experiment every lab shares: a square-wave setpoint, one run, its metrics.

Each lab tracks a square wave with a closed loop and checks the same kind of
specifications on the tracked position (settling time, overshoot, steady-state error),
on a deflection (the link, the arm, the spring) and on the voltage demand.  What
differs between the labs is data, not code: which signal is the position and which
the deflection, and in which unit people read them (degrees for the rotary labs,
millimetres for the carts).  A :class:`TrackingSetup` holds that data;
:func:`run_tracking` runs any controller against any rig with it and returns a
:class:`TrackingStage`.

Examples
--------
>>> import numpy as np
>>> from flexlab.analysis.specs import Spec
>>> from flexlab.signals import SquareWave
>>> setup = TrackingSetup(setpoint=SquareWave(amplitude=np.radians(30), frequency_Hz=0.33),
...                       duration_s=6.06, settling_band=0.02,
...                       specs=(Spec("deflection", "Link deflection",
...                                   "max_abs_deflection_deg", 10.0, "deg"),))
>>> setup.deflection_key, setup.error_key
('max_abs_deflection_deg', 'steady_state_error_deg')
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.analysis.specs import Spec, SpecResult, check_specs
from flexlab.analysis.step_metrics import TrackingMetrics, tracking_metrics
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import Controller, SafetyLimits, run_experiment
from flexlab.runs import Run
from flexlab.signals import SquareWave, measured_slew_per_s, sample_times
from flexlab.units import DEG_PER_RAD

__all__ = ["Quantity", "TrackingSetup", "TrackingStage", "angle", "failed_metrics", "length",
           "run_tracking", "stage_of_run"]


@dataclass(frozen=True)
class Quantity:
    """A recorded signal and how people read it.

    Attributes
    ----------
    signal : str
        Name of the signal in a :class:`~flexlab.runs.Run` (SI units).
    label : str
        What it is, for tables and figures (``"link deflection α"``).
    unit : str
        Display unit (``"deg"``, ``"mm"``).
    scale : float
        Display value = ``scale`` x SI value.
    """

    signal: str
    label: str
    unit: str
    scale: float

    def show(self, value_si: float) -> float:
        """``value_si`` in the display unit."""
        return value_si * self.scale


def angle(signal: str, label: str) -> Quantity:
    """An angle recorded in radians, shown in degrees."""
    return Quantity(signal, label, "deg", DEG_PER_RAD)


def length(signal: str, label: str) -> Quantity:
    """A length recorded in metres, shown in millimetres."""
    return Quantity(signal, label, "mm", 1e3)


@dataclass(frozen=True)
class TrackingSetup:
    """The tracking experiment of a lab: setpoint, duration, band, specs, limits, signals.

    Attributes
    ----------
    setpoint : SquareWave
        The tracked position's setpoint (SI units).
    duration_s : float
        Length of the run.
    settling_band : float
        Settling band as a fraction (0.02 = 2 %).
    specs : sequence of Spec
        The lab's specifications; their ``metric`` names are keys of
        :meth:`spec_values` (``settling_time_s``, ``overshoot_percent``,
        :attr:`deflection_key`, ``max_abs_voltage_V``, :attr:`error_key`).
    limits : SafetyLimits
        Software limits checked on every sample.
    position, deflection : Quantity
        The tracked position and the deflection whose largest magnitude is a metric.
    derived : mapping
        Signals computed after the run as differences, ``{name: (a, b)}`` for
        ``name = a - b`` (the cart's spring deflection ``dx = x_2 - x_c``).
    band_rule : {"step", "level"}
        What ``settling_band`` is a fraction of: the step size, or the commanded level
        (the workbooks' rule; :data:`flexlab.analysis.step_metrics.BAND_RULES`).  Each
        stage also reports the settling time by the other rule, labelled.
    """

    setpoint: SquareWave
    duration_s: float
    settling_band: float
    specs: Sequence[Spec]
    limits: SafetyLimits = field(default_factory=SafetyLimits)
    position: Quantity = field(default_factory=lambda: angle("theta", "servo angle θ"))
    deflection: Quantity = field(default_factory=lambda: angle("alpha", "link deflection α"))
    derived: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    band_rule: str = "step"

    @property
    def other_band_rule(self) -> str:
        """The band rule reported beside :attr:`band_rule`."""
        return "step" if self.band_rule == "level" else "level"

    @property
    def deflection_key(self) -> str:
        """Name of the deflection metric, with its unit (``max_abs_deflection_deg``)."""
        return f"max_abs_deflection_{self.deflection.unit}"

    @property
    def error_key(self) -> str:
        """Name of the steady-state error, with its unit (``steady_state_error_mm``)."""
        return f"steady_state_error_{self.position.unit}"

    def setpoint_samples(self, sample_time_s: float) -> np.ndarray:
        """The setpoint at every sample of the run."""
        return self.setpoint(sample_times(self.duration_s, sample_time_s))

    def spec_values(self, metrics: TrackingMetrics) -> dict[str, float]:
        """The values the specifications are checked on, in display units.

        The steady-state error is its magnitude here (a limit on how far off the
        position ends); :meth:`TrackingStage.to_dict` keeps its sign.
        """
        return {"settling_time_s": metrics.settling_time_s,
                "overshoot_percent": metrics.overshoot_percent,
                self.deflection_key: self.deflection.show(metrics.max_abs_deflection),
                "max_abs_voltage_V": metrics.max_abs_voltage_V,
                self.error_key: abs(self.position.show(metrics.steady_state_error))}


@dataclass(frozen=True, eq=False)
class TrackingStage:
    """One closed-loop tracking run with its metrics and specification checks."""

    name: str
    run: Run
    metrics: TrackingMetrics
    specs: dict[str, SpecResult]
    setup: TrackingSetup
    #: The run measured by the setup's other band rule (``None``: not measurable, e.g.
    #: a step to 0 has no level band).
    other_band: TrackingMetrics | None = None

    @property
    def passed(self) -> bool:
        """Whether every specification passed."""
        return all(v.passed for v in self.specs.values())

    @property
    def stop_reason(self) -> str | None:
        """Why a safety limit stopped the run, or ``None``."""
        return self.run.meta.get("stop_reason")

    def to_dict(self) -> dict[str, Any]:
        """The stage as results.json reports it (display units in the key names)."""
        m, s = self.metrics, self.setup
        pos, defl = s.position, s.deflection
        u = pos.unit
        other = {} if self.other_band is None else {
            f"settling_time_{self.other_band.band_rule}_band_s": self.other_band.settling_time_s}
        setpoint = self.run.signals.get("setpoint")
        slew = math.nan
        if setpoint is not None and setpoint.size > 1 and np.all(np.isfinite(setpoint)):
            slew = pos.show(measured_slew_per_s(self.run.time, setpoint))
        return {
            "settling_time_s": m.settling_time_s,
            "settling_band_rule": m.band_rule,
            **other,
            f"setpoint_measured_slew_{u}_s": slew,
            "overshoot_percent": m.overshoot_percent,
            s.deflection_key: defl.show(m.max_abs_deflection),
            "max_abs_voltage_V": m.max_abs_voltage_V,
            s.error_key: pos.show(m.steady_state_error),
            "settling_band_percent": m.band * 100,
            "metrics_rule": m.rule,
            "specs": {k: v.to_dict() for k, v in self.specs.items()},
            "all_specs_pass": self.passed,
            "steps": [
                {"start_s": st.start_s, f"from_{u}": pos.show(st.initial),
                 f"to_{u}": pos.show(st.final), "settling_time_s": st.settling_time_s,
                 "overshoot_percent": st.overshoot_percent,
                 s.error_key: pos.show(st.steady_state_error),
                 s.deflection_key: defl.show(st.max_abs_deflection),
                 "max_abs_voltage_V": st.max_abs_voltage_V}
                for st in m.steps
            ],
            "stop_reason": self.stop_reason,
            "controller": self.run.meta.get("controller"),
        }

    def brief(self) -> dict[str, Any]:
        """The headline numbers: the four metrics, the verdict and the stop reason."""
        d = self.to_dict()
        keys = ("settling_time_s", "overshoot_percent", self.setup.deflection_key,
                "max_abs_voltage_V", "all_specs_pass", "stop_reason")
        return {k: d[k] for k in keys}


def failed_metrics(band: float, band_rule: str = "step") -> TrackingMetrics:
    """Metrics of a run a safety limit stopped: every specification fails."""
    inf = float("inf")
    return TrackingMetrics(inf, inf, float("nan"), inf, inf, band, (),
                           "run stopped by a safety limit: not measured", band_rule=band_rule)


def run_tracking(name: str, rig: Rig, controller: Controller, setup: TrackingSetup, *,
                 meta: Mapping[str, Any] | None = None, bench: Any = None,
                 step: Any = None) -> TrackingStage:
    """Run ``controller`` on ``rig`` for ``setup`` and check the specifications.

    The controller tracks ``setup.setpoint`` (build it with
    :meth:`TrackingSetup.setpoint_samples`).  The voltage metric is the controller's
    demand before the +-limit clip (the ``voltage_demand`` signal), so a design that
    would saturate the amplifier fails the voltage specification.  A run that a
    safety limit stopped fails every specification.

    With ``bench`` (a :class:`~flexlab.bench.session.LabBench`) the stage goes through
    it: ``step`` asked first, the run handed over as it ends.
    """
    if bench is not None:
        run = bench.run(rig, controller, stage=name, duration_s=setup.duration_s, step=step,
                        limits=setup.limits, meta=meta)
    else:
        run = run_experiment(rig, controller, duration_s=setup.duration_s,
                             limits=setup.limits, meta={"stage": name, **(meta or {})})
    describe = getattr(controller, "describe", None)
    if callable(describe):
        run.meta["controller"] = describe()  # after the run: includes the zeros taken
    return stage_of_run(name, run, setup)


def stage_of_run(name: str, run: Run, setup: TrackingSetup) -> TrackingStage:
    """The stage of a recorded tracking run: the setup's derived signals added, the metrics
    (every specification fails when a safety limit stopped the run) and the checks."""
    if setup.derived:
        run = run.with_signals(**{k: run[a] - run[b] for k, (a, b) in setup.derived.items()})
    other = None
    if run.meta.get("stop_reason"):
        metrics = failed_metrics(setup.settling_band, setup.band_rule)
    else:
        steps = setup.setpoint.steps(setup.duration_s)

        def measure(rule: str) -> TrackingMetrics:
            return tracking_metrics(run.time, run[setup.position.signal], steps=steps,
                                    band=setup.settling_band, band_rule=rule,
                                    deflection=run[setup.deflection.signal],
                                    voltage=run["voltage_demand"])

        metrics = measure(setup.band_rule)
        try:
            other = measure(setup.other_band_rule)
        except ValueError:  # a step to 0 has no level band
            other = None
    return TrackingStage(name, run, metrics, check_specs(setup.specs, setup.spec_values(metrics)),
                         setup, other)


def voltage_ripple_rms(run: Run, *, window_s: float = 0.02) -> float:
    """RMS of a run's voltage demand about its moving average over ``window_s``: how much
    estimator noise (encoder counts, gauge noise) reaches the motor.

    Examples
    --------
    >>> k = np.arange(2000)  # +-0.1 V flipping every 2 ms about a steady 0 V
    >>> run = Run(k * 1e-3, {"voltage_demand": 0.1 * np.where(k // 2 % 2, -1.0, 1.0)},
    ...           {"sample_time_s": 1e-3})
    >>> round(voltage_ripple_rms(run), 3)
    0.1
    """
    v = np.asarray(run["voltage_demand"], dtype=float)
    n = max(1, int(round(window_s / run.meta["sample_time_s"])))
    if v.size <= 2 * n or not np.all(np.isfinite(v)):
        return float("nan")
    smooth = np.convolve(v, np.ones(n) / n, mode="same")
    return float(np.sqrt(np.mean((v - smooth)[n:-n] ** 2)))
