"""Euler-Bernoulli clamped-free (cantilever) beam: roots, mode shapes, frequencies, integrals.

A uniform beam of length ``L``, flexural rigidity ``EI`` (N*m^2) and mass per unit
length ``rho`` (kg/m), clamped at ``x = 0`` and free at ``x = L``, vibrates in the
modes (lab 003, eqs. 1.20-1.26)

.. math::

    \\phi_i(x) = \\cosh\\beta_i x - \\cos\\beta_i x
                 - \\sigma_i (\\sinh\\beta_i x - \\sin\\beta_i x),
    \\qquad
    \\sigma_i = \\frac{\\sinh\\beta_i L - \\sin\\beta_i L}{\\cosh\\beta_i L + \\cos\\beta_i L},

where ``beta_i L`` are the roots of ``cos(beta L) cosh(beta L) = -1`` (1.8751, 4.6941,
7.8548, ...), and the natural frequencies are
``omega_i = (beta_i L)^2 sqrt(EI / (rho L^4))``.

With this (classical) scaling, ``int_0^L phi_i^2 dx = L``, ``|phi_i(L)| = 2`` and
``phi_i''(0) = 2 beta_i^2``.  The shapes are evaluated in a form that does not lose
precision for high modes: the growing exponential is only ever multiplied by
``exp(beta (x - L)) <= 1``, so no large ``cosh`` and ``sinh`` cancel.

Integrals are computed numerically by Gauss-Legendre quadrature, so the same code
serves any number of modes and any shape to project (for example the static
deflection under a point load, which has a kink in its third derivative).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.optimize import brentq

__all__ = [
    "ModalIntegrals",
    "clamped_free_roots",
    "flexural_rigidity_for_first_mode",
    "gauss_legendre",
    "modal_integrals",
    "mode_shape",
    "mode_shape_eq125",
    "mode_shapes",
    "natural_frequencies",
    "node_positions",
    "normalized_shape",
    "project_onto_modes",
    "sigma",
    "static_point_load_deflection",
    "zero_crossings",
]


def _check_count(n_modes: int) -> int:
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f"the number of modes must be a positive integer; got {n_modes!r}")
    return int(n_modes)


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number; got {value!r}")
    return value


def clamped_free_roots(n_modes: int) -> np.ndarray:
    """Roots ``beta_i L`` of the clamped-free frequency equation ``cos z cosh z = -1``.

    The equation is solved as ``cos z + 1/cosh z = 0`` (same roots, no overflow) by
    Brent's method; the ``k``-th root lies in ``[(k - 1) pi, k pi]``, around
    ``(2k - 1) pi / 2``, where the left-hand side changes sign exactly once.

    Parameters
    ----------
    n_modes : int
        Number of roots wanted.

    Returns
    -------
    numpy.ndarray
        ``beta_i L`` for ``i = 1 .. n_modes`` (dimensionless), increasing.

    Examples
    --------
    >>> clamped_free_roots(3).round(4)
    array([1.8751, 4.6941, 7.8548])
    """
    return np.array(_roots(_check_count(n_modes)))


@lru_cache(maxsize=32)
def _roots(n: int) -> tuple[float, ...]:
    def g(z: float) -> float:
        e = math.exp(-z)
        return math.cos(z) + 2.0 * e / (1.0 + e * e)  # cos z + 1/cosh z

    return tuple(brentq(g, (k - 1) * math.pi, k * math.pi, xtol=1e-15)
                 for k in range(1, n + 1))


def sigma(beta_l: float) -> float:
    """Mode-shape coefficient ``(sinh bL - sin bL) / (cosh bL + cos bL)`` (stable form)."""
    b = float(beta_l)
    e1, e2 = math.exp(-b), math.exp(-2.0 * b)
    return (1.0 - e2 - 2.0 * math.sin(b) * e1) / (1.0 + e2 + 2.0 * math.cos(b) * e1)


def mode_shape(x: float | np.ndarray, beta_l: float, length: float = 1.0,
               derivative: int = 0) -> np.ndarray:
    """A clamped-free mode shape, or one of its derivatives with respect to ``x``.

    Parameters
    ----------
    x : float or array_like
        Positions along the beam, ``0 <= x <= length`` (m).
    beta_l : float
        The mode's root ``beta L`` (from :func:`clamped_free_roots`).
    length : float
        Beam length ``L`` (m).
    derivative : int
        Order ``k >= 0`` of the derivative ``d^k phi / dx^k`` (units 1/m^k).

    Returns
    -------
    numpy.ndarray
        ``phi^(k)(x)``, same shape as ``x``; ``phi(L) = +/- 2``.

    Notes
    -----
    With ``z = beta x``, ``B = beta L`` and ``D = 1 + e^{-2B} + 2 cos B e^{-B}``,

    ``cosh z - sigma sinh z = A e^{z - B} + (1 + sigma)/2 e^{-z}``, ``A = (e^{-B} + cos B +
    sin B) / D``, so the ``k``-th derivative is
    ``beta^k [A e^{z-B} + (-1)^k (1+sigma)/2 e^{-z} - cos(z + k pi/2) + sigma sin(z + k pi/2)]``.
    """
    if isinstance(derivative, bool) or not isinstance(derivative, (int, np.integer)) \
            or derivative < 0:
        raise ValueError(f"derivative must be a non-negative integer; got {derivative!r}")
    length = _check_positive("length", length)
    b = float(beta_l)
    beta = b / length
    z = beta * np.asarray(x, dtype=float)
    e1, e2 = math.exp(-b), math.exp(-2.0 * b)
    den = 1.0 + e2 + 2.0 * math.cos(b) * e1
    s = (1.0 - e2 - 2.0 * math.sin(b) * e1) / den
    a_grow = (e1 + math.cos(b) + math.sin(b)) / den
    k = int(derivative)
    shift = k * math.pi / 2.0
    value = (a_grow * np.exp(z - b) + (-1.0) ** k * 0.5 * (1.0 + s) * np.exp(-z)
             - np.cos(z + shift) + s * np.sin(z + shift))
    return beta**k * value


def mode_shape_eq125(x: float | np.ndarray, beta_l: float, length: float = 1.0) -> np.ndarray:
    """Lab 003 eq. 1.25 as printed: ``[cosh bx - cos bx] + r [sin bx - sinh bx]``.

    ``r = (cos bL + cosh bL) / (sin bL + sinh bL)``.  On a root of the frequency equation
    it equals :func:`mode_shape` (the two forms of the coefficient agree there); for any
    other ``beta L`` -- one found from a *measured* frequency, as the lab asks for its
    experimental shapes -- it is the lab's own expression.  Fine for the first few modes.

    Examples
    --------
    >>> root = float(clamped_free_roots(2)[1])
    >>> bool(np.allclose(mode_shape_eq125([0.3, 0.8], root), mode_shape([0.3, 0.8], root)))
    True
    """
    length = _check_positive("length", length)
    b = float(beta_l)
    z = b / length * np.asarray(x, dtype=float)
    r = (math.cos(b) + math.cosh(b)) / (math.sin(b) + math.sinh(b))
    return (np.cosh(z) - np.cos(z)) + r * (np.sin(z) - np.sinh(z))


def zero_crossings(x: np.ndarray, y: np.ndarray, start: float = 0.05) -> tuple[float, ...]:
    """Where a sampled shape ``y(x)`` changes sign beyond ``x >= start``, by linear interpolation.

    Examples
    --------
    >>> xs = np.linspace(0, 1, 101)
    >>> [round(v, 3) for v in zero_crossings(xs, np.cos(np.pi * xs))]
    [0.5]
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = x >= start
    x, y = x[keep], y[keep]
    i = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    return tuple(float(x[j] - y[j] * (x[j + 1] - x[j]) / (y[j + 1] - y[j])) for j in i)


def normalized_shape(y: np.ndarray) -> np.ndarray:
    """A shape scaled to a largest magnitude of 1, with its last (tip) value positive."""
    y = np.asarray(y, dtype=float)
    y = y / np.max(np.abs(y))
    return -y if y[-1] < 0 else y


def mode_shapes(x: float | np.ndarray, n_modes: int, length: float = 1.0,
                derivative: int = 0) -> np.ndarray:
    """The first ``n_modes`` shapes (or a derivative of them) at positions ``x``.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_modes,) + shape(x)``; row ``i`` is mode ``i + 1``.
    """
    roots = clamped_free_roots(n_modes)
    return np.array([mode_shape(x, r, length, derivative) for r in roots])


def natural_frequencies(n_modes: int, flexural_rigidity: float, mass_per_length: float,
                        length: float) -> np.ndarray:
    """Clamped-free natural frequencies ``omega_i = (beta_i L)^2 sqrt(EI / (rho L^4))``.

    Parameters
    ----------
    n_modes : int
        Number of modes.
    flexural_rigidity : float
        ``EI`` (N*m^2).
    mass_per_length : float
        ``rho`` (kg/m), the beam mass divided by its length.
    length : float
        ``L`` (m).

    Returns
    -------
    numpy.ndarray
        ``omega_i`` in rad/s.

    Examples
    --------
    >>> w = natural_frequencies(2, 1.0, 1.0, 1.0)
    >>> round(float(w[1] / w[0]), 3)
    6.267
    """
    ei = _check_positive("flexural rigidity EI", flexural_rigidity)
    rho = _check_positive("mass per length", mass_per_length)
    L = _check_positive("length", length)
    return clamped_free_roots(n_modes) ** 2 * math.sqrt(ei / (rho * L**4))


def flexural_rigidity_for_first_mode(omega_1: float, mass_per_length: float,
                                     length: float) -> float:
    """The ``EI`` that puts the first clamped-free mode at ``omega_1`` (rad/s), in N*m^2."""
    w = _check_positive("omega_1", omega_1)
    rho = _check_positive("mass per length", mass_per_length)
    L = _check_positive("length", length)
    return w**2 * rho * L**4 / clamped_free_roots(1)[0] ** 4


def gauss_legendre(func: Callable[[np.ndarray], np.ndarray], a: float, b: float,
                   n_points: int = 64, breakpoints: Sequence[float] = ()) -> np.ndarray:
    """Integrate ``func`` over ``[a, b]`` by Gauss-Legendre quadrature.

    Parameters
    ----------
    func : callable
        Maps an array of points ``x`` (shape ``(m,)``) to values of shape ``(..., m)``;
        the last axis is integrated.
    a, b : float
        Interval.
    n_points : int
        Nodes per sub-interval.
    breakpoints : sequence of float
        Points in ``(a, b)`` where ``func`` is not smooth; the interval is split there so
        the quadrature stays accurate.

    Returns
    -------
    numpy.ndarray
        The integral (a scalar array for a scalar integrand).
    """
    nodes, weights = _leggauss(int(n_points))
    edges = [a, *sorted(p for p in breakpoints if a < p < b), b]
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        half = 0.5 * (hi - lo)
        xs = lo + half * (nodes + 1.0)
        total = total + half * np.asarray(func(xs)) @ weights
    return np.asarray(total)


@lru_cache(maxsize=16)
def _leggauss(n_points: int) -> tuple[np.ndarray, np.ndarray]:
    # the nodes and weights depend on the count only: computed once (read-only)
    nodes, weights = leggauss(n_points)
    nodes.setflags(write=False)
    weights.setflags(write=False)
    return nodes, weights


def _default_points(n_modes: int) -> int:
    # Mode n has about n half-waves; 16 nodes per half-wave keeps the integrals exact
    # to round-off for the exponential-trigonometric shapes.
    return max(64, 16 * n_modes)


@dataclass(frozen=True)
class ModalIntegrals:
    """Integrals of the first ``n`` clamped-free modes of a beam of length ``L``.

    Attributes
    ----------
    length : float
        ``L`` (m).
    beta_l : numpy.ndarray
        Roots ``beta_i L``.
    mass : numpy.ndarray
        ``int phi_i phi_j dx`` (m), ``L`` on the diagonal, ~0 elsewhere.
    first_moment : numpy.ndarray
        ``int x phi_i dx`` (m^2): the coupling of the modes with a rotation of the clamp.
    area : numpy.ndarray
        ``int phi_i dx`` (m): coupling with a translation of the clamp.
    stiffness : numpy.ndarray
        ``int phi_i'' phi_j'' dx`` (1/m^3), ``beta_i^4 L`` on the diagonal.
    tip : numpy.ndarray
        ``phi_i(L)`` (dimensionless).
    tip_slope : numpy.ndarray
        ``phi_i'(L)`` (1/m).
    root_curvature : numpy.ndarray
        ``phi_i''(0)`` (1/m^2): the root strain per unit modal coordinate is
        ``(h / 2) phi_i''(0)`` for a beam of thickness ``h``.
    """

    length: float
    beta_l: np.ndarray
    mass: np.ndarray
    first_moment: np.ndarray
    area: np.ndarray
    stiffness: np.ndarray
    tip: np.ndarray
    tip_slope: np.ndarray
    root_curvature: np.ndarray


def modal_integrals(n_modes: int, length: float = 1.0,
                    n_points: int | None = None) -> ModalIntegrals:
    """Numerical integrals of the first ``n_modes`` clamped-free modes.

    Parameters
    ----------
    n_modes : int
        Number of modes.
    length : float
        Beam length ``L`` (m).
    n_points : int, optional
        Gauss-Legendre nodes (default ``max(64, 16 n_modes)``).

    Returns
    -------
    ModalIntegrals
        The mass, first-moment, area and stiffness integrals and the end values.

    Examples
    --------
    >>> m = modal_integrals(3, 1.0)
    >>> bool(abs(m.mass[0, 1]) < 1e-10), round(float(m.mass[0, 0]), 10)
    (True, 1.0)
    """
    # the same beam is asked for again and again (every twin unit): computed once, read-only
    return _modal_integrals(_check_count(n_modes), _check_positive("length", length),
                            int(n_points) if n_points is not None else None)


@lru_cache(maxsize=64)
def _modal_integrals(n_modes: int, length: float, n_points: int | None) -> ModalIntegrals:
    n = _check_count(n_modes)
    L = _check_positive("length", length)
    pts = int(n_points) if n_points is not None else _default_points(n)
    roots = clamped_free_roots(n)

    def shapes(x: np.ndarray, k: int = 0) -> np.ndarray:
        return np.array([mode_shape(x, r, L, k) for r in roots])

    def outer(k: int) -> Callable[[np.ndarray], np.ndarray]:
        return lambda x: np.einsum("im,jm->ijm", shapes(x, k), shapes(x, k))

    mass = gauss_legendre(outer(0), 0.0, L, pts)
    stiffness = gauss_legendre(outer(2), 0.0, L, pts)
    first_moment = gauss_legendre(lambda x: x * shapes(x), 0.0, L, pts)
    area = gauss_legendre(shapes, 0.0, L, pts)
    # Symmetrize: the matrices are symmetric by construction, round-off aside.
    mass = 0.5 * (mass + mass.T)
    stiffness = 0.5 * (stiffness + stiffness.T)
    out = ModalIntegrals(
        length=L, beta_l=roots, mass=mass, first_moment=first_moment, area=area,
        stiffness=stiffness, tip=shapes(np.array(L)), tip_slope=shapes(np.array(L), 1),
        root_curvature=shapes(np.array(0.0), 2),
    )
    for name in ("beta_l", "mass", "first_moment", "area", "stiffness", "tip", "tip_slope",
                 "root_curvature"):
        getattr(out, name).setflags(write=False)
    return out


def node_positions(mode: int, length: float = 1.0) -> np.ndarray:
    """Nodes (zero crossings in ``0 < x < L``) of clamped-free mode ``mode`` (1-based).

    Mode ``i`` has ``i - 1`` nodes; the clamp ``x = 0`` is not counted.

    Examples
    --------
    >>> node_positions(2).round(4)
    array([0.7834])
    """
    i = _check_count(mode)
    L = _check_positive("length", length)
    root = clamped_free_roots(i)[-1]
    grid = np.linspace(0.0, L, 64 * i + 1)[1:]
    vals = mode_shape(grid, root, L)
    nodes = []
    for k in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
        nodes.append(brentq(lambda x: float(mode_shape(x, root, L)), grid[k], grid[k + 1],
                            xtol=1e-14))
    return np.array(nodes)


def static_point_load_deflection(x: float | np.ndarray, load_position: float, length: float,
                                 flexural_rigidity: float = 1.0,
                                 load: float = 1.0) -> np.ndarray:
    """Static deflection of a cantilever under a transverse point load.

    ``w(x) = P x^2 (3a - x) / (6 EI)`` for ``x <= a`` and ``P a^2 (3x - a) / (6 EI)``
    beyond (straight, since the outer part carries no moment).

    Parameters
    ----------
    x : float or array_like
        Positions (m).
    load_position : float
        Where the load acts, ``0 < a <= L`` (m).
    length : float
        ``L`` (m).
    flexural_rigidity : float
        ``EI`` (N*m^2).
    load : float
        ``P`` (N), positive in the direction of positive ``w``.

    Returns
    -------
    numpy.ndarray
        ``w(x)`` in m.
    """
    L = _check_positive("length", length)
    a = float(load_position)
    if not 0.0 < a <= L:
        raise ValueError(f"load_position must lie in (0, {L:g}] m; got {a!r}")
    ei = _check_positive("flexural rigidity EI", flexural_rigidity)
    xs = np.asarray(x, dtype=float)
    inner = xs**2 * (3.0 * a - xs)
    outer = a**2 * (3.0 * xs - a)
    return float(load) / (6.0 * ei) * np.where(xs <= a, inner, outer)


def project_onto_modes(shape: Callable[[np.ndarray], np.ndarray], n_modes: int,
                       length: float = 1.0, breakpoints: Sequence[float] = (),
                       n_points: int | None = None) -> np.ndarray:
    """Modal coordinates ``eta`` of a deflection shape, by mass-weighted projection.

    Solves ``(int phi_i phi_j dx) eta_j = int phi_i w dx`` (the least-squares fit of
    ``w`` by the first ``n_modes`` shapes in the kinetic-energy norm of a uniform beam).

    Parameters
    ----------
    shape : callable
        ``w(x)`` in m, vectorized over an array of positions.
    n_modes : int
        Number of modes.
    length : float
        ``L`` (m).
    breakpoints : sequence of float
        Points where ``w`` is not smooth (e.g. a point load's position).
    n_points : int, optional
        Gauss-Legendre nodes per sub-interval.

    Returns
    -------
    numpy.ndarray
        ``eta`` (m), shape ``(n_modes,)``.
    """
    n = _check_count(n_modes)
    L = _check_positive("length", length)
    pts = int(n_points) if n_points is not None else _default_points(n)
    roots = clamped_free_roots(n)
    ints = modal_integrals(n, L, pts)

    def integrand(x: np.ndarray) -> np.ndarray:
        return np.array([mode_shape(x, r, L) for r in roots]) * np.asarray(shape(x))

    rhs = gauss_legendre(integrand, 0.0, L, pts, breakpoints)
    return np.linalg.solve(ints.mass, rhs)
