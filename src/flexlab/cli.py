"""The ``flexlab`` command: parse, call the library, present.

Every command accepts ``--help``.  With ``--json`` a command prints one JSON
object and nothing else on stdout.  A user mistake (unknown lab or parameter,
missing file, bad weights) prints one line on stderr and exits with status 2;
Ctrl-C exits with status 130 after the motor is set to 0 V.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from flexlab import __version__
from flexlab.errors import DesignError, FlexlabError, SpecificationError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error style of the rest of the CLI."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _lab_and_params(args) -> tuple[Any, Any]:
    from flexlab.labs import get_lab
    from flexlab.params import parse_assignments

    lab = get_lab(args.lab).load()
    overrides = parse_assignments(args.set)
    params = lab.nominal_parameters().replace(**overrides)
    return lab, params


def _fmt_matrix(m) -> str:
    rows = np.atleast_2d(np.asarray(m, dtype=float))
    return "\n".join("  [" + "  ".join(f"{v:11.5g}" for v in row) + "]" for row in rows)


def _fmt_poles(poles) -> str:
    out = []
    for p in poles:
        p = complex(p)
        out.append(f"{p.real:.4g}" if abs(p.imag) < 1e-12 else
                   f"{p.real:.4g} {'+' if p.imag > 0 else '-'} {abs(p.imag):.4g}j")
    return ", ".join(out)


def _emit(args, payload: dict, text: str) -> None:
    from flexlab.labs.common import json_ready

    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(json_ready(payload)) + "\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")


# --- commands ------------------------------------------------------------------------------
def cmd_labs(args) -> int:
    from flexlab.labs import LABS

    payload = {"labs": [{"id": i.id, "title": i.title, "plant": i.plant, "workbook": i.workbook}
                        for i in LABS.values()]}
    text = "\n".join(f"{i.id:24s} {i.title}: {i.plant}" for i in LABS.values())
    _emit(args, payload, text)
    return 0


def cmd_model(args) -> int:
    lab, params = _lab_and_params(args)
    model = lab.linear_model(params)
    payload = {"lab": args.lab, "parameters": params.as_dict(), **model.to_dict()}
    text = (f"Linear model of {args.lab} (states {', '.join(model.states)}; input "
            f"{model.inputs[0]})\nA =\n{_fmt_matrix(model.A)}\nB =\n{_fmt_matrix(model.B)}\n"
            f"C =\n{_fmt_matrix(model.C)}\nD =\n{_fmt_matrix(model.D)}\n"
            f"open-loop poles: {_fmt_poles(model.poles())}\n"
            f"stability: {model.stability()}\n"
            f"controllability: rank {model.controllability_rank()} of {model.n_states} -> "
            f"{'controllable' if model.is_controllable() else 'NOT controllable'}")
    _emit(args, payload, text)
    return 0


def _parse_numbers(text: str, option: str, *, example: str = "400,1000,3,0",
                   error: type[FlexlabError] = DesignError) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise error(f"{option} expects comma-separated numbers (e.g. {example}); got "
                    f"{text!r}") from None


def cmd_design_lqr(args) -> int:
    from flexlab.design.lqr import diagonal_weights, lqr

    lab, params = _lab_and_params(args)
    model = lab.linear_model(params)
    if getattr(args, "bryson", None) is not None:  # Q, R from the maximum excursions
        if args.q is not None or args.r is not None:
            raise DesignError("give either --bryson NAME=MAX,... or --q and --r, not both")
        from flexlab.design.bryson import bryson_weights, parse_maxima

        bryson = bryson_weights(parse_maxima(args.bryson), states=model.states,
                                inputs=model.inputs)
        Q, R, q, r = bryson.Q, bryson.R, list(bryson.q), [bryson.r]
    else:
        missing = [o for o, v in (("--q", args.q), ("--r", args.r)) if v is None]
        if missing:  # a usage error, as when argparse required them
            args.lqr_parser.error(f"the following arguments are required: {', '.join(missing)} "
                                  "(or give --bryson theta=0.1,alpha=0.1,theta_dot=1,"
                                  "alpha_dot=0.5,voltage=1)")
        bryson = None
        q = _parse_numbers(args.q, "--q")
        r = _parse_numbers(args.r, "--r")
        Q, R = diagonal_weights(q, r if len(r) > 1 else r[0], model.n_states, len(model.inputs))
    design = lqr(model, Q=Q, R=R)
    payload = {"lab": args.lab, "parameters": params.as_dict(), **design.to_dict()}
    if bryson is not None:
        payload["bryson"] = bryson.to_dict()
    text = (f"LQR for {args.lab}: Q = diag({', '.join(f'{v:g}' for v in q)}), "
            f"R = {', '.join(f'{v:g}' for v in r)}\n"
            f"K = [{', '.join(f'{v:.5g}' for v in design.gain)}]  (u = K (x_d - x))\n"
            f"closed-loop poles: {_fmt_poles(design.closed_loop_poles)}")
    if bryson is not None:
        maxima = {**bryson.state_maxima, **bryson.input_maxima}
        text = (f"Bryson's rule, Q = diag(1/x_max^2), R = 1/u_max^2, from "
                f"{', '.join(f'{k}={v:g}' for k, v in maxima.items())}: Q >= 0 (eigenvalues "
                f"{', '.join(f'{v:g}' for v in bryson.q_eigenvalues)}), R > 0\n" + text)
    text += _tuning_log(args, lab, params, q, r, design, payload)
    _emit(args, payload, text)
    return 0


def _tuning_log(args, lab, params, q, r, design, payload: dict) -> str:
    """``design lqr --log FILE``: append the weights, gain and simulated metrics to the log."""
    if not getattr(args, "log", None):
        return ""
    from flexlab.design.tuning_log import log_design

    row = log_design(args.log, lab_id=args.lab, lab_module=lab, params=params, q=q, r=r,
                     gain=design.gain)
    payload["tuning_log"] = {"file": str(args.log), "row": row}
    extra = {k: v for k, v in row.items() if k not in ("time_utc", "lab", "q", "r", "K")}
    shown = ", ".join(f"{k} {v}" for k, v in extra.items()) or "no simulation hook for this lab"
    return f"\nlogged to {args.log}: {shown}"


def cmd_identify_two_peaks(args) -> int:
    from flexlab.identify.free_oscillation import identify_two_peaks

    if (args.mass is None) == (args.lab is None):
        raise FlexlabError("give exactly one of --mass M (kg) or --lab LAB")
    if args.lab is not None:
        lab, params = _lab_and_params(args)
        mass, kind, source = lab.free_oscillation_inertia(params)
    else:
        mass, kind, source = args.mass, "translational", "given with --mass"
    result = identify_two_peaks(args.p1, args.p2, args.period, mass_or_inertia=mass, kind=kind)
    d = result.to_dict(kind=kind)
    payload = {"p1": args.p1, "p2": args.p2, "mass_source": source, **d}
    stiff, damp = (("stiffness_N_per_m", "N/m"), ("damping_Ns_per_m", "N*s/m")) \
        if kind == "translational" else (("stiffness_Nm_per_rad", "N*m/rad"),
                                         ("damping_Nms_per_rad", "N*m*s/rad"))
    text = (f"Two positive peaks p1 = {args.p1:g}, p2 = {args.p2:g}, period {args.period:g} s\n"
            f"log decrement ln(p1/p2): {d['log_decrement']:.6g}\n"
            f"damping ratio: {d['damping_ratio']:.6g}\n"
            f"damped frequency: {d['damped_frequency_rad_s']:.6g} rad/s\n"
            f"natural frequency: {d['natural_frequency_rad_s']:.6g} rad/s\n"
            f"mass: {mass:.6g} {'kg' if kind == 'translational' else 'kg*m^2'} ({source})\n"
            f"stiffness: {d[stiff[0]]:.6g} {stiff[1]}\n"
            f"damping: {d[damp[0]]:.6g} {damp[1]}")
    _emit(args, payload, text)
    return 0


def cmd_identify_free(args) -> int:
    from flexlab.datafiles import read_signal
    from flexlab.identify.free_oscillation import identify_free_oscillation

    given = [x is not None for x in (args.inertia, args.mass, args.lab)]
    if sum(given) != 1:
        raise FlexlabError("give exactly one of --inertia J (kg*m^2), --mass M (kg) or --lab LAB")
    if args.lab is not None:
        lab, params = _lab_and_params(args)
        inertia, kind, source = lab.free_oscillation_inertia(params)
    elif args.mass is not None:
        inertia, kind, source = args.mass, "translational", "given with --mass"
    else:
        inertia, kind, source = args.inertia, "rotary", "given with --inertia"
    signal = args.signal or ("x_2" if kind == "translational" else "alpha")
    if isinstance(args.file, list):  # one or more records
        if len(args.file) > 1:
            from flexlab.labs.link_vibration_cli import identify_free_many

            return identify_free_many(args, inertia=inertia, kind=kind, source=source,
                                      signal=signal, emit=_emit)
        args.file = args.file[0]
    time, angle, what = read_signal(args.file, signal=signal, mat_units=args.mat_units,
                                    units=args.units, var=args.var)
    result = identify_free_oscillation(time, angle, inertia=inertia, n_peaks=args.n_peaks,
                                       name=signal, kind=kind)
    d = result.to_dict(kind=kind)
    payload = {"file": str(args.file), "read": what, "inertia_source": source, **d}
    if kind == "translational":
        text = (f"Free response: {what}\n"
                f"peaks used: {len(result.peak_times_s)} ({result.n_periods:g} periods)\n"
                f"period: {result.period_s:.4f} s, damping ratio: {d['damping_ratio']:.4f}\n"
                f"natural frequency: {d['natural_frequency_rad_s']:.4f} rad/s\n"
                f"mass: {inertia:.6g} kg ({source})\n"
                f"stiffness: {d['stiffness_N_per_m']:.4f} N/m\n"
                f"damping: {d['damping_Ns_per_m']:.4g} N*s/m")
        _emit(args, payload, text)
        return 0
    text = (f"Free oscillation: {what}\n"
            f"peaks used: {len(result.peak_times_s)} ({result.n_periods:g} periods), at t = "
            f"{', '.join(f'{t:.3f}' for t in result.peak_times_s)} s\n"
            f"period: {result.period_s:.4f} s, log decrement: {result.log_decrement:.4f} "
            f"({result.method})\n"
            f"damped frequency: {d['damped_frequency_rad_s']:.4f} rad/s\n"
            f"natural frequency: {d['natural_frequency_rad_s']:.4f} rad/s "
            f"({d['natural_frequency_Hz']:.4f} Hz)\n"
            f"damping ratio: {d['damping_ratio']:.4f}\n"
            f"inertia: {inertia:.6g} kg*m^2 ({source})\n"
            f"stiffness: {d['stiffness_Nm_per_rad']:.4f} N*m/rad\n"
            f"damping: {d['damping_Nms_per_rad']:.4g} N*m*s/rad")
    _emit(args, payload, text)
    return 0


def _parse_poles(text: str, option: str) -> list[complex]:
    try:
        return [complex(v.strip().replace(" ", "")) for v in text.split(",") if v.strip()]
    except ValueError:
        raise DesignError(f"{option} expects comma-separated numbers, complex ones as e.g. "
                          f"-12+16j; got {text!r}") from None


def cmd_design_place(args) -> int:
    from flexlab.design.place import desired_poles, place

    lab, params = _lab_and_params(args)
    model = lab.linear_model(params)
    if (args.poles is None) == (args.zeta is None and args.wn is None):
        raise DesignError("give either --poles p1,p2,... or --zeta Z --wn W [--extra-poles ...]")
    if args.poles is not None:
        poles = _parse_poles(args.poles, "--poles")
    else:
        if args.zeta is None or args.wn is None:
            raise DesignError("--zeta and --wn go together (the dominant pair)")
        extra = _parse_poles(args.extra_poles, "--extra-poles") if args.extra_poles else []
        poles = desired_poles(zeta=args.zeta, wn=args.wn, extra=extra)
    design = place(model, poles=poles)
    payload = {"lab": args.lab, "parameters": params.as_dict(), **design.to_dict()}
    text = (f"Pole placement for {args.lab} (companion form; W = Tc T^-1, K = Kc W)\n"
            f"desired poles: {_fmt_poles(design.desired_poles)}\n"
            f"T =\n{_fmt_matrix(design.T)}\nTc =\n{_fmt_matrix(design.Tc)}\n"
            f"W =\n{_fmt_matrix(design.W)}\n"
            f"Kc = [{', '.join(f'{v:.5g}' for v in design.Kc.ravel())}]\n"
            f"K = [{', '.join(f'{v:.5g}' for v in design.gain)}]  (u = K (x_d - x))\n"
            f"closed-loop poles: {_fmt_poles(design.closed_loop_poles)}\n"
            f"scipy.signal.place_poles agrees to {design.reference_relative_difference:.1e}")
    _emit(args, payload, text)
    return 0


def cmd_identify_sweep(args) -> int:
    from flexlab.datafiles import read_signal
    from flexlab.identify.sweep import identify_sweep

    if (args.inertia is None) == (args.lab is None):
        raise FlexlabError("give exactly one of --inertia J (kg*m^2) or --lab LAB")
    if args.lab is not None:
        lab, params = _lab_and_params(args)
        inertia, _kind, source = lab.free_oscillation_inertia(params)
    else:
        inertia, source = args.inertia, "given with --inertia"
    time, angle, what = read_signal(args.file, signal=args.signal, mat_units=args.mat_units,
                                    units=args.units, var=args.var)
    result = identify_sweep(time, angle, inertia=inertia, band_Hz=(args.min_hz, args.max_hz),
                            name=args.signal)
    d = result.to_dict()
    payload = {"file": str(args.file), "read": what, "inertia_source": source, **d}
    peaks = "\n".join(f"  {p['frequency_Hz']:.4f} Hz ({p['frequency_rad_s']:.3f} rad/s), "
                      f"power {p['power']:.4g} rad^2" for p in d["peaks"])
    text = (f"Sine sweep: {what}\n"
            f"power spectrum: FFT length {d['n_fft']} ({d['n_samples']} samples), resolution "
            f"{d['resolution_Hz']:.4f} Hz, band {args.min_hz:g}-{args.max_hz:g} Hz\n"
            f"top peaks:\n{peaks}\n"
            f"natural frequency: {d['natural_frequency_rad_s']:.4f} rad/s "
            f"({d['natural_frequency_Hz']:.4f} Hz)\n"
            f"inertia: {inertia:.6g} kg*m^2 ({source})\n"
            f"stiffness: {d['stiffness_Nm_per_rad']:.4f} N*m/rad")
    _emit(args, payload, text)
    return 0


def cmd_tune(args) -> int:
    from flexlab.design.tune import confirm_on_rig, sweep, tune
    from flexlab.design.tune_report import sweep_plot, sweep_text, tuning_text

    lab, params = _lab_and_params(args)
    if not hasattr(lab, "tuning_problem"):
        raise DesignError(f"lab {args.lab} has no tuning problem yet (it defines no "
                          "tuning_problem(params)); design with 'flexlab design lqr' or, for "
                          "the rotary flexible joint, 'flexlab design place'")
    from flexlab.preflight import check_seed

    check_seed(args.seed)
    problem = lab.tuning_problem(params)
    if args.sweep is not None:
        base = tuple(_parse_numbers(args.q, "--q")) if args.q else None
        rows = sweep(problem, args.sweep, base_q=base)
        payload = {"lab": args.lab, "sweep": args.sweep, "rows": rows}
        text = sweep_text(args.lab, args.sweep, rows, problem.setup.specs)
        if args.plot:
            payload["plot"] = str(sweep_plot(args.plot, args.lab, args.sweep, rows,
                                             problem.setup.specs))
            text += f"\nwrote {args.plot}"
        _emit(args, payload, text)
        return 0
    if args.plot:
        raise DesignError("--plot draws the --sweep study; give --sweep WEIGHT with it")
    result = tune(problem, margin=args.margin, criterion=args.criterion)
    rig = None if args.no_rig else confirm_on_rig(problem, result, seed=args.seed)
    payload = {"lab": args.lab, "parameters": params.as_dict(), **result.to_dict(), "rig": rig}
    _emit(args, payload, tuning_text(args.lab, result, rig))
    return 0 if result.passed and (rig is None or rig["all_specs_pass"]) else 1


def cmd_run(args) -> int:
    from flexlab.labs import get_lab
    from flexlab.params import parse_assignments
    from flexlab.preflight import check_seed
    from flexlab.report.outputs import OutputFolder

    info = get_lab(args.lab)
    lab = info.load()
    overrides = parse_assignments(args.set)
    lab.nominal_parameters().replace(**overrides)  # validate before any experiment
    check_seed(args.seed)
    folder = OutputFolder(args.out, lab=args.lab)
    folder.check()  # refusals and free space, before any experiment
    config_kwargs: dict[str, Any] = {"seed": args.seed, "overrides": overrides}
    if args.q is not None:
        config_kwargs["q"] = tuple(_parse_numbers(args.q, "--q"))
    if args.r is not None:
        r_values = _parse_numbers(args.r, "--r")
        if len(r_values) != 1:
            raise DesignError(f"expected 1 input weight R, got {len(r_values)}: {args.r}")
        config_kwargs["r"] = r_values[0]
    if args.band is not None:  # else the lab's own band (2 % link, 4 % joint)
        if not 0 < args.band < 100:
            raise SpecificationError(f"--band is a percentage of the step in (0, 100), e.g. 2 "
                                     f"or 5; got {args.band:g}")
        config_kwargs["settling_band"] = args.band / 100.0
    config = lab.LabConfig(**config_kwargs)
    lab.check_config(config)  # weights and options, before any experiment
    rig_factory = lab.real_rig_factory() if args.rig == "quanser" else None
    quiet = args.json

    def progress(msg: str) -> None:
        if not quiet:
            print(f"  - {msg}", file=sys.stderr)

    with folder:  # locked for this run; a failure is recorded there, the data kept
        result = lab.run_lab(config=config, rig_factory=rig_factory, progress=progress)
        paths = folder.write_lab_result(result, lab_title=info.title)
    r = result.results
    lines = [f"{info.title} lab on the {r['rig'].get('kind', '?')} rig (seed {args.seed})",
             *lab.summary_lines(r), f"wrote {paths['report']}"]
    _emit(args, {"out": str(args.out), **{k: str(v) for k, v in paths.items()}, **r},
          "\n".join(lines))
    return 0


# --- parser ------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexlab`` command."""
    p = _Parser(prog="flexlab", description="Flexible-structure servo labs: model, identify, "
                "design, simulate, run on a virtual or real rig, report.")
    p.add_argument("--version", action="version", version=f"flexlab {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    def common(sp, *, lab_required=True, json_flag=True):
        if lab_required:
            sp.add_argument("--lab", required=True, help="lab id (see 'flexlab labs')")
        sp.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                        help="override a parameter (repeatable), e.g. --set Ks=1.2")
        if json_flag:
            sp.add_argument("--json", action="store_true", help="print one JSON object")

    sp = sub.add_parser("labs", help="list the labs")
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_labs)

    sp = sub.add_parser("model", help="linear model: A, B, C, D, poles, stability, "
                        "controllability")
    common(sp)
    sp.set_defaults(func=cmd_model)

    sp = sub.add_parser("design", help="controller design")
    dsub = sp.add_subparsers(dest="method", metavar="METHOD", parser_class=_Parser)
    dsub.required = True
    dp = dsub.add_parser("lqr", help="LQR gain from diagonal weights")
    common(dp)
    dp.add_argument("--q", help="diagonal of Q, comma-separated (q1,q2,q3,q4)")
    dp.add_argument("--r", help="R (positive)")
    dp.add_argument("--bryson", metavar="NAME=MAX,...", help="Bryson's rule instead of --q/--r: "
                    "largest |x_i| and |u| (rad, rad/s, V), e.g. theta=0.1,alpha=0.1,"
                    "theta_dot=1,alpha_dot=0.5,voltage=1")
    dp.add_argument("--log", metavar="FILE", help="append the weights, the gain and the "
                    "simulated metrics of the lab's tracking experiment to a CSV tuning log")
    dp.set_defaults(func=cmd_design_lqr, lqr_parser=dp)
    dp = dsub.add_parser("place", help="pole placement through the companion form")
    common(dp)
    dp.add_argument("--poles", help="all closed-loop poles, comma-separated (complex as "
                    "-12+16j, in conjugate pairs)")
    dp.add_argument("--zeta", type=float, help="damping ratio of the dominant pair")
    dp.add_argument("--wn", type=float, help="natural frequency of the dominant pair (rad/s)")
    dp.add_argument("--extra-poles", help="the other poles, comma-separated (e.g. -30,-40)")
    dp.set_defaults(func=cmd_design_place)

    sp = sub.add_parser("identify", help="identification from recorded data")
    isub = sp.add_subparsers(dest="method", metavar="METHOD", parser_class=_Parser)
    isub.required = True
    ip = isub.add_parser("free-oscillation", help="stiffness and damping from a free "
                         "oscillation (CSV or QUARC-style MAT)")
    ip.add_argument("file", nargs="+", help="one or more records (several: each and the "
                    "average of their log decrements and periods); CSV with a header (time_s, "
                    "alpha_deg|alpha_rad ...) or MAT with data_alpha")
    ip.add_argument("--inertia", type=float, help="inertia of the oscillating body (kg*m^2)")
    ip.add_argument("--mass", type=float, help="mass of the oscillating cart (kg): a "
                    "translational record")
    ip.add_argument("--lab", help="take the inertia (or mass) from a lab's parameters")
    ip.add_argument("--signal", help="signal to analyse (default alpha, or x_2 with --mass)")
    ip.add_argument("--units", choices=("rad", "deg"), help="unit of a CSV column whose name "
                    "carries none")
    ip.add_argument("--mat-units", choices=("deg", "rad"), default="deg",
                    help="angle unit in a MAT file (default deg, as QUARC scopes record)")
    ip.add_argument("--n-peaks", type=int, help="use only the first N usable peaks")
    ip.add_argument("--var", metavar="NAME[:ROW]", help="MAT variable to read (e.g. ans, as "
                    "QUARC's To File block names it) and its row (ans:3 = ans(3,:))")
    common(ip, lab_required=False)
    ip.set_defaults(func=cmd_identify_free)
    ip = isub.add_parser("two-peaks", help="stiffness and damping from the first two positive "
                         "peaks and the period of a free response (the lab's Identify(p1, p2, "
                         "Period))")
    ip.add_argument("--p1", type=float, required=True, help="first positive peak (any length "
                    "unit, rest position removed)")
    ip.add_argument("--p2", type=float, required=True, help="second positive peak (same unit)")
    ip.add_argument("--period", type=float, required=True, help="damped oscillation period (s)")
    ip.add_argument("--mass", type=float, help="mass of the oscillating cart (kg)")
    ip.add_argument("--lab", help="take the mass from a lab's parameters (e.g. Mc2)")
    common(ip, lab_required=False)
    ip.set_defaults(func=cmd_identify_two_peaks)
    ip = isub.add_parser("sweep", help="natural frequency and stiffness from the power "
                         "spectrum of a sine-sweep record (CSV or QUARC-style MAT)")
    ip.add_argument("file", help="CSV with a header (time_s, alpha_deg|alpha_rad ...) or MAT "
                    "with data_alpha")
    ip.add_argument("--inertia", type=float, help="inertia of the swinging arm (kg*m^2)")
    ip.add_argument("--lab", help="take the inertia from a lab's parameters")
    ip.add_argument("--signal", default="alpha", help="signal to analyse (default alpha)")
    ip.add_argument("--units", choices=("rad", "deg"), help="unit of a CSV column whose name "
                    "carries none")
    ip.add_argument("--mat-units", choices=("deg", "rad"), default="deg",
                    help="angle unit in a MAT file (default deg, as QUARC scopes record)")
    ip.add_argument("--var", metavar="NAME[:ROW]", help="MAT variable to read (e.g. ans, as "
                    "QUARC's To File block names it) and its row (ans:3 = ans(3,:))")
    ip.add_argument("--min-hz", type=float, default=0.5, help="lowest frequency searched "
                    "(default 0.5 Hz)")
    ip.add_argument("--max-hz", type=float, default=7.5, help="highest frequency searched "
                    "(default 7.5 Hz)")
    common(ip, lab_required=False)
    ip.set_defaults(func=cmd_identify_sweep)

    from flexlab.labs.link_vibration_cli import add_parsers as add_vibration_parsers

    add_vibration_parsers(sub, common)

    sp = sub.add_parser("run", help="do a whole lab and write results.json, report.html, "
                        "figures and data")
    sp.add_argument("lab", help="lab id (see 'flexlab labs')")
    sp.add_argument("--out", default="flexlab-out", help="output folder (default flexlab-out)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the virtual rig (default 0)")
    sp.add_argument("--rig", choices=("virtual", "quanser"), default="virtual",
                    help="virtual twin (default) or a real Quanser rig through the HIL API")
    sp.add_argument("--q", help="LQR weights q1,q2,q3,q4 instead of the lab's default")
    sp.add_argument("--r", help="LQR input weight R instead of the lab's default")
    sp.add_argument("--band", type=float, default=None, metavar="PERCENT",
                    help="settling band in percent of the step (default: the lab's, 2 for the "
                    "link, 4 for the joint)")
    common(sp, lab_required=False)
    sp.set_defaults(func=cmd_run)

    sp = sub.add_parser("tune", help="tune the LQR weights to the lab's specifications in "
                        "simulation, or sweep one weight")
    common(sp)
    sp.add_argument("--margin", type=float, default=0.1,
                    help="distance inside each limit, as a fraction (default 0.1 = 10 %%)")
    sp.add_argument("--criterion", choices=("least-voltage", "robust"), default=None,
                    help="choose among passing designs by the least voltage or the largest "
                    "worst-case margin over the lab's plant family (default: the lab's)")
    sp.add_argument("--seed", type=int, default=0, help="seed of the virtual rig the design is "
                    "confirmed on (default 0)")
    sp.add_argument("--no-rig", action="store_true", help="do not confirm on the rig")
    sp.add_argument("--sweep", metavar="WEIGHT", help="vary one weight (q1..q4 or r) instead "
                    "of tuning, and tabulate gains and metrics")
    sp.add_argument("--q", help="with --sweep: the other weights q1,q2,q3,q4 (default the "
                    "lab's)")
    sp.add_argument("--plot", metavar="FILE.png", help="with --sweep: also plot the table")
    sp.set_defaults(func=cmd_tune)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexlab`` command; returns the exit status."""
    from flexlab.console import run_guarded

    return run_guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except FlexlabError as exc:
        print(f"flexlab: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("flexlab: interrupted; motor set to 0 V; no results written", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
