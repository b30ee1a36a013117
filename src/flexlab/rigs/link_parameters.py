"""The hidden "true" parameters of one virtual Rotary Flexible Link unit, drawn per seed.

:class:`TwinParameters` holds the servo's, the link's, the friction's and the gauge
channel's values of one unit of :class:`flexlab.rigs.virtual_link.VirtualFlexibleLinkRig`
(see that module for the model they enter).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexlab.params.catalog import SRV02_IO, rotary_flexible_link_nominal
from flexlab.plants import beam

__all__ = ["TwinParameters"]

_NOMINAL = rotary_flexible_link_nominal()
_GAUGE_RAD_PER_V = float(SRV02_IO["gauge_rad_per_V"])
_DEG = math.pi / 180.0


def is_int(value: object) -> bool:
    """An integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class TwinParameters:
    """The hidden "true" parameters of one virtual unit (SI units).

    Attributes
    ----------
    Ks : float
        Lumped-equivalent link stiffness (N*m/rad), ``Jl omega_1^2`` of the clamped link.
    zeta : tuple of float
        Modal damping ratios of the clamped link modes, first mode first.
    Jeq, Beq, Rm, kt, km, Kg, eta_g, eta_m, ml, Ll : float
        Servo, motor, gearbox and link constants, named and in units as in the catalog.
    coulomb_torque, coulomb_velocity : float
        Coulomb friction torque ``Tc`` at the load gear (N*m) and the speed ``eps``
        (rad/s) of its ``tanh`` smoothing.
    gauge_gain, gauge_offset, gauge_noise_V : float
        Actual/nominal gain of the strain-gauge channel, its offset expressed as an
        angle (rad), and the RMS white noise on its voltage (V).
    encoder_phase : float
        Position of the encoder's first edge, as a fraction of a count, in [0, 1).
    seed : int or None
        Seed of :meth:`draw`, ``None`` for hand-made parameters.
    """

    Ks: float = 1.2
    zeta: tuple[float, ...] = (0.02, 0.025, 0.025)
    Jeq: float = _NOMINAL.Jeq
    Beq: float = 0.014
    Rm: float = _NOMINAL.Rm
    kt: float = _NOMINAL.kt
    km: float = _NOMINAL.km
    Kg: float = _NOMINAL.Kg
    eta_g: float = _NOMINAL.eta_g
    eta_m: float = _NOMINAL.eta_m
    ml: float = _NOMINAL.ml
    Ll: float = _NOMINAL.Ll
    coulomb_torque: float = 0.0175
    coulomb_velocity: float = 0.01
    gauge_gain: float = 1.0
    gauge_offset: float = 0.0
    gauge_noise_V: float = 0.007
    encoder_phase: float = 0.0
    seed: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "zeta", tuple(float(z) for z in self.zeta))
        rules = {"positive": (lambda v: v > 0, ("Ks", "Jeq", "Rm", "kt", "km", "Kg", "ml", "Ll",
                                                "coulomb_velocity", "gauge_gain")),
                 ">= 0": (lambda v: v >= 0, ("Beq", "coulomb_torque", "gauge_noise_V")),
                 "in (0, 1]": (lambda v: 0 < v <= 1, ("eta_g", "eta_m"))}
        for text, (ok, names) in rules.items():
            for name in names:
                value = getattr(self, name)
                if not (math.isfinite(value) and ok(value)):
                    raise ValueError(f"TwinParameters.{name} must be {text}; got {value!r}")
        if not self.zeta or any(not 0 <= z < 1 for z in self.zeta):
            raise ValueError(f"TwinParameters.zeta must be ratios in [0, 1); got {self.zeta}")
        if not (math.isfinite(self.gauge_offset) and 0 <= self.encoder_phase < 1):
            raise ValueError("gauge_offset must be finite and encoder_phase in [0, 1)")

    @classmethod
    def draw(cls, seed: int, n_modes: int = 3) -> TwinParameters:
        """Draw the parameters of one unit, reproducibly from ``seed``.

        Ranges (uniform): ``Ks`` 1.2 +/- 20 % N*m/rad; ``zeta_1`` [0.01, 0.03], higher
        modes [0.01, 0.04]; ``Beq`` [0.011, 0.017] N*m/(rad/s); ``Jeq`` 2.08e-3 +/- 5 %;
        ``Rm, kt, km`` catalog +/- 4 %; Coulomb torque [0.01, 0.025] N*m; gauge gain
        1 +/- 3 %; gauge offset 0.1-0.4 deg with random sign; encoder edge phase [0, 1).
        ``ml, Ll, Kg, eta_g, eta_m`` keep their catalog values (well measured).

        The scalar parameters are drawn first, in a fixed order, and the higher-mode
        damping ratios last, so ``n_modes`` does not change the other values.
        """
        if not is_int(seed):
            raise ValueError(f"seed must be an integer; got {seed!r}")
        if not is_int(n_modes) or n_modes < 1:
            raise ValueError(f"n_modes must be >= 1; got {n_modes!r}")
        rng = np.random.default_rng(int(seed))

        def around(value: float, rel: float) -> float:
            return float(value * rng.uniform(1.0 - rel, 1.0 + rel))

        Ks = around(1.2, 0.20)
        zeta_1 = float(rng.uniform(0.01, 0.03))
        Beq = float(rng.uniform(0.011, 0.017))
        Jeq = around(_NOMINAL.Jeq, 0.05)
        Rm, kt, km = (around(_NOMINAL[k], 0.04) for k in ("Rm", "kt", "km"))
        coulomb = float(rng.uniform(0.01, 0.025))
        gain = around(1.0, 0.03)
        offset = float(rng.choice((-1.0, 1.0)) * rng.uniform(0.1, 0.4)) * _DEG
        phase = float(rng.uniform(0.0, 1.0))
        higher = tuple(float(z) for z in rng.uniform(0.01, 0.04, size=n_modes - 1))
        return cls(Ks=Ks, zeta=(zeta_1, *higher), Jeq=Jeq, Beq=Beq, Rm=Rm, kt=kt, km=km,
                   coulomb_torque=coulomb, gauge_gain=gain, gauge_offset=offset,
                   encoder_phase=phase, seed=int(seed))

    # --- derived values ---------------------------------------------------------
    @property
    def Jl(self) -> float:
        """Link inertia about the pivot, ``ml Ll^2 / 3`` (kg*m^2)."""
        return self.ml * self.Ll**2 / 3.0

    @property
    def mass_per_length(self) -> float:
        """``rho = ml / Ll`` (kg/m)."""
        return self.ml / self.Ll

    @property
    def EI(self) -> float:
        """Effective flexural rigidity (N*m^2) that makes ``Jl omega_1^2 = Ks``."""
        return beam.flexural_rigidity_for_first_mode(math.sqrt(self.Ks / self.Jl),
                                                     self.mass_per_length, self.Ll)

    @property
    def omega(self) -> tuple[float, ...]:
        """Clamped natural frequencies of the modes (rad/s), one per ``zeta``."""
        w = beam.natural_frequencies(len(self.zeta), self.EI, self.mass_per_length, self.Ll)
        return tuple(float(v) for v in w)

    @property
    def Bl(self) -> float:
        """Lumped-equivalent link damping ``2 zeta_1 omega_1 Jl`` (N*m*s/rad)."""
        return 2.0 * self.zeta[0] * self.omega[0] * self.Jl

    def as_dict(self) -> dict[str, Any]:
        """All values, with the derived ones, keyed like the catalog where possible."""
        out: dict[str, Any] = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                               if f.name != "zeta"}
        out.update(Jl=self.Jl, Bl=self.Bl, EI_effective=float(self.EI),
                   gauge_offset_deg=self.gauge_offset / _DEG,
                   gauge_noise_deg=self.gauge_noise_V * _GAUGE_RAD_PER_V / _DEG)
        for i, (z, w) in enumerate(zip(self.zeta, self.omega, strict=True), start=1):
            out[f"zeta_{i}"] = z
            out[f"omega_{i}_rad_s"] = w
            out[f"f_{i}_Hz"] = w / (2.0 * math.pi)
        return out
