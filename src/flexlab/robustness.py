"""Robustness of a design over the plant's uncertainty: a Monte Carlo study on the twins.

A study runs the lab's tracking experiment (full- or partial-state feedback with the
lab's velocity estimates, setpoint, limits and specifications, and the integral action
of a lab that has one) with one gain on many
twin units, each a unit the lab's twin could be: run ``i`` of a study with seed ``s``
is the twin unit of seed ``s + i`` (``flexlab run LAB --seed s+i`` meets the same
unit), with its drawn true parameters -- or, with a user's distributions, those
parameters redrawn from them.  It reports the fraction of units passing each
specification, the worst cases and every value (for histograms).

The runs go in chunks to the compiled twin (:func:`flexlab.rigs.compiled.run_twin_batch`)
on this machine, or, with ``scheduler`` / ``dask_local``, to a Dask cluster
(``pip install 'flexlab[dask]'``).  Each run depends only on its own unit, so the
numbers are identical for a given seed whichever way the study runs.

Examples
--------
>>> study = run_robustness("rotary-flexible-joint", runs=4, seed=10)
>>> study.runs, sorted(study.pass_fraction)[0]
(4, 'deflection')
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.errors import DataError, DesignError, MissingDependencyError, ParameterError

__all__ = ["ChunkTask", "RobustnessResult", "default_gain", "gain_from_results",
           "load_distributions", "robustness_labs", "run_robustness", "simulate_chunk",
           "study_lab"]

#: Runs per chunk: one compiled batch (and one Dask task).
CHUNK_RUNS = 500
_DIST_KINDS = ("uniform", "normal", "value")


def study_lab(lab_id: str):
    """The lab of a study (through the registry), refused when its tracking controller
    has no linear form (it cannot run on the compiled twin).

    Raises
    ------
    ParameterError
        For an unknown lab; :class:`DesignError` for one that cannot be studied.

    Examples
    --------
    >>> study_lab("rotary-flexible-joint").id
    'rotary-flexible-joint'
    """
    from flexlab.labs.registry import load_lab

    lab = load_lab(lab_id)
    _setup(lab, _probe_gain(lab), False)
    return lab


def _probe_gain(lab) -> np.ndarray:
    """A gain of the lab's length (with a nonzero ``Ki`` when it has integral action: its
    integrator options then decide the controller's form)."""
    n = lab.linear_model(lab.nominal_parameters()).n_states
    return np.append(np.zeros(n), 1.0) if _has_integral(lab) else np.zeros(n)



def robustness_labs() -> tuple[str, ...]:
    """The labs a study can run on (their tracking controller has a linear form)."""
    from flexlab.errors import FlexlabError
    from flexlab.labs.registry import LABS

    out = []
    for lab_id in LABS:
        try:
            study_lab(lab_id)
        except FlexlabError:
            continue
        out.append(lab_id)
    return tuple(out)


def _has_integral(lab) -> bool:
    """Whether the lab's tracking controller takes an integral gain (the cart's LQI)."""
    try:
        lab.runtime_controller(np.zeros(lab.linear_model(lab.nominal_parameters()).n_states),
                               np.zeros(1), sample_time_s=1e-3, integral_gain=1.0)
    except DesignError:
        return False
    return True


def split_gain(lab, gain: Sequence[float]) -> tuple[np.ndarray, float]:
    """``(K, Ki)`` of a study's gain: ``K`` on the lab's states, then, for a lab with
    integral action, optionally its integral gain ``Ki`` (0 without: no integral).

    Raises
    ------
    DesignError
        For a gain of the wrong length or with entries that are not finite.
    """
    states = lab.linear_model(lab.nominal_parameters()).states
    n = len(states)
    K = np.asarray(gain, dtype=float).ravel()
    integral = _has_integral(lab)
    if not (K.size == n or (integral and K.size == n + 1)) or not np.all(np.isfinite(K)):
        more = f", or {n + 1} with the integral gain Ki last" if integral else ""
        raise DesignError(f"the gain needs {n} finite entries ({', '.join(states)}){more}; "
                          f"got {_shown(np.asarray(gain, dtype=float).ravel())}")
    return K[:n].copy(), float(K[n]) if K.size > n else 0.0


def _shown(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


# --- inputs -------------------------------------------------------------------------------------
def load_distributions(path: str | Path, lab: str) -> dict[str, dict[str, Any]]:
    """Read a TOML file of parameter distributions and check it against the lab's twin.

    The file has one table per true parameter (the twin's parameter names, e.g.
    ``Ks``, ``Beq``, ``coulomb_torque``), each with exactly one of ``uniform = [low,
    high]``, ``normal = [mean, standard_deviation]`` or ``value = x``::

        [parameters.Ks]
        uniform = [1.0, 1.4]
        [parameters.coulomb_torque]
        normal = [0.0175, 0.002]

    Raises
    ------
    DataError
        For a missing or malformed file; :class:`ParameterError` for an unknown
        parameter or a bad distribution.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        try:
            import tomli as tomllib
        except ModuleNotFoundError as exc:
            raise MissingDependencyError("reading a TOML file on Python 3.10 needs tomli "
                                         "(pip install tomli)") from exc
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"no distributions file {str(p)!r}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise DataError(f"cannot read the distributions file {str(p)!r}: {exc}") from None
    return check_distributions(data.get("parameters", {}), lab)


def check_distributions(dists: Mapping[str, Any], lab: str) -> dict[str, dict[str, Any]]:
    """Validate ``{name: {kind: args}}`` for ``lab``'s twin (see :func:`load_distributions`)."""
    cls = type(study_lab(lab).draw_twin_parameters(0))
    scalar = {f.name for f in dataclasses.fields(cls)
              if f.name not in ("seed", "zeta", "encoder_phase")}
    if not isinstance(dists, Mapping) or not dists:
        raise ParameterError("the distributions file needs a [parameters.NAME] table for at "
                             "least one parameter")
    out = {}
    for name, spec in dists.items():
        if name not in scalar:
            raise ParameterError(f"unknown twin parameter {name!r}; known: "
                                 f"{', '.join(sorted(scalar))}")
        kinds = [k for k in _DIST_KINDS if isinstance(spec, Mapping) and k in spec]
        if len(kinds) != 1 or len(spec) != 1:
            raise ParameterError(f"parameter {name}: give exactly one of uniform = [low, high], "
                                 f"normal = [mean, sd] or value = x")
        kind, args = kinds[0], spec[kinds[0]]
        vals = [args] if kind == "value" else args
        if (not isinstance(vals, list) or len(vals) != (1 if kind == "value" else 2)
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           and math.isfinite(v) for v in vals)):
            raise ParameterError(f"parameter {name}: {kind} needs "
                                 f"{'one number' if kind == 'value' else 'two numbers'}; "
                                 f"got {args!r}")
        if (kind == "uniform" and not vals[0] < vals[1]) or (kind == "normal" and vals[1] < 0):
            raise ParameterError(f"parameter {name}: {kind} {vals} is not a distribution "
                                 "(uniform needs low < high, normal a sd >= 0)")
        out[name] = {kind: [float(v) for v in vals] if kind != "value" else float(vals[0])}
    return out


def gain_from_results(path: str | Path) -> tuple[str, np.ndarray]:
    """The lab and the final design gain a lab run wrote into its results.json.

    That is ``design.K``, or, for a lab whose run ends with an LQI
    (``lqi_design``), its ``K`` with ``Ki`` appended (see :func:`split_gain`).

    Raises
    ------
    DataError
        For a missing file or one that is not a lab's results.json with a gain.
    """
    import json

    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
        lab = data["lab"]
        if not isinstance(lab, str):
            raise TypeError(f"its lab is {lab!r}")
        if isinstance(data.get("lqi_design"), dict):
            li = data["lqi_design"]
            gain = np.append(np.asarray(li["K"], dtype=float).ravel(), float(li["Ki"]))
        else:
            gain = np.asarray(data["design"]["K"], dtype=float).ravel()
    except FileNotFoundError:
        raise DataError(f"no results file {str(p)!r}") from None
    except IsADirectoryError:
        raise DataError(f"{str(p)!r} is a folder; give its results.json") from None
    except KeyError as exc:
        raise DataError(f"{str(p)!r} is not a lab's results.json with a design gain "
                        f"(design.K): it has no {exc.args[0]!r} entry") from None
    except (OSError, ValueError, TypeError) as exc:
        raise DataError(f"{str(p)!r} is not a lab's results.json with a design gain "
                        f"(design.K): {exc}") from None
    return lab, gain


def default_gain(lab: str, params: Mapping[str, float] | None = None
                 ) -> tuple[np.ndarray, str]:
    """The lab's default design on its nominal parameters (or ``params``), and how it was
    found (``Lab.default_design``, as ``flexlab run`` designs on the identified model).

    For a lab whose procedure ends with an LQI, its gain with ``Ki`` appended.
    """
    contract = study_lab(lab)
    design = contract.default_design(contract.nominal_parameters() if params is None
                                     else params)
    integral = getattr(design, "lqi", None)
    on = "the nominal model" if params is None else "the model with the parameters given"
    if integral is not None:
        return (np.append(np.asarray(integral.gain, dtype=float).ravel(), float(integral.Ki)),
                f"LQI of {design.rule} (on {on})")
    return np.asarray(design.gain, dtype=float).ravel(), f"{design.rule} (on {on})"


# --- the runs -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChunkTask:
    """One chunk of a study: runs ``first .. first + count - 1`` (picklable, for Dask)."""

    lab: str
    seed: int
    first: int
    count: int
    gain: tuple[float, ...]
    partial: bool
    distributions: Mapping[str, Any] = field(default_factory=dict)
    integral_gain: float = 0.0


def _draw(lab, seed: int, index: int, dists: Mapping[str, Any]):
    tp = lab.draw_twin_parameters(seed + index)
    if not dists:
        return tp
    rng = np.random.default_rng([seed, index, 0x524F42])
    values = {}
    for name in sorted(dists):
        kind, args = next(iter(dists[name].items()))
        values[name] = (args if kind == "value" else float(rng.uniform(*args)) if
                        kind == "uniform" else float(rng.normal(*args)))
    try:
        return dataclasses.replace(tp, **values)
    except ValueError as exc:
        raise ParameterError(f"run {index} (twin seed {seed + index}) drew an impossible "
                             f"unit: {exc}") from None


def _setup(lab, gain, partial: bool):
    """The lab's tracking setup and the controller form of its full/partial-state stage
    for ``gain`` (``K``, or ``K`` and ``Ki``: :func:`split_gain`)."""
    from flexlab.rigs.loop import linear_form_of

    K, ki = split_gain(lab, gain)
    setup = lab.config_type().tracking_setup()
    sp = setup.setpoint_samples(1e-3)
    ctrl = lab.runtime_controller(K, sp, sample_time_s=1e-3, partial=partial,
                                  **({"integral_gain": ki} if ki else {}))
    t = np.arange(sp.size) * 1e-3
    form = linear_form_of(ctrl, sp.size)
    if form is None:
        raise DesignError(f"a robustness study runs the lab's tracking controller compiled, "
                          f"which needs it in linear form; {lab.id}'s is not linear (its "
                          "integrator is conditional or reset at each setpoint step)")
    return setup, t, form


def _one_blas_thread():
    """BLAS limited to one thread while the twins are built (their small matrix products
    and exponentials only slow down on threads), when threadpoolctl is installed."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def simulate_chunk(task: ChunkTask) -> dict[str, np.ndarray]:
    """Run one chunk on the compiled twin: the spec values of each run, and its stop."""
    with _one_blas_thread():
        return _simulate_chunk(task)


def _simulate_chunk(task: ChunkTask) -> dict[str, np.ndarray]:
    from flexlab.labs.registry import load_lab
    from flexlab.rigs.compiled import run_twin_batch
    from flexlab.sim.engine import MetricWindows

    lab = load_lab(task.lab)
    gain = (*task.gain, task.integral_gain) if task.integral_gain else task.gain
    setup, t, form = _setup(lab, gain, task.partial)
    windows = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s),
                                       band=setup.settling_band,
                                       band_rule=setup.band_rule)
    rigs = []
    for i in range(task.count):
        tp = _draw(lab, task.seed, task.first + i, task.distributions)
        rigs.append(lab.make_virtual_rig(tp.seed, true_parameters=tp))
    res = run_twin_batch(rigs, [form], windows=windows, signal=setup.position.signal,
                         deflection=setup.deflection.signal, limits=dict(setup.limits.max_abs),
                         derived=setup.derived)
    return {"settling_time_s": res.settling_time_s, "overshoot_percent": res.overshoot_percent,
            setup.deflection_key: res.max_abs_deflection * setup.deflection.scale,
            "max_abs_voltage_V": res.max_abs_voltage_V,
            setup.error_key: np.abs(res.steady_state_error) * setup.position.scale,
            "stopped_at": res.stopped_at}


def _one_numba_thread() -> None:
    """A local worker process steps its chunk on one core (the processes share the cores)."""
    try:
        import numba

        numba.set_num_threads(1)
    except Exception:  # noqa: BLE001  (no numba: the chunk fails with its own message)
        pass


def _run_local(tasks: list[ChunkTask], workers: int) -> tuple[list[dict], str]:
    if workers <= 1 or len(tasks) < 2:
        return [simulate_chunk(t) for t in tasks], "local (compiled twin)"
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    # worker processes build their twins (Python) while the others step theirs (numba).
    # Spawned, not forked: numba's OpenMP threading layer does not survive a fork.  A
    # script that starts a study needs the usual `if __name__ == "__main__":` guard;
    # without it the workers cannot start and the study runs in this process instead.
    ctx = multiprocessing.get_context("spawn")
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                 initializer=_one_numba_thread) as pool:
            return list(pool.map(simulate_chunk, tasks)), \
                f"local (compiled twin, {workers} processes)"
    except BrokenProcessPool:
        return [simulate_chunk(t) for t in tasks], "local (compiled twin)"


def _dask():
    """``(Client, LocalCluster)`` of dask.distributed, or a one-line error naming the extra."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise MissingDependencyError("running on a Dask cluster needs dask.distributed: "
                                     "pip install 'flexlab[dask]'") from exc
    return Client, LocalCluster


@contextlib.contextmanager
def _executor(scheduler: str | None, dask_local: bool, dask_processes: bool, workers: int
              ) -> Iterator[Callable[[list[ChunkTask]], tuple[list[dict], str]]]:
    """Where the chunks run: ``run(tasks) -> (parts, description)``; a Dask scheduler is
    reached (or a local cluster started) on entering, before any chunk runs."""
    if scheduler is None and not dask_local:
        yield lambda tasks: _run_local(tasks, workers)
        return
    Client, LocalCluster = _dask()

    def on(client, where):
        return lambda tasks: (client.gather(client.map(simulate_chunk, tasks, pure=False)),
                              where)

    if dask_local:
        import logging

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=dask_processes,
                          dashboard_address=None, silence_logs=logging.CRITICAL
                          ) as cluster, Client(cluster) as client:
            yield on(client, f"dask LocalCluster (2 workers, "
                             f"{'processes' if dask_processes else 'threads'})")
        return
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise MissingDependencyError(f"cannot reach the Dask scheduler {scheduler!r}: "
                                     f"{' '.join(str(exc).split())}") from None
    with client:
        yield on(client, f"dask scheduler {scheduler}")


@dataclass(frozen=True, eq=False)
class RobustnessResult:
    """A finished study: pass fractions, worst cases and every run's values."""

    lab: str
    runs: int
    seed: int
    gain: tuple[float, ...]
    design: str
    partial: bool
    distributions: Mapping[str, Any]
    specs: tuple  # the lab's Spec objects
    values: Mapping[str, np.ndarray]  # spec metric -> (runs,)
    stopped_at: np.ndarray
    elapsed_s: float
    scheduler: str
    integral_gain: float = 0.0

    @property
    def pass_fraction(self) -> dict[str, float]:
        """Fraction of units passing each specification (a stopped run fails them all)."""
        return {s.key: float(np.mean(self.values[s.metric] <= s.limit)) for s in self.specs}

    @property
    def all_pass_fraction(self) -> float:
        """Fraction of units passing every specification."""
        ok = np.ones(self.runs, dtype=bool)
        for s in self.specs:
            ok &= self.values[s.metric] <= s.limit
        return float(np.mean(ok))

    def worst_cases(self, count: int = 5) -> list[dict[str, Any]]:
        """The units furthest beyond (or closest to) a limit: largest ``value / limit``."""
        ratio = np.max([np.nan_to_num(self.values[s.metric] / s.limit, nan=np.inf,
                                          posinf=np.inf)
                        for s in self.specs], axis=0)
        order = np.argsort(-ratio, kind="stable")[:count]
        out = []
        for i in order:
            vals = {s.metric: float(self.values[s.metric][i]) for s in self.specs}
            out.append({"run": int(i), "twin_seed": self.seed + int(i), **vals,
                        "worst_ratio_to_limit": float(ratio[i]),
                        "failed": [s.key for s in self.specs
                                   if not self.values[s.metric][i] <= s.limit],
                        "stopped": bool(self.stopped_at[i] >= 0)})
        return out

    def to_dict(self) -> dict[str, Any]:
        """The study for results files and ``--json`` (no per-run arrays)."""
        from flexlab.jsonio import json_ready

        frac = self.pass_fraction
        specs = {}
        for s in self.specs:
            v = self.values[s.metric]
            i = int(np.argmax(np.nan_to_num(v, nan=np.inf, posinf=np.inf)))
            specs[s.key] = {"label": s.label, "metric": s.metric, "limit": s.limit,
                            "unit": s.unit, "pass_fraction": frac[s.key],
                            "worst": float(v[i]), "worst_twin_seed": self.seed + i,
                            "median": _percentile(v, 50), "p95": _percentile(v, 95)}
        return json_ready({
            "lab": self.lab, "runs": self.runs, "seed": self.seed,
            "twin_seeds": [self.seed, self.seed + self.runs - 1], "elapsed_s": self.elapsed_s,
            "scheduler": self.scheduler, "gain": list(self.gain),
            "integral_gain": self.integral_gain, "design": self.design,
            "feedback": "partial-state" if self.partial else "full-state",
            "distributions": dict(self.distributions) or "the twin's own parameter draws",
            "pass_fraction": frac, "all_specs_pass_fraction": self.all_pass_fraction,
            "stopped_runs": int(np.sum(self.stopped_at >= 0)), "specs": specs,
            "worst_cases": self.worst_cases()})


def _percentile(values: np.ndarray, q: float) -> float:
    """The ``q`` th percentile of the measured values (NaN left out); it is infinite when
    it falls among or next to stopped runs' infinite values (numpy's interpolation would
    give NaN there).

    Examples
    --------
    >>> _percentile(np.array([1.0, 2.0, np.inf]), 95), _percentile(np.array([1.0, 3.0]), 50)
    (inf, 2.0)
    """
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if not v.size:
        return math.nan
    with np.errstate(invalid="ignore"):
        p = float(np.percentile(v, q))
    return math.inf if math.isnan(p) else p


def run_robustness(lab: str, *, runs: int, seed: int = 0, gain: Sequence[float] | None = None,
                   design: str | None = None, design_parameters: Mapping[str, float] | None = None,
                   partial: bool = False, distributions: Mapping[str, Any] | None = None,
                   scheduler: str | None = None, dask_local: bool = False,
                   dask_processes: bool = True, chunk_runs: int | None = None,
                   workers: int | None = None,
                   progress: Callable[[str], None] | None = None) -> RobustnessResult:
    """Run a robustness study (see the module doc).

    Every input is checked, and a Dask scheduler reached, before the lab's default
    design is made and before any twin runs.

    Parameters
    ----------
    lab : str
        A lab whose tracking controller has a linear form (:func:`robustness_labs`).
    runs : int
        Number of twin units.
    seed : int
        The first unit's twin seed.
    gain : sequence of float, optional
        ``K`` on the lab's states (``[theta, alpha, theta_dot, alpha_dot]``), for a lab
        with integral action optionally followed by ``Ki`` (:func:`split_gain`);
        default :func:`default_gain`.
    design : str, optional
        How ``gain`` was found, for the report (default ``"given"``).
    design_parameters : mapping, optional
        The model parameters the default design is made on (default the nominal ones).
    partial : bool
        Partial-state feedback instead of full-state.
    distributions : mapping, optional
        Checked distributions (:func:`load_distributions`) replacing the twin's draws.
    scheduler : str, optional
        Address of a Dask scheduler to run the chunks on.
    dask_local : bool
        Run the chunks on a two-worker Dask ``LocalCluster``.
    dask_processes : bool
        The local cluster's workers are processes (else threads of this process).
    chunk_runs : int, optional
        Runs per chunk (default :data:`CHUNK_RUNS`; on a Dask cluster at most an eighth
        of the study, so that every worker gets some).
    workers : int, optional
        Local worker processes (default 1: this process, whose batches use every core);
        the numbers do not depend on it.
    progress : callable, optional
        Called with a short message before each phase.

    Raises
    ------
    DesignError
        For a lab without a linear tracking controller, a bad gain or a bad count;
        :class:`ParameterError` for a bad seed or distribution;
        :class:`MissingDependencyError` without dask.distributed or a reachable scheduler.
    """
    from flexlab.preflight import MAX_SEED, check_seed

    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    contract = study_lab(lab)
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise DesignError(f"--runs must be a positive integer; got {runs!r}")
    seed = check_seed(seed)
    if seed + runs - 1 > MAX_SEED:
        raise ParameterError(f"--seed {seed} with --runs {runs} goes beyond the last twin seed "
                             f"{MAX_SEED}; give a smaller --seed or fewer --runs")
    dists = check_distributions(distributions, lab) if distributions else {}
    # the gain (or the stage, for the default design) and the form, before anything runs
    _setup(contract, _probe_gain(contract) if gain is None else gain, bool(partial))
    if scheduler is not None or dask_local:
        _dask()
    with _executor(scheduler, dask_local, dask_processes, int(workers or 1)) as run:
        if gain is None:
            say("designing the lab's default controller on the nominal model")
            gain, design = default_gain(lab, design_parameters)
            _setup(contract, gain, bool(partial))
        K, ki = split_gain(contract, gain)
        step = max(1, int(chunk_runs) if chunk_runs is not None else CHUNK_RUNS
                   if scheduler is None and not dask_local else min(CHUNK_RUNS, -(-runs // 8)))
        tasks = [ChunkTask(lab, int(seed), i, min(step, runs - i), tuple(float(v) for v in K),
                           bool(partial), dists, ki) for i in range(0, runs, step)]
        say(f"{runs} twin units in {len(tasks)} chunks")
        parts, where = run(tasks)
    values = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    stopped = values.pop("stopped_at")
    return RobustnessResult(lab, int(runs), int(seed), tuple(float(v) for v in K),
                            design or "given", bool(partial), dists,
                            tuple(contract.config_type().tracking_setup().specs), values, stopped,
                            time.perf_counter() - t0, where, ki)
