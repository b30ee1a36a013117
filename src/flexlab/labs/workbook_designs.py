"""Each lab's design study as its workbook sets it up (:mod:`flexlab.labs.design_study`).

One function per lab, called from the lab's procedure after its design and simulation
stage; each says where its workbook starts, which knobs it varies and how, and who chose
the design the lab runs on the rig.

* :func:`link_study` -- workbook 000 sec. 3.4.1: ``Q = I, R = 1``, each ``q_i`` (and
  ``R``) up and down by a decade from there, Bryson's rule with lab 003's maxima, the
  one-at-a-time tuning from Bryson's design, and flexlab's tuned (or the user's) weights;
* :func:`joint_study` -- workbook 001 sec. 3.1: the specified poles, each of ``zeta``,
  ``omega_n`` and the two extra poles moved from there;
* :func:`cart_study` -- lab 004 sec. 7.3: the untuned ``Q = diag(0, 1, 0, 0), R = 0.5``,
  the trends of each weight around the weights the lab runs, Bryson's rule with
  flexlab's maxima, and the tuning from Bryson's design.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from flexlab.labs.design_study import DesignStudy, design_study
from flexlab.tracking import TrackingSetup

__all__ = ["BRYSON_RANGES_003", "CART_START", "JOINT_VARIATIONS", "LINK_START", "cart_study",
           "joint_study", "link_study"]

#: Workbook 000 sec. 3.4.1 step 1: the LQR starts at Q = diag(1, 1, 1, 1), R = 1.
LINK_START = {"q1": 1.0, "q2": 1.0, "q3": 1.0, "q4": 1.0, "r": 1.0}
#: Lab 003 Part B's suggested ranges of Bryson's maxima (rad, rad, rad/s, rad/s, V).
BRYSON_RANGES_003 = {"theta": (0.05, 0.1), "alpha": (0.1, 0.1), "theta_dot": (1.0, 1.0),
                     "alpha_dot": (0.4, 0.6), "Vm": (0.8, 1.2)}
#: Lab 004 sec. 7.3 step 7: the untuned values of the LQR tuning dialog.
CART_START = {"q1": 0.0, "q2": 1.0, "q3": 0.0, "q4": 0.0, "r": 0.5}
#: The joint's one-at-a-time moves from the specified poles (workbook 001 sec. 3.1 gives
#: zeta 0.6, omega_n 20 rad/s, -30, -40): each damping ratio by 0.2, each frequency and
#: pole halved and doubled (flexlab's choice; the workbook does not vary them).
JOINT_VARIATIONS = {"zeta": (0.4, 0.8), "wn": (10.0, 40.0), "p3": (-15.0, -60.0),
                    "p4": (-20.0, -80.0)}


def _weights(q: Sequence[float], r: float) -> dict[str, float]:
    return {**{f"q{i}": float(v) for i, v in enumerate(q, start=1)}, "r": float(r)}


def link_study(lab, params, design, setup: TrackingSetup) -> DesignStudy:
    """The link's design work (workbook 000 sec. 3.4.1, lab 003 Part B).

    ``design`` is the lab's :class:`~flexlab.labs.parts.DesignPart` (its ``weights``
    detail says whether the user gave them or flexlab chose them; ``rig_tuning`` that they
    were tuned on the rig).
    """
    w = design.details["weights"]
    by_user = w.get("rule") == "given by the user"
    author = ("given by the user" if by_user else
              "flexlab: q3 tuned in simulation, then on the rig" if "rig_tuning" in
              design.details else "flexlab's automatic tuner")
    return design_study(
        lab, params, setup=setup,
        implemented_values=_weights(w["chosen_q"], w["chosen_r"]),
        implemented_label="your weights (--q, --r)" if by_user else "flexlab's weights",
        implemented_author=author,
        start_values=LINK_START, start_label="workbook start: Q = I, R = 1",
        bryson_ranges=BRYSON_RANGES_003, tune_from="bryson",
        notes=("the q_i study varies each weight by a decade from Q = I, R = 1, as workbook "
               "000 sec. 3.4.1 step 4 asks (R is varied too, for pre-lab question 4)",
               "Bryson's maxima are taken inside lab 003's suggested ranges"))


def joint_study(lab, params, config, design, setup: TrackingSetup) -> DesignStudy:
    """The joint's placement study (workbook 001 sec. 3.1 and 3.4.1); ``design`` is the
    lab's :class:`~flexlab.labs.parts.DesignPart`."""
    given = config.poles is not None
    start = {"zeta": 0.6, "wn": 20.0, "p3": -30.0, "p4": -40.0}
    values: Mapping[str, Any] = start if given else {
        "zeta": config.zeta, "wn": config.wn, "p3": config.extra_poles[0],
        "p4": config.extra_poles[1]}
    default = type(config)()
    flexlab = {"zeta": default.zeta, "wn": default.wn, "p3": default.extra_poles[0],
               "p4": default.extra_poles[1]}
    label, author = (("the workbook's poles", "workbook") if not given and dict(values) == start
                     else ("flexlab's poles", "flexlab (its default dominant pair)")
                     if not given and dict(values) == flexlab else
                     ("your poles", "given by the user"))
    return design_study(
        lab, params, setup=setup, implemented_values=values,
        implemented_gain=design.gain if given else None,
        implemented_label=label, implemented_author=author,
        start_values=start, start_label="workbook poles: ζ = 0.6, ωn = 20 rad/s, -30, -40",
        variation_values=JOINT_VARIATIONS,
        notes=("each of ζ, ωn and the extra poles is moved alone from the workbook's "
               "poles; the moves are flexlab's choice",))


def cart_study(lab, params, config, setup: TrackingSetup) -> DesignStudy:
    """The cart's LQR work (lab 004 sec. 7.3 steps 7-9)."""
    q, r = config.weights()
    by_user = config.q is not None or config.r is not None
    space = lab.design_space()
    plain = space.choice("integral").options[-1]  # "none (LQR)": the LQR stage
    return design_study(
        lab, params, setup=setup, implemented_values=_weights(q, r),
        implemented_label="your weights (--q, --r)" if by_user else "flexlab's weights",
        implemented_author="given by the user" if by_user else
        "flexlab (tuned on the twin; docs/labs/linear-flexible-joint.md)",
        start_values=CART_START, start_label="lab 004 start: Q = diag(0, 1, 0, 0), R = 0.5",
        fixed={"integral": plain}, variations_around="implemented", tune_from="bryson",
        notes=("the trends table varies each weight by a decade around the weights the lab "
               "runs (a weight that is 0 is raised to 1)",
               "lab 004 gives no Bryson maxima: flexlab takes the setpoint's 20 mm for both "
               "carts, 0.2 m/s and 10 V",
               "from the untuned start single changes stall (the settling time and the "
               "one-count error trade against each other), so the tuning starts from "
               "Bryson's design"))
