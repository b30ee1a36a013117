"""Helpers every command family of the CLI shares: options, parsing, output."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from flexlab.errors import DesignError, FlexlabError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class Parser(argparse.ArgumentParser):
    """argparse with the one-line error style of the rest of the CLI."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def add_common(sp: argparse.ArgumentParser, *, lab_required: bool = True,
               json_flag: bool = True) -> None:
    """``--lab`` (required unless told), ``--set NAME=VALUE`` and ``--json``."""
    if lab_required:
        sp.add_argument("--lab", required=True, help="lab id (see 'flexlab labs')")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                    help="override a parameter (repeatable), e.g. --set Ks=1.2")
    if json_flag:
        sp.add_argument("--json", action="store_true", help="print one JSON object")


def load_lab(lab_id: str):
    """The :class:`~flexlab.labs.base.Lab` of ``lab_id`` (a one-line error if unknown)."""
    from flexlab.labs.registry import load_lab as registry_load

    return registry_load(lab_id)


def lab_and_params(args) -> tuple[Any, Any]:
    """The lab named by ``--lab`` and its nominal parameters with ``--set`` applied."""
    from flexlab.params import parse_assignments

    lab = load_lab(args.lab)
    return lab, lab.parameters(parse_assignments(args.set))


def emit(args, payload: dict, text: str) -> None:
    """Print ``payload`` as one JSON object under ``--json``, else ``text``."""
    if getattr(args, "json", False):
        from flexlab.jsonio import dumps

        sys.stdout.write(dumps(payload) + "\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")


def parse_numbers(text: str, option: str, *, example: str = "400,1000,3,0",
                  error: type[FlexlabError] = DesignError) -> list[float]:
    """Comma-separated numbers of an option (a one-line error names the option)."""
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise error(f"{option} expects comma-separated numbers (e.g. {example}); got "
                    f"{text!r}") from None


def parse_poles(text: str, option: str) -> list[complex]:
    """Comma-separated poles, complex ones written as ``-12+16j``."""
    try:
        return [complex(v.strip().replace(" ", "")) for v in text.split(",") if v.strip()]
    except ValueError:
        raise DesignError(f"{option} expects comma-separated numbers, complex ones as e.g. "
                          f"-12+16j; got {text!r}") from None


def matrix_lines(m) -> str:
    """A matrix as indented rows for the terminal."""
    rows = np.atleast_2d(np.asarray(m, dtype=float))
    return "\n".join("  [" + "  ".join(f"{v:11.5g}" for v in row) + "]" for row in rows)


def poles_inline(poles) -> str:
    """Poles for the terminal, complex ones as ``a +- bj``."""
    out = []
    for p in poles:
        p = complex(p)
        out.append(f"{p.real:.4g}" if abs(p.imag) < 1e-12 else
                   f"{p.real:.4g} {'+' if p.imag > 0 else '-'} {abs(p.imag):.4g}j")
    return ", ".join(out)


def numbers_inline(values, fmt: str = ".5g") -> str:
    """``[a, b, ...]`` contents for the terminal."""
    return ", ".join(format(float(v), fmt) for v in np.ravel(values))
