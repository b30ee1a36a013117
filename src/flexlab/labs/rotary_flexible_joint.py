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
from flexlab.control.observer import HighGainObserver
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.place import desired_poles, place
from flexlab.errors import DesignError, MissingDependencyError
from flexlab.identify.sweep import identify_sweep
from flexlab.labs import base
from flexlab.labs.base import Lab, LabResult, OscillatingBody
from flexlab.labs.parts import DesignPart, IdentificationPart, LabDesign, ModelPart
from flexlab.labs.registry import info_of
from flexlab.labs.rotary_flexible_joint_tuning import tuning_problem
from flexlab.labs.validation import run_validation
from flexlab.params.core import ParameterSet
from flexlab.params.rotflex import rotary_flexible_joint_nominal
from flexlab.plants import rotary_flexible_joint as plant
from flexlab.report.text import stage_line
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import SafetyLimits, run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.signals import Chirp, SquareWave, sample_times
from flexlab.tracking import TrackingSetup, TrackingStage, angle, run_tracking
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
        Dominant pair and non-dominant poles of sec. 3.1.
    amplitude_deg, frequency_Hz, rate_limit_deg_s, tracking_duration_s : float
        The square-wave setpoint and the length of each closed-loop run.
    settling_band : float
        Settling band as a fraction (0.04 = 4 %, sec. 3.1).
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
    zeta: float = 0.6
    wn: float = 20.0
    extra_poles: tuple[float, ...] = (-30.0, -40.0)
    amplitude_deg: float = 20.0
    frequency_Hz: float = 0.33
    rate_limit_deg_s: float = 286.5
    tracking_duration_s: float = 6.06
    settling_band: float = 0.04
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
        wave = SquareWave(amplitude=self.amplitude_deg * RAD_PER_DEG,
                          frequency_Hz=self.frequency_Hz,
                          rate_limit_per_s=self.rate_limit_deg_s * RAD_PER_DEG)
        return TrackingSetup(setpoint=wave, duration_s=self.tracking_duration_s,
                             settling_band=self.settling_band, specs=SPECS,
                             limits=SafetyLimits({"alpha": ARM_LIMIT_RAD}),
                             position=angle("theta", "servo angle θ"),
                             deflection=angle("alpha", "arm deflection α"))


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
    if not (config.sweep_start_Hz > 0 and config.sweep_stop_Hz > config.sweep_start_Hz):
        raise DesignError(f"the sweep needs 0 < start < stop; got {config.sweep_start_Hz:g} -> "
                          f"{config.sweep_stop_Hz:g} Hz")


def real_rig_factory() -> Callable[[], Rig]:
    """No HIL rig is implemented for the ROTFLEX yet (its arm encoder channel)."""
    raise MissingDependencyError(
        "no Quanser HIL rig is implemented for the rotary flexible joint yet (the ROTFLEX "
        "arm encoder channel is not wired in flexlab.rigs.quanser); run it on the virtual rig "
        "(--rig virtual)")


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


def _ripple_rms(run: Run) -> float:
    """RMS of the voltage demand about its 20 ms moving average (estimator noise)."""
    v = np.asarray(run["voltage_demand"], dtype=float)
    n = max(1, int(round(0.02 / run.meta["sample_time_s"])))
    if v.size <= n or not np.all(np.isfinite(v)):
        return float("nan")
    smooth = np.convolve(v, np.ones(n) / n, mode="same")
    return float(np.sqrt(np.mean((v - smooth)[n:-n] ** 2)))



def feedback(gain, setup: TrackingSetup, *, sample_time_s: float, cutoff_rad_s,
             partial: bool = False, observers: bool = True) -> StateFeedback:
    """The lab's runtime controller for ``gain`` tracking ``setup``'s setpoint."""
    return controller(gain, setup.setpoint_samples(sample_time_s), sample_time_s=sample_time_s,
                      cutoff_rad_s=cutoff_rad_s, partial=partial, observers=observers)


def controller(gain, setpoint, *, sample_time_s: float, cutoff_rad_s, partial: bool = False,
               observers: bool = True) -> StateFeedback:
    """The lab's runtime controller: velocities from high-gain observers (or, with
    ``observers=False``, first-order filtered derivatives at the same bandwidths)."""
    estimators = ([HighGainObserver(sample_time_s=sample_time_s, cutoff_rad_s=float(c))
                   for c in cutoff_rad_s] if observers else None)
    return StateFeedback(gain, positions=POSITIONS, setpoint=setpoint,
                         sample_time_s=sample_time_s, derivative_cutoff_rad_s=cutoff_rad_s,
                         partial=partial, velocity_estimators=estimators)


def runtime_controller(gain, setpoint, *, sample_time_s: float, max_voltage_V: float = 10.0,
                       partial: bool = False, integral_gain: float = 0.0,
                       config: RotaryFlexibleJointConfig | None = None) -> StateFeedback:
    """The lab's controller for ``gain``: high-gain observers at the configured cut-offs."""
    if integral_gain:
        raise DesignError("the rotary flexible joint's controller has no integral action")
    cut = (config or RotaryFlexibleJointConfig()).observer_cutoff_rad_s
    return controller(gain, setpoint, sample_time_s=sample_time_s, cutoff_rad_s=cut,
                      partial=partial)


def default_design(params: ParameterSet) -> LabDesign:
    """The design of :func:`run_lab` on a model with ``params``: the configured poles."""
    config = RotaryFlexibleJointConfig()
    model = linear_model(params)
    placed = place(model, poles=config.desired_poles())
    cut = tuple(float(c) for c in config.observer_cutoff_rad_s)

    def factory(setpoint, dt, vmax, integral):
        return runtime_controller(placed.gain, setpoint, sample_time_s=dt, config=config)

    return LabDesign(LAB.id, params, model, placed, factory,
                     rule=f"poles placed: zeta {config.zeta:g}, wn {config.wn:g} rad/s, extra "
                          f"{', '.join(f'{p:g}' for p in config.extra_poles)} "
                          "(workbook 001 sec. 3.1)",
                     reference_states=("theta",), control_law=CONTROL_LAW,
                     controller={"positions": POSITIONS, "velocity": "high-gain observer",
                                 "cutoff_rad_s": cut, "zero_at_start": ()})


@dataclass(frozen=True, eq=False)
class VelocityComparison:
    """Full-state feedback on the rig with the observers and with filtered derivatives."""

    observer: TrackingStage
    filtered_derivative: TrackingStage
    cutoff_rad_s: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """Both runs' headline metrics and their voltage ripple."""
        return {
            "cutoff_rad_s": list(self.cutoff_rad_s),
            "observer": {**self.observer.brief(),
                         "voltage_ripple_rms_V": _ripple_rms(self.observer.run),
                         "estimator": "high-gain observer wc^2 s/(s^2 + 2 zeta wc s + wc^2), "
                                      "zeta = 0.707"},
            "filtered_derivative": {**self.filtered_derivative.brief(),
                                    "voltage_ripple_rms_V":
                                        _ripple_rms(self.filtered_derivative.run),
                                    "estimator": "first-order filtered derivative wc s/(s + wc)"},
            "ripple_rule": "RMS of the voltage demand about its 20 ms moving average",
        }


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
           limits: SafetyLimits) -> IdentificationPart:
    """The sine sweep and its power-spectrum identification (sec. 2.3.1)."""
    dt = rig.sample_time_s
    chirp = Chirp(amplitude=config.sweep_amplitude_deg * RAD_PER_DEG,
                  start_Hz=config.sweep_start_Hz, stop_Hz=config.sweep_stop_Hz,
                  duration_s=config.sweep_duration_s)
    tracker = SweepTracker(chirp(sample_times(config.sweep_duration_s, dt)),
                           kp=config.sweep_kp_V_per_rad, kd=config.sweep_kd_Vs_per_rad,
                           sample_time_s=dt, cutoff_rad_s=config.observer_cutoff_rad_s[0])
    sweep = run_experiment(rig, tracker, duration_s=config.sweep_duration_s,
                           experiment="sine_sweep", limits=limits,
                           meta={"stage": "sine_sweep", "controller": tracker.describe(),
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
            progress: Callable[[str], None] | None = None) -> LabResult:
    """Do the whole lab and return the results.

    Parameters
    ----------
    config : RotaryFlexibleJointConfig, optional
        Options (seed, overrides, poles, setpoint, sweep).
    rig_factory : callable, optional
        Returns the rig to use (default: the virtual twin seeded with ``config.seed``).
    progress : callable, optional
        Called with a short message before each stage.

    Returns
    -------
    LabResult
    """
    config = config or RotaryFlexibleJointConfig()
    check_config(config)
    say = progress or (lambda msg: None)
    rig = rig_factory() if rig_factory else make_virtual_rig(config.seed)
    dt = rig.sample_time_s
    base_params = LAB.parameters(config.overrides)
    runs: dict[str, Run] = {}
    limits = SafetyLimits({"alpha": ARM_LIMIT_RAD})

    # 1. sine sweep -> power spectrum -> wn -> Ks
    say("sine sweep: the servo tracks the sweep, the arm swings")
    ident = _sweep(rig, config, base_params, limits)
    runs["sine_sweep"] = ident.run
    params = base_params if not ident.used_in_model else base_params.replace(
        Ks=ident.result.stiffness, source="identified from the sine sweep", name=base_params.name)

    # 2. model
    say("model: Lagrangian, linearized, voltage input")
    model = linear_model(params)

    # 3. validation (the arm angle comes from an encoder: no gauge offset to refer out)
    say("model validation: step and pulse")
    validation = run_validation(rig, model, lab=LAB.id, step_V=config.validation_step_V,
                                pulse_V=config.validation_pulse_V, limits=limits)
    runs.update(validation.runs)

    # 4. pole placement and simulation
    say("pole placement (companion form) and closed-loop simulation")
    placed = place(model, poles=config.desired_poles())
    design = DesignPart(placed, CONTROL_LAW, {"specification": {
        "zeta": config.zeta, "wn_rad_s": config.wn, "extra_poles": list(config.extra_poles),
        "poles_given": config.poles is not None}})
    setup = config.tracking_setup()
    cut = config.observer_cutoff_rad_s
    stages: dict[str, TrackingStage] = {"simulation": run_tracking(
        "simulation", LinearModelRig(model, lab=LAB.id, sample_time_s=dt),
        feedback(placed.gain, setup, sample_time_s=dt, cutoff_rad_s=cut), setup)}

    # 5. rig: full- and partial-state feedback with the observers
    for name, partial in (("full_state", False), ("partial_state", True)):
        say(f"{name.replace('_', '-')} feedback on the rig")
        stages[name] = run_tracking(name, rig, feedback(placed.gain, setup, sample_time_s=dt,
                                                        cutoff_rad_s=cut, partial=partial), setup)
    # 6. comparison: first-order filtered derivatives instead of the observers
    say("full-state feedback with filtered derivatives (comparison)")
    derivative = run_tracking("full_state_filtered_derivative", rig,
                              feedback(placed.gain, setup, sample_time_s=dt, cutoff_rad_s=cut,
                                       observers=False), setup)
    runs.update({name: stage.run for name, stage in stages.items()})
    runs["full_state_filtered_derivative"] = derivative.run
    parts = {"identification": ident, "model": ModelPart(model, params),
             "validation": validation, "design": design}
    return LabResult(lab=LAB, config=config, rig=rig.provenance(),
                     nominal=nominal_parameters(), parameters=params, model=model, parts=parts,
                     stages=stages, runs=runs,
                     extras={"velocity_estimation": VelocityComparison(
                         stages["full_state"], derivative, tuple(cut))})


#: The velocity estimators the joint's controller offers (the lab's, then the comparison's).
ESTIMATORS = ("high-gain observer", "filtered derivative")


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
    """Pole placement as knobs: zeta, wn and the two extra poles of workbook 001 sec. 3.1,
    and the velocity estimator (the lab's high-gain observers or filtered derivatives)."""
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
        observers = values["estimator"] == ESTIMATORS[0]
        k = made.gain

        def factory(setpoint, dt, vmax, integral):
            return controller(k, setpoint, sample_time_s=dt, cutoff_rad_s=cut,
                              observers=observers)

        return LabDesign(LAB.id, params, model, made, factory, rule=rule,
                         reference_states=("theta",), control_law=CONTROL_LAW,
                         controller={"positions": POSITIONS, "velocity": values["estimator"],
                                     "cutoff_rad_s": cut, "zero_at_start": ()})

    start = RotaryFlexibleJointConfig()
    knobs = (Knob("zeta", "ζ (dominant pair)", start.zeta, 0.05, 0.99, group="poles",
                  help="damping ratio of the dominant pair"),
             Knob("wn", "ωn (dominant pair)", start.wn, 2.0, 80.0, unit="rad/s", group="poles",
                  help="natural frequency of the dominant pair"),
             Knob("p3", "third pole", start.extra_poles[0], -200.0, -1.0, unit="rad/s",
                  group="poles", help="a real pole left of the dominant pair"),
             Knob("p4", "fourth pole", start.extra_poles[1], -200.0, -1.0, unit="rad/s",
                  group="poles", help="a real pole left of the dominant pair"))
    return DesignSpace(
        "pole placement", knobs, design,
        choices=(Choice("estimator", "velocity estimate", ESTIMATORS, ESTIMATORS[0],
                        help="how the controller estimates theta_dot and alpha_dot"),),
        presets={"workbook (001 sec. 3.1)": {"zeta": start.zeta, "wn": start.wn,
                                             "p3": start.extra_poles[0],
                                             "p4": start.extra_poles[1]}},
        plant_family=plant_family,
        notes=("workbook 001 sec. 3.1: zeta 0.6, wn 20 rad/s, extra poles -30 and -40",))


def _build_report(result: LabResult, **options):
    """The lab's report (see :func:`flexlab.report.lab_report.build_report`)."""
    from flexlab.report.rotary_flexible_joint import build

    return build(result, **options)


LAB = Lab(**info_of(__name__), config_type=RotaryFlexibleJointConfig,
          design_method="pole placement", nominal_parameters=nominal_parameters,
          linear_model=linear_model, oscillating_body=oscillating_body,
          make_virtual_rig=make_virtual_rig, real_rig_factory=real_rig_factory,
          procedure=run_lab, check_config=check_config, summary_lines=summary_lines,
          build_report=_build_report, default_design=default_design,
          reference_states=("theta",), runtime_controller=runtime_controller,
          draw_twin_parameters=draw_twin_parameters, frequency_analysis=True,
          design_space=design_space, tuning_problem=tuning_problem)
