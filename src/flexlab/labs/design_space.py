"""A lab's design method as data: the knobs a student turns and how they make a design.

The workbooks' central activity is a loop: change the weights (or the poles, or Ki), look
at the response, try again.  A :class:`DesignSpace` describes that loop for one lab, so a
tool (``flexlab studio``, a notebook) can build its controls without knowing the lab:

* :class:`Knob` -- a number with its starting value (the workbook's), range and scale;
* :class:`Choice` -- one of a few named options (the velocity estimator, the integral
  action);
* ``design(params, values, gain=None) -> LabDesign`` -- the lab's own design and
  runtime controller from knob values, raising the lab's own :class:`DesignError`
  messages for a bad entry;
* presets (the workbook's start, Bryson's rule, flexlab's defaults), the plants of the
  uncertainty band, and the starting maxima of Bryson's rule for an LQR lab.

:class:`StateFeedbackDesign` is the design made of a gain someone gives (or of an LQR
gain with an integral gain set by hand): the gain, the closed-loop poles, the model.

Examples
--------
>>> k = Knob("ki", "Ki", 10.0, 0.0, 100.0, minimum=0.0)
>>> k.check("-1")
Traceback (most recent call last):
...
flexlab.errors.DesignError: Ki must be zero or positive; got -1
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, poles_to_pairs

__all__ = ["Choice", "DesignSpace", "Knob", "StateFeedbackDesign", "closed_loop_poles",
           "state_feedback_design"]

#: Groups of knobs whose values are the LQR weights (the tuning log's q and r columns).
WEIGHT_GROUPS = ("Q", "R")


@dataclass(frozen=True)
class Knob:
    """A number of a design method.

    Attributes
    ----------
    name : str
        Key in the values mapping (``q1``, ``r``, ``zeta``, ``ki``).
    label : str
        What people read (``"q1 (θ)"``).
    value : float
        The starting value (the workbook's where it gives one).
    low, high : float
        The slider's range (a typed value may lie outside it).
    scale : {"linear", "log"}
        How the slider moves; a log knob may still be typed as 0.
    unit : str
        Unit for presentation.
    group : str
        ``"Q"`` or ``"R"`` for LQR weights; anything else otherwise (``"poles"``).
    minimum : float or None
        Smallest value the method accepts (``0`` for a state weight), checked by
        :meth:`check` with ``strict`` deciding whether the minimum itself is allowed.
    strict : bool
        The value must be above ``minimum`` (an input weight ``R > 0``).
    help : str
        One sentence for a tooltip.
    """

    name: str
    label: str
    value: float
    low: float
    high: float
    scale: str = "linear"
    unit: str = ""
    group: str = ""
    minimum: float | None = None
    strict: bool = False
    help: str = ""

    def __post_init__(self) -> None:
        if self.scale not in ("linear", "log"):
            raise ValueError(f"scale must be 'linear' or 'log'; got {self.scale!r}")
        if not self.low < self.high or (self.scale == "log" and not self.low > 0):
            raise ValueError(f"knob {self.name}: need 0 < low < high on a log scale, low < high "
                             f"otherwise; got {self.low}, {self.high}")

    def check(self, value: Any) -> float:
        """``value`` as a float, or a :class:`DesignError` that names the knob.

        Only what the knob itself knows is checked here (a number, finite, above its
        minimum); the design method checks the rest with its own messages.
        """
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise DesignError(f"{self.label} must be a number; got {value!r}") from None
        if not math.isfinite(v):
            raise DesignError(f"{self.label} must be finite; got {v:g}")
        if self.minimum is not None and (v <= self.minimum if self.strict else v < self.minimum):
            what = "positive" if self.minimum == 0 and self.strict else (
                "zero or positive" if self.minimum == 0 else
                f"{'above' if self.strict else 'at least'} {self.minimum:g}")
            raise DesignError(f"{self.label} must be {what}; got {v:g}")
        return v


@dataclass(frozen=True)
class Choice:
    """One of a few named options of a design (the estimator, the integral action).

    Attributes
    ----------
    name, label : str
        Key in the values mapping and what people read.
    options : tuple of str
        The options, as shown.
    value : str
        The starting option.
    help : str
        One sentence for a tooltip.
    """

    name: str
    label: str
    options: tuple[str, ...]
    value: str
    help: str = ""

    def __post_init__(self) -> None:
        if self.value not in self.options:
            raise ValueError(f"choice {self.name}: {self.value!r} is not one of {self.options}")

    def check(self, value: Any) -> str:
        """``value`` if it is one of the options, else a :class:`DesignError`."""
        if value not in self.options:
            raise DesignError(f"{self.label} must be one of {', '.join(self.options)}; "
                              f"got {value!r}")
        return str(value)


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """A lab's design method as knobs, choices, presets and a design function.

    Attributes
    ----------
    method : str
        The method's name (``"LQR"``, ``"pole placement"``, ``"LQR and LQI"``).
    knobs : tuple of Knob
        The numbers, in the order they are shown.
    design : callable
        ``design(params, values, *, gain=None) -> LabDesign``: the lab's design on a
        model with ``params`` from checked ``values`` (every knob and choice), or, with
        ``gain``, that gain applied by the controller the values choose.  Raises
        :class:`DesignError` with the lab's own message for a bad entry.
    choices : tuple of Choice
        The named options.
    presets : mapping
        ``{name: values}``: complete or partial values one click away; the first is the
        workbook's starting point.
    plant_family : callable, optional
        ``(params) -> ((label, overrides), ...)``: the plants of the uncertainty band
        (each a set of parameter overrides of the design model).
    bryson_maxima : mapping, optional
        Starting largest excursions ``{state or input: max}`` (SI) for Bryson's rule,
        for a method whose Q and R knobs are the LQR weights.
    active : callable, optional
        ``(values) -> set of knob names`` that matter with these values (a tool greys
        out the others); default all.
    notes : tuple of str
        Where the starting values come from, for people.
    """

    method: str
    knobs: tuple[Knob, ...]
    design: Callable[..., Any]
    choices: tuple[Choice, ...] = ()
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    plant_family: Callable[[Any], tuple[tuple[str, Mapping[str, float]], ...]] | None = None
    bryson_maxima: Mapping[str, float] | None = None
    active: Callable[[Mapping[str, Any]], set[str]] | None = None
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        names = [k.name for k in self.knobs] + [c.name for c in self.choices]
        if len(set(names)) != len(names):
            raise ValueError(f"knob and choice names must be unique; got {names}")
        for preset, values in self.presets.items():
            unknown = set(values) - set(names)
            if unknown:
                raise ValueError(f"preset {preset!r} sets unknown names {sorted(unknown)}")

    def __repr__(self) -> str:
        return short_repr(self, method=self.method, knobs=[k.name for k in self.knobs],
                          choices=[c.name for c in self.choices], presets=list(self.presets))

    @property
    def names(self) -> tuple[str, ...]:
        """Every knob's and choice's name."""
        return tuple(k.name for k in self.knobs) + tuple(c.name for c in self.choices)

    def knob(self, name: str) -> Knob:
        """The knob called ``name``."""
        for k in self.knobs:
            if k.name == name:
                return k
        raise KeyError(name)

    def choice(self, name: str) -> Choice:
        """The choice called ``name``."""
        for c in self.choices:
            if c.name == name:
                return c
        raise KeyError(name)

    def defaults(self) -> dict[str, Any]:
        """The starting values of every knob and choice."""
        return {**{k.name: k.value for k in self.knobs}, **{c.name: c.value for c in self.choices}}

    def preset(self, name: str) -> dict[str, Any]:
        """The values of preset ``name`` (the starting values for what it leaves out)."""
        if name not in self.presets:
            raise DesignError(f"no preset {name!r}; the presets are {', '.join(self.presets)}")
        return {**self.defaults(), **dict(self.presets[name])}

    def check(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Complete ``values`` with the defaults and check each knob and choice.

        Raises
        ------
        DesignError
            For an unknown name, or a value its knob or choice refuses; the error's
            ``knob`` attribute names it.
        """
        unknown = sorted(set(values) - set(self.names))
        if unknown:
            raise DesignError(f"unknown design value(s) {', '.join(unknown)}; this "
                              f"{self.method} design has {', '.join(self.names)}")
        out = {**self.defaults(), **dict(values)}
        for item in (*self.knobs, *self.choices):
            try:
                out[item.name] = item.check(out[item.name])
            except DesignError as exc:
                exc.knob = item.name  # type: ignore[attr-defined]
                raise
        return out

    def make(self, params, values: Mapping[str, Any] | None = None, *, gain=None):
        """The lab's design from ``values`` (checked; missing ones take their defaults)."""
        return self.design(params, self.check(values or {}), gain=gain)

    def active_knobs(self, values: Mapping[str, Any]) -> set[str]:
        """The knobs that matter with ``values``."""
        return set(self.active(values)) if self.active else {k.name for k in self.knobs}

    def weights(self, values: Mapping[str, Any]) -> tuple[list[float], list[float]]:
        """The active Q and R knob values (the tuning log's ``q`` and ``r``)."""
        act = self.active_knobs(values)
        pick = [(k.group, float(values[k.name])) for k in self.knobs
                if k.group in WEIGHT_GROUPS and k.name in act]
        return [v for g, v in pick if g == "Q"], [v for g, v in pick if g == "R"]


def closed_loop_poles(model: LinearModel, gain, *, integral_gain: float = 0.0,
                      output: str | None = None) -> np.ndarray:
    """Poles of the design model under ``u = -K x`` (and ``+ Ki integral(r - y)``).

    With ``integral_gain`` the model is augmented with ``xi' = y - r`` on ``output``, as
    :mod:`flexlab.design.lqi` does, and the poles are those of ``[[A - B K, -B Ki],
    [c, 0]]``.  Sorted by real part, then imaginary part.

    Examples
    --------
    >>> m = LinearModel([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]], ("x", "v"), ("u",),
    ...                 ("x",))
    >>> closed_loop_poles(m, [2, 3]).real.round(9).tolist()
    [-2.0, -1.0]
    """
    K = np.asarray(gain, dtype=float).reshape(1, -1)
    A, B = model.A, model.B
    if integral_gain:
        c = model.C[model.outputs.index(output)][None, :]
        n = model.n_states
        Acl = np.zeros((n + 1, n + 1))
        Acl[:n, :n] = A - B @ K
        Acl[:n, n] = -B[:, 0] * integral_gain
        Acl[n, :n] = c
    else:
        Acl = A - B @ K
    p = np.linalg.eigvals(Acl)
    return p[np.lexsort((p.imag, p.real))]


@dataclass(frozen=True, eq=False)
class StateFeedbackDesign:
    """A state-feedback gain that was given (or an LQR gain with ``Ki`` set by hand).

    Attributes
    ----------
    K : ndarray
        The gain, shape ``(1, n)``; ``u = K (x_d - x)``.
    Ki : float
        Gain on the integral of the tracked output's error (0: none).
    closed_loop_poles : ndarray
        See :func:`closed_loop_poles`.
    states : tuple of str
        Names of the states the gain multiplies.
    rule : str
        Where the gain came from.
    model : LinearModel
        The design model.
    base : object, optional
        The design the gain came from (an ``LQRDesign``), if any.
    """

    K: np.ndarray
    Ki: float
    closed_loop_poles: np.ndarray
    states: tuple[str, ...]
    rule: str
    model: LinearModel
    base: Any = None

    @property
    def gain(self) -> np.ndarray:
        """The gain as a 1-D array."""
        return self.K.ravel()

    def __repr__(self) -> str:
        return short_repr(self, K=self.gain, Ki=self.Ki, closed_loop_poles=self.closed_loop_poles,
                          rule=self.rule)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        out = {"K": self.gain.tolist(), "Ki": self.Ki, "states": list(self.states),
               "closed_loop_poles": poles_to_pairs(self.closed_loop_poles), "rule": self.rule}
        if self.base is not None and hasattr(self.base, "to_dict"):
            out["base"] = self.base.to_dict()
        return out


def state_feedback_design(model: LinearModel, gain: Sequence[float], *, integral_gain: float = 0.0,
                          output: str | None = None, rule: str = "gain given",
                          base: Any = None) -> StateFeedbackDesign:
    """A :class:`StateFeedbackDesign` of ``gain`` on ``model``.

    Raises
    ------
    DesignError
        A gain of the wrong length or with non-finite entries.

    Examples
    --------
    >>> m = LinearModel([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]], ("x", "v"), ("u",),
    ...                 ("x",))
    >>> state_feedback_design(m, [2, 3]).closed_loop_poles.real.round(9).tolist()
    [-2.0, -1.0]
    """
    K = np.asarray(gain, dtype=float).ravel()
    if K.size != model.n_states:
        raise DesignError(f"the gain needs {model.n_states} entries, one per state "
                          f"({', '.join(model.states)}); got {K.size}")
    if not np.all(np.isfinite(K)) or not math.isfinite(integral_gain):
        raise DesignError("the gain must be finite")
    poles = closed_loop_poles(model, K, integral_gain=integral_gain, output=output)
    return StateFeedbackDesign(K[None, :], float(integral_gain), poles, model.states, rule,
                               model, base)
