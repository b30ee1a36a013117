"""The one place where results become JSON: plain values, and the inf/nan rule.

Results stay typed objects until they are written.  :func:`to_plain` turns a tree of
them (anything with ``to_dict()``, mappings, sequences, arrays) into plain Python
values; :func:`json_ready` applies the JSON rule on top: JSON has no infinities or
NaN, so they are written as the strings ``"inf"``, ``"-inf"`` and ``"nan"``, and a
complex number as ``[real, imag]``.

Examples
--------
>>> import numpy as np
>>> json_ready({"a": np.float64("inf"), "b": np.arange(2), "c": 1 + 2j})
{'a': 'inf', 'b': [0, 1], 'c': [1.0, 2.0]}
>>> dumps({"ok": True, "x": float("nan")})
'{"ok": true, "x": "nan"}'
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dumps", "json_ready", "to_plain"]


def to_plain(obj: Any) -> Any:
    """``obj`` with every typed result replaced by its ``to_dict()``, recursively."""
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict) and not isinstance(obj, type):
        return to_plain(to_dict())
    if isinstance(obj, Mapping):
        return {k: to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    return obj


def json_ready(obj: Any) -> Any:
    """Numbers, arrays and complex values made JSON-safe (inf/nan become strings)."""
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if np.isnan(v):
            return "nan"
        if np.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(obj, (complex, np.complexfloating)):
        return [float(obj.real), float(obj.imag)]
    return obj


def dumps(obj: Any, *, indent: int | None = None) -> str:
    """``obj`` (typed results allowed) as JSON text with the inf/nan rule."""
    return json.dumps(json_ready(to_plain(obj)), indent=indent)
