"""Linear state-space models with named signals.

:class:`LinearModel` holds ``A, B, C, D`` with the names of states, inputs and
outputs, and a sample time (``None`` for continuous time).  It answers the
questions of the workbooks' stability and controllability sections, discretizes
exactly (zero-order hold), and converts to a python-control ``StateSpace``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from flexlab.errors import DesignError

STABLE = "stable"
MARGINALLY_STABLE = "marginally stable"
UNSTABLE = "unstable"


def _as_matrix(value) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(value, dtype=float)) + 0.0  # + 0.0 turns -0.0 into 0.0
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LinearModel:
    """A linear time-invariant state-space model ``x' = Ax + Bu, y = Cx + Du``.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (SI units, radians).
    states, inputs, outputs : tuple of str
        Signal names, e.g. ``("theta", "alpha", "theta_dot", "alpha_dot")``.
    dt : float or None
        Sample time in seconds, ``None`` for a continuous-time model.
    name : str
        What the model describes.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    dt: float | None = None
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        A, B, C, D = (_as_matrix(m) for m in (self.A, self.B, self.C, self.D))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A must be square; got shape {A.shape}")
        if B.shape[0] != n:
            raise ValueError(f"B must have {n} rows; got shape {B.shape}")
        if C.shape[1] != n:
            raise ValueError(f"C must have {n} columns; got shape {C.shape}")
        if D.shape != (C.shape[0], B.shape[1]):
            raise ValueError(f"D must have shape {(C.shape[0], B.shape[1])}; got {D.shape}")
        for label, names, size in (("states", self.states, n), ("inputs", self.inputs, B.shape[1]),
                                   ("outputs", self.outputs, C.shape[0])):
            if len(names) != size:
                raise ValueError(f"{label} has {len(names)} names for {size} signals")
        for key, val in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(val)):
                raise DesignError(f"the model's {key} matrix has NaN or infinite entries; check "
                                  "the parameters it was built from")
            object.__setattr__(self, key, val)
        object.__setattr__(self, "states", tuple(self.states))
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))

    # --- analysis ---------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (open-loop poles), sorted by real part then imaginary part."""
        eig = np.linalg.eigvals(self.A)
        return eig[np.lexsort((eig.imag, eig.real))]

    def stability(self) -> str:
        """Stability verdict by the pole rules of the flexible link workbook (sec. 3.2.1).

        * ``"stable"``: every pole strictly in the left half-plane;
        * ``"unstable"``: a pole in the right half-plane, or a pole of multiplicity
          greater than one on the imaginary axis;
        * ``"marginally stable"``: simple poles on the imaginary axis, the others in
          the left half-plane.

        For a discrete-time model the unit circle takes the place of the imaginary
        axis.  Poles within ``1e-9 * max(1, |p|max)`` of the boundary count as on it.
        """
        return stability_of_poles(self.poles(), discrete=self.dt is not None)

    def controllability_matrix(self) -> np.ndarray:
        """The controllability matrix ``[B, AB, ..., A^(n-1) B]``."""
        blocks = [self.B]
        for _ in range(self.n_states - 1):
            blocks.append(self.A @ blocks[-1])
        return np.hstack(blocks)

    def controllability_rank(self) -> int:
        """Rank of the controllability matrix (SVD with a scale-aware tolerance).

        Columns are scaled to unit norm first, so that the very different sizes of
        ``B`` and ``A^3 B`` in these plants do not fake a rank loss.
        """
        T = self.controllability_matrix()
        norms = np.linalg.norm(T, axis=0)
        norms[norms == 0] = 1.0
        return int(np.linalg.matrix_rank(T / norms, tol=1e-10 * T.shape[0]))

    def is_controllable(self) -> bool:
        """True when the controllability matrix has full rank."""
        return self.controllability_rank() == self.n_states

    def require_controllable(self) -> None:
        """Raise :class:`DesignError` when the model is not controllable."""
        rank = self.controllability_rank()
        if rank != self.n_states:
            raise DesignError(
                f"the model is not controllable: the controllability matrix has rank {rank}, "
                f"not {self.n_states}; check the parameters (a zero stiffness or inertia "
                "decouples the link from the servo)"
            )

    # --- transformation -----------------------------------------------------------
    def discretize(self, dt: float) -> LinearModel:
        """Exact zero-order-hold discretization with sample time ``dt`` (seconds).

        Uses the matrix exponential of the augmented matrix ``[[A, B], [0, 0]] * dt``.
        """
        if self.dt is not None:
            raise ValueError("the model is already discrete")
        if not dt > 0:
            raise ValueError(f"sample time must be positive; got {dt!r}")
        n, m = self.B.shape
        M = np.zeros((n + m, n + m))
        M[:n, :n] = self.A
        M[:n, n:] = self.B
        E = expm(M * dt)
        return LinearModel(E[:n, :n], E[:n, n:], self.C, self.D, self.states, self.inputs,
                           self.outputs, dt=float(dt), name=self.name, meta=dict(self.meta))

    def with_outputs(self, C, D, outputs: tuple[str, ...]) -> LinearModel:
        """The same dynamics with other outputs."""
        return LinearModel(self.A, self.B, C, D, self.states, self.inputs, tuple(outputs),
                           dt=self.dt, name=self.name, meta=dict(self.meta))

    def to_control(self):
        """The model as a python-control ``StateSpace`` with named signals."""
        import control

        kwargs = {"states": list(self.states), "inputs": list(self.inputs),
                  "outputs": list(self.outputs), "name": self.name.replace(" ", "_") or None}
        if self.dt is not None:
            return control.ss(self.A, self.B, self.C, self.D, self.dt, **kwargs)
        return control.ss(self.A, self.B, self.C, self.D, **kwargs)

    def to_dict(self) -> dict:
        """Plain-JSON description: matrices as nested lists, poles as ``[re, im]`` pairs."""
        return {
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
            "D": self.D.tolist(), "states": list(self.states), "inputs": list(self.inputs),
            "outputs": list(self.outputs), "open_loop_poles": poles_to_pairs(self.poles()),
            "stability": self.stability(), "controllability_rank": self.controllability_rank(),
            "controllable": self.is_controllable(),
        }


def poles_to_pairs(poles) -> list[list[float]]:
    """Complex poles as JSON-friendly ``[re, im]`` pairs."""
    return [[float(np.real(p)), float(np.imag(p))] for p in np.asarray(poles).ravel()]


def stability_of_poles(poles, *, discrete: bool = False) -> str:
    """Classify poles as stable, marginally stable or unstable (see LinearModel.stability)."""
    poles = np.asarray(poles, dtype=complex).ravel()
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    tol = 1e-9 * scale
    margin = (np.abs(poles) - 1.0) if discrete else poles.real
    if np.any(margin > tol):
        return UNSTABLE
    on_axis = poles[np.abs(margin) <= tol]
    if on_axis.size == 0:
        return STABLE
    for p in on_axis:
        if np.sum(np.abs(on_axis - p) <= max(tol, 1e-6 * scale)) > 1:
            return UNSTABLE
    return MARGINALLY_STABLE
