"""Rigs: the virtual twin, a linear-model rig for simulation, and real Quanser hardware."""

from flexlab.rigs.base import Rig
from flexlab.rigs.loop import ExperimentFailed, ExperimentInterrupted, SafetyLimits, run_experiment

__all__ = ["ExperimentFailed", "ExperimentInterrupted", "Rig", "SafetyLimits", "run_experiment"]
