"""Tuning one LQR weight on the rig by bisection on the measured overshoot.

Workbook 000 sec. 3.4.2 (steps 9-11) has the student tune ``Q`` on the hardware when the
design from simulation misses a specification there.  This module does that tuning in a
bounded, recorded way: one weight (by default ``q3``, the servo-rate weight, which
damps the servo's approach) is bisected in log space on the overshoot measured on the
rig, aiming at a target overshoot:

* too much overshoot -> raise the weight (more damping);
* too little -> lower it (a faster approach).

Why the overshoot: with the rotary link's settling band of 2 % of the 30 deg level
(+-0.6 deg, 1 % of the 60 deg step), the servo settles fastest when it overshoots into
the band without leaving it; a little more overshoot and it leaves the band and must
come back (settling jumps by about 0.15 s), a little less and the last part of the
approach, slowed by the load gear's Coulomb friction, takes as long.  The overshoot is
measured on the rig, is monotonic in the damping weight and needs no model of the
friction.

Every trial is a full tracking experiment (its run is kept).  Of the trials that met every
specification, the one whose overshoot is nearest the target is chosen -- not the fastest:
the fastest settles with its overshoot at the band's edge, where the next run's noise tips
it out; when no trial passes, the one with the largest margin.  The chosen weights are then
run once more by the caller: that confirmation run, not a trial, is what the
specifications are judged on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from flexlab.errors import DesignError


@dataclass(frozen=True)
class RigTrial:
    """One tuning experiment: the weights tried and what the rig measured."""

    q: tuple[float, ...]
    metrics: dict[str, float]
    worst_ratio: float
    passed: bool

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        return {"q": list(self.q), "metrics": dict(self.metrics),
                "worst_ratio_to_limit": self.worst_ratio, "passed": self.passed}


@dataclass(frozen=True)
class RigTuningResult:
    """The trials, in order, and the chosen weights."""

    trials: tuple[RigTrial, ...]
    chosen: RigTrial
    weight_index: int
    target_overshoot_percent: float
    rule: str
    runs: tuple[Any, ...] = field(default=(), repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        return {"rule": self.rule, "weight": f"q{self.weight_index + 1}",
                "target_overshoot_percent": self.target_overshoot_percent,
                "trials": [t.to_dict() for t in self.trials], "chosen": self.chosen.to_dict()}


def _worst_ratio(metrics: dict[str, float], limits: dict[str, float]) -> float:
    ratios = []
    for key, limit in limits.items():
        v = float(metrics[key])
        ratios.append(v / limit if math.isfinite(v) else math.inf)
    return max(ratios)


def tune_weight_on_rig(run_trial: Callable[[tuple[float, ...]], tuple[dict[str, float], Any]],
                       *, base_q: Sequence[float], weight_index: int = 2,
                       bounds: tuple[float, float] = (2.0, 30.0),
                       target_overshoot_percent: float, limits: dict[str, float],
                       overshoot_key: str = "overshoot_percent",
                       max_trials: int = 8, start: float | None = None) -> RigTuningResult:
    """Bisect one weight on the rig toward a target overshoot.

    Parameters
    ----------
    run_trial : callable
        ``run_trial(q) -> (metrics, run)``: designs the gain for weights ``q``, runs the
        tracking experiment on the rig and returns its metrics (by name) and its run.
    base_q : sequence of float
        The weights; the tuned one starts at ``start`` or at the geometric middle of
        ``bounds``.
    weight_index : int
        Which weight to tune (0-based; 2 is ``q3``).
    bounds : (float, float)
        Range of the tuned weight (positive, low < high).
    target_overshoot_percent : float
        The overshoot to aim at (positive).
    limits : mapping
        ``{metric name: upper limit}``: the specifications a trial is scored on.
    overshoot_key : str
        Name of the overshoot metric in ``metrics``.
    max_trials : int
        Number of rig experiments (at least 1).
    start : float, optional
        The first value tried (e.g. the weight tuned in simulation, so that the first
        experiment is the simulation's design, as in workbook 000 sec. 3.4.2); it must
        lie inside ``bounds``.  The bisection then continues on the side it points to.

    Returns
    -------
    RigTuningResult

    Examples
    --------
    >>> def trial(q):  # a plant whose overshoot falls as q3 rises: PO = 40 / q3
    ...     return {"overshoot_percent": 40.0 / q[2], "settling_time_s": 0.4}, None
    >>> r = tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=5.0,
    ...                        limits={"settling_time_s": 0.5}, bounds=(1.0, 100.0),
    ...                        max_trials=12)
    >>> round(r.chosen.q[2], 2)  # PO 5 % at q3 = 8
    8.0
    """
    lo, hi = (float(b) for b in bounds)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise DesignError(f"the tuned weight's bounds must satisfy 0 < low < high; got {bounds}")
    if not (isinstance(max_trials, int) and max_trials >= 1):
        raise DesignError(f"max_trials must be a positive integer; got {max_trials!r}")
    if not (math.isfinite(target_overshoot_percent) and target_overshoot_percent > 0):
        raise DesignError(f"the target overshoot must be positive (%); got "
                          f"{target_overshoot_percent!r}")
    base = [float(v) for v in base_q]
    if not 0 <= weight_index < len(base):
        raise DesignError(f"weight_index {weight_index} is outside q1..q{len(base)}")
    if not limits:
        raise DesignError("give the specification limits the trials are scored on")
    if start is not None and not (math.isfinite(start) and lo <= start <= hi):
        raise DesignError(f"the start {start!r} lies outside the bounds [{lo:g}, {hi:g}]")
    a, b = math.log(lo), math.log(hi)
    trials: list[RigTrial] = []
    runs: list[Any] = []
    for i in range(max_trials):
        mid = math.log(start) if (i == 0 and start is not None) else 0.5 * (a + b)
        q = list(base)
        q[weight_index] = math.exp(mid)
        metrics, run = run_trial(tuple(q))
        ratio = _worst_ratio(metrics, limits)
        trials.append(RigTrial(tuple(q), {k: float(v) for k, v in metrics.items()}, ratio,
                               ratio <= 1.0))
        runs.append(run)
        po = float(metrics[overshoot_key])
        if not math.isfinite(po) or po > target_overshoot_percent:
            a = mid  # too much overshoot (or a stopped run): more damping
        else:
            b = mid
    def distance(t: RigTrial) -> float:
        po = t.metrics[overshoot_key]
        return abs(po - target_overshoot_percent) if math.isfinite(po) else math.inf

    passing = [t for t in trials if t.passed]
    chosen = (min(passing, key=lambda t: (distance(t), t.worst_ratio)) if passing else
              min(trials, key=lambda t: (t.worst_ratio, distance(t))))
    rule = (f"bisection of q{weight_index + 1} in log space over [{lo:g}, {hi:g}]"
            + (f" from {start:.4g}" if start is not None else "") + " on the "
            f"overshoot measured on the rig, aiming at {target_overshoot_percent:g} %, "
            f"{max_trials} experiments; chosen: of the trials that met every specification, "
            "the one whose overshoot is nearest the target (the middle of the window, away "
            "from both edges), else the one with the largest margin (workbook 000 sec. 3.4.2 "
            "steps 9-11: tune Q on the hardware)")
    return RigTuningResult(tuple(trials), chosen, weight_index, float(target_overshoot_percent),
                           rule, tuple(runs))
