"""Steady-state Kalman filter of a lumped model at the loop's sample time.

For the exact zero-order-hold discretization ``x[k+1] = Ad x[k] + Bd (u[k] + w[k]) +
G a[k]``, ``y[k] = C x[k] + v[k]`` with white noises

* ``w`` on the input (a voltage-equivalent torque disturbance: friction the model does
  not have, gear and motor constants that differ from the catalog), standard deviation
  ``input_noise`` per sample, held over the sample like ``u``;
* ``a`` on each velocity (an acceleration the model does not predict, e.g. the link's
  unmodelled bending), ``acceleration_noise`` per velocity state, entering as
  ``[dt^2/2, dt]`` on the (position, velocity) pair;
* ``v`` on each measured angle (encoder quantization, gauge noise), ``measurement_noise``,

the filter's steady-state gain comes from the discrete algebraic Riccati equation
(``scipy.linalg.solve_discrete_are``).  It is used in *current-estimate* form so the
feedback of sample ``k`` uses the reading of sample ``k`` (no extra sample of delay)::

    x_pred[k] = Ad x_hat[k-1] + Bd sat(u[k-1])
    x_hat[k]  = x_pred[k] + L (y[k] - C x_pred[k]),   L = P C' (C P C' + Rv)^-1

with ``P`` the a-priori error covariance.  The estimator's poles are the eigenvalues of
``Ad (I - L C)``.  :func:`encoder_noise_rad` and :func:`gauge_noise_rad` give the
measurement noises from the sensors' specifications.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flexlab.errors import DesignError
from flexlab.linear import LinearModel, poles_to_pairs

#: Gauge noise of the FLEXGAGE channel assumed by the twin (V RMS), see docs/virtual-rig.md.
GAUGE_NOISE_V = 0.007


def encoder_noise_rad(counts_per_rev: int = 4096) -> float:
    """Standard deviation of a quantized angle: one count ``2 pi / counts`` over ``sqrt(12)``.

    Examples
    --------
    >>> round(encoder_noise_rad(4096) * 1e4, 4)
    4.4282
    """
    if not (isinstance(counts_per_rev, (int, np.integer)) and counts_per_rev > 0):
        raise DesignError(f"counts per revolution must be a positive integer; got "
                          f"{counts_per_rev!r}")
    return 2.0 * math.pi / counts_per_rev / math.sqrt(12.0)


def gauge_noise_rad(noise_V: float = GAUGE_NOISE_V, rad_per_V: float = 0.0606,
                    adc_range_V: float = 10.0, adc_bits: int = 16) -> float:
    """Standard deviation of the strain-gauge angle: white noise plus the ADC's quantization.

    Examples
    --------
    >>> round(gauge_noise_rad() * 1e4, 3)  # 7 mV RMS and 16 bits over +-10 V, x 0.0606 rad/V
    4.242
    """
    lsb = 2.0 * adc_range_V / 2**adc_bits
    return rad_per_V * math.sqrt(noise_V**2 + lsb**2 / 12.0)


@dataclass(frozen=True, eq=False)
class KalmanDesign:
    """A steady-state Kalman filter of a model at a sample time (see the module docstring).

    Attributes
    ----------
    Ad, Bd, C : ndarray
        The discrete model (ZOH): ``(n, n)``, ``(n,)``, ``(p, n)``.
    L : ndarray
        Filter gain of the current-estimate form, ``(n, p)``.
    P : ndarray
        A-priori steady-state error covariance.
    sample_time_s : float
    input_noise : float
        Standard deviation of the input disturbance per sample (input unit, V).
    acceleration_noise : tuple of float
        Standard deviation of the white acceleration on each velocity state (rad/s^2).
    measurement_noise : tuple of float
        Standard deviation of each measured output.
    states, outputs : tuple of str
    model_name : str
    """

    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    L: np.ndarray
    P: np.ndarray
    sample_time_s: float
    input_noise: float
    acceleration_noise: tuple[float, ...]
    measurement_noise: tuple[float, ...]
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    model_name: str = ""

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``Ad (I - L C)`` (the estimation error's dynamics, z-plane)."""
        n = self.Ad.shape[0]
        p = np.linalg.eigvals(self.Ad @ (np.eye(n) - self.L @ self.C))
        return p[np.argsort(-np.abs(p))]

    @property
    def poles_rad_s(self) -> np.ndarray:
        """The estimator's poles mapped to the s-plane, ``ln(z) / T`` (rad/s)."""
        return np.log(self.poles.astype(complex)) / self.sample_time_s

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {
            "method": "steady-state Kalman filter, current-estimate form, exact ZOH model at "
                      f"{self.sample_time_s:g} s (scipy.linalg.solve_discrete_are)",
            "model": self.model_name, "states": list(self.states), "outputs": list(self.outputs),
            "sample_time_s": self.sample_time_s, "input_noise_V": self.input_noise,
            "acceleration_noise_rad_s2": list(self.acceleration_noise),
            "measurement_noise": dict(zip(self.outputs, self.measurement_noise, strict=True)),
            "L": self.L.tolist(), "poles_z": poles_to_pairs(self.poles),
            "poles_rad_s": poles_to_pairs(self.poles_rad_s),
        }


def _positive(name: str, values: Sequence[float], count: int, *, allow_zero: bool) -> tuple:
    vals = tuple(float(v) for v in values)
    if len(vals) != count:
        raise DesignError(f"{name} needs {count} values; got {len(vals)}")
    for v in vals:
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise DesignError(f"{name} must be {'zero or ' if allow_zero else ''}positive "
                              f"standard deviations; got {', '.join(f'{x:g}' for x in vals)}")
    return vals


def kalman_filter(model: LinearModel, *, sample_time_s: float,
                  measurement_noise: Sequence[float], input_noise: float,
                  acceleration_noise: Sequence[float] | float = 0.0) -> KalmanDesign:
    """Design the steady-state Kalman filter of ``model`` at ``sample_time_s``.

    Parameters
    ----------
    model : LinearModel
        Continuous-time, single input, states ``[positions..., velocities...]`` (the
        acceleration noise acts on the second half).
    sample_time_s : float
        The loop's sample time.
    measurement_noise : sequence of float
        Standard deviation of each output (e.g. :func:`encoder_noise_rad`,
        :func:`gauge_noise_rad`); all positive.
    input_noise : float
        Standard deviation (input unit, V) of the input disturbance per sample; positive.
    acceleration_noise : float or sequence of float
        Standard deviation (rad/s^2) of a white acceleration on each velocity state.

    Returns
    -------
    KalmanDesign

    Raises
    ------
    DesignError
        For a discrete or multi-input model, bad noise values, or no stabilizing solution.

    Examples
    --------
    >>> from flexlab.params import rotary_flexible_link_nominal
    >>> from flexlab.plants.rotary_flexible_link import linear_model
    >>> kf = kalman_filter(linear_model(rotary_flexible_link_nominal()), sample_time_s=1e-3,
    ...                    measurement_noise=[encoder_noise_rad(), gauge_noise_rad()],
    ...                    input_noise=1.0)
    >>> bool(np.all(np.abs(kf.poles) < 1))
    True
    """
    if model.dt is not None:
        raise DesignError("kalman_filter() discretizes a continuous model; pass the "
                          "continuous one")
    n, m = model.B.shape
    if m != 1:
        raise DesignError(f"the estimator takes a single input; the model has {m}")
    if not (isinstance(sample_time_s, (int, float)) and math.isfinite(sample_time_s)
            and sample_time_s > 0):
        raise DesignError(f"sample time must be positive; got {sample_time_s!r}")
    p = model.C.shape[0]
    rv = _positive("measurement_noise", measurement_noise, p, allow_zero=False)
    (qu,) = _positive("input_noise", [input_noise], 1, allow_zero=False)
    if n % 2:
        raise DesignError(f"the estimator expects states [positions, velocities]; the model "
                          f"has {n}")
    acc = np.broadcast_to(np.asarray(acceleration_noise, dtype=float), (n // 2,))
    qa = _positive("acceleration_noise", acc, n // 2, allow_zero=True)
    disc = model.discretize(float(sample_time_s))
    Ad, Bd, C = np.asarray(disc.A), np.asarray(disc.B)[:, 0], np.asarray(model.C)
    dt = float(sample_time_s)
    Qw = qu**2 * np.outer(Bd, Bd)
    for i, s in enumerate(qa):
        g = np.zeros(n)
        g[i], g[n // 2 + i] = 0.5 * dt**2, dt
        Qw += s**2 * np.outer(g, g)
    Rv = np.diag(np.square(rv))
    try:
        P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Qw, Rv)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError("no stabilizing Kalman filter for these noises: check that every "
                          "mode is seen by an output") from exc
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + Rv)
    design = KalmanDesign(Ad=Ad, Bd=Bd, C=C, L=L, P=P, sample_time_s=dt, input_noise=qu,
                          acceleration_noise=qa, measurement_noise=rv, states=model.states,
                          outputs=model.outputs, model_name=model.name)
    if not np.all(np.abs(design.poles) < 1.0):
        raise DesignError("the Kalman filter is not stable for these noises")
    return design


@dataclass(frozen=True)
class KalmanSettings:
    """The noise intensities a lab designs its Kalman filter from, and why.

    Attributes
    ----------
    input_noise_V : float
        Standard deviation of the input disturbance per sample (V).
    acceleration_noise_rad_s2 : tuple of float
        Per velocity state (rad/s^2).
    measurement_noise_rad : tuple of float
        Per measured angle (rad).
    reasons : tuple of str
        Where each number comes from.
    """

    input_noise_V: float
    acceleration_noise_rad_s2: tuple[float, ...]
    measurement_noise_rad: tuple[float, ...]
    reasons: tuple[str, ...] = ()

    def design(self, model: LinearModel, *, sample_time_s: float) -> KalmanDesign:
        """The filter of ``model`` at ``sample_time_s`` with these noises."""
        return kalman_filter(model, sample_time_s=sample_time_s,
                             measurement_noise=self.measurement_noise_rad,
                             input_noise=self.input_noise_V,
                             acceleration_noise=self.acceleration_noise_rad_s2)

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {"input_noise_V": self.input_noise_V,
                "acceleration_noise_rad_s2": list(self.acceleration_noise_rad_s2),
                "measurement_noise_rad": list(self.measurement_noise_rad),
                "reasons": list(self.reasons)}
