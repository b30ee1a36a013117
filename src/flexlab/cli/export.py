"""``flexlab export``: the model and the design for MATLAB/Octave (.m, .mat) or JSON."""

from __future__ import annotations

from flexlab.cli.common import emit, lab_and_params, parse_numbers


def cmd_export(args) -> int:
    """Write the model (A, B, C, D) and the design (K; Q, R or poles where known)."""
    from flexlab.export import export_design

    params = lab_and_params(args)[1] if args.set and args.lab else None
    if args.set and not args.lab:
        from flexlab.errors import SpecificationError

        raise SpecificationError("--set needs --lab (the parameters of which lab?)")
    gain = (parse_numbers(args.gain, "--gain", example="22.36,-19.51,2.259,0.5514")
            if args.gain else None)
    export, path = export_design(lab=args.lab, params=params, gain=gain, results=args.from_,
                                 format=args.format, out=args.out)
    emit(args, {"file": str(path), **export.to_dict()}, f"wrote {path} ({export.source})")
    return 0


def add_parsers(sub) -> None:
    """Register ``export``."""
    sp = sub.add_parser("export", help="write the model and the design for MATLAB/Octave "
                        "(.m script, .mat) or as JSON")
    sp.add_argument("--lab", help="lab id (see 'flexlab labs'); with --gain or the lab's own "
                    "design")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                    help="override a parameter of the lab's model (repeatable)")
    sp.add_argument("--gain", help="K, comma- or space-separated (default: the lab's own "
                    "design)")
    sp.add_argument("--from", dest="from_", metavar="RESULTS", help="the results.json of a "
                    "flexlab run: its model and design")
    sp.add_argument("--format", choices=("m", "mat", "json"), help="default: from --out's "
                    "extension")
    sp.add_argument("--out", required=True, metavar="FILE", help="the file to write")
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_export)
