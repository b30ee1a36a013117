"""Checks of a command's options before it does any work: seeds and files to be written.

Each check raises a :class:`~flexlab.errors.FlexlabError` with one line that names the
option, what was given and what is accepted; the CLI prints it and exits with status 2.
The output folder of a lab run is checked by
:meth:`flexlab.report.outputs.OutputFolder.check`; parameter values by
:class:`flexlab.params.core.ParameterSet`.
"""

from __future__ import annotations

import operator
import os
from collections.abc import Sequence
from pathlib import Path

from flexlab.errors import OutputError, ParameterError
from flexlab.fileio import writable_folder

__all__ = ["MAX_SEED", "check_new_file", "check_seed"]

#: Largest seed accepted (numpy's generators take any non-negative integer; this keeps
#: seeds what a person types and what every file format stores exactly).
MAX_SEED = 2**63 - 1


def check_seed(seed, *, option: str = "--seed") -> int:
    """A seed as a non-negative whole number, or a :class:`ParameterError`.

    Examples
    --------
    >>> check_seed(7)
    7
    >>> check_seed(-1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexlab.errors.ParameterError: --seed must be a whole number from 0 to ...; got -1
    """
    try:
        value = operator.index(seed)
    except TypeError:
        raise ParameterError(f"{option} must be a whole number from 0 to {MAX_SEED}; got "
                             f"{seed!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise ParameterError(f"{option} must be a whole number from 0 to {MAX_SEED}; got {value}")
    return value


def check_new_file(path: str | os.PathLike, *, option: str,
                   suffixes: Sequence[str] | None = None) -> Path:
    """Refuse a file that cannot be written: a missing or read-only folder, a folder name.

    The folder is never created (a mistyped path must not silently grow a tree).

    Parameters
    ----------
    path : path-like
        The file to be written (created or appended to).
    option : str
        The option that named it, for the message (``--plot``).
    suffixes : sequence of str, optional
        Accepted file name endings (``(".png",)``).

    Returns
    -------
    Path

    Raises
    ------
    OutputError

    Examples
    --------
    >>> check_new_file("/no/such/folder/modes.png", option="--plot")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexlab.errors.OutputError: --plot ...: the folder /no/such/folder does not exist; ...
    """
    p = Path(path)
    if str(path).strip() == "":
        raise OutputError(f"{option} is empty; give a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputError(f"{option} {p}: expected a {' or '.join(suffixes)} file name")
    if p.is_dir():
        raise OutputError(f"{option} {p} is a folder; give a file name inside it")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise OutputError(f"{option} {p}: the folder {folder} {what}; create it first or "
                          "choose another path")
    problem = writable_folder(folder)
    if problem:
        raise OutputError(f"{option} {p}: the folder {folder} {problem}; choose another path")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{option} {p} is read-only; choose another path")
    return p
