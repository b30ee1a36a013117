"""Virtual rig (digital twin) of the linear flexible joint: IP02 cart + LFJC-E load cart.

What the twin has that the design model lacks:

* **Coulomb friction on both carts** with sticking (Karnopp's model: a cart slower than
  a small threshold stays put while the other forces on it stay below the friction
  force, and slides against the friction force otherwise; static and sliding friction
  are equal, so no Stribeck hunting).  A proportional controller therefore stops the
  motorized cart anywhere inside a dead band and leaves a steady-state error, as the
  lab observes (in-lab step 10); the link twin's ``tanh`` smoothing would let the carts
  creep to the target instead.
* **Track end stops** at ``+-end_stop_m`` from where each cart starts (mid-stroke): a
  cart that reaches one stops dead there.  The lab's software limit on ``x_c``
  (:data:`X_C_LIMIT_M`, applied by :func:`flexlab.rigs.loop.run_experiment`) keeps the
  motorized cart away from them.
* **Encoders** on both carts with the IP02's ``K_EC`` (m/count), zero at the start,
  edge phase unknown; **amplifier saturation** at +-10 V; a **1 ms clock**.
* **True parameters** drawn from the seed, differing from the catalog as a real unit
  does: ``Ks`` +-20 %, ``Beq`` +-15 %, ``Beq2`` +-30 %, motor constants +-4 %, masses
  +-2 % (``Mc``) and +-1 % (``Mc2``, the lab gives it as known); Coulomb friction
  0.15-0.3 N on the motorized cart (a dead band of 0.09-0.17 V) and 0.003-0.01 N on the
  load cart.

Experiments (``prepare``): ``closed_loop`` and ``open_loop`` (options
``disturbance_N``, ``disturbance_start_s``, ``disturbance_width_s``: a force pulse on
the load cart, as the student's finger in in-lab step 21), and ``free_oscillation``
(options ``initial_x2_m``, ``release_time_s``): the motorized cart clamped, the load cart
held with the spring compressed and released (lab 004 sec. 7.2).

Integration: substeps of 0.25 ms; the linear part exactly (matrix exponential), the
friction and disturbance forces held over each substep.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from flexlab.params.ip02 import IP02_IO, LINEAR_FLEXIBLE_JOINT, linear_flexible_joint_nominal
from flexlab.rigs.simulated import TwinRig

__all__ = ["LinearTwinParameters", "VirtualLinearFlexibleJointRig", "X_C_LIMIT_M"]

_NOMINAL = linear_flexible_joint_nominal()
K_EC = float(IP02_IO["K_EC_m_per_count"])
#: Software limit on the motorized cart's travel from its start (m).
X_C_LIMIT_M = 0.15
_SUBSTEPS = 4


@dataclass(frozen=True)
class LinearTwinParameters:
    """The hidden "true" parameters of one virtual unit (SI units).

    ``Mc, Mc2`` are the lumped masses; ``Fc1, Fc2`` the Coulomb friction forces of the
    motorized and the load cart (N), static and sliding alike;
    ``phase_c, phase_2`` the encoders' first-edge positions as a fraction of a count.
    """

    Mc: float = _NOMINAL.Mc
    Mc2: float = _NOMINAL.Mc2
    Ks: float = _NOMINAL.Ks
    Beq: float = _NOMINAL.Beq
    Beq2: float = _NOMINAL.Beq2
    Rm: float = _NOMINAL.Rm
    Kt: float = _NOMINAL.Kt
    Km: float = _NOMINAL.Km
    Kg: float = _NOMINAL.Kg
    r_mp: float = _NOMINAL.r_mp
    eta_g: float = _NOMINAL.eta_g
    eta_m: float = _NOMINAL.eta_m
    Fc1: float = 0.22
    Fc2: float = 0.006
    end_stop_m: float = 0.35
    phase_c: float = 0.0
    phase_2: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "seed":
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"LinearTwinParameters.{f.name} must be finite; got {v!r}")
            if f.name in ("Beq", "Beq2", "Fc1", "Fc2", "phase_c", "phase_2"):
                if v < 0:
                    raise ValueError(f"LinearTwinParameters.{f.name} must be >= 0; got {v!r}")
            elif v <= 0:
                raise ValueError(f"LinearTwinParameters.{f.name} must be positive; got {v!r}")

    @classmethod
    def draw(cls, seed: int) -> LinearTwinParameters:
        """Draw one unit's parameters reproducibly from ``seed`` (ranges in the module doc)."""
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise ValueError(f"seed must be an integer; got {seed!r}")
        rng = np.random.default_rng([int(seed), 0x4C464A])

        def around(value: float, rel: float) -> float:
            return float(value * rng.uniform(1.0 - rel, 1.0 + rel))

        n = _NOMINAL
        return cls(Mc=around(n.Mc, 0.02), Mc2=around(n.Mc2, 0.01), Ks=around(n.Ks, 0.20),
                   Beq=around(n.Beq, 0.15), Beq2=around(n.Beq2, 0.30),
                   Rm=around(n.Rm, 0.04), Kt=around(n.Kt, 0.04), Km=around(n.Km, 0.04),
                   Fc1=float(rng.uniform(0.15, 0.3)), Fc2=float(rng.uniform(0.003, 0.01)),
                   phase_c=float(rng.uniform()), phase_2=float(rng.uniform()), seed=int(seed))

    def as_dict(self) -> dict[str, Any]:
        """All values, with the force per volt and the back-emf damping."""
        out = dataclasses.asdict(self)
        out["force_per_volt_N_per_V"] = self.force_per_volt
        out["back_emf_damping_Ns_per_m"] = self.back_emf_damping
        out["natural_frequency_load_rad_s"] = math.sqrt(self.Ks / self.Mc2)
        return out

    @property
    def force_per_volt(self) -> float:
        """``eta_g Kg eta_m Kt / (Rm r_mp)`` (N/V), lab 004 eq. 4."""
        return self.eta_g * self.Kg * self.eta_m * self.Kt / (self.Rm * self.r_mp)

    @property
    def back_emf_damping(self) -> float:
        """``eta_g Kg^2 eta_m Kt Km / (Rm r_mp^2)`` (N*s/m), lab 004 eq. 4."""
        return (self.eta_g * self.Kg**2 * self.eta_m * self.Kt * self.Km
                / (self.Rm * self.r_mp**2))


def _discrete(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


class VirtualLinearFlexibleJointRig(TwinRig):
    """Simulated IP02 + LFJC-E unit implementing :class:`flexlab.rigs.base.Rig`.

    Takes the keywords of every :class:`~flexlab.rigs.simulated.TwinRig` (used as
    shown there); ``seed`` draws the parameters with :meth:`LinearTwinParameters.draw`
    and ``sample_time_s`` lies in [1e-4, 0.01] s.
    """

    lab = LINEAR_FLEXIBLE_JOINT
    sensor_names = ("x_c", "x_2")
    TWIN_KIND = "linear"
    max_voltage_V = float(IP02_IO["max_voltage_V"])
    EXPERIMENTS: dict[str, tuple[str, ...]] = {
        "closed_loop": ("disturbance_N", "disturbance_start_s", "disturbance_width_s"),
        "open_loop": ("disturbance_N", "disturbance_start_s", "disturbance_width_s"),
        "free_oscillation": ("initial_x2_m", "release_time_s"),
    }

    def __init__(self, *, seed: int = 0, sample_time_s: float = 1e-3,
                 true_parameters: LinearTwinParameters | None = None,
                 compiled: bool = True) -> None:
        dt = float(sample_time_s)
        if not (math.isfinite(dt) and 1e-4 <= dt <= 0.01):
            raise ValueError(f"sample_time_s must lie in [1e-4, 0.01] s; got {sample_time_s!r}")
        if true_parameters is not None and not isinstance(true_parameters,
                                                          LinearTwinParameters):
            raise ValueError("true_parameters must be a LinearTwinParameters or None")
        self.true_parameters = true_parameters or LinearTwinParameters.draw(seed)
        self.seed = int(seed)
        self.sample_time_s = dt
        self.voltage_V = 0.0
        self.experiment: str | None = None
        self._options: dict[str, Any] = {}
        #: Let :func:`flexlab.rigs.loop.run_experiment` run experiments compiled.
        self.compiled = bool(compiled)
        self._build()
        self.prepare("closed_loop")

    def _build(self) -> None:
        tp = self.true_parameters
        Mc, M2, Ks = tp.Mc, tp.Mc2, tp.Ks
        A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                      [-Ks / Mc, Ks / Mc, -(tp.Beq + tp.back_emf_damping) / Mc, 0],
                      [Ks / M2, -Ks / M2, 0, -tp.Beq2 / M2]], dtype=float)
        # inputs: voltage, force on the motorized cart, force on the load cart
        B = np.array([[0, 0, 0], [0, 0, 0], [tp.force_per_volt / Mc, 1 / Mc, 0],
                      [0, 0, 1 / M2]], dtype=float)
        h = self.sample_time_s / _SUBSTEPS
        self._h = h
        self._Ad, self._Bd = _discrete(A, B, h)
        # the load cart alone, the motorized cart clamped at x_c = 0
        A2 = np.array([[0, 1], [-Ks / M2, -tp.Beq2 / M2]])
        self._A2d, self._B2d = _discrete(A2, np.array([[0.0], [1 / M2]]), h)
        # below these speeds a cart may stick: twice what friction changes in one substep
        self._vtol = (2.0 * max(tp.Fc1, 1e-9) * h / Mc, 2.0 * max(tp.Fc2, 1e-9) * h / M2)

    def prepare(self, experiment: str, **options: Any) -> None:
        """Put both carts at rest mid-stroke (or set up the free response).

        Raises
        ------
        ValueError
            For an unknown experiment or option, or an option value out of range.
        """
        if experiment not in self.EXPERIMENTS:
            raise ValueError(f"unknown experiment {experiment!r}; use one of "
                             f"{', '.join(self.EXPERIMENTS)}")
        unknown = set(options) - set(self.EXPERIMENTS[experiment])
        if unknown:
            raise ValueError(f"unknown options for {experiment}: {', '.join(sorted(unknown))}")
        self.experiment = experiment
        self._x = np.zeros(4)
        self._k = 0
        self._stopped_at: list[str] = []
        self.voltage_V = 0.0
        if experiment == "free_oscillation":
            x0 = float(options.get("initial_x2_m", -0.025))
            release = float(options.get("release_time_s", 0.5))
            if not (0 < abs(x0) <= 0.05):
                raise ValueError(f"initial_x2_m must be a compression of at most 50 mm; got {x0}")
            if not (0 <= release <= 5):
                raise ValueError(f"release_time_s must lie in [0, 5] s; got {release}")
            self._x[1] = x0
            self._release_k = round(release / self.sample_time_s)
            self._options = {"initial_x2_m": x0, "release_time_s": release}
        else:
            f = float(options.get("disturbance_N", 0.0))
            start = float(options.get("disturbance_start_s", 0.5))
            width = float(options.get("disturbance_width_s", 0.2))
            if not (math.isfinite(f) and abs(f) <= 20):
                raise ValueError(f"disturbance_N must be within +-20 N; got {f}")
            if start < 0 or width <= 0:
                raise ValueError("disturbance_start_s must be >= 0 and disturbance_width_s > 0")
            self._options = ({"disturbance_N": f, "disturbance_start_s": start,
                              "disturbance_width_s": width} if f else {})
            self._dist = (f, start, start + width)

    def read(self) -> dict[str, float]:
        """Both encoder positions (m), quantized to ``K_EC``; NaN if the state is not finite."""
        tp = self.true_parameters
        xc, x2 = float(self._x[0]), float(self._x[1])
        if not (math.isfinite(xc) and math.isfinite(x2)):
            return {"x_c": math.nan, "x_2": math.nan}
        return {"x_c": (math.floor(xc / K_EC + tp.phase_c) - math.floor(tp.phase_c)) * K_EC,
                "x_2": (math.floor(x2 / K_EC + tp.phase_2) - math.floor(tp.phase_2)) * K_EC}

    def wait(self) -> None:
        """Advance the simulation by one sample period."""
        tp = self.true_parameters
        k = self._k
        t = k * self.sample_time_s
        x = self._x
        if not math.isfinite(self.voltage_V):
            x.fill(math.nan)
        elif self.experiment == "free_oscillation":
            if k >= self._release_k:
                s = x[1:4:2].copy()
                for _ in range(_SUBSTEPS):
                    f2, stuck = self._friction(s[1], -tp.Ks * s[0] - tp.Beq2 * s[1], tp.Fc2,
                                               self._vtol[1])
                    s = np.array([s[0], 0.0]) if stuck else self._A2d @ s + self._B2d[:, 0] * f2
                x[1], x[3] = s
        else:
            f, t0, t1 = self._dist
            dist = f if (f and t0 <= t < t1) else 0.0
            stop = tp.end_stop_m
            g, c1 = tp.force_per_volt, tp.Beq + tp.back_emf_damping
            v = self.voltage_V
            for _ in range(_SUBSTEPS):
                spring = tp.Ks * (x[1] - x[0])
                f1 = self._friction(x[2], g * v - c1 * x[2] + spring, tp.Fc1, self._vtol[0])
                f2 = self._friction(x[3], dist - tp.Beq2 * x[3] - spring, tp.Fc2, self._vtol[1])
                new = self._Ad @ x + self._Bd @ np.array([v, f1[0], f2[0] + dist])
                for i, stuck in ((0, f1[1]), (1, f2[1])):
                    if stuck:  # static friction holds the cart where it is
                        new[i], new[i + 2] = x[i], 0.0
                x = new
                for i in (0, 1):  # end stops: the cart stops dead
                    if abs(x[i]) > stop:
                        x[i] = math.copysign(stop, x[i])
                        if x[i + 2] * x[i] > 0:
                            x[i + 2] = 0.0
                        name = ("x_c", "x_2")[i]
                        if name not in self._stopped_at:
                            self._stopped_at.append(name)
            self._x = x
        self._k = k + 1

    @staticmethod
    def _friction(speed: float, applied: float, coulomb: float,
                  v_tol: float) -> tuple[float, bool]:
        """Friction force on a cart and whether it sticks (Karnopp's stick-slip model).

        A cart slower than ``v_tol`` whose other forces ``applied`` stay within the
        friction force sticks (the friction cancels them); otherwise it slides against
        ``coulomb`` opposing its motion (or the applied force, when starting).
        """
        if abs(speed) < v_tol:
            if abs(applied) <= coulomb:
                return -applied, True
            return -math.copysign(coulomb, applied), False
        return -math.copysign(coulomb, speed), False

    def true_state(self) -> dict[str, float]:
        """The simulated (unquantized) state and which carts have hit an end stop."""
        x = self._x
        return {"x_c": float(x[0]), "x_2": float(x[1]), "x_c_dot": float(x[2]),
                "x_2_dot": float(x[3]), "end_stop_hit": list(self._stopped_at),
                "time_s": self.time_s}

    def provenance(self) -> dict[str, Any]:
        """Kind, seed, settings and the true parameters of this unit."""
        return {"kind": "virtual", "lab": self.lab, "seed": self.seed,
                "sample_time_s": self.sample_time_s, "substeps": _SUBSTEPS,
                "experiment": self.experiment, "options": dict(self._options),
                "model": "two carts and a linear spring; lab 004 eq. 4 force; viscous and "
                         "stick-slip Coulomb friction on both carts; end stops",
                "sensors": {"K_EC_m_per_count": K_EC},
                "software_limit_x_c_m": X_C_LIMIT_M,
                "true_parameters": self.true_parameters.as_dict()}
