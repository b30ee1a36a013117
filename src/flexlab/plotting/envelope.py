"""Long traces drawn as a min/max envelope per pixel column, with the mean line on top.

A 60 s record at 1 kHz has 60,000 samples for about 1,300 pixel columns of a printed
panel. Drawing every sample costs time and shows encoder chatter as a solid block of
ink. Here the samples are split into one bin per pixel column; the band from each
bin's minimum to its maximum is filled (lightly) and each bin's mean is drawn as the
line. Every sample lies inside the band of its own column, so nothing that the full
line would show is lost: a spike still reaches its height, chatter reads as a band,
and the signal under the chatter stays visible as the line.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 10_001)
>>> env = envelope(t, np.sin(2 * np.pi * t), columns=100)
>>> env.time.size, bool(np.all(env.low <= env.mean) and np.all(env.mean <= env.high))
(100, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A trace is drawn through :func:`envelope` when it has more than this many samples
#: per pixel column.
SAMPLES_PER_COLUMN = 2.0


@dataclass(frozen=True)
class Envelope:
    """Per-column statistics of a trace.

    Attributes
    ----------
    time : ndarray
        Centre of each column.
    edges : ndarray
        Column boundaries (``time.size + 1`` values).
    low, high, mean : ndarray
        Minimum, maximum and mean of the samples in each column (NaN where a column
        holds no finite sample).
    counts : ndarray
        Number of samples in each column.
    """

    time: np.ndarray
    edges: np.ndarray
    low: np.ndarray
    high: np.ndarray
    mean: np.ndarray
    counts: np.ndarray

    def to_dict(self) -> dict[str, list[float]]:
        """The envelope as lists (for JSON)."""
        return {"time": self.time.tolist(), "low": self.low.tolist(),
                "high": self.high.tolist(), "mean": self.mean.tolist()}


def envelope(time, values, *, columns: int, t_min: float | None = None,
             t_max: float | None = None) -> Envelope:
    """Min, max and mean of ``values`` in ``columns`` equal bins of time.

    Parameters
    ----------
    time : array_like
        Increasing sample times.
    values : array_like
        Samples (same length); NaN samples are ignored.
    columns : int
        Number of bins (the pixel columns of the panel).
    t_min, t_max : float, optional
        Range split into bins (default: the range of ``time``).

    Returns
    -------
    Envelope
    """
    t = np.asarray(time, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"time and values must be 1-D of one length; got {t.shape}, {y.shape}")
    if columns < 1:
        raise ValueError(f"columns must be at least 1; got {columns}")
    lo_t = float(t[0]) if t_min is None else float(t_min)
    hi_t = float(t[-1]) if t_max is None else float(t_max)
    if not hi_t > lo_t:
        hi_t = lo_t + 1.0
    edges = np.linspace(lo_t, hi_t, columns + 1)
    index = np.clip(((t - lo_t) * (columns / (hi_t - lo_t))).astype(np.int64), 0, columns - 1)
    finite = np.isfinite(y)
    index, y = index[finite], y[finite]
    counts = np.bincount(index, minlength=columns)
    sums = np.bincount(index, weights=y, minlength=columns)
    low = np.full(columns, np.inf)
    high = np.full(columns, -np.inf)
    _reduce(low, high, index, y, counts)
    empty = counts == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums / counts
    low[empty] = high[empty] = mean[empty] = np.nan
    centres = 0.5 * (edges[:-1] + edges[1:])
    return Envelope(time=centres, edges=edges, low=low, high=high, mean=mean, counts=counts)


def _reduce(low: np.ndarray, high: np.ndarray, index: np.ndarray, y: np.ndarray,
            counts: np.ndarray) -> None:
    """Column minima and maxima with ``reduceat`` (samples are sorted by time)."""
    if index.size == 0:
        return
    if np.any(np.diff(index) < 0):  # not sorted by time: the slow general path
        np.minimum.at(low, index, y)
        np.maximum.at(high, index, y)
        return
    filled = np.flatnonzero(counts)
    starts = np.concatenate(([0], np.cumsum(counts[filled])[:-1]))
    low[filled] = np.minimum.reduceat(y, starts)
    high[filled] = np.maximum.reduceat(y, starts)


def needs_envelope(n_samples: int, columns: int) -> bool:
    """Whether a trace of ``n_samples`` is drawn as an envelope on ``columns`` columns."""
    return n_samples > SAMPLES_PER_COLUMN * columns
