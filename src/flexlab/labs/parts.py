"""Typed pieces of a lab's results that the three labs share.

Each keeps the objects it was made from (the identification result, the model, the
design) and writes itself with ``to_dict()`` when the results are written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flexlab.jsonio import to_plain
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.runs import Run

__all__ = ["DesignPart", "IdentificationPart", "ModelPart"]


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
