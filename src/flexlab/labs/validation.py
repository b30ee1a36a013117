"""The workbooks' model validation: a voltage step and a pulse into the rig and the model.

Both rotary labs validate their lumped model the same way (workbook 000 sec. 2.3.2,
workbook 001 sec. 2.3.2): the same open-loop voltage goes to the rig and to the design
model side by side, and the two responses are compared.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.analysis.fit import fit_percent
from flexlab.bench.session import LabBench
from flexlab.bench.steps import motor_stage
from flexlab.control.state_feedback import OpenLoop
from flexlab.linear import LinearModel
from flexlab.rigs.base import Rig
from flexlab.rigs.loop import SafetyLimits, run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.signals import Pulse, StepInput, sample_times

__all__ = ["ValidationFit", "ValidationResult", "run_validation"]

#: Length of each validation record (s) and when the input starts.
RECORD_S = 2.0
INPUT_START_S = 0.5
PULSE_WIDTH_S = 0.25


@dataclass(frozen=True)
class ValidationFit:
    """How well the model follows the rig for one input.

    ``alpha_offset_deg`` is the gauge offset referred out of the measured alpha before
    the fit (``None`` when the deflection comes from an encoder and nothing is removed).
    """

    input_V: float
    fit_percent_theta: float
    fit_percent_alpha: float
    alpha_offset_deg: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """``input_V``, the two fits and, if removed, the offset."""
        out = {"input_V": self.input_V, "fit_percent_theta": self.fit_percent_theta,
               "fit_percent_alpha": self.fit_percent_alpha}
        if self.alpha_offset_deg is not None:
            out["alpha_offset_removed_deg"] = self.alpha_offset_deg
        return out


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """The step and pulse experiments: their runs (rig and model signals) and fits."""

    runs: Mapping[str, Run]
    fits: Mapping[str, ValidationFit]

    @property
    def worst_theta(self) -> float:
        """The worse theta fit of the two experiments (%)."""
        return min(f.fit_percent_theta for f in self.fits.values())

    @property
    def worst_alpha(self) -> float:
        """The worse alpha fit of the two experiments (%)."""
        return min(f.fit_percent_alpha for f in self.fits.values())

    def to_dict(self) -> dict[str, Any]:
        """The worst fits, the rule, and each experiment's fits."""
        return {"fit_percent_theta": self.worst_theta, "fit_percent_alpha": self.worst_alpha,
                "rule": "worst of the step and pulse experiments",
                **{name: fit.to_dict() for name, fit in self.fits.items()}}


def run_validation(rig: Rig, model: LinearModel, *, lab: str, step_V: float, pulse_V: float,
                   limits: SafetyLimits, refer_alpha_offset: bool = False,
                   bench: LabBench | None = None) -> ValidationResult:
    """A ``step_V`` step and a 0.25 s ``pulse_V`` pulse into the rig and into the model.

    Both inputs start at 0.5 s in 2 s records.  Each run keeps the rig's signals and adds
    ``theta_model`` and ``alpha_model`` (the design model driven by the same voltage, as a
    :class:`~flexlab.rigs.model_rig.LinearModelRig`).  With ``refer_alpha_offset`` the
    measured alpha is referred to its mean over the rest before the input (a strain
    gauge's offset) for the fit; the offset is recorded in the run's meta.  The rig's
    runs go through ``bench`` (the person warned that the motor moves; each run, with
    the model's signals, handed over as it ends).

    Returns
    -------
    ValidationResult
        Runs ``validation_step`` and ``validation_pulse`` and their fits.
    """
    dt = rig.sample_time_s
    bench = bench if bench is not None else LabBench()
    runs: dict[str, Run] = {}
    fits: dict[str, ValidationFit] = {}
    inputs = (("step", StepInput(step_V, start_s=INPUT_START_S), step_V),
              ("pulse", Pulse(pulse_V, start_s=INPUT_START_S, width_s=PULSE_WIDTH_S), pulse_V))
    for name, signal, amplitude in inputs:
        u = signal(sample_times(RECORD_S, dt))
        what = f"Model validation: a {amplitude:g} V {name} into the motor"
        meas = bench.run(rig, OpenLoop(u), stage=f"validation_{name}", duration_s=RECORD_S,
                         step=motor_stage(lab, what, duration_s=RECORD_S),
                         experiment="open_loop", limits=limits, keep=False)
        sim = run_experiment(LinearModelRig(model, lab=lab, sample_time_s=dt), OpenLoop(u),
                             duration_s=RECORD_S, experiment="open_loop",
                             meta={"stage": f"validation_{name}_model"})
        run = meas.with_signals(theta_model=sim["theta"][: meas.time.size],
                                alpha_model=sim["alpha"][: meas.time.size])
        offset = 0.0
        if refer_alpha_offset:
            offset = float(np.mean(run["alpha"][run.time < signal.start_s]))
            run.meta["alpha_offset_rad"] = offset
        runs[f"validation_{name}"] = bench.keep(f"validation_{name}", run)
        fits[name] = ValidationFit(
            amplitude, fit_percent(run["theta"], run["theta_model"]),
            fit_percent(run["alpha"] - offset, run["alpha_model"]),
            float(np.degrees(offset)) if refer_alpha_offset else None)
    return ValidationResult(runs, fits)
