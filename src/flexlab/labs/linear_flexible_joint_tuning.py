"""The linear flexible joint's tuning problem: the workbook's LQI, or its LQR stage.

Lab 004's controller is state feedback with an integrator of the load cart's error
(in-lab steps 11-13): ``u = K (x_ref - x) + Ki * integral(x_d - x_2) dt`` with
``x_ref = [x_d, x_d, 0, 0]``, the gains from an LQR on the model augmented with the
integral.  ``flexlab tune --lab linear-flexible-joint`` searches the five diagonal weights
of that LQI (``R = 1``) in simulation of the lab's square-wave tracking experiment with
the lab's own controller (filtered derivatives, the plain integrator), then confirms on
the twin; ``integral=False`` (``--no-integrator``) tunes the four weights of the LQR
stage instead.

The plain integrator cannot meet the overshoot and the steady-state error specifications
together on this setpoint with any gains (``docs/labs/linear-flexible-joint.md``): the
tuner says so through its ``blocking`` result and :data:`NOTES`, and keeps the
specifications and the integrator as they are.

Examples
--------
>>> p = tuning_problem()
>>> p.weight_names, p.gain_family.kind
(('q1', 'q2', 'q3', 'q4', 'q5'), 'LQI')
>>> tuning_problem(integral=False).gain_family.kind
'LQR'
"""

from __future__ import annotations

import functools

import numpy as np

from flexlab.errors import DesignError
from flexlab.labs.registry import load_lab
from flexlab.params.core import ParameterSet

__all__ = ["LQI_BOUNDS", "LQR_BOUNDS", "NOTES", "tuning_problem"]

LAB_ID = "linear-flexible-joint"

#: Search range of the LQI weights on [x_c, x_2, x_c_dot, x_2_dot, integral of the x_2
#: error] (R = 1), about two decades either side of the lab's default weights.  ``q5``
#: stays at or above 1e3 (``Ki`` about 30 V/(m*s)): the model has no friction, and with an
#: integral far weaker (``q5`` below about 2) the loop is the LQR stage in all but name and
#: meets every specification in simulation while removing nothing on the rig.
LQI_BOUNDS = ((1e2, 1e6), (1e1, 1e6), (1e-2, 1e3), (1.0, 1e4), (1e3, 1e8))
#: Search range of the LQR weights on [x_c, x_2, x_c_dot, x_2_dot] (R = 1).
LQR_BOUNDS = ((1e2, 1e6), (1e1, 1e6), (1e-3, 1e3), (1.0, 1e4))
_AREA = ("with the workbook's plain integrator the integral is back at rest at the end of "
         "a level only when the load cart is, so a step without steady-state error has zero "
         "net error area and the area of the rise comes back as overshoot (no voltage "
         "sequence within 10 V gives less than 31.7 % with the 0.6 s settling time on the "
         "nominal model); a weaker integral keeps the overshoot down only by not returning "
         "within the level, and what it has not returned is the steady-state error (see "
         "docs/labs/linear-flexible-joint.md)")
#: Why a specification may not be met, shown when it blocks or fails on the rig.
NOTES = {
    "lqi": {"overshoot": _AREA, "steady_state_error": _AREA},
    "lqr": {"steady_state_error": "the model has no Coulomb friction: the LQR's steady-state "
                                  "error is zero in simulation and is what the motorized "
                                  "cart's friction leaves on the rig (in-lab step 10)"},
}


def tuning_problem(params: ParameterSet | None = None, *, config=None, integral: bool = True,
                   sample_time_s: float = 1e-3):
    """The cart's LQI (or, with ``integral=False``, LQR) tuning problem.

    Parameters
    ----------
    params : ParameterSet, optional
        The design model's parameters (default: the catalog's).
    config : LinearFlexibleJointConfig, optional
        The lab's configuration: tracking setup, filters, the reference weights
        (``lqi_q``/``lqi_r`` or ``q``/``r``) and the integrator (default: the lab's).
    integral : bool
        Tune the LQI (the lab's default controller) or the LQR stage.
    sample_time_s : float
        The loop's sample time.

    Raises
    ------
    DesignError
        For a named integrator option or anti-windup: those are not linear controllers,
        and the tuner scores linear ones only.
    """
    from flexlab.design.tune import TuningProblem
    from flexlab.design.tuning_family import lqi_family, lqr_family

    lab = load_lab(LAB_ID)
    config = config or lab.config_type()
    lab.check_config(config)
    if integral and (config.integrator != "plain" or config.anti_windup):
        raise DesignError(f"the tuner tunes the workbook's plain integrator; the "
                          f"{config.integrator!r} integrator"
                          f"{' with anti-windup' if config.anti_windup else ''} is not a "
                          "linear controller: run it with its weights (flexlab run "
                          "--integrator ... --lqi-q ...)")
    params = params if params is not None else lab.nominal_parameters()
    base, r = config.lqi_weights() if integral else config.weights()
    bounds = LQI_BOUNDS if integral else LQR_BOUNDS
    controller = functools.partial(lab.runtime_controller, config=config)
    law = controller(np.zeros(4), [0.0], sample_time_s=sample_time_s,
                     integral_gain=1.0 if integral else 0.0).describe()["law"]
    if not integral:
        law = law.replace(" + Ki * integral(x_d - x_2) dt", "")
    model = lab.linear_model(params)
    states = model.states
    labels = tuple(f"K{i + 1} ({s})" for i, s in enumerate(states))
    space = lab.design_space() if lab.design_space is not None else None
    family = space.plant_family(params) if space is not None and space.plant_family else ()
    return TuningProblem(
        lab=lab.id, params=params, model_factory=lab.linear_model,
        setup=config.tracking_setup(), positions=("x_c", "x_2"), zero_at_start=(),
        derivative_cutoff_rad_s=tuple(config.derivative_cutoff_rad_s),
        sample_time_s=sample_time_s,
        weight_names=tuple(f"q{i + 1}" for i in range(len(base))), bounds=bounds,
        base_q=tuple(base), r=r, robust_family=tuple(family),
        rig_factory=lambda seed: lab.make_virtual_rig(seed, sample_time_s),
        default_criterion="robust",
        family=lqi_family("x_2") if integral else lqr_family(), controller=controller,
        closest="fewest-failing", notes=NOTES["lqi" if integral else "lqr"],
        control_law=law, gain_labels=labels)
