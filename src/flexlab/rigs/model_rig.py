"""A rig made of a linear model: the closed-loop simulation of the workbooks.

:class:`LinearModelRig` discretizes a :class:`~flexlab.linear.LinearModel` exactly
(zero-order hold at the controller's sample time) and exposes its outputs as
noise-free sensor readings, so the very controller that runs on the hardware can
be simulated on the design model with the same loop, limits and logging.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlab.linear import LinearModel
from flexlab.rigs.simulated import SimulatedRig


class LinearModelRig(SimulatedRig):
    """Simulated plant from a continuous-time linear model.

    Parameters
    ----------
    model : LinearModel
        Continuous-time model with a single voltage input.
    lab : str
        Lab identifier recorded in runs.
    sample_time_s : float
        Sample period (ZOH discretization).
    max_voltage_V : float
        Saturation of the input.
    x0 : array_like, optional
        Initial state.
    """

    TWIN_KIND = "model"

    def __init__(self, model: LinearModel, *, lab: str, sample_time_s: float = 1e-3,
                 max_voltage_V: float = 10.0, x0=None, compiled: bool = True) -> None:
        self.model = model
        self.lab = lab
        self.sample_time_s = sample_time_s
        self.max_voltage_V = max_voltage_V
        self.sensor_names = model.outputs
        disc = model.discretize(sample_time_s)
        self._Ad, self._Bd = disc.A, disc.B[:, 0]
        self._C = model.C
        self._x0 = np.zeros(model.n_states) if x0 is None else np.asarray(x0, dtype=float)
        self._x = self._x0.copy()
        self.voltage_V = 0.0
        #: Let :func:`flexlab.rigs.loop.run_experiment` run experiments compiled.
        self.compiled = bool(compiled)

    def prepare(self, experiment: str, **options: Any) -> None:
        """Reset the state (``closed_loop`` and ``open_loop`` only)."""
        if experiment not in ("closed_loop", "open_loop"):
            raise ValueError(f"a linear-model rig runs 'closed_loop' or 'open_loop' experiments; "
                             f"got {experiment!r}")
        if options:
            raise ValueError(f"unknown options for {experiment}: {', '.join(options)}")
        self._x = self._x0.copy()

    def read(self) -> dict[str, float]:
        """Model outputs (noise free)."""
        y = self._C @ self._x
        return {name: float(v) for name, v in zip(self.sensor_names, y, strict=True)}

    def write(self, voltage_V: float) -> None:
        """Hold ``voltage_V`` (clipped) over the next sample."""
        vmax = self.max_voltage_V
        self.voltage_V = min(max(float(voltage_V), -vmax), vmax)  # plain floats: a hot path

    def wait(self) -> None:
        """Advance the model one sample."""
        self._x = self._Ad @ self._x + self._Bd * self.voltage_V

    def provenance(self) -> dict[str, Any]:
        """The rig is the design model."""
        return {"kind": "linear model", "model": self.model.name,
                "sample_time_s": self.sample_time_s, "discretization": "exact zero-order hold"}
