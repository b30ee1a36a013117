"""The lab contract: what every lab provides, as one object the registry hands out.

A lab is a workbook's procedure as code.  The CLI, the report writer and the tuner never
import a lab module by name or compare lab ids: they ask the registry
(:mod:`flexlab.labs.registry`) for a :class:`Lab` and use its fields.  Adding a lab is
writing its modules (parameters, plant, twin, procedure, report) and one registry line;
``tests/labs/test_contract.py`` then checks it mechanically like every other lab.

The pieces:

* :class:`Lab` -- the contract: identity, configuration type, parameters, model,
  rigs, procedure, summary, report, and optional capabilities;
* :class:`LabConfig` -- the options every lab's configuration has (``seed``,
  ``overrides``); each lab extends it with its own keyword-only fields;
* :class:`LabResult` -- what a procedure returns: typed parts kept until they are
  written (:meth:`LabResult.to_dict`, then :func:`flexlab.jsonio.json_ready` once);
* :class:`OscillatingBody` -- what oscillates in a lab's identification experiment;
* :func:`quanser_rig_factory` -- the ``real_rig_factory`` of a lab whose bench is a
  Quanser HIL board (:mod:`flexlab.rigs.hil`, one driver for every lab).
"""

from __future__ import annotations

import dataclasses
import platform
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.errors import ParameterError
from flexlab.jsonio import to_plain
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.rigs.base import Rig
from flexlab.runs import Run
from flexlab.tracking import TrackingStage

__all__ = ["Lab", "LabConfig", "LabResult", "OscillatingBody", "quanser_rig_factory"]


@dataclass(frozen=True)
class OscillatingBody:
    """What oscillates in a lab's identification experiment.

    Attributes
    ----------
    value : float
        Its inertia (kg*m^2, rotary) or mass (kg, translational).
    kind : {"rotary", "translational"}
        Which formulas apply (``K = J wn^2`` or ``K = m wn^2``).
    description : str
        Where the value comes from, for people.

    Examples
    --------
    >>> OscillatingBody(0.915, "translational", "Mc2").unit
    'kg'
    """

    value: float
    kind: str
    description: str

    def __post_init__(self) -> None:
        if self.kind not in ("rotary", "translational"):
            raise ValueError(f"kind must be 'rotary' or 'translational'; got {self.kind!r}")

    @property
    def unit(self) -> str:
        """``kg*m^2`` for an inertia, ``kg`` for a mass."""
        return "kg*m^2" if self.kind == "rotary" else "kg"


@dataclass(frozen=True, kw_only=True)
class LabConfig:
    """The options every lab run has (keyword-only; a lab adds its own fields).

    Attributes
    ----------
    seed : int
        Seed of the virtual rig's true parameters and noise.
    overrides : mapping
        Parameter values set by the user (``--set``); a user-set value replaces an
        identified one.
    """

    seed: int = 0
    overrides: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as results.json records it (the overrides have their own key)."""
        return {f.name: _plain_option(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.name != "overrides"}


def _plain_option(v: Any) -> Any:
    if isinstance(v, complex):
        return [v.real, v.imag]
    if isinstance(v, tuple):
        return [_plain_option(x) for x in v]
    return v


@dataclass(frozen=True)
class Lab:
    """The contract every lab fulfils (see the module doc).

    Attributes
    ----------
    id, title, plant, workbook : str
        Identity, as ``flexlab labs`` lists it.
    config_type : type
        The lab's :class:`LabConfig` subclass.
    design_method : str
        How the lab designs its gain (``"LQR"``, ``"pole placement"``, ``"LQR and LQI"``).
    nominal_parameters : callable
        ``() -> ParameterSet``: the catalog values of the design model.
    linear_model : callable
        ``(params) -> LinearModel``: the voltage-input lumped model.
    oscillating_body : callable
        ``(params) -> OscillatingBody``: what the identification experiment swings.
    make_virtual_rig : callable
        ``(seed, sample_time_s=1e-3, *, true_parameters=None) -> Rig``: the digital twin.
    real_rig_factory : callable
        ``(wiring=None, *, prompter=None) -> (() -> Rig)``: the real rig's factory, after
        checking the SDK is there and reading the wiring file (default: the lab's
        default wiring); the rig asks ``prompter`` before every experiment.  Raises a
        one-line error for a missing SDK or a bad wiring file, before any experiment.
    procedure : callable
        ``(config=, rig_factory=, progress=, bench=) -> LabResult``: the whole lab.  Every
        experiment on the rig goes through ``bench`` (a
        :class:`~flexlab.bench.session.LabBench`: the person asked before each stage that
        moves the motor or needs a hand, each stage handed over as it ends, the samples
        streamed on a real clock); ``None`` asks nothing and writes nothing.
    check_config : callable
        ``(config) -> None``: refuses bad options before any experiment runs.
    summary_lines : callable
        ``(results) -> list[str]``: a few terminal lines from the JSON-ready results.
    build_report : callable
        ``(result, *, figures_dir) -> Report``: the report with its figures written.
    default_design : callable
        ``(params) -> LabDesign``: the design the procedure makes on a model with
        ``params``, and the lab's runtime controller for it (no experiment).
    runtime_controller : callable
        ``(gain, setpoint, *, sample_time_s, max_voltage_V=10, partial=False,
        integral_gain=0.0) -> controller``: the controller the lab runs on its rigs for a
        gain (its velocity estimates, zeroing and integral action).
    draw_twin_parameters : callable
        ``(seed) -> parameters``: the true parameters of the twin unit of ``seed`` (what
        ``make_virtual_rig(seed, true_parameters=...)`` takes).
    reference_states : tuple of str
        The states the setpoint enters (``x_d = r * sum(e_i)``).
    tuning_problem : callable, optional
        ``(params, **options) -> TuningProblem``: makes ``flexlab tune`` work for the lab;
        its keyword options (``integral``, ``zeta``, ``wn``, ``extra_poles``,
        ``scale_extra_poles``) are the ``tune`` flags the lab takes.
    simulate_design : callable, optional
        ``(params, gain) -> dict``: metrics of the lab's tracking experiment in
        simulation (the columns of ``design lqr --log``).
    beam_parameters : callable, optional
        ``() -> ParameterSet``: the flexible beam's E, I, ml, Ll (``flexlab beam``).
    frequency_analysis : bool
        Whether ``analyze frequency`` applies (reference on the first state, output
        the first position).
    frequency_analysis_note : str
        Why it does not apply, when it does not.
    design_space : callable, optional
        ``() -> DesignSpace`` (:mod:`flexlab.labs.design_space`): the lab's design method
        as knobs with the workbook's starting values and a function that designs from
        them (``flexlab studio``, :func:`flexlab.simulate` with knob values).
    rehydrate : callable, optional
        ``(results, runs) -> LabResult``: the result of a finished run again, from its
        results.json and recorded runs, with the typed parts its report draws recomputed
        by analysis only (no experiment); its :attr:`LabResult.results` are the recorded
        ones (``flexlab report DIR``, :mod:`flexlab.labs.rehydrate`).
    workbook_settings : callable, optional
        ``(config) -> sequence of Setting`` (:mod:`flexlab.labs.settings`): the run's
        settings beside the workbook's, with their sources; results.json lists them and
        names the deviations.
    """

    id: str
    title: str
    plant: str
    workbook: str
    config_type: type
    design_method: str
    nominal_parameters: Callable[[], ParameterSet]
    linear_model: Callable[[Mapping[str, float]], LinearModel]
    oscillating_body: Callable[[Mapping[str, float]], OscillatingBody]
    make_virtual_rig: Callable[..., Rig]
    real_rig_factory: Callable[..., Callable[[], Rig]]
    procedure: Callable[..., LabResult]
    check_config: Callable[[Any], None]
    summary_lines: Callable[[Mapping[str, Any]], list[str]]
    build_report: Callable[..., Any]
    default_design: Callable[[ParameterSet], Any]
    reference_states: tuple[str, ...]
    runtime_controller: Callable[..., Any]
    draw_twin_parameters: Callable[[int], Any]
    tuning_problem: Callable[..., Any] | None = None
    simulate_design: Callable[..., dict[str, Any]] | None = None
    beam_parameters: Callable[[], ParameterSet] | None = None
    frequency_analysis: bool = False
    frequency_analysis_note: str = ""
    design_space: Callable[[], Any] | None = None
    rehydrate: Callable[[Mapping[str, Any], Mapping[str, Run]], LabResult] | None = None
    workbook_settings: Callable[[Any], Any] | None = None

    def config_fields(self) -> tuple[str, ...]:
        """Names of the options :attr:`config_type` takes."""
        return tuple(f.name for f in dataclasses.fields(self.config_type))

    def make_config(self, **options: Any) -> LabConfig:
        """A configuration from ``options``; an option the lab does not take is an error.

        Raises
        ------
        ParameterError
            Naming the unknown options and listing the lab's.
        """
        unknown = sorted(set(options) - set(self.config_fields()))
        if unknown:
            raise ParameterError(f"{self.id} has no option {', '.join(unknown)}; its options: "
                                 f"{', '.join(self.config_fields())}")
        return self.config_type(**options)

    def parameters(self, overrides: Mapping[str, float] | None = None) -> ParameterSet:
        """The nominal parameters with ``overrides`` applied (validated)."""
        base = self.nominal_parameters()
        return base.replace(**dict(overrides)) if overrides else base

    def run(self, config: LabConfig | None = None, *,
            rig_factory: Callable[[], Rig] | None = None,
            progress: Callable[[str], None] | None = None, bench: Any = None) -> LabResult:
        """Do the whole lab (see :attr:`procedure`).

        Parameters
        ----------
        config : LabConfig, optional
            The lab's options (default: the workbook's).
        rig_factory : callable, optional
            ``() -> Rig`` (default: the virtual twin of ``config.seed``), e.g.
            :attr:`real_rig_factory`'s.
        progress : callable, optional
            Called with a short message before each stage.
        bench : LabBench, optional
            The person and the disk (:class:`flexlab.bench.session.LabBench`).
        """
        return self.procedure(config=config, rig_factory=rig_factory, progress=progress,
                              bench=bench)


def quanser_rig_factory(lab_id: str) -> Callable[..., Callable[[], Rig]]:
    """The ``real_rig_factory`` of a lab whose bench is a Quanser HIL board.

    Parameters
    ----------
    lab_id : str
        The lab (its default wiring and soft limits, :mod:`flexlab.rigs.hil.wiring`).

    Returns
    -------
    callable
        ``(wiring=None, *, prompter=None) -> (() -> HILRig)``: see
        :func:`flexlab.rigs.hil.hil_rig_factory`.

    Examples
    --------
    >>> factory = quanser_rig_factory("rotary-flexible-joint")
    >>> factory.__name__
    'real_rig_factory'
    """

    def real_rig_factory(wiring=None, *, prompter=None) -> Callable[[], Rig]:
        """The HIL rig of the lab (SDK imported, wiring read and checked, now)."""
        from flexlab.rigs.hil import hil_rig_factory

        return hil_rig_factory(lab_id, wiring, prompter=prompter)

    return real_rig_factory


@dataclass(frozen=True, eq=False)
class LabResult:
    """Everything a lab run produced, typed until it is written.

    Attributes
    ----------
    lab : Lab
        The lab that ran.
    config : LabConfig
        Its options.
    rig : dict
        The rig's provenance (kind, seed, true parameters of a twin ...).
    nominal, parameters : ParameterSet
        The catalog values and the values the design model used.
    model : LinearModel
        The design model.
    parts : mapping
        The typed results in the order results.json lists them (identification,
        model, validation, design ...); each has ``to_dict()`` or is plain data.
    stages : mapping
        The tracking stages whose verdicts make up the summary.
    runs : mapping
        Every recorded experiment, by the name its data files get.
    extras : mapping
        Results after the stages (e.g. the link's vibration analysis), typed too.
    recorded : mapping, optional
        The results as a finished run wrote them (results.json), for a result
        rehydrated from its folder (:attr:`Lab.rehydrate`): :meth:`to_dict` returns them
        instead of recomputing them from the parts.
    """

    lab: Lab
    config: LabConfig
    rig: Mapping[str, Any]
    nominal: ParameterSet
    parameters: ParameterSet
    model: LinearModel
    parts: Mapping[str, Any]
    stages: Mapping[str, TrackingStage]
    runs: Mapping[str, Run]
    extras: Mapping[str, Any] = field(default_factory=dict)
    recorded: Mapping[str, Any] | None = None

    def part(self, name: str) -> Any:
        """A typed part (from :attr:`parts`, :attr:`stages` or :attr:`extras`)."""
        for group in (self.parts, self.stages, self.extras):
            if name in group:
                return group[name]
        raise KeyError(f"{self.lab.id} result has no part {name!r}")

    def header(self) -> dict[str, Any]:
        """The provenance results.json starts with."""
        import scipy

        from flexlab import __version__

        params = self.parameters
        return {
            "lab": self.lab.id,
            "flexlab_version": __version__,
            "versions": {"python": platform.python_version(), "numpy": np.__version__,
                         "scipy": scipy.__version__},
            "config": self.config.to_dict(),
            "overrides": dict(self.config.overrides),
            "rig": dict(self.rig),
            "parameters": {"nominal": self.nominal.as_dict(), "used": params.as_dict(),
                           "sources": {r.name: r.source for r in params.records.values()},
                           "units": {r.name: r.unit for r in params.records.values()}},
        }

    def to_dict(self) -> dict[str, Any]:
        """The results as plain data (numbers may still be inf/nan: see ``flexlab.jsonio``)."""
        if self.recorded is not None:
            import copy

            return copy.deepcopy(dict(self.recorded))
        out = self.header()
        if self.lab.workbook_settings is not None:
            from flexlab.labs.settings import settings_part

            out.update(settings_part(self.lab.workbook_settings(self.config)))
        out.update({k: to_plain(v) for k, v in self.parts.items()})
        out.update({k: v.to_dict() for k, v in self.stages.items()})
        out["summary"] = {k: v.passed for k, v in self.stages.items()}
        out.update({k: to_plain(v) for k, v in self.extras.items()})
        return out

    @property
    def results(self) -> dict[str, Any]:
        """:meth:`to_dict` made JSON-ready (computed once)."""
        cached = self.__dict__.get("_results")
        if cached is None:
            from flexlab.jsonio import json_ready

            cached = json_ready(self.to_dict())
            object.__setattr__(self, "_results", cached)
        return cached
