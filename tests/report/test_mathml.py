"""LaTeX to MathML and the number and matrix formats."""

import re

from flexlab.report.mathml import latex_to_mathml, matrix_latex, number_latex, poles_latex


def test_fraction_root_and_display_style():
    m = latex_to_mathml(r"\zeta = \frac{1}{\sqrt{1 + (2\pi/\delta)^2}}", display=True)
    assert m.startswith("<math") and 'display="block"' in m
    assert "<mfrac>" in m and "<msqrt>" in m and "&#x003B6;" in m  # zeta


def test_integral_is_a_large_operator_in_display_mode():
    m = latex_to_mathml(r"J = \int_0^\infty x^\top Q x \, dt", display=True)
    assert 'largeop="true"' in m


def test_matrix_has_its_rows_and_entries():
    m = latex_to_mathml(matrix_latex([[0, 1], [-612.3, -35.2]]))
    assert m.count("<mtr>") == 2 and m.count("<mtd>") == 4
    assert re.findall(r"<mn>([^<]+)</mn>", m) == ["0", "1", "612.3", "35.2"]
    assert m.count("&#x02212;") == 2  # minus signs


def test_numbers():
    assert number_latex(0.0000123456) == r"1.235 \times 10^{-5}"
    assert number_latex(-42.0) == "-42"
    assert number_latex(float("nan")) == r"\mathrm{n/a}"
    assert matrix_latex([1, 2]) == r"\begin{bmatrix} 1 & 2 \end{bmatrix}"


def test_poles_pair_conjugates():
    assert poles_latex([[-1.5, 2.0], [-1.5, -2.0], [-3.0, 0.0]]) == \
        r"-1.5 \pm 2\,j,\; -3"
