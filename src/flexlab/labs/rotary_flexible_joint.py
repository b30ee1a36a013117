"""The Rotary Flexible Joint lab (workbook 001, sections 2 and 3) as one procedure.

1. sine sweep: the servo tracks a 1 -> 5 Hz sweep (a stiff PD loop on theta) while the
   arm swings; the power spectrum of alpha peaks at the natural frequency, and with
   the arm inertia (parallel-axis theorem) it gives ``Ks = Jarm wn^2`` (sec. 2.3.1);
2. the lumped model with the identified ``Ks``: A, B, C, D, open-loop poles,
   stability, controllability (sec. 2.3.2, 3.2.1-3.2.2);
3. model validation: a voltage step and a pulse into rig and model side by side;
4. pole placement through the companion form (sec. 3.2.3-3.2.5) for zeta = 0.6,
   wn = 20 rad/s and the extra poles -30 and -40, checked against scipy;
5. closed-loop simulation (sec. 3.4.2) and the rig with full-state (sec. 3.4.3) and
   partial-state feedback (sec. 3.4.4), velocities from high-gain observers, tracking
   a +-20 deg, 0.33 Hz rate-limited square wave and checked against sec. 3.1;
6. for comparison, full-state feedback on the rig with first-order filtered
   derivatives instead of the observers.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from flexlab.analysis.specs import Spec
from flexlab.bench import steps
from flexlab.bench.session import LabBench
from flexlab.control.observer import HighGainObserver
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.place import desired_poles, place
from flexlab.errors import DesignError
from flexlab.identify.sweep import identify_sweep
from flexlab.labs import base
from flexlab.labs.base import Lab, LabResult, OscillatingBody, quanser_rig_factory
from flexlab.labs.parts import DesignPart, IdentificationPart, LabDesign, ModelPart
from flexlab.labs.registry import info_of
from flexlab.labs.rotary_designs import check_estimation
from flexlab.labs.rotary_flexible_joint_tuning import tuning_problem
from flexlab.labs.validation import run_validation
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.params.rotflex import rotary_flexible_joint_nominal
from flexlab.plants import rotary_flexible_joint as plant
from flexlab.report.text import stage_line
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.signals import Chirp, sample_times, workbook_square_wave
from flexlab.tracking import (
    TrackingSetup,
    TrackingStage,
    angle,
    run_tracking,
    voltage_ripple_rms,
)
from flexlab.units import RAD_PER_DEG

#: Specifications of workbook 001, sec. 3.1 (4 % settling band).
SPECS = (
    Spec("settling_time", "Servo angle settling time", "settling_time_s", 0.5, "s"),
    Spec("overshoot", "Servo angle percent overshoot", "overshoot_percent", 5.0, "%"),
    Spec("deflection", "Maximum arm deflection", "max_abs_deflection_deg", 12.5, "deg"),
    Spec("voltage", "Maximum motor voltage", "max_abs_voltage_V", 10.0, "V"),
)

#: Software limit on the joint's deflection: beyond it the output goes to 0 V.
ARM_LIMIT_RAD = 30.0 * RAD_PER_DEG

#: Observer (and comparison filter) bandwidths for theta_dot and alpha_dot (rad/s).  Both
#: angles come from encoders, so no bending mode limits the alpha_dot bandwidth.
DEFAULT_OBSERVER_CUTOFFS_RAD_S = (2 * np.pi * 50.0, 2 * np.pi * 50.0)

POSITIONS = ("theta", "alpha")
CONTROL_LAW = "u = K (x_d - x), x_d = [theta_d, 0, 0, 0]"


#: The lab's nominal design parameters (workbook 001 sec. 2.3.1).
nominal_parameters = rotary_flexible_joint_nominal


def oscillating_body(params: Mapping[str, float]) -> OscillatingBody:
    """The arm swings in the sweep: its inertia ``Jarm`` (parallel-axis theorem)."""
    return OscillatingBody(params["Jarm"], "rotary",
                           f"Jarm of the ROTFLEX arm ({params['Jarm']:.6g} kg*m^2)")


#: Voltage-input lumped model of the joint.
linear_model = plant.linear_model


@dataclass(frozen=True, kw_only=True)
class RotaryFlexibleJointConfig(base.LabConfig):
    """Options of the joint lab run (keyword-only; unknown names are errors).

    Attributes
    ----------
    poles : tuple of complex, optional
        The four closed-loop poles; default from ``zeta``, ``wn`` and ``extra_poles``.
    zeta, wn, extra_poles : float, float, tuple
        Dominant pair and non-dominant poles.  Default 0.75, 14 rad/s, -30, -40: the
        workbook's -30 and -40 with a slower, better damped dominant pair than its
        0.6, 20 rad/s (sec. 3.1), whose gain asks about 12.5 V of the amplifier and
        swings the arm to 16 deg at the workbook's 2000 deg/s edges (a named deviation;
        see :mod:`flexlab.labs.rotary_designs`).  The workbook's poles are still designed,
        simulated and run as ``workbook_design``.
    amplitude_deg, frequency_Hz : float
        The square-wave setpoint (+-20 deg, 0.33 Hz, sec. 3.4.2).
    slew_per_s : float or None
        The rate limiter's slew on the unit wave (seed 003's 100 /s: 2000 deg/s at
        20 deg); ``None`` for a plain square wave.
    rate_limit_deg_s : float or None
        A rate limit on the output instead (deg/s; flexlab 0.1.0 used 286.5).
    tracking_duration_s : float
        Length of each closed-loop run (10 s: the simulation keeps "the last 10
        seconds", sec. 3.4.2).
    settling_band : float
        Settling band as a fraction (0.04 = 4 %, sec. 3.1).
    band_rule : {"level", "step"}
        The band as a fraction of the steady-state level (sec. 3.1: "20 +- 0.8
        degrees") or of the step size (flexlab 0.1.0).
    estimator : {"kalman", "high-gain-observer", "filtered-derivative"}
        The state estimate of the simulation and rig stages (the Kalman filter of the
        identified model is a named deviation); the other two run beside it.
    observer_cutoff_rad_s : tuple of float
        Bandwidths of the high-gain observers of theta_dot and alpha_dot; the comparison
        run uses first-order filtered derivatives with the same bandwidths.
    sweep_amplitude_deg, sweep_start_Hz, sweep_stop_Hz, sweep_duration_s : float
        The sine sweep of the servo angle (sec. 2.3.1: 1 -> 5 Hz over 15 s).
    sweep_kp_V_per_rad, sweep_kd_Vs_per_rad : float
        The PD loop that makes the servo track the sweep.  It is stiff so that the
        servo barely yields to the arm: the spectrum's peak then sits at the
        joint's frequency with the servo held (see docs/labs/rotary-flexible-joint.md).
    validation_step_V, validation_pulse_V : float
        Inputs of the model validation.
    """

    poles: tuple[complex, ...] | None = None
    zeta: float = 0.75
    wn: float = 14.0
    extra_poles: tuple[float, ...] = (-30.0, -40.0)
    amplitude_deg: float = 20.0
    frequency_Hz: float = 0.33
    slew_per_s: float | None = 100.0
    rate_limit_deg_s: float | None = None
    tracking_duration_s: float = 10.0
    settling_band: float = 0.04
    band_rule: str = "level"
    estimator: str = "kalman"
    observer_cutoff_rad_s: tuple[float, float] = DEFAULT_OBSERVER_CUTOFFS_RAD_S
    sweep_amplitude_deg: float = 0.5
    sweep_start_Hz: float = 1.0
    sweep_stop_Hz: float = 5.0
    sweep_duration_s: float = 15.0
    sweep_kp_V_per_rad: float = 300.0
    sweep_kd_Vs_per_rad: float = 4.0
    validation_step_V: float = 1.0
    validation_pulse_V: float = 3.0

    def desired_poles(self) -> list[complex]:
        """The poles to place."""
        if self.poles is not None:
            return [complex(p) for p in self.poles]
        return desired_poles(zeta=self.zeta, wn=self.wn, extra=self.extra_poles)

    def tracking_setup(self) -> TrackingSetup:
        """The square-wave tracking experiment with the lab's specs and limits."""
        rate = None if self.rate_limit_deg_s is None else self.rate_limit_deg_s * RAD_PER_DEG
        wave = workbook_square_wave(self.amplitude_deg * RAD_PER_DEG,
                                    frequency_Hz=self.frequency_Hz, slew_per_s=self.slew_per_s,
                                    rate_limit_per_s=rate)
        return TrackingSetup(setpoint=wave, duration_s=self.tracking_duration_s,
                             settling_band=self.settling_band, specs=SPECS,
                             limits=SafetyLimits({"alpha": ARM_LIMIT_RAD}),
                             position=angle("theta", "servo angle θ"),
                             deflection=angle("alpha", "arm deflection α"),
                             band_rule=self.band_rule)


#: The name the lab's configuration had in flexlab 0.1.0.
LabConfig = RotaryFlexibleJointConfig


def check_config(config: RotaryFlexibleJointConfig) -> None:
    """Refuse bad options before any experiment runs (raises DesignError)."""
    poles = config.desired_poles()
    if len(poles) != 4:
        raise DesignError(f"the joint model has 4 states, so give 4 poles; got {len(poles)}")
    if any(p.real >= 0 for p in poles):
        raise DesignError(f"every pole must lie in the left half-plane; got "
                          f"{', '.join(str(p) for p in poles)}")
    check_estimation(config.estimator, ESTIMATORS, config.band_rule)
    if not (config.sweep_start_Hz > 0 and config.sweep_stop_Hz > config.sweep_start_Hz):
        raise DesignError(f"the sweep needs 0 < start < stop; got {config.sweep_start_Hz:g} -> "
                          f"{config.sweep_stop_Hz:g} Hz")


#: The lab's Quanser HIL rig: ``(wiring=None, *, prompter=None) -> (() -> HILRig)``.
real_rig_factory = quanser_rig_factory(info_of(__name__)["id"])


def make_virtual_rig(seed: int, sample_time_s: float = 1e-3, *, true_parameters=None) -> Rig:
    """The virtual twin of the rotary flexible joint (its unit drawn from ``seed``)."""
    from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig

    return VirtualFlexibleJointRig(seed=seed, sample_time_s=sample_time_s,
                                   true_parameters=true_parameters)


def draw_twin_parameters(seed: int):
    """The true parameters of the twin unit of ``seed``."""
    from flexlab.rigs.virtual_joint import JointTwinParameters

    return JointTwinParameters.draw(seed)


class SweepTracker:
    """PD position loop on theta that makes the servo track a sweep (velocity: observer)."""

    def __init__(self, setpoint, *, kp: float, kd: float, sample_time_s: float,
                 cutoff_rad_s: float) -> None:
        self.setpoint = np.asarray(setpoint, dtype=float)
        self.kp, self.kd = float(kp), float(kd)
        self._obs = HighGainObserver(sample_time_s=sample_time_s, cutoff_rad_s=cutoff_rad_s)

    def reset(self) -> None:
        """Reset the observer."""
        self._obs.reset()

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage for sample ``k``."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        v = self._obs(readings["theta"])
        u = self.kp * (ref - readings["theta"]) - self.kd * v
        return u, {"setpoint": ref, "voltage_demand": u, "theta_dot": v}

    def describe(self) -> dict:
        """Provenance."""
        return {"type": "PD on theta", "kp_V_per_rad": self.kp, "kd_Vs_per_rad": self.kd,
                "velocity_estimate": self._obs.describe()}



#: The state estimates the lab runs (the first is the default; the others run beside it).
ESTIMATORS = ("kalman", "high-gain-observer", "filtered-derivative")


def feedback(gain, setup: TrackingSetup, *, sample_time_s: float,
             cutoff_rad_s=DEFAULT_OBSERVER_CUTOFFS_RAD_S, partial: bool = False,
             observers: bool = True, estimator: str | None = None,
             model: LinearModel | None = None):
    """:func:`controller` tracking ``setup``'s setpoint: the workbook's high-gain observers
    (``observers=False``: filtered derivatives), or the named ``estimator``."""
    if estimator is None:
        estimator = "high-gain-observer" if observers else "filtered-derivative"
    return controller(gain, setup.setpoint_samples(sample_time_s), sample_time_s=sample_time_s,
                      cutoff_rad_s=cutoff_rad_s, partial=partial, estimator=estimator,
                      model=model)


def controller(gain, setpoint, *, sample_time_s: float,
               cutoff_rad_s=DEFAULT_OBSERVER_CUTOFFS_RAD_S, partial: bool = False,
               estimator: str = "high-gain-observer", model: LinearModel | None = None,
               max_voltage_V: float = 10.0):
    """The lab's runtime controller: the state from the Kalman filter of ``model``
    (default the nominal model), or velocities from the workbook's high-gain observers,
    or first-order filtered derivatives at the same bandwidths."""
    if estimator == "kalman":
        from flexlab.labs.rotary_designs import JOINT_KALMAN, kalman_feedback

        model = model if model is not None else linear_model(nominal_parameters())
        return kalman_feedback(gain, setpoint, settings=JOINT_KALMAN, model=model,
                               sample_time_s=sample_time_s, positions=POSITIONS,
                               partial=partial, max_voltage_V=max_voltage_V)
    estimators = ([HighGainObserver(sample_time_s=sample_time_s, cutoff_rad_s=float(c))
                   for c in cutoff_rad_s] if estimator == "high-gain-observer" else None)
    return StateFeedback(gain, positions=POSITIONS, setpoint=setpoint,
                         sample_time_s=sample_time_s, derivative_cutoff_rad_s=cutoff_rad_s,
                         partial=partial, velocity_estimators=estimators)


def runtime_controller(gain, setpoint, *, sample_time_s: float, max_voltage_V: float = 10.0,
                       partial: bool = False, integral_gain: float = 0.0,
                       config: RotaryFlexibleJointConfig | None = None,
                       model: LinearModel | None = None):
    """The lab's controller for ``gain`` with the configuration's estimator."""
    if integral_gain:
        raise DesignError("the rotary flexible joint's controller has no integral action")
    config = config or RotaryFlexibleJointConfig()
    return controller(gain, setpoint, sample_time_s=sample_time_s,
                      cutoff_rad_s=config.observer_cutoff_rad_s, partial=partial,
                      estimator=config.estimator, model=model, max_voltage_V=max_voltage_V)


def default_design(params: ParameterSet) -> LabDesign:
    """The design of :func:`run_lab` on a model with ``params``: the configured poles."""
    config = RotaryFlexibleJointConfig()
    model = linear_model(params)
    placed = place(model, poles=config.desired_poles())
    cut = tuple(float(c) for c in config.observer_cutoff_rad_s)

    def factory(setpoint, dt, vmax, integral):
        return runtime_controller(placed.gain, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                  config=config, model=model)

    return LabDesign(LAB.id, params, model, placed, factory,
                     rule=f"poles placed: zeta {config.zeta:g}, wn {config.wn:g} rad/s, extra "
                          f"{', '.join(f'{p:g}' for p in config.extra_poles)} (the "
                          "workbook's -30, -40 with a slower dominant pair than its zeta "
                          "0.6, wn 20 rad/s, sec. 3.1)",
                     reference_states=("theta",), control_law=CONTROL_LAW,
                     controller={"positions": POSITIONS, "velocity": config.estimator,
                                 "cutoff_rad_s": cut, "zero_at_start": ()})


_ESTIMATE_TEXT = {
    "kalman": "steady-state Kalman filter of the identified model (both encoders and the "
              "applied voltage)",
    "high-gain-observer": "high-gain observer wc^2 s/(s^2 + 2 zeta wc s + wc^2), zeta = 0.707",
    "filtered-derivative": "first-order filtered derivative wc s/(s + wc)"}


@dataclass(frozen=True, eq=False)
class VelocityComparison:
    """Full-state feedback on the rig with each state estimate, the same gain."""

    estimator: str
    stages: Mapping[str, TrackingStage]  # estimator -> its full-state stage
    cutoff_rad_s: tuple[float, ...]
    kalman: Mapping[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """Each run's headline metrics and its voltage ripple."""
        out: dict[str, Any] = {"estimator": self.estimator,
                               "workbook_estimator": "high-gain-observer",
                               "deviation": self.estimator != "high-gain-observer",
                               "cutoff_rad_s": list(self.cutoff_rad_s)}
        for name, stage in self.stages.items():
            key = {"high-gain-observer": "observer"}.get(name, name.replace("-", "_"))
            out[key] = {**stage.brief(), "stage": stage.name,
                        "voltage_ripple_rms_V": voltage_ripple_rms(stage.run),
                        "estimator": _ESTIMATE_TEXT[name]}
        out["kalman"] = {**out.get("kalman", {}), "design": dict(self.kalman)}
        out["ripple_rule"] = "RMS of the voltage demand about its 20 ms moving average"
        return out


def summary_lines(results: Mapping[str, Any]) -> list[str]:
    """A few lines for the terminal after a run."""
    r = results
    ident = r["identification"]
    line = (f"identified Ks = {ident['stiffness_Nm_per_rad']:.4f} N*m/rad "
            f"(wn = {ident['natural_frequency_rad_s']:.3f} rad/s from the sweep's spectrum)")
    if "Ks" in r["rig"].get("true_parameters", {}):
        line += f"; the twin's true Ks = {r['rig']['true_parameters']['Ks']:.4f}"
    lines = [line, f"K = [{', '.join(f'{v:.4g}' for v in r['design']['K'])}] (poles placed)"]
    lines += [stage_line(stage, r[stage], ("|alpha|max", "max_abs_deflection_deg", "deg", 3))
              for stage in ("simulation", "full_state", "partial_state")]
    return lines


def _sweep(rig: Rig, config: RotaryFlexibleJointConfig, base_params: ParameterSet,
           limits: SafetyLimits, bench: LabBench) -> IdentificationPart:
    """The sine sweep and its power-spectrum identification (sec. 2.3.1)."""
    dt = rig.sample_time_s
    chirp = Chirp(amplitude=config.sweep_amplitude_deg * RAD_PER_DEG,
                  start_Hz=config.sweep_start_Hz, stop_Hz=config.sweep_stop_Hz,
                  duration_s=config.sweep_duration_s)
    tracker = SweepTracker(chirp(sample_times(config.sweep_duration_s, dt)),
                           kp=config.sweep_kp_V_per_rad, kd=config.sweep_kd_Vs_per_rad,
                           sample_time_s=dt, cutoff_rad_s=config.observer_cutoff_rad_s[0])
    sweep = bench.run(rig, tracker, stage="sine_sweep", duration_s=config.sweep_duration_s,
                      step=steps.joint_sweep(config.sweep_duration_s), experiment="sine_sweep",
                      limits=limits, meta={"controller": tracker.describe(),
                                           "sweep": asdict(chirp)})
    band = (0.5 * config.sweep_start_Hz, 1.5 * config.sweep_stop_Hz)
    ident = identify_sweep(sweep.time, sweep["alpha"], inertia=base_params.Jarm, band_Hz=band)
    details = {"max_abs_alpha_deg": float(np.degrees(np.nanmax(np.abs(sweep["alpha"])))),
               "sweep": {"amplitude_deg": config.sweep_amplitude_deg,
                         "start_Hz": config.sweep_start_Hz, "stop_Hz": config.sweep_stop_Hz,
                         "duration_s": config.sweep_duration_s,
                         "servo_loop": sweep.meta.get("controller")}}
    return IdentificationPart(ident, sweep, "Ks" not in config.overrides, details=details)


def run_lab(*, config: RotaryFlexibleJointConfig | None = None,
            rig_factory: Callable[[], Rig] | None = None,
            progress: Callable[[str], None] | None = None,
            bench: LabBench | None = None) -> LabResult:
    """Do the whole lab and return the results.

    Parameters
    ----------
    config : RotaryFlexibleJointConfig, optional
        Options (seed, overrides, poles, setpoint, sweep).
    rig_factory : callable, optional
        Returns the rig to use (default: the virtual twin seeded with ``config.seed``).
    progress : callable, optional
        Called with a short message before each stage.
    bench : LabBench, optional
        The person asked before each stage on the rig and where each stage goes as it
        ends (:class:`flexlab.bench.session.LabBench`; default: nobody, nowhere).

    Returns
    -------
    LabResult
    """
    config = config or RotaryFlexibleJointConfig()
    check_config(config)
    say = progress or (lambda msg: None)
    bench = bench if bench is not None else LabBench()
    rig = rig_factory() if rig_factory else make_virtual_rig(config.seed)
    dt = rig.sample_time_s
    base_params = LAB.parameters(config.overrides)
    runs: dict[str, Run] = {}
    limits = SafetyLimits({"alpha": ARM_LIMIT_RAD})

    # 1. sine sweep -> power spectrum -> wn -> Ks
    say("sine sweep: the servo tracks the sweep, the arm swings")
    ident = _sweep(rig, config, base_params, limits, bench)
    runs["sine_sweep"] = ident.run
    params = base_params if not ident.used_in_model else base_params.replace(
        Ks=ident.result.stiffness, source="identified from the sine sweep", name=base_params.name)

    # 2. model
    say("model: Lagrangian, linearized, voltage input")
    model = linear_model(params)

    # 3. validation (the arm angle comes from an encoder: no gauge offset to refer out)
    say("model validation: step and pulse")
    validation = run_validation(rig, model, lab=LAB.id, step_V=config.validation_step_V,
                                pulse_V=config.validation_pulse_V, limits=limits, bench=bench)
    runs.update(validation.runs)

    # 4. pole placement and simulation
    say("pole placement (companion form) and closed-loop simulation")
    placed = place(model, poles=config.desired_poles())
    design = DesignPart(placed, CONTROL_LAW, {"specification": {
        "zeta": config.zeta, "wn_rad_s": config.wn, "extra_poles": list(config.extra_poles),
        "poles_given": config.poles is not None}})
    setup = config.tracking_setup()
    setpoint = setup.setpoint_samples(dt)
    cut = config.observer_cutoff_rad_s

    def motor(what: str):
        return steps.motor_stage(LAB.id, f"{what}: a square wave of +-{config.amplitude_deg:g} "
                                 "deg", duration_s=setup.duration_s)

    def make(gain, partial: bool = False, estimator: str = config.estimator):
        return controller(gain, setpoint, sample_time_s=dt, cutoff_rad_s=cut, partial=partial,
                          estimator=estimator, model=model, max_voltage_V=rig.max_voltage_V)

    def model_rig() -> LinearModelRig:
        return LinearModelRig(model, lab=LAB.id, sample_time_s=dt)

    stages: dict[str, TrackingStage] = {
        "simulation": run_tracking("simulation", model_rig(), make(placed.gain), setup)}
    bench.keep("simulation", stages["simulation"].run)
    # the placement study of workbook 001 sec. 3.1 in simulation (zeta, wn, extra poles)
    from flexlab.labs.workbook_designs import joint_study

    study = joint_study(LAB, params, config, design, setup)

    # 5. rig: full- and partial-state feedback
    for name, partial in (("full_state", False), ("partial_state", True)):
        what = f"{name.replace('_', '-')} feedback"
        say(f"{what} on the rig")
        stages[name] = run_tracking(name, rig, make(placed.gain, partial), setup, bench=bench,
                                    step=motor(what.capitalize()))
    runs.update({name: stage.run for name, stage in stages.items()})
    # 6. comparison: the other state estimates with the same gain
    compared = {config.estimator: stages["full_state"]}
    for other in ESTIMATORS:
        if other != config.estimator:
            what = f"full-state feedback with the {other.replace('-', ' ')}"
            say(f"{what} (comparison)")
            key = f"full_state_{other.replace('-', '_')}"
            compared[other] = run_tracking(key, rig, make(placed.gain, estimator=other), setup,
                                           bench=bench, step=motor(what.capitalize()))
            runs[key] = compared[other].run
    # 7. the workbook's own poles (sec. 3.1), designed, simulated and run as its design
    say("the workbook's poles (zeta 0.6, wn 20, -30, -40): simulation and rig")
    from flexlab.labs import rotary_designs as rd

    workbook = place(model, poles=desired_poles(zeta=rd.WORKBOOK_JOINT_ZETA,
                                                wn=rd.WORKBOOK_JOINT_WN,
                                                extra=rd.WORKBOOK_JOINT_EXTRA_POLES))
    wb_stages = {"simulation": run_tracking("workbook_design_simulation", model_rig(),
                                            make(workbook.gain), setup),
                 "full_state": run_tracking("workbook_design_full_state", rig,
                                            make(workbook.gain), setup, bench=bench,
                                            step=motor("The workbook's poles"))}
    bench.keep("workbook_design_simulation", wb_stages["simulation"].run)
    for name, stage in wb_stages.items():
        runs[f"workbook_design_{name}"] = stage.run
    parts = {"identification": ident, "model": ModelPart(model, params),
             "validation": validation, "design": design, "design_study": study}
    kalman = rd.JOINT_KALMAN.design(model, sample_time_s=dt)
    return LabResult(lab=LAB, config=config, rig=rig.provenance(),
                     nominal=nominal_parameters(), parameters=params, model=model, parts=parts,
                     stages=stages, runs=runs,
                     extras={"velocity_estimation": VelocityComparison(
                         config.estimator, compared, tuple(cut),
                         {**rd.JOINT_KALMAN.to_dict(), **kalman.to_dict()}),
                         "workbook_design": {
                             **workbook.to_dict(),
                             "poles_source": "workbook 001 sec. 3.1: zeta 0.6, wn 20 rad/s, "
                                             "-30, -40",
                             **{name: st.to_dict() for name, st in wb_stages.items()}}})


def plant_family(params: Mapping[str, float]) -> tuple[tuple[str, dict[str, float]], ...]:
    """The uncertainty band's plants: ``Ks`` +-20 % and the twin's friction as ``Beq``.

    ``Beq`` 0.007 is the twin's largest viscous friction; 0.027 adds its largest
    load-gear Coulomb torque (0.02 N*m) counted as viscous friction at 1 rad/s.
    """
    ks, beq = float(params["Ks"]), float(params["Beq"])
    return (("Ks -20 %", {"Ks": 0.8 * ks}), ("Ks +20 %", {"Ks": 1.2 * ks}),
            (f"Beq {max(beq, 0.007):g}", {"Beq": max(beq, 0.007)}),
            (f"Beq {max(beq, 0.027):g}", {"Beq": max(beq, 0.027)}))


def design_space():
    """Pole placement as knobs: zeta, wn and the two extra poles, starting at workbook 001
    sec. 3.1's, and the state estimate (the workbook's high-gain observers, filtered
    derivatives, or the Kalman filter of the model)."""
    from flexlab.labs.design_space import Choice, DesignSpace, Knob, state_feedback_design

    def design(params, values, *, gain=None):
        config = RotaryFlexibleJointConfig(zeta=values["zeta"], wn=values["wn"],
                                           extra_poles=(values["p3"], values["p4"]))
        model = linear_model(params)
        if gain is None:
            check_config(config)
            made = place(model, poles=config.desired_poles())
            rule = (f"poles placed: zeta {values['zeta']:g}, wn {values['wn']:g} rad/s, extra "
                    f"{values['p3']:g}, {values['p4']:g}")
        else:
            made = state_feedback_design(model, gain)
            rule = made.rule
        cut = tuple(float(c) for c in config.observer_cutoff_rad_s)
        estimator = values["estimator"]
        k = made.gain

        def factory(setpoint, dt, vmax, integral):
            return controller(k, setpoint, sample_time_s=dt, cutoff_rad_s=cut,
                              estimator=estimator, model=model, max_voltage_V=vmax)

        return LabDesign(LAB.id, params, model, made, factory, rule=rule,
                         reference_states=("theta",), control_law=CONTROL_LAW,
                         controller={"positions": POSITIONS, "velocity": values["estimator"],
                                     "cutoff_rad_s": cut, "zero_at_start": ()})

    from flexlab.labs import rotary_designs as rd

    start = RotaryFlexibleJointConfig()
    p3, p4 = rd.WORKBOOK_JOINT_EXTRA_POLES
    knobs = (Knob("zeta", "ζ (dominant pair)", rd.WORKBOOK_JOINT_ZETA, 0.05, 0.99,
                  group="poles", help="damping ratio of the dominant pair"),
             Knob("wn", "ωn (dominant pair)", rd.WORKBOOK_JOINT_WN, 2.0, 80.0, unit="rad/s",
                  group="poles", help="natural frequency of the dominant pair"),
             Knob("p3", "third pole", p3, -200.0, -1.0, unit="rad/s",
                  group="poles", help="a real pole left of the dominant pair"),
             Knob("p4", "fourth pole", p4, -200.0, -1.0, unit="rad/s",
                  group="poles", help="a real pole left of the dominant pair"))
    return DesignSpace(
        "pole placement", knobs, design,
        choices=(Choice("estimator", "state estimate", ESTIMATORS, "high-gain-observer",
                        help="how the controller estimates the state (the workbook's is the "
                             "high-gain observer)"),),
        presets={"workbook (001 sec. 3.1)": {"zeta": 0.6, "wn": 20.0, "p3": -30.0, "p4": -40.0},
                 "flexlab's default": {"zeta": start.zeta, "wn": start.wn,
                                       "p3": start.extra_poles[0], "p4": start.extra_poles[1]}},
        plant_family=plant_family,
        notes=("workbook 001 sec. 3.1: zeta 0.6, wn 20 rad/s, extra poles -30 and -40",
               "flexlab's default: zeta 0.75, wn 14 rad/s (the workbook's poles ask about "
               "12.5 V at its 2000 deg/s edges)"))


def workbook_settings(config):
    """The run's settings beside workbook 001's (:mod:`flexlab.labs.settings`)."""
    from flexlab.labs.settings import joint_settings

    return joint_settings(config)


def _build_report(result: LabResult, **options):
    """The lab's report (see :func:`flexlab.report.lab_report.build_report`)."""
    from flexlab.report.rotary_flexible_joint import build

    return build(result, **options)


def rehydrate(results, runs) -> LabResult:
    """A finished run's result again from its folder (:func:`flexlab.labs.rehydrate.joint`)."""
    from flexlab.labs.rehydrate import joint

    return joint(LAB, results, runs)


LAB = Lab(**info_of(__name__), config_type=RotaryFlexibleJointConfig,
          design_method="pole placement", nominal_parameters=nominal_parameters,
          linear_model=linear_model, oscillating_body=oscillating_body,
          make_virtual_rig=make_virtual_rig, real_rig_factory=real_rig_factory,
          procedure=run_lab, check_config=check_config, summary_lines=summary_lines,
          build_report=_build_report, default_design=default_design,
          reference_states=("theta",), runtime_controller=runtime_controller,
          draw_twin_parameters=draw_twin_parameters, frequency_analysis=True,
          design_space=design_space, tuning_problem=tuning_problem,
          workbook_settings=workbook_settings, rehydrate=rehydrate)
