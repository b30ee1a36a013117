"""Pole placement through the companion (controllable canonical) form (workbook 001,
sec. 3.2.2-3.2.5).

Convention, for a single-input controllable ``(A, B)`` with ``n`` states:

* ``T = [B, AB, ..., A^(n-1) B]`` is the controllability matrix (eq. 3.2);
* ``det(sI - A) = s^n + a_(n-1) s^(n-1) + ... + a_1 s + a_0``;
* the companion matrices are ``A_bar`` with ones on the superdiagonal and the last row
  ``[-a_0, -a_1, ..., -a_(n-1)]``, and ``B_bar = [0, ..., 0, 1]'`` (eqs. 3.4-3.5);
* ``Tc = T_bar`` is their controllability matrix and, as workbook 001 sec. 3.2.3 defines
  it, ``W = T Tc^-1``, so that ``x = W x_bar``, ``A_bar = W^-1 A W`` and ``B_bar = W^-1 B``
  (``Tc^-1`` is listed too: the workbook asks for it);
* with the desired ``s^n + d_(n-1) s^(n-1) + ... + d_0``, the companion gain is
  ``Kc = K_bar = [d_0 - a_0, ..., d_(n-1) - a_(n-1)]`` (eq. 3.10) and ``K = Kc W^-1``
  (step 3 of sec. 3.2.4).

The control law is ``u = -K x`` (poles of ``A - B K``), which the labs apply as
``u = K (x_d - x)``.  The gain is checked against ``scipy.signal.place_poles``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.design.feedback_design import FeedbackDesign
from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model, poles_to_pairs

#: Relative agreement required between the companion-form gain and scipy's.
VERIFY_RTOL = 1e-6
#: Largest pole magnitude accepted (rad/s): far beyond any 1 kHz loop, far from overflow.
MAX_POLE_RAD_S = 1e6


@dataclass(frozen=True, eq=False)
class PolePlacement(FeedbackDesign):
    """The result of a companion-form pole placement (all arrays read-only copies).

    Attributes
    ----------
    K : ndarray
        Gain, shape ``(1, n)``; closed loop ``A - B K`` (``u = K (x_d - x)``).
    closed_loop_poles : ndarray
        Eigenvalues of ``A - B K``, sorted.
    desired_poles : ndarray
        The requested poles, sorted.
    characteristic_polynomial : ndarray
        Desired ``[1, d_(n-1), ..., d_0]`` (highest power first).
    open_loop_polynomial : ndarray
        ``det(sI - A)`` as ``[1, a_(n-1), ..., a_0]``.
    T, Tc, W : ndarray
        Controllability matrix, the companion form's controllability matrix and
        ``W = T Tc^-1`` (workbook 001: ``W^-1 A W = A_bar``, ``W^-1 B = B_bar``).
    Kc : ndarray
        Companion-form gain ``K_bar``, shape ``(1, n)``.
    A_companion, B_companion : ndarray
        ``A_bar`` and ``B_bar``.
    states : tuple of str
        Names of the states the gain multiplies.
    reference_K : ndarray
        The gain of the independent routine (``scipy.signal.place_poles``).
    Tc_inv, W_inv : ndarray
        ``Tc^-1`` and ``W^-1 = Tc T^-1``.
    model : LinearModel or None
        The model the poles were placed on (for :meth:`closed_loop`).
    """

    K: np.ndarray
    closed_loop_poles: np.ndarray
    desired_poles: np.ndarray
    characteristic_polynomial: np.ndarray
    open_loop_polynomial: np.ndarray
    T: np.ndarray
    Tc: np.ndarray
    W: np.ndarray
    Kc: np.ndarray
    A_companion: np.ndarray
    B_companion: np.ndarray
    states: tuple[str, ...]
    reference_K: np.ndarray
    Tc_inv: np.ndarray | None = None
    W_inv: np.ndarray | None = None
    method: str = ("companion form: K = Kc W^-1, W = T Tc^-1, W^-1 A W = A_bar (workbook 001 "
                   "sec. 3.2.3-3.2.4); checked against scipy.signal.place_poles")
    model: LinearModel | None = None

    def __repr__(self) -> str:
        return short_repr(self, K=self.gain, desired_poles=self.desired_poles,
                          closed_loop_poles=self.closed_loop_poles,
                          reference_relative_difference=self.reference_relative_difference)

    def closed_loop(self, *, reference_states: Sequence[str] | None = None) -> LinearModel:
        """The design model with the loop closed by ``u = K (x_d - x)``
        (see :meth:`flexlab.linear.LinearModel.closed_loop`)."""
        if self.model is None:
            raise DesignError("this PolePlacement does not know its model; place the poles on "
                              "a LinearModel or a control.StateSpace")
        return self.model.closed_loop(self.K, reference_states=reference_states)

    @property
    def reference_relative_difference(self) -> float:
        """``|K - K_ref| / |K_ref|`` against the independent routine."""
        return float(np.linalg.norm(self.K - self.reference_K) / np.linalg.norm(self.reference_K))

    def to_dict(self) -> dict:
        """Plain-JSON description (complex poles as ``[re, im]`` pairs)."""
        return {
            "method": self.method, "states": list(self.states), "K": self.gain.tolist(),
            "closed_loop_poles": poles_to_pairs(self.closed_loop_poles),
            "desired_poles": poles_to_pairs(self.desired_poles),
            "characteristic_polynomial": self.characteristic_polynomial.tolist(),
            "open_loop_polynomial": self.open_loop_polynomial.tolist(),
            "T": self.T.tolist(), "Tc": self.Tc.tolist(),
            "Tc_inv": None if self.Tc_inv is None else self.Tc_inv.tolist(),
            "W": self.W.tolist(), "W_inv": None if self.W_inv is None else self.W_inv.tolist(),
            "W_definition": "W = T Tc^-1 (x = W x_bar, W^-1 A W = A_bar, W^-1 B = B_bar)",
            "Kc": self.Kc.ravel().tolist(), "A_companion": self.A_companion.tolist(),
            "B_companion": self.B_companion.ravel().tolist(),
            "reference_K": self.reference_K.ravel().tolist(),
            "reference_relative_difference": self.reference_relative_difference,
        }


def dominant_poles(*, zeta: float, wn: float) -> tuple[complex, complex]:
    """The pair ``-zeta wn +/- j wn sqrt(1 - zeta^2)`` (workbook 001 eqs. 3.11-3.12).

    Raises
    ------
    DesignError
        Unless ``0 < zeta < 1`` and ``wn > 0``.

    Examples
    --------
    >>> p1, p2 = dominant_poles(zeta=0.6, wn=20.0)
    >>> p1, p2
    ((-12+16j), (-12-16j))
    """
    if not (np.isfinite(zeta) and 0 < zeta < 1):
        raise DesignError(f"the damping ratio must lie in (0, 1) for a complex pair; got {zeta:g}")
    if not (np.isfinite(wn) and wn > 0):
        raise DesignError(f"the natural frequency must be positive (rad/s); got {wn:g}")
    sigma, wd = zeta * wn, wn * np.sqrt(1.0 - zeta**2)
    return complex(round(-sigma, 12), round(wd, 12)), complex(round(-sigma, 12), round(-wd, 12))


def _show(v: complex) -> str:
    v = complex(v)
    return f"{v.real:g}" if v.imag == 0 else f"{v.real:g}{v.imag:+g}j"


def _sorted(p: np.ndarray) -> np.ndarray:
    return p[np.lexsort((p.imag, p.real))]


def _check_poles(poles: Sequence[complex], n: int, n_inputs: int) -> np.ndarray:
    p = np.asarray(list(poles), dtype=complex).ravel()
    if p.size != n:
        raise DesignError(f"the model has {n} states, so give {n} poles; got {p.size}: "
                          f"{', '.join(_show(v) for v in p)}")
    if not np.all(np.isfinite(p)):
        raise DesignError("the poles must be finite numbers")
    for v in p:
        if v.real >= 0:
            what = "on the imaginary axis" if v.real == 0 else "in the right half-plane"
            raise DesignError(f"pole {_show(v)} is {what}: the closed loop would not be stable; "
                              "give every pole a negative real part (e.g. -30)")
        if abs(v) > MAX_POLE_RAD_S:
            raise DesignError(f"pole {_show(v)} is beyond {MAX_POLE_RAD_S:g} rad/s from the "
                              "origin: no sampled lab controller reaches it and its gain would "
                              "be numerically meaningless; choose slower poles")
    scale = max(1.0, float(np.abs(p).max()))
    for v in p:
        if abs(v.imag) > 1e-12 * scale:
            matches = np.sum(np.abs(p - np.conj(v)) <= 1e-9 * scale)
            same = np.sum(np.abs(p - v) <= 1e-9 * scale)
            if matches != same:
                raise DesignError(f"complex pole {_show(v)} has no conjugate {_show(np.conj(v))} "
                                  "among the "
                                  "poles; give complex poles in conjugate pairs (a real "
                                  "gain cannot place one alone)")
    for v in p:
        count = int(np.sum(np.abs(p - v) <= 1e-9 * scale))
        if count > n_inputs:
            raise DesignError(f"pole {_show(v)} is repeated {count} times but the model has "
                              f"{n_inputs} input(s): a pole may appear at most once per input; "
                              "move the copies slightly apart (e.g. -30 and -30.5)")
    return p.real.astype(complex) if np.all(p.imag == 0) else p


def place(model: LinearModel | Any, *, poles: Sequence[complex]) -> PolePlacement:
    """Place the closed-loop poles of a single-input model through its companion form.

    Parameters
    ----------
    model : LinearModel or control.StateSpace
        Continuous-time (``dt == 0`` for a ``StateSpace``), single-input, controllable.
    poles : sequence of complex
        The ``n`` desired poles; complex ones in conjugate pairs, each at most once.

    Returns
    -------
    PolePlacement
        ``K``, the closed-loop poles and every intermediate matrix of the workbook.

    Raises
    ------
    DesignError
        For a multi-input or discrete model, an uncontrollable ``(A, B)``, the wrong
        number of poles, a pole with a real part >= 0 (the loop would not be stable) or
        beyond ``MAX_POLE_RAD_S``, a complex pole without its conjugate, a repeated pole, or a
        gain that disagrees with the independent routine.

    Examples
    --------
    >>> from flexlab.linear import LinearModel
    >>> m = LinearModel([[0, 1, 0], [0, 0, 1], [3, -1, -5]], [[0], [0], [1]],
    ...                 [[1, 0, 0]], [[0]], ("x1", "x2", "x3"), ("u",), ("y",))
    >>> place(m, poles=[-1, -2, -3]).gain.round(9).tolist()
    [9.0, 10.0, 1.0]
    """
    import scipy.signal

    model = as_linear_model(model)
    if model.dt is not None:
        raise DesignError("place() designs a continuous-time gain; pass the continuous model")
    A, B = np.asarray(model.A, float), np.asarray(model.B, float)
    n, m = B.shape
    if m != 1:
        raise DesignError(f"the companion form needs a single input; the model has {m}")
    p = _check_poles(poles, n, m)
    model.require_controllable()

    T = model.controllability_matrix()
    a = np.real(np.poly(A))  # [1, a_(n-1), ..., a_0]
    d = np.real(np.poly(p))
    Ac = np.zeros((n, n))
    Ac[:-1, 1:] = np.eye(n - 1)
    Ac[-1, :] = -a[:0:-1] + 0.0  # no negative zeros in the report
    Bc = np.zeros((n, 1))
    Bc[-1, 0] = 1.0
    blocks = [Bc]
    for _ in range(n - 1):
        blocks.append(Ac @ blocks[-1])
    Tc = np.hstack(blocks)
    Tc_inv = np.linalg.inv(Tc)
    W = T @ Tc_inv
    W_inv = np.linalg.inv(W)
    Kc = (d[:0:-1] - a[:0:-1]).reshape(1, n)
    K = Kc @ W_inv
    closed = _sorted(np.linalg.eigvals(A - B @ K))

    ref = scipy.signal.place_poles(A, B, p, method="YT").gain_matrix
    if np.linalg.norm(K - ref) > VERIFY_RTOL * np.linalg.norm(ref):
        raise DesignError(
            "the companion-form gain disagrees with scipy.signal.place_poles "
            f"(relative difference {np.linalg.norm(K - ref) / np.linalg.norm(ref):.2e}); the "
            "model is probably close to uncontrollable: check its parameters")
    return PolePlacement(K=K, closed_loop_poles=closed, desired_poles=_sorted(p),
                         characteristic_polynomial=d, open_loop_polynomial=a, T=T, Tc=Tc,
                         W=W, Kc=Kc, A_companion=Ac, B_companion=Bc, states=model.states,
                         reference_K=ref, Tc_inv=Tc_inv, W_inv=W_inv, model=model)


def desired_poles(*, zeta: float, wn: float, extra: Sequence[float]) -> list[complex]:
    """The dominant pair of ``zeta, wn`` followed by the ``extra`` (real) poles.

    Examples
    --------
    >>> desired_poles(zeta=0.6, wn=20, extra=[-30, -40])
    [(-12+16j), (-12-16j), (-30+0j), (-40+0j)]
    """
    out = list(dominant_poles(zeta=zeta, wn=wn))
    for v in extra:
        v = complex(v)
        if not np.isfinite(v):
            raise DesignError(f"extra poles must be finite; got {v}")
        out.append(v)
    return out
