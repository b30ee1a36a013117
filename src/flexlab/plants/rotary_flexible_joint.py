"""Lumped model of the rotary flexible joint (SRV02 + ROTFLEX).

Generalized coordinates ``q = [theta, alpha]``: the servo (load gear) angle and the
arm's deflection across the spring joint, both positive counter-clockwise
(workbook 001, sec. 2.1.1-2.1.2):

* kinetic energy ``T = 1/2 Jeq theta'^2 + 1/2 Jarm (theta' + alpha')^2`` (eq. 2.10)
* potential energy ``V = 1/2 Ks alpha^2`` of the joint's springs (eq. 2.12)
* generalized forces ``Q1 = tau - Beq theta'``, ``Q2 = -B alpha'`` (eqs. 2.6-2.7)
* torque from the motor voltage ``tau = eta_g Kg eta_m kt (Vm - Kg km theta') / Rm``
  (eq. 2.8).

State ``x = [theta, alpha, theta_dot, alpha_dot]`` (eq. 2.15), outputs the two angles
(eqs. 2.16-2.18) -- the same conventions as the rotary flexible link.
:func:`linear_model` takes the parameter values by name (``Jeq Jarm Ks Beq B`` and the
motor constants) and the ``input``: ``"voltage"``, the motor voltage ``Vm`` (V, eq. 2.8
folded in), or ``"torque"``, the load-gear torque ``tau`` (N*m).

Examples
--------
>>> from flexlab.params.rotflex import rotary_flexible_joint_nominal
>>> linear_model(rotary_flexible_joint_nominal()).stability()
'marginally stable'
"""

from flexlab.plants.servo_spring import C_MATRIX, D_MATRIX, OUTPUTS, STATES, plant

__all__ = ["C_MATRIX", "D_MATRIX", "OUTPUTS", "PLANT", "STATES", "equations", "linear_model"]

#: The servo and the arm on the joint's springs: inertia ``Jarm``, damping ``B``.
PLANT = plant("Jarm", "B", "rotary flexible joint")
equations = PLANT.equations
linear_model = PLANT.linear_model
