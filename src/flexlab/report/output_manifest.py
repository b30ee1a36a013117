"""What an output folder records: the plan found before a run, and the marker's manifest.

:class:`OutputPlan` is what :meth:`flexlab.report.outputs.OutputFolder.check` finds
(nothing changed on disk); :class:`Manifest` is the content of the folder's marker file
(``.flexlab-output``): the files written, the stages, the stage cut short, the failures.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexlab import __version__

__all__ = ["DEFAULT_REQUIRED_BYTES", "Manifest", "OutputPlan"]

#: A lab run writes 8 to 20 MB (data as CSV and MAT, figures, report); twice the largest.
DEFAULT_REQUIRED_BYTES = 40_000_000


@dataclass(frozen=True)
class OutputPlan:
    """What a run into a folder will do, found by :meth:`OutputFolder.check`.

    Attributes
    ----------
    path : Path
        The folder (absolute).
    state : str
        ``"new"`` (it will be created), ``"empty"``, ``"earlier result"`` or
        ``"interrupted result"`` (an earlier run was killed while writing).
    earlier_lab : str or None
        The lab of the earlier result.
    keep_earlier_in : Path or None
        Where the earlier result will be kept.
    notes : tuple of str
        What the user should know (temporary folders of interrupted older runs).
    free_bytes, required_bytes : int
        Free space on the folder's disk and what a run needs.
    """

    path: Path
    state: str
    earlier_lab: str | None = None
    keep_earlier_in: Path | None = None
    notes: tuple[str, ...] = ()
    free_bytes: int = 0
    required_bytes: int = DEFAULT_REQUIRED_BYTES

    def to_dict(self) -> dict[str, Any]:
        """Plain description."""
        return {"path": str(self.path), "state": self.state, "earlier_lab": self.earlier_lab,
                "keep_earlier_in": None if self.keep_earlier_in is None else
                str(self.keep_earlier_in), "notes": list(self.notes),
                "free_bytes": self.free_bytes, "required_bytes": self.required_bytes}


@dataclass
class Manifest:
    """What the marker file of an output folder records (its ``to_dict()`` is the file)."""

    lab: str | None
    started_utc: str
    state: str = "running"
    files: list[str] = field(default_factory=list)
    stages: list[str] = field(default_factory=list)
    failures: list[dict[str, str]] = field(default_factory=list)
    earlier_runs: list[str] = field(default_factory=list)
    finished_utc: str | None = None
    cut: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"flexlab_output": 1, "kind": "lab-run", "lab": self.lab,
                "flexlab_version": __version__, "pid": os.getpid(),
                "started_utc": self.started_utc, "finished_utc": self.finished_utc,
                "state": self.state, "stages": self.stages, "files": self.files,
                "failures": self.failures, "earlier_runs": self.earlier_runs,
                "stage_cut": self.cut}
