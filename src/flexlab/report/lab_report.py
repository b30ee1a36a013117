"""Build a lab's report through the lab contract (``Lab.build_report``)."""

from __future__ import annotations

from pathlib import Path

from flexlab.report.html import Report


def build_report(result, *, figures_dir: Path) -> Report:
    """The report of ``result`` (a ``LabResult``), its figures saved as PNG in ``figures_dir``."""
    return result.lab.build_report(result, figures_dir=figures_dir)
