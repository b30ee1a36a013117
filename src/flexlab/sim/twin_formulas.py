"""Formulas a Python twin and its compiled kernel evaluate alike, as plain Python.

The virtual rigs of :mod:`flexlab.rigs` call these functions as they stand; the
compiled twins of :mod:`flexlab.sim` compile them with :func:`flexlab.sim.jit.jit`
where they use them.  One text of each formula keeps both paths operation for
operation the same.

Examples
--------
>>> smooth_ramp(2.0, 1.0), smooth_ramp(0.0, 1.0)
((1.0, 0.0), (0.0, 0.0))
>>> spring_pair_torque(300.0, 300.0, 0.05, 0.04, 0.03, 0.0)
0.0
"""

from __future__ import annotations

import math

__all__ = ["smooth_ramp", "spring_pair_torque"]


def smooth_ramp(t: float, duration: float) -> tuple[float, float]:
    """Smooth 0 -> 1 ramp ``(1 - cos(pi t / T)) / 2`` and its time derivative.

    Parameters
    ----------
    t : float
        Time since the ramp's start (s).
    duration : float
        Length ``T`` of the ramp (s); 0 or less is a step at the start.

    Returns
    -------
    tuple of float
        The ramp's value and its rate (1/s).
    """
    if duration <= 0.0 or t >= duration:
        return 1.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0
    arg = math.pi * t / duration
    return 0.5 * (1.0 - math.cos(arg)), 0.5 * math.pi / duration * math.sin(arg)


def spring_pair_torque(k1: float, k2: float, r: float, d: float, l0: float,
                       alpha: float) -> float:
    """Torque of two preloaded extension springs on the arm at deflection ``alpha``.

    Parameters
    ----------
    k1, k2 : float
        Spring constants (N/m) of the springs anchored at ``(r, +d)`` and ``(r, -d)``.
    r, d, l0 : float
        Attachment radius on the arm, lateral anchor distance and free length (m).
    alpha : float
        Deflection of the arm (rad).

    Returns
    -------
    float
        The restoring torque ``-dV/dalpha`` (N*m); a slack spring adds nothing.
    """
    ca, sa = math.cos(alpha), math.sin(alpha)
    tau = 0.0
    for k, side in ((k1, 1.0), (k2, -1.0)):
        dx, dy = r * ca - r, r * sa - side * d
        length = math.hypot(dx, dy)
        stretch = length - l0
        if stretch > 0.0:
            # dV/dalpha = k stretch dl/dalpha, dl/dalpha = (dx, dy) . r(-sin, cos) / l
            tau -= k * stretch * (dx * (-r * sa) + dy * (r * ca)) / length
    return tau
