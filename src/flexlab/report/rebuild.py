"""Rebuild a report from a results folder, without running any experiment again.

What is read from the folder (as :func:`~flexlab.report.outputs.write_lab_outputs`
writes it):

* ``results.json`` — the lab id, the parameters used, the model, the design, every
  number the tables show;
* ``data/NAME.csv`` — every run (SI units, 10 significant digits);
* ``data/runs.json`` — each run's provenance (rig kind, controller, zeroing, offsets),
  which the figures use (a simulated run is drawn dashed, a gauge offset is removed).

The objects the report's figures draw besides the runs (the identification's peaks
and spectra, the frequency analysis) are recomputed from these by the lab's own
analysis functions — analysis only: nothing is run on a rig or a model. The new
``report.html`` (``report.pdf``) and ``figures/`` replace the old ones (an old
``report.pdf`` is removed when no new one is asked for, as it would no longer match);
results.json and data/ are not touched.

Examples
--------
>>> rebuild_report("lab-out", options=ReportOptions(pdf=True))  # doctest: +SKIP
{'report': PosixPath('lab-out/report.html'), 'pdf': PosixPath('lab-out/report.pdf'), ...}
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.errors import DataError
from flexlab.report.meta import ReportOptions
from flexlab.runs import Run


@dataclass(frozen=True, eq=False)
class ResultsFolder:
    """What a results folder holds: ``results`` (results.json) and the runs with their
    provenance."""

    path: Path
    results: dict[str, Any]
    runs: dict[str, Run]

    @property
    def lab(self) -> str:
        """The lab id the results are of."""
        return str(self.results.get("lab"))


def load_results_folder(path: str | os.PathLike) -> ResultsFolder:
    """Read ``results.json``, ``data/*.csv`` and ``data/runs.json`` of a results folder.

    Raises
    ------
    DataError
        The folder is missing, holds no results.json, or a run listed in runs.json
        has no CSV.
    """
    from flexlab.datafiles import read_run

    p = Path(path)
    if not p.is_dir():
        raise DataError(f"results folder {p} does not exist")
    rj = p / "results.json"
    if not rj.is_file():
        raise DataError(f"{p} is not a flexlab results folder: it has no results.json")
    try:
        results = json.loads(rj.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read {rj}: {exc}") from None
    if not isinstance(results, dict) or "lab" not in results:
        raise DataError(f"{rj} names no lab; it was not written by 'flexlab run'")
    meta_file = p / "data" / "runs.json"
    metas = json.loads(meta_file.read_text(encoding="utf-8")) if meta_file.is_file() else None
    names = list(metas) if metas is not None else sorted(
        f.stem for f in (p / "data").glob("*.csv"))
    runs = {}
    for name in names:
        csv = p / "data" / f"{name}.csv"
        if not csv.is_file():
            raise DataError(f"{p}: data/runs.json lists run {name!r} but data/{name}.csv is "
                            "missing")
        run = read_run(csv)
        meta = dict(metas.get(name, {})) if metas is not None else {}
        runs[name] = Run(run.time, run.signals, meta)
    return ResultsFolder(path=p, results=results, runs=runs)


# --- the objects each lab's report draws, recomputed from the folder --------------------------
def _params(lab_module, results: Mapping[str, Any]):
    used = {k: float(v) for k, v in results["parameters"]["used"].items()
            if isinstance(v, (int, float))}
    return lab_module.nominal_parameters().replace(source="results.json", **used)


def _link(folder: ResultsFolder):
    from flexlab.analysis.frequency import analyze_state_feedback
    from flexlab.control.state_feedback import partial_state_gain
    from flexlab.identify.free_oscillation import identify_free_oscillation
    from flexlab.identify.repeated import identify_repeated
    from flexlab.identify.spectrum import amplitude_spectrum
    from flexlab.labs import link_vibration as vib
    from flexlab.labs import rotary_flexible_link as lab
    from flexlab.signals import Chirp

    r, runs = folder.results, folder.runs
    params = _params(lab, r)
    model = lab.linear_model(params)
    free = runs["free_oscillation"]
    ident = identify_free_oscillation(free.time, free["alpha"], inertia=params.Jl)
    vibration = None
    if "modes" in r and "chirp" in runs:
        locs = [k[len("free_oscillation_"):] for k in runs if k.startswith("free_oscillation_")]
        free_runs = {loc: runs[f"free_oscillation_{loc}"] for loc in locs}
        repeated = (identify_repeated([(x.time, x["alpha"]) for x in free_runs.values()],
                                      inertia=params.Jl, labels=tuple(locs))
                    if free_runs and "error" not in r["repeated_free_oscillation"] else None)
        ch = r["modes"]["chirp"]
        chirp_run = runs["chirp"]
        spectrum = amplitude_spectrum(chirp_run.time, chirp_run["alpha"])
        chirp = vib.ChirpResult(chirp_run, spectrum, vib.dominant_peaks(
            spectrum, count=2, max_frequency_Hz=ch["stop_Hz"]), Chirp(
            amplitude=ch["amplitude_V"], start_Hz=ch["start_Hz"], stop_Hz=ch["stop_Hz"],
            duration_s=ch["duration_s"]))
        gain = np.asarray(r["design"]["K"], dtype=float)
        frequency = {"full_state": analyze_state_feedback(model, gain, label="full-state"),
                     "partial_state": analyze_state_feedback(model, partial_state_gain(gain),
                                                             label="partial-state")}
        shapes = [_mode_shape(vib, d, runs.get(f"mode_shape_{d['mode']}"))
                  for d in r["modes"]["mode_shapes"]]
        sims = {k: runs[f"simulation_from_measured_{k}"] for k in ("full_state", "partial_state")
                if f"simulation_from_measured_{k}" in runs}
        vibration = vib.VibrationResult(repeated, chirp, shapes, frequency, sims, free_runs)
    return lab.LabResult(results=r, runs=runs, parameters=params, model=model, design=None,
                         stages={}, identification=ident, vibration=vibration)


def _mode_shape(vib, d: Mapping[str, Any], run: Run | None):
    """A mode shape from results.json (sampled at 41 points there)."""
    seen = d.get("seen_shape")
    return vib.ModeShape(
        d["mode"], d["drive_frequency_rad_s"], d["amplitude_V"], np.asarray(d["x_over_L"]),
        np.asarray(d["measured_shape"]), np.asarray(d["theory_shape"]),
        tuple(d["measured_nodes_x_over_L"]), tuple(d["theory_nodes_x_over_L"]),
        d["hub_amplitude_deg"], run, None if seen is None else np.asarray(seen),
        tuple(d.get("seen_nodes_x_over_L", ())), d.get("basis", "twin"),
        dict(d.get("response") or {}), d.get("beta_L"))


def _joint(folder: ResultsFolder):
    from flexlab.identify.sweep import identify_sweep
    from flexlab.labs import rotary_flexible_joint as lab

    r, runs = folder.results, folder.runs
    params = _params(lab, r)
    cfg = r["config"]
    sweep = runs["sine_sweep"]
    band = (0.5 * cfg["sweep_start_Hz"], 1.5 * cfg["sweep_stop_Hz"])
    ident = identify_sweep(sweep.time, sweep["alpha"], inertia=params.Jarm, band_Hz=band)
    return lab.LabResult(results=r, runs=runs, parameters=params, model=lab.linear_model(params),
                         design=None, stages={}, identification=ident)


def _linear(folder: ResultsFolder):
    from flexlab.labs import linear_flexible_joint as lab

    r, runs = folder.results, folder.runs
    params = _params(lab, r)
    return lab.LabResult(results=r, runs=runs, parameters=params, model=lab.linear_model(params),
                         design=None, lqi_design=None, stages={},
                         identification=r["identification"])


#: How each lab's report inputs are recomputed from a results folder.
REHYDRATORS: dict[str, Callable[[ResultsFolder], Any]] = {
    "rotary-flexible-link": _link, "rotary-flexible-joint": _joint,
    "linear-flexible-joint": _linear}


def lab_result_from_folder(folder: ResultsFolder):
    """The lab result the report builder takes, recomputed from ``folder``."""
    try:
        rehydrate = REHYDRATORS[folder.lab]
    except KeyError:
        raise DataError(f"{folder.path}/results.json is of lab {folder.lab!r}, which has no "
                        f"report builder; labs: {', '.join(REHYDRATORS)}") from None
    return rehydrate(folder)


def rebuild_report(path: str | os.PathLike, *, options: ReportOptions | None = None,
                   lab_title: str | None = None) -> dict[str, Path]:
    """Write a new ``report.html`` (and ``report.pdf``) and ``figures/`` into ``path``.

    Parameters
    ----------
    path : path-like
        A folder written by ``flexlab run``.
    options : ReportOptions, optional
        Title block, ``hide_truth``, ``pdf``.
    lab_title : str, optional
        The report's title (default: the lab's title in the registry).

    Returns
    -------
    dict
        Paths of ``report``, ``figures`` (and ``pdf``).
    """
    from flexlab.labs.registry import get_lab
    from flexlab.report.lab_report import build_report
    from flexlab.report.outputs import write_report_files

    options = options or ReportOptions()
    if options.pdf:
        from flexlab.report.pdf import check_pdf_available

        check_pdf_available()
    folder = load_results_folder(path)
    result = lab_result_from_folder(folder)
    title = lab_title or get_lab(folder.lab).title
    tmp = Path(tempfile.mkdtemp(prefix=".report.", suffix=".part", dir=folder.path))
    try:
        (tmp / "figures").mkdir()
        rep = build_report(result, lab_title=title, figures_dir=tmp / "figures",
                           options=options)
        write_report_files(rep.to_html(), tmp, pdf=options.pdf)
        old = folder.path / "figures"
        if old.exists():
            shutil.rmtree(old)
        os.replace(tmp / "figures", old)
        os.replace(tmp / "report.html", folder.path / "report.html")
        if options.pdf:
            os.replace(tmp / "report.pdf", folder.path / "report.pdf")
        else:  # a PDF of the old report would no longer match report.html
            (folder.path / "report.pdf").unlink(missing_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out = {"report": folder.path / "report.html", "figures": folder.path / "figures"}
    if options.pdf:
        out["pdf"] = folder.path / "report.pdf"
    return out
