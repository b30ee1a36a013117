"""Velocity from a measured angle: a derivative with a first-order low-pass.

The continuous filter is ``H(s) = wc s / (s + wc)``, discretized with the
bilinear (Tustin) transform at the controller's sample time::

    v[k] = a v[k-1] + b (y[k] - y[k-1]),  a = (2 - wc T)/(2 + wc T),  b = 2 wc/(2 + wc T)

This is what the workbooks' "derivative + high-pass filter" blocks do.  The
first sample only initialises the filter (its velocity is zero).
"""

from __future__ import annotations

import math

import numpy as np

from flexlab.control.linear_form import RateEstimatorForm


class FilteredDerivative:
    """Discrete filtered differentiator.

    Parameters
    ----------
    sample_time_s : float
        Controller sample time.
    cutoff_rad_s : float
        Filter bandwidth ``wc`` in rad/s.
    """

    def __init__(self, *, sample_time_s: float, cutoff_rad_s: float) -> None:
        if not sample_time_s > 0:
            raise ValueError(f"sample time must be positive; got {sample_time_s}")
        if not cutoff_rad_s > 0:
            raise ValueError(f"derivative filter cut-off must be positive; got {cutoff_rad_s}")
        if cutoff_rad_s * sample_time_s >= 2.0:
            raise ValueError(
                f"derivative filter cut-off {cutoff_rad_s:g} rad/s is too high for a "
                f"{sample_time_s:g} s sample time (keep it below {2 / sample_time_s:g} rad/s)")
        wt = cutoff_rad_s * sample_time_s
        self.a = (2.0 - wt) / (2.0 + wt)
        self.b = 2.0 * cutoff_rad_s / (2.0 + wt)
        self.cutoff_rad_s = cutoff_rad_s
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._prev: float | None = None
        self._v = 0.0

    def __call__(self, y: float) -> float:
        """Feed one sample, return the velocity estimate."""
        if self._prev is None or not math.isfinite(self._prev):
            self._prev = y
            return 0.0
        self._v = self.a * self._v + self.b * (y - self._prev)
        self._prev = y
        return self._v

    def linear_form(self) -> RateEstimatorForm:
        """The filter as a linear system on ``z = [v[k-1], y[k-1]]``.

        ``v[k] = a z_1 + b (y[k] - z_2)``; the first sample sets ``z = [0, y[0]]``, so its
        velocity is zero.

        Examples
        --------
        >>> f = FilteredDerivative(sample_time_s=1e-3, cutoff_rad_s=100.0).linear_form()
        >>> f.c.tolist() == [f.A[0, 0], f.A[0, 1]], f.z0y.tolist()
        (True, [0.0, 1.0])
        """
        a, b = self.a, self.b
        return RateEstimatorForm(np.array([[a, -b], [0.0, 0.0]]), np.array([b, 1.0]),
                                 np.array([a, -b]), b, np.zeros(2), np.array([0.0, 1.0]),
                                 {"type": "filtered derivative", "cutoff_rad_s": self.cutoff_rad_s})
