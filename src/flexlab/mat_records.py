"""MAT files as QUARC and Simulink save them: which variable, which layout, which row.

Two layouts hold a record:

* **scope** ("Array with time", what the workbooks' scopes save): ``data_<signal>``,
  N x 2 or N x 3, time in the first column and the measured value in the last; a
  Simulink "structure with time" is read too.
* **To File** (QUARC's To File block): a matrix whose first row is time and whose other
  rows are the elements of the block's input, one column per sample, under the block's
  variable name (``ans`` by default).  flexlab writes the rows' names beside it
  (``<var>_rows``, e.g. ``"time_s,theta_deg,alpha_deg"``); QUARC does not.

A variable is chosen with ``var="NAME"``, a row of it with ``var="NAME:ROW"`` (MATLAB's
``NAME(ROW,:)``; row 1 is time; for a scope matrix ``NAME(:,ROW)``).  Without ``var``,
``data_<signal>`` is used, else a To File matrix whose row names include the signal,
else the only numeric matrix of the file; with several and no way to tell, the reader
lists them and asks for ``var``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexlab.errors import DataError
from flexlab.fileio import file_head

__all__ = ["MatRecord", "load_mat", "matrix_variables", "parse_var", "pick_record",
           "record_of"]

_V73 = b"MATLAB 7.3 MAT-file"


@dataclass(frozen=True, eq=False)
class MatRecord:
    """Time and value columns of one MAT variable.

    ``columns`` is ``(N, k)``; ``names`` are the row names flexlab wrote (``None`` for
    a file from elsewhere); ``layout`` is ``"scope"``, ``"to-file"`` or ``"struct"``.
    """

    var: str
    time: np.ndarray
    columns: np.ndarray
    layout: str
    names: tuple[str, ...] | None = None


def load_mat(p: Path) -> dict:
    """The variables of a MAT file (v4 to v7); a one-line error for anything else."""
    from scipy.io import loadmat

    if file_head(p, 128).startswith(_V73):
        raise DataError(f"{p.name} is a MATLAB v7.3 (HDF5) file, which flexlab does not read; "
                        "save it again in MATLAB with save(..., '-v7')")
    try:
        mat = loadmat(p, squeeze_me=False, struct_as_record=False)
    except Exception as exc:  # scipy raises several types for a file that is not MAT
        raise DataError(f"cannot read {p.name} as a MAT file: {exc}") from None
    return {k: v for k, v in mat.items() if not k.startswith("__")}


def parse_var(var: str | None) -> tuple[str | None, int | None]:
    """``"ans:3"`` -> ``("ans", 3)``; ``"ans"`` -> ``("ans", None)``.

    Examples
    --------
    >>> parse_var("ans:3"), parse_var("data_alpha"), parse_var(None)
    (('ans', 3), ('data_alpha', None), (None, None))
    """
    if var is None:
        return None, None
    name, sep, row = str(var).partition(":")
    name = name.strip()
    if not name:
        raise DataError(f"--var expects NAME or NAME:ROW (e.g. ans or ans:3); got {var!r}")
    if not sep:
        return name, None
    try:
        index = int(row)
    except ValueError:
        raise DataError(f"--var {var}: the row must be a whole number (e.g. ans:3 for "
                        f"MATLAB's ans(3,:)); got {row!r}") from None
    if index < 2:
        raise DataError(f"--var {var}: row 1 is time; the values start at row 2")
    return name, index


def matrix_variables(mat: dict) -> list[str]:
    """Names of the variables that can hold a record (numeric matrices, structures)."""
    out = []
    for k, v in mat.items():
        if k.endswith("_rows") or k == "flexlab_units":
            continue
        if isinstance(v, np.ndarray) and v.dtype.kind in "fiuc" and v.ndim == 2 \
                and min(v.shape) >= 2:
            out.append(k)
        elif _struct(v) is not None:
            out.append(k)
    return sorted(out)


def record_of(p: Path, mat: dict, var: str) -> MatRecord:
    """The record held by ``mat[var]`` (refusing complex and malformed data)."""
    raw = mat[var]
    struct = _struct(raw)
    if struct is not None:
        t = _real(p, var, struct.time).ravel()
        values = struct.signals
        values = values.item() if isinstance(values, np.ndarray) and values.size == 1 else values
        vals = _real(p, var, getattr(values, "values", values))
        if vals.size % max(t.size, 1):
            raise DataError(f"{p.name}: {var} has {vals.size} values for {t.size} sample times")
        return MatRecord(var, t, vals.reshape(t.size, -1), "struct")
    a = _real(p, var, raw)
    if a.ndim != 2 or min(a.shape) < 2:
        raise DataError(f"{p.name}: {var} has shape {a.shape}; expected N x 2 with time in the "
                        "first column (or 2 x N with time in the first row)")
    names = None
    if f"{var}_rows" in mat:
        names = tuple(n.strip() for n in _text(mat[f"{var}_rows"]).split(","))
    if a.shape[0] < a.shape[1]:  # To File: time in the first row
        if names is not None and len(names) != a.shape[0]:
            names = None
        return MatRecord(var, a[0], a[1:].T, "to-file", None if names is None else names[1:])
    return MatRecord(var, a[:, 0], a[:, 1:], "scope")


def pick_record(p: Path, mat: dict, signal: str, var: str | None,
                candidates: tuple[str, ...], matches) -> tuple[MatRecord, int, str | None]:
    """Choose the variable and the value column of ``signal``.

    Parameters
    ----------
    candidates : tuple of str
        Scope variable names of the signal (``data_alpha``, ...), in order.
    matches : callable
        ``matches(name) -> bool``: does a row name (``alpha_deg``) hold ``signal``?

    Returns
    -------
    record, column, name
        The record, the index of the value column, and the row name used (or None).
    """
    name, row = parse_var(var)
    if name is None:
        name = next((c for c in candidates if c in mat), None)
    if name is None:
        named = [k for k in matrix_variables(mat) if f"{k}_rows" in mat
                 and any(matches(n) for n in _text(mat[f"{k}_rows"]).split(",")[1:])]
        # a data_<name> variable says which signal it holds: not a candidate for another
        usable = [k for k in matrix_variables(mat) if not k.startswith("data_")]
        if named:
            name = named[0]
        elif len(usable) == 1:
            name = usable[0]
        elif usable:
            listed = ", ".join(f"{k} ({_shape(mat[k])})" for k in usable)
            raise DataError(f"{p.name} has no variable {candidates[0]!r}; it has several that "
                            f"could hold {signal}: {listed}; choose one with --var NAME (var= "
                            "in Python)")
        else:
            raise DataError(f"{p.name} has no variable {candidates[0]!r}; variables found: "
                            f"{', '.join(sorted(mat)) or '(none)'}")
    if name not in mat:
        raise DataError(f"{p.name} has no variable {name!r}; variables found: "
                        f"{', '.join(sorted(mat)) or '(none)'}")
    rec = record_of(p, mat, name)
    k = rec.columns.shape[1]
    if row is not None:
        if row - 2 >= k:
            raise DataError(f"{p.name}: {name} has rows 1-{k + 1} (row 1 is time); got row {row}")
        return rec, row - 2, None if rec.names is None else rec.names[row - 2]
    if rec.names is not None:
        hits = [i for i, n in enumerate(rec.names) if matches(n)]
        if len(hits) == 1:
            return rec, hits[0], rec.names[hits[0]]
    if k == 1 or name in candidates:
        return rec, k - 1, None  # scope convention: the measured value is the last column
    where = "row" if rec.layout == "to-file" else "column"
    options = ", ".join(f"{name}:{i}" for i in range(2, k + 2))
    raise DataError(f"{p.name}: {name} holds {k} signals besides time ({where}s 2-{k + 1}) and "
                    f"does not say which is {signal}; choose one with --var {options} (var= "
                    "in Python)")


def _shape(raw) -> str:
    return "structure with time" if _struct(raw) is not None else \
        " x ".join(map(str, np.shape(raw)))


def _struct(raw):
    if isinstance(raw, np.ndarray) and raw.dtype == object and raw.size == 1:
        raw = raw.item()
    return raw if hasattr(raw, "_fieldnames") and "time" in raw._fieldnames else None


def _real(p: Path, var: str, raw) -> np.ndarray:
    a = np.asarray(raw)
    if a.dtype.kind == "c" or (a.dtype == object and any(isinstance(v, complex)
                                                          for v in a.ravel()[:100])):
        raise DataError(f"{p.name}: {var} holds complex numbers; a measured record is real "
                        "(save its real part, or the magnitude, as a real matrix)")
    try:
        return np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{p.name}: {var} is not a numeric matrix") from None


def _text(raw) -> str:
    a = np.asarray(raw)
    if a.dtype.kind in "US":
        return "".join(str(v) for v in a.ravel())
    return str(raw)
