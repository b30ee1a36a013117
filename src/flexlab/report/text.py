"""Small text formatters shared by the reports and the terminal summaries."""

from __future__ import annotations

import numpy as np


def matrix_text(m) -> str:
    """A matrix as aligned rows in brackets (for a ``<pre>`` block)."""
    rows = np.atleast_2d(np.asarray(m, dtype=float))
    return "\n".join("[" + "  ".join(f"{v:10.4g}" for v in row) + "]" for row in rows)


def poles_text(pairs) -> str:
    """Poles given as ``[re, im]`` pairs, e.g. ``-6.581 - 15.882j, -0.870``."""
    return ", ".join(f"{a:.3f}" if abs(b) < 1e-9 else
                     f"{a:.3f} {'+' if b > 0 else '-'} {abs(b):.3f}j" for a, b in pairs)


def table_value(v) -> float | str:
    """A number stays a number (right-aligned in tables); ``"inf"``/``"nan"`` stay text."""
    return v if isinstance(v, (int, float)) else str(v)


def fixed(v, digits: int = 3) -> str:
    """A number with fixed decimals, or the text it stands for (``"inf"``)."""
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
