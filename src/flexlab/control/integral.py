"""State feedback for the two-cart plant: LQR tracking and LQI (integral action on x_2).

For the linear flexible joint the load cart ``x_2`` is the tracked output.  At rest
with the load cart at ``x_d`` the spring is relaxed, so the motorized cart is at
``x_d`` as well: the reference state is ``x_ref = [x_d, x_d, 0, 0]`` (both positions),
not ``[x_d, 0, 0, 0]``.  The control law is

``u = K (x_ref - x) + Ki * integral(x_d - x_2) dt``

with ``Ki = 0`` for plain LQR.  The integral is a forward-Euler sum at the sample
time.  Anti-windup by conditional integration: while the demand is beyond the
amplifier limit and the error would push it further, the integral is frozen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.linear_form import LinearControllerForm, padded, state_feedback_form

#: Default velocity filter bandwidth of both carts (rad/s).
DEFAULT_CUTOFF_RAD_S = 2 * np.pi * 50.0


class IntegralStateFeedback:
    """Full-state feedback on ``[x_c, x_2, x_c_dot, x_2_dot]`` with optional integral action.

    Parameters
    ----------
    gain : sequence of float
        ``K``, four entries in state order.
    integral_gain : float
        ``Ki`` (V per m*s) on the integral of the load-cart error; 0 for plain LQR.
    setpoint : sequence of float
        Load-cart setpoint ``x_d`` (m), one value per sample.
    sample_time_s : float
        Controller sample time.
    positions : sequence of str
        Names of the two measured positions (motorized cart first, tracked cart second).
    derivative_cutoff_rad_s : float or sequence of float
        Bandwidth of the velocity filters.
    max_voltage_V : float or None
        Amplifier limit used by the anti-windup (``None``: no anti-windup).

    Examples
    --------
    >>> c = IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02] * 3,
    ...                           sample_time_s=1e-3)
    >>> round(c.step(0, {"x_c": 0.0, "x_2": 0.0})[0], 3)
    3.0
    """

    def __init__(self, gain: Sequence[float], *, integral_gain: float = 0.0,
                 setpoint: Sequence[float], sample_time_s: float,
                 positions: Sequence[str] = ("x_c", "x_2"),
                 derivative_cutoff_rad_s: float | Sequence[float] = DEFAULT_CUTOFF_RAD_S,
                 max_voltage_V: float | None = 10.0,
                 integral_error_limit: float | None = None,
                 integral_band: float | None = None,
                 reset_on_setpoint_change: bool = False) -> None:
        gain = np.asarray(gain, dtype=float).ravel()
        if gain.size != 4 or len(positions) != 2:
            raise ValueError(f"need 4 gains for two positions; got {gain.size} gains and "
                             f"positions {tuple(positions)}")
        ki = float(integral_gain)
        if not math.isfinite(ki):
            raise ValueError(f"integral gain must be finite; got {integral_gain!r}")
        if not sample_time_s > 0:
            raise ValueError(f"sample time must be positive; got {sample_time_s!r}")
        self.gain = gain
        self.integral_gain = ki
        self.setpoint = np.asarray(setpoint, dtype=float).ravel()
        if self.setpoint.size == 0:
            raise ValueError("setpoint needs at least one value")
        self.sample_time_s = float(sample_time_s)
        self.positions = tuple(positions)
        self.max_voltage_V = max_voltage_V
        if integral_error_limit is not None and not integral_error_limit > 0:
            raise ValueError(f"integral_error_limit must be positive or None; got "
                             f"{integral_error_limit!r}")
        self.integral_error_limit = integral_error_limit
        if integral_band is not None and not integral_band > 0:
            raise ValueError(f"integral_band must be positive or None; got {integral_band!r}")
        self.integral_band = integral_band
        self.reset_on_setpoint_change = bool(reset_on_setpoint_change)
        cutoffs = np.broadcast_to(np.asarray(derivative_cutoff_rad_s, dtype=float), (2,))
        self.derivative_cutoff_rad_s = [float(c) for c in cutoffs]
        self._diff = [FilteredDerivative(sample_time_s=sample_time_s, cutoff_rad_s=float(c))
                      for c in cutoffs]
        self._k = [float(v) for v in gain]
        self.reset()

    def reset(self) -> None:
        """Reset the velocity filters and the integrator."""
        for d in self._diff:
            d.reset()
        self.integral = 0.0
        self.windup_samples = 0
        self._last_ref: float | None = None

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage demand for sample ``k`` from the two encoder readings."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        if self.reset_on_setpoint_change and self._last_ref is not None and ref != self._last_ref:
            self.integral = 0.0  # a new level: the friction to overcome changes direction
        self._last_ref = ref
        xc, x2 = readings[self.positions[0]], readings[self.positions[1]]
        vc, v2 = self._diff[0](xc), self._diff[1](x2)
        k1, k2, k3, k4 = self._k
        err = ref - x2
        u = k1 * (ref - xc) + k2 * err - k3 * vc - k4 * v2 + self.integral_gain * self.integral
        # conditional integration: freeze while saturated and the error pushes further out
        vmax = self.max_voltage_V
        band = self.integral_band
        if (vmax is not None and abs(u) >= vmax and err * self.integral_gain * u > 0) or (
                band is not None and abs(err) > band):
            self.windup_samples += 1
        else:
            lim = self.integral_error_limit
            e = err if lim is None else min(max(err, -lim), lim)
            self.integral += e * self.sample_time_s
        p0, p1 = self.positions
        return u, {"x_d": ref, "voltage_demand": u, f"{p0}_dot": vc, f"{p1}_dot": v2,
                   "integral_error": self.integral}

    def linear_form(self, n_samples: int) -> LinearControllerForm | None:
        """The controller as a :class:`LinearControllerForm`, or ``None`` when it is not linear.

        Linear: the plain forward-Euler integrator.  Not linear (``None``): an error
        limit or an integration band, the amplifier anti-windup with a non-zero
        ``Ki``, or a reset on a setpoint that changes within ``n_samples``.

        Examples
        --------
        >>> c = IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02],
        ...                           sample_time_s=1e-3, max_voltage_V=None)
        >>> list(c.linear_form(10).signals)
        ['x_d', 'voltage_demand', 'x_c_dot', 'x_2_dot', 'integral_error']
        >>> IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02],
        ...                       sample_time_s=1e-3).linear_form(10) is None  # anti-windup
        True
        """
        ref = padded(self.setpoint, n_samples)
        if (self.integral_band is not None or self.integral_error_limit is not None
                or (self.max_voltage_V is not None and self.integral_gain != 0.0)
                or (self.reset_on_setpoint_change and np.any(ref[1:] != ref[:-1]))):
            return None
        k1, k2, k3, k4 = self._k
        return state_feedback_form(
            reference_gain=k1 + k2, position_gains=(k1, k2), rate_gains=(k3, k4),
            estimators=[d.linear_form() for d in self._diff], positions=self.positions,
            zero_at_start=(False, False), reference=ref, reference_signal="x_d",
            integral=(self.integral_gain, 1, self.sample_time_s), description=self.describe())

    def describe(self) -> dict:
        """Provenance of the controller."""
        kind = "LQI (state feedback + integral of the load-cart error)" if self.integral_gain \
            else "LQR state feedback"
        return {"type": kind, "K": self.gain.tolist(), "Ki": self.integral_gain,
                "derivative_cutoff_rad_s": self.derivative_cutoff_rad_s,
                "anti_windup": ("conditional integration at +-"
                                f"{self.max_voltage_V:g} V" if self.max_voltage_V else "none"),
                "windup_samples": self.windup_samples,
                "law": "u = K (x_ref - x) + Ki * integral(x_d - x_2) dt, "
                       "x_ref = [x_d, x_d, 0, 0]"}
