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

from flexlab.bench import steps
from flexlab.bench.session import LabBench
from flexlab.control.observer import HighGainObserver
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.place import desired_poles, place
from flexlab.errors import DesignError
from flexlab.identify.sweep import identify_sweep
from flexlab.labs import rotary_lab
from flexlab.labs.base import Lab, LabResult, OscillatingBody, quanser_rig_factory
from flexlab.labs.design_space import DesignSpace
from flexlab.labs.joint_design_space import design_space as joint_design_space
from flexlab.labs.lab_module import start_run, virtual_rig_factory
from flexlab.labs.parts import DesignPart, IdentificationPart, LabDesign, ModelPart
from flexlab.labs.registry import info_of
from flexlab.labs.rehydrate import joint as rehydrate_joint
from flexlab.labs.rotary_designs import check_estimation
from flexlab.labs.rotary_flexible_joint_tuning import tuning_problem
from flexlab.labs.settings import joint_settings
from flexlab.labs.validation import run_validation
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.params.rotflex import rotary_flexible_joint_nominal as nominal_parameters
from flexlab.plants.rotary_flexible_joint import linear_model
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.rigs.virtual_joint import JointTwinParameters, VirtualFlexibleJointRig
from flexlab.runs import Run
from flexlab.signals import Chirp, sample_times
from flexlab.tracking import TrackingSetup, TrackingStage, run_tracking, voltage_ripple_rms
from flexlab.units import RAD_PER_DEG

#: Specifications of workbook 001, sec. 3.1 (4 % settling band).
SPECS = rotary_lab.specs(overshoot_percent=5.0, body="arm", max_deflection_deg=12.5)

#: Software limit on the joint's deflection: beyond it the output goes to 0 V.
ARM_LIMIT_RAD = 30.0 * RAD_PER_DEG

#: Observer (and comparison filter) bandwidths for theta_dot and alpha_dot (rad/s).  Both
#: angles come from encoders, so no bending mode limits the alpha_dot bandwidth.
DEFAULT_OBSERVER_CUTOFFS_RAD_S = (2 * np.pi * 50.0, 2 * np.pi * 50.0)

POSITIONS = ("theta", "alpha")
CONTROL_LAW = "u = K (x_d - x), x_d = [theta_d, 0, 0, 0]"


@dataclass(frozen=True, kw_only=True)
class RotaryFlexibleJointConfig(rotary_lab.RotaryTrackingConfig):
    """Options of the joint lab run (keyword-only; unknown names are errors).

    Besides the square-wave, band, estimator and validation options of
    :class:`~flexlab.labs.rotary_lab.RotaryTrackingConfig`:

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
    amplitude_deg : float
        The square wave's amplitude (+-20 deg at 0.33 Hz, sec. 3.4.2; seed 003's slew of
        100 /s makes 2000 deg/s edges; the 10 s runs are "the last 10 seconds" the
        simulation keeps, sec. 3.4.2).
    settling_band : float
        Settling band as a fraction (0.04 = 4 %, sec. 3.1: "20 +- 0.8 degrees" with the
        default band rule, the steady-state level).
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
    """

    amplitude_deg: float = 20.0
    settling_band: float = 0.04
    poles: tuple[complex, ...] | None = None
    zeta: float = 0.75
    wn: float = 14.0
    extra_poles: tuple[float, ...] = (-30.0, -40.0)
    observer_cutoff_rad_s: tuple[float, float] = DEFAULT_OBSERVER_CUTOFFS_RAD_S
    sweep_amplitude_deg: float = 0.5
    sweep_start_Hz: float = 1.0
    sweep_stop_Hz: float = 5.0
    sweep_duration_s: float = 15.0
    sweep_kp_V_per_rad: float = 300.0
    sweep_kd_Vs_per_rad: float = 4.0

    def desired_poles(self) -> list[complex]:
        """The poles to place."""
        if self.poles is not None:
            return [complex(p) for p in self.poles]
        return desired_poles(zeta=self.zeta, wn=self.wn, extra=self.extra_poles)

    def estimation_options(self) -> dict[str, Any]:
        """The estimator and the bandwidths of its velocity estimates, as
        :func:`controller` takes them."""
        return {**super().estimation_options(), "cutoff_rad_s": self.observer_cutoff_rad_s}

    def tracking_setup(self) -> TrackingSetup:
        """The square-wave tracking experiment with the joint's specs and arm limit."""
        return self.square_wave_setup(SPECS, ARM_LIMIT_RAD, "arm deflection α")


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


#: The virtual twin of the rotary flexible joint, and the true parameters of its units.
make_virtual_rig = virtual_rig_factory(VirtualFlexibleJointRig)
draw_twin_parameters = JointTwinParameters.draw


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


#: The lab contract's controller: :func:`controller` with the configuration's estimator.
runtime_controller = rotary_lab.runtime_controller_of(controller, RotaryFlexibleJointConfig,
                                               "rotary flexible joint")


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
    """A few lines for the terminal after a run (the stiffness from the sweep's spectrum)."""
    return rotary_lab.summary_lines(results, identified_from=" from the sweep's spectrum",
                                gain_note=" (poles placed)")


def oscillating_body(params: Mapping[str, float]) -> OscillatingBody:
    """The arm swings in the sweep: its inertia ``Jarm`` (parallel-axis theorem)."""
    return OscillatingBody(params["Jarm"], "rotary",
                           f"Jarm of the ROTFLEX arm ({params['Jarm']:.6g} kg*m^2)")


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
    """Do the whole lab (the stages of the module doc) and return its result.

    ``config`` holds the seed, overrides, poles, setpoint and sweep; the other options
    are :func:`flexlab.labs.lab_module.start_run`'s.
    """
    config, say, bench, rig, base_params = start_run(
        LAB, config, rig_factory=rig_factory, progress=progress, bench=bench)
    dt = rig.sample_time_s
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


def design_space() -> DesignSpace:
    """Pole placement as the studio's knobs (:mod:`flexlab.labs.joint_design_space`)."""
    return joint_design_space(LAB, control_law=CONTROL_LAW, positions=POSITIONS,
                              estimators=ESTIMATORS)


def _build_report(result: LabResult, **options):
    """The lab's report (see :func:`flexlab.report.lab_report.build_report`)."""
    from flexlab.report.rotary_flexible_joint import build

    return build(result, **options)


def rehydrate(results, runs) -> LabResult:
    """A finished run's result again from its folder (:func:`flexlab.labs.rehydrate.joint`)."""
    return rehydrate_joint(LAB, results, runs)


LAB = Lab(
    **info_of(__name__), nominal_parameters=nominal_parameters, linear_model=linear_model,
    oscillating_body=oscillating_body, make_virtual_rig=make_virtual_rig,
    real_rig_factory=real_rig_factory, check_config=check_config, summary_lines=summary_lines,
    default_design=default_design, runtime_controller=runtime_controller,
    draw_twin_parameters=draw_twin_parameters, design_space=design_space, rehydrate=rehydrate,
    config_type=RotaryFlexibleJointConfig, design_method="pole placement", procedure=run_lab,
    build_report=_build_report, reference_states=("theta",), frequency_analysis=True,
    tuning_problem=tuning_problem, workbook_settings=joint_settings)
