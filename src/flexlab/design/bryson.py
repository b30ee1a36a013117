"""Bryson's rule: LQR weights from the largest acceptable excursions (lab 003, eqs. 12-15).

Each state and input is weighted by the inverse square of the largest value it may
take, ``Q = diag(1 / x_i,max^2)`` and ``R = diag(1 / u_j,max^2)``, so every term of
the cost ``x'Qx + u'Ru`` is 1 when its variable sits at its limit.  The lab suggests
``0.05 <= |theta_max| <= 0.1 rad``, ``|alpha_max| ~ 0.1 rad``, ``|theta_dot_max| ~ 1
rad/s``, ``0.4 <= |alpha_dot_max| <= 0.6 rad/s`` and ``0.8 <= |Vm_max| <= 1.2 V``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.linear import as_linear_model

__all__ = ["BrysonWeights", "bryson_weights", "parse_maxima"]

#: Names accepted for the input of a single-input model, besides its own name.
_INPUT_ALIASES = ("voltage", "u")


@dataclass(frozen=True, eq=False)
class BrysonWeights:
    """Weights from Bryson's rule and the maxima they came from.

    Attributes
    ----------
    Q, R : numpy.ndarray
        ``diag(1 / x_max^2)`` and ``diag(1 / u_max^2)``.
    state_maxima, input_maxima : dict
        The maxima by name, in SI units.
    q_eigenvalues, r_eigenvalues : numpy.ndarray
        Eigenvalues of ``Q`` (all >= 0) and ``R`` (all > 0): the lab's check.
    """

    Q: np.ndarray
    R: np.ndarray
    state_maxima: dict[str, float]
    input_maxima: dict[str, float]
    q_eigenvalues: np.ndarray
    r_eigenvalues: np.ndarray

    def __repr__(self) -> str:
        return short_repr(self, q=self.q, R=np.diag(self.R),
                          maxima={**self.state_maxima, **self.input_maxima})

    @property
    def q(self) -> tuple[float, ...]:
        """The diagonal of ``Q``."""
        return tuple(float(v) for v in np.diag(self.Q))

    @property
    def r(self) -> float:
        """``R`` of a single-input plant."""
        return float(self.R[0, 0])

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {"rule": "Bryson: Q = diag(1/x_max^2), R = diag(1/u_max^2)",
                "state_maxima": dict(self.state_maxima),
                "input_maxima": dict(self.input_maxima),
                "Q": self.Q.tolist(), "R": self.R.tolist(),
                "q_eigenvalues": self.q_eigenvalues.tolist(),
                "r_eigenvalues": self.r_eigenvalues.tolist(),
                "Q_positive_semidefinite": bool(np.all(self.q_eigenvalues >= 0)),
                "R_positive_definite": bool(np.all(self.r_eigenvalues > 0))}


def _positive(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DesignError(f"the maximum of {name!r} must be a number; got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise DesignError(f"the maximum of {name!r} must be positive and finite (it is the "
                          f"largest acceptable |{name}|); got {value!r}")
    return v


def bryson_weights(maxima: Mapping[str, float], *, states: Sequence[str] | None = None,
                   inputs: Sequence[str] | None = None, model: Any = None) -> BrysonWeights:
    """``Q`` and ``R`` from the largest acceptable excursion of every state and input.

    Parameters
    ----------
    maxima : mapping
        Largest acceptable ``|x_i|`` and ``|u_j|`` by name (SI units: rad, rad/s, V),
        one for every state and every input and nothing else; the input of a
        single-input model may also be called ``voltage`` or ``u``.
    states, inputs : sequence of str
        The model's state and input names (``LinearModel.states``, ``.inputs``).
    model : LinearModel or control.StateSpace, optional
        Instead of ``states`` and ``inputs``: the model whose names they are.

    Returns
    -------
    BrysonWeights

    Raises
    ------
    DesignError
        A maximum missing, unknown, not a number, zero, negative or infinite; or the
        names given both ways, or not at all.

    Examples
    --------
    >>> w = bryson_weights({"theta": 0.1, "alpha": 0.1, "theta_dot": 1, "alpha_dot": 0.5,
    ...                     "voltage": 1}, states=("theta", "alpha", "theta_dot", "alpha_dot"),
    ...                    inputs=("voltage",))
    >>> [round(v, 6) for v in w.q], w.r
    ([100.0, 100.0, 1.0, 4.0], 1.0)
    """
    if model is not None:
        if states is not None or inputs is not None:
            raise DesignError("give the names either as states= and inputs= or as model=, "
                              "not both")
        m = as_linear_model(model)
        states, inputs = m.states, m.inputs
    elif states is None or inputs is None:
        raise DesignError("bryson_weights() needs the state and input names: give states= "
                          "and inputs=, or model=")
    maxima = dict(maxima)
    if len(inputs) == 1 and inputs[0] not in maxima:
        given = [a for a in _INPUT_ALIASES if a in maxima]
        if len(given) == 1:  # "voltage" (or "u") names the single input
            maxima[inputs[0]] = maxima.pop(given[0])
    names = [*states, *inputs]
    missing = [n for n in names if n not in maxima]
    unknown = sorted(set(maxima) - set(names))
    if unknown:
        raise DesignError(f"unknown name(s) in the Bryson maxima: {', '.join(unknown)}; the "
                          f"model's states and inputs are {', '.join(names)}")
    if missing:
        raise DesignError(f"Bryson's rule needs a maximum for every state and input; missing: "
                          f"{', '.join(missing)} (give e.g. {missing[0]}=0.1)")
    xs = {n: _positive(n, maxima[n]) for n in states}
    us = {n: _positive(n, maxima[n]) for n in inputs}
    Q = np.diag([1.0 / v**2 for v in xs.values()])
    R = np.diag([1.0 / v**2 for v in us.values()])
    q_eig, r_eig = np.linalg.eigvalsh(Q), np.linalg.eigvalsh(R)
    if q_eig.min() < 0 or r_eig.min() <= 0:  # cannot happen for positive maxima; kept as the check
        raise DesignError("Bryson's rule gave a Q that is not positive semidefinite or an R that "
                          "is not positive definite; check the maxima")
    return BrysonWeights(Q, R, xs, us, q_eig, r_eig)


def parse_maxima(text: str) -> dict[str, float]:
    """Parse ``"theta=0.1,alpha=0.1,..."`` into a mapping (values still unchecked).

    Raises
    ------
    DesignError
        An item without ``=``, an empty name, a repeated name or a value that is not
        a number.
    """
    out: dict[str, float] = {}
    for item in (p.strip() for p in str(text).split(",")):
        if not item:
            continue
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise DesignError(f"Bryson maxima are NAME=VALUE items separated by commas (e.g. "
                              f"theta=0.1,alpha=0.1); got {item!r}")
        if name in out:
            raise DesignError(f"the maximum of {name!r} is given twice")
        try:
            out[name] = float(value)
        except ValueError:
            raise DesignError(f"the maximum of {name!r} must be a number; got {value!r}") from None
    if not out:
        raise DesignError("no Bryson maxima given; e.g. theta=0.1,alpha=0.1,theta_dot=1,"
                          "alpha_dot=0.5,voltage=1")
    return out
