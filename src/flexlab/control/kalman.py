"""The runtime side of a steady-state Kalman filter: the full state from the angles and volts.

The filter (designed by :func:`flexlab.design.estimator.kalman_filter`) runs in
current-estimate form: each sample it predicts with the model and the voltage the rig
applied over the last period, then corrects with this sample's readings::

    x_pred = Ad x_hat + Bd sat(u_prev)
    x_hat  = x_pred + L (y - C x_pred)

The first sample initialises ``x_hat`` to the readings with zero velocities (the plant
is at rest when a run starts).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


class KalmanEstimator:
    """Steady-state Kalman filter of the full state, one update per sample.

    Parameters
    ----------
    design : KalmanDesign
        ``Ad, Bd, C, L`` (and ``to_dict()``) from
        :func:`flexlab.design.estimator.kalman_filter`.  The outputs must be the first
        ``p`` states (angles measured directly), as in the lumped rotary models.

    Examples
    --------
    >>> from flexlab.design.estimator import kalman_filter, encoder_noise_rad
    >>> from flexlab.params.rotflex import rotary_flexible_joint_nominal
    >>> from flexlab.plants.rotary_flexible_joint import linear_model
    >>> kf = kalman_filter(linear_model(rotary_flexible_joint_nominal()), sample_time_s=1e-3,
    ...                    measurement_noise=[encoder_noise_rad()] * 2, input_noise=1.0)
    >>> est = KalmanEstimator(kf)
    >>> est.update([0.1, 0.0], 0.0).round(6).tolist()  # the first reading, at rest
    [0.1, 0.0, 0.0, 0.0]
    """

    def __init__(self, design: Any) -> None:
        self.design = design
        self.Ad = np.asarray(design.Ad, dtype=float)
        self.Bd = np.asarray(design.Bd, dtype=float).ravel()
        self.C = np.asarray(design.C, dtype=float)
        self.L = np.asarray(design.L, dtype=float)
        n, p = self.Ad.shape[0], self.C.shape[0]
        if not np.allclose(self.C, np.eye(p, n)):
            raise ValueError("the estimator expects the outputs to be the first states "
                             f"(C = [I 0]); got C = {self.C.tolist()}")
        self.n_states, self.n_outputs = n, p
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (the next update initialises it from the readings)."""
        self._x: np.ndarray | None = None

    @property
    def estimate(self) -> np.ndarray | None:
        """The current estimate ``x_hat[k|k]`` (``None`` before the first update)."""
        return None if self._x is None else self._x.copy()

    def update(self, y: Sequence[float], applied_input: float) -> np.ndarray:
        """Feed this sample's readings and the input applied over the last period.

        Returns ``x_hat[k|k]``.  ``applied_input`` is ignored on the first sample.
        """
        yv = np.asarray(y, dtype=float)
        if self._x is None or not np.all(np.isfinite(self._x)):
            x = np.zeros(self.n_states)
            x[: self.n_outputs] = yv
            self._x = x
            return x.copy()
        u = float(applied_input)
        pred = self.Ad @ self._x + self.Bd * (u if math.isfinite(u) else 0.0)
        self._x = pred + self.L @ (yv - self.C @ pred)
        return self._x.copy()

    def describe(self) -> dict:
        """Provenance: the design's description."""
        d = self.design.to_dict() if hasattr(self.design, "to_dict") else {}
        return {"type": "steady-state Kalman filter (current estimate)", **d}
