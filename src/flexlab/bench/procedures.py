"""A lab stage on any rig: ask the person, stream the samples, write the stage's files at once.

:func:`run_stage` is what a lab calls instead of
:func:`~flexlab.rigs.loop.run_experiment` for a stage a person must be ready for:

1. the :class:`~flexlab.bench.prompt.Step` is asked (Enter, or ``--yes``); on a HIL
   rig built with the same prompter the step is then pending and the rig does not ask
   again;
2. the samples stream to ``<out_dir>/<stage>.stream.csv`` while the stage runs
   (:class:`~flexlab.rigs.sink.StreamSink`), so a crash or a kill keeps them;
3. when the stage ends the run is written as ``<stage>.csv`` and ``<stage>.mat`` and
   the stream files are removed; a stage cut by a signal or a rig failure is written
   as ``<stage>.partial.csv`` (with its status JSON beside it) before the exception
   goes on.

The functions below are the workbooks' by-hand stages, each :func:`run_stage` with its
step and the experiment options the twins simulate and a real rig records.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from flexlab.bench import steps
from flexlab.bench.prompt import Prompter, Step
from flexlab.bench.session import LabBench, write_stage
from flexlab.control.state_feedback import OpenLoop
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import Controller, SafetyLimits
from flexlab.runs import Run

__all__ = ["joint_sweep_stage", "link_free_oscillation_stage", "linear_disturbance_stage",
           "linear_free_response_stage", "run_stage", "write_stage"]


def run_stage(rig: Rig, controller: Controller, *, stage: str, duration_s: float,
              step: Step | None = None, prompter: Prompter | None = None,
              out_dir: str | os.PathLike | None = None, experiment: str = "closed_loop",
              limits: SafetyLimits | None = None,
              prepare_options: Mapping[str, Any] | None = None,
              meta: Mapping[str, Any] | None = None, bench: LabBench | None = None) -> Run:
    """Ask, run (streaming to disk), and write one stage (see the module doc).

    Parameters
    ----------
    rig, controller, duration_s, experiment, limits, prepare_options, meta
        As for :func:`~flexlab.rigs.loop.run_experiment`.
    stage : str
        The stage's name (files and ``meta["stage"]``).
    step : Step, optional
        What the person is asked before the stage (needs ``prompter``).
    prompter : Prompter, optional
        Who is asked.
    out_dir : path-like, optional
        Where the stream and the stage's files go (nothing is written without it).
    bench : LabBench, optional
        Run the stage through this bench instead (its prompter and its files; then
        ``prompter`` and ``out_dir`` are not used).

    Raises
    ------
    ExperimentInterrupted, ExperimentFailed
        After the partial run was written (``<stage>.partial.csv``).
    """
    if bench is None:
        bench = (LabBench.writing_to(out_dir, prompter=prompter) if out_dir is not None
                 else LabBench(prompter=prompter))
    return bench.run(rig, controller, stage=stage, duration_s=duration_s, step=step,
                     experiment=experiment, limits=limits, prepare_options=prepare_options,
                     meta=meta)


def _zeros(rig: Rig, duration_s: float) -> OpenLoop:
    return OpenLoop(np.zeros(int(round(duration_s / rig.sample_time_s))))


def link_free_oscillation_stage(rig: Rig, *, location: str = "tip", duration_s: float = 5.0,
                                prompter: Prompter | None = None,
                                out_dir: str | os.PathLike | None = None,
                                limits: SafetyLimits | None = None,
                                stage: str | None = None) -> Run:
    """Workbook 000 / lab 003: the servo held, the link pushed at ``location`` and let go."""
    return run_stage(rig, _zeros(rig, duration_s), stage=stage or f"free_oscillation_{location}",
                     duration_s=duration_s, step=steps.link_free_oscillation(location),
                     prompter=prompter, out_dir=out_dir, experiment="free_oscillation",
                     limits=limits, prepare_options={"location": location},
                     meta={"location": location})


def joint_sweep_stage(rig: Rig, tracker: Controller, *, duration_s: float,
                      prompter: Prompter | None = None, out_dir: str | os.PathLike | None = None,
                      limits: SafetyLimits | None = None,
                      meta: Mapping[str, Any] | None = None) -> Run:
    """Workbook 001: the servo tracks a sine sweep (``tracker``) while the arm swings."""
    return run_stage(rig, tracker, stage="sine_sweep", duration_s=duration_s,
                     step=steps.joint_sweep(duration_s), prompter=prompter, out_dir=out_dir,
                     experiment="sine_sweep", limits=limits, meta=meta)


def linear_free_response_stage(rig: Rig, *, compression_mm: float = 25.0,
                               duration_s: float = 8.0, prompter: Prompter | None = None,
                               out_dir: str | os.PathLike | None = None,
                               limits: SafetyLimits | None = None) -> Run:
    """Lab 004 sec. 7.2: the IP02 cart clamped, the spring compressed by hand and released."""
    return run_stage(rig, _zeros(rig, duration_s), stage="free_oscillation",
                     duration_s=duration_s, step=steps.linear_free_response(compression_mm),
                     prompter=prompter, out_dir=out_dir, experiment="free_oscillation",
                     limits=limits, prepare_options={"initial_x2_m": -compression_mm / 1e3})


def linear_disturbance_stage(rig: Rig, controller: Controller, *, stage: str, duration_s: float,
                             force_N: float = 2.0, at_s: float = 0.5, width_s: float = 0.2,
                             prompter: Prompter | None = None,
                             out_dir: str | os.PathLike | None = None,
                             limits: SafetyLimits | None = None) -> Run:
    """Lab 004 in-lab step 21: under control, a push on the load cart with a finger."""
    return run_stage(rig, controller, stage=stage, duration_s=duration_s,
                     step=steps.linear_disturbance(force_N, at_s, width_s), prompter=prompter,
                     out_dir=out_dir, limits=limits,
                     prepare_options={"disturbance_N": force_N, "disturbance_start_s": at_s,
                                      "disturbance_width_s": width_s})
