"""The histogram of one specification's values over a robustness study's twin units."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure


def spec_histogram_png(values: np.ndarray, *, limit: float, label: str, unit: str,
                       dpi: int = 100) -> bytes:
    """PNG of a histogram of ``values`` with the limit drawn; stopped runs (inf) counted apart.

    Examples
    --------
    >>> png = spec_histogram_png(np.array([1.0, 2.0, np.inf]), limit=1.5, label="x", unit="s")
    >>> png[:4] == b"\\x89PNG"
    True
    """
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    fig = Figure(figsize=(6.4, 2.9))
    ax = fig.add_subplot()
    if finite.size:
        ax.hist(finite, bins=min(60, max(10, int(np.sqrt(finite.size)))), color="#1f77b4",
                alpha=0.85)
    ax.axvline(limit, color="#b00020", ls="--", lw=1.2, label=f"limit {limit:g} {unit}")
    ok = float(np.mean(v <= limit)) * 100 if v.size else 0.0
    extra = f", {v.size - finite.size} runs stopped" if finite.size < v.size else ""
    ax.set_title(f"{label}: {ok:.1f} % of {v.size} units pass{extra}", fontsize=10)
    ax.set_xlabel(f"{label} ({unit})")
    ax.set_ylabel("units")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.17, top=0.88)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
