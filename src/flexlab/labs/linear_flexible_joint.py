"""The Linear Flexible Joint lab (lab 004: IP02 cart + LFJC-E load cart) as one procedure.

0. on a real rig, the load cart's encoder gain with a ruler (lab 004 in-lab step 2:
   ``K_EC_LFJC``), both carts slid together a measured distance
   (:func:`flexlab.bench.calibration.calibrate_load_cart_encoder`), used for the rest of
   the lab;
1. free response with the motorized cart clamped and the load cart released from a
   compressed spring; ``Ks`` and ``Beq2`` from the first two positive peaks and the
   period (assignment 3, in-lab sec. 7.2);
2. the Lagrangian model with the identified values: ``A, B``, open-loop poles,
   stability, system type, observability with ``C1`` and ``C2`` (assignment 2);
3. LQR design and closed-loop simulation on the model (sec. 7.3);
4. the LQR on the rig: the steady-state error Coulomb friction leaves (sec. 7.4, step 10);
5. LQI, the integral of the load-cart error added (steps 11-18), in simulation and on
   the rig, all tracking the +-20 mm, 0.33 Hz square wave against the specifications of
   sec. 5 (PO <= 10 %, 5 % settling time <= 0.6 s, zero steady-state error, no saturation);
6. disturbance rejection: zero setpoint and a force pulse on the load cart, with LQR
   and with LQI (steps 20-21).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.analysis.specs import Spec
from flexlab.bench import steps
from flexlab.bench.calibration import load_cart_encoder_stage
from flexlab.bench.session import LabBench
from flexlab.control.integral import INTEGRATORS, IntegralStateFeedback
from flexlab.control.state_feedback import OpenLoop
from flexlab.design.lqi import lqi
from flexlab.design.lqr import diagonal_weights, lqr
from flexlab.errors import DesignError
from flexlab.identify.free_oscillation import identify_free_oscillation, identify_two_peaks
from flexlab.labs import base
from flexlab.labs.base import Lab, LabResult, OscillatingBody, quanser_rig_factory
from flexlab.labs.cart_design_space import design_space as cart_design_space
from flexlab.labs.design_space import DesignSpace
from flexlab.labs.lab_module import start_run, virtual_rig_factory
from flexlab.labs.linear_flexible_joint_tuning import tuning_problem
from flexlab.labs.parts import DesignPart, IdentificationPart, LabDesign, ModelPart
from flexlab.labs.registry import info_of
from flexlab.labs.rehydrate import cart as rehydrate_cart
from flexlab.labs.settings import cart_settings
from flexlab.params.core import ParameterSet
from flexlab.params.ip02 import IP02_IO
from flexlab.params.ip02 import linear_flexible_joint_nominal as nominal_parameters
from flexlab.plants import linear_flexible_joint as plant
from flexlab.plants.linear_flexible_joint import linear_model
from flexlab.report.text import fixed, stage_line
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.rigs.virtual_linear import LinearTwinParameters, VirtualLinearFlexibleJointRig
from flexlab.runs import Run
from flexlab.signals import SquareWave, workbook_square_wave
from flexlab.tracking import TrackingSetup, TrackingStage, length, run_tracking

K_EC = float(IP02_IO["K_EC_m_per_count"])
#: Software limit on the motorized cart (m): beyond it the output goes to 0 V and the run stops.
X_C_LIMIT_M = 0.15

#: Specifications of lab 004 sec. 5; "zero" steady-state error means below one encoder count.
SPECS = (
    Spec("settling_time", "Load cart 5 % settling time", "settling_time_s", 0.6, "s"),
    Spec("overshoot", "Load cart percent overshoot", "overshoot_percent", 10.0, "%"),
    Spec("steady_state_error", "Load cart steady-state error (one encoder count)",
         "steady_state_error_mm", K_EC * 1e3, "mm"),
    Spec("voltage", "Maximum motor voltage (no saturation)", "max_abs_voltage_V", 10.0, "V"),
)

#: Default LQR weights on [x_c, x_2, x_c_dot, x_2_dot] and on Vm (sec. 7.3), tuned on the
#: twin at the workbook's setpoint (a plain +-20 mm square wave, no rate limiter): the demand
#: at each 40 mm edge is (K1 + K2) * 40 mm, so K1 + K2 stays below 250 V/m.
DEFAULT_Q = (3e4, 1e4, 0.0, 300.0)
DEFAULT_R = 1.0
#: The LQI's integrators (flexlab.control.integral.INTEGRATORS) and, for each, the weights on
#: [x_c, x_2, x_c_dot, x_2_dot, integral of the x_2 error], the input weight and its own
#: settings.  "plain" (the workbook's, lab 004 in-lab steps 11-13) is the default; the
#: others are named options (docs/labs/linear-flexible-joint.md says why and what they change).
DEFAULT_LQI = {
    "plain": {"q": (7435.8, 2474.8, 1.3468, 170.75, 3.3866e5), "r": 1.0},
    "conditional": {"q": (4.367, 177.6, 0.2427, 811.5, 3.4253e5), "r": 1.0,
                    "integral_band_mm": 1.0, "reset_on_setpoint_change": True},
    "delayed": {"q": (0.4531, 308.35, 0.3491, 925.48, 3.4246e5), "r": 1.0,
                "integral_delay_s": 0.65},
}
#: The LQI weights of the default (plain) integrator.
DEFAULT_LQI_Q = DEFAULT_LQI["plain"]["q"]
DEFAULT_LQI_R = DEFAULT_LQI["plain"]["r"]

LQR_LAW = "u = K (x_ref - x), x_ref = [x_d, x_d, 0, 0]"
#: The states the load cart's setpoint enters: x_ref = [x_d, x_d, 0, 0].
REFERENCE_STATES = ("x_c", "x_2")
LQI_LAW = "u = K (x_ref - x) + Ki integral(x_d - x_2) dt"


@dataclass(frozen=True, kw_only=True)
class LinearFlexibleJointConfig(base.LabConfig):
    """Options of the linear lab run (keyword-only; unknown names are errors).

    Attributes
    ----------
    q, r : tuple, float, optional
        LQR weights ``q1..q4`` and the input weight (default :data:`DEFAULT_Q`,
        :data:`DEFAULT_R`).
    lqi_q, lqi_r : tuple, float, optional
        LQI weights ``q1..q5`` (the fifth on the integral of the load-cart error) and its
        input weight (default :data:`DEFAULT_LQI_Q`, :data:`DEFAULT_LQI_R`).
    amplitude_mm, frequency_Hz : float
        The square-wave setpoint of the load cart (lab 004 in-lab step 2: 20 mm, 0.33 Hz).
    rate_limit_mm_s : float or None
        A rate limit on the setpoint; ``None`` (the default, as the workbook's setpoint
        steps in one sample); any value is a deviation the results record.
    slew_per_s : float or None
        A rate limiter on the unit wave before the amplitude gain, as the rotary labs'
        (``flexlab run --slew``); ``None`` (the default): the workbook's plain square wave.
    tracking_duration_s : float
        Length of each tracking run (two periods).
    settling_band : float
        Settling band fraction (the lab: 5 %).
    band_rule : {"level", "step"}
        The band as a fraction of the commanded level (the default: 5 % of 20 mm, +-1 mm)
        or of the step (flexlab 0.1.0's, +-2 mm).
    integrator : {"plain", "conditional", "delayed"}
        The LQI's integrator (:data:`flexlab.control.integral.INTEGRATORS`); ``"plain"``
        (the default) is the workbook's, the others are named deviations.
    integral_band_mm, integral_delay_s : float, optional
        The band of the ``"conditional"`` integrator and the delay of the ``"delayed"``
        one (default: :data:`DEFAULT_LQI`); refused with any other integrator.
    anti_windup : bool
        Hold the integral while the demand is beyond 10 V (a named deviation).
    derivative_cutoff_rad_s : tuple of float
        Velocity filter bandwidths of x_c and x_2.
    free_oscillation_s, compression_mm : float
        Length of the free-response record (lab 004 in-lab 7.2 step 3: "a minimum of 8
        seconds") and the initial spring compression.
    disturbance_N, disturbance_width_s, disturbance_duration_s : float
        The force pulse on the load cart and the length of the disturbance runs.
    """

    q: tuple[float, ...] | None = None
    r: float | None = None
    lqi_q: tuple[float, ...] | None = None
    lqi_r: float | None = None
    amplitude_mm: float = 20.0
    frequency_Hz: float = 0.33
    rate_limit_mm_s: float | None = None
    slew_per_s: float | None = None
    tracking_duration_s: float = 6.06
    settling_band: float = 0.05
    band_rule: str = "level"
    integrator: str = "plain"
    integral_band_mm: float | None = None
    integral_delay_s: float | None = None
    anti_windup: bool = False
    derivative_cutoff_rad_s: tuple[float, float] = (2 * np.pi * 50.0, 2 * np.pi * 50.0)
    free_oscillation_s: float = 8.0
    compression_mm: float = 25.0
    disturbance_N: float = 2.0
    disturbance_width_s: float = 0.3
    disturbance_duration_s: float = 3.0

    def setpoint(self) -> SquareWave:
        """The load-cart setpoint (m)."""
        rate = None if self.rate_limit_mm_s is None else self.rate_limit_mm_s / 1e3
        return workbook_square_wave(self.amplitude_mm / 1e3, frequency_Hz=self.frequency_Hz,
                                    slew_per_s=self.slew_per_s, rate_limit_per_s=rate)

    def tracking_setup(self) -> TrackingSetup:
        """The load cart's square-wave tracking experiment with the lab's specs and limits."""
        return TrackingSetup(setpoint=self.setpoint(), duration_s=self.tracking_duration_s,
                             settling_band=self.settling_band, specs=SPECS,
                             limits=SafetyLimits({"x_c": X_C_LIMIT_M}),
                             position=length("x_2", "load cart x_2"),
                             deflection=length("dx", "spring deflection dx = x_2 - x_c"),
                             derived={"dx": ("x_2", "x_c")}, band_rule=self.band_rule)

    def weights(self) -> tuple[tuple[float, ...], float]:
        """The LQR weights ``(q1..q4, r)`` after the user's choices."""
        q = tuple(self.q) if self.q is not None else DEFAULT_Q
        return tuple(float(v) for v in q), float(self.r if self.r is not None else DEFAULT_R)

    def lqi_weights(self) -> tuple[tuple[float, ...], float]:
        """The LQI weights ``(q1..q5, r)`` after the user's choices (default: the integrator's)."""
        preset = DEFAULT_LQI.get(self.integrator, DEFAULT_LQI["plain"])
        q = tuple(self.lqi_q) if self.lqi_q is not None else preset["q"]
        return tuple(float(v) for v in q), float(self.lqi_r if self.lqi_r is not None
                                                 else preset["r"])

    def integrator_options(self) -> dict[str, Any]:
        """Keyword options of :class:`IntegralStateFeedback` for the LQI runs."""
        preset = DEFAULT_LQI.get(self.integrator, {})
        opts: dict[str, Any] = {"integrator": self.integrator, "anti_windup": self.anti_windup}
        if self.integrator == "conditional":
            band = self.integral_band_mm if self.integral_band_mm is not None else \
                preset["integral_band_mm"]
            opts.update(integral_band=band / 1e3,
                        reset_on_setpoint_change=preset["reset_on_setpoint_change"])
        if self.integrator == "delayed":
            opts["integral_delay_s"] = (self.integral_delay_s if self.integral_delay_s
                                        is not None else preset["integral_delay_s"])
        return opts

    def integrator_summary(self) -> dict[str, Any]:
        """What results.json says about the LQI's integrator, and whether it is the
        workbook's."""
        opts = self.integrator_options()
        workbook = self.integrator == "plain" and not self.anti_windup
        band = opts.get("integral_band")
        return {"integrator": self.integrator, "integrator_rule": INTEGRATORS[self.integrator],
                "workbook_integrator": workbook,
                "deviation": None if workbook else (
                    f"named option: integrator {self.integrator!r}"
                    + (" with anti-windup" if self.anti_windup else "")
                    + "; the workbook's LQI integrates x_d - x_2 every sample"),
                "integral_band_mm": None if band is None else band * 1e3,
                "integral_delay_s": opts.get("integral_delay_s"),
                "anti_windup": ("the integral is held while the demand is beyond 10 V and the "
                                "error pushes further" if self.anti_windup else "none")}


#: The name the lab's configuration had in flexlab 0.1.0.
LabConfig = LinearFlexibleJointConfig


def check_config(config: LinearFlexibleJointConfig) -> None:
    """Refuse bad weights before any experiment runs (raises DesignError)."""
    from flexlab.analysis.step_metrics import BAND_RULES

    if config.band_rule not in BAND_RULES:
        raise DesignError(f"unknown band rule {config.band_rule!r}; choose "
                          f"{' or '.join(repr(r) for r in BAND_RULES)}")
    q, r = config.weights()
    diagonal_weights(q, r, 4)
    q5, r5 = config.lqi_weights()
    diagonal_weights(q5, r5, 5)
    if not q5[4] > 0:
        raise DesignError(f"the LQI weight q5 on the integral of the load-cart error must be "
                          f"positive (it is what removes the steady-state error); got {q5[4]:g}")
    if config.integrator not in INTEGRATORS:
        raise DesignError(f"unknown integrator {config.integrator!r}; choose one of "
                          f"{', '.join(INTEGRATORS)}")
    for name, owner in (("integral_band_mm", "conditional"), ("integral_delay_s", "delayed")):
        if getattr(config, name) is not None and config.integrator != owner:
            raise DesignError(f"{name} is a setting of the {owner!r} integrator; the run uses "
                              f"{config.integrator!r}")
    try:
        IntegralStateFeedback([1.0] * 4, integral_gain=1.0, setpoint=[0.0], sample_time_s=1e-3,
                              **config.integrator_options())
    except ValueError as exc:
        raise DesignError(f"integrator options: {exc}") from None


#: The lab's Quanser HIL rig: ``(wiring=None, *, prompter=None) -> (() -> HILRig)``.
real_rig_factory = quanser_rig_factory(info_of(__name__)["id"])


#: The virtual twin of the IP02 + LFJC-E, and the true parameters of its units.
make_virtual_rig = virtual_rig_factory(VirtualLinearFlexibleJointRig)
draw_twin_parameters = LinearTwinParameters.draw


def runtime_controller(gain, setpoint, *, sample_time_s: float, max_voltage_V: float = 10.0,
                       partial: bool = False, integral_gain: float = 0.0,
                       config: LinearFlexibleJointConfig | None = None
                       ) -> IntegralStateFeedback:
    """The lab's tracking controller for ``gain`` (LQR, or LQI with ``integral_gain``)."""
    if partial:
        raise DesignError("the linear flexible joint has no partial-state feedback stage")
    return feedback(gain, config or LinearFlexibleJointConfig(), sample_time_s=sample_time_s,
                    max_voltage_V=max_voltage_V, setpoint=setpoint,
                    integral_gain=integral_gain)


def feedback(gain, config: LinearFlexibleJointConfig, *, sample_time_s: float,
             max_voltage_V: float, setpoint, integral_gain: float = 0.0) -> IntegralStateFeedback:
    """The lab's runtime controller: LQR, or LQI with ``integral_gain`` and the
    configuration's integrator (the workbook's plain one by default)."""
    return IntegralStateFeedback(
        gain, integral_gain=integral_gain, setpoint=setpoint, sample_time_s=sample_time_s,
        derivative_cutoff_rad_s=config.derivative_cutoff_rad_s, max_voltage_V=max_voltage_V,
        **(config.integrator_options() if integral_gain else {}))


def default_design(params: ParameterSet) -> LabDesign:
    """The LQR and LQI of :func:`run_lab` on a model with ``params`` (the default weights)."""
    config = LinearFlexibleJointConfig()
    model = linear_model(params)
    q, r = config.weights()
    q5, r5 = config.lqi_weights()
    design = lqr(model, Q=np.diag(q), R=r)
    integral = lqi(model, Q=np.diag(q5), R=r5, output="x_2")

    def factory(setpoint, dt, vmax, with_integral):
        gain, ki = (integral.gain, integral.Ki) if with_integral else (design.gain, 0.0)
        return runtime_controller(gain, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                  integral_gain=ki, config=config)

    cut = tuple(float(c) for c in config.derivative_cutoff_rad_s)
    return LabDesign(LAB.id, params, model, design, factory, lqi=integral,
                     rule="the lab's default LQR and LQI weights (docs/labs/"
                          "linear-flexible-joint.md)",
                     reference_states=REFERENCE_STATES, control_law=f"{LQI_LAW}, x_ref = [x_d, "
                     "x_d, 0, 0]",
                     controller={"positions": ("x_c", "x_2"), "velocity": "filtered derivative",
                                 "cutoff_rad_s": cut, "zero_at_start": (),
                                 **config.integrator_summary()})


def run_cart_tracking(name: str, rig: Rig, gain, config: LinearFlexibleJointConfig, *,
                      integral_gain: float = 0.0, bench: LabBench | None = None
                      ) -> TrackingStage:
    """Track the square wave with the load cart (LQR, or LQI with ``integral_gain``).

    With ``bench`` the stage goes through it (the person warned that the carts move).
    """
    setup = config.tracking_setup()
    dt = rig.sample_time_s
    controller = feedback(gain, config, sample_time_s=dt, max_voltage_V=rig.max_voltage_V,
                          setpoint=setup.setpoint_samples(dt), integral_gain=integral_gain)
    step = steps.motor_stage(LAB.id, f"{'LQI' if integral_gain else 'LQR'}: the load cart "
                             f"tracks a square wave of +-{config.amplitude_mm:g} mm",
                             duration_s=setup.duration_s)
    return run_tracking(name, rig, controller, setup, bench=bench, step=step)


def simulate_design(params: Mapping[str, float], gain, *,
                    config: LinearFlexibleJointConfig | None = None,
                    integral_gain: float = 0.0) -> dict[str, Any]:
    """Simulate a gain on the model for the lab's tracking experiment (the tuning-log hook).

    Returns
    -------
    dict
        ``settling_time_s``, ``overshoot_percent``, ``steady_state_error_mm``,
        ``max_abs_voltage_V`` and ``all_specs_pass``.
    """
    config = config or LinearFlexibleJointConfig()
    stage = run_cart_tracking("simulation", LinearModelRig(linear_model(params), lab=LAB.id),
                              gain, config, integral_gain=integral_gain)
    d = stage.to_dict()
    keys = ("settling_time_s", "overshoot_percent", "steady_state_error_mm", "max_abs_voltage_V",
            "all_specs_pass")
    return {k: d[k] for k in keys}


@dataclass(frozen=True, eq=False)
class DisturbanceResult:
    """A force pulse on the load cart at zero setpoint, and how the loop rejected it."""

    run: Run
    force_N: float
    pulse_start_s: float
    pulse_width_s: float

    def to_dict(self) -> dict[str, Any]:
        """Peak, recovery, residual and voltage (lengths in mm)."""
        run, dt = self.run, self.run.meta["sample_time_s"]
        t, x2 = run.time, run["x_2"]
        end = self.pulse_start_s + self.pulse_width_s
        peak = float(np.max(np.abs(x2)))
        tol = max(0.05 * peak, 2 * K_EC)
        outside = np.nonzero((t >= end) & (np.abs(x2) > tol))[0]
        recovery = (float(t[outside[-1]] + dt - end) if outside.size and outside[-1] < t.size - 1
                    else (float("inf") if outside.size else 0.0))
        tail = x2[t >= t[-1] - 0.5]
        return {
            "force_N": self.force_N, "pulse_start_s": self.pulse_start_s,
            "pulse_width_s": self.pulse_width_s,
            "peak_displacement_mm": peak * 1e3,
            "peak_motor_cart_mm": float(np.max(np.abs(run["x_c"]))) * 1e3,
            "recovery_time_s": recovery,
            "recovery_rule": f"time after the pulse until |x_2| stays within {tol * 1e3:.3f} mm "
                             "(5 % of the peak, at least two encoder counts)",
            "residual_error_mm": float(np.mean(tail)) * 1e3,
            "max_abs_voltage_V": float(np.max(np.abs(run["voltage_demand"]))),
            "stop_reason": run.meta.get("stop_reason"),
        }


def run_disturbance(name: str, rig: Rig, gain, config: LinearFlexibleJointConfig, *,
                    integral_gain: float = 0.0, bench: LabBench | None = None
                    ) -> DisturbanceResult:
    """Zero setpoint, a force pulse on the load cart; peak, recovery and voltage.

    On a real rig the pulse is the person's finger (lab 004 in-lab step 21): the bench
    asks for it.
    """
    bench = bench if bench is not None else LabBench()
    dt = rig.sample_time_s
    n = int(round(config.disturbance_duration_s / dt))
    start = 0.5
    controller = feedback(gain, config, sample_time_s=dt, max_voltage_V=rig.max_voltage_V,
                          setpoint=np.zeros(n), integral_gain=integral_gain)
    options = {"disturbance_N": config.disturbance_N, "disturbance_start_s": start,
               "disturbance_width_s": config.disturbance_width_s}
    run = bench.run(rig, controller, stage=name, duration_s=config.disturbance_duration_s,
                    step=steps.linear_disturbance(config.disturbance_N, start,
                                                  config.disturbance_width_s),
                    limits=SafetyLimits({"x_c": X_C_LIMIT_M}), prepare_options=options,
                    keep=False)
    run.meta["controller"] = controller.describe()
    run = bench.keep(name, run.with_signals(dx=run["x_2"] - run["x_c"]))
    return DisturbanceResult(run, config.disturbance_N, start, config.disturbance_width_s)


def summary_lines(results: Mapping[str, Any]) -> list[str]:
    """A few lines for the terminal after a run."""
    r = results
    ident = r["identification"]
    line = f"identified Ks = {ident['stiffness_N_per_m']:.2f} N/m, Beq2 = " \
           f"{ident['damping_Ns_per_m']:.3f} N*s/m"
    true = r["rig"].get("true_parameters", {})
    if "Ks" in true:
        line += f"; the twin's true Ks = {true['Ks']:.2f} N/m"
    qi = r["lqi_design"]
    lines = [line, f"K = [{', '.join(f'{v:.4g}' for v in r['design']['K'])}], "
             f"Ki = {qi['Ki']:.4g} ({qi['integrator']} integrator"
             + ("" if qi["workbook_integrator"] else ", a named deviation") + ")"]
    lines += [stage_line(stage, r[stage], ("ess", "steady_state_error_mm", "mm", 4))
              for stage in ("simulation", "lqr_rig", "lqi_simulation", "lqi_rig")]
    for name in ("lqr", "lqi"):
        d = r["disturbance"][name]
        lines.append(f"disturbance {name.upper()}: peak {fixed(d['peak_displacement_mm'])} mm, "
                     f"recovery {fixed(d['recovery_time_s'])} s, residual "
                     f"{fixed(d['residual_error_mm'], 4)} mm, |Vm|max "
                     f"{fixed(d['max_abs_voltage_V'])} V")
    return lines


def oscillating_body(params: Mapping[str, float]) -> OscillatingBody:
    """The load cart oscillates in the free response: its lumped mass ``Mc2``."""
    return OscillatingBody(params["Mc2"], "translational",
                           f"Mc2 of the load cart ({params['Mc2']:.6g} kg)")


def _identify(rig: Rig, config: LinearFlexibleJointConfig, base_params: ParameterSet,
              bench: LabBench) -> IdentificationPart:
    """The clamped free response and ``Identify(p1, p2, Period)`` (assignment 3)."""
    dt = rig.sample_time_s
    n_free = int(round(config.free_oscillation_s / dt))
    free = bench.run(rig, OpenLoop(np.zeros(n_free)), stage="free_oscillation",
                     duration_s=config.free_oscillation_s,
                     step=steps.linear_free_response(config.compression_mm),
                     experiment="free_oscillation",
                     prepare_options={"initial_x2_m": -config.compression_mm / 1e3})
    found = identify_free_oscillation(free.time, free["x_2"], inertia=base_params.Mc2,
                                      n_peaks=2, kind="translational", name="x_2")
    p1, p2 = (float(v) - found.offset for v in found.peak_values)
    ident = identify_two_peaks(p1, p2, found.period_s, mass_or_inertia=base_params.Mc2)
    details = {"p1_mm": p1 * 1e3, "p2_mm": p2 * 1e3, "peak_times_s": found.peak_times_s.tolist(),
               "offset_m": found.offset,
               "rule": "first two positive peaks after the release, one period apart "
                       "(lab 004 Identify(p1, p2, Period))"}
    return IdentificationPart(ident, free, {k: k not in config.overrides for k in ("Ks", "Beq2")},
                              kind="translational", details=details)


def run_lab(*, config: LinearFlexibleJointConfig | None = None,
            rig_factory: Callable[[], Rig] | None = None,
            progress: Callable[[str], None] | None = None,
            bench: LabBench | None = None) -> LabResult:
    """Do the whole lab and return the results (see the module doc for the stages).

    ``bench`` (:class:`flexlab.bench.session.LabBench`) is the person asked before each
    stage on the rig and where each stage goes as it ends (default: nobody, nowhere).
    """
    config, say, bench, rig, base_params = start_run(
        LAB, config, rig_factory=rig_factory, progress=progress, bench=bench)
    dt = rig.sample_time_s
    runs: dict[str, Run] = {}

    if hasattr(rig, "recalibrate"):
        say("load-cart encoder gain: both carts slid together along a ruler")
    encoder = load_cart_encoder_stage(rig, bench)

    say("free response: motorized cart clamped, load cart released from a compressed spring")
    ident = _identify(rig, config, base_params, bench)
    runs["free_oscillation"] = ident.run
    identified = {k: v for k, v in (("Ks", ident.result.stiffness), ("Beq2", ident.result.damping))
                  if ident.used_in_model[k]}
    params = base_params.replace(**identified, source="identified from the free response",
                                 name=base_params.name) if identified else base_params

    say("model: Lagrangian, linear, voltage input")
    model = linear_model(params)
    q, r = config.weights()
    q5, r5 = config.lqi_weights()

    say("LQR design and simulation")
    design = lqr(model, Q=np.diag(q), R=r)

    def sim_rig() -> LinearModelRig:
        return LinearModelRig(model, lab=LAB.id, sample_time_s=dt)

    stages = {"simulation": run_cart_tracking("simulation", sim_rig(), design.gain, config)}
    bench.keep("simulation", stages["simulation"].run)
    # the LQR work of lab 004 sec. 7.3 in simulation (untuned start, trends, Bryson, tuning)
    from flexlab.labs.workbook_designs import cart_study

    study = cart_study(LAB, params, config, config.tracking_setup())
    say("LQR on the rig")
    stages["lqr_rig"] = run_cart_tracking("lqr_rig", rig, design.gain, config, bench=bench)
    say("LQI design, simulation and rig")
    integral = lqi(model, Q=np.diag(q5), R=r5, output="x_2")
    stages["lqi_simulation"] = run_cart_tracking("lqi_simulation", sim_rig(), integral.gain,
                                                 config, integral_gain=integral.Ki)
    bench.keep("lqi_simulation", stages["lqi_simulation"].run)
    stages["lqi_rig"] = run_cart_tracking("lqi_rig", rig, integral.gain, config,
                                          integral_gain=integral.Ki, bench=bench)
    runs.update({name: stage.run for name, stage in stages.items()})

    say("disturbance rejection: a force pulse on the load cart")
    disturbance = {}
    for name, gain, ki in (("lqr", design.gain, 0.0), ("lqi", integral.gain, integral.Ki)):
        disturbance[name] = run_disturbance(f"disturbance_{name}", rig, gain, config,
                                            integral_gain=ki, bench=bench)
        runs[f"disturbance_{name}"] = disturbance[name].run

    model_details = {**plant.analysis(model), "force_per_volt_N_per_V": plant.force_gain(params),
                     "back_emf_damping_Ns_per_m": plant.back_emf_damping(params)}
    lqi_details = config.integrator_summary()
    parts = {"identification": ident, "model": ModelPart(model, params, model_details),
             "design": DesignPart(design, LQR_LAW), "lqi_design": DesignPart(integral, LQI_LAW,
                                                                             lqi_details),
             "disturbance": disturbance, "design_study": study}
    if encoder is not None:
        parts = {"load_cart_encoder": encoder, **parts}
    return LabResult(lab=LAB, config=config, rig=rig.provenance(),
                     nominal=nominal_parameters(), parameters=params, model=model, parts=parts,
                     stages=stages, runs=runs)


def design_space() -> DesignSpace:
    """LQR, LQI and the workbook's Ki as the studio's knobs
    (:mod:`flexlab.labs.cart_design_space`)."""
    return cart_design_space(LAB, lqr_law=LQR_LAW, lqi_law=LQI_LAW, lqr_q=DEFAULT_Q,
                             lqr_r=DEFAULT_R)


def _build_report(result: LabResult, **options):
    """The lab's report (see :func:`flexlab.report.lab_report.build_report`)."""
    from flexlab.report.linear_flexible_joint import build

    return build(result, **options)


def rehydrate(results, runs) -> LabResult:
    """A finished run's result again from its folder (:func:`flexlab.labs.rehydrate.cart`)."""
    return rehydrate_cart(LAB, results, runs)


LAB = Lab(
    **info_of(__name__), nominal_parameters=nominal_parameters, linear_model=linear_model,
    oscillating_body=oscillating_body, make_virtual_rig=make_virtual_rig,
    real_rig_factory=real_rig_factory, check_config=check_config, summary_lines=summary_lines,
    default_design=default_design, runtime_controller=runtime_controller,
    draw_twin_parameters=draw_twin_parameters, design_space=design_space, rehydrate=rehydrate,
    simulate_design=simulate_design, config_type=LinearFlexibleJointConfig,
    design_method="LQR and LQI", procedure=run_lab, build_report=_build_report,
    reference_states=REFERENCE_STATES, tuning_problem=tuning_problem,
    workbook_settings=cart_settings,
    frequency_analysis_note="analyze frequency covers the rotary labs (reference on theta, "
    "output theta); the linear flexible joint tracks x_2 with x_ref = [x_d, x_d, 0, 0], not "
    "analysed yet")
