"""Lumped model of the rotary flexible link (SRV02 + FLEXGAGE).

Generalized coordinates ``q = [theta, alpha]``: the servo (load gear) angle and
the link deflection relative to the servo arm, both positive counter-clockwise.
The link is a rigid rod on a torsional spring ``Ks`` at the pivot (workbook 000,
sec. 2.1):

* kinetic energy ``T = 1/2 Jeq theta'^2 + 1/2 Jl (theta' + alpha')^2``
* potential energy ``V = 1/2 Ks alpha^2``
* generalized forces ``Q1 = tau - Beq theta'`` (eq. 2.7), ``Q2 = -Bl alpha'`` (eq. 2.8)
* torque from the motor voltage ``tau = eta_g Kg eta_m kt (Vm - Kg km theta') / Rm``
  (eq. 2.9).

The state is ``x = [theta, alpha, theta_dot, alpha_dot]`` (eq. 2.16) and the
measured outputs are the two angles (eqs. 2.18-2.19).  :func:`linear_model` takes the
parameter values by name (a :class:`~flexlab.params.ParameterSet`) and the ``input``:
``"voltage"``, the motor voltage ``Vm`` in volts (eq. 2.9 folded in), or ``"torque"``,
the load-gear torque ``tau`` in N*m.

Examples
--------
>>> from flexlab.params import rotary_flexible_link_nominal
>>> m = linear_model(rotary_flexible_link_nominal().replace(Ks=1.0))
>>> m.stability()
'marginally stable'
"""

from flexlab.plants.servo_spring import C_MATRIX, D_MATRIX, OUTPUTS, STATES, plant

__all__ = ["C_MATRIX", "D_MATRIX", "OUTPUTS", "PLANT", "STATES", "equations", "linear_model"]

#: The servo and the link, a rigid rod on a torsional spring: inertia ``Jl``, damping ``Bl``.
PLANT = plant("Jl", "Bl", "rotary flexible link")
equations = PLANT.equations
linear_model = PLANT.linear_model
