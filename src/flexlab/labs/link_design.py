"""The link's default design at the workbook's settings: tuned in simulation, then on the rig.

Workbook 000 has the student tune ``Q`` in simulation (sec. 3.4.1 step 5), run that design
on the hardware (sec. 3.4.2), and tune ``Q`` again there when a specification is missed
(sec. 3.4.2 steps 9-11).  :func:`tune_in_simulation_then_on_rig` does the same with one
weight (``q3``, see :mod:`flexlab.design.rig_tuning`), every trial a full tracking
experiment that is kept:

1. ``q3`` of :data:`~flexlab.labs.rotary_designs.LINK_SIM_Q` bisected on the model's
   overshoot (the simulation's design, ``simulation_design``);
2. that design run on the rig (stage ``full_state_simulation_design``);
3. ``q3`` of :data:`~flexlab.labs.rotary_designs.LINK_RIG_Q` bisected on the rig's measured
   overshoot (stages ``rig_tuning_trial_1`` ...); the chosen weights are the design the
   lab then runs and judges (``full_state``).

The two bases differ because the lumped model misleads on the rig: see
:mod:`flexlab.labs.rotary_designs`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.design.lqr import LQRDesign, lqr
from flexlab.design.rig_tuning import RigTuningResult, tune_weight_on_rig
from flexlab.labs import rotary_designs as rd
from flexlab.linear import LinearModel
from flexlab.rigs.base import Rig
from flexlab.runs import Run
from flexlab.tracking import TrackingSetup, TrackingStage, run_tracking

__all__ = ["RigTunedDesign", "tune_in_simulation", "tune_in_simulation_then_on_rig"]


@dataclass(frozen=True, eq=False)
class RigTunedDesign:
    """The designs of :func:`tune_in_simulation_then_on_rig` and every experiment behind them.

    Attributes
    ----------
    simulation_design : LQRDesign
        ``q3`` tuned on the model.
    simulation_tuning : RigTuningResult
        Its trials (simulated).
    simulation_on_rig : TrackingStage
        The simulation's design run on the rig.
    rig_tuning : RigTuningResult
        The trials on the rig (their runs are kept).
    design : LQRDesign
        The chosen weights (the rig's).
    """

    simulation_design: LQRDesign
    simulation_tuning: RigTuningResult
    simulation_on_rig: TrackingStage
    rig_tuning: RigTuningResult
    design: LQRDesign

    @property
    def rule(self) -> str:
        """How the design's weights were chosen."""
        return "q3 tuned on the rig: " + self.rig_tuning.rule

    def runs(self) -> dict[str, Run]:
        """The rig experiments: the simulation's design and each tuning trial."""
        out = {"full_state_simulation_design": self.simulation_on_rig.run}
        for i, run in enumerate(self.rig_tuning.runs, start=1):
            out[f"rig_tuning_trial_{i}"] = run
        return out

    def simulation_part(self) -> dict[str, Any]:
        """``results.json['simulation_design']``: the model's design and how it did on the
        rig (workbook 000's Table 2 lists the simulation's and the rig's designs)."""
        return {**self.simulation_design.to_dict(), "rule": "q3 tuned in simulation: "
                + self.simulation_tuning.rule, "tuning": self.simulation_tuning.to_dict(),
                "on_the_rig": self.simulation_on_rig.to_dict()}


def _tune_q3(model: LinearModel, setup: TrackingSetup, make_controller,
             track: Callable[[str, Any], TrackingStage], name: str, base_q,
             bounds) -> RigTuningResult:
    limits = {s.metric: s.limit for s in setup.specs}
    count = [0]

    def trial(q):
        count[0] += 1
        gain = lqr(model, Q=np.diag(q), R=rd.LINK_R).gain
        stage = track(f"{name}_{count[0]}", make_controller(gain))
        return setup.spec_values(stage.metrics), stage.run

    return tune_weight_on_rig(
        trial, base_q=base_q, weight_index=rd.LINK_TUNED_WEIGHT, bounds=bounds,
        max_trials=rd.LINK_TUNING_TRIALS,
        target_overshoot_percent=rd.LINK_TUNING_TARGET_OVERSHOOT_PERCENT, limits=limits)


def tune_in_simulation(model: LinearModel, setup: TrackingSetup, *,
                       make_controller: Callable[[np.ndarray], Any],
                       simulation_rig: Callable[[], Rig]) -> tuple[LQRDesign, RigTuningResult]:
    """``q3`` of :data:`~flexlab.labs.rotary_designs.LINK_SIM_Q` bisected on the model's
    overshoot: the simulation's design and its trials (see
    :func:`tune_in_simulation_then_on_rig`)."""
    def simulate(name: str, ctrl) -> TrackingStage:
        return run_tracking(name, simulation_rig(), ctrl, setup)

    tuning = _tune_q3(model, setup, make_controller, simulate, "simulation_tuning_trial",
                      rd.LINK_SIM_Q, rd.LINK_SIM_Q3_BOUNDS)
    return lqr(model, Q=np.diag(tuning.chosen.q), R=rd.LINK_R), tuning


def tune_in_simulation_then_on_rig(
        model: LinearModel, setup: TrackingSetup, *,
        make_controller: Callable[[np.ndarray], Any], simulation_rig: Callable[[], Rig],
        on_rig: Callable[[str, Any, str], TrackingStage],
        say: Callable[[str], None] = lambda msg: None) -> RigTunedDesign:
    """Tune ``q3`` in simulation, run that design on the rig, tune ``q3`` on the rig.

    Parameters
    ----------
    model : LinearModel
        The identified design model.
    setup : TrackingSetup
        The lab's tracking experiment (setpoint, band, specs, limits).
    make_controller : callable
        ``make_controller(gain)``: the lab's full-state controller for ``gain``.
    simulation_rig : callable
        A fresh rig of the model for each simulated trial.
    on_rig : callable
        ``on_rig(stage_name, controller, what) -> TrackingStage``: one tracking stage on
        the rig (the twin or a real one; the lab asks the person first and keeps the run).
    say : callable
        Progress messages.

    Returns
    -------
    RigTunedDesign
    """
    say("tuning q3 in simulation (bisection on the overshoot)")
    sim_design, sim_tuning = tune_in_simulation(model, setup, make_controller=make_controller,
                                                simulation_rig=simulation_rig)
    sim_on_rig = on_rig("full_state_simulation_design", make_controller(sim_design.gain),
                        "the simulation's design")
    say("tuning q3 on the rig (bisection on the measured overshoot)")
    trials = rd.LINK_TUNING_TRIALS

    def rig_trial(name: str, ctrl) -> TrackingStage:
        return on_rig(name, ctrl, f"tuning trial {name.rsplit('_', 1)[1]} of {trials}")

    rig_tuning = _tune_q3(model, setup, make_controller, rig_trial, "rig_tuning_trial",
                          rd.LINK_RIG_Q, rd.LINK_RIG_Q3_BOUNDS)
    design = lqr(model, Q=np.diag(rig_tuning.chosen.q), R=rd.LINK_R)
    return RigTunedDesign(sim_design, sim_tuning, sim_on_rig, rig_tuning, design)
