"""Virtual rig (digital twin) of the Rotary Flexible Joint: SRV02 servo + ROTFLEX module.

The twin is not the lumped design model of :mod:`flexlab.plants.rotary_flexible_joint`;
it simulates what a real unit does:

* **Springs.**  Two extension springs of constants ``k1, k2`` join the arm, at radius
  ``r`` from the pivot, to anchors on the module body at ``(r, +d)`` and ``(r, -d)``
  (arm frame at rest).  Each is stretched from its free length ``l0`` to ``d`` at rest
  (preload ``k (d - l0)``) and goes slack rather than pushing.  The joint torque is
  ``-dV/dalpha`` of ``V = sum 1/2 k_i max(l_i(alpha) - l0, 0)^2`` with the exact
  lengths ``l_i(alpha) = |r (cos alpha, sin alpha) - (r, +/-d)|``, so the stiffness
  depends on the geometry and changes a little with the deflection (see
  :meth:`VirtualFlexibleJointRig.stiffness_at`).  With ``k1 != k2`` the rest position
  is slightly off the geometric zero; the arm encoder is zeroed at rest.
* **Dynamics.**  ``T = 1/2 Jeq theta'^2 + 1/2 Jarm (theta' + alpha')^2`` gives
  ``theta'' = (Q1 - Q2) / Jeq`` and ``alpha'' = -Q1 / Jeq + Q2 (1/Jeq + 1/Jarm)`` with
  ``Q1 = tau_motor - Beq theta' - Tc tanh(theta'/eps)`` (SRV02 eq. 2.8 of workbook 001
  via :mod:`flexlab.plants.srv02`) and ``Q2 = tau_spring - B alpha' -
  Ta tanh(alpha'/eps)`` (viscous and Coulomb friction of the arm's bearing).
  Integration: classical Runge-Kutta, substeps of at most 0.25 ms.
* **Sensors.**  Two 4096-count quadrature encoders, on the load gear (``theta``) and
  across the joint (``alpha``), each zeroed at the start with an unknown edge phase.
* **Amplifier.**  The command is clipped to +/-10 V.

The true small-deflection stiffness ``Ks = d^2 V / d alpha^2`` at the rest position is
recorded in :meth:`provenance` (``true_parameters``) beside every drawn value.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.params.catalog import SRV02_IO
from flexlab.params.rotflex import (
    ROTARY_FLEXIBLE_JOINT,
    SPRING_GEOMETRY,
    SPRING_OPTIONS_N_PER_M,
    arm_inertia,
    rotary_flexible_joint_nominal,
)
from flexlab.plants.srv02 import back_emf_damping, torque_gain
from flexlab.rigs.simulated import TwinRig, check_experiment
from flexlab.sim.twin_formulas import spring_pair_torque

__all__ = ["JointTwinParameters", "VirtualFlexibleJointRig"]

_NOMINAL = rotary_flexible_joint_nominal()
_ENCODER_COUNTS = int(SRV02_IO["encoder_counts_per_rev"])
_MAX_SUBSTEP_S = 2.5e-4


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class JointTwinParameters:
    """The hidden "true" parameters of one virtual ROTFLEX unit (SI units).

    Attributes
    ----------
    k1, k2 : float
        Spring constants (N/m).
    r, d, l0 : float
        Spring attachment radius on the arm, lateral anchor distance and free length (m).
    Jeq, Beq, Rm, kt, km, Kg, eta_g, eta_m : float
        Servo constants, named and in units as in the catalog.
    m1, L1, m2, L2, d12 : float
        Arm geometry (the arm inertia follows by the parallel-axis theorem).
    B : float
        Viscous damping of the arm's bearing (N*m*s/rad).
    coulomb_torque, arm_coulomb_torque, coulomb_velocity : float
        Coulomb friction of the load gear and of the arm (N*m), and the speed of
        their ``tanh`` smoothing (rad/s).
    encoder_phase : tuple of float
        Edge phases of the servo and arm encoders, fractions of a count in [0, 1).
    seed : int or None
        Seed of :meth:`draw`.
    """

    k1: float = SPRING_OPTIONS_N_PER_M[2]
    k2: float = SPRING_OPTIONS_N_PER_M[2]
    r: float = SPRING_GEOMETRY["r"]
    d: float = SPRING_GEOMETRY["d"]
    l0: float = SPRING_GEOMETRY["l0"]
    Jeq: float = _NOMINAL.Jeq
    Beq: float = 0.005
    Rm: float = _NOMINAL.Rm
    kt: float = _NOMINAL.kt
    km: float = _NOMINAL.km
    Kg: float = _NOMINAL.Kg
    eta_g: float = _NOMINAL.eta_g
    eta_m: float = _NOMINAL.eta_m
    m1: float = _NOMINAL.m1
    L1: float = _NOMINAL.L1
    m2: float = _NOMINAL.m2
    L2: float = _NOMINAL.L2
    d12: float = _NOMINAL.d12
    B: float = 0.003
    coulomb_torque: float = 0.015
    arm_coulomb_torque: float = 1e-3
    coulomb_velocity: float = 0.01
    encoder_phase: tuple[float, float] = (0.0, 0.0)
    seed: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "encoder_phase", tuple(float(v) for v in self.encoder_phase))
        positive = ("k1", "k2", "r", "d", "l0", "Jeq", "Rm", "kt", "km", "Kg", "m1", "L1", "m2",
                    "L2", "d12", "coulomb_velocity")
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"JointTwinParameters.{name} must be positive; got {v!r}")
        for name in ("Beq", "B", "coulomb_torque", "arm_coulomb_torque"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"JointTwinParameters.{name} must be >= 0; got {v!r}")
        for name in ("eta_g", "eta_m"):
            v = getattr(self, name)
            if not 0 < v <= 1:
                raise ValueError(f"JointTwinParameters.{name} must lie in (0, 1]; got {v!r}")
        if not self.l0 < self.d:
            raise ValueError(f"the springs need a preload: l0 ({self.l0}) must be below d "
                             f"({self.d})")
        if len(self.encoder_phase) != 2 or not all(0 <= v < 1 for v in self.encoder_phase):
            raise ValueError("encoder_phase must be two fractions in [0, 1)")

    @classmethod
    def draw(cls, seed: int) -> JointTwinParameters:
        """Draw the parameters of one unit, reproducibly from ``seed``.

        Ranges (uniform): spring constants 312.8 N/m +/- 6 % each; ``r, d, l0`` their
        assumed values +/- 3 %; ``Jeq`` +/- 5 %; ``Beq`` [0.003, 0.007] N*m*s/rad;
        ``Rm, kt, km`` +/- 4 %; load-gear Coulomb torque [0.01, 0.02] N*m; arm damping
        ``B`` [0.002, 0.005] N*m*s/rad and Coulomb torque [0.5, 1.5] mN*m; encoder
        phases [0, 1).  Masses and lengths keep their catalog values.
        """
        if not _is_int(seed):
            raise ValueError(f"seed must be an integer; got {seed!r}")
        rng = np.random.default_rng([int(seed), 0x4A4F494E])

        def around(value: float, rel: float) -> float:
            return float(value * rng.uniform(1.0 - rel, 1.0 + rel))

        k = SPRING_OPTIONS_N_PER_M[2]
        g = SPRING_GEOMETRY
        return cls(k1=around(k, 0.06), k2=around(k, 0.06), r=around(g["r"], 0.03),
                   d=around(g["d"], 0.03), l0=around(g["l0"], 0.03),
                   Jeq=around(_NOMINAL.Jeq, 0.05), Beq=float(rng.uniform(0.003, 0.007)),
                   Rm=around(_NOMINAL.Rm, 0.04), kt=around(_NOMINAL.kt, 0.04),
                   km=around(_NOMINAL.km, 0.04), coulomb_torque=float(rng.uniform(0.01, 0.02)),
                   B=float(rng.uniform(0.002, 0.005)),
                   arm_coulomb_torque=float(rng.uniform(0.5e-3, 1.5e-3)),
                   encoder_phase=(float(rng.uniform()), float(rng.uniform())), seed=int(seed))

    @property
    def Jarm(self) -> float:
        """Arm inertia about the pivot (parallel-axis theorem), kg*m^2."""
        return arm_inertia(self.m1, self.L1, self.m2, self.L2, self.d12)

    # --- the springs ------------------------------------------------------------------
    def spring_torque(self, alpha: float) -> float:
        """Torque of the two springs on the arm at deflection ``alpha`` (N*m, restoring)."""
        return spring_pair_torque(self.k1, self.k2, self.r, self.d, self.l0, alpha)

    def stiffness_at(self, alpha: float, h: float = 1e-6) -> float:
        """Local stiffness ``-d tau / d alpha`` (N*m/rad) at ``alpha``."""
        return -(self.spring_torque(alpha + h) - self.spring_torque(alpha - h)) / (2.0 * h)

    @property
    def rest_alpha(self) -> float:
        """Deflection at rest (rad): zero for equal springs."""
        a = 0.0
        for _ in range(50):
            step = self.spring_torque(a) / self.stiffness_at(a)
            a += step
            if abs(step) < 1e-15:
                break
        return a

    @property
    def Ks(self) -> float:
        """Small-deflection stiffness at rest (N*m/rad): what a sweep should find."""
        return self.stiffness_at(self.rest_alpha)

    def as_dict(self) -> dict[str, Any]:
        """All values, with the derived ones, keyed like the catalog where possible."""
        out: dict[str, Any] = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["encoder_phase"] = list(self.encoder_phase)
        rest = self.rest_alpha
        out.update(Jarm=self.Jarm, Ks=self.Ks, rest_alpha_deg=math.degrees(rest),
                   natural_frequency_rad_s=math.sqrt(self.Ks / self.Jarm),
                   natural_frequency_Hz=math.sqrt(self.Ks / self.Jarm) / (2 * math.pi),
                   damping_ratio=self.B / (2.0 * math.sqrt(self.Ks * self.Jarm)),
                   stiffness_at_12_5_deg=self.stiffness_at(rest + math.radians(12.5)),
                   stiffness_at_minus_12_5_deg=self.stiffness_at(rest - math.radians(12.5)))
        return out


class VirtualFlexibleJointRig(TwinRig):
    """Simulated Rotary Flexible Joint unit implementing :class:`flexlab.rigs.base.Rig`.

    Takes the keywords of every :class:`~flexlab.rigs.simulated.TwinRig` (used as
    shown there); ``seed`` draws the parameters with :meth:`JointTwinParameters.draw`
    and ``sample_time_s`` lies in [1e-4, 0.01] s.
    """

    lab = ROTARY_FLEXIBLE_JOINT
    sensor_names = ("theta", "alpha")
    TWIN_KIND = "joint"
    max_voltage_V = float(SRV02_IO["max_voltage_V"])
    #: Experiments the twin accepts (none takes options): the arm is free and at rest.
    EXPERIMENTS: dict[str, tuple[str, ...]] = {"closed_loop": (), "open_loop": (),
                                               "sine_sweep": ()}

    def __init__(self, *, seed: int = 0, sample_time_s: float = 1e-3,
                 true_parameters: JointTwinParameters | None = None,
                 compiled: bool = True) -> None:
        dt = float(sample_time_s)
        if not (math.isfinite(dt) and 1e-4 <= dt <= 0.01):
            raise ValueError(f"sample_time_s must lie in [1e-4, 0.01] s; got {sample_time_s!r}")
        if not _is_int(seed):
            raise ValueError(f"seed must be an integer; got {seed!r}")
        if true_parameters is not None and not isinstance(true_parameters, JointTwinParameters):
            raise ValueError("true_parameters must be a JointTwinParameters or None")
        tp = true_parameters or JointTwinParameters.draw(int(seed))
        self.seed, self.sample_time_s, self.true_parameters = int(seed), dt, tp
        motor = {k: getattr(tp, k) for k in ("Rm", "kt", "km", "Kg", "eta_g", "eta_m")}
        self._tau_per_volt = torque_gain(motor)
        self._servo_damping = tp.Beq + back_emf_damping(motor)
        self._substeps = max(1, math.ceil(dt / _MAX_SUBSTEP_S - 1e-9))
        self._h = dt / self._substeps
        self._rest = tp.rest_alpha
        self._step = 2.0 * math.pi / _ENCODER_COUNTS
        #: Let :func:`flexlab.rigs.loop.run_experiment` run experiments compiled.
        self.compiled = bool(compiled)
        self.experiment = "closed_loop"
        self._reset()

    def _reset(self) -> None:
        self._x = [0.0, self._rest, 0.0, 0.0]
        self._k = 0
        self.voltage_V = 0.0
        self.commanded_voltage_V = 0.0

    # --- Rig protocol -------------------------------------------------------------
    def prepare(self, experiment: str, **options: Any) -> None:
        """Set up an experiment: servo and arm at rest, encoders zeroed, time at 0.

        ``sine_sweep`` is a closed-loop experiment of its own name (the servo tracks a
        sweep while the arm swings), kept apart so that runs record what they were.

        Raises
        ------
        ValueError
            For an unknown experiment or any option (none is accepted).
        """
        check_experiment(experiment, options, self.EXPERIMENTS)
        self._reset()
        self.experiment = experiment

    def read(self) -> dict[str, float]:
        """Both encoder angles (rad); NaN when the simulated state is not finite."""
        th, al = self._x[0], self._x[1] - self._rest
        if not (math.isfinite(th) and math.isfinite(al)):
            return {"theta": math.nan, "alpha": math.nan}
        q = self._step
        p_th, p_al = self.true_parameters.encoder_phase
        return {"theta": math.floor(th / q + p_th) * q, "alpha": math.floor(al / q + p_al) * q}

    def _derivative(self, th_d: float, al: float, al_d: float, tau_v: float):
        tp = self.true_parameters
        inv_eps = 1.0 / tp.coulomb_velocity
        q1 = (tau_v - self._servo_damping * th_d
              - tp.coulomb_torque * math.tanh(th_d * inv_eps))
        # the arm's bearing turns with theta' + alpha'; its friction acts across the joint
        q2 = (tp.spring_torque(al) - tp.B * al_d
              - tp.arm_coulomb_torque * math.tanh(al_d * inv_eps))
        jeq = tp.Jeq
        return (q1 - q2) / jeq, -q1 / jeq + q2 * (1.0 / jeq + 1.0 / tp.Jarm)

    def wait(self) -> None:
        """Advance the simulation by one sample period."""
        tau_v = self._tau_per_volt * self.voltage_V
        th, al, thd, ald = self._x
        if not math.isfinite(tau_v):
            self._x = [math.nan] * 4
            self._k += 1
            return
        h = self._h
        f = self._derivative
        for _ in range(self._substeps):
            a1, b1 = f(thd, al, ald, tau_v)
            a2, b2 = f(thd + 0.5 * h * a1, al + 0.5 * h * ald, ald + 0.5 * h * b1, tau_v)
            a3, b3 = f(thd + 0.5 * h * a2, al + 0.5 * h * (ald + 0.5 * h * b1),
                       ald + 0.5 * h * b2, tau_v)
            a4, b4 = f(thd + h * a3, al + h * (ald + 0.5 * h * b2), ald + h * b3, tau_v)
            th += h * (thd + h * (a1 + a2 + a3) / 6.0)
            al += h * (ald + h * (b1 + b2 + b3) / 6.0)
            thd += h * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0
            ald += h * (b1 + 2 * b2 + 2 * b3 + b4) / 6.0
        self._x = [th, al, thd, ald]
        self._k += 1

    def provenance(self) -> dict[str, Any]:
        """Kind, seed, model settings and the true parameters of this unit."""
        return {
            "kind": "virtual", "lab": self.lab, "seed": self.seed,
            "sample_time_s": self.sample_time_s, "substeps": self._substeps,
            "experiment": self.experiment,
            "model": "two preloaded extension springs with exact geometry (slack allowed); "
                     "SRV02 voltage-torque eq. 2.8; viscous + tanh-smoothed Coulomb friction "
                     "on the load gear and the arm; RK4",
            "sensors": {"encoder_counts_per_rev": _ENCODER_COUNTS, "encoders": ["theta", "alpha"]},
            "true_parameters": self.true_parameters.as_dict(),
        }

    # --- analysis extras (not visible to a controller) --------------------------------
    def true_state(self) -> dict[str, float]:
        """The simulated state: ``theta, alpha`` (from rest), their rates, time."""
        th, al, thd, ald = self._x
        return {"theta": th, "alpha": al - self._rest, "theta_dot": thd, "alpha_dot": ald,
                "time_s": self.time_s}

    def set_state(self, *, theta: float | None = None, alpha: float | None = None,
                  theta_dot: float | None = None, alpha_dot: float | None = None) -> None:
        """Overwrite parts of the state (``alpha`` measured from rest), for analysis."""
        x = self._x
        for i, v in enumerate((theta, alpha, theta_dot, alpha_dot)):
            if v is not None:
                x[i] = float(v) + (self._rest if i == 1 else 0.0)
