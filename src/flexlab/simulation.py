"""Simulate a lab's tracking experiment with a design: one call, the fastest exact path.

:func:`simulate` runs the lab's own runtime controller (``LabDesign.make_controller``) in
closed loop with the design model, exactly as ``flexlab run`` simulates it
(:func:`flexlab.tracking.run_tracking` on a :class:`~flexlab.rigs.model_rig.LinearModelRig`),
and returns the same :class:`~flexlab.tracking.TrackingStage`.  :func:`simulate_batch`
runs one design on several plants (the uncertainty band).

How it runs is chosen per request from :data:`PATHS`, fastest first; each path returns
``None`` when it does not apply and the next one is tried:

1. :func:`engine_path` -- the compiled closed-loop engine (:mod:`flexlab.sim.engine`),
   for a :class:`~flexlab.control.state_feedback.StateFeedback` with filtered
   derivatives whose measured positions are the model's outputs (the rotary labs with
   filtered derivatives); the whole batch in one call, to 1e-9 of the loop;
2. :func:`python_loop_path` -- ``run_tracking`` on a ``LinearModelRig`` with the
   controller object, sample by sample (any controller; about 0.2-0.4 s per 6 s run).

A faster exact path for other controllers (e.g. an executor of
``controller.linear_form(n)``) is a function of the same signature put in front of
:data:`PATHS`.  The stage's ``run.meta["simulation_path"]`` says which path ran.

Examples
--------
>>> stage = simulate("rotary-flexible-link", {"q1": 400, "q2": 700, "q3": 3, "q4": 0.5})
>>> stage.run.meta["simulation_path"], round(stage.metrics.settling_time_s, 3)
('compiled engine', 0.648)
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.errors import DesignError
from flexlab.labs.parts import LabDesign
from flexlab.linear import LinearModel
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.tracking import TrackingSetup, TrackingStage, run_tracking, stage_of_run

__all__ = ["PATHS", "SimulationRequest", "engine_path", "lab_design_of", "python_loop_path",
           "simulate", "simulate_batch"]


@dataclass(frozen=True, eq=False)
class SimulationRequest:
    """What a simulation path gets: the plants, the controller, the experiment.

    Attributes
    ----------
    lab_id : str
        The lab (recorded in the runs).
    models : tuple of LinearModel
        One continuous design model per plant.
    names : tuple of str
        The stage name of each plant's run.
    make_controller : callable
        ``() -> controller``: a fresh instance of the lab's runtime controller, tracking
        the setup's setpoint at the sample time.
    setup : TrackingSetup
        The tracking experiment.
    sample_time_s, max_voltage_V : float
        The loop's sample time and the amplifier's limit.
    """

    lab_id: str
    models: tuple[LinearModel, ...]
    names: tuple[str, ...]
    make_controller: Callable[[], Any]
    setup: TrackingSetup
    sample_time_s: float
    max_voltage_V: float


def python_loop_path(request: SimulationRequest) -> tuple[TrackingStage, ...]:
    """``run_tracking`` on a ``LinearModelRig`` of each plant (applies to any controller).

    The experiment loop runs it compiled when the controller has a linear form
    (:func:`flexlab.rigs.loop.linear_form_of`), else sample by sample in Python.  Several
    plants run on up to two threads (the compiled loop releases the GIL); each has its
    own rig and controller, and the stages come back in the plants' order.
    """
    from flexlab.rigs.loop import linear_form_of

    n = int(round(request.setup.duration_s / request.sample_time_s))

    def one(name: str, model: LinearModel) -> TrackingStage:
        rig = LinearModelRig(model, lab=request.lab_id, sample_time_s=request.sample_time_s,
                             max_voltage_V=request.max_voltage_V)
        controller = request.make_controller()
        compiled = linear_form_of(controller, n) is not None
        stage = run_tracking(name, rig, controller, request.setup)
        stage.run.meta["simulation_path"] = ("experiment loop, compiled (linear controller "
                                             "form)" if compiled else "Python loop")
        return stage

    threads = min(LOOP_THREADS, len(request.models))
    if threads < 2:
        return tuple(one(name, model) for name, model in
                     zip(request.names, request.models, strict=True))
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(threads) as pool:
        return tuple(pool.map(one, request.names, request.models))


#: Threads of :func:`python_loop_path` for several plants (at most the machine's cores).
LOOP_THREADS = min(2, os.cpu_count() or 1)


#: Engines kept between calls (building one discretizes every plant), most recent last.
_ENGINES: OrderedDict = OrderedDict()
_ENGINES_KEPT = 8


def _engine_for(request: SimulationRequest, ctrl) -> tuple[Any, Any] | None:
    """A cached engine and metric windows for ``request``, or ``None`` if it does not apply."""
    from flexlab.control.state_feedback import StateFeedback

    if type(ctrl) is not StateFeedback or ctrl.derivative_cutoff_rad_s is None:
        return None
    setup, positions = request.setup, ctrl.positions
    ref = request.models[0]
    if (set(ref.outputs) != set(positions) or setup.derived
            or setup.position.signal != positions[0]
            or setup.deflection.signal not in positions
            or not set(setup.limits.max_abs) <= set(positions)
            or any(np.any(m.D != 0) for m in request.models)):
        return None
    key = (tuple((m.A.tobytes(), m.B.tobytes(), m.C.tobytes(), m.states, m.outputs)
                 for m in request.models), positions, tuple(ctrl.derivative_cutoff_rad_s),
           ctrl.zero_at_start, request.sample_time_s, request.max_voltage_V, repr(setup.setpoint),
           setup.duration_s, setup.settling_band, tuple(sorted(setup.limits.max_abs.items())),
           setup.deflection.signal, setup.band_rule)
    if key in _ENGINES:
        _ENGINES.move_to_end(key)
        return _ENGINES[key]
    from flexlab.sim.engine import tracking_engine

    engine, _, windows = tracking_engine(
        list(request.models), setup, positions=positions, sample_time_s=request.sample_time_s,
        derivative_cutoff_rad_s=ctrl.derivative_cutoff_rad_s, zero_at_start=ctrl.zero_at_start,
        max_voltage_V=request.max_voltage_V)
    _ENGINES[key] = (engine, windows)
    while len(_ENGINES) > _ENGINES_KEPT:
        _ENGINES.popitem(last=False)
    return engine, windows


def engine_path(request: SimulationRequest) -> tuple[TrackingStage, ...] | None:
    """The compiled engine, when the controller is a filtered-derivative ``StateFeedback``
    on the model's outputs; ``None`` otherwise.

    The runs are recorded as ``run_experiment`` records them (readings, applied voltage,
    setpoint, demand, velocity estimates; a run a safety limit stops ends at that
    sample) and measured with the same :func:`~flexlab.analysis.step_metrics.tracking_metrics`.
    """
    ctrl = request.make_controller()
    found = _engine_for(request, ctrl)
    if found is None:
        return None
    engine, windows = found
    setpoint = np.asarray(ctrl.setpoint, dtype=float)
    n = windows.time.size
    if setpoint.size < n:  # the controller holds its last setpoint value
        setpoint = np.concatenate([setpoint, np.full(n - setpoint.size, setpoint[-1])])
    result = engine.run(ctrl.gain, setpoint=setpoint[:n], windows=windows, record=True)
    traj = result.trajectories
    describe = ctrl.describe()
    stages = []
    for i, (name, model) in enumerate(zip(request.names, request.models, strict=True)):
        readings = {pos: traj["positions"][:, j, i, 0] for j, pos in enumerate(ctrl.positions)}
        describe_i = {**describe, "zeroed_at_start": {p: float(readings[p][0])
                                                      for p in ctrl.zero_at_start}}
        stages.append(_engine_stage(request, name, model, readings, traj, i,
                                    int(result.stopped_at[i, 0]), ctrl, describe_i))
    return tuple(stages)


def _engine_stage(request, name, model, readings, traj, i, stop, ctrl, describe):
    """One plant's engine trajectories as the stage ``run_tracking`` would return."""
    setup, dt = request.setup, request.sample_time_s
    n = traj["voltage"].shape[0]
    signals = {**readings, "voltage": traj["voltage"][:, i, 0],
               "setpoint": traj["setpoint"].copy(),
               "voltage_demand": traj["voltage_demand"][:, i, 0]}
    for j, pos in enumerate(ctrl.positions):
        signals[f"{pos}_dot"] = traj["velocities"][:, j, i, 0]
    stop_reason = None
    if stop >= 0:  # the loop records the stopping sample's readings and 0 V, then ends
        n = stop + 1
        problem = setup.limits.violation({p: float(readings[p][stop]) for p in readings})
        stop_reason = f"stopped at t = {stop * dt:.3f} s: {problem}; output set to 0 V"
        signals = {k: np.array(v[:n], dtype=float) for k, v in signals.items()}
        for k in ("setpoint", "voltage_demand", *(f"{p}_dot" for p in ctrl.positions)):
            signals[k][stop] = math.nan
        signals["voltage"][stop] = 0.0
    rig = LinearModelRig(model, lab=request.lab_id, sample_time_s=dt,
                         max_voltage_V=request.max_voltage_V)
    meta = {"experiment": "closed_loop", "sample_time_s": dt, "duration_s": setup.duration_s,
            "rig": rig.provenance(), "stop_reason": stop_reason, "stage": name,
            "lab": request.lab_id, "controller": describe, "simulation_path": "compiled engine"}
    return stage_of_run(name, Run(np.arange(n) * dt, signals, meta), setup)


#: The exact simulation paths, fastest first (see the module doc).
PATHS: tuple[Callable[[SimulationRequest], tuple[TrackingStage, ...] | None], ...] = (
    engine_path, python_loop_path)


def _lab(lab):
    if isinstance(lab, str):
        from flexlab.labs.registry import load_lab

        return load_lab(lab)
    return lab


def lab_design_of(lab, design=None, *, params=None) -> LabDesign:
    """The :class:`LabDesign` that ``design`` stands for.

    Parameters
    ----------
    lab : Lab or str
        The lab.
    design : LabDesign, mapping, array_like or None
        A design (returned as is); knob values of the lab's design space (missing ones
        take their starting values); a state-feedback gain (the cart also takes
        ``[K, Ki]``), applied by the controller of the design space's starting values;
        or ``None``: the design space's starting values (the lab's ``default_design``
        for a lab without a design space).
    params : ParameterSet, optional
        The design model's parameters (default: the lab's nominal ones).

    Raises
    ------
    DesignError
        A bad knob value or gain (the lab's own message), or knob values for a lab
        without a design space.
    """
    if isinstance(design, LabDesign):
        return design
    lab = _lab(lab)
    params = params if params is not None else lab.nominal_parameters()
    if lab.design_space is None:
        if design is None:
            return lab.default_design(params)
        raise DesignError(f"{lab.id} has no design space: pass a LabDesign "
                          f"(lab.default_design(params))")
    space = lab.design_space()
    if design is None or isinstance(design, Mapping):
        return space.make(params, design or {})
    return space.make(params, {}, gain=np.asarray(design, dtype=float))


#: Small caches of what does not change while only the gain does: the setpoint samples
#: (the rate limiter is a Python loop) and the plant models.
_SETPOINTS: OrderedDict = OrderedDict()
_MODELS: OrderedDict = OrderedDict()
_KEPT = 32


def _cached(cache: OrderedDict, key, make):
    if key in cache:
        cache.move_to_end(key)
        return cache[key]
    value = cache[key] = make()
    while len(cache) > _KEPT:
        cache.popitem(last=False)
    return value


def _setpoint_samples(setup: TrackingSetup, sample_time_s: float) -> np.ndarray:
    def make():
        samples = np.asarray(setup.setpoint_samples(sample_time_s), dtype=float)
        samples.flags.writeable = False
        return samples

    try:
        return _cached(_SETPOINTS, (setup.setpoint, setup.duration_s, sample_time_s), make)
    except TypeError:  # an unhashable setpoint: no cache
        return make()


def _plant_models(lab, base, plants) -> tuple[tuple[str, ...], tuple[LinearModel, ...]]:
    names, models = [], []
    for i, plant in enumerate(plants):
        label = f"plant {i}"
        if isinstance(plant, tuple) and len(plant) == 2 and isinstance(plant[0], str):
            label, plant = plant
        params = plant if hasattr(plant, "replace") else base.replace(**dict(plant))
        key = (lab.id, tuple(sorted(params.as_dict().items())))
        names.append(label)
        models.append(_cached(_MODELS, key, lambda p=params: lab.linear_model(p)))
    return tuple(names), tuple(models)


def simulate_batch(lab, design=None, *, plants: Sequence[Any], params=None,
                   setup: TrackingSetup | None = None, sample_time_s: float = 1e-3,
                   max_voltage_V: float = 10.0, integral: bool = True
                   ) -> tuple[TrackingStage, ...]:
    """One design's tracking experiment on several plants (e.g. ``Ks`` +-20 %).

    Parameters
    ----------
    lab, design, params
        As :func:`lab_design_of`; the controller is designed once, on ``params``.
    plants : sequence
        Each a ``ParameterSet``, a mapping of parameter overrides of the design's
        parameters, or a ``(label, overrides)`` pair (the stage's name).
    setup : TrackingSetup, optional
        Default: the lab's (``config_type().tracking_setup()``).
    sample_time_s, max_voltage_V : float
        The loop's sample time and the amplifier's limit.
    integral : bool
        ``False`` drops a lab's integral action (its plain LQR stage).

    Returns
    -------
    tuple of TrackingStage
        One per plant, in order.

    Examples
    --------
    >>> stages = simulate_batch("rotary-flexible-link", {"q1": 400, "q2": 700, "q3": 3,
    ...                         "q4": 0.5}, plants=[("Ks -20 %", {"Ks": 0.896}),
    ...                                             ("Ks +20 %", {"Ks": 1.344})])
    >>> [s.name for s in stages]
    ['Ks -20 %', 'Ks +20 %']
    """
    lab = _lab(lab)
    d = lab_design_of(lab, design, params=params)
    setup = setup or lab.config_type().tracking_setup()
    if not sample_time_s > 0:
        raise DesignError(f"sample time must be positive; got {sample_time_s}")
    names, models = _plant_models(lab, d.parameters, plants)
    if not models:
        return ()
    samples = _setpoint_samples(setup, float(sample_time_s))

    def make_controller():
        return d.make_controller(samples, sample_time_s=sample_time_s,
                                 max_voltage_V=max_voltage_V, integral=integral)

    request = SimulationRequest(lab.id, models, names, make_controller, setup,
                                float(sample_time_s), float(max_voltage_V))
    for path in PATHS:
        stages = path(request)
        if stages is not None:
            return stages
    raise RuntimeError("no simulation path applied")  # pragma: no cover - the loop always does


def simulate(lab, design=None, *, params=None, setup: TrackingSetup | None = None,
             sample_time_s: float = 1e-3, max_voltage_V: float = 10.0, integral: bool = True,
             name: str = "simulation") -> TrackingStage:
    """A lab's tracking experiment with ``design``, simulated on its design model.

    The same stage as ``run_tracking(name, LinearModelRig(model), controller, setup)``
    with the lab's controller, from the fastest exact path (see the module doc).

    Parameters
    ----------
    lab : Lab or str
        The lab.
    design : LabDesign, mapping, array_like or None
        See :func:`lab_design_of`.
    params : ParameterSet, optional
        The design model's parameters, when ``design`` is not a ``LabDesign`` (default:
        nominal); the plant is the design's model.
    setup, sample_time_s, max_voltage_V, integral
        As :func:`simulate_batch`.
    name : str
        The stage's name.

    Returns
    -------
    TrackingStage
    """
    lab = _lab(lab)
    d = lab_design_of(lab, design, params=params)
    return simulate_batch(lab, d, plants=[(name, d.parameters)], setup=setup,
                          sample_time_s=sample_time_s, max_voltage_V=max_voltage_V,
                          integral=integral)[0]
