"""The entry point of the ``flexlab`` command and its parser."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from flexlab import __version__
from flexlab.cli import (
    design,
    export,
    identify,
    info,
    report,
    rig,
    robustness,
    run,
    studio,
    tune,
    vibration,
)
from flexlab.cli.common import EXIT_INTERRUPTED, EXIT_USAGE, Parser, join_number_lists
from flexlab.errors import FlexlabError

__all__ = ["EXIT_INTERRUPTED", "EXIT_USAGE", "build_parser", "main"]

#: The command families, in the order ``flexlab --help`` lists them.
FAMILIES = (info, design, identify, vibration, run, report, rig, tune, robustness, export, studio)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flexlab`` command."""
    p = Parser(prog="flexlab", description="Flexible-structure servo labs: model, identify, "
               "design, simulate, run on a virtual or real rig, report.")
    p.add_argument("--version", action="version", version=f"flexlab {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for family in FAMILIES:
        family.add_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexlab`` command; returns the exit status.

    A closed stdout ends the command quietly and warnings print as one line
    (:func:`flexlab.console.run_guarded`).
    """
    from flexlab.console import run_guarded

    return run_guarded(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(join_number_lists(sys.argv[1:] if argv is None else argv))
    try:
        return args.func(args)
    except FlexlabError as exc:
        print(f"flexlab: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # the commands that write say themselves what they kept
        from flexlab.rigs.interrupts import interruption

        print(f"flexlab: {interruption(exc)}", file=sys.stderr)
        return getattr(exc, "exit_code", EXIT_INTERRUPTED)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
