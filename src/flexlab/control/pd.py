"""A PD position loop: ``u = kp (r - y) - kd v`` with the rate ``v`` from an estimator.

The rotary flexible joint lab makes the servo track its sine sweep with this loop (a
stiff PD on ``theta``, the rate from a high-gain observer), so that the arm swings at
its own frequency with the servo nearly held.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexlab.control.linear_form import LinearControllerForm, padded, state_feedback_form
from flexlab.control.observer import HighGainObserver


class PDTracker:
    """PD position loop on one measured position.

    Parameters
    ----------
    setpoint : sequence of float
        Position setpoint, one value per sample (the last one is held).
    kp : float
        Proportional gain (V per unit of the position).
    kd : float
        Rate gain (V per unit of the position per second).
    sample_time_s : float
        Controller sample time.
    cutoff_rad_s : float
        Bandwidth of the default rate estimator, a :class:`HighGainObserver`.
    position : str
        The reading tracked (default ``"theta"``).
    velocity_estimator : object, optional
        ``reset()`` and ``__call__(position) -> rate``, instead of the observer.

    Examples
    --------
    >>> pd = PDTracker([0.1] * 5, kp=300.0, kd=4.0, sample_time_s=1e-3, cutoff_rad_s=314.0)
    >>> pd.reset()
    >>> round(pd.step(0, {"theta": 0.0})[0], 6)
    30.0
    """

    def __init__(self, setpoint: Sequence[float], *, kp: float, kd: float,
                 sample_time_s: float, cutoff_rad_s: float, position: str = "theta",
                 velocity_estimator: Any = None) -> None:
        self.setpoint = np.asarray(setpoint, dtype=float).ravel()
        if self.setpoint.size == 0:
            raise ValueError("setpoint needs at least one value")
        self.kp, self.kd = float(kp), float(kd)
        self.position = str(position)
        self._obs = (velocity_estimator if velocity_estimator is not None else
                     HighGainObserver(sample_time_s=sample_time_s, cutoff_rad_s=cutoff_rad_s))

    def reset(self) -> None:
        """Reset the rate estimator."""
        self._obs.reset()

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage for sample ``k``."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        y = readings[self.position]
        v = self._obs(y)
        u = self.kp * (ref - y) - self.kd * v
        return u, {"setpoint": ref, "voltage_demand": u, f"{self.position}_dot": v}

    def linear_form(self, n_samples: int) -> LinearControllerForm | None:
        """The loop as a :class:`LinearControllerForm` (``None`` if the estimator has none).

        Examples
        --------
        >>> pd = PDTracker([0.0], kp=300.0, kd=4.0, sample_time_s=1e-3, cutoff_rad_s=314.0)
        >>> list(pd.linear_form(10).signals)
        ['setpoint', 'voltage_demand', 'theta_dot']
        """
        make = getattr(self._obs, "linear_form", None)
        est = make() if make is not None else None
        if est is None:
            return None
        return state_feedback_form(
            reference_gain=self.kp, position_gains=(self.kp,), rate_gains=(self.kd,),
            estimators=[est], positions=(self.position,), zero_at_start=(False,),
            reference=padded(self.setpoint, n_samples), reference_signal="setpoint",
            description=self.describe())

    def describe(self) -> dict:
        """Provenance."""
        describe = getattr(self._obs, "describe", None)
        return {"type": f"PD on {self.position}", "kp_V_per_rad": self.kp,
                "kd_Vs_per_rad": self.kd,
                "velocity_estimate": describe() if describe else type(self._obs).__name__}
