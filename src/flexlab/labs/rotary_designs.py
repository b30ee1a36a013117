"""The default designs of the two rotary labs at the workbooks' own settings, with reasons.

At the workbooks' setpoint (a unit square wave through a rate limiter of slew 100 /s,
then the amplitude gain: 3000 deg/s at +-30 deg for the link, 2000 deg/s at +-20 deg for
the joint) and their settling bands (a fraction of the steady-state level, timed from the
switching instant), the designs of flexlab 0.1.0 fail.  This module holds what replaces
them; ``docs/labs/rotary-flexible-link.md`` and ``rotary-flexible-joint.md`` give the
evidence per unit of the virtual rig.

* **State estimate**: a steady-state Kalman filter of the identified lumped model at the
  loop's 1 ms sample time, fed with both measured angles and the applied voltage
  (:func:`flexlab.design.estimator.kalman_filter`).  The workbooks' filtered derivative
  (link) and high-gain observer (joint) stay available and are run beside it.
* **Link** (workbook 000, LQR, ``R = 1``): in simulation ``Q = diag(1500, 10000, q3, 20)``
  with ``q3`` tuned on the model (sec. 3.4.1 step 5); on the rig the simulation's design
  is run first, then ``Q = diag(520, 150, q3, 20)`` with ``q3`` tuned on the rig by
  bisection on the measured overshoot (sec. 3.4.2 steps 9-11;
  :func:`flexlab.design.rig_tuning.tune_weight_on_rig`).
* **Joint** (workbook 001, pole placement): dominant pair ``zeta = 0.75, wn = 14 rad/s``,
  the workbook's ``-30`` and ``-40`` kept.  The workbook's own ``zeta = 0.6, wn = 20``
  is still designed, simulated and reported as the workbook's design.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexlab.design.estimator import KalmanSettings, encoder_noise_rad, gauge_noise_rad

#: The loop's sample time (s): the twins' and the Quanser rigs' 1 kHz clock.
SAMPLE_TIME_S = 1e-3

#: Kalman filter of the link: encoder theta, strain-gauge alpha, applied voltage.
LINK_KALMAN = KalmanSettings(
    input_noise_V=1.0,
    acceleration_noise_rad_s2=(0.0, 1.2),
    measurement_noise_rad=(encoder_noise_rad(4096), gauge_noise_rad()),
    reasons=(
        "input 1 V: what the lumped model misses at the load gear, in volts -- Coulomb "
        "friction 0.01-0.025 N*m (0.08-0.2 V), a viscous friction 0.011-0.017 instead of "
        "the catalog's 0.004 N*m*s/rad (up to 0.8 V at 10 rad/s), motor constants +-4 %",
        "alpha acceleration 1.2 rad/s^2: the distributed-mass link bends 13-17 % more than "
        "the rigid rod of the lumped model for the same hub motion; without this term the "
        "filter follows the link mode at its open-loop damping (about 6 rad/s), and much "
        "more lets the 2nd bending mode into the estimate (chosen on units 10-29 of the "
        "virtual rig, not on the 0-9 the results are shown for)",
        "theta: one encoder count 2 pi/4096 over sqrt(12) (quantization)",
        "alpha: the gauge channel's 7 mV RMS at 0.0606 rad/V and its 16-bit ADC"))

#: Kalman filter of the joint: two encoders and the applied voltage.
JOINT_KALMAN = KalmanSettings(
    input_noise_V=1.0,
    acceleration_noise_rad_s2=(0.0, 0.0),
    measurement_noise_rad=(encoder_noise_rad(4096), encoder_noise_rad(4096)),
    reasons=(
        "input 1 V: load-gear Coulomb friction 0.01-0.02 N*m, viscous friction and motor "
        "constants off the catalog",
        "no extra acceleration: the spring joint is the lumped model's own structure",
        "theta and alpha: one count of a 4096-count encoder over sqrt(12)"))

#: Link LQR weights on [theta, alpha, theta_dot, alpha_dot] and R.  q3 (index 2) is tuned
#: by bisection on the overshoot toward LINK_TUNING_TARGET_OVERSHOOT_PERCENT: in simulation
#: from LINK_SIM_Q over LINK_SIM_Q3_BOUNDS (sec. 3.4.1 step 5), then on the rig from
#: LINK_RIG_Q over LINK_RIG_Q3_BOUNDS (sec. 3.4.2 steps 9-11).  The two bases differ
#: because the lumped model misleads on the rig: the distributed-mass link bends 13-17 %
#: more than the rigid rod for the same hub motion and the gauge adds the 2nd bending
#: mode, so a strong alpha weight (q2 = 10000, K2 near -95 V/rad) turns that extra
#: reading into torque that overshoots the +-0.6 deg band; on the rig the swing is damped
#: through the link's rate (q4) with a small alpha weight (q2 = 150) instead.
LINK_SIM_Q = (1500.0, 10000.0, 20.0, 20.0)
LINK_RIG_Q = (520.0, 150.0, 7.0, 20.0)
LINK_R = 1.0
LINK_TUNED_WEIGHT = 2
LINK_SIM_Q3_BOUNDS = (2.0, 60.0)
LINK_RIG_Q3_BOUNDS = (2.0, 30.0)
#: 70 % of the band: with the band at 1 % of the 60 deg step, the servo settles fastest
#: when it overshoots into the band without leaving it (see flexlab.design.rig_tuning).
LINK_TUNING_TARGET_OVERSHOOT_PERCENT = 0.7
LINK_TUNING_TRIALS = 8

#: Joint poles: the default placement and the workbook's (001 sec. 3.1).
JOINT_ZETA, JOINT_WN, JOINT_EXTRA_POLES = 0.75, 14.0, (-30.0, -40.0)
WORKBOOK_JOINT_ZETA, WORKBOOK_JOINT_WN, WORKBOOK_JOINT_EXTRA_POLES = 0.6, 20.0, (-30.0, -40.0)

#: Seed 003's own specification set for the link (part B): a 30 deg step, 2 % settling,
#: PO <= 5 %, |alpha| <= 10 deg, |Vm| <= 10 V, simulated over 10 s.
SPEC_SET_003 = {"step_deg": 30.0, "duration_s": 10.0, "settling_band": 0.02,
                "settling_time_s": 0.5, "overshoot_percent": 5.0,
                "max_abs_deflection_deg": 10.0, "max_abs_voltage_V": 10.0}


def check_spec_set_003(model, gain: Sequence[float], *, make_controller,
                       sample_time_s: float = SAMPLE_TIME_S) -> dict[str, Any]:
    """Seed 003's specification set for a link design, in simulation on ``model``.

    A 0 -> 30 deg step at t = 0 tracked for 10 s by ``u = K (x_d - x)`` on the exact-ZOH
    model with the lab's controller (``make_controller(gain, setpoint)``, the estimate as
    on the rig), measured in the 2 % band (level and step rules coincide for a step
    from 0).

    Returns
    -------
    dict
        The settings, the metrics, one ``{limit, value, pass}`` per specification,
        ``all_specs_pass`` and the ``run``.
    """
    from flexlab.analysis.step_metrics import step_metrics
    from flexlab.rigs.loop import run_experiment
    from flexlab.rigs.model_rig import LinearModelRig
    from flexlab.signals import StepInput, sample_times

    s = SPEC_SET_003
    step = StepInput(np.radians(s["step_deg"]))
    t = sample_times(s["duration_s"], sample_time_s)
    rig = LinearModelRig(model, lab="rotary-flexible-link", sample_time_s=sample_time_s)
    run = run_experiment(rig, make_controller(gain, step(t)), duration_s=s["duration_s"],
                         meta={"stage": "spec_set_003"})
    m = step_metrics(run.time, run["theta"], step=step.steps(s["duration_s"])[0],
                     band=s["settling_band"], band_rule="level", deflection=run["alpha"],
                     voltage=run["voltage_demand"])
    values = {"settling_time_s": m.settling_time_s, "overshoot_percent": m.overshoot_percent,
              "max_abs_deflection_deg": float(np.degrees(m.max_abs_deflection)),
              "max_abs_voltage_V": m.max_abs_voltage_V}
    specs = {k: {"limit": s[k], "value": v, "pass": bool(v <= s[k])} for k, v in values.items()}
    return {"source": "seed 003 part B: 30 deg step, 2 % settling <= 0.5 s, PO <= 5 %, "
                      "|alpha| <= 10 deg, |Vm| <= 10 V, 10 s, in simulation",
            "settings": dict(s), "metrics": values, "specs": specs,
            "all_specs_pass": all(v["pass"] for v in specs.values()), "run": run}


def check_estimation(estimator: str, choices: Sequence[str], band_rule: str) -> None:
    """Refuse an unknown estimator or band rule (raises DesignError).

    Examples
    --------
    >>> check_estimation("kalman", ("kalman", "filtered-derivative"), "level")
    >>> check_estimation("luenberger", ("kalman",), "level")
    Traceback (most recent call last):
    ...
    flexlab.errors.DesignError: unknown estimator 'luenberger'; choose 'kalman'
    """
    from flexlab.analysis.step_metrics import BAND_RULES
    from flexlab.errors import DesignError

    if estimator not in choices:
        raise DesignError(f"unknown estimator {estimator!r}; choose "
                          f"{', '.join(repr(c) for c in choices)}")
    if band_rule not in BAND_RULES:
        raise DesignError(f"unknown band rule {band_rule!r}; choose "
                          f"{' or '.join(repr(r) for r in BAND_RULES)}")


def kalman_feedback(gain, setpoint, *, settings: KalmanSettings, model, sample_time_s: float,
                    positions: Sequence[str], partial: bool = False,
                    zero_at_start: Sequence[str] = (), max_voltage_V: float = 10.0):
    """``u = K (x_d - x_hat)`` with the steady-state Kalman filter of ``model`` designed
    from ``settings`` at ``sample_time_s`` (an
    :class:`~flexlab.control.estimated_feedback.EstimatedStateFeedback`)."""
    from flexlab.control.estimated_feedback import EstimatedStateFeedback
    from flexlab.control.kalman import KalmanEstimator

    design = settings.design(model, sample_time_s=sample_time_s)
    return EstimatedStateFeedback(gain, estimator=KalmanEstimator(design), positions=positions,
                                  setpoint=setpoint, partial=partial,
                                  zero_at_start=zero_at_start, max_voltage_V=max_voltage_V)
