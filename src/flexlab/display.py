"""Results as people read them in a REPL: short ``repr`` texts and pandas frames.

:func:`short_repr` gives the one-line ``repr`` of the result classes (a few named
values, small arrays in full, large ones by their shape), so that ``design`` at the
prompt shows the gain and the poles rather than pages of matrices.  :func:`frame`
turns columns into a ``pandas.DataFrame`` for the ``to_frame()`` methods; pandas is
optional and imported only there.

Examples
--------
>>> import numpy as np
>>> short_value(np.array([1.0, -2.5, 1e-9]))
'[1, -2.5, 1e-09]'
>>> short_value(np.eye(4))
'<4x4 array>'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from flexlab.errors import MissingDependencyError

__all__ = ["frame", "require_pandas", "short_repr", "short_value"]

#: Arrays with at most this many elements are shown in full.
MAX_SHOWN = 6


def _number(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    c = complex(v)
    if c.imag == 0:
        return f"{c.real:.4g}"
    return f"{c.real:.4g}{c.imag:+.4g}j"


def short_value(value: Any) -> str:
    """A short text for one value: numbers to 4 digits, small arrays in full, others by size.

    Examples
    --------
    >>> short_value((-12+16j))
    '-12+16j'
    >>> short_value(("theta", "alpha"))
    '(theta, alpha)'
    >>> short_value(np.zeros(5000))
    '<5000 array>'
    """
    if value is None or isinstance(value, str):
        return repr(value)
    if isinstance(value, (bool, int, float, complex, np.number, np.bool_)):
        return _number(value)
    if isinstance(value, Mapping):
        return f"{{{len(value)} keys}}"
    if isinstance(value, (tuple, list)) and all(isinstance(v, str) for v in value):
        names = list(value) if len(value) <= MAX_SHOWN else [*value[:3], "...", value[-1]]
        return f"({', '.join(names)})"
    if isinstance(value, (np.ndarray, tuple, list)):
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged
            return f"<{len(value)} items>"
        if arr.dtype.kind in "biufc":
            if arr.size <= MAX_SHOWN:
                return "[" + ", ".join(_number(v) for v in arr.ravel()) + "]"
            return f"<{'x'.join(str(d) for d in arr.shape)} array>"
        return f"<{len(value)} items>"
    return f"<{type(value).__name__}>"


def short_repr(obj: Any, **fields: Any) -> str:
    """``ClassName(name=value, ...)`` with each value through :func:`short_value`.

    Examples
    --------
    >>> class Fit:
    ...     pass
    >>> short_repr(Fit(), wn_rad_s=31.4159, K=np.array([[1.0, 2.0]]))
    'Fit(wn_rad_s=31.42, K=[1, 2])'
    """
    inner = ", ".join(f"{k}={short_value(v)}" for k, v in fields.items())
    return f"{type(obj).__name__}({inner})"


def require_pandas():
    """Import pandas, or raise :class:`MissingDependencyError` with the install line."""
    try:
        import pandas
    except ImportError:
        raise MissingDependencyError("to_frame() needs pandas: pip install pandas (or "
                                     "pip install \"flexlab[pandas]\")") from None
    return pandas


def frame(columns: Mapping[str, Sequence[Any]], *, index: str | None = None):
    """A ``pandas.DataFrame`` of equal-length columns, ``index`` naming the index column.

    Raises
    ------
    MissingDependencyError
        When pandas is not installed.

    Examples
    --------
    >>> df = frame({"time_s": [0.0, 0.1], "theta_rad": [0.0, 0.5]}, index="time_s")
    >>> df.index.name, list(df.columns)
    ('time_s', ['theta_rad'])
    """
    pd = require_pandas()
    df = pd.DataFrame({k: list(v) if not isinstance(v, np.ndarray) else v
                       for k, v in columns.items()})
    return df.set_index(index) if index is not None else df
