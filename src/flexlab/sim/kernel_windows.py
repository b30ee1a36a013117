"""The metric windows as every kernel of the closed-loop engine accumulates them.

A run's samples fall into windows, one per measured step (``win[k]``, -1 between them).
While a window is open a kernel carries its metrics as one tuple ``m``: the last
sample outside the band (-1 for none), the error there and one sample later, the
largest signed excursion past the target, the largest ``|deflection|`` and
``|demand|``, and the sum of the tail.  The window's targets ``tg`` are its final
value, absolute band, step sign and first tail sample.  These helpers are compiled into
the kernels of :mod:`flexlab.sim.kernels` and :mod:`flexlab.sim.kernels42` (inlined, so
each kernel runs the same operations as if they were written out in it).

Examples
--------
>>> fresh_metrics()
(-1, 0.0, 0.0, -inf, 0.0, 0.0, 0.0)
"""

from __future__ import annotations

import numpy as np

from flexlab.sim.jit import jit

__all__ = ["fresh_metrics", "next_window", "store_window", "window_sample", "window_targets"]


@jit(inline=True)
def fresh_metrics():  # pragma: no cover - compiled
    """The metrics of a window before its first sample."""
    return -1, 0.0, 0.0, -np.inf, 0.0, 0.0, 0.0


@jit(inline=True)
def store_window(Out, w, pl, g, m):  # pragma: no cover - compiled
    """Window ``w``'s metrics ``m`` of run ``(pl, g)`` into the engine's outputs ``Out``
    (:class:`~flexlab.sim.kernels.EngineOutputs`, or its first seven arrays as a tuple)."""
    Out[0][w, pl, g] = m[0]
    Out[1][w, pl, g] = m[1]
    Out[2][w, pl, g] = m[2]
    Out[3][w, pl, g] = m[3]
    Out[4][w, pl, g] = m[4]
    Out[5][w, pl, g] = m[5]
    Out[6][w, pl, g] = m[6]


@jit(inline=True)
def window_targets(Wn, w, tg):  # pragma: no cover - compiled
    """Window ``w``'s final value, absolute band, step sign and tail start (``tg`` when
    ``w`` is no window)."""
    if w < 0:
        return tg
    return Wn.final[w], Wn.band_abs[w], 1.0 if Wn.size[w] > 0 else -1.0, Wn.tail[w]


@jit(inline=True)
def next_window(Out, Wn, cw, w, pl, g, m, tg):  # pragma: no cover - compiled
    """Close window ``cw`` (stored if it is one) and open ``w``: its fresh metrics and
    its targets."""
    if cw >= 0:
        store_window(Out, cw, pl, g, m)
    return fresh_metrics(), window_targets(Wn, w, tg)


@jit(inline=True)
def window_sample(m, tg, k, r0, rd, u):  # pragma: no cover - compiled
    """The metrics ``m`` after sample ``k``: the measured reading ``r0``, the deflection's
    magnitude ``rd`` (0 without one) and the demand ``u``."""
    m_last, m_e0, m_e1, m_over, m_defl, m_volt, m_tail = m
    fin, lim, sgn, t0w = tg
    err = r0 - fin
    aerr = abs(err)
    if aerr > lim:
        m_last = k
        m_e0 = aerr
    elif m_last == k - 1:
        m_e1 = aerr
    m_over = max(m_over, sgn * err)
    m_defl = max(m_defl, rd)
    m_volt = max(m_volt, abs(u))
    if k >= t0w:
        m_tail += r0
    return m_last, m_e0, m_e1, m_over, m_defl, m_volt, m_tail
