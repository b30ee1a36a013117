"""A Run: time, named signals in SI units, and provenance; saved and loaded as files.

Signals use the one naming convention of flexlab: ``theta``, ``alpha``,
``theta_dot``, ``alpha_dot``, ``setpoint`` (radians, rad/s) and ``voltage`` (V).
Files:

* **CSV** with a header row; each column name carries its unit as a suffix
  (``time_s``, ``theta_rad``, ``alpha_deg``, ``voltage_V``).  Runs are written in
  radians; files from elsewhere may use degrees, and the suffix says which.  A run
  of a real rig starts with a comment line, ``# flexlab: deadline policy: ...``
  (:func:`deadline_note`), which flexlab's readers skip.
* **QUARC-style MAT** (what the workbooks' Simulink scopes save): ``data_theta``
  with columns time, setpoint, measured; ``data_alpha`` and ``data_vm`` with
  columns time, value.  Angles in these files are in **degrees**, as the scopes
  record them.
* **NPZ** with every signal and the provenance as JSON.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.display import frame, short_repr
from flexlab.errors import DataError
from flexlab.fileio import atomic_write
from flexlab.units import DEG_PER_RAD

#: Unit of each conventional signal name.
SIGNAL_UNITS = {
    "time": "s", "theta": "rad", "alpha": "rad", "theta_dot": "rad/s", "alpha_dot": "rad/s",
    "setpoint": "rad", "voltage": "V", "theta_model": "rad", "alpha_model": "rad",
    "x_c": "m", "x_2": "m", "x_c_dot": "m/s", "x_2_dot": "m/s",
    "x_d": "m", "dx": "m", "integral_error": "m*s",
    "theta_estimate": "rad", "alpha_estimate": "rad", "voltage_demand": "V",
}

_SUFFIX = {"rad": "rad", "rad/s": "rad_per_s", "V": "V", "s": "s", "m": "m", "m/s": "m_per_s",
           "m*s": "m_s"}
#: SI unit -> (factor, suffix) of QUARC's scopes: degrees, and millimetres for the carts.
_QUARC_UNITS = {"rad": (DEG_PER_RAD, "deg"), "rad/s": (DEG_PER_RAD, "deg_per_s"),
                "m": (1e3, "mm"), "m/s": (1e3, "mm_per_s")}


@dataclass(frozen=True, eq=False)
class Run:
    """One experiment's record.

    Parameters
    ----------
    time : ndarray
        Sample times in seconds, starting at 0.
    signals : mapping of str to ndarray
        Signals of the same length as ``time``, SI units.
    meta : dict
        Provenance: lab, experiment, rig, parameters, controller, seed, versions,
        and ``stop_reason`` when a run ended early.
    """

    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=float)
        sig = {}
        for name, values in self.signals.items():
            arr = np.asarray(values, dtype=float)
            if arr.shape != t.shape:
                raise ValueError(f"signal {name!r} has shape {arr.shape}, time has {t.shape}")
            sig[name] = arr
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "signals", sig)

    def __repr__(self) -> str:
        meta = self.meta
        return short_repr(self, lab=meta.get("lab"), stage=meta.get("stage"),
                          experiment=meta.get("experiment"), n_samples=int(self.time.size),
                          duration_s=self.duration_s, sample_time_s=self.sample_time_s,
                          signals=self.names, stop_reason=meta.get("stop_reason"))

    def to_frame(self):
        """The signals as a ``pandas.DataFrame`` indexed by ``time_s``; columns named as in
        the CSV files, with their units (``theta_rad``, ``voltage_V``).

        Examples
        --------
        >>> run = Run(np.array([0.0, 0.001]), {"theta": np.array([0.0, 0.01])})
        >>> run.to_frame().columns.tolist()
        ['theta_rad']
        """
        cols = {column_name("time"): self.time}
        cols.update({column_name(k): v for k, v in self.signals.items()})
        return frame(cols, index=column_name("time"))

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.signals[name]
        except KeyError:
            raise DataError(
                f"run has no signal {name!r}; it has: {', '.join(self.signals)}") from None

    def __contains__(self, name: object) -> bool:
        return name == "time" or name in self.signals

    @property
    def names(self) -> tuple[str, ...]:
        """Signal names (without ``time``)."""
        return tuple(self.signals)

    @property
    def sample_time_s(self) -> float:
        """Median sample period."""
        return float(np.median(np.diff(self.time))) if self.time.size > 1 else float("nan")

    @property
    def duration_s(self) -> float:
        """Time span covered."""
        return float(self.time[-1] - self.time[0]) if self.time.size else 0.0

    def window(self, start_s: float, stop_s: float | None = None) -> Run:
        """The part of the run with ``start_s <= t < stop_s``."""
        stop = np.inf if stop_s is None else stop_s
        keep = (self.time >= start_s) & (self.time < stop)
        return Run(self.time[keep], {k: v[keep] for k, v in self.signals.items()}, dict(self.meta))

    def with_signals(self, **signals: np.ndarray) -> Run:
        """A copy with signals added or replaced."""
        return Run(self.time, {**self.signals, **signals}, dict(self.meta))

    # --- files ----------------------------------------------------------------
    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write a CSV (header with unit suffixes, radians) atomically.

        A run of a real rig starts with ``# flexlab: <deadline_note>`` on its own line.
        """
        names = ["time", *self.signals]
        header = ",".join(column_name(n) for n in names)
        note = deadline_note(self.meta)
        if note is not None:
            header = f"# flexlab: {note}\n{header}"
        data = np.column_stack([self.time, *self.signals.values()]) if self.signals else \
            self.time[:, None]
        return atomic_write(path, lambda f: write_csv_rows(f, data, header))

    def to_mat(self, path: str | os.PathLike, *, layout: str = "scope",
               var: str = "ans") -> Path:
        """Write a QUARC-style MAT file (angles in degrees) atomically.

        As the workbooks' scopes save them: ``data_theta`` = time, setpoint, measured
        angle for a tracking run, and time, simulated, measured for a validation run
        (one with ``theta_model``; workbook 000 sec. 2.3.2 step 13); ``data_alpha`` =
        time, measured (time, simulated, measured with ``alpha_model``); ``data_vm`` =
        time, applied voltage. Also written, where recorded: ``data_vm_demand`` (the
        controller's voltage before the clip), ``data_theta_dot`` and
        ``data_alpha_dot`` (deg/s). ``flexlab_columns`` says what each column is.

        A run of the cart plants (``x_c``, ``x_2`` and no angles) gets ``data_xc`` (time,
        value) and ``data_x2`` (time, setpoint ``x_d``, value), ``data_dx`` (time,
        ``x_2 - x_c``), ``data_xc_dot`` and ``data_x2_dot`` when recorded; lengths in these
        are in **millimetres** (mm/s), as the lab's ``xc (mm)``, ``x2 (mm)`` and
        ``dx (mm)`` scopes record them.

        Parameters
        ----------
        path : path-like
            The file to write (its folder must exist).
        layout : {"scope", "to-file"}
            ``"scope"`` (default): one ``data_<signal>`` variable per scope, N x 2 or
            N x 3, time in the first column, as the workbooks' scopes save them.
            ``"to-file"``: one matrix ``var`` whose first row is time and whose other
            rows are every signal, one column per sample, as QUARC's To File block
            writes it; ``<var>_rows`` names the rows with their units.
        var : str
            Variable name of the ``"to-file"`` layout (QUARC's default is ``ans``).

        Notes
        -----
        The ``"to-file"`` layout uses the scopes' units (degrees, and millimetres for the
        cart plants).

        Examples
        --------
        >>> import tempfile, pathlib
        >>> run = Run(np.arange(20) * 1e-3, {"alpha": np.zeros(20)})
        >>> p = run.to_mat(pathlib.Path(tempfile.mkdtemp()) / "free.mat", layout="to-file")
        >>> from scipy.io import loadmat
        >>> loadmat(p)["ans"].shape, str(loadmat(p)["ans_rows"][0])
        ((2, 20), 'time_s,alpha_deg')
        """
        from scipy.io import savemat

        if layout == "to-file":
            if not var.isidentifier():
                raise DataError(f"a MAT variable name must be a valid identifier; got {var!r}")
            rows, names = self.quarc_rows()
            out_tf = {var: np.vstack(rows), f"{var}_rows": ",".join(names)}
            return atomic_write(path, lambda f: savemat(f, out_tf), binary=True)
        if layout != "scope":
            raise DataError(f"unknown MAT layout {layout!r}; use 'scope' or 'to-file'")
        t = self.time
        sig = self.signals
        out: dict[str, Any] = {}
        cols: list[str] = []

        def put(var: str, columns: list[tuple[str, np.ndarray]]) -> None:
            out[var] = np.column_stack([t, *(v for _, v in columns)])
            cols.append(f"{var}: time (s), " + ", ".join(c for c, _ in columns))

        for name in ("theta", "alpha"):
            if name not in sig:
                continue
            first = []
            if f"{name}_model" in sig:
                first = [(f"simulated {name} (deg)", sig[f"{name}_model"] * DEG_PER_RAD)]
            elif name == "theta" and "setpoint" in sig:
                first = [("setpoint (deg)", sig["setpoint"] * DEG_PER_RAD)]
            put(f"data_{name}", [*first, (f"measured {name} (deg)", sig[name] * DEG_PER_RAD)])
        if "voltage" in sig:
            put("data_vm", [("applied voltage (V)", sig["voltage"])])
        if "voltage_demand" in sig:
            put("data_vm_demand", [("controller demand before the clip (V)",
                                    sig["voltage_demand"])])
        for name in ("theta_dot", "alpha_dot"):
            if name in sig:
                put(f"data_{name}", [(f"{name} (deg/s)", sig[name] * DEG_PER_RAD)])
        cart = "theta" not in sig and "alpha" not in sig and ("x_c" in sig or "x_2" in sig)
        if cart:
            if "x_c" in sig:
                put("data_xc", [("x_c (mm)", sig["x_c"] * 1e3)])
            if "x_2" in sig:
                first = [("setpoint x_d (mm)", sig["x_d"] * 1e3)] if "x_d" in sig else []
                put("data_x2", [*first, ("x_2 (mm)", sig["x_2"] * 1e3)])
            if "dx" in sig:
                put("data_dx", [("dx = x_2 - x_c (mm)", sig["dx"] * 1e3)])
            for name, var in (("x_c_dot", "data_xc_dot"), ("x_2_dot", "data_x2_dot")):
                if name in sig:
                    put(var, [(f"{name} (mm/s)", sig[name] * 1e3)])
        out["flexlab_units"] = ("time s; lengths mm; voltage V" if cart else
                                "time s; angles deg; voltage V")
        out["flexlab_columns"] = "; ".join(cols)
        note = deadline_note(self.meta)
        if note is not None:
            out["flexlab_deadline"] = note
        return atomic_write(path, lambda f: savemat(f, out), binary=True)

    def quarc_rows(self) -> tuple[list[np.ndarray], list[str]]:
        """Time and every signal in the units of QUARC's scopes, with unit-suffixed names.

        Angles and rates in degrees, the lengths of a cart run in millimetres, the rest
        as recorded (SI); the names are ``time_s``, ``theta_deg``, ``x_2_mm``, ...
        """
        cart = "theta" not in self.signals and "alpha" not in self.signals and (
            "x_c" in self.signals or "x_2" in self.signals)
        rows, names = [self.time], ["time_s"]
        for name, values in self.signals.items():
            unit = SIGNAL_UNITS.get(name)
            factor, suffix = _QUARC_UNITS.get(unit, (1.0, _SUFFIX.get(unit, "")))
            if unit in ("m", "m/s") and not cart:
                factor, suffix = 1.0, _SUFFIX[unit]
            rows.append(values * factor)
            names.append(f"{name}_{suffix}" if suffix else name)
        return rows, names

    def to_npz(self, path: str | os.PathLike) -> Path:
        """Write every signal and the provenance (JSON) to an NPZ file atomically."""
        meta = json.dumps(self.meta, default=json_default)
        return atomic_write(path, lambda f: np.savez(f, time=self.time, meta=np.array(meta),
                                                      **self.signals), binary=True)


def write_csv_rows(f, data: np.ndarray, header: str, *, fmt: str = "%.10g",
                   block_rows: int = 2000) -> None:
    """``header``, then one line per row of ``data``, comma-separated with ``fmt``.

    The text is exactly what ``numpy.savetxt(f, data, delimiter=",", header=header,
    comments="", fmt=fmt)`` writes; a block of rows is formatted with one ``%`` operation
    instead of one per row (about 1.6 times faster).

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> write_csv_rows(buf, np.array([[0.0, 1.5], [1e-3, float("nan")]]), "time_s,x_m")
    >>> buf.getvalue().splitlines()
    ['time_s,x_m', '0,1.5', '0.001,nan']
    """
    data = np.asarray(data, dtype=float)
    if data.ndim == 1:
        data = data[:, None]
    f.write(header + "\n")
    row = ",".join([fmt] * data.shape[1]) + "\n"
    for start in range(0, data.shape[0], block_rows):
        block = data[start:start + block_rows]
        f.write((row * block.shape[0]) % tuple(block.ravel().tolist()))


def deadline_note(meta: Mapping[str, Any]) -> str | None:
    """The deadline policy a real rig's run was held to, and how late its samples were.

    ``None`` for a run without one (the virtual rig keeps time exactly).  This is the
    comment line of the run's CSV and the ``flexlab_deadline`` variable of its MAT file.

    Examples
    --------
    >>> deadline_note({"rig": {"deadline": {"rule": "stop after 10 late samples in a row",
    ...     "samples": 2000, "late_samples": 1, "max_lateness_s": 0.0012}}})
    'deadline policy: stop after 10 late samples in a row; this run: 1 late sample of 2000, \
the latest 1.20 ms late'
    >>> deadline_note({"rig": {"kind": "virtual"}}) is None
    True
    """
    rig = meta.get("rig")
    d = rig.get("deadline") if isinstance(rig, Mapping) else None
    if not isinstance(d, Mapping) or not d.get("rule"):
        return None
    text = f"deadline policy: {d['rule']}"
    if isinstance(d.get("samples"), int):
        late = int(d.get("late_samples") or 0)
        text += (f"; this run: {late} late sample{'' if late == 1 else 's'} of {d['samples']}, "
                 f"the latest {float(d.get('max_lateness_s') or 0.0) * 1e3:.2f} ms late")
    return " ".join(text.split())


def column_name(signal: str) -> str:
    """CSV column name of a signal, with its unit suffix (``theta`` -> ``theta_rad``)."""
    unit = SIGNAL_UNITS.get(signal)
    return f"{signal}_{_SUFFIX[unit]}" if unit else signal


def json_default(obj):
    """``json.dumps`` fallback for the values found in provenance (arrays, numpy scalars,
    complex numbers); anything else becomes its ``str``."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return str(obj)
