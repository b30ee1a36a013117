"""The gain families the tuner searches: LQR weights, LQI weights, pole-placement parameters.

A :class:`GainFamily` says how a row of searched parameters becomes a gain, in batches:

* :func:`lqr_family` -- diagonal state weights ``q1..qn`` with ``R`` fixed, gains from
  :func:`~flexlab.design.batch_lqr.batch_lqr` (the rotary flexible link, the cart's LQR);
* :func:`lqi_family` -- diagonal weights ``q1..q(n+1)`` on the model augmented with the
  integral of one output's error (:func:`~flexlab.design.lqi.augment`), gains ``[K, Ki]``
  from the same batched solver (the cart's LQI);
* :func:`placement_family` -- the dominant pair's ``zeta`` and ``wn`` (and, optionally, a
  common factor on the other poles), gains from
  :func:`~flexlab.design.batch_place.batch_place` (the rotary flexible joint).

Each parameter is searched on a ``"log"`` or ``"linear"`` scale between the problem's
bounds (:meth:`GainFamily.to_search`, :meth:`GainFamily.from_search`).

Examples
--------
>>> import numpy as np
>>> from flexlab.labs.registry import load_lab
>>> lab = load_lab("rotary-flexible-joint")
>>> model = lab.linear_model(lab.nominal_parameters())
>>> fam = placement_family((-30.0, -40.0))
>>> g = fam.design(model, np.array([[0.6, 20.0]]), 1.0)
>>> np.sort_complex(np.linalg.eigvals(model.A - model.B @ g.K[:1])).round(6).tolist()
[(-40+0j), (-30+0j), (-12-16j), (-12+16j)]
>>> fam.describe(np.array([0.6, 20.0]), 1.0)["poles"][:2]
[[-12.0, 16.0], [-12.0, -16.0]]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.linear import LinearModel

__all__ = ["FamilyGains", "GainFamily", "lqi_family", "lqr_family", "placement_family"]

SCALES = ("log", "linear")


@dataclass(frozen=True, eq=False)
class FamilyGains:
    """The gains of a batch of parameter rows.

    Attributes
    ----------
    K : ndarray, shape (N, n)
        State gains (``u = K (x_ref - x)``); NaN where the design failed.
    ok : ndarray of bool, shape (N,)
        Which designs succeeded.
    integral : ndarray, shape (N,), optional
        ``Ki`` on the integral of the tracked output's error (LQI); ``None`` without one.
    poles : ndarray, optional
        The closed-loop poles of each design (augmented with the integrator for LQI).
    """

    K: np.ndarray
    ok: np.ndarray
    integral: np.ndarray | None = None
    poles: np.ndarray | None = None


@dataclass(frozen=True)
class GainFamily:
    """How the tuner turns searched parameters into gains (see the module doc).

    Attributes
    ----------
    kind : str
        ``"LQR"``, ``"LQI"`` or ``"pole placement"``.
    design : callable
        ``design(model, X (N, d), r) -> FamilyGains``.
    scales : tuple of str, optional
        ``"log"`` or ``"linear"`` per parameter; ``None``: all log.
    noun : str
        What one parameter is called in messages (``"weight"``, ``"parameter"``).
    input_weight : bool
        Whether the family has an input weight ``R`` (then ``"r"`` can be swept).
    sweep_span : {"decades", "bounds"}
        Default values of a sweep: a tenth to ten times the base value, or the bounds.
    candidates : str
        What a candidate is called (``"diagonal weight sets"``, ``"pole sets"``).
    space : str
        Where the candidates are drawn (``"log-weight space"``).
    describe : callable
        ``describe(x (d,), r) -> dict``: the design of one row, as plain data.
    """

    kind: str
    design: Callable[[LinearModel, np.ndarray, float], FamilyGains]
    describe: Callable[[np.ndarray, float], dict[str, Any]]
    scales: tuple[str, ...] | None = None
    noun: str = "weight"
    input_weight: bool = True
    sweep_span: str = "decades"
    candidates: str = "diagonal weight sets"
    space: str = "log-weight space"

    def log_mask(self, d: int) -> np.ndarray:
        """Which of ``d`` parameters are searched in log space."""
        scales = self.scales or ("log",) * d
        if len(scales) != d or any(s not in SCALES for s in scales):
            raise ValueError(f"a family of {d} parameters needs {d} scales from {SCALES}; "
                             f"got {scales}")
        return np.array([s == "log" for s in scales])

    def to_search(self, x) -> np.ndarray:
        """Parameters to the search coordinates (``log10`` on the log scales)."""
        x = np.asarray(x, dtype=float)
        log = self.log_mask(x.shape[-1])
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(log, np.log10(x), x)

    def from_search(self, u) -> np.ndarray:
        """Search coordinates back to parameters."""
        u = np.asarray(u, dtype=float)
        log = self.log_mask(u.shape[-1])
        if log.all():  # the LQR weights' arithmetic, unchanged
            return 10.0 ** u
        with np.errstate(over="ignore"):
            return np.where(log, 10.0 ** u, u)

    def sweep_values(self, centre: float, bounds: tuple[float, float], log: bool,
                     n: int = 13) -> np.ndarray:
        """The default values of a one-parameter sweep (see :attr:`sweep_span`)."""
        if self.sweep_span == "decades":
            return centre * np.logspace(-1, 1, n)
        lo, hi = bounds
        return np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)


def _diag(values: Sequence[float]) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


def lqr_family() -> GainFamily:
    """Diagonal LQR weights, ``R`` fixed (the tuner's original family).

    Examples
    --------
    >>> lqr_family().describe(np.array([400.0, 700.0, 3.0, 0.5]), 1.0)
    {'Q_diagonal': [400.0, 700.0, 3.0, 0.5], 'R': 1.0}
    """
    from flexlab.design.batch_lqr import batch_lqr

    def design(model, X, r):
        d = batch_lqr(model, Q=X, R=r)
        return FamilyGains(K=d.gains, ok=d.ok, poles=d.poles)

    return GainFamily("LQR", design, lambda x, r: {"Q_diagonal": [float(v) for v in x],
                                                   "R": float(r)})


def lqi_family(output: str) -> GainFamily:
    """Diagonal LQI weights on ``[x, integral of output's error]``, ``R`` fixed.

    The gains are those of :func:`flexlab.design.lqi.lqi` with ``Q = diag(row)``: ``K``
    the first ``n`` entries of the augmented LQR gain, ``Ki`` the last.

    Examples
    --------
    >>> from flexlab.labs.registry import load_lab
    >>> from flexlab.design.lqi import lqi
    >>> lab = load_lab("linear-flexible-joint")
    >>> model = lab.linear_model(lab.nominal_parameters())
    >>> q = [100.0, 1000.0, 0.0, 0.0, 1000.0]
    >>> g = lqi_family("x_2").design(model, np.array([q]), 1.0)
    >>> ref = lqi(model, Q=np.diag(q), R=1.0)
    >>> bool(np.allclose(g.K[0], ref.gain) and np.isclose(g.integral[0], ref.Ki))
    True
    """
    from flexlab.design.batch_lqr import batch_lqr
    from flexlab.design.lqi import augment

    def design(model, X, r):
        d = batch_lqr(augment(model, output), Q=X, R=r)
        n = model.n_states
        return FamilyGains(K=d.gains[:, :n], ok=d.ok, integral=d.gains[:, n], poles=d.poles)

    return GainFamily("LQI", design,
                      lambda x, r: {"Q_diagonal": [float(v) for v in x], "R": float(r),
                                    "integrated_output": output},
                      candidates=f"diagonal LQI weight sets (the last on the integral of the "
                                 f"{output} error)")


def placement_family(extra_poles: Sequence[float], *, scale_extra: bool = False
                     ) -> GainFamily:
    """The dominant pair ``(zeta, wn)`` and the other poles ``extra_poles`` (real).

    With ``scale_extra`` a third parameter multiplies every extra pole (``extra_scale``).
    A row with ``zeta`` outside ``(0, 1)`` or ``wn <= 0`` fails (no complex pair).

    Examples
    --------
    >>> placement_family((-30.0, -40.0), scale_extra=True).describe(
    ...     np.array([0.6, 20.0, 2.0]), 1.0)["extra_poles"]
    [-60.0, -80.0]
    """
    from flexlab.design.batch_place import batch_place

    extra = np.asarray([float(np.real(p)) for p in extra_poles], dtype=float)

    def poles_of(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        zeta, wn = X[:, 0], X[:, 1]
        scale = X[:, 2] if scale_extra else np.ones(X.shape[0])
        good = (zeta > 0) & (zeta < 1) & (wn > 0) & (scale > 0)
        with np.errstate(invalid="ignore"):
            wd = wn * np.sqrt(np.where(good, 1.0 - zeta**2, np.nan))
        pair = np.stack([-zeta * wn + 1j * wd, -zeta * wn - 1j * wd], axis=1)
        return np.hstack([np.where(good[:, None], pair, np.nan),
                          scale[:, None] * extra[None, :]])

    def design(model, X, r):
        b = batch_place(model, poles_of(X))
        return FamilyGains(K=b.K, ok=b.ok, poles=b.poles)

    def describe(x, r):
        p = poles_of(x)[0]
        out = {"zeta": float(x[0]), "wn_rad_s": float(x[1]),
               "extra_poles": [float(v.real) for v in p[2:]],
               "poles": [[float(v.real), float(v.imag)] for v in p]}
        if scale_extra:
            out["extra_scale"] = float(x[2])
        return out

    scales = ("linear", "log", "log") if scale_extra else ("linear", "log")
    space = ("zeta linear, wn" + (" and the extra poles' factor" if scale_extra else "")
             + " in log space")
    return GainFamily("pole placement", design, describe, scales=scales, noun="parameter",
                      input_weight=False, sweep_span="bounds", candidates="pole sets",
                      space=space)
