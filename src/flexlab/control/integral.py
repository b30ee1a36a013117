"""State feedback for the two-cart plant: LQR tracking and LQI (integral action on x_2).

For the linear flexible joint the load cart ``x_2`` is the tracked output.  At rest
with the load cart at ``x_d`` the spring is relaxed, so the motorized cart is at
``x_d`` as well: the reference state is ``x_ref = [x_d, x_d, 0, 0]`` (both positions),
not ``[x_d, 0, 0, 0]``.  The control law is

``u = K (x_ref - x) + Ki * z``,  ``z[k+1] = z[k] + T (x_d[k] - x_2[k])``

with ``Ki = 0`` for plain LQR.  The demand of sample ``k`` uses the integral of the
samples before it (a forward-Euler sum at the sample time ``T``).

The default integrator is the workbook's (lab 004, in-lab steps 11-13): a plain
integrator on the load cart's error, every sample, with nothing held or reset.  Other
integrators are named options (:data:`INTEGRATORS`), never the default; the controller's
:meth:`~IntegralStateFeedback.describe` says which one ran:

* ``"conditional"``: integrates only while ``|x_d - x_2| <= integral_band``
  (optionally restarting from zero at each setpoint change);
* ``"delayed"``: restarts from zero at each setpoint change and integrates once the
  setpoint has been constant for ``integral_delay_s`` (the state feedback moves the
  carts; the integrator removes the offset the Coulomb friction leaves);
* and, with any of them, ``anti_windup=True``: the integral is held while the demand
  is beyond the amplifier limit and the error would push it further.

Why the plain integrator cannot meet lab 004's overshoot specification on a square wave
(the net error area of every step is zero) is in ``docs/labs/linear-flexible-joint.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.linear_form import LinearControllerForm, padded, state_feedback_form

#: Default velocity filter bandwidth of both carts (rad/s).
DEFAULT_CUTOFF_RAD_S = 2 * np.pi * 50.0

#: The integrators, by name: what each one does.  ``"plain"`` is the workbook's.
INTEGRATORS = {
    "plain": "plain integrator of x_d - x_2 every sample (the workbook's LQI, lab 004 "
             "in-lab steps 11-13)",
    "conditional": "conditional integration: only while |x_d - x_2| is within the band",
    "delayed": "delayed integration: restarts from zero at each setpoint change and "
               "integrates once the setpoint has been constant for the delay",
}


class IntegralStateFeedback:
    """Full-state feedback on ``[x_c, x_2, x_c_dot, x_2_dot]`` with optional integral action.

    Parameters
    ----------
    gain : sequence of float
        ``K``, four entries in state order.
    integral_gain : float
        ``Ki`` (V per m*s) on the integral of the load-cart error; 0 for plain LQR.
    setpoint : sequence of float
        Load-cart setpoint ``x_d`` (m), one value per sample (the last one is held).
    sample_time_s : float
        Controller sample time.
    positions : sequence of str
        Names of the two measured positions (motorized cart first, tracked cart second).
    derivative_cutoff_rad_s : float or sequence of float
        Bandwidth of the velocity filters (:class:`FilteredDerivative`).
    integrator : {"plain", "conditional", "delayed"}
        Which integrator (:data:`INTEGRATORS`); ``"plain"`` is the workbook's.
    integral_band : float, optional
        Error band (m) of the ``"conditional"`` integrator (required by it, refused
        by the others).
    integral_delay_s : float, optional
        Delay after each setpoint change of the ``"delayed"`` integrator (required by
        it, refused by the others); rounded to whole samples.
    reset_on_setpoint_change : bool
        ``"conditional"`` only: restart the integral from zero at each new level.
    anti_windup : bool
        Hold the integral while ``|u| >= max_voltage_V`` and the error pushes further.
    max_voltage_V : float or None
        Amplifier limit used by the anti-windup (``None``: no limit known).

    Examples
    --------
    >>> c = IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02] * 3,
    ...                           sample_time_s=1e-3)
    >>> round(c.step(0, {"x_c": 0.0, "x_2": 0.0})[0], 3)
    3.0
    >>> c.describe()["integrator"], c.linear_form(3) is not None
    ('plain', True)
    """

    def __init__(self, gain: Sequence[float], *, integral_gain: float = 0.0,
                 setpoint: Sequence[float], sample_time_s: float,
                 positions: Sequence[str] = ("x_c", "x_2"),
                 derivative_cutoff_rad_s: float | Sequence[float] = DEFAULT_CUTOFF_RAD_S,
                 integrator: str = "plain", integral_band: float | None = None,
                 integral_delay_s: float | None = None,
                 reset_on_setpoint_change: bool = False, anti_windup: bool = False,
                 max_voltage_V: float | None = 10.0) -> None:
        gain = np.asarray(gain, dtype=float).ravel()
        if gain.size != 4 or len(positions) != 2:
            raise ValueError(f"need 4 gains for two positions; got {gain.size} gains and "
                             f"positions {tuple(positions)}")
        ki = float(integral_gain)
        if not math.isfinite(ki):
            raise ValueError(f"integral gain must be finite; got {integral_gain!r}")
        if not sample_time_s > 0:
            raise ValueError(f"sample time must be positive; got {sample_time_s!r}")
        _check_integrator(integrator, integral_band, integral_delay_s, reset_on_setpoint_change)
        if anti_windup and not (max_voltage_V is not None and max_voltage_V > 0):
            raise ValueError(f"anti-windup needs a positive max_voltage_V; got {max_voltage_V!r}")
        self.gain = gain
        self.integral_gain = ki
        self.setpoint = np.asarray(setpoint, dtype=float).ravel()
        if self.setpoint.size == 0:
            raise ValueError("setpoint needs at least one value")
        self.sample_time_s = float(sample_time_s)
        self.positions = tuple(positions)
        self.integrator = integrator
        self.integral_band = None if integral_band is None else float(integral_band)
        self.integral_delay_s = None if integral_delay_s is None else float(integral_delay_s)
        self._delay_samples = (0 if integral_delay_s is None
                               else int(round(integral_delay_s / sample_time_s)))
        self.reset_on_setpoint_change = bool(reset_on_setpoint_change)
        self.anti_windup = bool(anti_windup)
        self.max_voltage_V = math.inf if max_voltage_V is None else float(max_voltage_V)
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
        self.held_samples = 0
        self.resets = 0
        self._last_ref: float | None = None
        self._k_change = 0

    def _restarts(self, k: int, ref: float) -> bool:
        """Whether the integral restarts at this sample (a new setpoint level)."""
        changed = self._last_ref is not None and ref != self._last_ref
        self._last_ref = ref
        if changed:
            self._k_change = k
        return changed and (self.integrator == "delayed" or self.reset_on_setpoint_change)

    def _integrates(self, k: int, err: float) -> bool:
        """Whether the named option lets the integral take this sample's error."""
        if self.integrator == "conditional":
            return abs(err) <= self.integral_band
        if self.integrator == "delayed":
            return k - self._k_change >= self._delay_samples
        return True

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage demand for sample ``k`` from the two encoder readings."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        if self._restarts(k, ref):
            self.integral = 0.0
            self.resets += 1
        xc, x2 = readings[self.positions[0]], readings[self.positions[1]]
        vc, v2 = self._diff[0](xc), self._diff[1](x2)
        k1, k2, k3, k4 = self._k
        err = ref - x2
        u = k1 * (ref - xc) + k2 * err - k3 * vc - k4 * v2 + self.integral_gain * self.integral
        vmax = self.max_voltage_V
        if self.anti_windup and abs(u) >= vmax and err * self.integral_gain * u > 0:
            self.windup_samples += 1
        elif not self._integrates(k, err):
            self.held_samples += 1
        else:
            self.integral += err * self.sample_time_s
        p0, p1 = self.positions
        return u, {"x_d": ref, "voltage_demand": u, f"{p0}_dot": vc, f"{p1}_dot": v2,
                   "integral_error": self.integral}

    @property
    def is_linear(self) -> bool:
        """True with the workbook's plain integrator and no anti-windup."""
        return self.integrator == "plain" and not self.anti_windup

    def linear_form(self, n_samples: int) -> LinearControllerForm | None:
        """The controller as a :class:`LinearControllerForm` over ``n_samples`` samples.

        ``None`` when a named integrator option or the anti-windup makes it nonlinear.

        Examples
        --------
        >>> c = IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02],
        ...                           sample_time_s=1e-3)
        >>> list(c.linear_form(10).signals)
        ['x_d', 'voltage_demand', 'x_c_dot', 'x_2_dot', 'integral_error']
        >>> IntegralStateFeedback([100, 50, 10, 5], integral_gain=200.0, setpoint=[0.02],
        ...                       sample_time_s=1e-3, anti_windup=True).linear_form(10) is None
        True
        """
        if not self.is_linear:
            return None
        if n_samples < 1:
            raise ValueError(f"n_samples must be at least 1; got {n_samples!r}")
        k1, k2, k3, k4 = self._k
        return state_feedback_form(
            reference_gain=k1 + k2, position_gains=(k1, k2), rate_gains=(k3, k4),
            estimators=[d.linear_form() for d in self._diff], positions=self.positions,
            zero_at_start=(False, False), reference=padded(self.setpoint, n_samples),
            reference_signal="x_d", integral=(self.integral_gain, 1, self.sample_time_s),
            description=self.describe())

    def describe(self) -> dict:
        """Provenance of the controller: gains, the integrator used and what it did."""
        integral = bool(self.integral_gain)
        kind = "LQI (state feedback + integral of the load-cart error)" if integral \
            else "LQR state feedback"
        return {"type": kind, "K": self.gain.tolist(), "Ki": self.integral_gain,
                "derivative_cutoff_rad_s": self.derivative_cutoff_rad_s,
                "integrator": self.integrator if integral else "none",
                "integrator_rule": INTEGRATORS[self.integrator] if integral else "none",
                "workbook_integrator": self.integrator == "plain" and not self.anti_windup,
                "integral_band_m": self.integral_band,
                "integral_delay_s": self.integral_delay_s,
                "reset_on_setpoint_change": (self.reset_on_setpoint_change
                                             or self.integrator == "delayed"),
                "anti_windup": (f"integral held while |u| >= {self.max_voltage_V:g} V and the "
                                "error pushes further" if self.anti_windup else "none"),
                "windup_samples": self.windup_samples, "held_samples": self.held_samples,
                "integral_restarts": self.resets,
                "law": "u = K (x_ref - x) + Ki * integral(x_d - x_2) dt, "
                       "x_ref = [x_d, x_d, 0, 0]"}


def _check_integrator(integrator: str, band: float | None, delay: float | None,
                      reset: bool) -> None:
    """One clear ValueError for an unknown integrator or options it does not take."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; choose one of "
                         f"{', '.join(INTEGRATORS)}")
    if (band is not None) != (integrator == "conditional"):
        raise ValueError("integral_band belongs to the 'conditional' integrator (and it needs "
                         f"one); got integrator={integrator!r}, integral_band={band!r}")
    if band is not None and not (math.isfinite(band) and band > 0):
        raise ValueError(f"integral_band must be positive; got {band!r}")
    if (delay is not None) != (integrator == "delayed"):
        raise ValueError("integral_delay_s belongs to the 'delayed' integrator (and it needs "
                         f"one); got integrator={integrator!r}, integral_delay_s={delay!r}")
    if delay is not None and not (math.isfinite(delay) and delay >= 0):
        raise ValueError(f"integral_delay_s must be zero or positive; got {delay!r}")
    if reset and integrator != "conditional":
        raise ValueError("reset_on_setpoint_change is an option of the 'conditional' integrator "
                         f"(the 'delayed' one always restarts); got integrator={integrator!r}")
