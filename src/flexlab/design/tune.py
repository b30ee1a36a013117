"""Automatic tuning to a lab's specifications, and the "vary each parameter" study.

The tuner searches a family of designs -- by default diagonal LQR weights ``Q = diag(q)``
(``R`` fixed: scaling ``Q`` and ``R`` together leaves ``K`` unchanged, so only ``Q/R``
matters); a problem can bring its own family (:mod:`flexlab.design.tuning_family`: LQI
weights on the model augmented with an integrator, the dominant pair of a pole
placement) -- so that every specification of the lab passes **with a margin** in
simulation of the lab's own tracking experiment (setpoint, settling band, velocity
filters or observers, zeroing, integral action, saturation), then chooses among the
passing designs by a stated criterion:

* ``least-voltage``: the smallest peak voltage demand on the design model;
* ``robust``: the largest worst-case margin to the limits over a family of plants
  (e.g. ``Ks`` -20 %, nominal, +20 %), the nominal one passing with the margin.

The search is two rounds of quasi-random (shifted R_d sequence) candidates in the
family's search space (log-weight space for weights): a global round over the lab's
bounds, then a round in a box around the best candidate.  Gains come from the family in
batches (:func:`~flexlab.design.batch_lqr.batch_lqr`,
:func:`~flexlab.design.batch_place.batch_place`) and the runs from
:class:`~flexlab.sim.engine.ClosedLoopEngine` (filtered-derivative state feedback) or,
for a problem that gives its runtime controller, from its linear forms on
:class:`~flexlab.sim.form_engine.FormEngine` (:mod:`flexlab.design.tuning_forms`),
thousands per second.  A lab takes part by providing ``tuning_problem(params) ->
TuningProblem``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.design.tuning_family import GainFamily, lqr_family
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.rigs.base import Rig
from flexlab.tracking import TrackingSetup

CRITERIA = ("least-voltage", "robust")
#: How the tuner picks the design closest to passing when none passes with the margin:
#: the largest worst margin over the specifications, or, first, the fewest specifications
#: failing (then the largest worst margin among those).
CLOSEST_RULES = ("worst-margin", "fewest-failing")


@dataclass(frozen=True)
class TuningProblem:
    """What a lab gives the tuner.

    Attributes
    ----------
    lab : str
        Lab id.
    params : mapping
        Design parameters (``ParameterSet`` or a name -> value mapping with ``replace``).
    model_factory : callable
        ``model_factory(params) -> LinearModel``.
    setup : TrackingSetup
        The lab's tracking experiment (:class:`flexlab.tracking.TrackingSetup`):
        setpoint, duration, band, specs, limits, which signals are measured.
    positions, zero_at_start : tuple of str
        Measured positions (state order) and those zeroed on their first reading.
    derivative_cutoff_rad_s : float or tuple
        The lab's velocity-filter bandwidths.
    sample_time_s : float
        Controller sample time.
    weight_names : tuple of str
        Names of the searched parameters: the state weights (``q1`` ... ``qn``) of a
        weights family, ``zeta``, ``wn`` of a pole placement.
    bounds : tuple of (float, float)
        Search range of each parameter (positive for the log-scale ones).
    base_q : tuple of float
        The lab's reference parameters (the tuner's first candidate; the sweep varies one
        parameter about them).
    r : float
        The input weight (unused by a family without one).
    robust_family : tuple of (str, mapping)
        ``(label, {parameter: value})`` plants of the robust criterion besides the nominal
        one, e.g. ``("Ks -20 %", {"Ks": 0.896})``.
    rig_factory : callable, optional
        ``rig_factory(seed) -> Rig`` to confirm the chosen design on.
    default_criterion : str
        Criterion used when none is asked for.
    family : GainFamily, optional
        How the parameters become gains (default: diagonal LQR weights,
        :func:`~flexlab.design.tuning_family.lqr_family`).
    controller : callable, optional
        The lab's runtime controller, ``controller(K, setpoint, *, sample_time_s,
        integral_gain=0.0, partial=False)`` with ``linear_form(n)``: the runs and the
        confirmation use it (on :class:`~flexlab.sim.form_engine.FormEngine`).  Without
        it, the controller is filtered-derivative state feedback on ``positions`` with
        ``x_d = [setpoint, 0, ...]``.
    search : (int, int), optional
        The default sizes of the global and local rounds (default 1024 and 512).
    closest : {"worst-margin", "fewest-failing"}
        How the design closest to passing is picked when none passes
        (:data:`CLOSEST_RULES`).
    notes : mapping
        ``{spec key: why}``: the lab's explanation, reported when that specification
        blocks.
    control_law : str
        The law the gain is applied with, for people.
    gain_labels : tuple of str
        Names of the gains in the sweep's figure (default: the link's four).
    """

    lab: str
    params: ParameterSet
    model_factory: Callable[[Mapping[str, float]], LinearModel]
    setup: TrackingSetup
    positions: tuple[str, ...]
    zero_at_start: tuple[str, ...]
    derivative_cutoff_rad_s: Any
    sample_time_s: float
    weight_names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    base_q: tuple[float, ...]
    r: float = 1.0
    robust_family: tuple[tuple[str, Mapping[str, float]], ...] = ()
    rig_factory: Callable[[int], Rig] | None = None
    default_criterion: str = "robust"
    family: GainFamily | None = None
    controller: Callable[..., Any] | None = None
    search: tuple[int, int] | None = None
    closest: str = "worst-margin"
    notes: Mapping[str, str] = field(default_factory=dict)
    control_law: str = "u = K (x_d - x)"
    gain_labels: tuple[str, ...] = ()

    @property
    def gain_family(self) -> GainFamily:
        """The family searched (diagonal LQR weights unless the problem brings one)."""
        return self.family if self.family is not None else lqr_family()

    def plants(self, family: bool, *, nominal: bool = True) -> tuple[list[Any], list[str]]:
        """The nominal model (first) and, with ``family``, the robust family."""
        models, labels = ([self.model_factory(self.params)], ["nominal"]) if nominal else \
            ([], [])
        if family:
            for label, values in self.robust_family:
                models.append(self.model_factory(self.params.replace(**dict(values))))
                labels.append(label)
        return models, labels


@dataclass(frozen=True, eq=False)
class TuningResult:
    """The chosen design and how it was found (see :meth:`to_dict`)."""

    passed: bool
    q: tuple[float, ...]
    r: float
    K: np.ndarray
    metrics: dict[str, float]
    specs: dict[str, dict[str, Any]]
    margin: float
    criterion: str
    rule: str
    evaluated: int
    simulated_runs: int
    elapsed_s: float
    worst_case: dict[str, Any] = field(default_factory=dict)
    blocking: dict[str, Any] | None = None
    rig: dict[str, Any] | None = None
    kernel: str = ""
    family: str = "LQR"
    parameters: dict[str, float] = field(default_factory=dict)
    integral_gain: float | None = None
    design: dict[str, Any] = field(default_factory=dict)
    closed_loop_poles: list[list[float]] = field(default_factory=list)
    control_law: str = "u = K (x_d - x)"

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description (a pole placement has no ``chosen_q``/``chosen_r``)."""
        out = {"passed": self.passed, "chosen_q": list(self.q), "chosen_r": self.r,
               "K": self.K.tolist(), "metrics": self.metrics, "specs": self.specs,
               "margin": self.margin, "criterion": self.criterion, "rule": self.rule,
               "candidates_evaluated": self.evaluated, "simulated_runs": self.simulated_runs,
               "elapsed_s": self.elapsed_s, "worst_case_over_family": self.worst_case,
               "blocking": self.blocking, "rig": self.rig, "kernel": self.kernel,
               "family": self.family, "chosen": dict(self.parameters),
               "design": self.design, "closed_loop_poles": self.closed_loop_poles,
               "control_law": self.control_law}
        if "Q_diagonal" not in self.design:  # not weights: no Q and R
            del out["chosen_q"], out["chosen_r"]
        if self.integral_gain is not None:
            out["Ki"] = self.integral_gain
        return out


def _check(margin: float, criterion: str, problem: TuningProblem | None = None) -> None:
    if not (np.isfinite(margin) and 0 <= margin < 1):
        raise DesignError(f"the margin is a fraction of each limit in [0, 1), e.g. 0.1 for "
                          f"10 %; got {margin:g}")
    if criterion not in CRITERIA:
        raise DesignError(f"unknown criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")
    if problem is not None and criterion == "robust" and not problem.robust_family:
        raise DesignError(f"{problem.lab} defines no plant family for the robust criterion; "
                          "choose --criterion least-voltage")
    if problem is not None and problem.closest not in CLOSEST_RULES:
        raise DesignError(f"unknown rule {problem.closest!r} for the design closest to "
                          f"passing; choose one of {', '.join(CLOSEST_RULES)}")


def evaluate(problem: TuningProblem, q, *, family: bool = False, nominal: bool = True,
             r: float | None = None, use_numba: bool | None = None) -> dict[str, Any]:
    """Gains and spec values of weight rows ``q`` (``(N, n)``) on the nominal plant and family.

    The gains are designed on the nominal model; ``nominal=False`` leaves its runs out.

    Returns ``{"K": (N, n), "ok": (N,), "Ki": (N,) or None, "poles": ..., "values":
    {metric: (P, N)}, "labels": [...], "kernel": str}``; a parameter row whose design
    fails has infinite values.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    models, labels = problem.plants(family, nominal=nominal)
    design = problem.gain_family.design(problem.model_factory(problem.params), q,
                                        problem.r if r is None else r)
    K = design.K
    gains = np.where(design.ok[:, None], K, 0.0)
    ki = None if design.integral is None else np.where(design.ok, design.integral, 0.0)
    if problem.controller is None:
        from flexlab.sim.engine import tracking_engine

        engine, sp, windows = tracking_engine(
            models, problem.setup, positions=problem.positions,
            sample_time_s=problem.sample_time_s,
            derivative_cutoff_rad_s=problem.derivative_cutoff_rad_s,
            zero_at_start=problem.zero_at_start)
        res = engine.run(gains, setpoint=sp, windows=windows, use_numba=use_numba,
                         **({} if ki is None else {"integral_gain": ki}))
    else:
        from flexlab.design.tuning_forms import gain_forms, run_forms

        dt = problem.sample_time_s
        forms = gain_forms(problem.controller, gains if ki is None else
                           np.column_stack([gains, ki]),
                           setpoint=problem.setup.setpoint_samples(dt), sample_time_s=dt,
                           n_samples=int(round(problem.setup.duration_s / dt)),
                           integral=ki is not None)
        res = run_forms(models, problem.setup, forms, sample_time_s=dt)
    values = {k: np.where(design.ok[None, :], v, np.inf) for k, v in
              res.spec_values(problem.setup).items()}
    return {"K": K, "ok": design.ok, "Ki": design.integral, "poles": design.poles,
            "values": values, "labels": labels, "kernel": res.kernel,
            "runs": int(np.prod(res.shape))}


def spec_margins(problem: TuningProblem, values: Mapping[str, np.ndarray]) -> np.ndarray:
    """``1 - value/limit`` per spec, stacked on the first axis (NaN counts as failing)."""
    out = []
    for s in problem.setup.specs:
        m = 1.0 - np.asarray(values[s.metric], dtype=float) / s.limit
        out.append(np.where(np.isnan(m), -np.inf, m))
    return np.array(out)


def _quasi_random(n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of a randomly shifted R_d low-discrepancy sequence in ``[0, 1)^d``.

    The additive recurrence of the generalized golden ratio (``phi_d`` the positive root of
    ``x^(d+1) = x + 1``): as evenly spread as a Sobol set for this use, and without the
    import cost of ``scipy.stats``.
    """
    phi = 2.0
    for _ in range(60):
        phi = (1.0 + phi) ** (1.0 / (d + 1))
    alpha = (1.0 / phi) ** np.arange(1, d + 1)
    shift = np.random.default_rng(seed).random(d)
    return (shift + np.outer(np.arange(1, n + 1), alpha)) % 1.0


def tune(problem: TuningProblem, *, margin: float = 0.1, criterion: str | None = None,
         n_global: int | None = None, n_local: int | None = None, seed: int = 0,
         use_numba: bool | None = None) -> TuningResult:
    """Search the problem's family so that every spec passes with ``margin``.

    Parameters
    ----------
    problem : TuningProblem
        The lab's design problem (``lab.tuning_problem(params)``).
    margin : float
        Required distance inside each limit, as a fraction: ``value <= (1 - margin) limit``.
    criterion : {"least-voltage", "robust"}, optional
        How to choose among the passing designs (default: the lab's).
    n_global, n_local : int, optional
        Candidates of the global and of the local round (default: the problem's
        ``search``, else 1024 and 512).
    seed : int
        Seed of the quasi-random candidates.

    Returns
    -------
    TuningResult
        The chosen design; when nothing passes, ``passed`` is False, the design is the
        one closest to passing (by the problem's ``closest`` rule) and ``blocking`` names
        the specification that blocks, by how much, and whether the others pass.
    """
    criterion = criterion or problem.default_criterion
    _check(margin, criterion, problem)
    default_sizes = problem.search or (1024, 512)
    n_global = default_sizes[0] if n_global is None else n_global
    n_local = default_sizes[1] if n_local is None else n_local
    gf = problem.gain_family
    start = time.perf_counter()
    lab_problem = problem
    # the margin applies to the settling band too: a design whose overshoot sits just
    # inside the band settles at a cliff edge (a little more overshoot on the rig and
    # the settling time jumps by a period of the link mode)
    problem = dataclasses.replace(problem, setup=dataclasses.replace(
        problem.setup, settling_band=(1.0 - margin) * problem.setup.settling_band))
    family = criterion == "robust"
    lo = gf.to_search([b[0] for b in problem.bounds])
    hi = gf.to_search([b[1] for b in problem.bounds])
    d = lo.size
    rounds = []
    pts = lo + _quasi_random(n_global, d, seed) * (hi - lo)
    q_all, m_all, score_all, volt_all, K_all, runs, kernel = [], [], [], [], [], 0, ""
    spec_all, ki_all = [], []
    fewest = problem.closest == "fewest-failing"
    for stage in ("global", "local"):
        q = np.vstack([np.asarray(problem.base_q, float)[None], gf.from_search(pts)]) \
            if stage == "global" else gf.from_search(pts)
        ev = evaluate(problem, q, use_numba=use_numba)
        per_spec = spec_margins(problem, ev["values"])[:, 0, :]
        nominal = per_spec.min(axis=0)
        worst = nominal.copy()
        ok = nominal >= margin
        if family and problem.robust_family and ok.any():
            # the family is simulated only for the designs that pass on the nominal plant
            fam = evaluate(problem, q[ok], family=True, nominal=False, use_numba=use_numba)
            worst[ok] = np.minimum(nominal[ok],
                                   spec_margins(problem, fam["values"]).min(axis=(0, 1)))
            runs += fam["runs"]
        volt = ev["values"]["max_abs_voltage_V"][0]
        q_all.append(q)
        m_all.append(nominal)
        score_all.append(worst)
        volt_all.append(volt)
        K_all.append(ev["K"])
        spec_all.append(per_spec)
        ki_all.append(ev["Ki"] if ev["Ki"] is not None else np.full(q.shape[0], np.nan))
        runs += ev["runs"]
        kernel = ev["kernel"]
        rounds.append(q.shape[0])
        if stage == "global":
            best = _choose(nominal, worst, volt, margin, criterion,
                           per_spec if fewest else None)
            centre = gf.to_search(q[best])
            half = 0.15 * (hi - lo)
            pts = np.clip(centre + (2 * _quasi_random(n_local, d, seed + 1) - 1) * half, lo, hi)
    q_all = np.vstack(q_all)
    nominal, worst, volt = (np.concatenate(a) for a in (m_all, score_all, volt_all))
    K_all = np.vstack(K_all)
    best = _choose(nominal, worst, volt, margin, criterion,
                   np.hstack(spec_all) if fewest else None)
    passed = bool(nominal[best] >= margin)
    problem = lab_problem  # report at the lab's own band
    ev = evaluate(problem, q_all[best:best + 1], family=True, use_numba=use_numba)
    values = {k: float(v[0, 0]) for k, v in ev["values"].items()}
    specs = {}
    for s in problem.setup.specs:
        v = values[s.metric]
        specs[s.key] = {"limit": s.limit, "target": (1 - margin) * s.limit, "value": v,
                        "unit": s.unit, "label": s.label, "margin": 1 - v / s.limit,
                        "pass_with_margin": bool(v <= (1 - margin) * s.limit)}
    fam_margins = spec_margins(problem, ev["values"])[:, :, 0]  # (specs, P)
    worst_case = {"plants": ev["labels"],
                  "worst_margin": float(fam_margins.min()),
                  "worst_plant": ev["labels"][int(np.argmin(fam_margins.min(axis=0)))],
                  "margin_per_plant": [float(v) for v in fam_margins.min(axis=0)]}
    x = q_all[best]
    blocking = None
    if not passed:
        u, tol = gf.to_search(x), 1e-9 * np.maximum(1.0, hi - lo)
        edge = [n for n, a, b, c in zip(problem.weight_names, u, lo, hi, strict=True)
                if abs(a - b) <= tol.max() or abs(a - c) <= tol.max()]
        blocking = _blocking(problem, specs, np.hstack(spec_all), margin)
        blocking["at_search_bounds"] = edge
    elapsed = time.perf_counter() - start
    rule = _rule(criterion, margin, problem, passed, int(np.sum(nominal >= margin)),
                 q_all.shape[0], rounds)
    ki = float(np.concatenate(ki_all)[best]) if gf.kind == "LQI" else None
    poles = ev["poles"][0] if ev["poles"] is not None else np.array([])
    return TuningResult(passed=passed, q=tuple(float(v) for v in x), r=problem.r,
                        K=K_all[best], metrics=values, specs=specs, margin=margin,
                        criterion=criterion, rule=rule, evaluated=int(q_all.shape[0]),
                        simulated_runs=runs + ev["runs"], elapsed_s=elapsed,
                        worst_case=worst_case, blocking=blocking, kernel=kernel,
                        family=gf.kind,
                        parameters=dict(zip(problem.weight_names, (float(v) for v in x),
                                            strict=True)),
                        integral_gain=ki, design=gf.describe(x, problem.r),
                        closed_loop_poles=[[float(p.real), float(p.imag)] for p in poles],
                        control_law=problem.control_law)


def _blocking(problem: TuningProblem, specs: Mapping[str, dict], per_spec: np.ndarray,
              margin: float) -> dict[str, Any]:
    """The specification with the least margin at the chosen design, and by how much.

    ``trade_offs`` says what meeting the blocking specification costs: for each other
    specification, the best value among the searched candidates that meet the blocking
    one with the margin and as many of the rest as any of them does (``also_failing``
    names the rest those candidates miss; settling times as measured in the search, to
    the narrowed band).  It is empty when no candidate meets the blocking specification.
    """
    key = min(specs, key=lambda k: specs[k]["margin"])
    sp = specs[key]
    keys = [s.key for s in problem.setup.specs]
    met = per_spec >= margin
    b = keys.index(key)
    trade_offs = []
    if met[b].any():
        for i, s in enumerate(problem.setup.specs):
            if i == b:
                continue
            rest = [j for j in range(len(keys)) if j not in (i, b)]
            count = np.where(met[b], met[rest].sum(axis=0), -1)
            group = count == count.max()
            j = np.nonzero(group)[0][int(np.argmax(per_spec[i, group]))]
            trade_offs.append({"spec": s.key, "label": s.label, "unit": s.unit,
                               "best_value": float(s.limit * (1.0 - per_spec[i, j])),
                               "target": (1 - margin) * s.limit,
                               "candidates": int(group.sum()),
                               "also_failing": [keys[r] for r in rest if not met[r, j]]})
    out = {"spec": key, "label": sp["label"], "value": sp["value"],
           "target": sp["target"], "limit": sp["limit"], "unit": sp["unit"],
           "excess": sp["value"] - sp["target"],
           "excess_percent_of_target": 100 * (sp["value"] / sp["target"] - 1),
           "others_met": all(v["pass_with_margin"] for k, v in specs.items() if k != key),
           "candidates_meeting_it": int(met[b].sum()), "trade_offs": trade_offs}
    if key in problem.notes:
        out["note"] = problem.notes[key]
    return out


def _choose(nominal, worst, volt, margin: float, criterion: str, per_spec=None) -> int:
    """Index of the chosen candidate (the one closest to passing when none passes).

    ``per_spec`` (specs x candidates margins) selects the "fewest-failing" rule for the
    closest candidate.
    """
    ok = nominal >= margin
    if not ok.any():
        if per_spec is None:
            return int(np.argmax(nominal))
        failing = np.sum(per_spec < margin, axis=0)
        return int(np.argmax(np.where(failing == failing.min(), nominal, -np.inf)))
    if criterion == "least-voltage":
        return int(np.argmin(np.where(ok, volt, np.inf)))
    return int(np.argmax(np.where(ok, worst, -np.inf)))


def _rule(criterion, margin, problem, passed, n_pass, n_total, rounds) -> str:
    fam = ", ".join(label for label, _ in problem.robust_family)
    how = ("the smallest peak voltage on the design model" if criterion == "least-voltage" else
           f"the largest worst-case margin over the plants nominal, {fam}")
    gf = problem.gain_family
    weight = f"R = {problem.r:g}; " if gf.input_weight else ""
    head = (f"searched {n_total} {gf.candidates} ({weight}rounds of "
            f"{' + '.join(str(r) for r in rounds)} quasi-random candidates in {gf.space}) "
            f"in simulation of the lab's tracking experiment, settling measured to a band "
            f"{100 * margin:g} % tighter than the lab's; ")
    if not passed:
        closest = (" (the fewest specifications failing, then the largest worst margin)"
                   if problem.closest == "fewest-failing" else "")
        return head + (f"none met every specification with a {100 * margin:g} % margin: kept the "
                       f"candidate closest to passing{closest}")
    return head + (f"{n_pass} met every specification with a {100 * margin:g} % margin; chose "
                   f"{how}")


def confirm_on_rig(problem: TuningProblem, result: TuningResult, *, seed: int = 0,
                   partial: bool = False) -> dict[str, Any]:
    """Run the chosen gain on the lab's rig (the twin, seeded) and check the specs.

    The controller is the problem's runtime controller when it gives one (with the
    design's ``Ki``), else filtered-derivative state feedback.
    """
    from flexlab.control.state_feedback import StateFeedback
    from flexlab.tracking import run_tracking

    if problem.rig_factory is None:
        raise DesignError(f"lab {problem.lab} gives no rig to confirm the design on")
    rig = problem.rig_factory(seed)
    dt = rig.sample_time_s
    setpoint = problem.setup.setpoint_samples(dt)
    if problem.controller is None:
        controller = StateFeedback(result.K, positions=problem.positions, setpoint=setpoint,
                                   sample_time_s=dt,
                                   derivative_cutoff_rad_s=problem.derivative_cutoff_rad_s,
                                   partial=partial, zero_at_start=problem.zero_at_start)
    else:
        options: dict[str, Any] = {"partial": True} if partial else {}
        if result.integral_gain is not None:
            options["integral_gain"] = result.integral_gain
        controller = problem.controller(result.K, setpoint, sample_time_s=dt, **options)
    stage = run_tracking("tuned_full_state", rig, controller, problem.setup)
    d = stage.to_dict()
    return {"seed": seed, "kind": rig.provenance().get("kind"), "all_specs_pass":
            d["all_specs_pass"], "specs": d["specs"], "stop_reason": d["stop_reason"]}


def sweep(problem: TuningProblem, weight: str, *, values: Sequence[float] | None = None,
          base_q: Sequence[float] | None = None, use_numba: bool | None = None
          ) -> list[dict[str, Any]]:
    """Vary one parameter about ``base_q`` (default the lab's); report gains and metrics.

    ``weight`` is one of ``problem.weight_names`` or, for a family with an input weight,
    ``"r"``; ``values`` default to 13 values from a tenth to ten times the base value
    (weights) or spanning the parameter's bounds (a pole placement's ``zeta``, ``wn``).
    """
    fam = problem.gain_family
    noun = fam.noun
    names = (*problem.weight_names, "r") if fam.input_weight else tuple(problem.weight_names)
    if weight not in names:
        raise DesignError(f"unknown {noun} {weight!r} to sweep; choose one of "
                          f"{', '.join(names)}")
    base = np.asarray(problem.base_q if base_q is None else base_q, dtype=float)
    if base.size != len(problem.weight_names):
        raise DesignError(f"expected {len(problem.weight_names)} base {noun}s; got {base.size}")
    centre = problem.r if weight == "r" else base[problem.weight_names.index(weight)]
    if values is None:
        if fam.sweep_span == "decades" and not centre > 0:
            raise DesignError(f"the base value of {weight} is {centre:g}; give the values "
                              "to sweep")
        if weight == "r":
            values = centre * np.logspace(-1, 1, 13)
        else:
            i = problem.weight_names.index(weight)
            values = fam.sweep_values(centre, problem.bounds[i], bool(fam.log_mask(base.size)[i]))
    vals = np.asarray(values, dtype=float)
    if vals.ndim != 1 or vals.size == 0 or np.any(~np.isfinite(vals)) or np.any(vals < 0) or \
            (weight == "r" and np.any(vals <= 0)):
        raise DesignError(f"sweep values must be finite and non-negative (R positive); got "
                          f"{vals.tolist()}")
    q = np.repeat(base[None], vals.size, axis=0)
    r = problem.r
    if weight == "r":
        ev = _evaluate_r(problem, base, vals, use_numba)
    else:
        q[:, problem.weight_names.index(weight)] = vals
        ev = evaluate(problem, q, r=r, use_numba=use_numba)
    margins = spec_margins(problem, ev["values"])[:, 0, :]
    rows = []
    for i, v in enumerate(vals):
        if fam.input_weight:
            row = {weight: float(v), "q": q[i].tolist(), "r": float(v) if weight == "r" else r,
                   "K": ev["K"][i].tolist(), "lqr_ok": bool(ev["ok"][i])}
        else:
            row = {weight: float(v), "parameters": dict(zip(problem.weight_names,
                                                            q[i].tolist(), strict=True)),
                   "K": ev["K"][i].tolist(), "design_ok": bool(ev["ok"][i]),
                   "poles": fam.describe(q[i], r).get("poles")}
        if ev.get("Ki") is not None:
            row["Ki"] = float(ev["Ki"][i])
        for s, m in zip(problem.setup.specs, margins[:, i], strict=True):
            row[s.metric] = float(ev["values"][s.metric][0, i])
            row[f"{s.key}_pass"] = bool(m >= 0)
        row["all_pass"] = bool(np.all(margins[:, i] >= 0))
        rows.append(row)
    return rows


def _evaluate_r(problem, base, r_values, use_numba):
    parts = [evaluate(problem, base[None], r=float(r), use_numba=use_numba) for r in r_values]
    ki = None if parts[0]["Ki"] is None else np.concatenate([p["Ki"] for p in parts])
    return {"K": np.vstack([p["K"] for p in parts]), "ok": np.concatenate([p["ok"] for p in parts]),
            "Ki": ki,
            "values": {k: np.hstack([p["values"][k] for p in parts]) for k in parts[0]["values"]}}
