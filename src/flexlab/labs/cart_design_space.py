"""The Linear Flexible Joint's LQR, LQI and the workbook's Ki as the studio's knobs.

:func:`design_space` is the cart lab's :attr:`flexlab.labs.base.Lab.design_space`: the
weights q1..q5 and R, the Ki set by hand, and the integral action.  It takes the lab (its
model, configuration, checks and runtime controller) and the lab's constants as
arguments, so the lab module can import it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from flexlab.design.bryson import bryson_weights
from flexlab.design.lqi import lqi
from flexlab.design.lqr import lqr
from flexlab.labs.base import Lab
from flexlab.labs.design_space import Choice, DesignSpace, Knob, state_feedback_design
from flexlab.labs.parts import LabDesign

__all__ = ["BRYSON_MAXIMA", "INTEGRAL_ACTIONS", "design_space", "plant_family"]

#: The integral actions the cart's design offers: the lab's LQI, the workbook's Ki slider on
#: the LQR gain (in-lab step 13), or none (the LQR stage).
INTEGRAL_ACTIONS = ("LQI (q5 weights the integral)", "Ki set by hand", "none (LQR)")
#: Starting maxima of Bryson's rule: the setpoint's 20 mm on both carts, 0.2 m/s, 10 V
#: (lab 004 gives no Bryson ranges; flexlab's choice).
BRYSON_MAXIMA = {"x_c": 0.02, "x_2": 0.02, "x_c_dot": 0.2, "x_2_dot": 0.2, "Vm": 10.0}


def plant_family(params: Mapping[str, float]) -> tuple[tuple[str, dict[str, float]], ...]:
    """The uncertainty band's plants: the twin's spreads, ``Ks`` +-20 %, ``Beq`` +15 %,
    ``Beq2`` +30 %."""
    ks, beq, beq2 = float(params["Ks"]), float(params["Beq"]), float(params["Beq2"])
    return (("Ks -20 %", {"Ks": 0.8 * ks}), ("Ks +20 %", {"Ks": 1.2 * ks}),
            ("Beq +15 %", {"Beq": 1.15 * beq}), ("Beq2 +30 %", {"Beq2": 1.3 * beq2}))


def design_space(lab: Lab, *, lqr_law: str, lqi_law: str, lqr_q: Sequence[float],
                 lqr_r: float) -> DesignSpace:
    """LQR, LQI and the workbook's Ki as knobs (q1..q5, R, Ki, the integral action).

    Parameters
    ----------
    lab : Lab
        The cart lab (its configuration type, model, checks and runtime controller).
    lqr_law, lqi_law : str
        The lab's control laws without and with the integral action.
    lqr_q, lqr_r : sequence of float, float
        The weights of the lab's LQR stage, a preset.

    Returns
    -------
    DesignSpace
    """
    config = lab.config_type()
    cut = tuple(float(c) for c in config.derivative_cutoff_rad_s)

    def design(params, values, *, gain=None):
        model = lab.linear_model(params)
        mode = values["integral"]
        q = [values[f"q{i}"] for i in range(1, 6 if mode == INTEGRAL_ACTIONS[0] else 5)]
        integral = None
        if gain is not None:
            g = np.asarray(gain, dtype=float).ravel()
            ki = float(g[4]) if g.size == 5 else (values["ki"] if mode == INTEGRAL_ACTIONS[1]
                                                   else 0.0)
            made = state_feedback_design(model, g[:4] if g.size == 5 else g, integral_gain=ki,
                                         output="x_2")
            rule = made.rule
        elif mode == INTEGRAL_ACTIONS[0]:
            lab.check_config(dataclasses.replace(config, lqi_q=tuple(q), lqi_r=values["r"]))
            made = integral = lqi(model, Q=np.diag(q), R=values["r"], output="x_2")
            ki = integral.Ki
            rule = f"LQI, Q = diag({', '.join(f'{v:g}' for v in q)}), R = {values['r']:g}"
        else:
            lab.check_config(dataclasses.replace(config, q=tuple(q), r=values["r"]))
            base = lqr(model, Q=np.diag(q), R=values["r"])
            ki = values["ki"] if mode == INTEGRAL_ACTIONS[1] else 0.0
            rule = f"LQR, Q = diag({', '.join(f'{v:g}' for v in q)}), R = {values['r']:g}"
            made = base if not ki else state_feedback_design(
                model, base.gain, integral_gain=ki, output="x_2", base=base,
                rule=f"{rule}, Ki = {ki:g} set by hand")
        k = np.asarray(made.K, dtype=float).ravel()

        def factory(setpoint, dt, vmax, with_integral):
            return lab.runtime_controller(k, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                          integral_gain=ki if with_integral else 0.0,
                                          config=config)

        return LabDesign(lab.id, params, model, made, factory, lqi=integral, rule=rule,
                         reference_states=lab.reference_states,
                         control_law=lqi_law if ki else lqr_law,
                         controller={"positions": ("x_c", "x_2"), "velocity": "filtered "
                                     "derivative", "cutoff_rad_s": cut, "zero_at_start": (),
                                     "integral_gain": ki, **config.integrator_summary()})

    start_q, start_r = config.lqi_weights()
    start_ki = lqi(lab.linear_model(lab.nominal_parameters()), Q=np.diag(start_q), R=start_r,
                   output="x_2").Ki
    names = ("x_c", "x₂", "ẋ_c", "ẋ₂", "∫(x_d − x₂)")
    knobs = tuple(Knob(f"q{i}", f"q{i} ({n})", v, 1e-2 if i < 5 else 1.0, 1e9 if i < 5 else 1e12,
                       scale="log", group="Q", help=f"weight on {n} in the cost")
                  for i, (n, v) in enumerate(zip(names, start_q, strict=True), start=1))
    knobs += (Knob("r", "R (Vm)", start_r, 1e-3, 1e3, scale="log", group="R",
                   help="weight on the motor voltage in the cost"),
              Knob("ki", "Ki", round(float(start_ki), 3), 0.0, 5e4, unit="V/(m*s)",
                   group="integral", help="gain on the integral of the load-cart error, set "
                                          "by hand as the workbook's slider"))

    def active(values):
        mode = values.get("integral", INTEGRAL_ACTIONS[0])
        base = {"q1", "q2", "q3", "q4", "r"}
        return base | ({"q5"} if mode == INTEGRAL_ACTIONS[0] else
                       {"ki"} if mode == INTEGRAL_ACTIONS[1] else set())

    bryson = bryson_weights(BRYSON_MAXIMA, states=("x_c", "x_2", "x_c_dot", "x_2_dot"),
                            inputs=("Vm",))
    presets = {
        "flexlab LQI (the lab's default)": {
            **{f"q{i}": v for i, v in enumerate(start_q, start=1)}, "r": start_r,
            "integral": INTEGRAL_ACTIONS[0]},
        "flexlab LQR stage": {**{f"q{i}": v for i, v in enumerate(lqr_q, start=1)},
                              "r": lqr_r, "integral": INTEGRAL_ACTIONS[2]},
        "lab 004 start (Q = diag(0, 1, 0, 0), R = 0.5)": {
            "q1": 0.0, "q2": 1.0, "q3": 0.0, "q4": 0.0, "r": 0.5,
            "integral": INTEGRAL_ACTIONS[2]},
        "Q = I, R = 1": {"q1": 1.0, "q2": 1.0, "q3": 1.0, "q4": 1.0, "r": 1.0,
                         "integral": INTEGRAL_ACTIONS[2]},
        "Bryson (setpoint, 0.2 m/s, 10 V)": {
            **{f"q{i}": v for i, v in enumerate(bryson.q, start=1)}, "r": bryson.r,
            "integral": INTEGRAL_ACTIONS[2]},
    }
    return DesignSpace(
        "LQR and LQI", knobs, design,
        choices=(Choice("integral", "integral action", INTEGRAL_ACTIONS, INTEGRAL_ACTIONS[0],
                        help="the lab's LQI, the workbook's Ki slider on the LQR gain, or none"),),
        presets=presets, plant_family=plant_family, bryson_maxima=BRYSON_MAXIMA, active=active,
        notes=("lab 004's LQR tuning dialog starts from Q = diag(0, 1, 0, 0), R = 0.5 (preset "
               "'lab 004 start'); the page opens on flexlab's default LQI weights",
               "Ki by hand: lab 004 in-lab step 13's slider gain on the integral of the "
               "x_2 error"))
