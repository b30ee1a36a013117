"""Vibration analysis of the flexible link: the extra procedures of lab 003.

Called from :func:`flexlab.labs.rotary_flexible_link.run_lab` after the closed-loop
stages (see :func:`run_vibration`), and usable on its own:

1. **repeated free oscillations** (Part 1): the servo held, the link bent at the tip,
   the middle and near the base, ``delta`` and ``T_osc`` per record and their
   averages -> ``zeta, omega_d, omega_n, Ks, Bl`` (table B.1);
2. **beam theory** (Parts 2-3): roots of ``cos(bL) cosh(bL) = -1``, modal frequencies
   ``omega_i = (b_i L)^2 sqrt(EI / (rho L^4))`` (eq. 1.26), mode shapes (eq. 1.25) and
   their nodes from the catalog's E, I, ml and Ll;
3. **chirp experiment** (Part 2): a chirp voltage into the hub-free rig, the
   single-sided amplitude spectrum of alpha (the lab's appendix) and its dominant peaks;
4. **mode shapes on the rig** (Part 3): a sine voltage at each of the first two chirp
   peaks; on the twin, the deflection shape along the link from its modal coordinates;
   on a real rig, the seed's experimental shape, eq. 1.25 with ``beta`` from the
   measured frequency (:mod:`flexlab.bench.mode_shape`), and the nodes the person saw
   (table B.2);
5. **frequency analysis**: bandwidth, margins and Bode data for full- and
   partial-state feedback (:mod:`flexlab.analysis.frequency`);
6. **simulation vs experiment**: the closed loop simulated from initial conditions
   averaged over the first samples of each measured run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from flexlab.analysis.frequency import analyze_state_feedback
from flexlab.bench import steps
from flexlab.bench.session import LabBench
from flexlab.control.state_feedback import OpenLoop, StateFeedback, partial_state_gain
from flexlab.errors import DataError, ParameterError
from flexlab.identify.repeated import RepeatedFreeOscillation, identify_repeated
from flexlab.identify.spectrum import SpectralPeak, Spectrum, amplitude_spectrum
from flexlab.labs.link_vibration_results import (
    PEAK_SMOOTHING_HZ,
    BeamTheory,
    ChirpResult,
    ModeShape,
    ModesResult,
    RepeatedResult,
    SimulationComparison,
    VibrationResult,
)
from flexlab.params.catalog import FLEXGAGE_BEAM
from flexlab.plants import beam
from flexlab.rigs.loop import SafetyLimits, run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.runs import Run
from flexlab.signals import Chirp, sample_times

__all__ = ["CHIRP", "FREE_OSCILLATION_LOCATIONS", "MODE_SHAPE_RIG_S", "beam_theory",
           "chirp_experiment", "dominant_peaks", "lab_mode_shape", "measured_mode_shape",
           "mode_shape_experiment", "normalized_shape", "repeated_free_oscillation",
           "run_vibration", "twin_modes"]

#: The chirp voltage.  Start 0.1 Hz and a rise of 0.4 Hz/s as in the lab's chirp block
#: (0.2 Hz at 0.25 s), for 60 s: up to 24.1 Hz, above the second mode (16-20 Hz on the
#: twin's range of units).  1.5 V moves the link about 9-14 deg at the first resonance,
#: about half the 25 deg software limit, so a softer unit does not trip it, while the
#: second mode still stands far above the gauge's noise.
CHIRP = Chirp(amplitude=1.5, start_Hz=0.1, stop_Hz=24.1, duration_s=60.0)
#: Where the link is perturbed in the repeated free oscillations (lab 003, Part 1).
FREE_OSCILLATION_LOCATIONS = ("tip", "middle", "base")
#: Sine amplitudes (V) of the mode-shape experiment, per mode: the sine block's amplitude
#: of seed 003 part A ("Amplitude is 3").  The 25 deg software limit still guards the
#: link: a unit whose resonance bends it further is stopped and the stage says so.
MODE_SINE_AMPLITUDES_V = (3.0, 3.0)
#: Length of each mode-shape sine, on the twin and on a real rig (seed 003 part A: "at
#: least 20 seconds", while the student watches the link).
MODE_SINE_DURATION_S = 20.0
MODE_SHAPE_RIG_S = MODE_SINE_DURATION_S


# --- beam theory -----------------------------------------------------------------------------
def lab_mode_shape(x, beta_l: float, length: float) -> np.ndarray:
    """Eq. 1.25 of lab 003 written out: ``[cosh bx - cos bx] + r [sin bx - sinh bx]``.

    ``r = (cos bL + cosh bL) / (sin bL + sinh bL)``; equal to
    :func:`flexlab.plants.beam.mode_shape` on the roots (the frequency equation makes
    the two forms of the coefficient agree).  Fine for the first few modes; the
    library's form stays accurate for high ones.
    """
    b = beta_l / length
    z = b * np.asarray(x, dtype=float)
    r = (math.cos(beta_l) + math.cosh(beta_l)) / (math.sin(beta_l) + math.sinh(beta_l))
    return (np.cosh(z) - np.cos(z)) + r * (np.sin(z) - np.sinh(z))


def beam_theory(values: Mapping[str, float] | None = None, *, n_modes: int = 3) -> BeamTheory:
    """Euler-Bernoulli clamped-free modes of the link from E, I, ml, Ll.

    Parameters
    ----------
    values : mapping, optional
        ``E`` (Pa), ``I`` (m^4), ``ml`` (kg), ``Ll`` (m); default the catalog's
        :data:`~flexlab.params.catalog.FLEXGAGE_BEAM`.
    n_modes : int
        Number of modes (1 to 20).

    Returns
    -------
    BeamTheory

    Examples
    --------
    >>> [round(b, 4) for b in beam_theory(n_modes=2).beta_L]
    [1.8751, 4.6941]
    """
    v = dict(FLEXGAGE_BEAM.as_dict() if values is None else values)
    if isinstance(n_modes, bool) or not isinstance(n_modes, int) or not 1 <= n_modes <= 20:
        raise ParameterError(f"the number of modes must be an integer from 1 to 20; got "
                             f"{n_modes!r}")
    for name in ("E", "I", "ml", "Ll"):
        if name not in v or not (math.isfinite(float(v[name])) and float(v[name]) > 0):
            raise ParameterError(f"beam theory needs a positive {name}; got {v.get(name)!r}")
    E, second_moment, ml, L = (float(v[k]) for k in ("E", "I", "ml", "Ll"))
    rho = ml / L
    roots = beam.clamped_free_roots(n_modes)
    w = beam.natural_frequencies(n_modes, E * second_moment, rho, L)
    return BeamTheory(tuple(roots.tolist()), tuple(w.tolist()),
                      tuple(tuple((beam.node_positions(i, L) / L).tolist())
                            for i in range(1, n_modes + 1)),
                      E * second_moment, rho, {"E": E, "I": second_moment, "ml": ml, "Ll": L})


def twin_modes(rig) -> dict[str, Any] | None:
    """The twin's true modes, to compare like with like (``None`` for a real rig).

    ``clamped``: hub held (the free-oscillation test).  ``hub_free``: the eigenvalues
    of the hub-free linear dynamics with the motor's back-emf damping (the chirp's
    conditions).  ``gauge_response_peaks_Hz``: the peaks of the exact frequency
    response from voltage to the gauge reading -- what the chirp spectrum estimates.
    """
    if not (hasattr(rig, "linear_matrices") and hasattr(rig, "gauge_mode_weights")):
        return None
    from scipy.signal import find_peaks

    m = rig.linear_matrices()
    A, b = m["A"], m["B_voltage"]
    n = A.shape[0]
    nq = n // 2
    c = np.zeros(n)
    c[1:nq] = rig.gauge_mode_weights()  # the twin's own calibration (hidden from controllers)
    tp = rig.true_parameters
    f = np.linspace(0.2, 1.2 * max(tp.omega[:2]) / (2 * math.pi), 6000)
    M = 1j * 2 * math.pi * f[:, None, None] * np.eye(n)[None] - A[None]
    G = np.abs(np.linalg.solve(M, np.broadcast_to(b.reshape(1, n, 1), (f.size, n, 1)))[:, :, 0]
               @ c)
    ev = np.linalg.eigvals(A)
    ev = ev[ev.imag > 1e-6]
    ev = ev[np.argsort(np.abs(ev))]
    return {"clamped_Hz": [w / (2 * math.pi) for w in tp.omega],
            "hub_free_natural_Hz": (np.abs(ev) / (2 * math.pi)).tolist(),
            "hub_free_damped_Hz": (ev.imag / (2 * math.pi)).tolist(),
            "hub_free_damping_ratio": (-ev.real / np.abs(ev)).tolist(),
            "gauge_response_peaks_Hz": f[find_peaks(G)[0]].tolist(),
            "EI_effective_Nm2": float(tp.EI)}


# --- experiments -------------------------------------------------------------------------------
def repeated_free_oscillation(rig, *, inertia: float, duration_s: float = 5.0,
                              locations: Sequence[str] = FREE_OSCILLATION_LOCATIONS,
                              limit_rad: float | None = None, bench: LabBench | None = None
                              ) -> tuple[RepeatedFreeOscillation, dict[str, Run]]:
    """One free oscillation per perturbation location, identified and averaged.

    Each is the stage ``free_oscillation_<location>`` through ``bench`` (the person asked
    to hold the servo and bend the link there).
    """
    bench = bench if bench is not None else LabBench()
    n = int(round(duration_s / rig.sample_time_s))
    limits = SafetyLimits({"alpha": limit_rad}) if limit_rad else None
    runs = {}
    for loc in locations:
        runs[loc] = bench.run(rig, OpenLoop(np.zeros(n)), stage=f"free_oscillation_{loc}",
                              duration_s=duration_s, step=steps.link_free_oscillation(loc),
                              experiment="free_oscillation", limits=limits,
                              prepare_options={"location": loc}, meta={"location": loc})
    rep = identify_repeated([(r.time, r["alpha"]) for r in runs.values()], inertia=inertia,
                            labels=tuple(locations))
    return rep, runs


def dominant_peaks(spectrum: Spectrum, *, count: int = 2, min_frequency_Hz: float = 0.5,
                   max_frequency_Hz: float | None = None,
                   smooth_Hz: float = PEAK_SMOOTHING_HZ) -> list[SpectralPeak]:
    """The ``count`` lowest distinct resonance peaks of a chirp response's spectrum.

    A chirp's amplitude spectrum ripples (the sweep's own spectrum is not flat), so the
    peaks are located on the spectrum smoothed by a ``smooth_Hz`` moving average, as
    local maxima at least 1 Hz apart with a prominence of 5 % of the highest; the value
    reported is the raw spectrum's largest within half a smoothing width.
    """
    from scipy.signal import find_peaks

    f, v = spectrum.frequency_Hz, spectrum.values
    df = spectrum.resolution_Hz
    win = max(1, int(round(smooth_Hz / df)))
    sm = np.convolve(v, np.ones(win) / win, mode="same")
    hi = np.inf if max_frequency_Hz is None else max_frequency_Hz
    band = (f >= min_frequency_Hz) & (f <= hi)
    if not np.any(band):
        return []
    masked = np.where(band, sm, 0.0)
    idx, _ = find_peaks(masked, prominence=0.05 * masked.max(), distance=max(1, int(1.0 / df)))
    out = []
    for k in idx[:count]:
        lo, up = max(0, k - win // 2), min(v.size, k + win // 2 + 1)
        out.append(SpectralPeak(float(f[k]), float(v[lo:up].max()), int(k)))
    return out


def chirp_experiment(rig, *, chirp: Chirp = CHIRP, limit_rad: float | None = None,
                     bench: LabBench | None = None) -> ChirpResult:
    """Chirp voltage into the hub-free rig; amplitude spectrum of alpha and its peaks."""
    bench = bench if bench is not None else LabBench()
    dt = rig.sample_time_s
    u = chirp(sample_times(chirp.duration_s, dt))
    limits = SafetyLimits({"alpha": limit_rad}) if limit_rad else None
    step = steps.motor_stage(rig.lab, f"Chirp: a {chirp.amplitude:g} V sine sweeping from "
                             f"{chirp.start_Hz:g} to {chirp.stop_Hz:g} Hz",
                             duration_s=chirp.duration_s)
    run = bench.run(rig, OpenLoop(u), stage="chirp", duration_s=chirp.duration_s, step=step,
                    experiment="open_loop", limits=limits, meta={"chirp": {
                        "amplitude_V": chirp.amplitude, "start_Hz": chirp.start_Hz,
                        "stop_Hz": chirp.stop_Hz, "duration_s": chirp.duration_s}})
    spec = amplitude_spectrum(run.time, run["alpha"])
    peaks = dominant_peaks(spec, count=2, max_frequency_Hz=chirp.stop_Hz)
    return ChirpResult(run, spec, peaks, chirp)


def _nodes(x: np.ndarray, y: np.ndarray, start: float = 0.05) -> tuple[float, ...]:
    keep = x >= start
    x, y = x[keep], y[keep]
    i = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    return tuple(float(x[j] - y[j] * (x[j + 1] - x[j]) / (y[j + 1] - y[j])) for j in i)


def normalized_shape(y: np.ndarray) -> np.ndarray:
    """A shape scaled to a largest ``|v|`` of 1, tip positive."""
    y = y / np.max(np.abs(y))
    return -y if y[-1] < 0 else y


def mode_shape_experiment(rig, *, mode: int, frequency_rad_s: float, amplitude_V: float,
                          duration_s: float = 8.0, fit_s: float = 3.0,
                          limit_rad: float | None = None,
                          bench: LabBench | None = None) -> ModeShape | None:
    """Drive a sine at ``frequency_rad_s``; the deflection shape from the twin's modes.

    The modal coordinates over the last ``fit_s`` seconds are fitted by a sine at the
    drive frequency (least squares); the shape is the real part of the complex shape in
    its principal phase, normalized.  Returns ``None`` for a rig that cannot report its
    deflection (a real rig: the shape is then observed by eye, as in the lab).
    """
    if not hasattr(rig, "true_state_log"):
        return None
    bench = bench if bench is not None else LabBench()
    dt = rig.sample_time_s
    t = sample_times(duration_s, dt)
    limits = SafetyLimits({"alpha": limit_rad}) if limit_rad else None
    rig.true_state_log = []
    try:
        run = bench.run(rig, OpenLoop(amplitude_V * np.sin(frequency_rad_s * t)),
                        stage=f"mode_shape_{mode}", duration_s=duration_s,
                        experiment="open_loop", limits=limits,
                        meta={"drive_frequency_rad_s": frequency_rad_s,
                              "amplitude_V": amplitude_V})
        states = np.array(rig.true_state_log)
    finally:
        rig.true_state_log = None
    n_modes = (states.shape[1] - 2) // 2
    eta, theta = states[:, 1:1 + n_modes], states[:, 0]
    tt = np.arange(eta.shape[0]) * dt
    periods = max(1, int(fit_s * frequency_rad_s / (2 * math.pi)))
    sel = tt >= tt[-1] - periods * 2 * math.pi / frequency_rad_s
    X = np.column_stack([np.cos(frequency_rad_s * tt[sel]), np.sin(frequency_rad_s * tt[sel]),
                         np.ones(sel.sum())])
    coef = np.linalg.lstsq(X, eta[sel], rcond=None)[0]
    c = coef[0] - 1j * coef[1]  # complex modal amplitudes
    th = np.linalg.lstsq(X, theta[sel], rcond=None)[0]
    L = rig.true_parameters.Ll
    xs = np.linspace(0.0, 1.0, 401)
    roots = beam.clamped_free_roots(c.size)
    W = sum(ci * beam.mode_shape(xs * L, r, L) for ci, r in zip(c, roots, strict=True))
    seen_c = W + xs * L * (th[0] - 1j * th[1])
    measured, seen = (normalized_shape(np.real(z * np.exp(-0.5j * np.angle(np.sum(z**2)))))
                      for z in (W, seen_c))  # each in its principal phase
    theory = normalized_shape(lab_mode_shape(xs * L, roots[mode - 1], L))
    return ModeShape(mode, float(frequency_rad_s), float(amplitude_V), xs, measured, theory,
                     _nodes(xs, measured), tuple(float(v) for v in beam.node_positions(mode)),
                     float(np.degrees(math.hypot(th[0], th[1]))), run, seen, _nodes(xs, seen))


def measured_mode_shape(rig, *, mode: int, frequency_rad_s: float, amplitude_V: float,
                        duration_s: float = MODE_SHAPE_RIG_S, limit_rad: float | None = None,
                        bench: LabBench | None = None) -> ModeShape:
    """Lab 003 Part 3 on any rig, from measured data only (no hidden state).

    The sine runs as the stage ``mode_shape_<mode>``
    (:func:`flexlab.bench.mode_shape.mode_shape_stage`); the person is asked for the
    nodes seen; the shape is eq. 1.25 with ``beta L`` from the measured frequency
    (eq. 1.26), its nodes the ``measured_nodes``; ``hub_amplitude_deg`` is the servo's
    measured amplitude at the drive frequency.
    """
    from flexlab.bench.mode_shape import mode_shape_stage

    limits = SafetyLimits({"alpha": limit_rad}) if limit_rad else None
    shape, run = mode_shape_stage(rig, mode=mode, frequency_rad_s=frequency_rad_s,
                                  amplitude_V=amplitude_V, duration_s=duration_s,
                                  limits=limits, bench=bench)
    return ModeShape(mode, float(frequency_rad_s), float(amplitude_V), shape.x_over_L,
                     shape.shape, shape.theory, shape.nodes, shape.theory_nodes,
                     float(shape.response.get("theta_amplitude_deg", math.nan)), run, None,
                     shape.seen_nodes, basis="measured frequency",
                     response=dict(shape.response), beta_l=shape.beta_l)


# --- simulation from measured initial conditions -----------------------------------------------
def initial_conditions(run: Run, *, n_samples: int = 10) -> np.ndarray:
    """``[theta, alpha, 0, 0]`` averaged over the first samples of a measured run.

    ``alpha`` is taken relative to the zero the controller took on its first reading
    (the gauge offset is not a deflection).
    """
    n = max(1, min(n_samples, run.time.size))
    zero = run.meta.get("controller", {}).get("zeroed_at_start", {}).get("alpha", 0.0)
    return np.array([float(np.mean(run["theta"][:n])), float(np.mean(run["alpha"][:n])) - zero,
                     0.0, 0.0])


def simulate_from_measurement(model, gain, run: Run, *, partial: bool, setpoint,
                              make_controller: Callable[..., Any], lab: str,
                              n_samples: int = 10) -> Run:
    """The closed loop on ``model`` with the measured run's setpoint, from its initial state.

    ``make_controller(gain, setpoint, partial)`` is the stage's controller (the same
    estimate as on the rig)."""
    x0 = initial_conditions(run, n_samples=n_samples)
    dt = float(run.time[1] - run.time[0])
    rig = LinearModelRig(model, lab=lab, sample_time_s=dt, x0=x0)
    duration = float(run.time[-1] + dt)
    ctrl = make_controller(gain, np.asarray(setpoint, dtype=float), partial)
    return run_experiment(rig, ctrl, duration_s=duration, meta={"x0": x0.tolist()})


def filtered_derivative_controller(derivative_cutoff_rad_s) -> Callable[..., Any]:
    """``make_controller`` of :func:`simulate_from_measurement` with the workbook's filtered
    derivatives (the gauge zeroed on its first reading)."""
    def make(gain, setpoint, partial):
        return StateFeedback(gain, positions=("theta", "alpha"), setpoint=setpoint,
                             sample_time_s=1e-3, derivative_cutoff_rad_s=derivative_cutoff_rad_s,
                             partial=partial, zero_at_start=("alpha",))

    return make


# --- everything -----------------------------------------------------------------------------
def run_vibration(*, rig, model, design, stages: Mapping[str, Any], inertia: float,
                  make_controller: Callable[..., Any], lab: str,
                  free_oscillation_s: float = 5.0,
                  limit_rad: float | None = None,
                  say: Callable[[str], None] = lambda m: None,
                  bench: LabBench | None = None) -> VibrationResult:
    """The vibration procedures after the closed-loop stages.

    ``stages`` are the lab's tracking stages (``full_state`` and ``partial_state`` are
    simulated again from their measured initial states, with ``make_controller(gain,
    setpoint, partial)``: the stages' controller).  Returns the typed results;
    their :meth:`~VibrationResult.parts` go into results.json and their runs into the
    data files.  Every experiment on ``rig`` goes through ``bench``.
    """
    bench = bench if bench is not None else LabBench()
    runs: dict[str, Run] = {}
    say("repeated free oscillations: tip, middle, base")
    try:
        rep, free_runs = repeated_free_oscillation(rig, inertia=inertia,
                                                   duration_s=free_oscillation_s,
                                                   limit_rad=limit_rad, bench=bench)
        repeated = RepeatedResult(rep, free_runs)
    except DataError as exc:  # a bad push on a real rig must not lose the closed-loop work
        rep, repeated = None, RepeatedResult(None, {}, str(exc))
    for loc, r in repeated.runs.items():
        runs[f"free_oscillation_{loc}"] = r

    theory = beam_theory(n_modes=3)
    say("chirp experiment and spectrum")
    ch = chirp_experiment(rig, limit_rad=limit_rad, bench=bench)
    runs["chirp"] = ch.run
    twin = twin_modes(rig)

    say("mode shapes: sine at the first two chirp peaks")
    shapes = []
    for i, p in enumerate(ch.peaks[:2]):
        options = {"mode": i + 1, "frequency_rad_s": p.frequency_rad_s,
                   "amplitude_V": MODE_SINE_AMPLITUDES_V[i], "limit_rad": limit_rad,
                   "duration_s": MODE_SINE_DURATION_S, "bench": bench}
        s = (mode_shape_experiment(rig, **options) if hasattr(rig, "true_state_log") else
             measured_mode_shape(rig, **options))
        shapes.append(s)
        runs[f"mode_shape_{i + 1}"] = s.run
    modes = ModesResult(theory, twin, ch, tuple(shapes),
                        rep.average.natural_frequency_rad_s if rep else math.nan)

    say("frequency analysis: bandwidth and margins")
    analyses = {"full_state": analyze_state_feedback(model, design.gain, label="full-state"),
                "partial_state": analyze_state_feedback(model, partial_state_gain(design.gain),
                                                        label="partial-state")}

    say("simulation from the measured initial conditions")
    sims = {}
    for name, partial in (("full_state", False), ("partial_state", True)):
        meas = stages[name].run
        sim = simulate_from_measurement(model, design.gain, meas, partial=partial,
                                        setpoint=meas["setpoint"],
                                        make_controller=make_controller, lab=lab)
        sims[name] = SimulationComparison(meas, sim)
        runs[f"simulation_from_measured_{name}"] = bench.keep(
            f"simulation_from_measured_{name}", sim)
    return VibrationResult(repeated, modes, analyses, sims, runs)
