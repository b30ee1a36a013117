"""The streaming CSV reader: the same numbers as a plain parser, errors with line numbers."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

import flexlab.csv_table as csv_table
from flexlab.csv_table import read_csv_table
from flexlab.errors import DataError


def reference(text: str, delim=","):
    """An independent parse with the csv module and float()."""
    rows = [r for r in csv.reader(io.StringIO(text.lstrip("\ufeff")), delimiter=delim) if r]
    return [h.strip() for h in rows[0]], np.array([[float(c) for c in r] for r in rows[1:]])


@pytest.mark.parametrize("text, delim", [
    ("time_s,alpha_rad\n" + "".join(f"{i * 1e-3:.6g},{np.sin(i):.12g}\n" for i in range(50)), ","),
    ("\ufefftime_s;alpha_deg\r\n" + "".join(f"{i};{-i * 0.5}\r\n" for i in range(20)), ";"),
    ("time_s\tx_2_m\n\n" + "".join(f" {i} \t {i * 2e-3} \n\n" for i in range(20)), "\t"),
    ('time_s,alpha_rad\n' + "".join(f'"{i}","{i / 7}"\n' for i in range(20)), ","),
])
def test_same_numbers_as_a_plain_parser(tmp_path, text, delim):
    p = tmp_path / "r.csv"
    p.write_bytes(text.encode("utf-8"))
    header, data = read_csv_table(p)
    h2, d2 = reference(text.replace('"', ""), delim)
    assert header == h2
    np.testing.assert_array_equal(data, d2)


def test_blocks_join_seamlessly_and_errors_name_the_line(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_table, "BLOCK_ROWS", 7)  # many blocks
    lines = [f"{i},{i * i}" for i in range(100)]
    p = tmp_path / "r.csv"
    p.write_text("t,alpha_rad\n" + "\n".join(lines) + "\n")
    header, data = read_csv_table(p)
    np.testing.assert_array_equal(data[:, 1], np.arange(100.0) ** 2)
    lines[73] = "73,abc"
    p.write_text("t,alpha_rad\n" + "\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"^r.csv, line 75: non-numeric value 'abc' in column "
                       r"'alpha_rad'$"):
        read_csv_table(p)
    lines[73] = "73,1,2"
    p.write_text("t,alpha_rad\n" + "\n".join(lines) + "\n")
    with pytest.raises(DataError, match=r"^r.csv, line 75: 3 fields, the header has 2$"):
        read_csv_table(p)


@pytest.mark.parametrize("text, fragment", [
    ("", "is empty"),
    ("\n\n  \n", "is empty"),
    ("1,2\n3,4\n", "has no header row"),
    ("t,alpha_rad\n1,2\n", "has only 1 data rows; at least 10 needed"),
    ("t,alpha_rad\n" + "1,\n" * 12, "line 2: non-numeric value '' in column 'alpha_rad'"),
    ("t,alpha_rad\n" + "1_0,2\n" * 12, "line 2: non-numeric value '1_0' in column 't'"),
])
def test_bad_tables(tmp_path, text, fragment):
    p = tmp_path / "r.csv"
    p.write_text(text)
    with pytest.raises(DataError) as exc:
        read_csv_table(p)
    assert fragment in str(exc.value)


def test_not_text(tmp_path):
    p = tmp_path / "r.csv"
    p.write_bytes(b"\xff\xfe\x00\x01binary")
    with pytest.raises(DataError, match="cannot read r.csv"):
        read_csv_table(p)
