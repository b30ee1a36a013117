"""Each lab's own controller design on given parameters, without running an experiment.

A thin front to the lab contract: ``lab_design(lab)`` is ``Lab.default_design(params)``
of the registered lab, a :class:`~flexlab.labs.parts.LabDesign` (the design, how it was
chosen, the reference states, and the lab's runtime controller with that gain).
"""

from __future__ import annotations

from typing import Any

from flexlab.labs.parts import LabDesign
from flexlab.labs.registry import load_lab

__all__ = ["LabDesign", "lab_design"]


def lab_design(lab_id: str, *, params: Any = None) -> LabDesign:
    """The design ``flexlab run <lab_id>`` would make with ``params`` as its model.

    Parameters
    ----------
    lab_id : str
        One of the registered labs.
    params : ParameterSet, optional
        Design parameters (default: the lab's nominal ones).

    Raises
    ------
    ParameterError
        For an unknown lab.

    Examples
    --------
    >>> d = lab_design("rotary-flexible-joint")
    >>> d.reference_states, d.controller["velocity"]
    (('theta',), 'kalman')
    """
    lab = load_lab(lab_id)
    return lab.default_design(params if params is not None else lab.nominal_parameters())
