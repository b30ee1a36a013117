"""The model and the design for MATLAB users: a ``.m`` script, a ``.mat`` file or JSON.

A :class:`DesignExport` holds the lab's model (``A, B, C, D`` and the names of its
states, inputs and outputs) and its design (``K``; ``Q`` and ``R`` for an LQR; the
closed-loop poles; ``Ki`` and the augmented weights of an LQI), built

* from a lab and parameters, with a gain of the user's or the lab's own design
  (:func:`export_from_lab`), or
* from the ``results.json`` of a ``flexlab run`` (:func:`export_from_results`),

and :func:`write_export` writes it as

* ``m``: a MATLAB/Octave script that defines every variable (numbers to 17
  significant digits, so they are the same doubles), the friendliest form;
* ``mat``: a MAT file (v5) with the same variables, names as cell arrays of strings;
* ``json``: the same as plain JSON (complex poles as ``[re, im]`` pairs).

Variables: ``A B C D state_names input_names output_names K poles`` and, when known,
``reference_direction`` (``x_d = r * reference_direction``), ``Q R``, ``desired_poles``,
``K_lqi Ki Q_lqi R_lqi poles_lqi``; ``lab`` and ``source`` say what they describe.  The
sign convention is flexlab's: ``u = K (x_d - x)``, the poles are those of ``A - B K``.

Examples
--------
>>> e = export_from_lab("rotary-flexible-joint")
>>> e.K.shape, e.Q is None
((1, 4), True)
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.display import short_repr
from flexlab.errors import DataError, DesignError, SpecificationError
from flexlab.fileio import atomic_write
from flexlab.linear import LinearModel, poles_to_pairs

__all__ = ["FORMATS", "DesignExport", "export_design", "export_from_lab", "export_from_results",
           "write_export"]

#: The formats :func:`write_export` writes, by file suffix.
FORMATS = ("m", "mat", "json")


@dataclass(frozen=True, eq=False)
class DesignExport:
    """A model and its design, ready to write for MATLAB.

    Attributes
    ----------
    lab : str
        Lab id (``""`` when unknown).
    model : LinearModel
        The design model.
    K : ndarray
        Gain ``(inputs, states)``; ``u = K (x_d - x)``.
    poles : ndarray
        Closed-loop poles (eigenvalues of ``A - B K``).
    Q, R : ndarray or None
        LQR weights, when the gain came from an LQR.
    desired_poles : ndarray or None
        The poles asked for, when the gain came from pole placement.
    lqi : dict or None
        ``K``, ``Ki``, ``Q``, ``R``, ``poles`` and ``output`` of an LQI design.
    source : str
        Where the design came from (the rule, a file, "gain given").
    control_law : str
        How the gain is applied.
    parameters : dict
        The parameter values of the model (may be empty).
    reference_states : tuple of str
        The states the setpoint enters (``x_d = r * sum(e_i)``); empty when unknown.
    """

    lab: str
    model: LinearModel
    K: np.ndarray
    poles: np.ndarray
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    desired_poles: np.ndarray | None = None
    lqi: dict | None = None
    source: str = ""
    control_law: str = "u = K (x_d - x)"
    parameters: dict | None = None
    reference_states: tuple[str, ...] = ()

    def __repr__(self) -> str:
        return short_repr(self, lab=self.lab, K=self.K, poles=self.poles,
                          Q=None if self.Q is None else np.diag(self.Q), source=self.source)

    def variables(self) -> dict[str, Any]:
        """The MATLAB variables by name (arrays, lists of names, strings)."""
        m = self.model
        out: dict[str, Any] = {"lab": self.lab, "source": self.source,
                               "control_law": self.control_law,
                               "A": m.A, "B": m.B, "C": m.C, "D": m.D,
                               "state_names": list(m.states), "input_names": list(m.inputs),
                               "output_names": list(m.outputs), "K": self.K,
                               "poles": self.poles.reshape(-1, 1)}
        if self.reference_states:
            out["reference_direction"] = np.array(
                [[1.0 if s in self.reference_states else 0.0] for s in m.states])
        if self.Q is not None:
            out.update(Q=self.Q, R=self.R)
        if self.desired_poles is not None:
            out["desired_poles"] = self.desired_poles.reshape(-1, 1)
        if self.lqi is not None:
            out.update(K_lqi=self.lqi["K"], Ki=float(self.lqi["Ki"]), Q_lqi=self.lqi["Q"],
                       R_lqi=self.lqi["R"], poles_lqi=self.lqi["poles"].reshape(-1, 1),
                       lqi_output=self.lqi["output"])
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON (complex poles as ``[re, im]`` pairs)."""
        out: dict[str, Any] = {}
        for k, v in self.variables().items():
            if k in ("poles", "desired_poles", "poles_lqi"):
                out[k] = poles_to_pairs(v)
            elif isinstance(v, np.ndarray):
                out[k] = v.tolist()
            else:
                out[k] = v
        out["parameters"] = dict(self.parameters or {})
        from flexlab import __version__

        out["flexlab_version"] = __version__
        return out


def _sorted_poles(p) -> np.ndarray:
    p = np.asarray(p, dtype=complex).ravel()
    return p[np.lexsort((p.imag, p.real))]


def _lqi_part(d) -> dict:
    return {"K": np.atleast_2d(d.K), "Ki": float(d.Ki), "Q": d.Q, "R": d.R,
            "poles": _sorted_poles(d.closed_loop_poles), "output": d.output}


def export_from_lab(lab_id: str, *, params: Any = None, gain=None) -> DesignExport:
    """The lab's model on ``params`` with ``gain``, or with the lab's own design.

    Parameters
    ----------
    lab_id : str
        A registered lab.
    params : ParameterSet, optional
        Model parameters (default: the lab's nominal ones).
    gain : sequence of float, optional
        ``K`` (one entry per state).  Without it, the lab's own design on ``params``
        (:func:`flexlab.lab_design.lab_design`: ``Q``, ``R`` or the desired poles, and
        the LQI of the linear flexible joint, are exported with it).

    Raises
    ------
    ParameterError
        An unknown lab.
    DesignError
        A gain of the wrong length or not finite.
    """
    from flexlab.lab_design import lab_design
    from flexlab.labs.registry import load_lab

    if gain is None:
        d = lab_design(lab_id, params=params)
        design = d.design
        Q = getattr(design, "Q", None)
        desired = getattr(design, "desired_poles", None)
        return DesignExport(
            lab=d.lab, model=d.model, K=np.atleast_2d(design.K),
            poles=_sorted_poles(design.closed_loop_poles), Q=Q,
            R=getattr(design, "R", None) if Q is not None else None,
            desired_poles=None if desired is None else _sorted_poles(desired),
            lqi=None if d.lqi is None else _lqi_part(d.lqi), source=d.rule,
            control_law=d.control_law, parameters=d.parameters.as_dict(),
            reference_states=d.reference_states)
    lab = load_lab(lab_id)
    params = params if params is not None else lab.nominal_parameters()
    model = lab.linear_model(params)
    K = np.asarray(gain, dtype=float).reshape(1, -1)
    if K.shape[1] != model.n_states:
        raise DesignError(f"the {lab_id} model has {model.n_states} states "
                          f"({', '.join(model.states)}), so give {model.n_states} gains; got "
                          f"{K.shape[1]}")
    if not np.all(np.isfinite(K)):
        raise DesignError("the gains must be finite numbers")
    return DesignExport(lab=lab_id, model=model, K=K,
                        poles=_sorted_poles(np.linalg.eigvals(model.A - model.B @ K)),
                        source="gain given by the user", parameters=params.as_dict(),
                        reference_states=lab.reference_states)


def _matrix(d: dict, key: str, where: str) -> np.ndarray:
    try:
        return np.atleast_2d(np.asarray(d[key], dtype=float))
    except KeyError:
        raise DataError(f"{where} has no {key!r}: not a flexlab results.json") from None
    except (TypeError, ValueError):
        raise DataError(f"{where}[{key!r}] is not a matrix of numbers") from None


def _pairs(d: dict, key: str) -> np.ndarray | None:
    if key not in d:
        return None
    return _sorted_poles([complex(re_, im) for re_, im in d[key]])


def export_from_results(path: str | os.PathLike, *, lab: str | None = None) -> DesignExport:
    """The model and design recorded in a run's ``results.json``.

    Parameters
    ----------
    path : path
        The file ``flexlab run`` wrote.
    lab : str, optional
        The lab the file must belong to (a check; by default the file's own).

    Raises
    ------
    DataError
        A missing or unreadable file, not a flexlab results file, or the run of another
        lab than ``lab``.
    """
    from flexlab.labs.registry import LABS, load_lab

    path = Path(path)
    try:
        results = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"no such file: {path}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataError(f"cannot read {path} as JSON: {exc}") from None
    if not isinstance(results, dict) or "model" not in results or "design" not in results:
        raise DataError(f"{path} is not the results.json of a flexlab run (it has no model "
                        "and design)")
    run_lab = str(results.get("lab", ""))
    if lab is not None and run_lab != lab:
        raise DataError(f"{path} holds a {run_lab or 'unknown'} run, not {lab}; drop --lab or "
                        "give that lab's results")
    m, d = results["model"], results["design"]
    try:
        model = LinearModel(_matrix(m, "A", "model"), _matrix(m, "B", "model"),
                            _matrix(m, "C", "model"), _matrix(m, "D", "model"),
                            tuple(m["states"]), tuple(m["inputs"]), tuple(m["outputs"]),
                            name=run_lab.replace("-", " "))
    except (KeyError, ValueError) as exc:
        raise DataError(f"the model in {path} is incomplete or inconsistent: {exc}") from None
    K = _matrix(d, "K", "design")
    Q = _matrix(d, "Q", "design") if "Q" in d else None
    R = _matrix(d, "R", "design") if Q is not None else None
    lqi = None
    if "lqi_design" in results:
        li = results["lqi_design"]
        lqi = {"K": _matrix(li, "K", "lqi_design"), "Ki": float(li["Ki"]),
               "Q": _matrix(li, "Q", "lqi_design"), "R": _matrix(li, "R", "lqi_design"),
               "poles": _pairs(li, "closed_loop_poles") if "closed_loop_poles" in li
               else np.zeros(0, dtype=complex),
               "output": str(li.get("integrated_output", ""))}
    poles = _pairs(d, "closed_loop_poles")
    if poles is None:
        poles = _sorted_poles(np.linalg.eigvals(model.A - model.B @ K))
    params = m.get("parameters") or results.get("parameters", {}).get("used", {})
    return DesignExport(lab=run_lab, model=model, K=K, poles=poles, Q=Q, R=R,
                        desired_poles=_pairs(d, "desired_poles"), lqi=lqi,
                        source=f"results of a flexlab run ({path.name})",
                        control_law=str(d.get("control_law", "u = K (x_d - x)")),
                        parameters=dict(params),
                        reference_states=load_lab(run_lab).reference_states
                        if run_lab in LABS else ())


# --- writers ------------------------------------------------------------------------------
def _num(v: float) -> str:
    v = float(v)
    if np.isnan(v):
        return "NaN"
    if np.isinf(v):
        return "Inf" if v > 0 else "-Inf"
    return repr(v + 0.0)  # the shortest text that reads back as the same double


def _m_value(v: Any) -> str:
    if isinstance(v, str):
        return "'" + v.replace("'", "''") + "'"
    if isinstance(v, list):
        return "{" + ", ".join(_m_value(s) for s in v) + "}"
    arr = np.atleast_2d(np.asarray(v))
    if np.iscomplexobj(arr):
        def cell(z):
            return f"complex({_num(z.real)}, {_num(z.imag)})"
    else:
        cell = _num
    rows = [" ".join(cell(x) for x in row) for row in arr]
    if arr.size == 1:
        return rows[0]
    return "[\n  " + "\n  ".join(rows) + "\n]"


_M_NOTES = {
    "A": "x' = A x + B u, y = C x + D u (SI units, radians)",
    "K": "state-feedback gain",
    "poles": "closed-loop poles, eig(A - B*K)",
    "reference_direction": "x_d = setpoint * reference_direction",
    "Q": "LQR state weight", "R": "LQR input weight",
    "desired_poles": "the poles asked for (pole placement)",
    "K_lqi": "LQI state gain; u = K_lqi (x_ref - x) + Ki * integral(x_d - y) dt",
}


def _m_script(e: DesignExport, name: str) -> str:
    from flexlab import __version__

    lines = [f"% {name}.m: model and design of {e.lab or 'a flexlab model'}, written by "
             f"flexlab {__version__}",
             f"% source: {e.source}",
             f"% control law: {e.control_law}",
             "% Run it (MATLAB or GNU Octave) to define the variables below.", ""]
    for key, value in e.variables().items():
        if key in ("lab", "source", "control_law"):
            lines.append(f"{key} = {_m_value(value)};")
            continue
        if key in _M_NOTES:
            lines.append(f"% {_M_NOTES[key]}")
        lines.append(f"{key} = {_m_value(value)};")
    lines += ["", "% With the Control System Toolbox (or Octave's control package):",
              "%   sys = ss(A, B, C, D, 'StateName', state_names, 'InputName', input_names, "
              "'OutputName', output_names);",
              ]
    if e.reference_states:
        lines.append("%   closed_loop = ss(A - B*K, B*K*reference_direction, C, 0);   % from "
                     "the setpoint")
    if e.Q is not None:
        lines.append("%   K_check = lqr(A, B, Q, R);   % the same K")
    return "\n".join(lines) + "\n"


def _mat_dict(e: DesignExport) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in e.variables().items():
        if isinstance(value, list):
            cell = np.empty((1, len(value)), dtype=object)
            for i, s in enumerate(value):
                cell[0, i] = s
            out[key] = cell
        else:
            out[key] = value
    return out


def write_export(export: DesignExport, path: str | os.PathLike, *,
                 format: str | None = None) -> Path:
    """Write ``export`` to ``path`` (atomically) as ``m``, ``mat`` or ``json``.

    Parameters
    ----------
    export : DesignExport
        What to write.
    path : path
        The file; its folder is created.
    format : {"m", "mat", "json"}, optional
        Default: from the file's suffix.

    Returns
    -------
    Path

    Raises
    ------
    SpecificationError
        An unknown format, or a ``.m`` name MATLAB cannot run as a script.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = write_export(export_from_lab("rotary-flexible-joint"),
    ...                    pathlib.Path(tempfile.mkdtemp()) / "joint_design.m")
    >>> out.read_text().splitlines()[0].startswith("% joint_design.m: model and design")
    True
    """
    path = Path(path)
    fmt = format if format is not None else path.suffix.lstrip(".").lower()
    _check_target(path, fmt)
    if fmt == "m":
        text = _m_script(export, path.stem)
        return atomic_write(path, lambda f: f.write(text))
    if fmt == "json":
        text = json.dumps(export.to_dict(), indent=2) + "\n"
        return atomic_write(path, lambda f: f.write(text))
    from scipy.io import savemat

    data = _mat_dict(export)
    return atomic_write(path, lambda f: savemat(f, data), binary=True)


def export_design(*, out: str | os.PathLike, format: str | None = None, lab: str | None = None,
                  params: Any = None, gain=None,
                  results: str | os.PathLike | None = None) -> tuple[DesignExport, Path]:
    """What ``flexlab export`` does: build the export, check the output, write it.

    Parameters
    ----------
    out : path
        The file to write.
    format : {"m", "mat", "json"}, optional
        Default: from the suffix of ``out``.
    lab : str, optional
        The lab (needed unless ``results`` is given; with it, a check).
    params : ParameterSet, optional
        Model parameters (``--set``); not with ``results``.
    gain : sequence of float, optional
        ``--gain``; without it, the lab's own design.  Not with ``results``.
    results : path, optional
        ``--from results.json`` of a ``flexlab run``.

    Returns
    -------
    export, path

    Raises
    ------
    FlexlabError
        Every bad input, with one line that says what to do, before anything is
        computed or written.
    """
    if results is not None and (gain is not None or params is not None):
        raise SpecificationError("--from results.json brings its own model and gain; drop "
                                 f"{'--gain' if gain is not None else '--set'}")
    if results is None and lab is None:
        raise SpecificationError("give --lab LAB (with --gain or the lab's own design) or "
                                 "--from results.json")
    path = Path(out)
    fmt = format if format is not None else path.suffix.lstrip(".").lower()
    if format is not None and path.suffix.lstrip(".").lower() != format:
        raise SpecificationError(f"--format {format} writes a .{format} file; --out is "
                                 f"{path.name!r} (name it e.g. flexlab_design.{format})")
    _check_target(path, fmt)
    export = (export_from_results(results, lab=lab) if results is not None
              else export_from_lab(lab, params=params, gain=gain))
    return export, write_export(export, path, format=fmt)


def _check_target(path: Path, fmt: str) -> None:
    if fmt not in FORMATS:
        raise SpecificationError(f"the export format is one of {', '.join(FORMATS)} (or a file "
                                 f"ending in .m, .mat or .json); got {fmt or path.name!r}")
    if fmt == "m" and (not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", path.stem)
                       or path.suffix != ".m"):
        raise SpecificationError(
            f"a MATLAB script is named NAME.m with NAME a letter followed by letters, "
            f"digits or underscores; got {path.name!r} (e.g. flexlab_design.m)")
    if path.is_dir():
        raise SpecificationError(f"--out {path} is a folder; give a file name")
