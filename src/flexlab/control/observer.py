"""High-gain observer of an angle's rate, one per measured angle.

For a measured position ``y`` the observer of the double integrator ``x1' = x2``,
``x2' = u_unknown`` is

    ``x1_hat' = x2_hat + l1 (y - x1_hat)``,  ``x2_hat' = l2 (y - x1_hat)``,

with ``l1 = 2 zeta wc`` and ``l2 = wc^2`` (in high-gain form ``l1 = a1 / eps``,
``l2 = a2 / eps^2`` with ``eps = 1 / wc``).  From ``y`` to the rate estimate it is the
second-order filtered derivative ``wc^2 s / (s^2 + 2 zeta wc s + wc^2)``: the same
low-frequency derivative as the first-order ``wc s / (s + wc)`` of
:class:`~flexlab.control.derivative.FilteredDerivative`, but rolling off at
-20 dB/decade instead of staying flat, so encoder quantization is amplified less for
the same bandwidth.  This is what the "High Gain Observer" block of workbook 001's
controller diagrams (Figs. 3.3 and 3.5) provides to the state feedback.

The observer is discretized exactly for a ``y`` that is linear between samples (a
first-order hold: no extra half-sample lag, and ramps are followed without error) at
the controller's sample time; the first sample initialises ``x1_hat = y`` and
``x2_hat = 0``.
"""

from __future__ import annotations

import math

import numpy as np

from flexlab.control.linear_form import RateEstimatorForm


class HighGainObserver:
    """Discrete high-gain observer giving the rate of one measured angle.

    Parameters
    ----------
    sample_time_s : float
        Controller sample time (s).
    cutoff_rad_s : float
        Observer bandwidth ``wc`` (rad/s), i.e. ``1 / eps``.
    damping : float
        Damping ratio ``zeta`` of the observer's error dynamics (default 1/sqrt(2)).

    Examples
    --------
    >>> obs = HighGainObserver(sample_time_s=1e-3, cutoff_rad_s=200.0)
    >>> v = [obs(0.5 * k * 1e-3) for k in range(200)]   # a 0.5 rad/s ramp
    >>> round(v[-1], 6)
    0.5
    """

    def __init__(self, *, sample_time_s: float, cutoff_rad_s: float,
                 damping: float = 1.0 / math.sqrt(2.0)) -> None:
        from scipy.linalg import expm

        dt, wc, zeta = float(sample_time_s), float(cutoff_rad_s), float(damping)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"sample time must be positive; got {sample_time_s!r}")
        if not (math.isfinite(wc) and wc > 0):
            raise ValueError(f"observer cut-off must be positive (rad/s); got {cutoff_rad_s!r}")
        if wc * dt > 1.0:
            raise ValueError(f"observer cut-off {wc:g} rad/s is too high for a {dt:g} s sample "
                             f"time (keep it at or below {1.0 / dt:g} rad/s)")
        if not (math.isfinite(zeta) and zeta > 0):
            raise ValueError(f"observer damping must be positive; got {damping!r}")
        l1, l2 = 2.0 * zeta * wc, wc * wc
        aug = np.zeros((4, 4))
        aug[:2, :2] = [[-l1, 1.0], [-l2, 0.0]]
        aug[:2, 2] = [l1, l2]
        aug[2, 3] = 1.0 / dt
        E = expm(aug * dt)
        self._Phi = E[:2, :2].tolist()
        self._Gam = E[:2, 2].tolist()  # effect of y[k-1] held
        self._Ramp = E[:2, 3].tolist()  # effect of the change y[k] - y[k-1]
        self.sample_time_s, self.cutoff_rad_s, self.damping = dt, wc, zeta
        self.gains = (l1, l2)
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._x: list[float] | None = None
        self._y = 0.0

    @property
    def position(self) -> float:
        """The observer's current position estimate (NaN before the first sample)."""
        return math.nan if self._x is None else self._x[0]

    def __call__(self, y: float) -> float:
        """Feed one measured position, return the rate estimate for this sample."""
        if self._x is None or not math.isfinite(self._x[0]):
            self._x = [float(y), 0.0]
            self._y = float(y)
            return 0.0
        (a, b), (c, d) = self._Phi
        g1, g2 = self._Gam
        r1, r2 = self._Ramp
        x1, x2 = self._x
        y0, dy = self._y, y - self._y
        # propagate over the last period with y linear from y[k-1] to y[k]
        self._x = [a * x1 + b * x2 + g1 * y0 + r1 * dy, c * x1 + d * x2 + g2 * y0 + r2 * dy]
        self._y = float(y)
        return self._x[1]

    def linear_form(self) -> RateEstimatorForm:
        """The observer as a linear system on ``z = [x1_hat, x2_hat, y[k-1]]``.

        ``x_hat[k] = Phi x_hat[k-1] + (Gam - Ramp) y[k-1] + Ramp y[k]`` and the rate is its
        second entry; the first sample sets ``z = [y[0], 0, y[0]]``, an equilibrium, so
        its rate is zero (up to rounding).

        Examples
        --------
        >>> f = HighGainObserver(sample_time_s=1e-3, cutoff_rad_s=200.0).linear_form()
        >>> f.A.shape, f.z0y.tolist()
        ((3, 3), [1.0, 0.0, 1.0])
        """
        (a, b), (c, d) = self._Phi
        g1, g2 = self._Gam
        r1, r2 = self._Ramp
        A = np.array([[a, b, g1 - r1], [c, d, g2 - r2], [0.0, 0.0, 0.0]])
        return RateEstimatorForm(A, np.array([r1, r2, 1.0]), A[1].copy(), r2, np.zeros(3),
                                 np.array([1.0, 0.0, 1.0]), self.describe())

    def describe(self) -> dict:
        """Provenance."""
        return {"type": "high-gain observer", "cutoff_rad_s": self.cutoff_rad_s,
                "damping": self.damping, "gains": list(self.gains),
                "transfer_function": "wc^2 s / (s^2 + 2 zeta wc s + wc^2)"}
