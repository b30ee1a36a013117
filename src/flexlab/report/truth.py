"""The virtual rig's true parameters, kept out of a student's report on request.

A twin knows its own true stiffness, friction and modes; results.json keeps them
(an instructor checks the identification against them), but with ``hide_truth`` the
report must show none of them, nor anything computed from them. Rather than
trusting every section to remember, the report builder is handed a copy of the lab's
results and runs from which every truth-tagged entry is removed (:func:`redact`,
:func:`redact_result`): a section cannot print what it was never given. Report
content can also be tagged ``truth=True`` and is then dropped by the report itself.
:func:`truth_leaks` checks a finished page for the true values.

Truth-tagged entries are the keys in :data:`TRUTH_KEYS` and every key starting with
one of :data:`TRUTH_PREFIXES`, at any depth.

Examples
--------
>>> r = {"rig": {"seed": 0, "true_parameters": {"Ks": 1.2661}},
...      "modes": {"comparison": [{"mode": 1, "twin_clamped_Hz": 3.1}]}}
>>> redact(r)
{'rig': {'seed': 0}, 'modes': {'comparison': [{'mode': 1}]}}
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterator, Mapping
from typing import Any

#: Keys whose whole value is the twin's truth.
TRUTH_KEYS = ("true_parameters", "twin")
#: Key prefixes of values taken from the twin's truth.
TRUTH_PREFIXES = ("true_", "twin_")


def is_truth_key(key: object) -> bool:
    """Whether ``key`` names a truth-tagged entry."""
    return isinstance(key, str) and (key in TRUTH_KEYS or key.startswith(TRUTH_PREFIXES))


def redact(value: Any) -> Any:
    """A deep copy of ``value`` (dicts, lists, tuples) without truth-tagged keys."""
    if isinstance(value, Mapping):
        return {k: redact(v) for k, v in value.items() if not is_truth_key(k)}
    if isinstance(value, list):
        return [redact(v) for v in value]
    if isinstance(value, tuple):
        return tuple(redact(v) for v in value)
    return value


def redact_result(result: Any) -> Any:
    """A lab result whose ``results`` and whose runs' provenance carry no truth.

    ``result`` is a dataclass with ``results`` and ``runs`` (dict of
    :class:`~flexlab.runs.Run`), as every lab's ``LabResult`` (whose redacted results
    become its ``recorded`` ones); other fields are kept.
    """
    from flexlab.runs import Run

    runs = {name: Run(run.time, run.signals, redact(run.meta))
            for name, run in getattr(result, "runs", {}).items()}
    names = {f.name for f in dataclasses.fields(result)}
    key = "recorded" if "recorded" in names else "results"  # a LabResult: its recorded results
    return dataclasses.replace(result, **{key: redact(result.results)}, runs=runs)


def truth_values(results: Mapping[str, Any]) -> list[tuple[str, float]]:
    """Every number under a truth-tagged key of ``results``: (path, value)."""
    out: list[tuple[str, float]] = []

    def walk(value: Any, path: str, inside: bool) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(v, f"{path}.{k}" if path else str(k), inside or is_truth_key(k))
        elif isinstance(value, (list, tuple)):
            for i, v in enumerate(value):
                walk(v, f"{path}[{i}]", inside)
        elif inside and isinstance(value, (int, float)) and not isinstance(value, bool):
            if math.isfinite(value):
                out.append((path, float(value)))

    walk(results, "", False)
    return out


def _numbers(text: str) -> Iterator[float]:
    for m in re.finditer(r"(?<![\w.])[-−]?\d+\.\d+(?:[eE][-+]?\d+)?", text):
        yield float(m.group(0).replace("−", "-"))


def _disclosed(value: float, shown: float) -> bool:
    """Whether ``shown`` prints ``value`` to its own precision (at least 3 digits)."""
    text = f"{shown!r}".lstrip("-").split("e")[0]
    digits = len(text.replace(".", "").lstrip("0"))
    if digits < 3 or value == 0:
        return False
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(shown - value) <= 0.5 * 10.0 ** (-decimals) * (1 + 1e-9)


def truth_leaks(html_text: str, results: Mapping[str, Any], *, ignore: Mapping[str, Any] = ()
                ) -> list[str]:
    """True values of ``results`` that ``html_text`` prints (to 3 or more digits).

    A true value that equals a value the student is allowed to see (``ignore``: e.g.
    the nominal catalog parameters, which a twin shares for the gear ratio) is not a
    leak.

    Returns
    -------
    list of str
        ``"rig.true_parameters.Ks = 1.26608 shown as 1.2661"`` for each leak.
    """
    visible = [float(v) for _, v in truth_values({"true_": ignore})] if ignore else []
    numbers = [n for n in _numbers(re.sub(r"<[^>]+>", " ", html_text)) if n != 0]
    leaks = []
    for path, value in truth_values(results):
        if any(math.isclose(value, v, rel_tol=1e-9, abs_tol=1e-15) for v in visible):
            continue
        for shown in numbers:
            if _disclosed(abs(value), abs(shown)) and (shown < 0) == (value < 0):
                leaks.append(f"{path} = {value:.6g} shown as {shown!r}")
                break
    return leaks
