"""Lumped model of the linear flexible joint: IP02 motorized cart + LFJC-E load cart.

Generalized coordinates ``q = [x_c, x_2]``: the positions of the motorized cart and of
the load cart along the track, positive to the right, both zero with the spring at
rest (lab 004, assignment 1).  The two carts are point masses joined by a linear
spring ``Ks``:

* kinetic energy ``T = 1/2 Mc x_c'^2 + 1/2 Mc2 x_2'^2`` (the rotor's inertia is in
  ``Mc``, hint 3);
* potential energy ``V = 1/2 Ks (x_2 - x_c)^2``;
* generalized forces ``Q_xc = F_c - Beq x_c'``, ``Q_x2 = -Beq2 x_2'``;
* force from the motor voltage (lab 004 eq. 4)
  ``F_c = eta_g Kg eta_m Kt Vm / (Rm r_mp) - eta_g Kg^2 eta_m Kt Km x_c' / (Rm r_mp^2)``.

The state is ``x = [x_c, x_2, x_c_dot, x_2_dot]`` (lab 004 eq. 2); the outputs are the
two encoder positions.  :func:`linear_model` takes the parameter values by name (a
:class:`~flexlab.params.ParameterSet`) and the ``input``: ``"voltage"``, the motor
voltage ``Vm`` (eq. 4 folded in), or ``"force"``, the cart's force ``F_c`` (N).

Examples
--------
>>> from flexlab.params.ip02 import linear_flexible_joint_nominal
>>> linear_model(linear_flexible_joint_nominal()).stability()
'marginally stable'
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache

import numpy as np

from flexlab.linear import LinearModel
from flexlab.plants.lagrange import LumpedPlant, SecondOrderForm, linearize_lagrangian, motor_drive

STATES = ("x_c", "x_2", "x_c_dot", "x_2_dot")
OUTPUTS = ("x_c", "x_2")
C_MATRIX = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0))
D_MATRIX = ((0.0,), (0.0,))
#: The output matrices of lab 004 assignment 2, question 4.
C1 = (1.0, 0.0, 0.0, 0.0)
C2 = (0.0, 0.0, 1.0, 0.0)


def force_gain(params: Mapping[str, float]) -> float:
    """Force per volt at rest, ``eta_g Kg eta_m Kt / (Rm r_mp)`` (N/V)."""
    p = params
    return p["eta_g"] * p["Kg"] * p["eta_m"] * p["Kt"] / (p["Rm"] * p["r_mp"])


def back_emf_damping(params: Mapping[str, float]) -> float:
    """Viscous-like damping of the back-emf, ``eta_g Kg^2 eta_m Kt Km / (Rm r_mp^2)`` (N*s/m)."""
    p = params
    return p["eta_g"] * p["Kg"] ** 2 * p["eta_m"] * p["Kt"] * p["Km"] / (p["Rm"] * p["r_mp"] ** 2)


def cart_force(params: Mapping[str, float], voltage_V, cart_velocity_m_s):
    """Driving force ``F_c`` of the motorized cart (lab 004 eq. 4), N.

    Examples
    --------
    >>> from flexlab.params.ip02 import linear_flexible_joint_nominal
    >>> round(float(cart_force(linear_flexible_joint_nominal(), 1.0, 0.0)), 4)
    1.7235
    """
    return (force_gain(params) * np.asarray(voltage_V, dtype=float)
            - back_emf_damping(params) * np.asarray(cart_velocity_m_s, dtype=float))


def _symbolic(input_kind: str):
    import sympy as sp

    xc, x2, xcd, x2d, xcdd, x2dd = sp.symbols("x_c x_2 x_c_dot x_2_dot x_c_ddot x_2_ddot")
    Mc, Mc2, Ks, Beq, Beq2 = sp.symbols("Mc Mc2 Ks Beq Beq2", positive=True)
    T = sp.Rational(1, 2) * Mc * xcd**2 + sp.Rational(1, 2) * Mc2 * x2d**2
    V = sp.Rational(1, 2) * Ks * (x2 - xc) ** 2

    def motor_force(Vm, Rm, Kt, Km, Kg, r_mp, eta_g, eta_m):
        return (eta_g * Kg * eta_m * Kt * Vm / (Rm * r_mp)
                - eta_g * Kg**2 * eta_m * Kt * Km * xcd / (Rm * r_mp**2))

    u, force, motor = motor_drive(input_kind, "force", "F_c", "Rm Kt Km Kg r_mp eta_g eta_m",
                                  motor_force)
    params = (Mc, Mc2, Ks, Beq, Beq2, *motor)
    Q = (force - Beq * xcd, -Beq2 * x2d)
    return T, V, Q, (xc, x2), (xcd, x2d), (xcdd, x2dd), (u,), params


@lru_cache(maxsize=2)
def _linearizer(input_kind: str):
    return linearize_lagrangian(lambda: _symbolic(input_kind))


def second_order_form(params: Mapping[str, float], *, input: str = "voltage") -> SecondOrderForm:
    """``M q'' + D q' + K q = F u`` of the Lagrangian above, in closed form.

    ``M = diag(Mc, Mc2)``, ``D = diag(Beq + back-emf damping, Beq2)``,
    ``K = Ks [[1, -1], [-1, 1]]``, ``F = [force gain, 0]`` (``[1, 0]`` and no back-emf
    term for a force input): what the sympy derivation (:func:`equations`) gives, without
    its cost at run time.

    Examples
    --------
    >>> from flexlab.params.ip02 import linear_flexible_joint_nominal
    >>> form = second_order_form(linear_flexible_joint_nominal(), input="force")
    >>> form.F.ravel().tolist()
    [1.0, 0.0]
    """
    p = params
    if input == "force":
        gain, emf = 1.0, 0.0
    else:
        gain, emf = force_gain(p), back_emf_damping(p)
    ks = float(p["Ks"])
    return SecondOrderForm(M=np.diag([float(p["Mc"]), float(p["Mc2"])]),
                           D=np.diag([float(p["Beq"]) + emf, float(p["Beq2"])]),
                           K=np.array([[ks, -ks], [-ks, ks]]),
                           F=np.array([[float(gain)], [0.0]]))


#: The two carts and their spring, driven by the motor voltage or the cart's force.
PLANT = LumpedPlant(name="linear flexible joint", states=STATES, outputs=OUTPUTS,
                    inputs={"voltage": "Vm", "force": "F_c"}, C=C_MATRIX, D=D_MATRIX,
                    second_order_form=second_order_form, linearizer=_linearizer)
equations = PLANT.equations
linear_model = PLANT.linear_model


def observability_rank(model: LinearModel, C) -> int:
    """Rank of the observability matrix ``[C; CA; ...; CA^(n-1)]`` (rows scaled to unit norm)."""
    C = np.atleast_2d(np.asarray(C, dtype=float))
    rows = [C]
    for _ in range(model.n_states - 1):
        rows.append(rows[-1] @ model.A)
    obs = np.vstack(rows)
    norms = np.linalg.norm(obs, axis=1)
    norms[norms == 0] = 1.0
    return int(np.linalg.matrix_rank(obs / norms[:, None], tol=1e-10 * obs.shape[1]))


def system_type(model: LinearModel, *, output: int = 1) -> int:
    """Type of the open-loop transfer function from the input to an output.

    The number of its poles at the origin (free integrators) that are not cancelled
    by zeros; ``output=1`` is ``x_2``.
    """
    import scipy.signal

    num, den = scipy.signal.ss2tf(model.A, model.B, model.C[output:output + 1], model.D[output:
                                                                                      output + 1])
    num = np.trim_zeros(np.asarray(num[0]), "f")
    scale = max(1.0, float(np.max(np.abs(den))))

    def zeros_at_origin(c) -> int:
        c = np.asarray(c, dtype=float)
        n = 0
        while c.size > 1 and abs(c[-1]) <= 1e-9 * scale:
            c = c[:-1]
            n += 1
        return n

    return max(zeros_at_origin(den) - zeros_at_origin(num), 0)


def analysis(model: LinearModel) -> dict:
    """The questions of lab 004 assignment 2, question 4: poles, stability, type, observability.

    Returns
    -------
    dict
        ``open_loop_poles`` (``[re, im]`` pairs), ``stability``, ``system_type`` (from Vm to
        x_2), and for ``C1 = [1 0 0 0]`` and ``C2 = [0 0 1 0]`` the observability rank and
        verdict.
    """
    from flexlab.linear import poles_to_pairs

    out = {"open_loop_poles": poles_to_pairs(model.poles()), "stability": model.stability(),
           "system_type": system_type(model)}
    for name, C in (("C1", C1), ("C2", C2)):
        rank = observability_rank(model, C)
        out[f"observability_{name}"] = {"C": list(C), "rank": rank,
                                        "observable": rank == model.n_states}
    return out
