"""Small text formatters shared by the reports and the terminal summaries.

Results are JSON-ready when a report is built from them: an infinite or undefined
number is the string ``"inf"``, ``"-inf"`` or ``"nan"``.  :func:`with_numbers` turns
them back into floats, so that a report's format specifications (``:.2f``) work on
every value (Python prints ``inf``, ``-inf`` and ``nan`` for them), and the helpers
below accept both forms.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flexlab.report.mathml import latex_to_mathml, matrix_latex

_NON_FINITE = {"inf": float("inf"), "-inf": float("-inf"), "nan": float("nan")}


def as_number(v: Any) -> Any:
    """``"inf"``, ``"-inf"`` and ``"nan"`` as floats; anything else unchanged.

    Examples
    --------
    >>> as_number("-inf"), as_number(2.5), as_number("n/a")
    (-inf, 2.5, 'n/a')
    """
    return _NON_FINITE.get(v, v) if isinstance(v, str) else v


def with_numbers(obj: Any) -> Any:
    """A copy of JSON-ready results with the non-finite strings turned back into floats.

    Examples
    --------
    >>> with_numbers({"settling_time_s": "inf", "steps": [{"x": "-inf"}], "rule": "worst"})
    {'settling_time_s': inf, 'steps': [{'x': -inf}], 'rule': 'worst'}
    >>> f"{with_numbers('-inf'):.1f}"
    '-inf'
    """
    if isinstance(obj, dict):
        return {k: with_numbers(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [with_numbers(v) for v in obj]
    if isinstance(obj, tuple):
        return tuple(with_numbers(v) for v in obj)
    return as_number(obj)


def matrix_text(m) -> str:
    """A matrix as aligned rows in brackets (for a ``<pre>`` block)."""
    rows = np.atleast_2d(np.asarray(m, dtype=float))
    return "\n".join("[" + "  ".join(f"{v:10.4g}" for v in row) + "]" for row in rows)


def matrix_mathml(m, *, digits: int = 4) -> str:
    """A matrix as MathML (a bracketed table), for a raw table cell or paragraph.

    Examples
    --------
    >>> matrix_mathml([[1, 0], [0, 1]]).count("<mtr>")
    2
    """
    return latex_to_mathml(matrix_latex(m, digits=digits))


def poles_text(pairs) -> str:
    """Poles given as ``[re, im]`` pairs, e.g. ``-6.581 - 15.882j, -0.870``."""
    return ", ".join(f"{a:.3f}" if abs(b) < 1e-9 else
                     f"{a:.3f} {'+' if b > 0 else '-'} {abs(b):.3f}j" for a, b in pairs)


def table_value(v) -> float | str:
    """A number stays a number (right-aligned in tables), ``"inf"`` and ``"nan"`` included.

    Examples
    --------
    >>> table_value("-inf"), table_value(3), table_value(None)
    (-inf, 3, 'None')
    """
    v = as_number(v)
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def fixed(v, digits: int = 3) -> str:
    """A number with fixed decimals; ``inf``, ``-inf`` and ``nan`` as such.

    Examples
    --------
    >>> fixed(1.23456), fixed("-inf"), fixed(float("nan"), 1)
    ('1.235', '-inf', 'nan')
    """
    v = as_number(v)
    return f"{v:.{digits}f}" if isinstance(v, (int, float)) else str(v)


def stage_line(name: str, stage: dict, *extra: tuple[str, str, str, int]) -> str:
    """One terminal line for a tracking stage of the JSON-ready results.

    ``extra`` adds ``(label, key, unit, digits)`` columns between the overshoot and the
    voltage, e.g. ``("|alpha|max", "max_abs_deflection_deg", "deg", 3)``.
    """
    verdict = ", ".join(f"{k} {'pass' if v['pass'] else 'FAIL'}" for k, v in stage["specs"].items())
    cols = [f"ts={fixed(stage['settling_time_s'])} s", f"PO={fixed(stage['overshoot_percent'])} %"]
    cols += [f"{label}={fixed(stage[key], digits)} {unit}" for label, key, unit, digits in extra]
    cols.append(f"|Vm|max={fixed(stage['max_abs_voltage_V'])} V")
    return f"{name:{max(14, len(name) + 1)}s} " + "  ".join(cols) + f"  [{verdict}]"
