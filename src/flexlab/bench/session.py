"""What a lab's procedure needs from the bench: the person, the disk, and the stage that is on.

A lab's procedure runs every experiment of its rig through one :class:`LabBench`
(``Lab.run(config, bench=...)``; without one, a bench that asks nothing and writes
nothing):

* **the person**: before a stage that moves the motor or needs a hand, the stage's
  :class:`~flexlab.bench.prompt.Step` is asked through the bench's prompter.  Without a
  prompter (the virtual rig) nothing is asked.  A HIL rig made with the same prompter
  sees the step pending and does not ask again; for a stage given no step it asks its
  own default one (:func:`flexlab.bench.steps.default_step`);
* **the disk**: on a rig with a real clock the samples stream to disk while the stage
  runs (``stream(stage) -> path`` for a :class:`~flexlab.rigs.sink.StreamSink`); the
  moment a stage ends its run goes to ``on_stage(name, run)`` (the command line writes
  it into the output folder's ``data/``); a stage cut short by a signal or a rig
  failure goes to ``on_partial(name, run)`` before the exception goes on;
* **the record**: :attr:`LabBench.completed` (the stages kept, in order) and
  :attr:`LabBench.cut` (the stage cut short, why, and how many samples it kept).

A stop that is the rig's own failure (a missed deadline, the watchdog, the board's
sample buffer: ``meta["rig_fault"]``) ends the lab: :meth:`LabBench.run` raises
:class:`~flexlab.rigs.loop.ExperimentFailed` with the partial run, since the rest of
the lab would run on a bench that cannot keep time.  A soft limit does not: the stage
is kept with its stop reason and the lab judges it (a tracking stage stopped by a
limit fails its specifications).

Examples
--------
>>> import numpy as np
>>> from flexlab.control import OpenLoop
>>> from flexlab.rigs.model_rig import LinearModelRig
>>> from flexlab.labs import load_lab
>>> lab = load_lab("rotary-flexible-joint")
>>> rig = LinearModelRig(lab.linear_model(lab.nominal_parameters()), lab=lab.id)
>>> kept = []
>>> bench = LabBench(on_stage=lambda name, run: kept.append((name, run.time.size)))
>>> _ = bench.run(rig, OpenLoop(np.zeros(100)), stage="rest", duration_s=0.1,
...               experiment="open_loop")
>>> kept, bench.completed, bench.cut
([('rest', 100)], ['rest'], None)
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from flexlab.bench.prompt import Prompter, Step
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import (
    Controller,
    ExperimentFailed,
    ExperimentInterrupted,
    SafetyLimits,
    run_experiment,
)
from flexlab.rigs.sink import StreamSink
from flexlab.runs import Run

__all__ = ["LabBench", "write_stage"]

StageCallback = Callable[[str, Run], Any]


def write_stage(run: Run, out_dir: str | os.PathLike, stage: str, *,
                partial: bool = False) -> dict[str, Path]:
    """Write a stage's run as ``<stage>.csv`` and ``.mat`` (or ``<stage>.partial.csv``).

    A partial run gets ``<stage>.partial.json`` beside it: the stage, the experiment,
    why it stopped and the sample time.

    Returns
    -------
    dict
        The files written, by kind.
    """
    folder = Path(out_dir)
    if partial:
        paths = {"csv": run.to_csv(folder / f"{stage}.partial.csv")}
        status = folder / f"{stage}.partial.json"
        status.write_text(json.dumps({k: run.meta.get(k) for k in
                                      ("stage", "experiment", "stop_reason", "sample_time_s")},
                                     default=str, indent=1))
        paths["json"] = status
        return paths
    return {"csv": run.to_csv(folder / f"{stage}.csv"), "mat": run.to_mat(folder / f"{stage}.mat")}


class LabBench:
    """The person, the disk and the record of one lab run (see the module doc).

    Parameters
    ----------
    prompter : Prompter, optional
        Who is asked before each stage (``None``: nobody, as on the virtual rig).
    on_stage : callable, optional
        ``(name, run)``, called the moment a stage ends (write it).
    on_partial : callable, optional
        ``(name, run)``, called with the samples of a stage cut short.
    stream : callable, optional
        ``stage -> path`` of the CSV the samples stream to during the stage.
    stream_all : bool
        Stream every rig's stages, not only those of a rig with a real clock (the
        virtual twins run compiled, in a fraction of a second, when nothing streams).
    """

    def __init__(self, *, prompter: Prompter | None = None, on_stage: StageCallback | None = None,
                 on_partial: StageCallback | None = None,
                 stream: Callable[[str], str | os.PathLike] | None = None,
                 stream_all: bool = False) -> None:
        self.prompter = prompter
        self.on_stage = on_stage
        self.on_partial = on_partial
        self.stream = stream
        self.stream_all = bool(stream_all)
        #: The stages kept so far, in order.
        self.completed: list[str] = []
        #: The stage cut short (``stage``, ``reason``, ``samples``), or ``None``.
        self.cut: dict[str, Any] | None = None
        #: The stage running now (or last started).
        self.current: str | None = None
        self._sinks: dict[str, StreamSink] = {}

    @classmethod
    def writing_to(cls, out_dir: str | os.PathLike, *,
                   prompter: Prompter | None = None) -> LabBench:
        """A bench that streams and writes every stage into the plain folder ``out_dir``.

        Each stage becomes ``<stage>.csv`` and ``.mat`` (its files listed in
        ``run.meta["files"]``), a cut one ``<stage>.partial.csv``, and the samples stream
        to ``<stage>.stream.csv`` meanwhile (removed once the stage's files are written).
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)

        def keep(name: str, run: Run) -> None:
            run.meta["files"] = {k: str(v) for k, v in write_stage(run, folder, name).items()}

        return cls(prompter=prompter, on_stage=keep,
                   on_partial=lambda name, run: write_stage(run, folder, name, partial=True),
                   stream=lambda name: folder / f"{name}.stream.csv", stream_all=True)

    # --- the person -----------------------------------------------------------------------
    @property
    def has_person(self) -> bool:
        """Whether someone can be asked (a prompter was given)."""
        return self.prompter is not None

    def ask(self, step: Step) -> None:
        """Ask ``step`` (nothing without a prompter)."""
        if self.prompter is not None:
            self.prompter.ask(step)

    # --- stages ---------------------------------------------------------------------------
    def run(self, rig: Rig, controller: Controller, *, stage: str, duration_s: float,
            step: Step | None = None, experiment: str = "closed_loop",
            limits: SafetyLimits | None = None,
            prepare_options: Mapping[str, Any] | None = None,
            meta: Mapping[str, Any] | None = None, keep: bool = True) -> Run:
        """Ask, run (streaming on a real clock) and keep one stage.

        Parameters
        ----------
        rig, controller, duration_s, experiment, limits, prepare_options, meta
            As for :func:`~flexlab.rigs.loop.run_experiment`.
        stage : str
            The stage's name (``meta["stage"]``, its files).
        step : Step, optional
            What the person is asked first.
        keep : bool
            Hand the run to ``on_stage`` at once (``False``: the procedure adds to it
            first and calls :meth:`keep` itself).

        Raises
        ------
        ExperimentInterrupted
            A stop signal; the partial run went to ``on_partial``.
        ExperimentFailed
            The rig failed, or stopped the stage for its own failure
            (``meta["rig_fault"]``); the partial run went to ``on_partial``.
        """
        self.current = stage
        if step is not None:
            self.ask(step)
        info: dict[str, Any] = {"stage": stage, **(meta or {})}
        if step is not None and self.prompter is not None and self.prompter.log:
            info["asked"] = self.prompter.log[-1]
        sink = None
        if self.stream is not None and (self.stream_all
                                        or getattr(rig, "clock_s", None) is not None):
            sink = StreamSink(self.stream(stage))
        try:
            run = run_experiment(rig, controller, duration_s=duration_s, experiment=experiment,
                                 limits=limits, prepare_options=prepare_options, meta=info,
                                 sink=sink)
        except (ExperimentInterrupted, ExperimentFailed) as exc:
            self._record_cut(stage, exc.run, str(exc))
            raise
        if run.meta.get("rig_fault"):
            reason = run.meta.get("stop_reason") or "stopped by the rig"
            self._record_cut(stage, run, reason)
            raise ExperimentFailed(f"the stage {stage!r} {reason}", run)
        if sink is not None:
            self._sinks[stage] = sink
        if keep:
            self.keep(stage, run)
        return run

    def keep(self, name: str, run: Run) -> Run:
        """A stage's final run: hand it to ``on_stage``, then drop its stream file."""
        if self.on_stage is not None:
            self.on_stage(name, run)
        self.completed.append(name)
        sink = self._sinks.pop(name, None)
        if sink is not None and "stream_error" not in run.meta:
            sink.discard()
        return run

    def record(self) -> dict[str, Any]:
        """``completed`` and ``cut``, as plain data."""
        return {"completed": list(self.completed), "cut": None if self.cut is None
                else dict(self.cut)}

    def _record_cut(self, stage: str, run: Run, reason: str) -> None:
        t = run.time
        self.cut = {"stage": stage, "reason": run.meta.get("stop_reason") or reason,
                    "samples": int(t.size),
                    "recorded_s": float(t[-1] + run.meta.get("sample_time_s", 0.0))
                    if t.size else 0.0}
        if self.on_partial is None:
            return
        try:
            self.on_partial(stage, run)
        except Exception as exc:  # the stop matters more than its copy on disk
            self.cut["partial_error"] = str(exc)
