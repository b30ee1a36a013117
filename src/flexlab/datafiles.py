"""Read recorded signals from CSV, QUARC-style MAT and flexlab NPZ files.

Every value comes back in SI units (radians for angles).

* **CSV**: a header row (optionally starting with ``#``), comma, semicolon or
  tab separated.  The time column is called ``time``, ``t`` (optionally with a
  unit: ``time_s``, ``t_s``, ``time (s)``, ``time [ms]``; seconds when none is
  given).  Every other column names its unit: ``alpha_rad``, ``alpha_deg``,
  ``alpha (deg)``, ``alpha [rad]``, ``theta_dot_rad_per_s``, ``voltage_V``.  A
  known angle-like signal without a unit (plain ``alpha``) is refused, because
  a silent mix-up of degrees and radians would corrupt every result, unless
  ``units=`` says what it is.
  Two columns for one signal (``alpha_deg`` and ``alpha_rad``) are ambiguous and
  refused unless ``units=`` (or a signal name with a unit, ``alpha_rad``) picks one.
  The file is parsed in blocks (:mod:`flexlab.csv_table`): memory stays below the
  file's size plus the array.
* **MAT** (what the workbooks' Simulink scopes save): ``data_<signal>`` with the
  time in the first column and the measured value in the last (N x 2, or N x 3
  for ``data_theta`` = time, setpoint, measured), or the transpose (time in the
  first row), or a Simulink "structure with time"; or QUARC's **To File** layout
  (a matrix, first row time, one column per sample, often called ``ans``), chosen
  with ``var="ans"`` or ``var="ans:3"`` (MATLAB's ``ans(3,:)``) when the file does
  not say which row is the signal (:mod:`flexlab.mat_records`).  Angles are in
  degrees by QUARC convention (``mat_units="deg"``), as :meth:`flexlab.runs.Run.to_mat`
  writes them; cart positions in millimetres, as the cart labs' scopes record them;
  voltages in volts.  Complex data are refused.
* **NPZ** as written by :meth:`flexlab.runs.Run.to_npz` (SI already).

:func:`read_signals` reads several records for one identification and refuses the
same file given twice and two files holding the same samples.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from flexlab.csv_table import read_csv_table
from flexlab.errors import DataError
from flexlab.fileio import file_head
from flexlab.mat_records import load_mat, pick_record, record_of
from flexlab.runs import SIGNAL_UNITS, Run, column_name
from flexlab.units import RAD_PER_DEG

__all__ = ["SUPPORTED_EXTENSIONS", "read_run", "read_signal", "read_signals"]

SUPPORTED_EXTENSIONS = (".csv", ".mat", ".npz")
MIN_ROWS = 10

# unit token (lower case) -> (quantity, factor to SI)
_UNITS = {
    "s": ("time", 1.0), "ms": ("time", 1e-3),
    "rad": ("angle", 1.0), "deg": ("angle", RAD_PER_DEG),
    "rad/s": ("rate", 1.0), "rad_per_s": ("rate", 1.0),
    "deg/s": ("rate", RAD_PER_DEG), "deg_per_s": ("rate", RAD_PER_DEG),
    "v": ("voltage", 1.0), "m": ("length", 1.0), "mm": ("length", 1e-3), "cm": ("length", 1e-2),
    "m/s": ("speed", 1.0), "m_per_s": ("speed", 1.0), "mm/s": ("speed", 1e-3),
    "mm_per_s": ("speed", 1e-3),
    "m_s": ("length-time", 1.0), "m*s": ("length-time", 1.0),  # an integral of a position
}
_QUANTITY = {"s": "time", "rad": "angle", "rad/s": "rate", "V": "voltage", "m": "length",
             "m/s": "speed"}
_PHRASE = {"time": "a time", "angle": "an angle", "rate": "an angular rate",
           "voltage": "a voltage", "length": "a length", "speed": "a speed"}
_TIME_NAMES = ("time", "t")
_ALIASES = {"voltage": ("vm", "v_m"),  # QUARC scopes call the motor voltage "vm"
            "x_2": ("x2",), "x_c": ("xc",)}  # the cart scopes: data_x2, data_xc (mm)
#: QUARC-style MAT variables of the cart labs, recorded in millimetres as the lab's scopes.
_MAT_MM = ("data_x2", "data_xc", "data_dx", "data_x2_dot", "data_xc_dot")
#: Signal names of the QUARC-style MAT variables whose name is not ``data_<signal>``.
_MAT_NAMES = {"data_vm": "voltage", "data_vm_demand": "voltage_demand", "data_x2": "x_2",
              "data_xc": "x_c", "data_x2_dot": "x_2_dot", "data_xc_dot": "x_c_dot"}
_BRACKETED = re.compile(r"(.+?)\s*[(\[]\s*([^)\]]+?)\s*[)\]]")


def read_signal(path: str | os.PathLike, *, signal: str = "alpha", mat_units: str = "deg",
                units: str | None = None,
                var: str | None = None) -> tuple[np.ndarray, np.ndarray, str]:
    """Read the time and one signal from a data file.

    Parameters
    ----------
    path : path-like
        A ``.csv``, ``.mat`` or ``.npz`` file.
    signal : str
        Signal name (``alpha``, ``theta``, ``voltage``, ...).
    mat_units : {"deg", "rad"}
        Unit of angles in a MAT file (QUARC scopes record degrees).
    units : str, optional
        Unit of a CSV column whose name carries none (``"rad"``, ``"deg"``, ...), and
        the column to take when several hold the signal (``alpha_deg``, ``alpha_rad``).
    var : str, optional
        MAT variable to read (``"ans"``), and its row (``"ans:3"``, MATLAB's
        ``ans(3,:)``) when it holds several signals; see :mod:`flexlab.mat_records`.

    Returns
    -------
    time_s, values, description : ndarray, ndarray, str
        Time in seconds, values in SI units (radians), and a one-line summary
        of what was read.

    Raises
    ------
    DataError
        Missing, empty or malformed file, or the signal is not in it.

    Examples
    --------
    >>> t, alpha, what = read_signal("free_oscillation.csv")  # doctest: +SKIP
    >>> what  # doctest: +SKIP
    "alpha from column 'alpha_deg' of free_oscillation.csv (deg -> rad), 5000 samples"
    """
    p = _existing(path)
    ext = p.suffix.lower()
    signal, units = _signal_and_unit(signal, units)
    if var is not None and ext != ".mat":
        raise DataError(f"--var chooses a variable of a MAT file; {p.name} is not one")
    if ext == ".csv":
        header, data = read_csv_table(p, min_rows=MIN_ROWS)
        t = _time_column(p, header, data)
        col, unit = _find_column(p, header, signal, units)
        factor = _factor(p, header[col], signal, unit)
        values = data[:, col] * factor
        where = f"column {header[col]!r}"
        note = "" if factor == 1.0 else f" ({unit} -> {SIGNAL_UNITS.get(signal, 'SI')})"
    elif ext == ".mat":
        t, values, where, note = _read_mat_signal(p, signal, mat_units, var)
    else:
        t, values, where, note = _read_npz_signal(p, signal)
    _check_time(p, t)
    _check_values(p, signal, values)
    desc = f"{signal} from {where} of {p.name}{note}, {t.size} samples"
    return t, values, desc


def read_run(path: str | os.PathLike) -> Run:
    """Read a whole run (every signal, SI units) from a data file.

    Meant for files written by :meth:`flexlab.runs.Run.to_csv` (also reads
    ``Run.to_mat`` and ``Run.to_npz`` files).  CSV columns are converted from the
    unit in their names; a column of an unknown signal without a unit is kept
    as written.

    Examples
    --------
    >>> run = read_run("step_response.csv")  # doctest: +SKIP
    >>> run["theta"].max()  # doctest: +SKIP
    """
    p = _existing(path)
    ext = p.suffix.lower()
    meta: dict = {"source": str(p)}
    if ext == ".npz":
        return _read_npz_run(p)
    signals: dict[str, np.ndarray] = {}
    if ext == ".mat":
        t = None
        mat = load_mat(p)
        to_file = [k for k in mat if f"{k}_rows" in mat]
        if not any(k.startswith("data_") for k in mat) and to_file:
            return _to_file_run(p, mat, to_file[0], meta)
        simulated = _simulated_first_column(mat)
        for var in sorted(k for k in mat if k.startswith("data_")):
            rec = record_of(p, mat, var)
            tt, cols = rec.time, rec.columns
            t = tt if t is None else t
            if tt.shape != t.shape or not np.allclose(tt, t):
                raise DataError(f"{p.name}: {var} has other sample times than the rest")
            name = _MAT_NAMES.get(var, var[len("data_"):])
            scale = 1e-3 if var in _MAT_MM else 1.0
            if var in simulated and cols.shape[1] >= 2:
                signals[f"{name}_model"] = _mat_scale(name, cols[:, 0], "deg") * scale
            elif name in ("theta", "x_2") and cols.shape[1] >= 2:
                sp = "setpoint" if name == "theta" else "x_d"
                signals[sp] = _mat_scale(sp, cols[:, 0], "deg") * scale
            signals[name] = _mat_scale(name, cols[:, -1], "deg") * scale
        if "setpoint" in signals and np.all(np.isnan(signals["setpoint"])):
            del signals["setpoint"]  # files of flexlab 0.1.0 fill a missing setpoint with NaN
        if t is None:
            raise DataError(f"{p.name} has no data_* variables; it has: "
                            f"{', '.join(sorted(mat)) or '(none)'}")
    else:
        header, data = read_csv_table(p, min_rows=MIN_ROWS)
        t = _time_column(p, header, data)
        tcol = _time_index(header)
        _refuse_repeated_columns(p, header)
        for col, label in enumerate(header):
            if col == tcol:
                continue
            base, unit = _split_name(label)
            if unit is None and _QUANTITY.get(SIGNAL_UNITS.get(base, ""), "") in (
                    "angle", "rate", "length", "speed"):
                raise DataError(f"{p.name}: column {label!r} has no unit; rename it "
                                f"{column_name(base)} or put the unit it is in into the "
                                "name")
            signals[base] = data[:, col] * (1.0 if unit is None else
                                            _factor(p, label, base, unit))
    _check_time(p, t)
    return Run(t, signals, meta)


# --- CSV ------------------------------------------------------------------------
def _split_name(label: str) -> tuple[str, str | None]:
    """``'alpha (deg)'`` -> ``('alpha', 'deg')``; ``'theta_dot_rad_per_s'`` -> theta_dot."""
    s = label.strip()
    m = _BRACKETED.fullmatch(s)
    if m:
        return _norm(m.group(1)), m.group(2).strip().lower()
    low = _norm(s)
    for tok in sorted(_UNITS, key=len, reverse=True):  # longest first: m_per_s before s
        if low.endswith("_" + tok) and len(low) > len(tok) + 1:
            return low[: -len(tok) - 1], tok
    return low, None


def _norm(name: str) -> str:
    return re.sub(r"\s+", "_", name.strip().lower())


def _time_index(header: list[str]) -> int | None:
    for col, label in enumerate(header):
        base, unit = _split_name(label)
        if base in _TIME_NAMES and (unit is None or _UNITS.get(unit, ("",))[0] == "time"):
            return col
    return None


def _time_column(p: Path, header: list[str], data: np.ndarray) -> np.ndarray:
    col = _time_index(header)
    if col is None:
        raise DataError(f"{p.name} has no time column (time, time_s, t, 'time (s)'); "
                        f"columns found: {', '.join(header)}")
    unit = _split_name(header[col])[1]
    return data[:, col] * (_UNITS[unit][1] if unit else 1.0)


def _find_column(p: Path, header: list[str], signal: str,
                 units: str | None) -> tuple[int, str | None]:
    wanted = {_norm(signal), *_ALIASES.get(signal, ())}
    _refuse_repeated_columns(p, header)
    hits = [(col, label, *_split_name(label)) for col, label in enumerate(header)]
    hits = [(col, label, unit) for col, label, base, unit in hits if base in wanted]
    if not hits:
        raise DataError(f"{p.name} has no column for {signal!r}; columns found: "
                        f"{', '.join(header)}")
    if len(hits) > 1:
        chosen = [h for h in hits if units is not None and h[2] == units.lower()]
        if len(chosen) != 1:
            labels = ", ".join(repr(h[1]) for h in hits)
            choices = " or ".join(f"--units {h[2]}" for h in hits if h[2])
            raise DataError(f"{p.name} has {len(hits)} columns for {signal!r} ({labels}): "
                            f"ambiguous; choose one with {choices or '--units'} (units= in "
                            "Python)")
        hits = chosen
    col, label, unit = hits[0]
    if unit is None:
        if units is None and SIGNAL_UNITS.get(signal, "") not in ("", "V", "s"):
            base = _split_name(label)[0]
            raise DataError(
                f"{p.name}: column {label!r} has no unit; rename it {base}_rad or "
                f"{base}_deg, or give the unit (--units rad|deg on the command line, "
                "units= in Python)")
        unit = units.lower() if units else None
    return col, unit


def _refuse_repeated_columns(p: Path, header: list[str]) -> None:
    seen: set[str] = set()
    for label in header:
        key = _norm(label)
        if key in seen:
            raise DataError(f"{p.name}: column {label!r} appears twice in the header; rename "
                            "one of them")
        seen.add(key)


def _signal_and_unit(signal: str, units: str | None) -> tuple[str, str | None]:
    """``alpha_rad`` as a signal name means signal ``alpha``, unit ``rad``."""
    base, unit = _split_name(signal)
    if unit is not None and unit in _UNITS and base in SIGNAL_UNITS and signal not in SIGNAL_UNITS:
        if units is not None and units.lower() != unit:
            raise DataError(f"signal {signal!r} names the unit {unit}, but the unit {units} was "
                            "given too; give one of them")
        return base, unit
    return signal, units


def _factor(p: Path, label: str, signal: str, unit: str | None) -> float:
    if unit is None:
        return 1.0
    if unit not in _UNITS:
        raise DataError(f"{p.name}: unknown unit {unit!r} in column {label!r}; use one of "
                        f"{', '.join(sorted(_UNITS))}")
    quantity, factor = _UNITS[unit]
    expected = _QUANTITY.get(SIGNAL_UNITS.get(signal, ""))
    if expected and quantity != expected:
        raise DataError(f"{p.name}: column {label!r} is in {unit}, {_PHRASE[quantity]} unit, "
                        f"but {signal} is {_PHRASE[expected]}")
    return factor


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


# --- MAT ------------------------------------------------------------------------
def _simulated_first_column(mat: dict) -> set[str]:
    """Variables whose first value column is the simulation (``flexlab_columns`` says)."""
    raw = mat.get("flexlab_columns")
    text = str(np.asarray(raw).ravel()[0]) if raw is not None and np.size(raw) else ""
    out = set()
    for part in text.split(";"):
        var, _, desc = part.strip().partition(":")
        if desc.split(",")[1:2] and desc.split(",")[1].strip().startswith("simulated"):
            out.add(var.strip())
    return out


def _mat_scale(signal: str, values: np.ndarray, mat_units: str) -> np.ndarray:
    if SIGNAL_UNITS.get(signal) in ("rad", "rad/s") and mat_units.lower() == "deg":
        return values * RAD_PER_DEG
    return values


def _row_matches(signal: str):
    wanted = {_norm(signal), *_ALIASES.get(signal, ())}
    return lambda name: _split_name(name)[0] in wanted


def _read_mat_signal(p: Path, signal: str, mat_units: str, var: str | None):
    if mat_units.lower() not in ("deg", "rad"):
        raise DataError(f"mat_units must be 'deg' or 'rad', got {mat_units!r}")
    mat = load_mat(p)
    candidates = (f"data_{signal}", *(f"data_{a}" for a in _ALIASES.get(signal, ())))
    if signal == "setpoint" and var is None and "data_setpoint" not in mat:
        if "data_theta" not in mat:
            raise DataError(f"{p.name} has no variable 'data_setpoint' or 'data_theta'; "
                            f"variables found: {', '.join(sorted(mat)) or '(none)'}")
        rec = record_of(p, mat, "data_theta")  # time, setpoint, measured
        if rec.columns.shape[1] < 2:
            raise DataError(f"{p.name}: data_theta has no setpoint column")
        return rec.time, _mat_scale(signal, rec.columns[:, 0], mat_units), \
            "variable 'data_theta'", " (deg -> rad)" if mat_units.lower() == "deg" else ""
    rec, column, row_name = pick_record(p, mat, signal, var, candidates, _row_matches(signal))
    values = rec.columns[:, column]
    details = [] if rec.columns.shape[1] == 1 else \
        [f"{'row' if rec.layout == 'to-file' else 'column'} {column + 2}"]
    if rec.layout == "to-file" and rec.var not in candidates:
        details.append("To File layout")
    where = f"variable {rec.var!r}" + (f" ({', '.join(details)})" if details else "")
    if row_name is not None:
        unit = _split_name(row_name)[1]
        factor = _factor(p, row_name, signal, unit)
        note = "" if factor == 1.0 else f" ({unit} -> {SIGNAL_UNITS.get(signal, 'SI')})"
        return rec.time, values * factor, where, note
    if rec.var in _MAT_MM or (rec.var not in candidates and
                              SIGNAL_UNITS.get(signal) in ("m", "m/s")):
        return rec.time, values * 1e-3, where, " (mm -> m)"
    converted = SIGNAL_UNITS.get(signal) in ("rad", "rad/s") and mat_units.lower() == "deg"
    return rec.time, _mat_scale(signal, values, mat_units), where, \
        " (deg -> rad)" if converted else ""


def _to_file_run(p: Path, mat: dict, var: str, meta: dict) -> Run:
    rec = record_of(p, mat, var)
    if rec.names is None:
        raise DataError(f"{p.name}: the rows of {var} are not named; read one signal with "
                        "read_signal(..., var=...)")
    signals = {}
    for i, label in enumerate(rec.names):
        base, unit = _split_name(label)
        signals[base] = rec.columns[:, i] * _factor(p, label, base, unit)
    _check_time(p, rec.time)
    return Run(rec.time, signals, meta)


# --- NPZ ------------------------------------------------------------------------
def _read_npz_signal(p: Path, signal: str):
    run = _read_npz_run(p)
    if signal not in run.signals:
        raise DataError(f"{p.name} has no signal {signal!r}; signals found: "
                        f"{', '.join(run.names) or '(none)'}")
    return run.time, run[signal], f"array {signal!r}", ""


def _read_npz_run(p: Path) -> Run:
    if file_head(p, 4) not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise DataError(f"{p.name} is not an NPZ file (not a zip archive of numpy arrays)")
    try:
        with np.load(p, allow_pickle=False) as f:
            arrays = {k: np.asarray(f[k]) for k in f.files}
    except ValueError as exc:
        if "allow_pickle" in str(exc):
            raise DataError(f"{p.name} holds Python objects (pickled arrays), which flexlab "
                            "does not load; save plain numeric arrays") from None
        raise DataError(f"cannot read {p.name} as an NPZ file: {exc}") from None
    except Exception as exc:  # zipfile / numpy raise several types for a bad file
        raise DataError(f"cannot read {p.name} as an NPZ file: {exc}") from None
    if "time" not in arrays:
        raise DataError(f"{p.name} has no 'time' array; arrays found: "
                        f"{', '.join(arrays) or '(none)'}")
    meta: dict = {}
    if "meta" in arrays:
        try:
            meta = json.loads(str(arrays.pop("meta")))
        except ValueError:
            raise DataError(f"{p.name}: its 'meta' array is not JSON; it was not written by "
                            "flexlab (or was damaged)") from None
        if not isinstance(meta, dict):
            raise DataError(f"{p.name}: its 'meta' array is not a JSON object")
    t = _numeric_1d(p, "time", arrays.pop("time"))
    _check_time(p, t)
    signals = {}
    for name, values in arrays.items():
        v = _numeric_1d(p, name, values)
        if v.shape != t.shape:
            raise DataError(f"{p.name}: {name} has {v.size} samples, time has {t.size}")
        signals[name] = v
    return Run(t, signals, meta)


def _numeric_1d(p: Path, name: str, a: np.ndarray) -> np.ndarray:
    if a.dtype.kind == "c":
        raise DataError(f"{p.name}: {name} holds complex numbers; a measured record is real")
    if a.dtype.kind not in "fiub":
        raise DataError(f"{p.name}: {name} is not numeric (dtype {a.dtype})")
    if a.ndim != 1:
        raise DataError(f"{p.name}: {name} has shape {a.shape}; expected one value per sample "
                        "(a 1-D array)")
    return a.astype(float)


# --- several records ------------------------------------------------------------
def read_signals(paths: Sequence[str | os.PathLike], **options) -> list[tuple]:
    """Read one signal from each of several files (for one identification).

    Parameters
    ----------
    paths : sequence of path-like
        The files.
    **options
        Passed to :func:`read_signal` (``signal``, ``mat_units``, ``units``, ``var``).

    Returns
    -------
    list of (time_s, values, description)

    Raises
    ------
    DataError
        A file given twice (also through another name or a link), two files holding the
        same samples (a copy would count one record twice), or any error of
        :func:`read_signal` (the message names the file).

    Examples
    --------
    >>> read_signals(["free.csv", "./free.csv"])  # doctest: +SKIP
    DataError: free.csv is given twice (as 'free.csv' and './free.csv'); ...
    """
    seen: list[tuple[Path, str]] = []
    for path in paths:
        p = _existing(path)
        for q, name in seen:
            if os.path.samefile(p, q):
                both = "" if name == str(path) else f" (as {name!r} and {str(path)!r})"
                raise DataError(f"{p.name} is given twice{both}; each record counts once: "
                                "give every file once")
        seen.append((p, str(path)))
    out = []
    for path in paths:
        t, values, what = read_signal(path, **options)
        for (t0, v0, _), (_q, name) in zip(out, seen, strict=False):
            if t0.shape == t.shape and np.array_equal(t0, t) and np.array_equal(v0, values):
                raise DataError(f"{path} holds the same samples as {name}; a copy would count "
                                "one record twice: give each record once")
        out.append((t, values, what))
    return out


# --- checks ---------------------------------------------------------------------
def _existing(path) -> Path:
    p = Path(path)
    if p.suffix.lower() not in SUPPORTED_EXTENSIONS:
        raise DataError(f"unsupported file type {p.suffix or '(none)'!r} for {p.name}; "
                        f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")
    if p.is_dir():
        raise DataError(f"{p} is a folder, not a data file")
    if not p.is_file():
        raise DataError(f"data file not found: {p}")
    if p.stat().st_size == 0:
        raise DataError(f"{p.name} is empty")
    return p


def _check_time(p: Path, t: np.ndarray) -> None:
    if t.size < MIN_ROWS:
        raise DataError(f"{p.name} has only {t.size} samples; at least {MIN_ROWS} needed")
    if not np.all(np.isfinite(t)):
        raise DataError(f"{p.name}: the time column contains NaN or infinite values")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise DataError(f"{p.name}: time is not increasing at sample {bad[0] + 1} "
                        f"({t[bad[0]]:g} s then {t[bad[0] + 1]:g} s)")


def _check_values(p: Path, signal: str, values: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise DataError(f"{p.name}: {signal} has {bad.size} NaN or infinite values "
                        f"(first at sample {bad[0]})")
