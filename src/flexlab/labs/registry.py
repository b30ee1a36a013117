"""The one place that knows which labs exist.

The registry holds only names and the module that defines each lab's :class:`Lab`
(its ``LAB``), so listing the labs imports nothing heavy; a lab's module is imported
when the lab is used.  Adding a lab is one entry here.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

from flexlab.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from flexlab.labs.base import Lab

__all__ = ["LABS", "LabInfo", "get_lab", "info_of", "load_lab"]


@dataclass(frozen=True)
class LabInfo:
    """A lab as the registry lists it: id, title, plant, workbook, and its module."""

    id: str
    title: str
    plant: str
    workbook: str
    module: str

    def load(self) -> Lab:
        """The lab's contract object (imports its module)."""
        lab = importlib.import_module(self.module).LAB
        if lab.id != self.id:  # pragma: no cover - a registry mistake
            raise RuntimeError(f"module {self.module} defines lab {lab.id!r}, not {self.id!r}")
        return lab


LABS: dict[str, LabInfo] = {
    info.id: info
    for info in (
        LabInfo("rotary-flexible-link", "Rotary Flexible Link",
                "SRV02 servo + FLEXGAGE strain-gauge flexible link",
                "Quanser Rotary Flexible Link workbook (student), sections 2-3",
                "flexlab.labs.rotary_flexible_link"),
        LabInfo("rotary-flexible-joint", "Rotary Flexible Joint",
                "SRV02 servo + ROTFLEX spring joint",
                "Quanser Rotary Flexible Joint workbook (student), sections 2-3",
                "flexlab.labs.rotary_flexible_joint"),
        LabInfo("linear-flexible-joint", "Linear Flexible Joint",
                "IP02 motorized cart + LFJC-E spring-coupled load cart",
                "university Single Linear Flexible Joint lab (LQR, LQI), sections 5-7",
                "flexlab.labs.linear_flexible_joint"),
    )
}


def get_lab(lab_id: str) -> LabInfo:
    """The registry entry of ``lab_id``.

    Raises
    ------
    ParameterError
        For an unknown id (the message lists the known ones).
    """
    try:
        return LABS[lab_id]
    except KeyError:
        raise ParameterError(
            f"unknown lab {lab_id!r}; available: {', '.join(LABS)} (see 'flexlab labs')"
        ) from None


def load_lab(lab_id: str) -> Lab:
    """The :class:`~flexlab.labs.base.Lab` of ``lab_id`` (see :func:`get_lab`)."""
    return get_lab(lab_id).load()


def info_of(module: str) -> dict[str, str]:
    """``id``, ``title``, ``plant`` and ``workbook`` of the lab defined in ``module``.

    A lab module builds its :class:`~flexlab.labs.base.Lab` with
    ``Lab(**info_of(__name__), ...)``, so its identity is written only here.
    """
    for info in LABS.values():
        if info.module == module:
            return {"id": info.id, "title": info.title, "plant": info.plant,
                    "workbook": info.workbook}
    raise RuntimeError(f"module {module} is not registered in flexlab.labs.registry")
