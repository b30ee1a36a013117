"""Each lab's own controller design on given parameters, without running an experiment.

What ``flexlab run`` designs after its identification stage, here from parameters the
caller gives (the catalog values by default):

* ``rotary-flexible-link``: LQR with weights tuned to the specifications on the model
  (:func:`flexlab.design.tune.tune`, robust criterion, the lab's 10 % margin, then its
  smaller fallback margins), as the lab does when the user gives no weights;
* ``rotary-flexible-joint``: the workbook's poles (zeta 0.6, wn 20 rad/s, -30, -40)
  placed through the companion form;
* ``linear-flexible-joint``: LQR and LQI with the lab's default weights.

:class:`LabDesign` also says how the lab's controller applies the gain (reference
state, velocity estimates, zeroing), which the export and the Gymnasium policies use.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.linear import LinearModel

__all__ = ["REFERENCE_STATES", "LabDesign", "lab_design"]

#: The states each lab's setpoint enters: ``x_d = r * sum(e_i)`` over them.
REFERENCE_STATES = {"rotary-flexible-link": ("theta",), "rotary-flexible-joint": ("theta",),
                    "linear-flexible-joint": ("x_c", "x_2")}


@dataclass(frozen=True, eq=False)
class LabDesign:
    """A lab's design on one set of parameters.

    Attributes
    ----------
    lab : str
        Lab id.
    parameters : ParameterSet
        The parameters of the design model.
    model : LinearModel
        The design model.
    design : LQRDesign or PolePlacement
        The state-feedback design (``K``; ``Q``, ``R`` for an LQR).
    lqi : LQIDesign or None
        The integral-action design of the linear flexible joint.
    rule : str
        How the gain was chosen.
    reference_states : tuple of str
        The states the setpoint enters (``x_d = r * sum(e_i)``).
    control_law : str
        The law as the lab applies it.
    controller : dict
        How the lab's controller estimates the rates: ``positions``,
        ``velocity`` (``"filtered derivative"`` or ``"high-gain observer"``),
        ``cutoff_rad_s`` per position and ``zero_at_start``.
    """

    lab: str
    parameters: Any
    model: LinearModel
    design: Any
    lqi: Any = None
    rule: str = ""
    reference_states: tuple[str, ...] = ()
    control_law: str = ""
    controller: dict = field(default_factory=dict)

    @property
    def gain(self) -> np.ndarray:
        """The state-feedback gain as a 1-D array."""
        return np.asarray(self.design.K, dtype=float).ravel()

    def __repr__(self) -> str:
        return short_repr(self, lab=self.lab, K=self.gain, rule=self.rule,
                          lqi=None if self.lqi is None else self.lqi.gain)


def lab_design(lab_id: str, *, params: Any = None) -> LabDesign:
    """The design ``flexlab run <lab_id>`` would make with ``params`` as its model.

    Parameters
    ----------
    lab_id : str
        One of the registered labs.
    params : ParameterSet, optional
        Design parameters (default: the lab's nominal ones).

    Returns
    -------
    LabDesign

    Raises
    ------
    ParameterError
        For an unknown lab.

    Examples
    --------
    >>> d = lab_design("rotary-flexible-joint")
    >>> d.reference_states, d.controller["velocity"]
    (('theta',), 'high-gain observer')
    """
    from flexlab.labs import get_lab

    lab = get_lab(lab_id).load()
    params = params if params is not None else lab.nominal_parameters()
    model = lab.linear_model(params)
    if lab_id == "rotary-flexible-link":
        return _link(lab, params, model)
    if lab_id == "rotary-flexible-joint":
        return _joint(lab, params, model)
    return _cart(lab, params, model)


def _link(lab, params, model) -> LabDesign:
    from flexlab.design.lqr import lqr
    from flexlab.design.tune import tune

    config = lab.LabConfig()
    problem = lab.tuning_problem(params, config=config, ks_spread=0.1)
    result = tune(problem, margin=lab.TUNING_MARGIN, criterion="robust")
    for fallback in lab.TUNING_FALLBACK_MARGINS:
        if result.passed:
            break
        result = tune(problem, margin=fallback, criterion="robust")
    design = lqr(model, Q=np.diag(result.q), R=result.r)
    cut = tuple(float(c) for c in config.derivative_cutoff_rad_s)
    return LabDesign(lab.LAB_ID, params, model, design, rule=result.rule,
                     reference_states=REFERENCE_STATES[lab.LAB_ID],
                     control_law="u = K (x_d - x), x_d = [theta_d, 0, 0, 0]",
                     controller={"positions": ("theta", "alpha"),
                                 "velocity": "filtered derivative", "cutoff_rad_s": cut,
                                 "zero_at_start": ("alpha",)})


def _joint(lab, params, model) -> LabDesign:
    from flexlab.design.place import place

    config = lab.LabConfig()
    poles = config.desired_poles()
    design = place(model, poles=poles)
    cut = tuple(float(c) for c in config.observer_cutoff_rad_s)
    return LabDesign(lab.LAB_ID, params, model, design,
                     rule=f"poles placed: zeta {config.zeta:g}, wn {config.wn:g} rad/s, extra "
                          f"{', '.join(f'{p:g}' for p in config.extra_poles)} "
                          "(workbook 001 sec. 3.1)",
                     reference_states=REFERENCE_STATES[lab.LAB_ID],
                     control_law="u = K (x_d - x), x_d = [theta_d, 0, 0, 0]",
                     controller={"positions": ("theta", "alpha"),
                                 "velocity": "high-gain observer", "cutoff_rad_s": cut,
                                 "zero_at_start": ()})


def _cart(lab, params, model) -> LabDesign:
    from flexlab.design.lqi import lqi
    from flexlab.design.lqr import lqr

    config = lab.LabConfig()
    q, r = config.weights()
    q5, r5 = config.lqi_weights()
    design = lqr(model, Q=np.diag(q), R=r)
    integral = lqi(model, Q=np.diag(q5), R=r5, output="x_2")
    cut = tuple(float(c) for c in config.derivative_cutoff_rad_s)
    return LabDesign(lab.LAB_ID, params, model, design, lqi=integral,
                     rule="the lab's default LQR and LQI weights (docs/labs/"
                          "linear-flexible-joint.md)",
                     reference_states=REFERENCE_STATES[lab.LAB_ID],
                     control_law="u = K (x_ref - x) + Ki integral(x_d - x_2) dt, "
                                 "x_ref = [x_d, x_d, 0, 0]",
                     controller={"positions": ("x_c", "x_2"),
                                 "velocity": "filtered derivative", "cutoff_rad_s": cut,
                                 "zero_at_start": (),
                                 "integral_band_m": config.integral_band_mm / 1e3})
