"""Frozen parameter sets: a value, a unit and a source for every field.

A :class:`ParameterSet` is immutable.  :meth:`ParameterSet.replace` returns a new
set with some values overridden (validated, derived values recomputed), and
:meth:`ParameterSet.diff` tells two sets apart.  Derived values (for example the
link inertia ``Jl = ml * Ll**2 / 3``) follow their inputs unless the user sets
them explicitly, in which case the explicit value is kept and marked as set.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from dataclasses import replace as dc_replace

from flexlab.errors import ParameterError

#: The checks a parameter value can be subject to.
KINDS = ("positive", "nonnegative", "efficiency", "any")

_KIND_TEXT = {
    "positive": "must be positive",
    "nonnegative": "must be zero or positive",
    "efficiency": "must lie in (0, 1]",
}

#: Plausible magnitudes of a lab-scale rig by SI unit, ``(low, high)``: wide enough for
#: any bench plant (a stiffness 100x softer than the link's still runs), narrow enough
#: that the model's matrices stay far from overflow.  A zero allowed by the kind
#: (``nonnegative``) is always accepted; ``Parameter.bounds`` overrides the unit's range.
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "Ohm": (1e-3, 1e3),
    "N*m/A": (1e-5, 10.0),
    "V/(rad/s)": (1e-5, 10.0),
    "-": (1e-3, 1e4),
    "kg": (1e-5, 1e3),
    "m": (1e-5, 100.0),
    "kg*m^2": (1e-10, 10.0),
    "N*m/(rad/s)": (1e-9, 100.0),
    "N*m*s/rad": (1e-9, 100.0),
    "N*m/rad": (1e-6, 1e4),
    "N/m": (1e-3, 1e7),
    "N*s/m": (1e-6, 1e4),
    "Pa": (1e3, 1e13),
    "m^4": (1e-24, 1e-2),
}


@dataclass(frozen=True)
class Parameter:
    """One physical parameter.

    Parameters
    ----------
    name : str
        Symbol used in code, on the command line (``--set NAME=VALUE``) and in files.
    value : float
        Value in SI units.
    unit : str
        Unit of ``value`` (SI).
    source : str
        Where the value comes from, and why it was chosen where sources disagree.
    description : str
        What the parameter is.
    kind : str
        Validation rule, one of ``positive``, ``nonnegative``, ``efficiency``, ``any``.
    derived : bool
        True while the value is computed from other parameters.
    """

    name: str
    value: float
    unit: str
    source: str
    description: str
    kind: str = "positive"
    derived: bool = False
    bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown parameter kind {self.kind!r}")
        check_value(self.name, self.value, self.kind, self.description, self.unit,
                    bounds=self.bounds)

    @property
    def plausible_range(self) -> tuple[float, float] | None:
        """``bounds``, else the range of the unit in :data:`PLAUSIBLE_RANGES` (or None)."""
        return plausible_range(self.unit, self.kind, self.bounds)


def plausible_range(unit: str, kind: str, bounds: tuple[float, float] | None = None
                    ) -> tuple[float, float] | None:
    """The plausible ``(low, high)`` of a value of this unit and kind (None: unbounded).

    Examples
    --------
    >>> plausible_range("N*m/rad", "positive")
    (1e-06, 10000.0)
    >>> plausible_range("-", "efficiency") is None  # (0, 1] says it all
    True
    """
    if kind == "efficiency":
        return None
    return bounds if bounds is not None else PLAUSIBLE_RANGES.get(unit)


def check_value(name: str, value: float, kind: str, description: str = "", unit: str = "", *,
                bounds: tuple[float, float] | None = None, derived_from: str = "") -> None:
    """Raise :class:`ParameterError` when ``value`` breaks the rule ``kind`` or its range.

    The range is ``bounds`` or the unit's plausible range (:data:`PLAUSIBLE_RANGES`);
    the message gives the limits.

    Examples
    --------
    >>> check_value("Ks", 1e308, "positive", "link stiffness", "N*m/rad")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexlab.errors.ParameterError: Ks (link stiffness, N*m/rad) must lie between 1e-06 and ...
    """
    what = f"{name} ({description}, {unit})" if description else name
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ParameterError(f"{what} must be a number; got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{what} must be finite; got {value!r}")
    ok = {
        "positive": value > 0,
        "nonnegative": value >= 0,
        "efficiency": 0 < value <= 1,
        "any": True,
    }[kind]
    origin = f" (derived from {derived_from})" if derived_from else ""
    if not ok:
        raise ParameterError(f"{what} {_KIND_TEXT[kind]}; got {value:g}{origin}")
    limits = plausible_range(unit, kind, bounds)
    if limits is None or (kind == "nonnegative" and value == 0):
        return
    lo, hi = limits
    size = abs(value) if kind == "any" else value
    if kind == "any" and size == 0:
        return
    if not lo <= size <= hi:
        sign = "|value| " if kind == "any" else ""
        raise ParameterError(f"{what} {sign}must lie between {lo:g} and {hi:g} {unit} for a "
                             f"lab-scale rig; got {value:g}{origin}")


#: A derived value: the names it depends on and how to compute it from a value mapping.
Derivation = tuple[tuple[str, ...], Callable[[Mapping[str, float]], float]]


class ParameterSet(Mapping[str, float]):
    """An immutable, named collection of :class:`Parameter`.

    Values are read as attributes (``p.Ks``) or items (``p["Ks"]``); the full
    records (unit, source) are in :attr:`records`.

    Parameters
    ----------
    name : str
        Name of the set, e.g. ``"rotary-flexible-link nominal"``.
    parameters : iterable of Parameter
        The parameters, in presentation order.
    derivations : mapping, optional
        ``{name: (inputs, function)}`` for values that follow other values.
    """

    __slots__ = ("_name", "_records", "_derivations")

    def __init__(
        self,
        name: str,
        parameters: Iterable[Parameter],
        derivations: Mapping[str, Derivation] | None = None,
    ) -> None:
        records = {p.name: p for p in parameters}
        derivations = dict(derivations or {})
        for key in derivations:
            if key not in records:
                raise ValueError(f"derivation for unknown parameter {key!r}")
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_derivations", derivations)
        object.__setattr__(self, "_records", self._derive(records))

    # --- construction helpers -------------------------------------------------
    def _derive(self, records: dict[str, Parameter]) -> dict[str, Parameter]:
        values = {k: r.value for k, r in records.items()}
        out = dict(records)
        for key, (inputs, func) in self._derivations.items():
            rec = out[key]
            if rec.derived:
                try:
                    value = float(func(values))
                except (OverflowError, ZeroDivisionError, ValueError):
                    value = float("nan")
                values[key] = value
                check_value(rec.name, value, rec.kind, rec.description, rec.unit,
                            bounds=rec.bounds, derived_from=", ".join(inputs))
                out[key] = dc_replace(rec, value=value)
        return out

    # --- mapping protocol -----------------------------------------------------
    def __getitem__(self, key: str) -> float:
        try:
            return self._records[key].value
        except KeyError:
            raise ParameterError(self._unknown_message(key)) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._records)

    def __len__(self) -> int:
        return len(self._records)

    def __getattr__(self, key: str) -> float:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self._records[key].value
        except KeyError:
            raise AttributeError(self._unknown_message(key)) from None

    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError("ParameterSet is immutable; use replace(name=value)")

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={v.value:.6g}" for k, v in self._records.items())
        return f"ParameterSet({self._name!r}: {body})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ParameterSet):
            return NotImplemented
        return self.as_dict() == other.as_dict()

    def __hash__(self) -> int:
        return hash(tuple(sorted(self.as_dict().items())))

    # --- public API -----------------------------------------------------------
    @property
    def name(self) -> str:
        """Name of the set."""
        return self._name

    @property
    def records(self) -> dict[str, Parameter]:
        """The full parameter records (value, unit, source), in order."""
        return dict(self._records)

    def as_dict(self) -> dict[str, float]:
        """Values by name."""
        return {k: r.value for k, r in self._records.items()}

    def _unknown_message(self, key: str) -> str:
        same = [k for k in self._records if k.lower() == key.lower()]
        hint = f" (did you mean {same[0]!r}? names are case-sensitive)" if same else ""
        return (
            f"unknown parameter {key!r} for {self._name}{hint}; "
            f"known names: {' '.join(self._records)}"
        )

    def replace(self, *, name: str | None = None, source: str = "set by user",
                **overrides: float) -> ParameterSet:
        """Return a new set with some values overridden.

        Parameters
        ----------
        name : str, optional
            Name of the new set (default: the current name).
        source : str
            Source recorded for the overridden values.
        **overrides : float
            New values by parameter name.

        Returns
        -------
        ParameterSet
            The new set; derived values are recomputed unless overridden.

        Raises
        ------
        ParameterError
            For an unknown name or a value that breaks the parameter's rule.

        Examples
        --------
        >>> from flexlab.params import rotary_flexible_link_nominal
        >>> p = rotary_flexible_link_nominal().replace(Ks=1.3)
        >>> p.Ks
        1.3
        """
        records = dict(self._records)
        for key, value in overrides.items():
            if key not in records:
                raise ParameterError(self._unknown_message(key))
            rec = records[key]
            if isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            check_value(key, value, rec.kind, rec.description, rec.unit, bounds=rec.bounds)
            records[key] = dc_replace(rec, value=value, source=source, derived=False)
        new = ParameterSet.__new__(ParameterSet)
        object.__setattr__(new, "_name", name or self._name)
        object.__setattr__(new, "_derivations", self._derivations)
        object.__setattr__(new, "_records", new._derive(records))
        return new

    def diff(self, other: ParameterSet, *, rtol: float = 0.0) -> dict[str, tuple[float, float]]:
        """Values that differ between two sets, as ``{name: (self, other)}``."""
        out = {}
        for key in self._records:
            a = self[key]
            b = other.get(key, float("nan"))
            if not (abs(a - b) <= rtol * max(abs(a), abs(b))):
                out[key] = (a, b)
        return out

    def table(self) -> list[dict[str, object]]:
        """Rows of ``name, value, unit, source, description`` for reports."""
        return [
            {"name": r.name, "value": r.value, "unit": r.unit, "source": r.source,
             "description": r.description, "derived": r.derived}
            for r in self._records.values()
        ]


def parse_assignments(items: Iterable[str] | None) -> dict[str, float]:
    """Parse ``NAME=VALUE`` strings (the CLI's ``--set``) into a dict.

    Raises
    ------
    ParameterError
        When an item is not of the form ``NAME=VALUE`` with a numeric value.

    Examples
    --------
    >>> parse_assignments(["Ks=1.2", "Beq=0.015"])
    {'Ks': 1.2, 'Beq': 0.015}
    """
    out: dict[str, float] = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(f"--set expects NAME=VALUE (e.g. Ks=1.2); got {item!r}")
        try:
            out[name] = float(text)
        except ValueError:
            raise ParameterError(
                f"--set {name}: value must be a number; got {text.strip()!r}"
            ) from None
    return out
