"""``flexlab identify``: free oscillation (one record or several), two peaks, sine sweep."""

from __future__ import annotations

from flexlab.cli.common import add_command_group, add_common, emit, lab_and_params
from flexlab.errors import FlexlabError

_NAMES = {"rotary": ("stiffness_Nm_per_rad", "N*m/rad", "damping_Nms_per_rad", "N*m*s/rad"),
          "translational": ("stiffness_N_per_m", "N/m", "damping_Ns_per_m", "N*s/m")}


def _body(args, *, allow_inertia: bool = True) -> tuple[float, str, str]:
    """``(value, kind, source)`` of what oscillates, from exactly one of the options."""
    options = [("--mass M (kg)", getattr(args, "mass", None)), ("--lab LAB", args.lab)]
    if allow_inertia:
        options.insert(0, ("--inertia J (kg*m^2)", getattr(args, "inertia", None)))
    given = [name for name, v in options if v is not None]
    if len(given) != 1:
        names = [name for name, _ in options]
        raise FlexlabError(f"give exactly one of {', '.join(names[:-1])} or {names[-1]}")
    if args.lab is not None:
        lab, params = lab_and_params(args)
        body = lab.oscillating_body(params)
        return body.value, body.kind, body.description
    if getattr(args, "mass", None) is not None:
        return args.mass, "translational", "given with --mass"
    return args.inertia, "rotary", "given with --inertia"


def cmd_identify_free(args) -> int:
    """Stiffness and damping from one free-oscillation record (or several, averaged)."""
    from flexlab.datafiles import read_signal
    from flexlab.identify.free_oscillation import identify_free_oscillation

    inertia, kind, source = _body(args)
    signal = args.signal or ("x_2" if kind == "translational" else "alpha")
    if len(args.file) > 1:
        return _identify_many(args, inertia=inertia, kind=kind, source=source, signal=signal)
    path = args.file[0]
    time, angle, what = read_signal(path, signal=signal, mat_units=args.mat_units,
                                    units=args.units, var=args.var)
    result = identify_free_oscillation(time, angle, inertia=inertia, n_peaks=args.n_peaks,
                                       name=signal, kind=kind)
    d = result.to_dict(kind=kind)
    payload = {"file": str(path), "read": what, "inertia_source": source, **d}
    stiff, stiff_unit, damp, damp_unit = _NAMES[kind]
    if kind == "translational":
        text = (f"Free response: {what}\n"
                f"peaks used: {len(result.peak_times_s)} ({result.n_periods:g} periods)\n"
                f"period: {result.period_s:.4f} s, damping ratio: {d['damping_ratio']:.4f}\n"
                f"natural frequency: {d['natural_frequency_rad_s']:.4f} rad/s\n"
                f"mass: {inertia:.6g} kg ({source})\n"
                f"stiffness: {d[stiff]:.4f} {stiff_unit}\n"
                f"damping: {d[damp]:.4g} {damp_unit}")
    else:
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
                f"stiffness: {d[stiff]:.4f} {stiff_unit}\n"
                f"damping: {d[damp]:.4g} {damp_unit}")
    emit(args, payload, text)
    return 0


def _identify_many(args, *, inertia: float, kind: str, source: str, signal: str) -> int:
    """Identify each record of ``args.file`` and the average of their delta and T_osc."""
    from flexlab.datafiles import read_signals
    from flexlab.identify.free_oscillation import identify_free_oscillation
    from flexlab.identify.repeated import average_free_oscillations

    results, reads = [], []
    records = read_signals(args.file, signal=signal, mat_units=args.mat_units,
                           units=args.units, var=args.var)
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
    stiff, _, damp, _ = _NAMES[kind]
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


#: What two peaks and a period give without a mass: no stiffness or damping.
_MASS_FREE = ("kind", "method", "n_periods", "period_s", "damped_frequency_rad_s",
              "natural_frequency_rad_s", "natural_frequency_Hz", "log_decrement",
              "damping_ratio")


def cmd_identify_two_peaks(args) -> int:
    """The lab's ``Identify(p1, p2, Period)``: damping ratio and frequencies, and with a
    mass (``--mass`` or ``--lab``) the stiffness and damping."""
    from flexlab.identify.free_oscillation import identify_two_peaks

    if args.mass is not None and args.lab is not None:
        raise FlexlabError("give at most one of --mass M (kg) or --lab LAB")
    with_mass = args.mass is not None or args.lab is not None
    mass, kind, source = (_body(args, allow_inertia=False) if with_mass else
                          (1.0, "translational", None))
    result = identify_two_peaks(args.p1, args.p2, args.period, mass_or_inertia=mass, kind=kind)
    d = result.to_dict(kind=kind)
    if not with_mass:
        d = {k: d[k] for k in _MASS_FREE}
    payload = {"p1": args.p1, "p2": args.p2, **({"mass_source": source} if with_mass else {}),
               **d}
    lines = [f"Two positive peaks p1 = {args.p1:g}, p2 = {args.p2:g}, period {args.period:g} s",
             f"log decrement ln(p1/p2): {d['log_decrement']:.6g}",
             f"damping ratio: {d['damping_ratio']:.6g}",
             f"damped frequency: {d['damped_frequency_rad_s']:.6g} rad/s",
             f"natural frequency: {d['natural_frequency_rad_s']:.6g} rad/s"]
    if with_mass:
        stiff, stiff_unit, damp, damp_unit = _NAMES[kind]
        lines += [f"mass: {mass:.6g} {'kg' if kind == 'translational' else 'kg*m^2'} ({source})",
                  f"stiffness: {d[stiff]:.6g} {stiff_unit}", f"damping: {d[damp]:.6g} {damp_unit}"]
    else:
        lines.append("stiffness and damping: give --mass M (kg) or --lab LAB")
    emit(args, payload, "\n".join(lines))
    return 0


def cmd_identify_sweep(args) -> int:
    """Natural frequency and stiffness from the power spectrum of a sweep record."""
    from flexlab.datafiles import read_signal
    from flexlab.identify.sweep import identify_sweep

    if (args.inertia is None) == (args.lab is None):
        raise FlexlabError("give exactly one of --inertia J (kg*m^2) or --lab LAB")
    inertia, _kind, source = _body(args)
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
    emit(args, payload, text)
    return 0


def _file_options(ip) -> None:
    ip.add_argument("--units", choices=("rad", "deg"), help="unit of a CSV column whose name "
                    "carries none")
    ip.add_argument("--mat-units", choices=("deg", "rad"), default="deg",
                    help="angle unit in a MAT file (default deg, as QUARC scopes record)")
    ip.add_argument("--var", metavar="NAME[:ROW]", help="MAT variable to read (e.g. ans, as "
                    "QUARC's To File block names it) and its row (ans:3 = ans(3,:))")


def add_parsers(sub) -> None:
    """Register ``identify free-oscillation``, ``identify two-peaks``, ``identify sweep``."""
    isub = add_command_group(sub, "identify", help="identification from recorded data")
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
    _file_options(ip)
    ip.add_argument("--n-peaks", type=int, help="use only the first N usable peaks")
    add_common(ip, lab_required=False)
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
    add_common(ip, lab_required=False)
    ip.set_defaults(func=cmd_identify_two_peaks)

    ip = isub.add_parser("sweep", help="natural frequency and stiffness from the power "
                         "spectrum of a sine-sweep record (CSV or QUARC-style MAT)")
    ip.add_argument("file", help="CSV with a header (time_s, alpha_deg|alpha_rad ...) or MAT "
                    "with data_alpha")
    ip.add_argument("--inertia", type=float, help="inertia of the swinging arm (kg*m^2)")
    ip.add_argument("--lab", help="take the inertia from a lab's parameters")
    ip.add_argument("--signal", default="alpha", help="signal to analyse (default alpha)")
    _file_options(ip)
    ip.add_argument("--min-hz", type=float, default=0.5, help="lowest frequency searched "
                    "(default 0.5 Hz)")
    ip.add_argument("--max-hz", type=float, default=7.5, help="highest frequency searched "
                    "(default 7.5 Hz)")
    add_common(ip, lab_required=False)
    ip.set_defaults(func=cmd_identify_sweep)
