"""The shared formatters accept the JSON forms of infinite numbers."""

import math

from flexlab.report.text import as_number, fixed, table_value, with_numbers


def test_json_non_finite_strings_become_numbers_again():
    r = with_numbers({"a": "inf", "b": ["-inf", {"c": "nan"}], "d": "text", "e": 1.5})
    assert r["a"] == math.inf and r["b"][0] == -math.inf and math.isnan(r["b"][1]["c"])
    assert r["d"] == "text" and r["e"] == 1.5
    assert f"{r['b'][0]:.1f} %" == "-inf %"  # what crashed a report for Ks=0.01


def test_formatters():
    assert fixed("-inf") == "-inf" and fixed(2.0, 1) == "2.0" and fixed(None) == "None"
    assert table_value("inf") == math.inf and table_value("x") == "x"
    assert as_number(True) is True
