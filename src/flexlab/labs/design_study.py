"""The design work as the workbooks teach it, simulated on the identified model.

A student does not receive a gain: workbook 000 (sec. 3.4.1) starts the LQR at
``Q = I, R = 1``, reads the gain and the response, varies each ``q_i`` by the same
order of magnitude to see what it does, then finds weights that meet the
specifications; lab 003 (Part B) starts from Bryson's rule; lab 004 (sec. 7.3) starts
from ``Q = diag(0, 1, 0, 0), R = 0.5`` and fills a table of tuning trends; workbook 001
places poles from ``zeta``, ``omega_n`` and two extra poles.  :func:`design_study`
does this work for a lab, on the model the run identified, with the lab's own
controller and tracking experiment (:func:`flexlab.simulation.simulate`, exact and
fast), and returns a :class:`DesignStudy`:

* ``start`` -- the workbook's starting design, its gain, poles and simulated response;
* ``variations`` -- each knob up and down (a weight by a decade; a pole or a damping
  ratio as the lab says) from a base design, one at a time;
* ``bryson`` -- Bryson's rule from the lab's largest excursions, when it has them;
* ``tuning`` -- one knob at a time from a starting design until every specification is
  met in simulation with a margin (:func:`one_at_a_time`): the workbook's procedure,
  written down step by step;
* ``implemented`` -- the design the lab runs on the rig (flexlab's automatic tuner,
  the workbook's poles or the user's weights, labelled as such).

Every case is simulated the same way, with the controller of the lab's design space (the
workbook's velocity estimate), so that the designs compare like with like; the lab's own
stages may use another estimate (its ``estimator`` setting).

:func:`retune_on_rig` is workbook 000 sec. 3.4.2 steps 9-12: when the rig misses a
specification the simulation met, the weights are tuned again against limits
tightened by what the rig lost, and the new gain runs on the rig.

Nothing here runs an experiment except :func:`retune_on_rig`'s one run; the report
draws the cases' runs, and :func:`rehydrate_study` simulates them again from the
values results.json keeps.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.jsonio import to_plain
from flexlab.linear import poles_to_pairs
from flexlab.tracking import TrackingSetup, TrackingStage

__all__ = ["DesignCase", "DesignStudy", "RigRetune", "TuningLog", "TuningStep", "Variation",
           "design_study", "one_at_a_time", "rehydrate_study", "retune_on_rig",
           "simulate_case", "vary_each", "worst_margin"]

#: Margin inside every limit the one-at-a-time tuning stops at (5 %: a student stops when
#: the specifications are met with a little to spare; flexlab's own tuner keeps 10 %).
TUNING_MARGIN = 0.05
#: Factors the one-at-a-time tuning tries, coarse first: a weight (a log knob)...
WEIGHT_FACTORS = (10.0, 3.0, 1.5, 1.2)
#: ... and any other knob (a pole, a damping ratio, a frequency).
LINEAR_FACTORS = (1.5, 1.2, 1.1, 1.05)
#: Steps the one-at-a-time tuning takes at most.
MAX_TUNING_STEPS = 40
#: Smallest gain in the worst margin a step must bring to be kept (0.1 % of a limit).
MIN_GAIN = 1e-3
#: A weight raised from zero becomes this (the workbook's unit weight), then grows by decades.
FROM_ZERO = 1.0


@dataclass(frozen=True, eq=False)
class DesignCase:
    """One design and its simulated response.

    Attributes
    ----------
    label : str
        What it is (``"workbook start: Q = I, R = 1"``).
    author : str
        Who chose it (the workbook, Bryson's rule, the one-at-a-time procedure,
        flexlab's automatic tuner, the user).
    values : mapping
        The knob values of the lab's design space (and its choices).
    design : LabDesign
        The design (gain, poles, weights) on the identified model.
    stage : TrackingStage
        The tracking experiment simulated with the lab's controller.
    from_gain : bool
        The design is a given gain (the values do not make it).
    """

    label: str
    author: str
    values: Mapping[str, Any]
    design: Any
    stage: TrackingStage
    from_gain: bool = False

    @property
    def gain(self) -> np.ndarray:
        """The state-feedback gain."""
        return self.design.gain

    def __repr__(self) -> str:
        return short_repr(self, label=self.label, K=self.gain, passed=self.stage.passed)

    def to_dict(self) -> dict[str, Any]:
        """Knob values, weights (an LQR's), gain, poles, the response's metrics and checks."""
        made = self.design.design
        out: dict[str, Any] = {"label": self.label, "author": self.author,
                               "values": dict(self.values), "K": self.gain.tolist()}
        if self.from_gain:
            out["from_gain"] = True
        if hasattr(made, "Q") and hasattr(made, "R"):
            out["Q_diagonal"] = np.diag(np.asarray(made.Q, dtype=float)).tolist()
            out["R"] = float(np.asarray(made.R, dtype=float).ravel()[0])
        if getattr(made, "Ki", 0.0):
            out["Ki"] = float(made.Ki)
        out["closed_loop_poles"] = poles_to_pairs(made.closed_loop_poles)
        stage = self.stage.to_dict()
        keys = ("settling_time_s", "overshoot_percent", self.stage.setup.deflection_key,
                "max_abs_voltage_V", self.stage.setup.error_key, "all_specs_pass",
                "stop_reason", "specs")
        out.update({k: stage[k] for k in keys})
        out["worst_margin"] = worst_margin(self.stage)
        return out


@dataclass(frozen=True, eq=False)
class Variation:
    """One knob moved from the base design, the others kept."""

    knob: str
    change: str
    direction: str
    case: DesignCase

    def to_dict(self) -> dict[str, Any]:
        """The knob, the change, and the case."""
        return {"knob": self.knob, "change": self.change, "direction": self.direction,
                **self.case.to_dict()}


@dataclass(frozen=True, eq=False)
class TuningStep:
    """One accepted change of the one-at-a-time tuning."""

    step: int
    change: str
    case: DesignCase

    def to_dict(self) -> dict[str, Any]:
        """Step number, change and the case it gave."""
        return {"step": self.step, "change": self.change, **self.case.to_dict()}


@dataclass(frozen=True, eq=False)
class TuningLog:
    """The one-at-a-time tuning: where it started, each accepted step, where it ended."""

    start: DesignCase
    steps: tuple[TuningStep, ...]
    result: DesignCase
    margin: float
    stop_reason: str
    limits: Mapping[str, float] = field(default_factory=dict)
    evaluated: int = 0

    @property
    def met(self) -> bool:
        """Whether the result meets every limit with the margin."""
        return worst_margin(self.result.stage, self.limits) >= self.margin

    def to_dict(self) -> dict[str, Any]:
        """The procedure, the steps and the result."""
        return {"rule": "from the start, each knob in turn up and down by a factor (a "
                        "weight by 10, then 3, 1.5, 1.2; another knob by 1.5, 1.2, 1.1, 1.05); the "
                        "change that most improves the worst specification is kept; stop "
                        f"when every specification holds with {100 * self.margin:g} % to spare",
                "start": self.start.label, "margin": self.margin, "met": self.met,
                "stop_reason": self.stop_reason, "designs_simulated": self.evaluated,
                "limits": dict(self.limits), "steps": [s.to_dict() for s in self.steps],
                "result": self.result.to_dict()}


@dataclass(frozen=True, eq=False)
class RigRetune:
    """Workbook 000 sec. 3.4.2 steps 9-12: the rig run, and the re-tuned run if needed."""

    needed: bool
    reason: str
    tightened_limits: Mapping[str, float] = field(default_factory=dict)
    tuning: TuningLog | None = None
    stage: TrackingStage | None = None

    def to_dict(self) -> dict[str, Any]:
        """Whether a re-tune was needed, the limits it aimed at, its design and rig run."""
        out: dict[str, Any] = {"needed": self.needed, "reason": self.reason,
                               "tightened_limits": dict(self.tightened_limits)}
        if self.tuning is not None:
            out["tuning"] = self.tuning.to_dict()
        if self.stage is not None:
            out["rig_stage"] = self.stage.name
        return out


@dataclass(frozen=True, eq=False)
class DesignStudy:
    """The lab's design work (see the module doc), typed until it is written."""

    method: str
    start: DesignCase
    variation_base: str
    variations: tuple[Variation, ...]
    implemented: DesignCase
    bryson: DesignCase | None = None
    bryson_maxima: Mapping[str, float] = field(default_factory=dict)
    bryson_ranges: Mapping[str, Sequence[float]] = field(default_factory=dict)
    tuning: TuningLog | None = None
    retune: RigRetune | None = None
    notes: tuple[str, ...] = ()

    def __repr__(self) -> str:
        return short_repr(self, method=self.method, start=self.start.label,
                          variations=len(self.variations), implemented=self.implemented.label)

    def cases(self) -> dict[str, DesignCase]:
        """The designs of the study by role (the rows of the report's designs table)."""
        out = {"start": self.start}
        if self.bryson is not None:
            out["bryson"] = self.bryson
        if self.tuning is not None:
            out["tuned"] = self.tuning.result
        out["implemented"] = self.implemented
        return out

    def with_retune(self, retune: RigRetune) -> DesignStudy:
        """The study with the rig's re-tuning recorded."""
        from dataclasses import replace

        return replace(self, retune=retune)

    def to_dict(self) -> dict[str, Any]:
        """Plain description (results.json's ``design_study``)."""
        out: dict[str, Any] = {
            "method": self.method, "model": "the identified model of this run",
            "start": self.start.to_dict(), "variation_base": self.variation_base,
            "variations": [v.to_dict() for v in self.variations],
            "implemented": self.implemented.to_dict(), "notes": list(self.notes)}
        if self.bryson is not None:
            out["bryson"] = {**self.bryson.to_dict(), "maxima": dict(self.bryson_maxima),
                             "ranges": {k: list(v) for k, v in self.bryson_ranges.items()}}
        if self.tuning is not None:
            out["tuning"] = self.tuning.to_dict()
        if self.retune is not None:
            out["retune"] = self.retune.to_dict()
        return to_plain(out)


# --- simulating a case ------------------------------------------------------------------------
def simulate_case(lab, params, values: Mapping[str, Any], *, label: str, author: str,
                  setup: TrackingSetup, gain=None) -> DesignCase:
    """The lab's design from knob ``values`` (or ``gain``, applied by the controller the
    values choose) on ``params``, simulated on ``setup`` with the design space's controller."""
    from flexlab.simulation import simulate

    space = lab.design_space()
    checked = space.check(dict(values))
    made = space.make(params, checked, gain=None if gain is None else np.asarray(gain, float))
    stage = simulate(lab, made, setup=setup, name="design study")
    return DesignCase(label, author, checked if gain is not None else dict(values), made,
                      stage, from_gain=gain is not None)


def _amplitude(stage: TrackingStage) -> float:
    amplitude = abs(float(getattr(stage.setup.setpoint, "amplitude", 1.0)))
    return amplitude if amplitude > 0 else 1.0


def worst_margin(stage: TrackingStage, limits: Mapping[str, float] | None = None) -> float:
    """The smallest ``(limit - value) / limit`` over the stage's specifications.

    ``limits`` replace some specifications' limits (by key).  A value that could not be
    measured (a step that never settles) counts as ``-1 - |e_ss| / amplitude``, so that
    a slow design that gets closer still counts as better.

    Examples
    --------
    >>> from flexlab.simulation import simulate
    >>> slow = simulate("rotary-flexible-link", {"q1": 1, "q2": 1, "q3": 1, "q4": 1, "r": 1})
    >>> worst_margin(slow) < -1  # Q = I, R = 1 never settles: ranked by its remaining error
    True
    """
    limits = limits or {}
    worst = math.inf
    for key, result in stage.specs.items():
        limit = float(limits.get(key, result.spec.limit))
        value = float(result.value)
        if not math.isfinite(value):
            err = abs(float(stage.metrics.steady_state_error))
            m = -1.0 - (err / _amplitude(stage) if math.isfinite(err) else 1.0)
        elif limit > 0:
            m = (limit - abs(value)) / limit
        else:
            m = -abs(value)
        worst = min(worst, m)
    return worst


# --- one knob at a time -----------------------------------------------------------------------
def _moves(knob, value: float, factor: float) -> list[tuple[str, float]]:
    """``(change text, new value)`` up and down by ``factor`` within the knob's range."""
    out = []
    if value == 0.0:
        if knob.group in ("Q", "R"):
            out.append((f"{knob.name}: 0 → {FROM_ZERO:g}", FROM_ZERO))
        return out
    for new in (value * factor, value / factor):
        if knob.group not in ("Q", "R"):  # a pole or a ratio stays inside its slider
            new = float(np.clip(new, min(knob.low, knob.high), max(knob.low, knob.high)))
        if new != value:
            out.append((f"{knob.name}: {value:.4g} → {new:.4g}", new))
    return out


def one_at_a_time(lab, params, start: DesignCase, *, setup: TrackingSetup,
                  knobs: Sequence[str], margin: float = TUNING_MARGIN,
                  limits: Mapping[str, float] | None = None,
                  max_steps: int = MAX_TUNING_STEPS, author: str = "one knob at a time",
                  label: str = "tuned one knob at a time") -> TuningLog:
    """Tune ``knobs`` one at a time from ``start`` until every limit holds with ``margin``.

    Each step tries every knob up and down by the coarsest factor first (a weight by
    10, 3, 1.5, 1.2; another knob by 1.5, 1.2, 1.1, 1.05) and keeps the change that most improves
    :func:`worst_margin`; when no change of a factor improves it, the next finer
    factor is tried; when none does, the tuning stops where it is.

    Returns
    -------
    TuningLog
        ``met`` says whether the result holds every limit with the margin.
    """
    space = lab.design_space()
    knob_of = {k.name: k for k in space.knobs}
    limits = dict(limits or {})
    current, steps, evaluated = start, [], 0
    score = worst_margin(current.stage, limits)
    reason = "the start already meets every specification with the margin"
    while score < margin:
        if len(steps) >= max_steps:
            reason = f"stopped after {max_steps} steps"
            break
        best, tried_any = None, False
        for level in range(len(WEIGHT_FACTORS)):
            candidates = []
            for name in knobs:
                knob = knob_of[name]
                factors = WEIGHT_FACTORS if knob.group in ("Q", "R") else LINEAR_FACTORS
                for change, value in _moves(knob, float(current.values[name]),
                                            factors[level]):
                    candidates.append((change, {**current.values, name: value}))
            for change, values in candidates:
                try:
                    case = simulate_case(lab, params, values, label=label, author=author,
                                         setup=setup)
                except DesignError:
                    continue
                evaluated += 1
                tried_any = True
                s = worst_margin(case.stage, limits)
                if s > score + MIN_GAIN and (best is None or s > best[0]):
                    best = (s, change, case)
            if best is not None:
                break
        if best is None:
            reason = ("no single change improves the worst specification any more"
                      if tried_any else "no design could be made from the start")
            break
        score, change, current = best
        steps.append(TuningStep(len(steps) + 1, change, current))
        reason = "every specification holds with the margin"
    result = DesignCase(label, author, current.values, current.design, current.stage) \
        if steps else start
    return TuningLog(start, tuple(steps), result, margin, reason, limits, evaluated)


# --- the study --------------------------------------------------------------------------------
def vary_each(lab, params, base: DesignCase, *, setup: TrackingSetup, knobs: Sequence[str],
              values_of: Mapping[str, Sequence[float]]) -> tuple[Variation, ...]:
    """Each knob of ``knobs`` moved alone from ``base``: a weight up and down by a decade
    (raised to 1 from 0), another knob doubled and halved, or ``values_of[knob]``."""
    space = lab.design_space()
    out = []
    for name in knobs:
        knob = space.knob(name)
        v0 = float(base.values[name])
        if name in values_of:
            targets = [(("up" if new > v0 else "down"), new) for new in values_of[name]]
        elif knob.group in ("Q", "R"):
            targets = [("up", v0 * 10.0), ("down", v0 / 10.0)] if v0 else [("up", FROM_ZERO)]
        else:
            targets = [("up", v0 * 2.0), ("down", v0 / 2.0)]
        for direction, new in targets:
            if knob.group in ("Q", "R") and v0:
                change = f"{name} × 10" if direction == "up" else f"{name} ÷ 10"
            else:
                change = f"{name}: {v0:g} → {new:g}"
            try:
                case = simulate_case(lab, params, {**base.values, name: new},
                                     label=f"{base.label}, {change}", author=base.author,
                                     setup=setup)
            except DesignError:
                continue
            out.append(Variation(name, change, direction, case))
    return tuple(out)


def design_study(lab, params, *, setup: TrackingSetup,
                 implemented_values: Mapping[str, Any], implemented_label: str,
                 implemented_author: str, implemented_gain=None,
                 start_values: Mapping[str, Any], start_label: str,
                 fixed: Mapping[str, Any] | None = None, knobs: Sequence[str] | None = None,
                 variations_around: str = "start",
                 variation_values: Mapping[str, Sequence[float]] | None = None,
                 bryson_ranges: Mapping[str, Sequence[float]] | None = None,
                 tune_from: str = "start", notes: Sequence[str] = ()) -> DesignStudy:
    """The lab's design work on the identified model ``params`` (see the module doc).

    Parameters
    ----------
    lab : Lab
        The lab (its design space designs every case; its controller runs them).
    params : ParameterSet
        The identified parameters.
    setup : TrackingSetup
        The tracking experiment of the run.
    implemented_values, implemented_label, implemented_author
        That design's knob values, what it is, and who chose it.
    implemented_gain : array_like, optional
        Its gain, when the knobs cannot express it (poles given one by one).
    start_values, start_label
        The workbook's starting design.
    fixed : mapping, optional
        Choices every case keeps (e.g. the cart's ``integral = "none (LQR)"``).
    knobs : sequence of str, optional
        The knobs varied and tuned (default: the design space's active knobs).
    variations_around : {"start", "implemented"}
        The base of the one-at-a-time variations.
    variation_values : mapping, optional
        ``{knob: (value, ...)}`` to use instead of the default moves (a weight up and
        down by a decade, another knob doubled and halved).
    bryson_ranges : mapping, optional
        The ranges a workbook gives for Bryson's maxima (shown with the maxima used).
    tune_from : {"start", "bryson"}
        Where the one-at-a-time tuning starts.
    notes : sequence of str
        What the report should say about the study's choices.
    """
    from flexlab.design.bryson import bryson_weights

    space = lab.design_space()
    fixed = dict(fixed or {})
    start = simulate_case(lab, params, {**start_values, **fixed}, label=start_label,
                          author="workbook", setup=setup)
    knobs = tuple(knobs or [k.name for k in space.knobs
                            if k.name in space.active_knobs(start.values)])
    gain = None if implemented_gain is None else np.asarray(implemented_gain, dtype=float)
    impl = simulate_case(lab, params, {**implemented_values, **fixed}, label=implemented_label,
                         author=implemented_author, setup=setup, gain=gain)
    base = impl if variations_around == "implemented" else start
    variations = vary_each(lab, params, base, setup=setup, knobs=knobs,
                             values_of=variation_values or {})
    bryson, maxima = None, dict(space.bryson_maxima or {})
    if maxima:
        model = lab.linear_model(params)
        b = bryson_weights(maxima, states=model.states, inputs=model.inputs)
        q_knobs = [k.name for k in space.knobs if k.group == "Q"][:len(b.q)]
        r_knob = next(k.name for k in space.knobs if k.group == "R")
        values = {**start.values, **dict(zip(q_knobs, b.q, strict=True)), r_knob: b.r}
        bryson = simulate_case(lab, params, values, label="Bryson's rule",
                               author="Bryson's rule", setup=setup)
    first = bryson if (tune_from == "bryson" and bryson is not None) else start
    tuning = one_at_a_time(lab, params, first, setup=setup, knobs=knobs,
                           author="one knob at a time (the workbook's procedure)",
                           label=f"tuned one knob at a time from {first.label}")
    return DesignStudy(space.method, start, base.label, variations, impl, bryson, maxima,
                       dict(bryson_ranges or {}), tuning, None, tuple(notes))


# --- the rig: workbook 000 sec. 3.4.2 steps 9-12 -----------------------------------------------
def retune_on_rig(lab, params, study: DesignStudy, *, simulated: TrackingStage,
                  measured: TrackingStage, run_on_rig: Callable[[Any], TrackingStage],
                  knobs: Sequence[str] | None = None) -> RigRetune:
    """Tune again when the rig misses a specification, and run the new gain on the rig.

    Each limit is tightened by what the rig lost against the simulation of the same
    gain (``limit - max(0, measured - simulated)``); the implemented design is tuned one
    knob at a time against the tightened limits; ``run_on_rig(gain)`` runs the result.
    """
    failed = [v.spec.label.lower() for v in measured.specs.values() if not v.passed]
    if not failed:
        return RigRetune(False, "every specification was met on the rig with the first "
                                "design, so no re-tuning was needed (workbook 000 sec. "
                                "3.4.2 step 9)")
    tightened = {}
    for key, result in measured.specs.items():
        lost = float(result.value) - float(simulated.specs[key].value)
        if math.isfinite(lost) and lost > 0:
            tightened[key] = result.spec.limit - lost
    if any(v <= 0 for v in tightened.values()):
        return RigRetune(True, f"the rig missed {', '.join(failed)} by more than the "
                               "limit itself against the simulation; the model cannot be "
                               "tuned to make up for it", tightened)
    space = lab.design_space()
    start = study.implemented
    knobs = tuple(knobs or [k.name for k in space.knobs
                            if k.name in space.active_knobs(start.values)])
    tuning = one_at_a_time(lab, params, start, setup=simulated.setup, knobs=knobs,
                           limits=tightened, author="re-tuned for the rig",
                           label="re-tuned for the rig")
    stage = run_on_rig(tuning.result.gain) if tuning.steps else None
    reason = (f"the rig missed {', '.join(failed)}; the weights were tuned again against "
              "limits tightened by what the rig lost, and run on the rig"
              if stage is not None else
              f"the rig missed {', '.join(failed)}, but no change of the weights improved "
              "the design against the tightened limits")
    return RigRetune(True, reason, tightened, tuning, stage)


# --- from results.json again ------------------------------------------------------------------
def _case_again(lab, params, d: Mapping[str, Any], setup: TrackingSetup) -> DesignCase:
    return simulate_case(lab, params, d["values"], label=d["label"], author=d["author"],
                         setup=setup)


def rehydrate_study(lab, params, recorded: Mapping[str, Any], *, setup: TrackingSetup
                    ) -> DesignStudy:
    """The study of results.json's ``design_study`` again, its cases simulated anew.

    Simulation is deterministic, so the runs the report draws are those of the run; the
    numbers the report prints come from results.json itself.
    """
    start = _case_again(lab, params, recorded["start"], setup)
    impl_d = recorded["implemented"]
    impl = simulate_case(lab, params, impl_d["values"], label=impl_d["label"],
                         author=impl_d["author"], setup=setup,
                         gain=impl_d["K"] if impl_d.get("from_gain") else None)
    base = impl if recorded["variation_base"] == impl.label else start
    variations = tuple(Variation(v["knob"], v["change"], v["direction"],
                                 _case_again(lab, params, v, setup))
                       for v in recorded["variations"])
    bryson = None
    if "bryson" in recorded:
        bryson = _case_again(lab, params, recorded["bryson"], setup)
    tuning = None
    if "tuning" in recorded:
        t = recorded["tuning"]
        first = bryson if (bryson is not None and t["start"] == bryson.label) else start
        result = _case_again(lab, params, t["result"], setup)
        tuning = TuningLog(first, (), result, t["margin"], t["stop_reason"], t["limits"],
                           t["designs_simulated"])
    return DesignStudy(recorded["method"], start, base.label, variations, impl, bryson,
                       recorded.get("bryson", {}).get("maxima", {}),
                       recorded.get("bryson", {}).get("ranges", {}), tuning, None,
                       tuple(recorded.get("notes", ())))
