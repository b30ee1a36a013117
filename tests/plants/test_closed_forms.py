"""The closed-form second-order models used at run time equal the sympy derivation
from each plant's Lagrangian (the reference), for random parameter values."""

import numpy as np
import pytest

from flexlab.plants import linear_flexible_joint, servo_spring

RNG = np.random.default_rng(7)


def _values(names):
    return {n: float(v) for n, v in zip(names, RNG.uniform(0.2, 3.0, len(names)), strict=True)}


def _same(a, b):
    for field in ("M", "D", "K", "F"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-13,
                                   atol=1e-15, err_msg=field)


@pytest.mark.parametrize("inertia,damping", [("Jl", "Bl"), ("Jarm", "B")])
@pytest.mark.parametrize("kind", ["voltage", "torque"])
def test_servo_spring_closed_form_is_the_lagrangian_one(kind, inertia, damping):
    names = ["Jeq", inertia, "Ks", "Beq", damping, "Rm", "kt", "km", "Kg", "eta_g", "eta_m"]
    for _ in range(5):
        p = _values(names)
        reference = servo_spring.linearizer(kind, inertia, damping)(p)
        _same(servo_spring.second_order_form(p, input=kind, inertia=inertia,
                                             damping=damping), reference)


@pytest.mark.parametrize("kind", ["voltage", "force"])
def test_two_carts_closed_form_is_the_lagrangian_one(kind):
    names = ["Mc", "Mc2", "Ks", "Beq", "Beq2", "Rm", "Kt", "Km", "Kg", "r_mp", "eta_g",
             "eta_m"]
    for _ in range(5):
        p = _values(names)
        reference = linear_flexible_joint._linearizer(kind)(p)
        _same(linear_flexible_joint.second_order_form(p, input=kind), reference)
