"""Equations of motion from a Lagrangian, linearized about the origin.

Each plant writes its kinetic energy ``T``, potential energy ``V`` and the
generalized (non-conservative) forces ``Q`` in sympy; :func:`linearize_lagrangian`
forms the Euler-Lagrange equations ``d/dt(dL/dq') - dL/dq = Q`` and returns the
matrices of ``M q'' + D q' + K q = F u`` at ``q = q' = 0, u = 0``, as functions of
the parameter values.  The symbolic work runs once per plant (cached).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.linear import LinearModel


@dataclass(frozen=True)
class SecondOrderForm:
    """Numeric ``M q'' + D q' + K q = F u`` and the equivalent first-order ``A, B``."""

    M: np.ndarray
    D: np.ndarray
    K: np.ndarray
    F: np.ndarray

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """``A, B`` for the state ``[q, q']``."""
        n = self.M.shape[0]
        Minv_K = np.linalg.solve(self.M, self.K)
        Minv_D = np.linalg.solve(self.M, self.D)
        Minv_F = np.linalg.solve(self.M, self.F)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
        B = np.vstack([np.zeros((n, self.F.shape[1])), Minv_F])
        return A, B


@dataclass(frozen=True)
class LumpedPlant:
    """A lumped design model: the closed form of its Lagrangian and its signals' names.

    Each plant module declares one and offers its :meth:`equations` and
    :meth:`linear_model` under those names.

    Attributes
    ----------
    name : str
        Name of the plant, given to every :class:`~flexlab.linear.LinearModel` it makes.
    states, outputs : tuple of str
        The state ``[q, q']`` and the measured outputs.
    inputs : mapping
        Name of the input for each input kind, the motor voltage first
        (``{"voltage": "Vm", "torque": "tau"}``).
    C, D : tuple of tuple of float
        The output matrices.
    second_order_form : callable
        ``second_order_form(params, input=kind)``: the closed form
        :class:`SecondOrderForm` of the Lagrangian.
    linearizer : callable
        ``linearizer(kind)``: the sympy derivation (cached), whose ``equations`` are
        the Euler-Lagrange residuals.
    """

    name: str
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    inputs: Mapping[str, str]
    C: tuple[tuple[float, ...], ...]
    D: tuple[tuple[float, ...], ...]
    second_order_form: Callable[..., SecondOrderForm]
    linearizer: Callable[[str], Any]

    def equations(self, input_kind: str = "voltage"):
        """The Euler-Lagrange residuals (sympy), for display and checking."""
        return self.linearizer(input_kind).equations

    def linear_model(self, params: Mapping[str, float], *, input: str = "voltage"
                     ) -> LinearModel:
        """Linear state-space model of the plant.

        Parameters
        ----------
        params : mapping
            Parameter values by name (a :class:`~flexlab.params.ParameterSet`).
        input : str
            An input kind of :attr:`inputs`: ``"voltage"``, the motor voltage ``Vm``
            in volts with the motor's equation folded in, or the drive itself
            (``"torque"``: the load-gear torque ``tau`` in N*m; ``"force"``: the cart's
            force ``F_c`` in N).

        Returns
        -------
        LinearModel
            States :attr:`states`, outputs :attr:`outputs`.
        """
        if input not in self.inputs:
            kinds = " or ".join(repr(kind) for kind in self.inputs)
            raise ValueError(f"input must be {kinds}; got {input!r}")
        A, B = self.second_order_form(params, input=input).state_space()
        return LinearModel(A, B, self.C, self.D, self.states, (self.inputs[input],),
                           self.outputs, name=self.name)


def motor_drive(input_kind: str, drive_kind: str, drive_name: str, motor_names: str,
                drive: Callable[..., Any]) -> tuple[Any, Any, tuple]:
    """The input symbol, the drive it gives and the motor's parameter symbols (sympy).

    Parameters
    ----------
    input_kind : str
        ``drive_kind`` for the drive itself as the input, else the motor voltage ``Vm``.
    drive_kind, drive_name : str
        Kind and symbol name of the direct drive (``"torque"``, ``"tau"``).
    motor_names : str
        The motor's parameter names, space-separated (positive symbols).
    drive : callable
        ``drive(Vm, *motor_symbols)``: the drive of the voltage ``Vm``.

    Returns
    -------
    tuple
        ``(u, drive, motor_symbols)``; for the direct drive ``(u, u, ())``.
    """
    import sympy as sp

    if input_kind == drive_kind:
        u = sp.symbols(drive_name)
        return u, u, ()
    u = sp.symbols("Vm")
    motor = tuple(sp.symbols(motor_names, positive=True))
    return u, drive(u, *motor), motor


def euler_lagrange(T, V, Q: Sequence, q: Sequence, qd: Sequence, qdd: Sequence):
    """Euler-Lagrange residuals ``d/dt(dL/dq'_i) - dL/dq_i - Q_i`` (sympy expressions).

    The time derivative is taken by the chain rule with ``q' = qd`` and ``q'' = qdd``.
    """
    import sympy as sp

    L = T - V
    out = []
    for i, qi in enumerate(q):
        dL_dqd = sp.diff(L, qd[i])
        ddt = sum(sp.diff(dL_dqd, q[j]) * qd[j] + sp.diff(dL_dqd, qd[j]) * qdd[j]
                  for j in range(len(q)))
        out.append(sp.simplify(ddt - sp.diff(L, qi) - Q[i]))
    return out


def linearize_lagrangian(
    build: Callable[[], tuple],
) -> Callable[[dict[str, float]], SecondOrderForm]:
    """Turn a symbolic plant description into a numeric linearizer.

    Parameters
    ----------
    build : callable
        Returns ``(T, V, Q, q, qd, qdd, u, params)``: energies, generalized forces,
        the coordinate, velocity, acceleration and input symbols, and the parameter
        symbols (their names are the parameter names).

    Returns
    -------
    callable
        ``f(values) -> SecondOrderForm`` for a mapping of parameter values.
    """
    import sympy as sp

    T, V, Q, q, qd, qdd, u, params = build()
    residuals = sp.Matrix(euler_lagrange(T, V, Q, q, qd, qdd))
    at_rest = {s: 0 for s in (*q, *qd, *qdd, *u)}
    mats = [residuals.jacobian(list(v)).subs(at_rest) for v in (qdd, qd, q)]
    F = -residuals.jacobian(list(u)).subs(at_rest)
    funcs = [sp.lambdify(params, m, "numpy") for m in (*mats, F)]
    names = [str(p) for p in params]

    def numeric(values: dict[str, float]) -> SecondOrderForm:
        args = [float(values[name]) for name in names]
        M, D, K, Fm = (np.array(f(*args), dtype=float) for f in funcs)
        return SecondOrderForm(M, D, K, Fm)

    numeric.equations = residuals  # type: ignore[attr-defined]
    return numeric
