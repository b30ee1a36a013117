"""The lumped model both rotary plants share: a second body on a torsional spring at the servo.

Generalized coordinates ``q = [theta, alpha]``: the servo (load gear) angle and the
deflection of the body (the flexible link, or the arm across the spring joint)
relative to the servo, both positive counter-clockwise:

* kinetic energy ``T = 1/2 Jeq theta'^2 + 1/2 J (theta' + alpha')^2``
* potential energy ``V = 1/2 Ks alpha^2``
* generalized forces ``Q1 = tau - Beq theta'``, ``Q2 = -B alpha'``
* torque from the motor voltage ``tau = eta_g Kg eta_m kt (Vm - Kg km theta') / Rm``.

The state is ``x = [theta, alpha, theta_dot, alpha_dot]`` and the outputs are the two
angles.  Each plant module names its body inertia and damping (``Jl, Bl`` for the link,
``Jarm, B`` for the joint) and takes its model from :func:`plant` here.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache, partial

import numpy as np

from flexlab.plants.lagrange import LumpedPlant, SecondOrderForm, linearize_lagrangian, motor_drive

STATES = ("theta", "alpha", "theta_dot", "alpha_dot")
OUTPUTS = ("theta", "alpha")
C_MATRIX = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0))
D_MATRIX = ((0.0,), (0.0,))


def _symbolic(input_kind: str, inertia: str, damping: str):
    import sympy as sp

    theta, alpha, thd, ald, thdd, aldd = sp.symbols(
        "theta alpha theta_dot alpha_dot theta_ddot alpha_ddot")
    Jeq, Ks, Beq = sp.symbols("Jeq Ks Beq", positive=True)
    J, B = sp.symbols(f"{inertia} {damping}", positive=True)
    T = sp.Rational(1, 2) * Jeq * thd**2 + sp.Rational(1, 2) * J * (thd + ald) ** 2
    V = sp.Rational(1, 2) * Ks * alpha**2

    def motor_torque(Vm, Rm, kt, km, Kg, eta_g, eta_m):
        return eta_g * Kg * eta_m * kt * (Vm - Kg * km * thd) / Rm

    u, tau, motor = motor_drive(input_kind, "torque", "tau", "Rm kt km Kg eta_g eta_m",
                                motor_torque)
    params = (Jeq, J, Ks, Beq, B, *motor)
    Q = (tau - Beq * thd, -B * ald)
    return T, V, Q, (theta, alpha), (thd, ald), (thdd, aldd), (u,), params


@lru_cache(maxsize=8)
def linearizer(input_kind: str, inertia: str, damping: str):
    """The numeric linearizer derived in sympy from the Lagrangian (cached).

    It is the reference :func:`second_order_form` is checked against, and it gives the
    symbolic equations (``linearizer(...).equations``).
    """
    return linearize_lagrangian(lambda: _symbolic(input_kind, inertia, damping))


def second_order_form(params: Mapping[str, float], *, input: str, inertia: str,
                      damping: str) -> SecondOrderForm:
    """``M q'' + D q' + K q = F u`` of the Lagrangian above, in closed form.

    ``M = [[Jeq + J, J], [J, J]]``, ``D = diag(Beq + g Kg km, B)``, ``K = diag(0, Ks)``,
    ``F = [g, 0]`` with ``g = eta_g Kg eta_m kt / Rm`` for a voltage input (``g = 1``,
    no back-emf term, for a torque input): what :func:`linearizer` derives symbolically,
    without the cost of sympy at run time.

    Examples
    --------
    >>> form = second_order_form({"Jeq": 2e-3, "J": 1e-3, "Ks": 1.0, "Beq": 4e-3, "B": 0.0},
    ...                          input="torque", inertia="J", damping="B")
    >>> form.M.tolist()
    [[0.003, 0.001], [0.001, 0.001]]
    """
    p = params
    J, Jeq = float(p[inertia]), float(p["Jeq"])
    if input == "torque":
        gain, emf = 1.0, 0.0
    else:
        gain = p["eta_g"] * p["Kg"] * p["eta_m"] * p["kt"] / p["Rm"]
        emf = gain * p["Kg"] * p["km"]
    return SecondOrderForm(M=np.array([[Jeq + J, J], [J, J]]),
                           D=np.array([[float(p["Beq"]) + emf, 0.0], [0.0, float(p[damping])]]),
                           K=np.array([[0.0, 0.0], [0.0, float(p["Ks"])]]),
                           F=np.array([[float(gain)], [0.0]]))


def plant(inertia: str, damping: str, name: str) -> LumpedPlant:
    """The lumped model with the body's inertia named ``inertia`` and its damping ``damping``.

    Examples
    --------
    >>> from flexlab.params.rotflex import rotary_flexible_joint_nominal
    >>> joint = plant("Jarm", "B", "rotary flexible joint")
    >>> joint.linear_model(rotary_flexible_joint_nominal(), input="torque").inputs
    ('tau',)
    """
    return LumpedPlant(name=name, states=STATES, outputs=OUTPUTS,
                       inputs={"voltage": "Vm", "torque": "tau"}, C=C_MATRIX, D=D_MATRIX,
                       second_order_form=partial(second_order_form, inertia=inertia,
                                                 damping=damping),
                       linearizer=partial(linearizer, inertia=inertia, damping=damping))
