"""Command-line verbs of the vibration analysis: ``beam``, ``analyze frequency`` and
``identify free-oscillation`` with several records (registered by :mod:`flexlab.cli`)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from flexlab.errors import FlexlabError, SpecificationError


def identify_free_many(args, *, inertia: float, kind: str, source: str, signal: str,
                       emit) -> int:
    """Identify each record of ``args.file`` and the average of their delta and T_osc."""
    from flexlab.datafiles import read_signals
    from flexlab.identify.free_oscillation import identify_free_oscillation
    from flexlab.identify.repeated import average_free_oscillations

    results, reads = [], []
    records = read_signals(args.file, signal=signal, mat_units=args.mat_units,
                           units=args.units, var=getattr(args, "var", None))
    for path, (time, angle, what) in zip(args.file, records, strict=True):
        try:
            results.append(identify_free_oscillation(time, angle, inertia=inertia,
                                                     n_peaks=args.n_peaks, name=signal,
                                                     kind=kind))
        except FlexlabError as exc:
            raise type(exc)(f"{path}: {exc}") from None
        reads.append(what)
    rep = average_free_oscillations(results, labels=[str(p) for p in args.file])
    avg = rep.average.to_dict(kind=kind)
    stiff = "stiffness_N_per_m" if kind == "translational" else "stiffness_Nm_per_rad"
    damp = "damping_Ns_per_m" if kind == "translational" else "damping_Nms_per_rad"
    payload = {"files": [str(p) for p in args.file], "inertia_source": source,
               "records": [{"file": str(p), "read": w, **r.to_dict(kind=kind)}
                           for p, w, r in zip(args.file, reads, results, strict=True)],
               "average_log_decrement": rep.log_decrement, "average_period_s": rep.period_s,
               "average": avg}
    lines = [f"{'record':40s} {'peaks':>5s} {'delta':>8s} {'T_osc (s)':>10s} "
             f"{'wn (rad/s)':>10s} {'stiffness':>10s}"]
    for p, r in zip(args.file, results, strict=True):
        lines.append(f"{str(p)[-40:]:40s} {len(r.peak_times_s):5d} {r.log_decrement:8.4f} "
                     f"{r.period_s:10.4f} {r.natural_frequency_rad_s:10.4f} {r.stiffness:10.4f}")
    lines += [f"average: log decrement {rep.log_decrement:.4f}, period {rep.period_s:.4f} s",
              f"from the averages: damping ratio {avg['damping_ratio']:.4f}, damped frequency "
              f"{avg['damped_frequency_rad_s']:.4f} rad/s, natural frequency "
              f"{avg['natural_frequency_rad_s']:.4f} rad/s",
              f"inertia: {inertia:.6g} ({source})",
              f"stiffness: {avg[stiff]:.4f}, damping: {avg[damp]:.4g}"]
    emit(args, payload, "\n".join(lines))
    return 0


def cmd_beam(args) -> int:
    """Euler-Bernoulli modes of the lab's link."""
    from flexlab.labs.link_vibration import beam_theory
    from flexlab.params import parse_assignments
    from flexlab.params.catalog import FLEXGAGE_BEAM

    if args.lab != "rotary-flexible-link":
        from flexlab.labs import get_lab

        get_lab(args.lab)  # unknown lab -> its own error
        raise SpecificationError(f"the beam modes are defined for the rotary-flexible-link lab; "
                                 f"{args.lab} has no flexible link")
    overrides = parse_assignments(args.set)
    beam_names = set(FLEXGAGE_BEAM.as_dict())
    beam_set = {k: v for k, v in overrides.items() if k in beam_names}
    other = sorted(set(overrides) - beam_names)
    if other:
        raise SpecificationError(f"--set for the beam accepts {', '.join(sorted(beam_names))}; "
                                 f"got {', '.join(other)}")
    values = FLEXGAGE_BEAM.replace(**beam_set).as_dict() if beam_set else None
    if args.plot:
        from flexlab.preflight import check_new_file

        check_new_file(args.plot, option="--plot")
    th = beam_theory(values, n_modes=args.modes)
    payload = {"lab": args.lab, **th}
    lines = [f"Euler-Bernoulli clamped-free modes of the link: EI = "
             f"{th['flexural_rigidity_Nm2']:.4g} N*m^2, rho = {th['mass_per_length_kg_m']:.4f} "
             f"kg/m, L = {th['inputs']['Ll']:g} m",
             f"{'mode':>4s} {'beta_L':>8s} {'omega (rad/s)':>14s} {'f (Hz)':>9s}  nodes (x/L)"]
    for i in range(args.modes):
        nodes = ", ".join(f"{v:.4f}" for v in th["node_positions"][i]) or "none"
        lines.append(f"{i + 1:4d} {th['beta_L'][i]:8.4f} "
                     f"{th['natural_frequencies_rad_s'][i]:14.3f} "
                     f"{th['natural_frequencies_Hz'][i]:9.3f}  {nodes}")
    if args.plot:
        from flexlab.labs.link_vibration import ModeShape, _normalized, lab_mode_shape
        from flexlab.plants import beam
        from flexlab.plotting.vibration import mode_shape_figure

        L = th["inputs"]["Ll"]
        xs = np.linspace(0.0, 1.0, 401)
        shapes = []
        for i, b in enumerate(th["beta_L"], start=1):
            v = _normalized(lab_mode_shape(xs * L, b, L))
            shapes.append(ModeShape(i, th["natural_frequencies_rad_s"][i - 1], 0.0, xs, v, v,
                                    tuple(th["node_positions"][i - 1]),
                                    tuple(float(n) for n in beam.node_positions(i)), 0.0,
                                    None))
        fig = mode_shape_figure(shapes)
        fig.savefig(args.plot, dpi=110)
        lines.append(f"wrote {args.plot}")
    from flexlab.cli import _emit

    _emit(args, payload, "\n".join(lines))
    return 0


def cmd_analyze_frequency(args) -> int:
    """Bandwidth and margins of ``u = K (x_d - x)`` on the lab's model."""
    from flexlab.analysis.frequency import analyze_state_feedback
    from flexlab.cli import _emit, _lab_and_params
    from flexlab.control.state_feedback import partial_state_gain

    lab, params = _lab_and_params(args)
    if args.lab == "linear-flexible-joint":
        raise SpecificationError(
            "analyze frequency covers the rotary labs (reference on theta, output theta); the "
            "linear flexible joint tracks x_2 with x_ref = [x_d, x_d, 0, 0], not analysed yet")
    model = lab.linear_model(params)
    from flexlab.cli import _parse_numbers

    k = np.array(_parse_numbers(args.gain, "--gain", example="k1,k2,k3,k4",
                                error=SpecificationError))
    if args.partial:
        if k.size % 2:
            raise SpecificationError(f"--partial needs a gain with an even number of entries; "
                                     f"got {k.size}")
        k = partial_state_gain(k)
    a = analyze_state_feedback(model, k, label="partial-state" if args.partial else "full-state")
    d = a.to_dict()
    payload: dict[str, Any] = {"lab": args.lab, **d}

    def num(v, unit):
        return "inf" if v == float("inf") else ("none" if v != v else f"{v:.4f} {unit}")

    text = (f"{a.label} feedback on {args.lab}: K = [{', '.join(f'{v:.5g}' for v in k)}]\n"
            f"closed-loop poles stable: {d['closed_loop_stable']}\n"
            f"bandwidth (theta_d -> theta, -3 dB): {num(d['bandwidth_rad_s'], 'rad/s')}\n"
            f"gain margin: {num(d['gain_margin_dB'], 'dB')} (phase crossover "
            f"{num(d['phase_crossover_rad_s'], 'rad/s')})\n"
            f"phase margin: {num(d['phase_margin_deg'], 'deg')} (gain crossover "
            f"{num(d['gain_crossover_rad_s'], 'rad/s')})\n"
            f"loop broken at the plant input: L(s) = K (sI - A)^-1 B; check by frequency sweep: "
            f"PM {num(d['check']['phase_margin_deg'], 'deg')}, GM "
            f"{num(d['check']['gain_margin_dB'], 'dB')}")
    _emit(args, payload, text)
    return 0


def add_parsers(sub, common) -> None:
    """Register ``beam`` and ``analyze frequency`` on the CLI's sub-parsers."""
    sp = sub.add_parser("beam", help="Euler-Bernoulli modes of the flexible link: beta_L, "
                        "frequencies, node positions")
    common(sp)
    sp.add_argument("--modes", type=_modes, default=3, help="number of modes (default 3)")
    sp.add_argument("--plot", metavar="FILE", help="write the mode shapes to a PNG file")
    sp.set_defaults(func=cmd_beam)

    sp = sub.add_parser("analyze", help="analysis of a designed loop")
    asub = sp.add_subparsers(dest="method", metavar="METHOD", parser_class=type(sp))
    asub.required = True
    ap = asub.add_parser("frequency", help="closed-loop bandwidth, gain and phase margins of "
                         "u = K (x_d - x)")
    common(ap)
    ap.add_argument("--gain", required=True, help="K, comma-separated (k1,k2,k3,k4)")
    ap.add_argument("--partial", action="store_true", help="partial-state feedback: keep k1 "
                    "and k3, zero the link gains")
    ap.set_defaults(func=cmd_analyze_frequency)


def _modes(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of modes; got {text!r}") from None
    if not 1 <= n <= 20:
        raise argparse.ArgumentTypeError(f"the number of modes must be 1 to 20; got {n}")
    return n
