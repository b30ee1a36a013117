"""Typed results of the link's vibration analysis (lab 003), written when results are.

:func:`flexlab.labs.link_vibration.run_vibration` returns a :class:`VibrationResult`;
its :meth:`~VibrationResult.parts` are the four entries results.json gets
(``repeated_free_oscillation``, ``modes``, ``frequency_analysis``,
``simulation_vs_experiment``), each a typed object with ``to_dict()``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.identify.repeated import RepeatedFreeOscillation
from flexlab.identify.spectrum import SpectralPeak, Spectrum
from flexlab.runs import Run
from flexlab.signals import Chirp

__all__ = ["BeamTheory", "ChirpResult", "ModeShape", "ModesResult", "RepeatedResult",
           "SimulationComparison", "VibrationResult", "summary_lines"]

#: Width (Hz) of the moving average the chirp peaks are located on.
PEAK_SMOOTHING_HZ = 1.0


@dataclass(frozen=True)
class BeamTheory:
    """Euler-Bernoulli clamped-free modes of the link (lab 003 eqs. 1.24-1.26).

    Attributes
    ----------
    beta_L : tuple of float
        Roots of ``cos(bL) cosh(bL) = -1``.
    natural_frequencies_rad_s : tuple of float
        ``omega_i = (b_i L)^2 sqrt(EI / (rho L^4))``.
    node_positions : tuple of tuple of float
        Per mode, the nodes as fractions of the length.
    flexural_rigidity_Nm2, mass_per_length_kg_m : float
        ``EI`` and ``rho = ml / Ll``.
    inputs : mapping
        ``E`` (Pa), ``I`` (m^4), ``ml`` (kg), ``Ll`` (m).
    """

    beta_L: tuple[float, ...]
    natural_frequencies_rad_s: tuple[float, ...]
    node_positions: tuple[tuple[float, ...], ...]
    flexural_rigidity_Nm2: float
    mass_per_length_kg_m: float
    inputs: Mapping[str, float]

    @property
    def natural_frequencies_Hz(self) -> tuple[float, ...]:
        """The modal frequencies in hertz."""
        return tuple(w / (2 * math.pi) for w in self.natural_frequencies_rad_s)

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return len(self.beta_L)

    def to_dict(self) -> dict[str, Any]:
        """Plain description (as results.json's ``modes.beam_theory``)."""
        return {"beta_L": list(self.beta_L),
                "natural_frequencies_rad_s": list(self.natural_frequencies_rad_s),
                "natural_frequencies_Hz": list(self.natural_frequencies_Hz),
                "node_positions": [list(n) for n in self.node_positions],
                "flexural_rigidity_Nm2": self.flexural_rigidity_Nm2,
                "mass_per_length_kg_m": self.mass_per_length_kg_m,
                "inputs": dict(self.inputs),
                "equations": "cos(bL) cosh(bL) = -1 (solved numerically); omega_i = (b_i L)^2 "
                             "sqrt(EI / (rho L^4)), rho = ml / Ll (lab 003 eqs. 1.24-1.26)"}


@dataclass(frozen=True, eq=False)
class ChirpResult:
    """The chirp run, the spectrum of alpha and its dominant peaks."""

    run: Run
    spectrum: Spectrum
    peaks: list[SpectralPeak]
    chirp: Chirp

    def to_dict(self) -> dict[str, Any]:
        """The chirp's settings, the largest |alpha| and the peaks."""
        ch = self.chirp
        alpha = self.run["alpha"]
        return {"amplitude_V": ch.amplitude, "start_Hz": ch.start_Hz, "stop_Hz": ch.stop_Hz,
                "duration_s": ch.duration_s, "stop_reason": self.run.meta.get("stop_reason"),
                "max_abs_alpha_deg": float(np.degrees(np.max(np.abs(alpha - alpha[0])))),
                "spectrum": "single-sided amplitude, P1 = 2|FFT|/N (lab appendix)",
                "peak_rule": f"local maxima of the spectrum smoothed over "
                             f"{PEAK_SMOOTHING_HZ:g} Hz, >= 1 Hz apart",
                "peaks_Hz": [p.frequency_Hz for p in self.peaks],
                "peak_amplitudes_deg": [math.degrees(p.value) for p in self.peaks]}


@dataclass(frozen=True, eq=False)
class ModeShape:
    """A deflection shape at one drive frequency, with theory.

    ``basis`` says where ``measured`` comes from: ``"twin"``, the virtual rig's modal
    coordinates (relative to the hub); ``"measured frequency"``, a real rig: eq. 1.25
    with ``beta L`` from the measured frequency (lab 003's experimental shape,
    ``beta_l``), ``response`` the link's and the servo's measured amplitudes at the
    drive frequency and ``seen_nodes`` what the person saw.
    """

    mode: int
    frequency_rad_s: float
    amplitude_V: float
    x_over_L: np.ndarray
    measured: np.ndarray
    theory: np.ndarray
    measured_nodes: tuple[float, ...]
    theory_nodes: tuple[float, ...]
    hub_amplitude_deg: float
    run: Run = field(repr=False)
    #: The shape as seen from the bench, ``x theta + w(x)`` (hub rotation included).
    seen: np.ndarray | None = None
    seen_nodes: tuple[float, ...] = ()
    basis: str = "twin"
    response: Mapping[str, Any] = field(default_factory=dict)
    beta_l: float | None = None

    @property
    def from_twin(self) -> bool:
        """Whether ``measured`` is the twin's own deflection (else: from the frequency)."""
        return self.basis == "twin"

    def to_dict(self) -> dict[str, Any]:
        """Plain description (shapes sampled at 41 points)."""
        step = max(1, (self.x_over_L.size - 1) // 40)
        extra = {} if self.from_twin else {
            "beta_L": self.beta_l, "response": dict(self.response),
            "normalization": "largest |v| = 1, tip positive; measured: eq. 1.25 with beta L = "
                             "sqrt(omega) (rho L^4 / EI)^(1/4) from the measured frequency "
                             "(eq. 1.26); seen: the nodes the person saw on the link"}
        return {"mode": self.mode, "basis": self.basis,
                "drive_frequency_rad_s": self.frequency_rad_s,
                "drive_frequency_Hz": self.frequency_rad_s / (2 * math.pi),
                "amplitude_V": self.amplitude_V, "measured_nodes_x_over_L":
                    list(self.measured_nodes), "theory_nodes_x_over_L": list(self.theory_nodes),
                "hub_amplitude_deg": self.hub_amplitude_deg,
                "x_over_L": self.x_over_L[::step].tolist(),
                "measured_shape": self.measured[::step].tolist(),
                "theory_shape": self.theory[::step].tolist(),
                "seen_nodes_x_over_L": list(self.seen_nodes),
                "seen_shape": None if self.seen is None else self.seen[::step].tolist(),
                "normalization": "largest |v| = 1, tip positive; measured: w(x) relative to "
                                 "the hub; seen: x theta + w(x), as from the bench (nodes "
                                 "within 0.05 L of the hub not counted)", **extra}


@dataclass(frozen=True, eq=False)
class RepeatedResult:
    """The repeated free oscillations (table B.1), or why they could not be identified."""

    repeated: RepeatedFreeOscillation | None
    runs: Mapping[str, Run]
    error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The records, their averages and table B.1 (or ``{"error": ...}``)."""
        if self.repeated is None:
            return {"error": self.error}
        return {**self.repeated.to_dict(kind="rotary"), "table_B1": self.repeated.table()}


@dataclass(frozen=True, eq=False)
class ModesResult:
    """Beam theory, the twin's true modes, the chirp and the mode shapes (table B.2)."""

    beam: BeamTheory
    twin: Mapping[str, Any] | None
    chirp: ChirpResult
    shapes: tuple[ModeShape, ...]
    free_oscillation_wn_rad_s: float = math.nan

    def comparison(self) -> list[dict[str, Any]]:
        """The first two modes: chirp peak, beam theory, free oscillation, twin truth."""
        rows = []
        theory = self.beam.natural_frequencies_Hz
        for i in range(2):
            p = self.chirp.peaks[i] if i < len(self.chirp.peaks) else None
            row = {"mode": i + 1, "chirp_peak_Hz": p.frequency_Hz if p else math.nan,
                   "chirp_peak_amplitude_deg": math.degrees(p.value) if p else math.nan,
                   "beam_theory_Hz": theory[i],
                   "free_oscillation_Hz": (self.free_oscillation_wn_rad_s / (2 * math.pi)
                                           if i == 0 else math.nan)}
            if self.twin:
                row["twin_clamped_Hz"] = self.twin["clamped_Hz"][i]
                row["twin_hub_free_natural_Hz"] = self.twin["hub_free_natural_Hz"][i]
                peaks = self.twin["gauge_response_peaks_Hz"]
                row["twin_response_peak_Hz"] = peaks[i] if i < len(peaks) else math.nan
            rows.append(row)
        return rows

    def table_b2(self) -> list[dict[str, Any]]:
        """Table B.2: each theoretical node with the measured and the seen location."""
        return [{"mode": s.mode, "node": j + 1, "theory_x_over_L": th,
                 "measured_x_over_L": (s.measured_nodes[j] if j < len(s.measured_nodes)
                                       else math.nan),
                 "seen_x_over_L": s.seen_nodes[j] if j < len(s.seen_nodes) else math.nan}
                for s in self.shapes for j, th in enumerate(s.theory_nodes)]

    def to_dict(self) -> dict[str, Any]:
        """As results.json's ``modes``."""
        return {"beam_theory": self.beam.to_dict(), "twin": self.twin,
                "chirp": self.chirp.to_dict(), "comparison": self.comparison(),
                "mode_shapes": [s.to_dict() for s in self.shapes],
                "table_B2": self.table_b2()}


@dataclass(frozen=True, eq=False)
class SimulationComparison:
    """A measured closed-loop run and the model simulated from its initial state."""

    measured: Run
    simulated: Run

    def to_dict(self) -> dict[str, Any]:
        """The initial state used and the fits of theta and alpha."""
        from flexlab.analysis.fit import fit_percent

        meas, sim = self.measured, self.simulated
        n = min(sim.time.size, meas.time.size)
        return {"initial_state": sim.meta["x0"], "initial_state_rule":
                "theta, alpha averaged over the first 10 samples of the measured run (alpha "
                "relative to the controller's zero); velocities 0",
                "fit_percent_theta": fit_percent(meas["theta"][:n], sim["theta"][:n]),
                "fit_percent_alpha": fit_percent(meas["alpha"][:n] - meas["alpha"][0],
                                                 sim["alpha"][:n]),
                "stop_reason": sim.meta.get("stop_reason")}


@dataclass(frozen=True, eq=False)
class VibrationResult:
    """Everything the vibration analysis produced (typed; see :meth:`parts`)."""

    repeated: RepeatedResult
    modes: ModesResult
    frequency: Mapping[str, Any]
    simulations: Mapping[str, SimulationComparison]
    runs: Mapping[str, Run]

    @property
    def chirp(self) -> ChirpResult:
        """The chirp experiment."""
        return self.modes.chirp

    @property
    def shapes(self) -> tuple[ModeShape, ...]:
        """The measured mode shapes."""
        return self.modes.shapes

    def parts(self) -> dict[str, Any]:
        """The four results.json entries, typed."""
        return {"repeated_free_oscillation": self.repeated, "modes": self.modes,
                "frequency_analysis": dict(self.frequency),
                "simulation_vs_experiment": dict(self.simulations)}


def summary_lines(results: Mapping[str, Any]) -> list[str]:
    """Terminal lines for the vibration analysis of a lab run's results (JSON-ready)."""
    def num(v, fmt=".2f"):
        return v if isinstance(v, str) else format(v, fmt)

    lines = []
    rf = results.get("repeated_free_oscillation", {})
    if "average" in rf:
        lines.append(f"averaged over {len(rf['records'])} free oscillations: Ks = "
                     f"{rf['average']['stiffness_Nm_per_rad']:.4f} N*m/rad")
    peaks = results["modes"]["chirp"]["peaks_Hz"]
    theory = results["modes"]["beam_theory"]["natural_frequencies_Hz"][:2]
    lines.append(f"chirp peaks {', '.join(f'{p:.2f}' for p in peaks)} Hz; beam theory "
                 f"{', '.join(f'{f:.2f}' for f in theory)} Hz")
    for case, a in results["frequency_analysis"].items():
        lines.append(f"{case:14s} bandwidth {num(a['bandwidth_rad_s'])} rad/s, GM "
                     f"{num(a['gain_margin_dB'])} dB, PM {num(a['phase_margin_deg'], '.1f')} deg")
    return lines
