"""State feedback ``u = K (x_d - x)`` on measured angles, and open-loop voltage commands.

A controller here is a small stateful object with ``reset()`` and
``step(k, readings) -> (voltage, signals)``: ``k`` is the sample index,
``readings`` the rig's sensor readings, and ``signals`` what to record besides the
voltage (setpoint, velocity estimates, the unsaturated demand).  The same object
runs on the virtual twin and on a real rig.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flexlab.control.derivative import FilteredDerivative
from flexlab.control.linear_form import (
    LinearControllerForm,
    RateEstimatorForm,
    padded,
    state_feedback_form,
)

#: Default bandwidth of the velocity filters (rad/s).
DEFAULT_DERIVATIVE_CUTOFF_RAD_S = 2 * np.pi * 50.0


class OpenLoop:
    """Apply a precomputed voltage sequence (one value per sample)."""

    def __init__(self, voltage: Sequence[float]) -> None:
        self.voltage = np.asarray(voltage, dtype=float)

    def reset(self) -> None:
        """Nothing to reset."""

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage for sample ``k``."""
        v = float(self.voltage[k]) if k < self.voltage.size else 0.0
        return v, {"voltage_demand": v}

    def linear_form(self, n_samples: int) -> LinearControllerForm:
        """The voltage sequence as a form: no state, ``u = r`` (zero past its end).

        Examples
        --------
        >>> OpenLoop([1.0, 2.0]).linear_form(3).reference[:, 0].tolist()
        [1.0, 2.0, 0.0]
        """
        ref = padded(self.voltage, n_samples, fill=0.0)[:, None]
        e = np.zeros(0)
        return LinearControllerForm((), (), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 1)),
                                    e, e, e, np.ones(1), e, np.zeros((0, 0)), ref,
                                    {"voltage_demand": (e, e, np.ones(1))},
                                    {"type": "open loop"})


class StateFeedback:
    """Full- or partial-state feedback on the measured angles.

    The positions come from the sensors; the velocities from
    :class:`FilteredDerivative`.  The reference state is ``[setpoint, 0, ..., 0]``.

    Parameters
    ----------
    gain : sequence of float
        ``K``, one entry per state ``[pos_1, ..., pos_p, vel_1, ..., vel_p]``.
    positions : sequence of str
        Names of the measured positions, in state order (e.g. ``("theta", "alpha")``).
    setpoint : sequence of float
        Setpoint of the first position, one value per sample.
    sample_time_s : float
        Controller sample time.
    derivative_cutoff_rad_s : float or sequence of float
        Bandwidth of the velocity filters, one for all or one per position.  A
        flexible structure needs a low one on its deflection: a strain gauge sees
        the higher bending modes amplified, and a wide-band rate estimate feeds
        them back (the rotary flexible link lab uses 2 pi 5 rad/s on alpha).
    partial : bool
        Partial-state feedback: keep the gains of the first position and its
        velocity, zero the others (workbook 000, sec. 3.4.3).
    zero_at_start : sequence of str
        Positions whose first reading is taken as their zero (the plant is at rest
        when the run starts), e.g. ``("alpha",)`` to null a strain-gauge offset the
        way the gauge module's offset adjustment would.  The zero is recorded.
    velocity_estimators : sequence, optional
        One estimator per position, used instead of the filtered derivatives: an
        object with ``reset()`` and ``__call__(position) -> velocity`` (one sample),
        e.g. an observer; its ``describe()`` (if any) is recorded.
    """

    def __init__(self, gain: Sequence[float], *, positions: Sequence[str],
                 setpoint: Sequence[float], sample_time_s: float,
                 derivative_cutoff_rad_s: float | Sequence[float] = DEFAULT_DERIVATIVE_CUTOFF_RAD_S,
                 partial: bool = False, zero_at_start: Sequence[str] = (),
                 velocity_estimators: Sequence[Any] | None = None) -> None:
        gain = np.asarray(gain, dtype=float).ravel()
        p = len(positions)
        if gain.size != 2 * p:
            raise ValueError(f"gain needs {2 * p} entries for positions {tuple(positions)}; "
                             f"got {gain.size}")
        if partial:
            gain = partial_state_gain(gain)
        self.gain = gain
        self.positions = tuple(positions)
        self.setpoint = np.asarray(setpoint, dtype=float)
        self.partial = partial
        unknown = set(zero_at_start) - set(self.positions)
        if unknown:
            raise ValueError(f"zero_at_start names unknown positions: {', '.join(sorted(unknown))}")
        self.zero_at_start = tuple(zero_at_start)
        self.zeros: dict[str, float] = {}
        cutoffs = np.broadcast_to(np.asarray(derivative_cutoff_rad_s, dtype=float), (p,))
        self.derivative_cutoff_rad_s = [float(c) for c in cutoffs]
        if velocity_estimators is not None:
            if len(velocity_estimators) != p:
                raise ValueError(f"need {p} velocity estimators, one per position; got "
                                 f"{len(velocity_estimators)}")
            self._diff = list(velocity_estimators)
            self.derivative_cutoff_rad_s = None
        else:
            self._diff = [FilteredDerivative(sample_time_s=sample_time_s, cutoff_rad_s=float(c))
                          for c in cutoffs]

    def reset(self) -> None:
        """Reset the velocity filters."""
        for d in self._diff:
            d.reset()
        self.zeros = {}

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Voltage demand for sample ``k`` from the readings."""
        ref = float(self.setpoint[min(k, self.setpoint.size - 1)])
        if k == 0 or not self.zeros:
            self.zeros = {name: readings[name] for name in self.zero_at_start}
        pos = [readings[name] - self.zeros.get(name, 0.0) for name in self.positions]
        vel = [d(y) for d, y in zip(self._diff, pos, strict=True)]
        x = pos + vel
        err = [ref - x[0]] + [-v for v in x[1:]]
        u = float(np.dot(self.gain, err))
        out = {"setpoint": ref, "voltage_demand": u}
        for name, v in zip(self.positions, vel, strict=True):
            out[f"{name}_dot"] = v
        return u, out

    def linear_form(self, n_samples: int) -> LinearControllerForm | None:
        """The controller as a :class:`LinearControllerForm` for ``n_samples`` samples.

        ``None`` when a velocity estimator offers no ``linear_form()``.

        Examples
        --------
        >>> c = StateFeedback([10, -20, 1, 0.5], positions=("theta", "alpha"),
        ...                   setpoint=[0.5], sample_time_s=1e-3, zero_at_start=("alpha",))
        >>> f = c.linear_form(100)
        >>> f.n_states, f.zero_at_start, list(f.signals)
        (4, (False, True), ['setpoint', 'voltage_demand', 'theta_dot', 'alpha_dot'])
        """
        estimators: list[RateEstimatorForm] = []
        for est in self._diff:
            make = getattr(est, "linear_form", None)
            form = make() if make is not None else None
            if form is None:
                return None
            estimators.append(form)
        p = len(self.positions)
        K = self.gain
        return state_feedback_form(
            reference_gain=K[0], position_gains=K[:p], rate_gains=K[p:], estimators=estimators,
            positions=self.positions,
            zero_at_start=[name in self.zero_at_start for name in self.positions],
            reference=padded(self.setpoint, n_samples), reference_signal="setpoint",
            description=self.describe())

    def linear_form_finished(self, zeros: dict[str, float]) -> None:
        """Take the zeros a compiled run of :meth:`linear_form` took (for :meth:`describe`)."""
        self.zeros = {name: float(zeros[name]) for name in self.zero_at_start}

    def describe(self) -> dict:
        """Provenance of the controller."""
        velocity = ("filtered derivative" if self.derivative_cutoff_rad_s is not None else
                    [getattr(e, "describe", lambda e=e: type(e).__name__)() for e in self._diff])
        return {"type": "partial-state feedback" if self.partial else "full-state feedback",
                "K": self.gain.tolist(), "derivative_cutoff_rad_s": self.derivative_cutoff_rad_s,
                "velocity_estimate": velocity,
                "zeroed_at_start": dict(self.zeros),
                "law": "u = K (x_d - x), x_d = [setpoint, 0, 0, 0]"}


def partial_state_gain(gain: Sequence[float]) -> np.ndarray:
    """Keep the first position's and its velocity's gains, zero the rest.

    For ``[theta, alpha, theta_dot, alpha_dot]`` this returns ``[k1, 0, k3, 0]``.
    """
    gain = np.asarray(gain, dtype=float).ravel().copy()
    p = gain.size // 2
    keep = np.zeros_like(gain, dtype=bool)
    keep[0] = keep[p] = True
    gain[~keep] = 0.0
    return gain
