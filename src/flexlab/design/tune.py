"""Automatic LQR tuning to a lab's specifications, and the "vary each q_i" study.

The tuner searches diagonal weights ``Q = diag(q)`` (``R`` fixed: scaling ``Q`` and ``R``
together leaves ``K`` unchanged, so only ``Q/R`` matters) so that every specification of
the lab passes **with a margin** in simulation of the lab's own tracking experiment
(setpoint, settling band, velocity filters, zeroing, saturation), then chooses among
the passing designs by a stated criterion:

* ``least-voltage``: the smallest peak voltage demand on the design model;
* ``robust``: the largest worst-case margin to the limits over a family of plants
  (e.g. ``Ks`` -20 %, nominal, +20 %), the nominal one passing with the margin.

The search is two rounds of quasi-random (shifted R_d sequence) candidates in log-weight
space: a global round over the lab's bounds, then a round in a box around the best
candidate.  Gains come from :func:`~flexlab.design.batch_lqr.batch_lqr` and the runs
from :class:`~flexlab.sim.engine.ClosedLoopEngine`, thousands per second.  A lab takes
part by providing ``tuning_problem(params) -> TuningProblem``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.rigs.base import Rig
from flexlab.tracking import TrackingSetup

CRITERIA = ("least-voltage", "robust")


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
        Names of the state weights (``q1`` ... ``qn``).
    bounds : tuple of (float, float)
        Search range of each state weight (positive; searched in log space).
    base_q : tuple of float
        The lab's reference weights (the sweep varies one weight about them).
    r : float
        The input weight.
    robust_family : tuple of (str, mapping)
        ``(label, {parameter: value})`` plants of the robust criterion besides the nominal
        one, e.g. ``("Ks -20 %", {"Ks": 0.896})``.
    rig_factory : callable, optional
        ``rig_factory(seed) -> Rig`` to confirm the chosen design on.
    default_criterion : str
        Criterion used when none is asked for.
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

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        return {"passed": self.passed, "chosen_q": list(self.q), "chosen_r": self.r,
                "K": self.K.tolist(), "metrics": self.metrics, "specs": self.specs,
                "margin": self.margin, "criterion": self.criterion, "rule": self.rule,
                "candidates_evaluated": self.evaluated, "simulated_runs": self.simulated_runs,
                "elapsed_s": self.elapsed_s, "worst_case_over_family": self.worst_case,
                "blocking": self.blocking, "rig": self.rig, "kernel": self.kernel}


def _check(margin: float, criterion: str) -> None:
    if not (np.isfinite(margin) and 0 <= margin < 1):
        raise DesignError(f"the margin is a fraction of each limit in [0, 1), e.g. 0.1 for "
                          f"10 %; got {margin:g}")
    if criterion not in CRITERIA:
        raise DesignError(f"unknown criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")


def evaluate(problem: TuningProblem, q, *, family: bool = False, nominal: bool = True,
             r: float | None = None, use_numba: bool | None = None) -> dict[str, Any]:
    """Gains and spec values of weight rows ``q`` (``(N, n)``) on the nominal plant and family.

    The gains are designed on the nominal model; ``nominal=False`` leaves its runs out.

    Returns ``{"K": (N, n), "ok": (N,), "values": {metric: (P, N)}, "labels": [...],
    "kernel": str}``; a weight set whose LQR fails has infinite values.
    """
    from flexlab.design.batch_lqr import batch_lqr
    from flexlab.sim.engine import tracking_engine

    q = np.atleast_2d(np.asarray(q, dtype=float))
    models, labels = problem.plants(family, nominal=nominal)
    design = batch_lqr(problem.model_factory(problem.params), Q=q,
                       R=problem.r if r is None else r)
    K = design.gains
    engine, sp, windows = tracking_engine(
        models, problem.setup, positions=problem.positions, sample_time_s=problem.sample_time_s,
        derivative_cutoff_rad_s=problem.derivative_cutoff_rad_s,
        zero_at_start=problem.zero_at_start)
    res = engine.run(np.where(design.ok[:, None], K, 0.0), setpoint=sp, windows=windows,
                     use_numba=use_numba)
    values = {k: np.where(design.ok[None, :], v, np.inf) for k, v in
              res.spec_values(problem.setup).items()}
    return {"K": K, "ok": design.ok, "values": values, "labels": labels, "kernel": res.kernel,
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
         n_global: int = 1024, n_local: int = 512, seed: int = 0,
         use_numba: bool | None = None) -> TuningResult:
    """Search the diagonal weights so that every spec passes with ``margin``.

    Parameters
    ----------
    problem : TuningProblem
        The lab's design problem (``lab.tuning_problem(params)``).
    margin : float
        Required distance inside each limit, as a fraction: ``value <= (1 - margin) limit``.
    criterion : {"least-voltage", "robust"}, optional
        How to choose among the passing designs (default: the lab's).
    n_global, n_local : int
        Candidates of the global and of the local round.
    seed : int
        Seed of the quasi-random candidates.

    Returns
    -------
    TuningResult
        The chosen design; when nothing passes, ``passed`` is False, the design is the
        one closest to passing and ``blocking`` names the specification that blocks and
        by how much.
    """
    criterion = criterion or problem.default_criterion
    _check(margin, criterion)
    start = time.perf_counter()
    lab_problem = problem
    # the margin applies to the settling band too: a design whose overshoot sits just
    # inside the band settles at a cliff edge (a little more overshoot on the rig and
    # the settling time jumps by a period of the link mode)
    problem = dataclasses.replace(problem, setup=dataclasses.replace(
        problem.setup, settling_band=(1.0 - margin) * problem.setup.settling_band))
    family = criterion == "robust"
    lo = np.log10([b[0] for b in problem.bounds])
    hi = np.log10([b[1] for b in problem.bounds])
    d = lo.size
    rounds = []
    pts = lo + _quasi_random(n_global, d, seed) * (hi - lo)
    q_all, m_all, score_all, volt_all, K_all, runs, kernel = [], [], [], [], [], 0, ""
    for stage in ("global", "local"):
        q = np.vstack([np.asarray(problem.base_q, float)[None], 10.0 ** pts]) \
            if stage == "global" else 10.0 ** pts
        ev = evaluate(problem, q, use_numba=use_numba)
        nominal = spec_margins(problem, ev["values"])[:, 0, :].min(axis=0)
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
        runs += ev["runs"]
        kernel = ev["kernel"]
        rounds.append(q.shape[0])
        if stage == "global":
            best = _choose(nominal, worst, volt, margin, criterion)
            centre = np.log10(q[best])
            half = 0.15 * (hi - lo)
            pts = np.clip(centre + (2 * _quasi_random(n_local, d, seed + 1) - 1) * half, lo, hi)
    q_all = np.vstack(q_all)
    nominal, worst, volt = (np.concatenate(a) for a in (m_all, score_all, volt_all))
    K_all = np.vstack(K_all)
    best = _choose(nominal, worst, volt, margin, criterion)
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
    blocking = None
    if not passed:
        key = min(specs, key=lambda k: specs[k]["margin"])
        sp = specs[key]
        blocking = {"spec": key, "label": sp["label"], "value": sp["value"],
                    "target": sp["target"], "limit": sp["limit"], "unit": sp["unit"],
                    "excess": sp["value"] - sp["target"],
                    "excess_percent_of_target": 100 * (sp["value"] / sp["target"] - 1)}
    elapsed = time.perf_counter() - start
    rule = _rule(criterion, margin, problem, passed, int(np.sum(nominal >= margin)),
                 q_all.shape[0], rounds)
    return TuningResult(passed=passed, q=tuple(float(v) for v in q_all[best]), r=problem.r,
                        K=K_all[best], metrics=values, specs=specs, margin=margin,
                        criterion=criterion, rule=rule, evaluated=int(q_all.shape[0]),
                        simulated_runs=runs + ev["runs"], elapsed_s=elapsed,
                        worst_case=worst_case, blocking=blocking, kernel=kernel)


def _choose(nominal, worst, volt, margin: float, criterion: str) -> int:
    """Index of the chosen candidate (the one closest to passing when none passes)."""
    ok = nominal >= margin
    if not ok.any():
        return int(np.argmax(nominal))
    if criterion == "least-voltage":
        return int(np.argmin(np.where(ok, volt, np.inf)))
    return int(np.argmax(np.where(ok, worst, -np.inf)))


def _rule(criterion, margin, problem, passed, n_pass, n_total, rounds) -> str:
    fam = ", ".join(label for label, _ in problem.robust_family)
    how = ("the smallest peak voltage on the design model" if criterion == "least-voltage" else
           f"the largest worst-case margin over the plants nominal, {fam}")
    head = (f"searched {n_total} diagonal weight sets (R = {problem.r:g}; rounds of "
            f"{' + '.join(str(r) for r in rounds)} quasi-random candidates in log-weight space) "
            f"in simulation of the lab's tracking experiment, settling measured to a band "
            f"{100 * margin:g} % tighter than the lab's; ")
    if not passed:
        return head + (f"none met every specification with a {100 * margin:g} % margin: kept the "
                       "candidate closest to passing")
    return head + (f"{n_pass} met every specification with a {100 * margin:g} % margin; chose "
                   f"{how}")


def confirm_on_rig(problem: TuningProblem, result: TuningResult, *, seed: int = 0,
                   partial: bool = False) -> dict[str, Any]:
    """Run the chosen gain on the lab's rig (the twin, seeded) and check the specs."""
    from flexlab.control.state_feedback import StateFeedback
    from flexlab.tracking import run_tracking

    if problem.rig_factory is None:
        raise DesignError(f"lab {problem.lab} gives no rig to confirm the design on")
    rig = problem.rig_factory(seed)
    dt = rig.sample_time_s
    controller = StateFeedback(result.K, positions=problem.positions,
                               setpoint=problem.setup.setpoint_samples(dt), sample_time_s=dt,
                               derivative_cutoff_rad_s=problem.derivative_cutoff_rad_s,
                               partial=partial, zero_at_start=problem.zero_at_start)
    stage = run_tracking("tuned_full_state", rig, controller, problem.setup)
    d = stage.to_dict()
    return {"seed": seed, "kind": rig.provenance().get("kind"), "all_specs_pass":
            d["all_specs_pass"], "specs": d["specs"], "stop_reason": d["stop_reason"]}


def sweep(problem: TuningProblem, weight: str, *, values: Sequence[float] | None = None,
          base_q: Sequence[float] | None = None, use_numba: bool | None = None
          ) -> list[dict[str, Any]]:
    """Vary one weight about ``base_q`` (default the lab's) and report gains and metrics.

    ``weight`` is one of ``problem.weight_names`` or ``"r"``; ``values`` default to 13
    values from a tenth to ten times the base value.
    """
    names = (*problem.weight_names, "r")
    if weight not in names:
        raise DesignError(f"unknown weight {weight!r} to sweep; choose one of "
                          f"{', '.join(names)}")
    base = np.asarray(problem.base_q if base_q is None else base_q, dtype=float)
    if base.size != len(problem.weight_names):
        raise DesignError(f"expected {len(problem.weight_names)} base weights; got {base.size}")
    centre = problem.r if weight == "r" else base[problem.weight_names.index(weight)]
    if values is None:
        if not centre > 0:
            raise DesignError(f"the base value of {weight} is {centre:g}; give the values "
                              "to sweep")
        values = centre * np.logspace(-1, 1, 13)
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
        row = {weight: float(v), "q": q[i].tolist(), "r": float(v) if weight == "r" else r,
               "K": ev["K"][i].tolist(), "lqr_ok": bool(ev["ok"][i])}
        for s, m in zip(problem.setup.specs, margins[:, i], strict=True):
            row[s.metric] = float(ev["values"][s.metric][0, i])
            row[f"{s.key}_pass"] = bool(m >= 0)
        row["all_pass"] = bool(np.all(margins[:, i] >= 0))
        rows.append(row)
    return rows


def _evaluate_r(problem, base, r_values, use_numba):
    parts = [evaluate(problem, base[None], r=float(r), use_numba=use_numba) for r in r_values]
    return {"K": np.vstack([p["K"] for p in parts]), "ok": np.concatenate([p["ok"] for p in parts]),
            "values": {k: np.hstack([p["values"][k] for p in parts]) for k in parts[0]["values"]}}
