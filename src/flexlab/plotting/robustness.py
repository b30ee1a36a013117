"""The histogram of one specification's values over a robustness study's twin units."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

PASS_COLOR, FAIL_COLOR, LIMIT_COLOR = "#1f77b4", "#d62728", "#7a0016"


def histogram_edges(values: np.ndarray, limit: float) -> np.ndarray:
    """Bin edges over the spread of ``values``; when the limit lies inside it, one edge
    is on the limit (a bin then holds units on one side of it only).

    Examples
    --------
    >>> e = histogram_edges(np.array([0.1, 0.2, 0.7]), 0.5)
    >>> bool(np.any(np.isclose(e, 0.5))), bool(e[0] <= 0.1 and e[-1] >= 0.7)
    (True, True)
    >>> histogram_edges(np.array([2.0, 2.0]), 10.0).tolist()
    [1.9, 2.1]
    """
    v = np.asarray(values, dtype=float)
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        half = 0.05 * abs(lo) or 0.5
        return np.array([lo - half, lo + half])
    n = min(60, max(10, int(np.sqrt(v.size))))
    if not lo < limit < hi:
        return np.linspace(lo, hi, n + 1)
    width = (hi - lo) / n
    below = int(np.ceil((limit - lo) / width - 1e-9))
    above = int(np.ceil((hi - limit) / width - 1e-9))
    return limit + width * np.arange(-below, above + 1)


def spec_histogram_png(values: np.ndarray, *, limit: float, label: str, unit: str,
                       stopped: int = 0, dpi: int = 100) -> bytes:
    """PNG of a histogram of ``values`` with the limit drawn, the units beyond it in red;
    the infinite values (``stopped`` runs stopped by a safety limit, and e.g. a settling
    time never reached) counted apart, in the title.

    Examples
    --------
    >>> png = spec_histogram_png(np.array([1.0, 2.0, np.inf]), limit=1.5, label="x", unit="s",
    ...                          stopped=1)
    >>> png[:4] == b"\\x89PNG"
    True
    """
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    fig = Figure(figsize=(6.4, 2.9))
    ax = fig.add_subplot()
    if finite.size:
        edges = histogram_edges(finite, limit)
        ok, bad = finite[finite <= limit], finite[finite > limit]
        if ok.size:
            ax.hist(ok, bins=edges, color=PASS_COLOR, alpha=0.85, label=f"pass ({ok.size})")
        if bad.size:
            ax.hist(bad, bins=edges, color=FAIL_COLOR, alpha=0.85,
                    label=f"fail ({int(np.sum(~(v <= limit)))})")
    ax.axvline(limit, color=LIMIT_COLOR, ls="--", lw=1.2, label=f"limit {limit:g} {unit}")
    passing = float(np.mean(v <= limit)) * 100 if v.size else 0.0
    off = v.size - finite.size
    parts = ([f"{stopped} runs stopped"] if stopped else []) + \
        ([f"{off - stopped} {'more ' if stopped else ''}infinite"] if off > stopped else [])
    extra = f"\n{', '.join(parts)} (not drawn)" if parts else ""
    ax.set_title(f"{label}: {passing:.1f} % of {v.size} units pass{extra}", fontsize=10)
    ax.set_xlabel(f"{label} ({unit})")
    ax.set_ylabel("twin units")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.17, top=0.82 if parts else 0.88)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
