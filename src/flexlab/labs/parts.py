"""Typed pieces of a lab's results that the three labs share.

Each keeps the objects it was made from (the identification result, the model, the
design) and writes itself with ``to_dict()`` when the results are written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.jsonio import to_plain
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.runs import Run

__all__ = ["DesignPart", "IdentificationPart", "LabDesign", "ModelPart"]


@dataclass(frozen=True, eq=False)
class IdentificationPart:
    """An identification experiment: the method's result, its run, and what the model used.

    Attributes
    ----------
    result : object
        The identification result (``to_dict()``; ``to_dict(kind=...)`` when ``kind``).
    run : Run
        The experiment it was identified from.
    used_in_model : bool or mapping
        Whether the identified values replaced the catalog's (per parameter, or one flag).
    kind : str, optional
        Naming of the result's fields (``"rotary"``, ``"translational"``).
    details : mapping
        Facts the method does not carry (the experiment's settings, peaks in mm ...).
    """

    result: Any
    run: Run
    used_in_model: bool | Mapping[str, bool]
    kind: str | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The result's fields, the details, ``used_in_model`` and the run's stop reason."""
        out = self.result.to_dict(kind=self.kind) if self.kind else self.result.to_dict()
        out.update(to_plain(dict(self.details)))
        out["used_in_model"] = (dict(self.used_in_model)
                                if isinstance(self.used_in_model, Mapping) else
                                self.used_in_model)
        out["stop_reason"] = self.run.meta.get("stop_reason")
        return out


@dataclass(frozen=True, eq=False)
class ModelPart:
    """The design model with the parameters it was built from, and lab-specific analysis."""

    model: LinearModel
    parameters: ParameterSet
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """``A, B, C, D``, poles, stability, controllability, the details, the parameters."""
        return {**self.model.to_dict(), **to_plain(dict(self.details)),
                "parameters": self.parameters.as_dict()}


@dataclass(frozen=True, eq=False)
class DesignPart:
    """A designed gain with its control law and how it was chosen."""

    design: Any
    control_law: str
    details: Mapping[str, Any] = field(default_factory=dict)

    @property
    def gain(self):
        """The designed state-feedback gain."""
        return self.design.gain

    def to_dict(self) -> dict[str, Any]:
        """The design's fields, the control law and the details."""
        return {**self.design.to_dict(), "control_law": self.control_law,
                **to_plain(dict(self.details))}


@dataclass(frozen=True, eq=False)
class LabDesign:
    """A lab's own design on one set of parameters, and the controller that applies it.

    What ``flexlab run`` designs after its identification stage (``Lab.default_design``),
    for the export, the Gymnasium policies and anyone who wants the lab's controller
    without running the lab.

    Attributes
    ----------
    lab : str
        Lab id.
    parameters : ParameterSet
        The parameters of the design model.
    model : LinearModel
        The design model.
    design : LQRDesign or PolePlacement
        The state-feedback design (``K``; ``Q``, ``R`` for an LQR).
    lqi : LQIDesign or None
        The integral-action design, for a lab with an LQI stage.
    rule : str
        How the gain was chosen.
    reference_states : tuple of str
        The states the setpoint enters (``x_d = r * sum(e_i)``).
    control_law : str
        The law as the lab applies it.
    controller : dict
        How the lab's controller estimates the rates: ``positions``, ``velocity``,
        ``cutoff_rad_s`` per position and ``zero_at_start``.
    factory : callable
        ``factory(setpoint, sample_time_s, max_voltage_V, integral) -> controller``: the
        lab's runtime controller with this design (see :meth:`make_controller`).
    """

    lab: str
    parameters: ParameterSet
    model: LinearModel
    design: Any
    factory: Any
    lqi: Any = None
    rule: str = ""
    reference_states: tuple[str, ...] = ()
    control_law: str = ""
    controller: Mapping[str, Any] = field(default_factory=dict)

    @property
    def gain(self) -> np.ndarray:
        """The state-feedback gain as a 1-D array."""
        return np.asarray(self.design.K, dtype=float).ravel()

    def make_controller(self, setpoint, *, sample_time_s: float, max_voltage_V: float = 10.0,
                        integral: bool = True):
        """The lab's runtime controller tracking ``setpoint`` (one value per sample).

        ``integral=False`` drops a lab's integral action (its plain LQR stage).
        """
        return self.factory(np.asarray(setpoint, dtype=float), sample_time_s, max_voltage_V,
                            integral)

    def __repr__(self) -> str:
        return short_repr(self, lab=self.lab, K=self.gain, rule=self.rule,
                          lqi=None if self.lqi is None else self.lqi.gain)
