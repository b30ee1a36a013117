"""A streaming reader of numeric CSV tables with a header row.

The body is parsed in blocks of :data:`BLOCK_ROWS` lines by numpy's compiled parser, so
memory stays near the size of the numbers themselves (8 bytes a value, less than the
text) instead of a Python object per cell; a block that does not parse is read again
line by line to name the exact line, column and value.

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "rec.csv"
>>> _ = p.write_text("time_s;alpha_rad\\n" + "".join(f"{i / 100};{i}\\n" for i in range(12)))
>>> header, data = read_csv_table(p)
>>> header, data.shape
(['time_s', 'alpha_rad'], (12, 2))
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np

from flexlab.errors import DataError

__all__ = ["BLOCK_ROWS", "read_csv_table"]

#: Lines parsed at a time.
BLOCK_ROWS = 65536
_DELIMITERS = (",", ";", "\t")


def read_csv_table(path: str | Path, *, min_rows: int = 10) -> tuple[list[str], np.ndarray]:
    """The header and the numeric body of a CSV file.

    The first non-blank line that does not start with ``#`` is the header, and the
    lines starting with ``#`` before it are comments (flexlab writes the deadline
    policy of a real rig's run there).  When that line already holds numbers, the
    last ``#`` line is the header (numpy's ``savetxt`` writes ``# time_s,...``).  The
    header's separator (comma, semicolon or tab) is the file's.  Blank lines are
    skipped.

    Parameters
    ----------
    path : path-like
        The file.
    min_rows : int
        Fewest data rows accepted.

    Returns
    -------
    header, data : list of str, ndarray
        Column names (stripped) and an ``(n_rows, n_columns)`` float array.

    Raises
    ------
    DataError
        Unreadable or empty file, no header, too few rows, a row with another number
        of fields than the header, or a non-numeric value (the message gives the line).
    """
    p = Path(path)
    try:
        with open(p, encoding="utf-8-sig") as f:
            header, delim, line_no, first = _header(p, f)
            body = itertools.chain(first, f)
            blocks = []
            while True:
                lines = list(itertools.islice(body, BLOCK_ROWS))
                if not lines:
                    break
                blocks.append(_parse_block(p, lines, line_no + 1, header, delim))
                line_no += len(lines)
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read {p.name}: {exc}") from None
    n_rows = sum(b.shape[0] for b in blocks)
    if n_rows < min_rows:
        raise DataError(f"{p.name} has only {n_rows} data rows; at least {min_rows} needed")
    data = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
    return header, data


def _header(p: Path, f) -> tuple[list[str], str, int, list[str]]:
    """Header, separator, lines read, and the body's first line if it was read already."""
    line_no = 0
    comment = None
    for raw in f:
        line_no += 1
        if not raw.strip():
            continue
        if raw.lstrip().startswith("#"):
            comment = raw
            continue
        break
    else:
        if comment is None:
            raise DataError(f"{p.name} is empty")
        raw = None
    first: list[str] = []
    if raw is None or (comment is not None and _cells_are_numbers(raw)):
        first = [] if raw is None else [raw]  # numbers: the last comment names the columns
        line_no -= len(first)
        raw = comment
    head = raw.lstrip().lstrip("#").strip()
    delim = next((d for d in _DELIMITERS if d in head), ",")
    header = [h.strip() for h in next(csv.reader([head], delimiter=delim))]
    if all(_is_number(h) for h in header):
        raise DataError(f"{p.name} has no header row; the first line must name the columns "
                        "(e.g. time_s,alpha_rad)")
    return header, delim, line_no, first


def _cells_are_numbers(line: str) -> bool:
    text = line.strip()
    delim = next((d for d in _DELIMITERS if d in text), ",")
    return all(_is_number(c) for c in next(csv.reader([text], delimiter=delim)))


def _parse_block(p: Path, lines: list[str], first_line: int, header: list[str],
                 delim: str) -> np.ndarray:
    n = len(header)
    try:
        block = np.loadtxt(lines, delimiter=delim, ndmin=2, dtype=float, comments=None,
                           quotechar='"')
    except ValueError as exc:
        _diagnose(p, lines, first_line, header, delim)
        raise DataError(f"{p.name}: cannot read lines {first_line}-{first_line + len(lines) - 1}"
                        f" as numbers ({exc})") from None
    if block.size == 0:
        return np.empty((0, n))
    if block.shape[1] != n:
        _diagnose(p, lines, first_line, header, delim)
    return block


def _diagnose(p: Path, lines: list[str], first_line: int, header: list[str], delim: str) -> None:
    """Find the first bad line of a block and raise its message."""
    for offset, line in enumerate(lines):
        if not line.strip():
            continue
        row = next(csv.reader([line.strip("\r\n")], delimiter=delim))
        number = first_line + offset
        if len(row) != len(header):
            raise DataError(f"{p.name}, line {number}: {len(row)} fields, the header has "
                            f"{len(header)}")
        for c, cell in enumerate(row):
            if not _is_number(cell):
                raise DataError(f"{p.name}, line {number}: non-numeric value {cell.strip()!r} "
                                f"in column {header[c]!r}")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return "_" not in cell
