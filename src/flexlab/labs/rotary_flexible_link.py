"""The Rotary Flexible Link lab (workbook 000, sections 2 and 3) as one procedure.

1. free oscillation with the servo held: identify the link's natural frequency,
   damping, stiffness ``Ks`` and damping ``Bl`` (sec. 2.3.1);
2. the lumped model with the identified ``Ks``: ``A, B, C, D``, open-loop poles,
   stability and controllability (sec. 2.3.2, 3.2.1-3.2.2);
3. model validation: a voltage step and a pulse into the rig and the model side
   by side, with a fit percentage per angle (sec. 2.3.2);
4. LQR design (sec. 3.2.3) and closed-loop simulation on the model (sec. 3.4.1);
5. the same controller on the rig with full-state feedback (sec. 3.4.2) and with
   partial-state feedback (sec. 3.4.3), all tracking a +-30 deg, 0.33 Hz
   rate-limited square wave and checked against the specifications of sec. 3.1;
6. the vibration analysis of lab 003 (:mod:`flexlab.labs.link_vibration`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.bench import steps
from flexlab.bench.session import LabBench
from flexlab.control.state_feedback import OpenLoop, StateFeedback
from flexlab.design.lqr import diagonal_weights, lqr
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.labs import rotary_lab
from flexlab.labs.base import Lab, LabResult, OscillatingBody, quanser_rig_factory
from flexlab.labs.design_space import DesignSpace
from flexlab.labs.lab_module import start_run
from flexlab.labs.link_design_space import design_space as link_design_space
from flexlab.labs.parts import DesignPart, IdentificationPart, LabDesign, ModelPart
from flexlab.labs.registry import info_of
from flexlab.labs.rehydrate import link as rehydrate_link
from flexlab.labs.rotary_designs import check_estimation
from flexlab.labs.settings import link_settings
from flexlab.labs.validation import run_validation
from flexlab.linear import LinearModel
from flexlab.params.catalog import FLEXGAGE_BEAM
from flexlab.params.catalog import rotary_flexible_link_nominal as nominal_parameters
from flexlab.params.core import ParameterSet
from flexlab.plants.rotary_flexible_link import linear_model
from flexlab.rigs.base import Rig
from flexlab.rigs.link_parameters import TwinParameters
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.tracking import TrackingSetup, TrackingStage, run_tracking, voltage_ripple_rms
from flexlab.units import RAD_PER_DEG

#: Specifications of workbook 000, sec. 3.1.
SPECS = rotary_lab.specs(overshoot_percent=7.5, body="link", max_deflection_deg=10.0)

#: Software limit on the link deflection: beyond it the output goes to 0 V and the run stops.
LINK_LIMIT_RAD = 25.0 * RAD_PER_DEG

#: Velocity filter bandwidths (rad/s) for theta_dot and alpha_dot.
DEFAULT_DERIVATIVE_CUTOFFS_RAD_S = (2 * np.pi * 50.0, 2 * np.pi * 5.0)

#: Reference LQR weights on [theta, alpha, theta_dot, alpha_dot] and on Vm: the base of
#: ``flexlab tune --sweep`` and the fallback when only one of ``--q``/``--r`` is given.
#: The default design is tuned to the specifications (:func:`tuning_problem`); see
#: docs/labs/rotary-flexible-link.md and docs/tuning.md.
DEFAULT_Q = (400.0, 700.0, 3.0, 0.5)
DEFAULT_R = 1.0

#: The measured positions, in state order, and the one zeroed on its first reading (the
#: strain gauge's offset, as the gauge module's offset trim would null it).
POSITIONS = ("theta", "alpha")
ZERO_AT_START = ("alpha",)

CONTROL_LAW = "u = K (x_d - x), x_d = [theta_d, 0, 0, 0]"


def oscillating_body(params: Mapping[str, float]) -> OscillatingBody:
    """The link swings in the free-oscillation test: its inertia ``Jl``."""
    return OscillatingBody(params["Jl"], "rotary", f"Jl of the flexible link "
                           f"({params['Jl']:.6g} kg*m^2)")


@dataclass(frozen=True, kw_only=True)
class RotaryFlexibleLinkConfig(rotary_lab.RotaryTrackingConfig):
    """Options of the link lab run (keyword-only; unknown names are errors).

    The square wave is workbook 000 sec. 3.4.1's (+-30 deg, 0.33 Hz) with seed 003 part
    C's slew (100 and -100 per second, i.e. 3000 deg/s at 30 deg) and 10 s runs; the band
    is 2 % of the commanded level (+-0.6 deg; of the step, flexlab 0.1.0's, +-1.2 deg).
    Besides those options of :class:`~flexlab.labs.rotary_lab.RotaryTrackingConfig`:

    Attributes
    ----------
    q, r : tuple, float, optional
        LQR weights (diagonal of Q; R).  When neither is given, the lab tunes them on
        the identified model (:func:`flexlab.design.tune.tune`, robust criterion,
        :data:`TUNING_MARGIN` inside each limit), as a student tunes in simulation
        before going to the rig.
    estimator : {"kalman", "filtered-derivative"}
        The state estimate of every closed-loop stage: the steady-state Kalman filter of
        the identified model (:data:`flexlab.labs.rotary_designs.LINK_KALMAN`; a named
        deviation) or the workbook's filtered derivatives (``derivative_cutoff_rad_s``).
        The other one is run beside it with the same gain.
    rig_tuning : bool
        With no ``q``/``r`` given: ``q3`` tuned in simulation, that design run on the
        rig, then ``q3`` tuned on the rig (:mod:`flexlab.labs.link_design`); ``False``
        tunes every weight on the identified model instead (flexlab 0.1.0's tuner).
    derivative_cutoff_rad_s : tuple of float
        Bandwidths of the velocity filters of theta and alpha (rad/s).  The alpha
        filter is kept low (5 Hz): the strain gauge sees the second bending mode
        amplified, and a wide-band alpha_dot feeds it back until it goes unstable.
    free_oscillation_s : float
        Length of the free-oscillation record (the workbook records 5 s).
    """

    q: tuple[float, float, float, float] | None = None
    r: float | None = None
    rig_tuning: bool = True
    derivative_cutoff_rad_s: tuple[float, float] = DEFAULT_DERIVATIVE_CUTOFFS_RAD_S
    free_oscillation_s: float = 5.0

    def estimation_options(self) -> dict[str, Any]:
        """The estimator and the bandwidths of the velocity filters, as :func:`controller`
        takes them."""
        return {**super().estimation_options(),
                "derivative_cutoff_rad_s": self.derivative_cutoff_rad_s}

    def tracking_setup(self) -> TrackingSetup:
        """The square-wave tracking experiment with the link's specs and deflection limit."""
        return self.square_wave_setup(SPECS, LINK_LIMIT_RAD, "link deflection α")


#: The name the lab's configuration had in flexlab 0.1.0.
LabConfig = RotaryFlexibleLinkConfig


#: The state estimates the lab can run (the first is the default).
ESTIMATORS = ("kalman", "filtered-derivative")


def check_config(config: RotaryFlexibleLinkConfig) -> None:
    """Refuse bad options before any experiment runs (raises DesignError)."""
    check_estimation(config.estimator, ESTIMATORS, config.band_rule)
    if config.q is not None or config.r is not None:
        diagonal_weights(config.q if config.q is not None else DEFAULT_Q,
                         config.r if config.r is not None else DEFAULT_R, 4)


def feedback(gain, setup: TrackingSetup, *, sample_time_s: float,
             derivative_cutoff_rad_s=DEFAULT_DERIVATIVE_CUTOFFS_RAD_S, partial: bool = False,
             estimator: str = "filtered-derivative", model: LinearModel | None = None):
    """:func:`controller` tracking ``setup``'s setpoint (the workbook's filtered derivatives
    unless ``estimator`` says otherwise)."""
    return controller(gain, setup.setpoint_samples(sample_time_s), sample_time_s=sample_time_s,
                      derivative_cutoff_rad_s=derivative_cutoff_rad_s, partial=partial,
                      estimator=estimator, model=model)


def controller(gain, setpoint, *, sample_time_s: float,
               derivative_cutoff_rad_s=DEFAULT_DERIVATIVE_CUTOFFS_RAD_S, partial: bool = False,
               estimator: str = "filtered-derivative", model: LinearModel | None = None,
               max_voltage_V: float = 10.0):
    """The lab's runtime controller for ``gain`` tracking ``setpoint`` (one value a sample),
    the gauge zeroed on its first reading: with the workbook's filtered derivatives, or
    (``estimator="kalman"``) on the Kalman estimate of ``model`` (default: the nominal
    model)."""
    if estimator == "kalman":
        from flexlab.labs.rotary_designs import LINK_KALMAN, kalman_feedback

        model = model if model is not None else linear_model(nominal_parameters())
        return kalman_feedback(gain, setpoint, settings=LINK_KALMAN, model=model,
                               sample_time_s=sample_time_s, positions=POSITIONS,
                               partial=partial, zero_at_start=ZERO_AT_START,
                               max_voltage_V=max_voltage_V)
    return StateFeedback(gain, positions=POSITIONS, setpoint=setpoint,
                         sample_time_s=sample_time_s,
                         derivative_cutoff_rad_s=derivative_cutoff_rad_s, partial=partial,
                         zero_at_start=ZERO_AT_START)


#: Margin inside each limit the default design keeps in simulation (10 %), and the
#: smaller ones tried, in order, on a unit where no design keeps it (the results say so).
TUNING_MARGIN = 0.1
TUNING_FALLBACK_MARGINS = (0.075, 0.05, 0.025, 0.0)
#: Search range of q1..q4 for the tuner (R = 1); wide around the workbook's examples.
#: q3 stays at or below 6: the theta_dot gain grows with it, and on a rig every encoder
#: count (2 pi/4096 rad) through the 50 Hz theta_dot filter becomes a voltage spike of
#: about 0.42 V per unit of that gain.  With q3 up to 30 the tuner picked gains near 7.5
#: that chattered by +-3 V on the twin (7.2 V peak against 3.2 V simulated); capped at 6
#: the tuned designs draw at most 4.6 V on seeds 0-9 and still pass every specification.
TUNING_BOUNDS = ((50.0, 5000.0), (50.0, 20000.0), (0.3, 6.0), (0.01, 5.0))


def tuning_family(params: Mapping[str, float], *, ks_spread: float = 0.1
                  ) -> tuple[tuple[str, dict[str, float]], ...]:
    """The robust criterion's plants besides the design model ``params``.

    The viscous friction of a real unit's gears (``Beq`` up to 0.017 N*m*s/rad against
    the catalog's 0.004), the same with the load gear's Coulomb friction counted as
    viscous friction near the end of a step (``Beq`` 0.03), and the stiffness
    ``+-ks_spread`` (10 % for the catalog value; the lab uses 2 % around the
    identified one, whose error is about 0.1 %).
    """
    ks, beq = float(params["Ks"]), float(params["Beq"])
    pct = f"{100 * ks_spread:g} %"
    return ((f"Beq {max(beq, 0.015):g}", {"Beq": max(beq, 0.015)}),
            (f"Beq {max(beq, 0.03):g}", {"Beq": max(beq, 0.03)}),
            (f"Ks -{pct}", {"Ks": (1 - ks_spread) * ks}),
            (f"Ks +{pct}", {"Ks": (1 + ks_spread) * ks}))


def tuning_problem(params: ParameterSet | None = None, *,
                   config: RotaryFlexibleLinkConfig | None = None,
                   sample_time_s: float = 1e-3, ks_spread: float = 0.1):
    """The lab's LQR tuning problem (for :func:`flexlab.design.tune.tune`).

    The tracking experiment, specs, velocity filters and zeroing are those of
    :meth:`RotaryFlexibleLinkConfig.tracking_setup` and :func:`run_lab`; the robust
    criterion's plants are :func:`tuning_family` (``ks_spread`` on the stiffness); the
    rig to confirm on is the virtual twin.
    """
    from flexlab.design.tune import TuningProblem

    config = config or RotaryFlexibleLinkConfig()
    params = params if params is not None else nominal_parameters()
    # with the Kalman estimate the runs use the lab's own controller on the form engine;
    # with the filtered derivatives the state-feedback engine runs the same loop faster
    ctrl = (functools.partial(runtime_controller, config=config, model=linear_model(params))
            if config.estimator == "kalman" else None)
    return TuningProblem(
        lab=LAB.id, params=params,
        model_factory=linear_model, setup=config.tracking_setup(),
        positions=POSITIONS, zero_at_start=ZERO_AT_START,
        derivative_cutoff_rad_s=config.derivative_cutoff_rad_s, sample_time_s=sample_time_s,
        weight_names=("q1", "q2", "q3", "q4"), bounds=TUNING_BOUNDS, base_q=DEFAULT_Q,
        r=DEFAULT_R, robust_family=tuning_family(params, ks_spread=ks_spread),
        rig_factory=lambda seed: make_virtual_rig(seed, sample_time_s),
        default_criterion="robust", controller=ctrl)


#: The lab's Quanser HIL rig: ``(wiring=None, *, prompter=None) -> (() -> HILRig)``.
real_rig_factory = quanser_rig_factory(info_of(__name__)["id"])


def make_virtual_rig(seed: int, sample_time_s: float = 1e-3, *, true_parameters=None) -> Rig:
    """The virtual twin of the rotary flexible link (its unit drawn from ``seed``)."""
    from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig

    return VirtualFlexibleLinkRig(seed=seed, sample_time_s=sample_time_s,
                                  true_parameters=true_parameters)


#: The true parameters of the twin unit of ``seed``.
draw_twin_parameters = TwinParameters.draw


#: The lab contract's controller: :func:`controller` with the configuration's estimator (the
#: Kalman filter of ``model``, default the nominal model, or the filtered derivatives).
runtime_controller = rotary_lab.runtime_controller_of(controller, RotaryFlexibleLinkConfig,
                                               "rotary flexible link")


def summary_lines(results: Mapping[str, Any]) -> list[str]:
    """A few lines for the terminal after a run (and lab 003's vibration analysis)."""
    lines = rotary_lab.summary_lines(results, identified_from="")
    if "modes" in results and "frequency_analysis" in results:
        from flexlab.labs.link_vibration_results import summary_lines as vibration_lines

        lines += vibration_lines(results)
    return lines


def _design(model: LinearModel, params: ParameterSet, config: RotaryFlexibleLinkConfig,
            dt: float, user_ks: bool) -> DesignPart:
    """The LQR design: the user's weights, or weights tuned to the specs on the model."""
    if config.q is not None or config.r is not None:
        q = config.q if config.q is not None else DEFAULT_Q
        r = config.r if config.r is not None else DEFAULT_R
        design = lqr(model, Q=np.diag(q), R=r)
        weights = {"rule": "given by the user", "chosen_q": list(np.diag(design.Q)),
                   "chosen_r": float(design.R[0, 0])}
        return DesignPart(design, CONTROL_LAW, {"weights": weights})
    # the tuner on the identified model, robust to the friction the model lacks
    from flexlab.design.tune import tune

    problem = tuning_problem(params, config=config, sample_time_s=dt,
                             ks_spread=0.1 if user_ks else 0.02)
    tried = [tune(problem, margin=TUNING_MARGIN, criterion="robust")]
    for fallback in TUNING_FALLBACK_MARGINS:
        if tried[-1].passed:
            break
        tried.append(tune(problem, margin=fallback, criterion="robust"))
    tuning = tried[-1] if tried[-1].passed else tried[0]
    design = lqr(model, Q=np.diag(tuning.q), R=tuning.r)
    weights = {"rule": tuning.rule, "chosen_q": list(np.diag(design.Q)),
               "chosen_r": float(design.R[0, 0])}
    return DesignPart(design, CONTROL_LAW, {
        "weights": weights,
        "tuning": {**tuning.to_dict(), "margins_tried": [t.margin for t in tried],
                   "blocking_at_margin": {f"{t.margin:g}": t.blocking for t in tried
                                          if t.blocking}}})


def default_design(params: ParameterSet) -> LabDesign:
    """The design :func:`run_lab` makes on a model with ``params`` before any rig
    experiment: ``q3`` tuned in simulation (:func:`flexlab.labs.link_design.tune_in_simulation`)
    with the lab's estimator.  On a rig, ``flexlab run`` then tunes ``q3`` again there.
    """
    from flexlab.labs.link_design import tune_in_simulation

    config = RotaryFlexibleLinkConfig()
    model = linear_model(params)
    dt = 1e-3
    setup = config.tracking_setup()
    setpoint = setup.setpoint_samples(dt)

    def make(gain, partial=False):
        return controller(gain, setpoint, sample_time_s=dt, estimator=config.estimator,
                          model=model, partial=partial)

    design, tuning = tune_in_simulation(
        model, setup, make_controller=make,
        simulation_rig=lambda: LinearModelRig(model, lab=LAB.id, sample_time_s=dt))
    gain = design.gain

    def factory(setpoint, dt, vmax, integral):
        return runtime_controller(gain, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                  config=config, model=model)

    return LabDesign(LAB.id, params, model, design, factory,
                     rule="q3 tuned in simulation: " + tuning.rule,
                     reference_states=("theta",), control_law=CONTROL_LAW,
                     controller={"positions": POSITIONS, "velocity": "Kalman filter of the model",
                                 "zero_at_start": ZERO_AT_START})


def run_lab(*, config: RotaryFlexibleLinkConfig | None = None,
            rig_factory: Callable[[], Rig] | None = None,
            progress: Callable[[str], None] | None = None,
            bench: LabBench | None = None) -> LabResult:
    """Do the whole lab and return the results: the stages of the module doc, with the
    options of ``config`` (seed, overrides, weights, setpoint), on the rig of
    ``rig_factory`` (see :func:`flexlab.labs.lab_module.start_run` for the defaults).
    """
    config, say, bench, rig, base_params = start_run(
        LAB, config, rig_factory=rig_factory, progress=progress, bench=bench)
    dt = rig.sample_time_s
    limits = SafetyLimits({"alpha": LINK_LIMIT_RAD})
    runs: dict[str, Run] = {}

    # 1. stiffness from a free oscillation
    say("free oscillation: servo held, link perturbed")
    n_free = int(round(config.free_oscillation_s / dt))
    free = bench.run(rig, OpenLoop(np.zeros(n_free)), stage="free_oscillation",
                     duration_s=config.free_oscillation_s,
                     step=steps.link_free_oscillation("tip"), experiment="free_oscillation",
                     limits=limits)
    runs["free_oscillation"] = free
    ident = identify_free_oscillation(free.time, free["alpha"], inertia=base_params.Jl)
    user_ks = "Ks" in config.overrides
    params = base_params if user_ks else base_params.replace(
        Ks=ident.stiffness, source="identified from the free oscillation",
        name=base_params.name)

    # 2. model
    say("model: Lagrangian, linearized, voltage input")
    model = linear_model(params)

    # 3. validation: step and pulse into rig and model
    say("model validation: step and pulse")
    validation = run_validation(rig, model, lab=LAB.id, step_V=config.validation_step_V,
                                pulse_V=config.validation_pulse_V, limits=limits,
                                refer_alpha_offset=True, bench=bench)
    runs.update(validation.runs)

    # 4. design and simulation
    say("LQR design and closed-loop simulation")
    setup = config.tracking_setup()
    setpoint = setup.setpoint_samples(dt)
    cut = config.derivative_cutoff_rad_s

    def make(gain, partial: bool = False, estimator: str = config.estimator):
        return controller(gain, setpoint, sample_time_s=dt, derivative_cutoff_rad_s=cut,
                          partial=partial, estimator=estimator, model=model,
                          max_voltage_V=rig.max_voltage_V)

    def model_rig() -> LinearModelRig:
        return LinearModelRig(model, lab=LAB.id, sample_time_s=dt)

    def on_rig(name: str, ctrl, what: str) -> TrackingStage:
        """A tracking stage on the rig: the person asked first, the run kept at once."""
        say(f"{what} on the rig")
        return run_tracking(name, rig, ctrl, setup, bench=bench, step=steps.motor_stage(
            LAB.id, f"{what[0].upper()}{what[1:]}: a square wave of "
            f"+-{config.amplitude_deg:g} deg", duration_s=setup.duration_s))

    extras: dict[str, Any] = {}
    if config.q is None and config.r is None and config.rig_tuning:
        from flexlab.labs.link_design import tune_in_simulation_then_on_rig

        flow = tune_in_simulation_then_on_rig(model, setup, make_controller=make,
                                              simulation_rig=model_rig, on_rig=on_rig, say=say)
        design = DesignPart(flow.design, CONTROL_LAW, {
            "weights": {"rule": flow.rule, "chosen_q": list(np.diag(flow.design.Q)),
                        "chosen_r": float(flow.design.R[0, 0])},
            "rig_tuning": flow.rig_tuning.to_dict()})
        runs.update(flow.runs())
        extras["simulation_design"] = flow.simulation_part()
        simulated_gain = flow.simulation_design.gain
    else:
        design = _design(model, params, config, dt, user_ks)
        simulated_gain = design.gain
    stages: dict[str, TrackingStage] = {
        "simulation": run_tracking("simulation", model_rig(), make(simulated_gain), setup)}
    bench.keep("simulation", stages["simulation"].run)
    # the design work of workbook 000 sec. 3.4.1 in simulation (Q = I, R = 1, q_i, Bryson)
    from flexlab.labs.design_study import retune_on_rig
    from flexlab.labs.workbook_designs import link_study

    study = link_study(LAB, params, design, setup)
    # 5. on the rig: full- and partial-state feedback
    for name, partial in (("full_state", False), ("partial_state", True)):
        stages[name] = on_rig(name, make(design.gain, partial),
                              f"{name.replace('_', '-')} feedback")
    if "rig_tuning" not in design.details:  # sec. 3.4.2 steps 9-12 when the rig missed a spec
        study = study.with_retune(retune_on_rig(
            LAB, params, study, simulated=stages["simulation"], measured=stages["full_state"],
            run_on_rig=lambda gain: on_rig("full_state_retuned", make(gain),
                                           "re-tuned full-state feedback")))
        if study.retune.stage is not None:
            stages["full_state_retuned"] = study.retune.stage
    runs.update({name: stage.run for name, stage in stages.items()})
    # the other state estimate with the same gain, side by side
    other = next(e for e in ESTIMATORS if e != config.estimator)
    key = f"full_state_{other.replace('-', '_')}"
    compared = on_rig(key, make(design.gain, estimator=other),
                      f"full-state feedback with the {other.replace('-', ' ')} (comparison)")
    runs[key] = compared.run
    extras["estimation"] = _estimation_part(config, model, dt, stages["full_state"], key,
                                            compared)
    say("seed 003's specification set: a 30 deg step in simulation")
    from flexlab.labs.rotary_designs import check_spec_set_003

    spec_003 = check_spec_set_003(model, design.gain, make_controller=lambda g, sp: controller(
        g, sp, sample_time_s=dt, derivative_cutoff_rad_s=cut, estimator=config.estimator,
        model=model, max_voltage_V=rig.max_voltage_V), sample_time_s=dt)
    runs["spec_set_003"] = bench.keep("spec_set_003", spec_003.pop("run"))
    extras["spec_set_003"] = spec_003
    provenance = rig.provenance()  # before the vibration analysis adds more experiments

    # 6. vibration analysis of lab 003: repeated free oscillations, beam modes, chirp,
    # mode shapes, margins, simulation from the measured initial state
    from flexlab.labs.link_vibration import run_vibration

    def replay(gain, sp, partial):  # the stage's controller on the model, from x0
        return controller(gain, sp, sample_time_s=dt, derivative_cutoff_rad_s=cut,
                          partial=partial, estimator=config.estimator, model=model,
                          max_voltage_V=rig.max_voltage_V)

    vibration = run_vibration(rig=rig, model=model, design=design.design, stages=stages,
                              inertia=base_params.Jl, make_controller=replay, lab=LAB.id,
                              free_oscillation_s=config.free_oscillation_s,
                              limit_rad=LINK_LIMIT_RAD, say=say, bench=bench)
    runs.update(vibration.runs)
    parts = {"identification": IdentificationPart(ident, free, not user_ks, kind="rotary"),
             "model": ModelPart(model, params), "validation": validation, "design": design,
             "design_study": study}
    return LabResult(lab=LAB, config=config, rig=provenance, nominal=nominal_parameters(),
                     parameters=params, model=model, parts=parts, stages=stages, runs=runs,
                     extras={**extras, **vibration.parts()})


def _estimation_part(config: RotaryFlexibleLinkConfig, model: LinearModel, dt: float,
                     full: TrackingStage, key: str, compared: TrackingStage) -> dict[str, Any]:
    """``results.json['estimation']``: the estimator used, the Kalman filter's design and
    the comparison run with the other estimate."""
    from flexlab.labs.rotary_designs import LINK_KALMAN

    kalman = LINK_KALMAN.design(model, sample_time_s=dt)
    return {"estimator": config.estimator,
            "workbook_estimator": "filtered-derivative",
            "deviation": config.estimator != "filtered-derivative",
            "kalman": {**LINK_KALMAN.to_dict(), **kalman.to_dict()},
            "filtered_derivative_cutoff_rad_s": list(config.derivative_cutoff_rad_s),
            "voltage_ripple_rms_V": {"full_state": voltage_ripple_rms(full.run),
                                     key: voltage_ripple_rms(compared.run)},
            "ripple_rule": "RMS of the voltage demand about its 20 ms moving average",
            key: compared.to_dict()}


def design_space() -> DesignSpace:
    """The LQR as the studio's knobs (:mod:`flexlab.labs.link_design_space`); the band's
    plants are :func:`tuning_family` with ``Ks`` +-20 % (the twin's spread)."""
    return link_design_space(LAB, control_law=CONTROL_LAW, positions=POSITIONS,
                             zero_at_start=ZERO_AT_START, reference_q=DEFAULT_Q,
                             reference_r=DEFAULT_R,
                             plant_family=functools.partial(tuning_family, ks_spread=0.2))


def _build_report(result: LabResult, **options):
    """The lab's report (see :func:`flexlab.report.lab_report.build_report`)."""
    from flexlab.report.rotary_flexible_link import build

    return build(result, **options)


def rehydrate(results, runs) -> LabResult:
    """A finished run's result again from its folder (:func:`flexlab.labs.rehydrate.link`)."""
    return rehydrate_link(LAB, results, runs)


LAB = Lab(
    **info_of(__name__), nominal_parameters=nominal_parameters, linear_model=linear_model,
    oscillating_body=oscillating_body, make_virtual_rig=make_virtual_rig,
    real_rig_factory=real_rig_factory, check_config=check_config, summary_lines=summary_lines,
    default_design=default_design, runtime_controller=runtime_controller,
    draw_twin_parameters=draw_twin_parameters, design_space=design_space, rehydrate=rehydrate,
    tuning_problem=tuning_problem, config_type=RotaryFlexibleLinkConfig, design_method="LQR",
    procedure=run_lab, build_report=_build_report, reference_states=("theta",),
    beam_parameters=lambda: FLEXGAGE_BEAM, frequency_analysis=True,
    workbook_settings=link_settings)
