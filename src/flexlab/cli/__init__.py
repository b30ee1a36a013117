"""The ``flexlab`` command: parse, call the library, present.

Every command accepts ``--help``.  With ``--json`` a command prints one JSON object and
nothing else on stdout.  A user mistake (unknown lab or parameter, missing file, bad
weights) prints one line on stderr and exits with status 2; Ctrl-C exits with status
130 after the motor is set to 0 V.

The package: :mod:`~flexlab.cli.app` (the entry point and the parser),
:mod:`~flexlab.cli.common` (shared helpers), and one module per command family, each
adding its own sub-parsers (:mod:`~flexlab.cli.info`, :mod:`~flexlab.cli.design`,
:mod:`~flexlab.cli.identify`, :mod:`~flexlab.cli.vibration`, :mod:`~flexlab.cli.run`,
:mod:`~flexlab.cli.report`, :mod:`~flexlab.cli.tune`,
:mod:`~flexlab.cli.robustness`).  Nothing outside this package
imports from it.
"""

from flexlab.cli.app import EXIT_INTERRUPTED, EXIT_USAGE, build_parser, main

__all__ = ["EXIT_INTERRUPTED", "EXIT_USAGE", "build_parser", "main"]
