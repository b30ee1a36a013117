"""A finished run's :class:`~flexlab.labs.base.LabResult` again, from its results folder.

``flexlab report DIR`` rebuilds a report without running anything: results.json holds
every number the report prints, and ``data/`` every recorded run with its provenance
(:func:`flexlab.report.rebuild.load_results_folder`).  What the figures draw besides
the runs -- an identification's peaks and spectrum, the frequency analysis, the design
study's simulated responses -- is computed again here, by analysis only: the lab's
identification functions on the recorded runs, and the design study's designs
simulated on the recorded model (simulation is deterministic, so they are the runs of
the original build).  The result's :attr:`~flexlab.labs.base.LabResult.results` are the
recorded ones.

Each lab's ``Lab.rehydrate`` calls one function of this module: :func:`link`,
:func:`joint`, :func:`cart`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlab.errors import DataError
from flexlab.labs.base import Lab, LabResult
from flexlab.labs.parts import IdentificationPart
from flexlab.runs import Run
from flexlab.tracking import TrackingStage, stage_of_run

__all__ = ["cart", "config_of", "joint", "link", "parameters_of"]


def parameters_of(lab: Lab, results: Mapping[str, Any]):
    """The parameters the run's model used (results.json's ``parameters.used``)."""
    used = {k: float(v) for k, v in results["parameters"]["used"].items()
            if isinstance(v, (int, float)) and not isinstance(v, bool)}
    return lab.nominal_parameters().replace(source="results.json", **used)


def _option(value: Any) -> Any:
    if isinstance(value, list):
        if value and all(isinstance(v, list) and len(v) == 2 for v in value):
            return tuple(complex(a, b) for a, b in value)  # poles written as [re, im]
        return tuple(_option(v) for v in value)
    return value


def config_of(lab: Lab, results: Mapping[str, Any]):
    """The run's configuration from results.json's ``config`` and ``overrides``."""
    fields = set(lab.config_fields())
    options = {k: _option(v) for k, v in results.get("config", {}).items() if k in fields}
    try:
        return lab.make_config(**options, overrides=dict(results.get("overrides", {})))
    except (TypeError, ValueError) as exc:
        raise DataError(f"results.json's config does not make a {lab.id} configuration: "
                        f"{exc}") from None


def _run(runs: Mapping[str, Run], name: str) -> Run:
    try:
        return runs[name]
    except KeyError:
        raise DataError(f"the results folder has no data/{name}.csv, which the report "
                        "draws") from None


def _stages(results, runs, setup) -> dict[str, TrackingStage]:
    """The tracking stages of results.json's ``summary``, measured again on their runs."""
    return {name: stage_of_run(name, _run(runs, name), setup)
            for name in results.get("summary", {}) if name in runs}


def _result(lab, results, runs, *, params, config, parts, stages, extras=None) -> LabResult:
    # a stage's run carries the setup's derived signals (the cart's dx), which a rig's
    # data file, written as the run ended, does not
    runs = {**runs, **{name: stage.run for name, stage in stages.items()}}
    return LabResult(lab=lab, config=config, rig=dict(results.get("rig", {})),
                     nominal=lab.nominal_parameters(), parameters=params,
                     model=lab.linear_model(params), parts=parts, stages=stages, runs=dict(runs),
                     extras=extras or {}, recorded=results)


def _study(lab, params, results, stages, setup) -> dict[str, Any]:
    from flexlab.labs.design_study import rehydrate_study

    if "design_study" not in results:
        return {}
    return {"design_study": rehydrate_study(lab, params, results["design_study"], setup=setup)}


def link(lab: Lab, results: Mapping[str, Any], runs: Mapping[str, Run]) -> LabResult:
    """The rotary flexible link's result: the vibration analysis's typed parts again."""
    from flexlab.analysis.frequency import analyze_state_feedback
    from flexlab.control.state_feedback import partial_state_gain
    from flexlab.identify.repeated import identify_repeated
    from flexlab.identify.spectrum import amplitude_spectrum
    from flexlab.labs import link_vibration as vib
    from flexlab.labs import link_vibration_results as vr
    from flexlab.signals import Chirp

    params, config = parameters_of(lab, results), config_of(lab, results)
    setup = config.tracking_setup()
    stages = _stages(results, runs, setup)
    parts = _study(lab, params, results, stages, setup)
    extras: dict[str, Any] = {}
    if "modes" in results and "chirp" in runs:
        model = lab.linear_model(params)
        locs = [k[len("free_oscillation_"):] for k in runs if k.startswith("free_oscillation_")]
        free_runs = {loc: runs[f"free_oscillation_{loc}"] for loc in locs}
        repeated = None
        if free_runs and "error" not in results["repeated_free_oscillation"]:
            repeated = identify_repeated([(r.time, r["alpha"]) for r in free_runs.values()],
                                         inertia=params.Jl, labels=tuple(locs))
        ch = results["modes"]["chirp"]
        spectrum = amplitude_spectrum(runs["chirp"].time, runs["chirp"]["alpha"])
        chirp = vr.ChirpResult(runs["chirp"], spectrum, vib.dominant_peaks(
            spectrum, count=2, max_frequency_Hz=ch["stop_Hz"]), Chirp(
            amplitude=ch["amplitude_V"], start_Hz=ch["start_Hz"], stop_Hz=ch["stop_Hz"],
            duration_s=ch["duration_s"]))
        gain = np.asarray(results["design"]["K"], dtype=float)
        shapes = tuple(_mode_shape(d, runs.get(f"mode_shape_{d['mode']}"))
                       for d in results["modes"]["mode_shapes"])
        sims = {k: vr.SimulationComparison(runs[k], runs[f"simulation_from_measured_{k}"])
                for k in ("full_state", "partial_state")
                if f"simulation_from_measured_{k}" in runs and k in runs}
        extras = {
            "repeated_free_oscillation": vr.RepeatedResult(repeated, free_runs),
            "modes": vr.ModesResult(vib.beam_theory(n_modes=3), results["modes"].get("twin"),
                                    chirp, shapes),
            "frequency_analysis": {
                "full_state": analyze_state_feedback(model, gain, label="full-state"),
                "partial_state": analyze_state_feedback(model, partial_state_gain(gain),
                                                        label="partial-state")},
            "simulation_vs_experiment": sims}
    return _result(lab, results, runs, params=params, config=config, parts=parts,
                   stages=stages, extras=extras)


def _mode_shape(d: Mapping[str, Any], run: Run | None):
    """A mode shape from results.json (sampled at 41 points there)."""
    from flexlab.labs.link_vibration_results import ModeShape

    seen = d.get("seen_shape")
    return ModeShape(
        d["mode"], d["drive_frequency_rad_s"], d["amplitude_V"], np.asarray(d["x_over_L"]),
        np.asarray(d["measured_shape"]), np.asarray(d["theory_shape"]),
        tuple(d["measured_nodes_x_over_L"]), tuple(d["theory_nodes_x_over_L"]),
        d["hub_amplitude_deg"], run, None if seen is None else np.asarray(seen),
        tuple(d.get("seen_nodes_x_over_L", ())), d.get("basis", "twin"),
        dict(d.get("response") or {}), d.get("beta_L"))


def joint(lab: Lab, results: Mapping[str, Any], runs: Mapping[str, Run]) -> LabResult:
    """The rotary flexible joint's result: the sweep's spectrum identified again."""
    from flexlab.identify.sweep import identify_sweep

    params, config = parameters_of(lab, results), config_of(lab, results)
    setup = config.tracking_setup()
    sweep = _run(runs, "sine_sweep")
    band = (0.5 * config.sweep_start_Hz, 1.5 * config.sweep_stop_Hz)
    inertia = float(results["identification"].get("inertia_kg_m2", params.Jarm))
    if not math.isfinite(inertia):
        inertia = params.Jarm
    ident = identify_sweep(sweep.time, sweep["alpha"], inertia=inertia, band_Hz=band)
    stages = _stages(results, runs, setup)
    parts = {"identification": IdentificationPart(ident, sweep, True),
             **_study(lab, params, results, stages, setup)}
    return _result(lab, results, runs, params=params, config=config, parts=parts,
                   stages=stages)


def cart(lab: Lab, results: Mapping[str, Any], runs: Mapping[str, Run]) -> LabResult:
    """The linear flexible joint's result (its figures draw the runs and the study)."""
    params, config = parameters_of(lab, results), config_of(lab, results)
    setup = config.tracking_setup()
    stages = _stages(results, runs, setup)
    return _result(lab, results, runs, params=params, config=config,
                   parts=_study(lab, params, results, stages, setup), stages=stages)
