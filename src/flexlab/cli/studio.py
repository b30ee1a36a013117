"""``flexlab studio``: the live tuning page of a lab in the browser."""

from __future__ import annotations

import sys
from pathlib import Path

from flexlab.cli.common import add_common, lab_and_params
from flexlab.errors import DataError, DesignError, ParameterError


def _check_log(path: str, columns: list[str]) -> None:
    """Refuse a ``--log`` file that is another kind of log (before serving anything)."""
    p = Path(path)
    if p.is_dir():
        raise DataError(f"--log {path} is a folder; give a CSV file")
    if p.exists():
        with open(p, encoding="utf-8") as f:
            header = f.readline().strip()
        if header and header != ",".join(columns):
            raise DataError(f"tuning log {path} has the columns {header!r}, not "
                            f"{','.join(columns)!r}; give another --log file for this lab")


def cmd_studio(args) -> int:
    """Serve the studio of ``--lab`` on a local port until Ctrl-C."""
    if not 0 <= args.port <= 65535:
        raise ParameterError(f"--port must be between 0 and 65535; got {args.port}")
    lab, params = lab_and_params(args)
    if lab.design_space is None:
        raise DesignError(f"{lab.id} has no design space for the studio")
    from flexlab.interactive import page  # noqa: F401  (a missing extra: one line, exit 2)
    from flexlab.interactive.server import serve
    from flexlab.interactive.session import TuningSession

    probe = TuningSession(lab, params=params, band=False)  # the starting design is valid
    if args.log:
        _check_log(args.log, list(probe.log[0]))

    def ready(url: str) -> None:
        print(f"flexlab studio: {lab.id} at {url} (Ctrl-C to stop)", flush=True)

    serve(lab, port=args.port, open_browser=not args.no_browser, params=params,
          log_path=args.log, ready=ready)
    print("flexlab studio: stopped", file=sys.stderr)
    return 0


def add_parsers(sub) -> None:
    """Register ``studio``."""
    sp = sub.add_parser("studio", help="live tuning page of a lab in the browser (needs the "
                        "'studio' extra)")
    add_common(sp, json_flag=False)
    sp.add_argument("--port", type=int, default=0, help="local port (default: a free one)")
    sp.add_argument("--no-browser", action="store_true", help="do not open a browser tab")
    sp.add_argument("--log", metavar="FILE", help="also append every design tried to this CSV "
                    "tuning log (the format of 'design lqr --log')")
    sp.set_defaults(func=cmd_studio)
