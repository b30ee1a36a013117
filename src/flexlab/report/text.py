"""Small text formatters shared by the reports and the terminal summaries."""

from __future__ import annotations

import numpy as np

from flexlab.report.mathml import latex_to_mathml, matrix_latex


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
    """A number stays a number (right-aligned in tables); ``"inf"``/``"nan"`` stay text."""
    return v if isinstance(v, (int, float)) else str(v)


def fixed(v, digits: int = 3) -> str:
    """A number with fixed decimals, or the text it stands for (``"inf"``)."""
    return f"{v:.{digits}f}" if isinstance(v, (int, float)) else str(v)
