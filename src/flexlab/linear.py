"""Linear state-space models with named signals.

:class:`LinearModel` holds ``A, B, C, D`` with the names of states, inputs and
outputs, and a sample time (``None`` for continuous time).  It answers the
questions of the workbooks' stability and controllability sections, discretizes
exactly (zero-order hold), closes a state-feedback loop, and converts to and from a
python-control ``StateSpace`` (:meth:`LinearModel.to_control`,
:meth:`LinearModel.from_control`).  :func:`as_linear_model` is the one coercion every
design function applies to its model argument, so each accepts either form.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import expm

from flexlab.display import short_repr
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

    def __repr__(self) -> str:
        return short_repr(self, name=self.name, states=self.states, inputs=self.inputs,
                          outputs=self.outputs, dt=self.dt, poles=self.poles())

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

    def closed_loop(self, K, *, reference_states: Sequence[str] | None = None,
                    name: str | None = None) -> LinearModel:
        """The loop closed by the state feedback ``u = K (x_d - x)``.

        Parameters
        ----------
        K : array_like
            Gain, ``(inputs, states)`` (a 1-D gain for a single input).
        reference_states : sequence of str, optional
            ``None``: the inputs of the closed loop are external inputs added to the
            feedback, ``u = v - K x`` (python-control's convention; inputs named
            ``<input>_ext``).  Names of states: one input ``reference`` with
            ``x_d = r * sum(e_i)`` over those states (``("theta",)`` for the rotary labs,
            ``("x_c", "x_2")`` for the linear flexible joint, whose reference state is
            ``[x_d, x_d, 0, 0]``).
        name : str, optional
            Name of the closed loop (default: this model's name with "closed loop").

        Returns
        -------
        LinearModel
            ``x' = (A - B K) x + B_r r``; outputs: this model's outputs
            (``y = (C - D K) x + D_r r``) followed by the control inputs ``u``.

        Examples
        --------
        >>> m = LinearModel([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]], ("p", "v"), ("u",),
        ...                 ("p",))
        >>> cl = m.closed_loop([4, 4], reference_states=("p",))
        >>> cl.inputs, cl.outputs, [round(float(v.real), 9) for v in cl.poles()]
        (('reference',), ('p', 'u'), [-2.0, -2.0])
        """
        if self.dt is not None:
            raise DesignError("closed_loop() closes a continuous-time loop; use the "
                              "continuous model")
        n, m = self.B.shape
        K = np.atleast_2d(np.asarray(K, dtype=float))
        if K.shape != (m, n):
            raise DesignError(f"K must be {m}x{n} (inputs x states); got shape {K.shape}")
        if reference_states is None:
            G = np.eye(m)
            inputs: tuple[str, ...] = tuple(f"{u}_ext" for u in self.inputs)
        else:
            unknown = [s for s in reference_states if s not in self.states]
            if unknown or not reference_states:
                raise DesignError(f"reference_states must name states of the model "
                                  f"({', '.join(self.states)}); got "
                                  f"{', '.join(map(str, reference_states)) or 'none'}")
            g = np.zeros((n, 1))
            for s in reference_states:
                g[self.states.index(s), 0] = 1.0
            G = K @ g  # u = K x_d - K x, x_d = g r
            inputs = ("reference",)
        A = self.A - self.B @ K
        C = np.vstack([self.C - self.D @ K, -K])
        D = np.vstack([self.D @ G, G])
        title = name if name is not None else f"{self.name or 'model'} closed loop"
        return LinearModel(A, self.B @ G, C, D, self.states, inputs,
                           (*self.outputs, *self.inputs), name=title)

    @classmethod
    def from_control(cls, system: Any, *, state_names: Sequence[str] | None = None,
                     input_names: Sequence[str] | None = None,
                     output_names: Sequence[str] | None = None,
                     name: str | None = None) -> LinearModel:
        """A model from a python-control ``StateSpace``.

        Parameters
        ----------
        system : control.StateSpace
            Continuous when ``system.dt == 0`` (python-control's mark; ``dt=None``, an
            unspecified timebase, is taken as continuous too), discrete with that sample
            time when ``dt > 0``.
        state_names, input_names, output_names : sequence of str, optional
            Signal names; by default the system's own labels (python-control generates
            ``x[i]``, ``u[i]``, ``y[i]`` when none were given).
        name : str, optional
            Model name; default the system's name unless it is a generated ``sys[i]``.

        Returns
        -------
        LinearModel

        Raises
        ------
        DesignError
            For something that is not a ``StateSpace``, a discrete system without a
            sample time (``dt=True``), or a wrong number of names.

        Examples
        --------
        >>> import control
        >>> m = LinearModel.from_control(control.ss([[0, 1], [-4, -1]], [[0], [1]],
        ...                                         [[1, 0]], [[0]]), state_names=("p", "v"))
        >>> m.states, m.inputs, m.dt is None
        (('p', 'v'), ('u[0]',), True)
        """
        import control

        if not isinstance(system, control.StateSpace):
            raise DesignError(f"expected a LinearModel or a control.StateSpace; got "
                              f"{type(system).__name__} (convert it with control.ss(...))")
        dt = system.dt
        if dt is True:
            raise DesignError("the StateSpace is discrete with an unspecified sample time "
                              "(dt=True); give it one, e.g. control.ss(A, B, C, D, 0.001)")
        sample = None if dt is None or dt == 0 else float(dt)
        names = {}
        for label, given, own in (("state_names", state_names, system.state_labels),
                                  ("input_names", input_names, system.input_labels),
                                  ("output_names", output_names, system.output_labels)):
            chosen = tuple(str(v) for v in (given if given is not None else own))
            if len(chosen) != len(own):
                raise DesignError(f"{label} has {len(chosen)} names for {len(own)} signals")
            names[label] = chosen
        own_name = "" if re.fullmatch(r"sys\[\d*\]", system.name or "") else system.name
        return cls(system.A, system.B, system.C, system.D, names["state_names"],
                   names["input_names"], names["output_names"], dt=sample,
                   name=own_name if name is None else name)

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


def as_linear_model(system: Any) -> LinearModel:
    """``system`` as a :class:`LinearModel`: a LinearModel as it is, a python-control
    ``StateSpace`` through :meth:`LinearModel.from_control` (its own signal names).

    Every design function applies this to its model argument.

    Raises
    ------
    DesignError
        For anything else.

    Examples
    --------
    >>> import control
    >>> as_linear_model(control.ss([[-1]], [[1]], [[1]], [[0]])).A.tolist()
    [[-1.0]]
    """
    if isinstance(system, LinearModel):
        return system
    return LinearModel.from_control(system)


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
