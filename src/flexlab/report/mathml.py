"""LaTeX to MathML at build time, so a report shows equations with no network and no script.

The conversion is done by ``latex2mathml``; this module adds what the reports need
around it: matrices from arrays, numbers in scientific notation, and display
equations.

Examples
--------
>>> "<mfrac>" in latex_to_mathml(r"\\zeta = \\frac{1}{\\sqrt{1 + (2\\pi/\\delta)^2}}")
True
>>> matrix_latex([[1.0, -2.5e-5]])
'\\\\begin{bmatrix} 1 & -2.5 \\\\times 10^{-5} \\\\end{bmatrix}'
"""

from __future__ import annotations

import math
import re

import numpy as np

_INT_OPS = re.compile(r"<mo>(&#x0222B;|&#x02211;|&#x0220F;)</mo>")


def latex_to_mathml(latex: str, *, display: bool = False) -> str:
    """MathML markup for ``latex`` (inline, or a display equation).

    Parameters
    ----------
    latex : str
        LaTeX math (without ``$``).
    display : bool
        Display style (``display="block"``): large operators and fractions.

    Returns
    -------
    str
        A ``<math>`` element.
    """
    from latex2mathml.converter import convert

    mathml = convert(latex, display="block" if display else "inline")
    mathml = mathml.replace("<mo>&#x0002F;</mo>", '<mo lspace="0" rspace="0">&#x0002F;</mo>')
    if display:  # integrals and sums at display size
        mathml = _INT_OPS.sub(r'<mo largeop="true" movablelimits="false">\1</mo>', mathml)
    return mathml


def number_latex(value: float, *, digits: int = 4) -> str:
    """A number in LaTeX: ``digits`` significant digits, powers of ten as ``\\times 10^{n}``.

    Examples
    --------
    >>> number_latex(1234567.0), number_latex(-0.5), number_latex(float("inf"))
    ('1.235 \\\\times 10^{6}', '-0.5', '\\\\infty')
    """
    v = float(value)
    if math.isnan(v):
        return r"\mathrm{n/a}"
    if math.isinf(v):
        return r"\infty" if v > 0 else r"-\infty"
    if v == 0:
        return "0"
    text = f"{v:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        return f"{mant} \\times 10^{{{int(exp)}}}"
    return text


def matrix_latex(matrix, *, digits: int = 4, brackets: str = "bmatrix") -> str:
    """A matrix (or a vector, as one row) as a LaTeX ``bmatrix``.

    Parameters
    ----------
    matrix : array_like
        1-D (a row) or 2-D real values.
    digits : int
        Significant digits of each entry; an entry below 1e-12 of the largest is written
        as 0 (the rounding noise of a matrix product).
    brackets : str
        ``bmatrix`` (square brackets) or ``pmatrix`` (parentheses).
    """
    rows = np.atleast_2d(np.asarray(matrix, dtype=float))
    scale = float(np.max(np.abs(rows[np.isfinite(rows)]), initial=0.0))
    rows = np.where(np.abs(rows) < 1e-12 * scale, 0.0, rows)  # rounding noise of a product
    body = r" \\ ".join(" & ".join(number_latex(v, digits=digits) for v in row) for row in rows)
    return f"\\begin{{{brackets}}} {body} \\end{{{brackets}}}"


def poles_latex(pairs, *, digits: int = 4) -> str:
    """Poles given as ``[re, im]`` pairs, as a LaTeX list ``-1.2 \\pm 3.4j, -5``."""
    out, seen = [], set()
    for re_, im in pairs:
        key = (round(re_, 9), round(abs(im), 9))
        if abs(im) < 1e-9:
            out.append(number_latex(re_, digits=digits))
        elif key not in seen:
            seen.add(key)
            out.append(f"{number_latex(re_, digits=digits)} \\pm "
                       f"{number_latex(abs(im), digits=digits)}\\,j")
    return r",\; ".join(out)
