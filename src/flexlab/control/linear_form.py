"""The linear form of a runtime controller, and a plain numpy executor of it.

Every controller the labs run in closed loop is, apart from the amplifier clip, a
discrete-time linear system: filtered derivatives, high-gain observers, the plain
integrator of the LQI, open-loop voltage sequences, the sweep's PD loop.  Written as
one :class:`LinearControllerForm`, compiled code (the closed-loop engine on the model,
the compiled twin) runs any of them exactly as the Python object does::

    u[k]   = C z[k] + Dy y[k] + Dr r[k]                   (the demand, before the clip)
    z[k+1] = A z[k] + By y[k] + Br r[k] + Bu sat(u[k])
    z[0]   = z0 + Z0y y[0]                                (initialised from the first reading)
    y[k]   = readings[positions][k] - (zero_at_start ? readings[positions][0] : 0)
    signal_j[k] = Sz_j z[k] + Sy_j y[k] + Sr_j r[k]       (the other recorded signals)

``sat(u)`` is what the rig applied: the clip to ``+-max_voltage_V``, or 0 V once the
loop has stopped the run.  A controller offers ``linear_form(n_samples)`` when it is
linear with its current options and returns ``None`` otherwise; a velocity estimator
offers a :class:`RateEstimatorForm` (one position in, one rate out) that the state
feedback assembles into its own form.

Examples
--------
>>> import numpy as np
>>> from flexlab.control.state_feedback import OpenLoop
>>> form = OpenLoop([1.0, 12.0, -3.0]).linear_form(4)
>>> out = execute_form(form, {}, max_voltage_V=10.0)
>>> out.demand.tolist(), out.applied.tolist()
([1.0, 12.0, -3.0, 0.0], [1.0, 10.0, -3.0, 0.0])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FormOutput", "LinearControllerForm", "RateEstimatorForm", "execute_form",
           "padded", "state_feedback_form"]


def _arr(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    a = np.ascontiguousarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"linear form: {name} must have shape {shape}; got {a.shape}")
    return a


@dataclass(frozen=True, eq=False)
class LinearControllerForm:
    """A controller as one discrete-time linear system (see the module doc).

    Attributes
    ----------
    positions : tuple of str
        The readings used, in order (``p`` of them).
    zero_at_start : tuple of bool
        Per position: subtract its first reading.
    A, By, Br, Bu, C, Dy, Dr, z0, Z0y : ndarray
        Shapes ``(m, m)``, ``(m, p)``, ``(m, q)``, ``(m,)``, ``(m,)``, ``(p,)``,
        ``(q,)``, ``(m,)``, ``(m, p)``.
    reference : ndarray, shape (N, q)
        ``r[k]`` for every sample (setpoint, open-loop volts, ...).
    signals : mapping
        ``name -> (Sz (m,), Sy (p,), Sr (q,))``, in the order the controller's
        ``step()`` returns them (the voltage demand included).
    description : mapping
        Provenance of the controller.
    """

    positions: tuple[str, ...]
    zero_at_start: tuple[bool, ...]
    A: np.ndarray
    By: np.ndarray
    Br: np.ndarray
    Bu: np.ndarray
    C: np.ndarray
    Dy: np.ndarray
    Dr: np.ndarray
    z0: np.ndarray
    Z0y: np.ndarray
    reference: np.ndarray
    signals: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    description: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        pos = tuple(str(p) for p in self.positions)
        zero = tuple(bool(z) for z in self.zero_at_start)
        if len(zero) != len(pos):
            raise ValueError(f"linear form: zero_at_start needs {len(pos)} flags, one per "
                             f"position; got {len(zero)}")
        ref = np.ascontiguousarray(self.reference, dtype=float)
        if ref.ndim != 2:
            raise ValueError(f"linear form: reference must be (N, q); got shape {ref.shape}")
        m, p, q = np.shape(self.A)[0] if np.ndim(self.A) == 2 else -1, len(pos), ref.shape[1]
        if m < 0:
            raise ValueError(f"linear form: A must be square (m, m); got {np.shape(self.A)}")
        set_ = object.__setattr__
        set_(self, "positions", pos)
        set_(self, "zero_at_start", zero)
        set_(self, "reference", ref)
        for name, shape in (("A", (m, m)), ("By", (m, p)), ("Br", (m, q)), ("Bu", (m,)),
                            ("C", (m,)), ("Dy", (p,)), ("Dr", (q,)), ("z0", (m,)),
                            ("Z0y", (m, p))):
            set_(self, name, _arr(getattr(self, name), shape, name))
        sig = {}
        for name, rows in self.signals.items():
            sz, sy, sr = rows
            sig[str(name)] = (_arr(sz, (m,), f"signal {name!r} Sz"),
                              _arr(sy, (p,), f"signal {name!r} Sy"),
                              _arr(sr, (q,), f"signal {name!r} Sr"))
        set_(self, "signals", sig)
        set_(self, "description", dict(self.description))

    @property
    def n_states(self) -> int:
        """``m``, the controller's state size."""
        return self.A.shape[0]

    @property
    def n_samples(self) -> int:
        """``N``, the samples the reference covers."""
        return self.reference.shape[0]

    def signal_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``Sz (s, m)``, ``Sy (s, p)``, ``Sr (s, q)`` stacked in signal order."""
        m, p, q = self.n_states, len(self.positions), self.reference.shape[1]
        rows = list(self.signals.values())
        if not rows:
            return np.zeros((0, m)), np.zeros((0, p)), np.zeros((0, q))
        return tuple(np.array([r[i] for r in rows]).reshape(len(rows), d)
                     for i, d in enumerate((m, p, q)))


@dataclass(frozen=True, eq=False)
class RateEstimatorForm:
    """A one-position velocity estimator as a linear system.

    ``v[k] = c z[k] + d y[k]``, ``z[k+1] = A z[k] + b y[k]``, ``z[0] = z0 + z0y y[0]``.
    """

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    z0: np.ndarray
    z0y: np.ndarray
    description: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        m = np.shape(self.A)[0]
        for name, shape in (("A", (m, m)), ("b", (m,)), ("c", (m,)), ("z0", (m,)),
                            ("z0y", (m,))):
            object.__setattr__(self, name, _arr(getattr(self, name), shape, name))
        object.__setattr__(self, "d", float(self.d))


def padded(values, n_samples: int, *, fill: float | None = None) -> np.ndarray:
    """``values`` cut or extended to ``n_samples`` (by ``fill``, or by the last value)."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size >= n_samples:
        return v[:n_samples].copy()
    pad = (v[-1] if v.size else 0.0) if fill is None else fill
    return np.concatenate([v, np.full(n_samples - v.size, pad)])


def state_feedback_form(*, reference_gain: float, position_gains: Sequence[float],
                        rate_gains: Sequence[float], estimators: Sequence[RateEstimatorForm],
                        positions: Sequence[str], zero_at_start: Sequence[bool],
                        reference: np.ndarray, reference_signal: str,
                        integral: tuple[float, int, float] | None = None,
                        description: Mapping[str, Any] | None = None
                        ) -> LinearControllerForm:
    """The form of ``u = kr r - sum_i kp_i y_i - sum_i kv_i v_i (+ ki I)``.

    ``v_i`` is the rate estimate of position ``i`` (one estimator per position);
    ``integral = (ki, j, T)`` adds ``I[k+1] = I[k] + T (r[k] - y_j[k])`` (forward Euler,
    ``I[0] = 0``) and the signal ``integral_error``, the integral after the sample.
    The signals, in order: ``reference_signal`` (``r``), ``voltage_demand``, the rates
    (``{position}_dot``) and ``integral_error``.

    Examples
    --------
    ``u = K (x_d - x)`` on ``[theta, alpha]`` with ``x_d = [r, 0]``: ``reference_gain=K0``,
    ``position_gains=(K0, K1)``, ``rate_gains=(K2, K3)``.
    """
    p = len(positions)
    sizes = [e.A.shape[0] for e in estimators]
    m = sum(sizes) + (1 if integral is not None else 0)
    A, By, Br, C = np.zeros((m, m)), np.zeros((m, p)), np.zeros((m, 1)), np.zeros(m)
    z0, Z0y = np.zeros(m), np.zeros((m, p))
    Dy = -np.asarray(position_gains, dtype=float).copy()
    rates = {}
    o = 0
    for i, (e, mi) in enumerate(zip(estimators, sizes, strict=True)):
        s = slice(o, o + mi)
        A[s, s], By[s, i], z0[s], Z0y[s, i] = e.A, e.b, e.z0, e.z0y
        C[s] = -float(rate_gains[i]) * e.c
        Dy[i] -= float(rate_gains[i]) * e.d
        sz, sy = np.zeros(m), np.zeros(p)
        sz[s], sy[i] = e.c, e.d
        rates[f"{positions[i]}_dot"] = (sz, sy, np.zeros(1))
        o += mi
    Dr = np.array([float(reference_gain)])
    if integral is not None:
        ki, j, T = integral
        A[o, o], By[o, j], Br[o, 0], C[o] = 1.0, -T, T, ki
    signals = {reference_signal: (np.zeros(m), np.zeros(p), np.ones(1)),
               "voltage_demand": (C.copy(), Dy.copy(), Dr.copy()), **rates}
    if integral is not None:
        sz, sy = np.zeros(m), np.zeros(p)
        sz[o], sy[integral[1]] = 1.0, -integral[2]
        signals["integral_error"] = (sz, sy, np.array([integral[2]]))
    ref = np.asarray(reference, dtype=float).reshape(-1, 1)
    return LinearControllerForm(tuple(positions), tuple(zero_at_start), A, By, Br, np.zeros(m),
                                C, Dy, Dr, z0, Z0y, ref, signals, dict(description or {}))


@dataclass(frozen=True, eq=False)
class FormOutput:
    """What :func:`execute_form` computed for each sample."""

    demand: np.ndarray
    applied: np.ndarray
    signals: dict[str, np.ndarray]
    zeros: dict[str, float]


def execute_form(form: LinearControllerForm, readings: Mapping[str, Sequence[float]], *,
                 max_voltage_V: float | None = None, applied: Sequence[float] | None = None,
                 n_samples: int | None = None) -> FormOutput:
    """Run a form against recorded readings (the reference executor, plain numpy).

    Parameters
    ----------
    form : LinearControllerForm
    readings : mapping
        ``name -> (N,)`` for every position of the form.
    max_voltage_V : float, optional
        The clip of ``sat(u)`` (no clip when ``None``).
    applied : sequence, optional
        The voltages the rig applied instead (they replace ``sat(u)``).
    n_samples : int, optional
        Samples to run (default: the readings' length, or the reference's with no
        positions).

    Returns
    -------
    FormOutput
        The demand, the applied voltage, every signal and the zeros taken.
    """
    p = len(form.positions)
    if n_samples is None:
        n_samples = (len(readings[form.positions[0]]) if p else form.n_samples)
    N = int(n_samples)
    if N > form.n_samples:
        raise ValueError(f"the form's reference covers {form.n_samples} samples; {N} asked")
    Y = np.zeros((N, p))
    for i, name in enumerate(form.positions):
        Y[:, i] = np.asarray(readings[name], dtype=float)[:N]
    zeros = {}
    for i, name in enumerate(form.positions):
        if form.zero_at_start[i] and N:
            zeros[name] = float(Y[0, i])
            Y[:, i] = Y[:, i] - zeros[name]
    R = form.reference
    Sz, Sy, Sr = form.signal_matrices()
    demand, sat = np.zeros(N), np.zeros(N)
    sig = np.zeros((N, Sz.shape[0]))
    z = form.z0 + form.Z0y @ Y[0] if N else form.z0.copy()
    vmax = np.inf if max_voltage_V is None else float(max_voltage_V)
    for k in range(N):
        y, r = Y[k], R[k]
        u = form.C @ z + form.Dy @ y + form.Dr @ r
        demand[k] = u
        sig[k] = Sz @ z + Sy @ y + Sr @ r
        sat[k] = float(applied[k]) if applied is not None else min(max(u, -vmax), vmax)
        z = form.A @ z + form.By @ y + form.Br @ r + form.Bu * sat[k]
    names = list(form.signals)
    return FormOutput(demand, sat, {n: sig[:, j] for j, n in enumerate(names)}, zeros)
