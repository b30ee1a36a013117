"""Helpers every command family of the CLI shares: options, parsing, output."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexlab.errors import DesignError, FlexlabError, SpecificationError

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


def add_command_group(sub, name: str, *, help: str, dest: str = "method",
                      metavar: str = "METHOD"):
    """A command ``name`` whose own subcommand (stored in ``dest``) is required.

    Returns the group's subparsers, to add the subcommands to.
    """
    sp = sub.add_parser(name, help=help)
    group = sp.add_subparsers(dest=dest, metavar=metavar, parser_class=Parser)
    group.required = True
    return group


def load_lab(lab_id: str):
    """The :class:`~flexlab.labs.base.Lab` of ``lab_id`` (a one-line error if unknown)."""
    from flexlab.labs.registry import load_lab as registry_load

    return registry_load(lab_id)


def lab_and_params(args) -> tuple[Any, Any]:
    """The lab named by ``--lab`` and its nominal parameters with ``--set`` applied."""
    from flexlab.params import parse_assignments

    lab = load_lab(args.lab)
    return lab, lab.parameters(parse_assignments(args.set))


def lab_model(args) -> tuple[Any, Any, Any]:
    """:func:`lab_and_params` and the lab's linear model on those parameters."""
    lab, params = lab_and_params(args)
    return lab, params, lab.linear_model(params)


def lab_payload(lab, params, entries: Mapping[str, Any]) -> dict[str, Any]:
    """A command's JSON payload: the lab, its parameters, then ``entries``."""
    return {"lab": lab.id, "parameters": params.as_dict(), **entries}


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


def named_matrices(matrices: Mapping[str, Any]) -> str:
    """``NAME =`` and the matrix's rows (:func:`matrix_lines`), one matrix after another."""
    return "\n".join(f"{name} =\n{matrix_lines(m)}" for name, m in matrices.items())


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


#: Options whose value is a list of numbers (complex allowed): their values may start with
#: a minus sign and may be split over several words (``--poles -12+16j -12-16j -30 -40``).
LIST_OPTIONS = ("--poles", "--extra-poles", "--gain", "--q", "--r", "--lqi-q", "--lqi-r")

_NUMBERS = re.compile(r"^[-+]?[0-9.]+([eE][-+]?[0-9]+)?([-+][0-9.]*([eE][-+]?[0-9]+)?j|j)?"
                      r"(,([-+]?[0-9.]+([eE][-+]?[0-9]+)?([-+][0-9.]*([eE][-+]?[0-9]+)?j|j)?)?)*"
                      r",?$")


def join_number_lists(argv: Sequence[str], options: Sequence[str] = LIST_OPTIONS) -> list[str]:
    """``argv`` with each list option's values joined into one ``--option=a,b,...`` word.

    argparse reads ``-30,-40`` as an unknown option, so ``--extra-poles -30,-40`` would
    fail; the words after a list option that are numbers (or comma lists of numbers,
    complex ones as ``-12+16j``) become its value.

    Examples
    --------
    >>> join_number_lists(["design", "place", "--poles", "-12+16j", "-12-16j", "-30,-40"])
    ['design', 'place', '--poles=-12+16j,-12-16j,-30,-40']
    >>> join_number_lists(["--extra-poles", "-30,-40", "--json"])
    ['--extra-poles=-30,-40', '--json']
    """
    out: list[str] = []
    words = list(argv)
    i = 0
    while i < len(words):
        word = words[i]
        if word in options:
            values = []
            while i + 1 < len(words) and _NUMBERS.match(words[i + 1]):
                values.append(words[i + 1].strip(","))
                i += 1
            out.append(f"{word}={','.join(values)}" if values else word)
        else:
            out.append(word)
        i += 1
    return out


def plot_path(text: str) -> Path:
    """The file ``--plot FILE`` writes: its format from the extension, its folder existing.

    Raises
    ------
    SpecificationError
        For an extension matplotlib does not write here or a folder that does not exist.
    """
    path = Path(text)
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in PLOT_FORMATS:
        raise SpecificationError(f"--plot {text}: give a file ending in "
                                 f"{', '.join('.' + f for f in PLOT_FORMATS)} (the format "
                                 "follows the extension)")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise SpecificationError(f"--plot {text}: the folder {folder} does not exist")
    return path


#: The figure formats ``--plot`` writes (by the file's extension).
PLOT_FORMATS = ("png", "svg", "pdf")


# --- a real bench: a scripted bench's responders, and what a cut run kept ----------------------
def add_bench_options(sp: argparse.ArgumentParser, *, what: str) -> None:
    """``--yes`` and ``--responder`` (the person at a real bench, or a script of one)."""
    sp.add_argument("--yes", action="store_true", help="answer the prompts by themselves (an "
                    f"unattended {what}: a scripted bench); without it standard input must be "
                    "a terminal, where a person presses Enter before each stage")
    sp.add_argument("--responder", action="append", default=[], metavar="MODULE:FUNCTION",
                    help="a scripted bench's hook, called with every step a person is asked "
                    "(flexlab.bench.prompt.Step: key, text, data); it may act on the bench "
                    "and return a measured value (repeatable)")


def load_responders(specs: Sequence[str]) -> list:
    """The callables named ``MODULE:FUNCTION`` (``--responder``), imported now.

    Raises
    ------
    SpecificationError
        For a malformed name, a module that does not import or a name that is not a
        callable in it (one line each).
    """
    import importlib

    out = []
    for spec in specs:
        module, sep, name = spec.partition(":")
        if not (sep and module and name):
            raise SpecificationError(f"--responder {spec}: give MODULE:FUNCTION, e.g. "
                                     "mybench:respond")
        try:
            found = importlib.import_module(module)
        except Exception as exc:  # anything the module raises while importing
            raise SpecificationError(f"--responder {spec}: cannot import {module}: "
                                     f"{type(exc).__name__}: {exc}") from None
        fn = getattr(found, name, None)
        if not callable(fn):
            raise SpecificationError(f"--responder {spec}: {module} has no callable {name!r}")
        out.append(fn)
    return out


def kept_in(folder) -> str:
    """What an output folder holds after a run that did not finish, for the one-line message.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> from flexlab.report.outputs import OutputFolder
    >>> from flexlab.runs import Run
    >>> folder = OutputFolder(pathlib.Path(tempfile.mkdtemp()) / "out", notify=print)
    >>> with folder:
    ...     _ = folder.stage_written("free_oscillation", Run(np.arange(20) * 1e-3,
    ...                                                      {"theta": np.zeros(20)}))
    >>> kept_in(folder).split(" in ")[0]
    'kept 1 stage (free_oscillation)'
    >>> kept_in(OutputFolder(pathlib.Path(tempfile.mkdtemp()) / "none"))
    'nothing was written'
    """
    stages, cut = folder.stages, folder.stage_cut
    if not stages and cut is None:
        return "nothing was written"
    what = []
    if stages:
        what.append(f"{len(stages)} stage{'' if len(stages) == 1 else 's'} "
                    f"({', '.join(stages)})")
    if cut is not None:
        what.append(f"the {cut['samples']} samples of the stage {cut['stage']!r} cut at "
                    f"{cut['recorded_s']:.3f} s ({cut['files'][0]})")
    return f"kept {' and '.join(what)} in {folder.given}, with a results.json that says so"
