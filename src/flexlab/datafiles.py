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
* **MAT** (what the workbooks' Simulink scopes save): ``data_<signal>`` with the
  time in the first column and the measured value in the last (N x 2, or N x 3
  for ``data_theta`` = time, setpoint, measured), or the transpose (time in the
  first row), or a Simulink "structure with time".  Angles are in degrees by
  QUARC convention (``mat_units="deg"``), as :meth:`flexlab.runs.Run.to_mat`
  writes them; voltages are in volts.
* **NPZ** as written by :meth:`flexlab.runs.Run.to_npz` (SI already).
"""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path

import numpy as np

from flexlab.errors import DataError
from flexlab.runs import SIGNAL_UNITS, Run, column_name
from flexlab.units import RAD_PER_DEG

__all__ = ["SUPPORTED_EXTENSIONS", "read_run", "read_signal"]

SUPPORTED_EXTENSIONS = (".csv", ".mat", ".npz")
MIN_ROWS = 10

# unit token (lower case) -> (quantity, factor to SI)
_UNITS = {
    "s": ("time", 1.0), "ms": ("time", 1e-3),
    "rad": ("angle", 1.0), "deg": ("angle", RAD_PER_DEG),
    "rad/s": ("rate", 1.0), "rad_per_s": ("rate", 1.0),
    "deg/s": ("rate", RAD_PER_DEG), "deg_per_s": ("rate", RAD_PER_DEG),
    "v": ("voltage", 1.0), "m": ("length", 1.0), "mm": ("length", 1e-3), "cm": ("length", 1e-2),
    "m/s": ("speed", 1.0), "m_per_s": ("speed", 1.0),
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
                units: str | None = None) -> tuple[np.ndarray, np.ndarray, str]:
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
        Unit of a CSV column whose name carries none (``"rad"``, ``"deg"``, ...);
        ignored for columns that name their unit.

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
    if ext == ".csv":
        header, data = _read_csv_table(p)
        t = _time_column(p, header, data)
        col, unit = _find_column(p, header, signal, units)
        factor = _factor(p, header[col], signal, unit)
        values = data[:, col] * factor
        where = f"column {header[col]!r}"
        note = "" if factor == 1.0 else f" ({unit} -> {SIGNAL_UNITS.get(signal, 'SI')})"
    elif ext == ".mat":
        t, values, where, note = _read_mat_signal(p, signal, mat_units)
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
        mat = _load_mat(p)
        simulated = _simulated_first_column(mat)
        for var in sorted(k for k in mat if k.startswith("data_")):
            tt, cols = _mat_array(p, var, mat[var])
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
            raise DataError(f"{p.name} has no data_* variables; it has: {_names(mat)}")
    else:
        header, data = _read_csv_table(p)
        t = _time_column(p, header, data)
        tcol = _time_index(header)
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
def _read_csv_table(p: Path) -> tuple[list[str], np.ndarray]:
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read {p.name}: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise DataError(f"{p.name} is empty")
    head = lines[0].lstrip("#").strip()
    delim = next((d for d in (",", ";", "\t") if d in head), None)
    rows = list(csv.reader([head, *lines[1:]], delimiter=delim or ","))
    header = [h.strip() for h in rows[0]]
    if all(_is_number(h) for h in header):
        raise DataError(f"{p.name} has no header row; the first line must name the columns "
                        "(e.g. time_s,alpha_rad)")
    body = rows[1:]
    if len(body) < MIN_ROWS:
        raise DataError(f"{p.name} has only {len(body)} data rows; at least {MIN_ROWS} needed")
    data = np.empty((len(body), len(header)))
    for r, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise DataError(f"{p.name}, line {r}: {len(row)} fields, the header has "
                            f"{len(header)}")
        for c, cell in enumerate(row):
            try:
                data[r - 2, c] = float(cell)
            except ValueError:
                raise DataError(f"{p.name}, line {r}: non-numeric value {cell.strip()!r} in "
                                f"column {header[c]!r}") from None
    return header, data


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
    for col, label in enumerate(header):
        base, unit = _split_name(label)
        if base in wanted:
            if unit is None:
                if units is None and SIGNAL_UNITS.get(signal, "") not in ("", "V", "s"):
                    raise DataError(
                        f"{p.name}: column {label!r} has no unit; rename it {base}_rad or "
                        f"{base}_deg, or give the unit (--units rad|deg on the command line, "
                        "units= in Python)")
                unit = units.lower() if units else None
            return col, unit
    raise DataError(f"{p.name} has no column for {signal!r}; columns found: {', '.join(header)}")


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
def _load_mat(p: Path) -> dict:
    from scipy.io import loadmat

    try:
        mat = loadmat(p, squeeze_me=False, struct_as_record=False)
    except Exception as exc:  # scipy raises several types for a file that is not MAT
        raise DataError(f"cannot read {p.name} as a MAT file: {exc}") from None
    return {k: v for k, v in mat.items() if not k.startswith("__")}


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


def _names(mat: dict) -> str:
    return ", ".join(sorted(mat)) or "(none)"


def _mat_array(p: Path, var: str, raw) -> tuple[np.ndarray, np.ndarray]:
    """Time and the value columns of a MAT variable (matrix or structure with time)."""
    if isinstance(raw, np.ndarray) and raw.dtype == object and raw.size == 1:
        raw = raw.item()
    if hasattr(raw, "_fieldnames") and "time" in raw._fieldnames:  # Simulink struct
        t = np.asarray(raw.time, dtype=float).ravel()
        values = raw.signals
        values = values.item() if isinstance(values, np.ndarray) and values.size == 1 else values
        vals = np.asarray(getattr(values, "values", values), dtype=float)
        vals = vals.reshape(t.size, -1) if vals.size % max(t.size, 1) == 0 else vals
        return t, vals
    try:
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"{p.name}: {var} is not a numeric matrix") from None
    if a.ndim != 2 or min(a.shape) < 2:
        raise DataError(f"{p.name}: {var} has shape {a.shape}; expected N x 2 with time in the "
                        "first column (or 2 x N with time in the first row)")
    if a.shape[0] < a.shape[1]:  # time in the first row
        a = a.T
    return a[:, 0], a[:, 1:]


def _mat_scale(signal: str, values: np.ndarray, mat_units: str) -> np.ndarray:
    if SIGNAL_UNITS.get(signal) in ("rad", "rad/s") and mat_units.lower() == "deg":
        return values * RAD_PER_DEG
    return values


def _read_mat_signal(p: Path, signal: str, mat_units: str):
    if mat_units.lower() not in ("deg", "rad"):
        raise DataError(f"mat_units must be 'deg' or 'rad', got {mat_units!r}")
    mat = _load_mat(p)
    candidates = (f"data_{signal}", *(f"data_{a}" for a in _ALIASES.get(signal, ())))
    column = -1
    if signal == "setpoint" and "data_setpoint" not in mat:
        candidates, column = ("data_theta",), 0  # time, setpoint, measured
    var = next((c for c in candidates if c in mat), None)
    if var is None:
        raise DataError(f"{p.name} has no variable {candidates[0]!r}; variables found: "
                        f"{_names(mat)}")
    t, cols = _mat_array(p, var, mat[var])
    if signal == "setpoint" and column == 0 and cols.shape[1] < 2:
        raise DataError(f"{p.name}: data_theta has no setpoint column")
    values = _mat_scale(signal, cols[:, column], mat_units)
    if var in _MAT_MM:
        return t, values * 1e-3, f"variable {var!r}", " (mm -> m)"
    converted = SIGNAL_UNITS.get(signal) in ("rad", "rad/s") and mat_units.lower() == "deg"
    return t, values, f"variable {var!r}", " (deg -> rad)" if converted else ""


# --- NPZ ------------------------------------------------------------------------
def _read_npz_signal(p: Path, signal: str):
    run = _read_npz_run(p)
    if signal not in run.signals:
        raise DataError(f"{p.name} has no signal {signal!r}; signals found: "
                        f"{', '.join(run.names) or '(none)'}")
    return run.time, run[signal], f"array {signal!r}", ""


def _read_npz_run(p: Path) -> Run:
    try:
        with np.load(p, allow_pickle=False) as f:
            arrays = {k: np.asarray(f[k]) for k in f.files}
    except Exception as exc:  # zipfile / numpy raise several types for a bad file
        raise DataError(f"cannot read {p.name} as an NPZ file: {exc}") from None
    if "time" not in arrays:
        raise DataError(f"{p.name} has no 'time' array; arrays found: {', '.join(arrays)}")
    meta = json.loads(str(arrays.pop("meta"))) if "meta" in arrays else {}
    t = arrays.pop("time").astype(float)
    _check_time(p, t)
    return Run(t, {k: v.astype(float) for k, v in arrays.items()}, meta)


# --- checks ---------------------------------------------------------------------
def _existing(path) -> Path:
    p = Path(path)
    if p.suffix.lower() not in SUPPORTED_EXTENSIONS:
        raise DataError(f"unsupported file type {p.suffix or '(none)'!r} for {p.name}; "
                        f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")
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
