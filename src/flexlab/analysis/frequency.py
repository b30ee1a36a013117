"""Frequency-domain analysis of a state-feedback loop: bandwidth, margins, Bode data.

For the plant ``x' = A x + B u`` and the lab's control law ``u = K (x_d - x)`` with
``x_d = [theta_d, 0, ..., 0]`` (lab 003, control design questions):

* the **closed loop** from ``theta_d`` to ``theta`` is
  ``T(s) = c (sI - A + B K)^-1 B k_1`` with ``c = [1, 0, ..., 0]``; its **bandwidth** is
  the first frequency where ``|T(jw)|`` falls 3 dB below ``|T(0)|``;
* the **loop broken at the plant input** is ``L(s) = K (sI - A)^-1 B``; its gain margin
  (at the phase crossovers, where ``L(jw)`` is real and negative) and phase margin (at
  the gain crossovers, ``|L(jw)| = 1``) say how far the loop is from instability.

The margins come from :func:`control.stability_margins` with ``returnall=True``,
post-processed where python-control's answer is wrong for these loops:

* a *phase crossover* where ``|L|`` vanishes (a zero of ``L`` on the imaginary axis, as
  partial-state feedback has at the link's frequency) is a sign change of ``Im L``
  through the origin, not a crossing of the negative real axis: python-control
  returns a gain margin of about ``1e14`` there; no finite gain reaches -1 through
  that point, so it is dropped;
* without any remaining phase crossover the gain margin is ``float("inf")`` (and
  without a gain crossover the phase margin is ``float("inf")``), never a huge or a
  tiny number; in JSON these become the string ``"inf"`` (``flexlab.jsonio.json_ready``).

Of several crossovers, the one closest to instability is reported (the gain margin
with the smallest ``|log gm|``, the phase margin with the smallest ``|pm|``), as
MATLAB's ``margin`` does; every crossover is kept in the result.

:func:`sweep_margins` computes the same quantities independently: the frequency
response on a dense grid (numpy), sign changes located and refined by Brent's
method.  The lab uses it as a check on the python-control numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flexlab.errors import FlexlabWarning, SpecificationError
from flexlab.linear import LinearModel

__all__ = ["FrequencyAnalysis", "LoopMargins", "analyze_state_feedback", "bandwidth",
           "closed_loop_response", "frequency_grid", "loop_margins", "loop_response",
           "sweep_margins"]

#: A phase crossover with ``|L|`` below this fraction of the largest ``|L|`` is a zero.
_ZERO_FRACTION = 1e-9
#: Largest gain entry analysed (V/rad, V s/rad); keeps the loop's matrices far from overflow.
MAX_ABS_GAIN = 1e6


def _gain(model: LinearModel, gain: Sequence[float]) -> np.ndarray:
    k = np.asarray(gain, dtype=float).ravel()
    if model.B.shape[1] != 1:
        raise SpecificationError(f"the frequency analysis is for single-input models; "
                                 f"{model.name or 'this model'} has {model.B.shape[1]} inputs")
    if k.size != model.n_states:
        raise SpecificationError(f"the gain needs {model.n_states} entries (one per state "
                                 f"{', '.join(model.states)}); got {k.size}")
    if not np.all(np.isfinite(k)):
        raise SpecificationError(f"the gain must be finite; got {k.tolist()}")
    if np.max(np.abs(k)) > MAX_ABS_GAIN:
        raise SpecificationError(f"the gain has an entry of {np.max(np.abs(k)):.3g}, beyond "
                                 f"{MAX_ABS_GAIN:g} (V per rad or per rad/s): with a +-10 V "
                                 "amplifier no such gain is a lab design; check the gain")
    if not np.any(k):
        raise SpecificationError("the gain is all zeros: there is no loop to analyse")
    return k


def _response(A: np.ndarray, B: np.ndarray, c: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``c (j w I - A)^-1 B`` for every ``w`` (a batched linear solve)."""
    n = A.shape[0]
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    M = 1j * w[:, None, None] * np.eye(n)[None] - A[None]
    rhs = np.broadcast_to(B.reshape(1, n, 1).astype(complex), (w.size, n, 1))
    x = np.linalg.solve(M, rhs)[:, :, 0]
    return x @ c


def loop_response(model: LinearModel, gain: Sequence[float], omega) -> np.ndarray:
    """``L(jw) = K (jwI - A)^-1 B`` at the frequencies ``omega`` (rad/s)."""
    k = _gain(model, gain)
    return _response(model.A, model.B[:, 0], k, omega)


def closed_loop_response(model: LinearModel, gain: Sequence[float], omega) -> np.ndarray:
    """``T(jw)`` from ``theta_d`` to the first state for ``u = K (x_d - x)``."""
    k = _gain(model, gain)
    A_cl = model.A - np.outer(model.B[:, 0], k)
    c = np.zeros(model.n_states)
    c[0] = 1.0
    return _response(A_cl, model.B[:, 0] * k[0], c, omega)


def frequency_grid(model: LinearModel, gain: Sequence[float], *,
                   points_per_decade: int = 400) -> np.ndarray:
    """A log grid covering the poles of the plant and of the loop, denser at each pole."""
    k = _gain(model, gain)
    A_cl = model.A - np.outer(model.B[:, 0], k)
    mags = np.abs(np.concatenate([np.linalg.eigvals(model.A), np.linalg.eigvals(A_cl)]))
    mags = mags[mags > 1e-9]
    lo = 1e-3 * (mags.min() if mags.size else 1.0)
    hi = 1e3 * (mags.max() if mags.size else 1.0)
    decades = math.log10(hi / lo)
    grid = np.logspace(math.log10(lo), math.log10(hi), int(decades * points_per_decade) + 1)
    extra = [m * np.linspace(0.9, 1.1, 201) for m in mags]  # resolve sharp resonances
    return np.unique(np.concatenate([grid, *extra]))


@dataclass(frozen=True)
class LoopMargins:
    """Gain and phase margins of ``L(s)`` with their crossover frequencies.

    Attributes
    ----------
    gain_margin : float
        Factor by which the loop gain may change before instability (``inf`` if no
        phase crossover); below 1 when a gain *reduction* destabilizes.
    gain_margin_dB : float
        ``20 log10(gain_margin)``.
    phase_margin_deg : float
        ``180 + angle L(jw_gc)`` wrapped into (-180, 180] (``inf`` without a gain
        crossover).
    phase_crossover_rad_s, gain_crossover_rad_s : float
        Frequencies of the reported margins (``nan`` if there is none).
    phase_crossovers_rad_s, gain_crossovers_rad_s : tuple of float
        Every crossover found.
    gain_margins, phase_margins_deg : tuple of float
        The margin at each of them.
    method : str
        How the margins were computed.
    """

    gain_margin: float
    gain_margin_dB: float
    phase_margin_deg: float
    phase_crossover_rad_s: float
    gain_crossover_rad_s: float
    phase_crossovers_rad_s: tuple[float, ...]
    gain_crossovers_rad_s: tuple[float, ...]
    gain_margins: tuple[float, ...]
    phase_margins_deg: tuple[float, ...]
    method: str

    def to_dict(self) -> dict:
        """Plain description (infinities stay floats; ``json_ready`` turns them into "inf")."""
        return {"gain_margin": self.gain_margin, "gain_margin_dB": self.gain_margin_dB,
                "phase_margin_deg": self.phase_margin_deg,
                "phase_crossover_rad_s": self.phase_crossover_rad_s,
                "gain_crossover_rad_s": self.gain_crossover_rad_s,
                "phase_crossovers_rad_s": list(self.phase_crossovers_rad_s),
                "gain_crossovers_rad_s": list(self.gain_crossovers_rad_s),
                "gain_margins": list(self.gain_margins),
                "phase_margins_deg": list(self.phase_margins_deg), "method": self.method}


def _db(gm: float) -> float:
    return math.inf if math.isinf(gm) else 20.0 * math.log10(gm)


def _wrap_pm(phase_rad: np.ndarray) -> np.ndarray:
    pm = np.degrees(np.angle(-np.asarray(phase_rad)))  # angle of L relative to -1
    return np.where(pm <= -180.0, pm + 360.0, pm)


def _assemble(L_at, wpc, wgc, method: str) -> LoopMargins:
    """Margins from the crossover frequencies, with ``L`` re-evaluated there."""
    wpc = np.asarray(sorted(float(w) for w in wpc if np.isfinite(w) and w > 0))
    wgc = np.asarray(sorted(float(w) for w in wgc if np.isfinite(w) and w > 0))
    gms: list[float] = []
    kept: list[float] = []
    if wpc.size:
        Lp = L_at(wpc)
        scale = max(1.0, float(np.max(np.abs(L_at(np.logspace(-3, 3, 61) * wpc.mean())))))
        for w, val in zip(wpc, Lp, strict=True):
            if abs(val) <= _ZERO_FRACTION * scale or val.real >= 0:
                continue  # a zero of L on the axis, or a crossing of the positive real axis
            kept.append(float(w))
            gms.append(1.0 / abs(val))
    pms = _wrap_pm(L_at(wgc)) if wgc.size else np.array([])
    if gms:
        i = int(np.argmin(np.abs(np.log(gms))))
        gm, w_gm = gms[i], kept[i]
    else:
        gm, w_gm = math.inf, math.nan
    if pms.size:
        j = int(np.argmin(np.abs(pms)))
        pm, w_pm = float(pms[j]), float(wgc[j])
    else:
        pm, w_pm = math.inf, math.nan
    return LoopMargins(gm, _db(gm), pm, w_gm, w_pm, tuple(kept), tuple(float(w) for w in wgc),
                       tuple(gms), tuple(float(p) for p in pms), method)


def loop_margins(model: LinearModel, gain: Sequence[float]) -> LoopMargins:
    """Gain and phase margins of ``L(s) = K (sI - A)^-1 B`` via python-control.

    Parameters
    ----------
    model : LinearModel
        Continuous-time single-input plant.
    gain : sequence of float
        ``K`` (one entry per state), the law ``u = K (x_d - x)``.

    Returns
    -------
    LoopMargins

    Examples
    --------
    >>> m = LinearModel([[-1.0]], [[1.0]], [[1.0]], [[0.0]], ("x",), ("u",), ("x",))
    >>> loop_margins(m, [2.0]).gain_margin  # a first-order loop never reaches -180 deg
    inf
    """
    import control

    k = _gain(model, gain)
    if model.dt is not None:
        raise SpecificationError("loop_margins() needs the continuous-time model")
    sys = control.ss(model.A, model.B, k.reshape(1, -1), 0.0)
    _, _, _, wpc, wgc, _ = control.stability_margins(sys, returnall=True)
    return _assemble(lambda w: _response(model.A, model.B[:, 0], k, w), np.atleast_1d(wpc),
                     np.atleast_1d(wgc), "python-control stability_margins (returnall), "
                     "crossings through a zero of L dropped, margins re-evaluated at them")


def _crossings(w: np.ndarray, f: np.ndarray, func) -> list[float]:
    from scipy.optimize import brentq

    out = []
    s = np.sign(f)
    for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
        out.append(float(brentq(func, w[i], w[i + 1], xtol=1e-12 * w[i], maxiter=200)))
    return out


def sweep_margins(model: LinearModel, gain: Sequence[float], *,
                  omega: np.ndarray | None = None) -> LoopMargins:
    """The margins of :func:`loop_margins` from a dense frequency sweep (independent check).

    Sign changes of ``|L| - 1`` and of ``Im L`` on the grid (default
    :func:`frequency_grid`) are refined by Brent's method on the exact response.
    """
    k = _gain(model, gain)
    A, b = model.A, model.B[:, 0]
    w = frequency_grid(model, k) if omega is None else np.asarray(omega, dtype=float)

    def L_at(x):
        return _response(A, b, k, x)

    Lw = L_at(w)
    wgc = _crossings(w, np.abs(Lw) - 1.0, lambda x: float(abs(L_at(x)[0]) - 1.0))
    wpc = _crossings(w, Lw.imag, lambda x: float(L_at(x)[0].imag))
    return _assemble(L_at, wpc, wgc, "frequency sweep (numpy) refined by Brent's method")


def bandwidth(model: LinearModel, gain: Sequence[float], *, drop_dB: float = -3.0) -> float:
    """First frequency (rad/s) where ``|T(jw)|`` is ``drop_dB`` below ``|T(0)|``.

    Returns ``inf`` if it never drops that far.

    Raises
    ------
    SpecificationError
        ``drop_dB`` not negative, or ``T(0)`` zero or not finite (unstable loop or a
        gain without the angle term).
    """
    from scipy.optimize import brentq

    if not (math.isfinite(drop_dB) and drop_dB < 0):
        raise SpecificationError(f"drop_dB must be negative (e.g. -3); got {drop_dB!r}")
    k = _gain(model, gain)
    A_cl = model.A - np.outer(model.B[:, 0], k)
    if np.any(np.linalg.eigvals(A_cl).real >= 0):
        raise SpecificationError("the closed loop is not stable: its bandwidth is undefined")
    c = np.zeros(model.n_states)
    c[0] = 1.0
    t0 = float(abs(c @ np.linalg.solve(-A_cl, model.B[:, 0] * k[0])))
    if not (math.isfinite(t0) and t0 > 0):
        raise SpecificationError(f"the closed loop's DC gain is {t0:g}; the bandwidth needs a "
                                 "non-zero angle gain k1")
    level = t0 * 10.0 ** (drop_dB / 20.0)
    w = frequency_grid(model, k)
    mag = np.abs(closed_loop_response(model, k, w))
    below = np.nonzero(mag < level)[0]
    if below.size == 0:
        return math.inf
    i = int(below[0])
    if i == 0:
        return float(w[0])

    def f(x):
        return float(abs(closed_loop_response(model, k, [x])[0]) - level)

    return float(brentq(f, w[i - 1], w[i], xtol=1e-12 * w[i]))


@dataclass(frozen=True)
class FrequencyAnalysis:
    """Bandwidth, margins and Bode data of one state-feedback loop."""

    label: str
    gain: tuple[float, ...]
    bandwidth_rad_s: float
    margins: LoopMargins
    check: LoopMargins
    closed_loop_poles: np.ndarray
    omega: np.ndarray
    loop: np.ndarray
    closed_loop: np.ndarray

    @property
    def closed_loop_stable(self) -> bool:
        """All closed-loop poles in the open left half plane."""
        return bool(np.all(self.closed_loop_poles.real < 0))

    @property
    def instability_warning(self) -> str:
        """What an unstable closed loop means for the margins (empty when stable)."""
        if self.closed_loop_stable:
            return ""
        worst = max(self.closed_loop_poles, key=lambda p: p.real)
        return (f"the closed loop{' (' + self.label + ')' if self.label else ''} is unstable "
                f"(a pole at {worst.real:.4g}{worst.imag:+.4g}j): the margins describe L(s) and "
                "do not measure how far the loop is from instability")

    def to_dict(self, *, with_bode: bool = False) -> dict:
        """Plain description; ``with_bode`` adds the Bode data (dB, deg).

        ``stable`` (also ``closed_loop_stable``) is False for an unstable closed loop,
        and ``warning`` then says what that means for the margins.
        """
        m = self.margins
        out = {"label": self.label, "K": list(self.gain),
               "bandwidth_rad_s": self.bandwidth_rad_s,
               "bandwidth_Hz": self.bandwidth_rad_s / (2 * math.pi),
               "gain_margin_dB": m.gain_margin_dB, "phase_margin_deg": m.phase_margin_deg,
               "phase_crossover_rad_s": m.phase_crossover_rad_s,
               "gain_crossover_rad_s": m.gain_crossover_rad_s,
               "closed_loop_stable": self.closed_loop_stable,
               "stable": self.closed_loop_stable,
               "margins": m.to_dict(),
               "check": {"method": self.check.method,
                         "gain_margin_dB": self.check.gain_margin_dB,
                         "phase_margin_deg": self.check.phase_margin_deg,
                         "gain_crossover_rad_s": self.check.gain_crossover_rad_s,
                         "phase_crossover_rad_s": self.check.phase_crossover_rad_s},
               "loop": "L(s) = K (sI - A)^-1 B (broken at the plant input)",
               "closed_loop": "theta_d -> theta, u = K (x_d - x)"}
        if not self.closed_loop_stable:
            out["warning"] = self.instability_warning
        if with_bode:
            out["bode"] = {"omega_rad_s": self.omega.tolist(),
                           "loop_magnitude_dB": (20 * np.log10(np.abs(self.loop))).tolist(),
                           "loop_phase_deg": np.degrees(np.unwrap(np.angle(self.loop))).tolist(),
                           "closed_loop_magnitude_dB":
                               (20 * np.log10(np.abs(self.closed_loop))).tolist(),
                           "closed_loop_phase_deg":
                               np.degrees(np.unwrap(np.angle(self.closed_loop))).tolist()}
        return out


def analyze_state_feedback(model: LinearModel, gain: Sequence[float], *, label: str = "",
                           omega: np.ndarray | None = None) -> FrequencyAnalysis:
    """Bandwidth, margins (python-control and the sweep check) and Bode data of a loop.

    Parameters
    ----------
    model : LinearModel
        The design model.
    gain : sequence of float
        ``K``; for partial-state feedback pass the gain with the zeroed entries.
    label : str
        Name of the case (e.g. "full-state").
    omega : array_like, optional
        Frequencies of the Bode data (default 400 points from 0.1 to 1000 rad/s).

    Warns
    -----
    FlexlabWarning
        The closed loop is unstable (the result says so in ``stable``).
    """
    k = _gain(model, gain)
    w = np.logspace(-1, 3, 400) if omega is None else np.asarray(omega, dtype=float)
    poles = np.linalg.eigvals(model.A - np.outer(model.B[:, 0], k))
    try:
        bw = bandwidth(model, k)
    except SpecificationError:
        bw = math.nan
    result = FrequencyAnalysis(label, tuple(float(v) for v in k), bw, loop_margins(model, k),
                               sweep_margins(model, k), poles, w, loop_response(model, k, w),
                               closed_loop_response(model, k, w))
    if not result.closed_loop_stable:
        warnings.warn(result.instability_warning, FlexlabWarning, stacklevel=2)
    return result
