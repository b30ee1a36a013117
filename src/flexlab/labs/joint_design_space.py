"""The Rotary Flexible Joint's pole placement as the studio's knobs.

:func:`design_space` is the joint lab's :attr:`flexlab.labs.base.Lab.design_space`: zeta,
wn and the two extra poles, starting at workbook 001 sec. 3.1's, and the state estimate.
It takes the lab (its model, configuration, checks and runtime controller) as an
argument, so the lab module can import it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from flexlab.design.place import place
from flexlab.labs import rotary_designs as rd
from flexlab.labs.base import Lab
from flexlab.labs.design_space import Choice, DesignSpace, Knob, state_feedback_design
from flexlab.labs.parts import LabDesign

__all__ = ["design_space", "plant_family"]


def plant_family(params: Mapping[str, float]) -> tuple[tuple[str, dict[str, float]], ...]:
    """The uncertainty band's plants: ``Ks`` +-20 % and the twin's friction as ``Beq``.

    ``Beq`` 0.007 is the twin's largest viscous friction; 0.027 adds its largest
    load-gear Coulomb torque (0.02 N*m) counted as viscous friction at 1 rad/s.
    """
    ks, beq = float(params["Ks"]), float(params["Beq"])
    return (("Ks -20 %", {"Ks": 0.8 * ks}), ("Ks +20 %", {"Ks": 1.2 * ks}),
            (f"Beq {max(beq, 0.007):g}", {"Beq": max(beq, 0.007)}),
            (f"Beq {max(beq, 0.027):g}", {"Beq": max(beq, 0.027)}))


def design_space(lab: Lab, *, control_law: str, positions: Sequence[str],
                 estimators: Sequence[str]) -> DesignSpace:
    """Pole placement as knobs: zeta, wn and the two extra poles, starting at workbook 001
    sec. 3.1's, and the state estimate (the workbook's high-gain observers, filtered
    derivatives, or the Kalman filter of the model).

    Parameters
    ----------
    lab : Lab
        The joint lab (its configuration type, model, checks and runtime controller).
    control_law : str
        The lab's control law, for the design's record.
    positions : sequence of str
        The measured positions, in state order.
    estimators : sequence of str
        The state estimates the lab runs.

    Returns
    -------
    DesignSpace
    """

    def design(params, values, *, gain=None):
        config = lab.config_type(zeta=values["zeta"], wn=values["wn"],
                                 extra_poles=(values["p3"], values["p4"]))
        model = lab.linear_model(params)
        if gain is None:
            lab.check_config(config)
            made = place(model, poles=config.desired_poles())
            rule = (f"poles placed: zeta {values['zeta']:g}, wn {values['wn']:g} rad/s, extra "
                    f"{values['p3']:g}, {values['p4']:g}")
        else:
            made = state_feedback_design(model, gain)
            rule = made.rule
        cut = tuple(float(c) for c in config.observer_cutoff_rad_s)
        running = dataclasses.replace(config, estimator=values["estimator"])
        k = made.gain

        def factory(setpoint, dt, vmax, integral):
            return lab.runtime_controller(k, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                          config=running, model=model)

        return LabDesign(lab.id, params, model, made, factory, rule=rule,
                         reference_states=("theta",), control_law=control_law,
                         controller={"positions": positions, "velocity": values["estimator"],
                                     "cutoff_rad_s": cut, "zero_at_start": ()})

    start = lab.config_type()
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
        choices=(Choice("estimator", "state estimate", tuple(estimators), "high-gain-observer",
                        help="how the controller estimates the state (the workbook's is the "
                             "high-gain observer)"),),
        presets={"workbook (001 sec. 3.1)": {"zeta": 0.6, "wn": 20.0, "p3": -30.0, "p4": -40.0},
                 "flexlab's default": {"zeta": start.zeta, "wn": start.wn,
                                       "p3": start.extra_poles[0], "p4": start.extra_poles[1]}},
        plant_family=plant_family,
        notes=("workbook 001 sec. 3.1: zeta 0.6, wn 20 rad/s, extra poles -30 and -40",
               "flexlab's default: zeta 0.75, wn 14 rad/s (the workbook's poles ask about "
               "12.5 V at its 2000 deg/s edges)"))
