"""The Rotary Flexible Link's LQR as the studio's knobs.

:func:`design_space` is the link lab's :attr:`flexlab.labs.base.Lab.design_space`: the
weights q1..q4 and R, starting at workbook 000's ``Q = I, R = 1``.  It takes the lab (its
model and runtime controller) and the lab's constants as arguments, so the lab module can
import it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from flexlab.design.bryson import bryson_weights
from flexlab.design.lqr import diagonal_weights, lqr
from flexlab.labs.base import Lab
from flexlab.labs.design_space import DesignSpace, Knob, state_feedback_design
from flexlab.labs.parts import LabDesign

__all__ = ["BRYSON_MAXIMA", "design_space"]

#: Bryson's maxima of lab 003 Part B (inside its suggested ranges: 0.05-0.1 rad, ~0.1 rad,
#: ~1 rad/s, 0.4-0.6 rad/s, 0.8-1.2 V).
BRYSON_MAXIMA = {"theta": 0.1, "alpha": 0.1, "theta_dot": 1.0, "alpha_dot": 0.5, "Vm": 1.0}


def design_space(lab: Lab, *, control_law: str, positions: Sequence[str],
                 zero_at_start: Sequence[str], reference_q: Sequence[float],
                 reference_r: float,
                 plant_family: Callable[[Mapping[str, float]], tuple]) -> DesignSpace:
    """The LQR as knobs: q1..q4 and R, starting at workbook 000's ``Q = I, R = 1``.

    The controller is the lab's with the workbook's filtered derivatives (the gauge zeroed
    at the start).

    Parameters
    ----------
    lab : Lab
        The link lab (its configuration type, model and runtime controller).
    control_law : str
        The lab's control law, for the design's record.
    positions, zero_at_start : sequence of str
        The measured positions in state order, and the ones zeroed on their first reading.
    reference_q, reference_r : sequence of float, float
        The reference LQR weights (the tuner's base), a preset.
    plant_family : callable
        ``(params) -> ((label, overrides), ...)``: the uncertainty band's plants.

    Returns
    -------
    DesignSpace
    """
    running = lab.config_type(estimator="filtered-derivative")
    cut = tuple(float(c) for c in running.derivative_cutoff_rad_s)

    def design(params, values, *, gain=None):
        model = lab.linear_model(params)
        q = [values[f"q{i}"] for i in range(1, 5)]
        if gain is None:
            Q, R = diagonal_weights(q, values["r"], 4)
            made = lqr(model, Q=Q, R=R)
            rule = f"LQR, Q = diag({', '.join(f'{v:g}' for v in q)}), R = {values['r']:g}"
        else:
            made = state_feedback_design(model, gain)
            rule = made.rule
        k = made.gain

        def factory(setpoint, dt, vmax, integral):
            return lab.runtime_controller(k, setpoint, sample_time_s=dt, max_voltage_V=vmax,
                                          config=running)

        return LabDesign(lab.id, params, model, made, factory, rule=rule,
                         reference_states=("theta",), control_law=control_law,
                         controller={"positions": positions, "velocity": "filtered derivative",
                                     "cutoff_rad_s": cut, "zero_at_start": zero_at_start})

    states = ("θ", "α", "θ̇", "α̇")
    knobs = tuple(Knob(f"q{i}", f"q{i} ({s})", 1.0, 1e-2, 1e5, scale="log", group="Q",
                       help=f"weight on {s} in the cost")
                  for i, s in enumerate(states, start=1))
    knobs += (Knob("r", "R (Vm)", 1.0, 1e-3, 1e3, scale="log", group="R",
                   help="weight on the motor voltage in the cost"),)
    bryson = bryson_weights(BRYSON_MAXIMA, states=("theta", "alpha", "theta_dot", "alpha_dot"),
                            inputs=("Vm",))
    presets = {
        "workbook start (000: Q = I, R = 1)": {"q1": 1.0, "q2": 1.0, "q3": 1.0, "q4": 1.0,
                                               "r": 1.0},
        "Bryson (lab 003 Part B)": {**{f"q{i}": v for i, v in enumerate(bryson.q, start=1)},
                                    "r": bryson.r},
        "reference weights (the tuner's base)": {
            **{f"q{i}": v for i, v in enumerate(reference_q, start=1)}, "r": reference_r},
    }
    return DesignSpace(
        "LQR", knobs, design, presets=presets, plant_family=plant_family,
        bryson_maxima=BRYSON_MAXIMA,
        notes=("workbook 000 sec. 3.4.1 starts the LQR at Q = diag(1, 1, 1, 1), R = 1",
               "Bryson's maxima: lab 003 Part B's suggested ranges"))
