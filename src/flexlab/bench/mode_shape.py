"""The mode-shape experiment of lab 003 (Part 3) on any rig, from measured data.

The lab drives the link with a sine at each modal frequency found by the chirp's FFT
(Part 2), watches the link for its nodes, and for the *experimental* shape evaluates
eq. 1.25 with ``beta`` found from the measured frequency through eq. 1.26,
``omega = (beta L)^2 sqrt(EI / (rho L^4))``, that is
``beta L = sqrt(omega) (rho L^4 / EI)^(1/4)``; the theoretical shape uses the root
of the frequency equation.  Nothing here looks at a twin's hidden state:

* :func:`mode_shape_from_frequency` -- the two shapes and their nodes from a measured
  frequency and the beam's catalogue values;
* :func:`mode_shape_stage` -- the sine run on the rig (asked before, streamed, written),
  the link's measured response at the drive frequency (amplitude of ``alpha`` and
  ``theta``, the dominant frequency of ``alpha``), the nodes the person saw (asked
  after), and the shapes.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexlab.bench import steps
from flexlab.bench.procedures import run_stage
from flexlab.bench.prompt import Prompter
from flexlab.bench.session import LabBench
from flexlab.control.state_feedback import OpenLoop
from flexlab.errors import ParameterError
from flexlab.identify.spectrum import amplitude_spectrum, spectrum_peaks
from flexlab.params.catalog import FLEXGAGE_BEAM
from flexlab.plants import beam
from flexlab.rigs.loop import SafetyLimits
from flexlab.runs import Run
from flexlab.signals import sample_times

__all__ = ["MeasuredModeShape", "mode_shape_from_frequency", "mode_shape_stage",
           "parse_nodes"]


@dataclass(frozen=True, eq=False)
class MeasuredModeShape:
    """Experimental (from a measured frequency) and theoretical shapes of one mode."""

    mode: int
    frequency_rad_s: float
    beta_l: float
    theory_beta_l: float
    x_over_L: np.ndarray
    shape: np.ndarray
    theory: np.ndarray
    nodes: tuple[float, ...]
    theory_nodes: tuple[float, ...]
    seen_nodes: tuple[float, ...] = ()
    response: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain description (shapes at 41 points)."""
        step = max(1, (self.x_over_L.size - 1) // 40)
        return {"mode": self.mode, "frequency_rad_s": self.frequency_rad_s,
                "frequency_Hz": self.frequency_rad_s / (2 * math.pi), "beta_L": self.beta_l,
                "theory_beta_L": self.theory_beta_l, "nodes_x_over_L": list(self.nodes),
                "theory_nodes_x_over_L": list(self.theory_nodes),
                "seen_nodes_x_over_L": list(self.seen_nodes), "response": dict(self.response),
                "x_over_L": self.x_over_L[::step].tolist(),
                "shape": self.shape[::step].tolist(), "theory_shape": self.theory[::step].tolist(),
                "rule": "eq. 1.25 with beta L = sqrt(omega) (rho L^4 / EI)^(1/4) from the "
                        "measured frequency (eq. 1.26); theory: the root of cos(bL) cosh(bL) "
                        "= -1; largest |v| = 1, tip positive; nodes beyond 0.05 L"}


def mode_shape_from_frequency(mode: int, frequency_rad_s: float, *,
                              beam_values: Mapping[str, float] | None = None,
                              seen_nodes: tuple[float, ...] = (),
                              response: Mapping[str, Any] | None = None) -> MeasuredModeShape:
    """The experimental and theoretical shapes of ``mode`` (lab 003 Part 3 analysis).

    Parameters
    ----------
    mode : int
        1, 2, ...
    frequency_rad_s : float
        The measured modal frequency (the chirp's FFT peak).
    beam_values : mapping, optional
        ``E``, ``I``, ``ml``, ``Ll`` (default the catalogue's FLEXGAGE beam).

    Examples
    --------
    >>> from flexlab.plants import beam
    >>> v = dict(FLEXGAGE_BEAM.as_dict())
    >>> w2 = beam.natural_frequencies(2, v["E"] * v["I"], v["ml"] / v["Ll"], v["Ll"])[1]
    >>> s = mode_shape_from_frequency(2, w2)
    >>> round(s.beta_l, 4), [round(n, 3) for n in s.nodes]
    (4.6941, [0.783])
    """
    if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
        raise ParameterError(f"the mode must be a positive integer; got {mode!r}")
    if not (math.isfinite(frequency_rad_s) and frequency_rad_s > 0):
        raise ParameterError(f"the measured frequency must be positive; got {frequency_rad_s!r}")
    v = dict(FLEXGAGE_BEAM.as_dict() if beam_values is None else beam_values)
    E, second, ml, L = (float(v[k]) for k in ("E", "I", "ml", "Ll"))
    rho = ml / L
    beta_l = math.sqrt(frequency_rad_s) * (rho * L**4 / (E * second)) ** 0.25
    root = float(beam.clamped_free_roots(mode)[mode - 1])
    xs = np.linspace(0.0, 1.0, 401)
    shape = beam.normalized_shape(beam.mode_shape_eq125(xs * L, beta_l, L))
    theory = beam.normalized_shape(beam.mode_shape_eq125(xs * L, root, L))
    return MeasuredModeShape(mode, float(frequency_rad_s), beta_l, root, xs, shape, theory,
                             beam.zero_crossings(xs, shape), beam.zero_crossings(xs, theory),
                             tuple(seen_nodes), dict(response or {}))


def parse_nodes(text: str) -> tuple[float, ...]:
    """Node positions typed by a person (``"0.78 0.5"``, commas allowed), each in (0, 1]."""
    parts = [p for p in text.replace(",", " ").split() if p]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ParameterError(f"node positions are fractions of the link's length, e.g. 0.78; "
                             f"got {text!r}") from None
    if any(not 0 < v <= 1 for v in values):
        raise ParameterError(f"node positions must lie in (0, 1]; got {text!r}")
    return values


def _response(run: Run, frequency_rad_s: float, fit_s: float) -> dict[str, Any]:
    t = run.time
    sel = t >= t[-1] - fit_s
    X = np.column_stack([np.cos(frequency_rad_s * t[sel]), np.sin(frequency_rad_s * t[sel]),
                         np.ones(int(sel.sum()))])
    a = np.linalg.lstsq(X, run["alpha"][sel], rcond=None)[0]
    th = np.linalg.lstsq(X, run["theta"][sel], rcond=None)[0]
    peaks = spectrum_peaks(amplitude_spectrum(t[sel], run["alpha"][sel]), count=1,
                           min_frequency_Hz=0.2)
    return {"alpha_amplitude_deg": math.degrees(math.hypot(a[0], a[1])),
            "theta_amplitude_deg": math.degrees(math.hypot(th[0], th[1])),
            "alpha_lag_to_theta_deg": math.degrees(math.atan2(a[1], a[0])
                                                   - math.atan2(th[1], th[0])),
            "alpha_dominant_Hz": peaks[0].frequency_Hz if peaks else math.nan,
            "fit_s": fit_s, "stop_reason": run.meta.get("stop_reason")}


def mode_shape_stage(rig, *, mode: int, frequency_rad_s: float, amplitude_V: float,
                     duration_s: float = 20.0, fit_s: float = 3.0,
                     prompter: Prompter | None = None, out_dir: str | os.PathLike | None = None,
                     limits: SafetyLimits | None = None,
                     beam_values: Mapping[str, float] | None = None,
                     bench: LabBench | None = None) -> tuple[MeasuredModeShape, Run]:
    """Drive a sine at the measured frequency, record, ask for the nodes seen; the shapes.

    The seed's run lasts at least 20 s (``duration_s``); the response is fitted over
    the last ``fit_s`` seconds.  With ``--yes`` the nodes seen are only what a scripted
    bench's responder answers (none otherwise).  The run is the stage
    ``mode_shape_<mode>``, through ``bench`` when given (then its prompter is asked).
    """
    if bench is not None:
        prompter = bench.prompter
    dt = rig.sample_time_s
    u = amplitude_V * np.sin(frequency_rad_s * sample_times(duration_s, dt))
    f_Hz = frequency_rad_s / (2 * math.pi)
    run = run_stage(rig, OpenLoop(u), stage=f"mode_shape_{mode}", duration_s=duration_s,
                    step=steps.motor_stage(rig.lab, f"Mode {mode}: a {amplitude_V:g} V sine at "
                                           f"{f_Hz:.2f} Hz; watch the link for the points that "
                                           "stand still", duration_s=duration_s),
                    prompter=prompter, out_dir=out_dir, experiment="open_loop", limits=limits,
                    meta={"drive_frequency_rad_s": frequency_rad_s, "amplitude_V": amplitude_V},
                    bench=bench)
    seen: tuple[float, ...] = ()
    if prompter is not None:  # with --yes only a scripted bench can answer
        seen = parse_nodes(prompter.ask_text(steps.mode_nodes(mode, f_Hz)))
    response = _response(run, frequency_rad_s, fit_s) if not run.meta.get("stop_reason") else {
        "stop_reason": run.meta["stop_reason"]}
    return (mode_shape_from_frequency(mode, frequency_rad_s, beam_values=beam_values,
                                      seen_nodes=seen, response=response), run)
