"""State feedback ``u = K (x_d - x_hat)`` on a model-based state estimate.

The sibling of :class:`~flexlab.control.state_feedback.StateFeedback`: the same law, gains,
partial-state option and zeroing, but the state comes from a
:class:`~flexlab.control.kalman.KalmanEstimator` fed with both measured angles and the
voltage applied over the last sample, instead of angles read directly and velocities
from filtered derivatives.  A model-based estimate has no derivative filter's lag, does
not differentiate encoder counts into voltage spikes, and passes the strain gauge's
higher bending modes only as far as the filter's gain lets them through.

The applied voltage is taken as the demand clipped to ``+-max_voltage_V``, which is what
:func:`flexlab.rigs.loop.run_experiment` writes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flexlab.control.kalman import KalmanEstimator
from flexlab.control.linear_form import LinearControllerForm
from flexlab.control.state_feedback import partial_state_gain


class EstimatedStateFeedback:
    """Full- or partial-state feedback on the Kalman estimate of the state.

    Parameters
    ----------
    gain : sequence of float
        ``K``, one entry per state ``[pos_1, ..., pos_p, vel_1, ..., vel_p]``.
    estimator : KalmanEstimator
        The state estimator (reset with the controller).
    positions : sequence of str
        Names of the measured positions, in state order (``("theta", "alpha")``).
    setpoint : sequence of float
        Setpoint of the first position, one value per sample.
    partial : bool
        Keep only the first position's and its velocity's gains (workbook 000 sec. 3.4.3);
        the estimator still uses every reading.
    zero_at_start : sequence of str
        Positions whose first reading is taken as their zero (e.g. a gauge offset).
    max_voltage_V : float
        The amplifier clip the estimator assumes for the applied voltage.

    Examples
    --------
    >>> from flexlab.design.estimator import kalman_filter, encoder_noise_rad
    >>> from flexlab.params.rotflex import rotary_flexible_joint_nominal
    >>> from flexlab.plants.rotary_flexible_joint import linear_model
    >>> kf = kalman_filter(linear_model(rotary_flexible_joint_nominal()), sample_time_s=1e-3,
    ...                    measurement_noise=[encoder_noise_rad()] * 2, input_noise=1.0)
    >>> c = EstimatedStateFeedback([20.0, -10.0, 1.0, 0.5], estimator=KalmanEstimator(kf),
    ...                            positions=("theta", "alpha"), setpoint=[0.1] * 5)
    >>> c.reset()
    >>> round(c.step(0, {"theta": 0.0, "alpha": 0.0})[0], 6)
    2.0
    """

    def __init__(self, gain: Sequence[float], *, estimator: KalmanEstimator,
                 positions: Sequence[str], setpoint: Sequence[float], partial: bool = False,
                 zero_at_start: Sequence[str] = (), max_voltage_V: float = 10.0) -> None:
        gain = np.asarray(gain, dtype=float).ravel()
        p = len(positions)
        if gain.size != 2 * p:
            raise ValueError(f"gain needs {2 * p} entries for positions {tuple(positions)}; "
                             f"got {gain.size}")
        if estimator.n_states != 2 * p or estimator.n_outputs != p:
            raise ValueError(f"the estimator has {estimator.n_states} states and "
                             f"{estimator.n_outputs} outputs; positions {tuple(positions)} "
                             f"need {2 * p} and {p}")
        unknown = set(zero_at_start) - set(positions)
        if unknown:
            raise ValueError(f"zero_at_start names unknown positions: {', '.join(sorted(unknown))}")
        if not max_voltage_V > 0:
            raise ValueError(f"max_voltage_V must be positive; got {max_voltage_V!r}")
        self.gain = partial_state_gain(gain) if partial else gain
        self.estimator = estimator
        self.positions = tuple(positions)
        self.setpoint = np.asarray(setpoint, dtype=float).ravel()
        if self.setpoint.size == 0:
            raise ValueError("setpoint needs at least one value")
        self.partial = bool(partial)
        self.zero_at_start = tuple(zero_at_start)
        self.max_voltage_V = float(max_voltage_V)
        self.reset()

    def reset(self) -> None:
        """Reset the estimator and the zeros."""
        self.estimator.reset()
        self.zeros: dict[str, float] = {}
        self._applied = 0.0

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage demand for sample ``k`` from the readings."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        if k == 0 or not self.zeros:
            self.zeros = {name: readings[name] for name in self.zero_at_start}
        y = [readings[name] - self.zeros.get(name, 0.0) for name in self.positions]
        x = self.estimator.update(y, self._applied)
        p = len(self.positions)
        u = float(self.gain[0] * ref - self.gain @ x)
        vmax = self.max_voltage_V
        self._applied = min(max(u, -vmax), vmax)
        out = {"setpoint": ref, "voltage_demand": u}
        for i, name in enumerate(self.positions):
            out[f"{name}_dot"] = float(x[p + i])
            out[f"{name}_estimate"] = float(x[i])
        return u, out

    def linear_form_finished(self, zeros: dict[str, float]) -> None:
        """Take the zeros a compiled run of :meth:`linear_form` took (for :meth:`describe`)."""
        self.zeros = {name: float(zeros[name]) for name in self.zero_at_start}

    def describe(self) -> dict:
        """Provenance of the controller."""
        return {"type": "partial-state feedback" if self.partial else "full-state feedback",
                "K": self.gain.tolist(), "derivative_cutoff_rad_s": None,
                "velocity_estimate": "model-based (Kalman filter of the design model)",
                "estimator": self.estimator.describe(),
                "zeroed_at_start": dict(self.zeros),
                "law": "u = K (x_d - x_hat), x_d = [setpoint, 0, 0, 0], x_hat from the "
                       "Kalman filter"}

    def linear_form(self, n_samples: int) -> LinearControllerForm:
        """The controller as a :class:`LinearControllerForm` over ``n_samples`` samples.

        The form's state is the prediction ``x_pred[k]``; with ``F = I - L C``:
        ``x_hat = F x_pred + L y``, ``u = K1 r - K x_hat`` and
        ``x_pred[k+1] = Ad x_hat + Bd sat(u)``; ``x_pred[0] = [y[0], 0]``.
        """
        if not (isinstance(n_samples, (int, np.integer)) and n_samples > 0):
            raise ValueError(f"n_samples must be a positive integer; got {n_samples!r}")
        est = self.estimator
        n, p = est.n_states, est.n_outputs
        F = np.eye(n) - est.L @ est.C
        K = self.gain
        idx = np.minimum(np.arange(n_samples), self.setpoint.size - 1)
        signals = {"setpoint": (np.zeros(n), np.zeros(p), np.ones(1)),
                   "voltage_demand": (-K @ F, -K @ est.L, np.array([K[0]]))}
        for i, name in enumerate(self.positions):
            signals[f"{name}_dot"] = (F[p + i].copy(), est.L[p + i].copy(), np.zeros(1))
            signals[f"{name}_estimate"] = (F[i].copy(), est.L[i].copy(), np.zeros(1))
        return LinearControllerForm(
            positions=self.positions,
            zero_at_start=tuple(name in self.zero_at_start for name in self.positions),
            A=est.Ad @ F, By=est.Ad @ est.L, Br=np.zeros((n, 1)), Bu=est.Bd.copy(),
            C=-K @ F, Dy=-K @ est.L, Dr=np.array([K[0]]),
            z0=np.zeros(n), Z0y=np.eye(n, p),
            reference=self.setpoint[idx].reshape(-1, 1), signals=signals,
            description=self.describe())
