"""Virtual rig (digital twin) of the Rotary Flexible Link: SRV02 servo + FLEXGAGE link.

The twin is deliberately *not* the lumped design model of
:mod:`flexlab.plants.rotary_flexible_link`.  It simulates what a real unit does:

* **Link.**  An Euler-Bernoulli cantilever clamped to the rotating hub, swinging in
  the horizontal plane (no gravity), with deflection ``w(x, t) = sum_i phi_i(x) eta_i(t)``
  over ``n_modes`` assumed clamped-free modes (:mod:`flexlab.plants.beam`).  With
  ``rho = ml / Ll`` the Lagrangian

  ``T = 1/2 Jeq theta'^2 + 1/2 int_0^L rho (x theta' + w')^2 dx``,
  ``V = 1/2 int_0^L EI (w'')^2 dx``

  gives, for ``q = [theta, eta_1 .. eta_n]``, the constant mass matrix
  ``M = [[Jeq + rho L^3/3, rho int x phi_j], [rho int x phi_i, rho int phi_i phi_j]]``,
  the stiffness ``K = diag(0, EI int phi_i'' phi_j'')`` and ``M q'' + D q' + K q = e_1 Q``.
  ``D`` holds modal damping ``zeta_i`` on the clamped modes and, on the hub,
  ``Beq`` plus the motor's back-emf damping.
* **Hub torque.**  ``Q = eta_g Kg eta_m kt (Vm - Kg km theta') / Rm - Beq theta'
  - Tc tanh(theta' / eps)`` (workbook 000 eq. 2.9 via :mod:`flexlab.plants.srv02`, plus
  Coulomb friction at the load gear).  The friction is smoothed with ``tanh`` rather
  than modelled as stick-slip: it keeps the right-hand side continuous, so fixed-step
  integration needs no event detection and stays fast and reproducible, while the
  effect students see -- a dead band of about ``Tc / 0.128 N*m/V ~ 0.1-0.2 V`` and a
  speed-independent drag -- is reproduced; below ``Tc`` the hub creeps at
  ``eps atanh(|tau| / Tc)``, a few tenths of a degree per second.
* **Integration.**  Substeps of at most 125 us: the linear dynamics are propagated
  exactly (matrix exponentials computed once), the friction torque is held over each
  substep at its value for the hub speed at the substep's start, and a sample's
  substeps collapse into one matrix product plus a short scalar recurrence.
* **Sensors.**  ``theta`` from a 4096-count quadrature encoder on the load gear (zero
  at the start, edge phase unknown).  ``alpha`` from the strain gauge at the link root,
  which senses ``w''(0, t)``; it is calibrated so that for a pure first-mode deflection
  the reading equals the tip angle ``w(L)/L``, hence mode ``i`` appears with the weight
  ``phi_i''(0) phi_1(L) / (L phi_1''(0))`` -- mode 2 about 6.3 times, mode 3 about 17.5
  times its tip angle, with alternating sign -- then the unit's gain error and offset,
  white noise and 16-bit quantization over +/-10 V are applied.
* **Signs.**  ``theta`` and ``alpha`` are positive counter-clockwise; a positive
  voltage turns the servo CCW; ``w`` is positive in the CCW direction, so a CCW hub
  acceleration bends the link back and ``alpha`` goes negative first, as in the
  lumped model (``B = [0, 0, +, -]``).

The "true" stiffness is defined through the lumped model: the beam's effective ``EI``
is chosen so that the first *clamped* mode satisfies ``Jl omega_1^2 = Ks`` with
``Jl = ml Ll^2 / 3``.  A free-oscillation experiment with the hub held therefore
identifies exactly ``Ks`` (up to the tiny damping shift), and ``Bl = 2 zeta_1 omega_1 Jl``.

Because the gauge sees modes 2 and 3 amplified (and mode 2 with the opposite sign),
a link-rate estimate differentiated from ``alpha`` with a wide filter feeds these modes
back (spillover) and can destabilize a full-state controller designed on the lumped
model, as on the real unit; the link-rate filter must roll off well below mode 2
(about 18 Hz).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.linalg import eigh, expm

from flexlab.params.catalog import ROTARY_FLEXIBLE_LINK, SRV02_IO
from flexlab.plants import beam
from flexlab.plants.srv02 import back_emf_damping, torque_gain
from flexlab.rigs.link_parameters import TwinParameters, is_int
from flexlab.rigs.simulated import TwinRig, check_experiment
from flexlab.sim.twin_formulas import smooth_ramp

__all__ = ["TwinParameters", "VirtualFlexibleLinkRig"]

_GAUGE_RAD_PER_V = float(SRV02_IO["gauge_rad_per_V"])
_ENCODER_COUNTS = int(SRV02_IO["encoder_counts_per_rev"])
_ADC_RANGE_V = float(SRV02_IO["adc_range_V"])
_ADC_BITS = int(SRV02_IO["adc_bits"])
#: Longest integration substep (s); keeps the explicit friction term well resolved.
_MAX_SUBSTEP_S = 1.25e-4
_DEG = math.pi / 180.0


def _first_order(M: np.ndarray, D: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A`` of ``[q, q']' = A [q, q'] + b f`` for ``M q'' + D q' + K q = e_1 f``, and ``b``."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])
    return A, np.concatenate([np.zeros(n), Minv[:, 0]])


class VirtualFlexibleLinkRig(TwinRig):
    """Simulated Rotary Flexible Link unit implementing :class:`flexlab.rigs.base.Rig`.

    Takes the keywords of every :class:`~flexlab.rigs.simulated.TwinRig` (used as
    shown there) and two of its own; ``seed`` draws the parameters with
    :meth:`TwinParameters.draw` and seeds the sensor noise, ``sample_time_s`` lies in
    [1e-5, 0.1] s, and ``true_parameters`` needs at least ``n_modes`` damping ratios.

    Parameters
    ----------
    n_modes : int
        Number of assumed link modes (>= 2).
    noise : bool
        ``False`` removes the gauge's white noise (quantization, gain error and offset
        stay: they are properties of the unit, not noise).
    """

    lab = ROTARY_FLEXIBLE_LINK
    sensor_names = ("theta", "alpha")
    TWIN_KIND = "link"
    max_voltage_V = float(SRV02_IO["max_voltage_V"])
    #: Experiments and the options each accepts.
    EXPERIMENTS: dict[str, tuple[str, ...]] = {
        "closed_loop": (), "open_loop": (),
        "free_oscillation": ("release_time_s", "location", "tip_deflection_deg", "ramp_time_s"),
    }
    #: Where the user pushes the link, as a fraction of its length.
    LOAD_LOCATIONS = {"tip": 1.0, "middle": 0.5, "base": 0.2}
    #: Default tip deflection per location (deg): about the same root strain, ~9 deg
    #: on the gauge, since a push near the base bends the root more per tip degree.
    DEFAULT_TIP_DEFLECTION_DEG = {"tip": 10.0, "middle": 6.0, "base": 3.5}

    def __init__(self, *, seed: int = 0, sample_time_s: float = 1e-3, n_modes: int = 3,
                 true_parameters: TwinParameters | None = None, noise: bool = True,
                 compiled: bool = True) -> None:
        if not is_int(n_modes) or n_modes < 2:
            raise ValueError(f"n_modes must be an integer >= 2; got {n_modes!r}")
        dt = float(sample_time_s)
        if not (math.isfinite(dt) and 1e-5 <= dt <= 0.1):
            raise ValueError(f"sample_time_s must lie in [1e-5, 0.1] s; got {sample_time_s!r}")
        if not is_int(seed):
            raise ValueError(f"seed must be an integer; got {seed!r}")
        n = int(n_modes)
        if true_parameters is None:
            tp = TwinParameters.draw(int(seed), n)
        elif isinstance(true_parameters, TwinParameters):
            if len(true_parameters.zeta) < n:
                raise ValueError(f"true_parameters has {len(true_parameters.zeta)} damping "
                                 f"ratios; n_modes={n} needs at least {n}")
            tp = dataclasses.replace(true_parameters, zeta=true_parameters.zeta[:n])
        else:
            raise ValueError("true_parameters must be a TwinParameters or None")
        self.seed = int(seed)
        self.sample_time_s = dt
        self.n_modes = n
        self.noise = bool(noise)
        self.true_parameters = tp
        self.voltage_V = 0.0
        self.commanded_voltage_V = 0.0
        self._build_model()
        self._noise_rng = np.random.default_rng([self.seed, 0x6E6F6973])
        self._noise = np.zeros(0)
        self._noise_i = 0
        self._noise_ahead: list[np.ndarray] = []  # blocks drawn for a compiled run, not yet used
        #: Let :func:`flexlab.rigs.loop.run_experiment` run experiments compiled.
        self.compiled = bool(compiled)
        #: Set to a list to log the simulated state (the layout of :meth:`linear_matrices`:
        #: ``theta``, the modal coordinates, their rates) at every sample, before the
        #: step; an analysis extra no controller sees, kept by compiled runs too.
        self.true_state_log: list[np.ndarray] | None = None
        self.experiment = "closed_loop"
        self._reset()

    # --- model ------------------------------------------------------------------
    def _build_model(self) -> None:
        tp, n, dt = self.true_parameters, self.n_modes, self.sample_time_s
        L, rho = tp.Ll, tp.mass_per_length
        ints = beam.modal_integrals(n, L)
        self._integrals = ints
        nq = n + 1
        M = np.zeros((nq, nq))
        M[0, 0] = tp.Jeq + rho * L**3 / 3.0
        M[0, 1:] = M[1:, 0] = rho * ints.first_moment
        M[1:, 1:] = rho * ints.mass
        K = np.zeros((nq, nq))
        K[1:, 1:] = tp.EI * ints.stiffness
        # Modal damping on the clamped modes: D_eta = M V diag(2 zeta w) V^T M with
        # mass-normalized eigenvectors V, so each clamped mode has exactly its zeta.
        w2, V = eigh(K[1:, 1:], M[1:, 1:])
        MV = M[1:, 1:] @ V
        D = np.zeros((nq, nq))
        D[1:, 1:] = MV @ np.diag(2.0 * np.array(tp.zeta) * np.sqrt(w2)) @ MV.T
        motor = {k: getattr(tp, k) for k in ("Rm", "kt", "km", "Kg", "eta_g", "eta_m")}
        self._torque_per_volt = torque_gain(motor)
        D[0, 0] = tp.Beq + back_emf_damping(motor)
        self._M, self._K, self._D = M, K, D

        nx = 2 * nq
        A, b = _first_order(M, D, K)
        self._A, self._b_torque = A, b

        # Substeps: exact propagation of the linear part over h, torque held per substep.
        N = max(4, math.ceil(dt / _MAX_SUBSTEP_S - 1e-9))
        h = dt / N
        aug = np.zeros((nx + 1, nx + 1))
        aug[:nx, :nx] = A * h
        aug[:nx, nx] = b * h
        E = expm(aug)
        Ah, gh = E[:nx, :nx], E[:nx, nx]
        powers = [np.eye(nx)]
        for _ in range(N):
            powers.append(powers[-1] @ Ah)
        idx = nq  # row of theta_dot
        self._substeps = N
        # One product gives the free response at the end of the sample and the hub
        # speed at the start of every substep.
        self._S = np.vstack([powers[N], np.array([powers[j][idx] for j in range(N)])])
        self._G = np.column_stack([powers[N - 1 - j] @ gh for j in range(N)])
        self._g_sum = self._G.sum(axis=1)
        e = [float((powers[m] @ gh)[idx]) for m in range(N)]
        # Row j: effect on the speed at substep j of the torques of substeps j-1, .., 0.
        self._e_rows = [e[j - 1::-1] if j else [] for j in range(N)]
        self._nx, self._nq = nx, nq

        # Hub held: theta = theta_dot = 0, modes alone, embedded in the full state.
        keep = np.r_[1:nq, nq + 1:nx]
        self._Ad_clamped = np.zeros((nx, nx))
        self._Ad_clamped[np.ix_(keep, keep)] = expm(_first_order(M[1:, 1:], D[1:, 1:],
                                                                 K[1:, 1:])[0] * dt)

        # Sensors: gauge calibrated on mode 1 (reading = tip angle for a pure mode 1).
        cal = ints.tip[0] / (L * ints.root_curvature[0])
        self._gauge_weights = [float(cal * c) for c in ints.root_curvature]
        self._tip_weights = [float(t / L) for t in ints.tip]
        self._encoder_step = 2.0 * math.pi / _ENCODER_COUNTS
        self._adc_lsb = 2.0 * _ADC_RANGE_V / 2**_ADC_BITS
        self._adc_codes = 2**_ADC_BITS - 1

    def _reset(self) -> None:
        self._x = np.zeros(self._nx)
        self._k = 0
        self._clamped = False
        self._release_sample = 0
        self._ramp_time = 0.0
        self._eta_release = np.zeros(self.n_modes)
        self.voltage_V = 0.0
        self.commanded_voltage_V = 0.0
        self._reading: dict[str, float] | None = None
        self._broken = False

    # --- Rig protocol -------------------------------------------------------------
    def prepare(self, experiment: str, **options: Any) -> None:
        """Set the unit up for an experiment; time restarts at 0 with the link at rest.

        Parameters
        ----------
        experiment : {"closed_loop", "open_loop", "free_oscillation"}
            ``closed_loop`` and ``open_loop``: hub free, everything at rest.
            ``free_oscillation``: the load gear is held (``theta = 0``), the link is
            bent by hand -- smoothly, from straight, over ``ramp_time_s`` -- held, and
            released at rest at ``release_time_s``.
        **options
            For ``free_oscillation`` only:

            ``release_time_s`` (float, default 0.5)
                When the link is let go.
            ``location`` ({"tip", "middle", "base"}, default "tip")
                Where the bending point load acts: at ``L``, ``L/2`` or ``0.2 L``.  The
                closer to the base, the more the higher modes are excited.
            ``tip_deflection_deg`` (float)
                Tip angle ``w(L)/L`` at release, positive CCW; default 10, 6 and 3.5 deg
                for tip, middle and base, which all give about 9 deg on the gauge.
            ``ramp_time_s`` (float, default ``min(0.3, release_time_s)``)
                Duration of the bending before the hold.

        Raises
        ------
        ValueError
            For an unknown experiment, an unknown option or a bad option value.
        """
        check_experiment(experiment, options, self.EXPERIMENTS)
        self._reset()
        self.experiment = "closed_loop"  # what the reset state is, should the next step fail
        if experiment == "free_oscillation":
            self._prepare_free_oscillation(**options)
        self.experiment = experiment

    def _prepare_free_oscillation(self, *, release_time_s: float = 0.5,
                                  location: str = "tip",
                                  tip_deflection_deg: float | None = None,
                                  ramp_time_s: float | None = None) -> None:
        if location not in self.LOAD_LOCATIONS:
            raise ValueError(f"unknown location {location!r}; valid locations: "
                             f"{', '.join(self.LOAD_LOCATIONS)}")
        release = float(release_time_s)
        if not (math.isfinite(release) and release >= 0):
            raise ValueError(f"release_time_s must be >= 0; got {release_time_s!r}")
        ramp = min(0.3, release) if ramp_time_s is None else float(ramp_time_s)
        if not (math.isfinite(ramp) and 0 <= ramp <= release):
            raise ValueError(f"ramp_time_s must lie in [0, release_time_s={release:g}]; "
                             f"got {ramp_time_s!r}")
        tip_deg = (self.DEFAULT_TIP_DEFLECTION_DEG[location] if tip_deflection_deg is None
                   else float(tip_deflection_deg))
        if not (math.isfinite(tip_deg) and abs(tip_deg) <= 20.0):
            raise ValueError(f"tip_deflection_deg must lie in [-20, 20]; got {tip_deg!r}")
        L = self.true_parameters.Ll
        a = self.LOAD_LOCATIONS[location] * L
        eta = beam.project_onto_modes(lambda x: beam.static_point_load_deflection(x, a, L),
                                      self.n_modes, L, breakpoints=(a,))
        # Scale so the modal (truncated) shape has exactly the requested tip angle.
        eta *= tip_deg * _DEG / float(np.dot(self._tip_weights, eta))
        self._clamped = True
        self._release_sample = round(release / self.sample_time_s)
        self._ramp_time = ramp
        self._eta_release = eta
        self._hold(0)
        self._options = {"release_time_s": self._release_sample * self.sample_time_s,
                         "location": location, "tip_deflection_deg": tip_deg,
                         "ramp_time_s": ramp}

    def _hold(self, k: int) -> None:
        """Impose the hand-held shape at sample ``k`` (before the release)."""
        s, sdot = smooth_ramp(k * self.sample_time_s, self._ramp_time)
        n, nq = self.n_modes, self._nq
        self._x[:] = 0.0
        self._x[1:nq] = s * self._eta_release
        self._x[nq + 1:nq + 1 + n] = sdot * self._eta_release

    def read(self) -> dict[str, float]:
        """Encoder angle and strain-gauge angle at the current sample (rad).

        Returns NaN for both when the simulated state is not finite.
        """
        if self._reading is None:
            self._reading = self._measure()
        return dict(self._reading)

    def wait(self) -> None:
        """Advance the simulation by exactly one sample period."""
        if self.true_state_log is not None:
            self.true_state_log.append(self._x.copy())
        k = self._k + 1
        if self._broken or not math.isfinite(self.voltage_V):
            # A non-finite state stays non-finite; skip the arithmetic (and its warnings).
            self._broken = True
            self._x.fill(math.nan)
        elif self._clamped:
            if k <= self._release_sample:
                self._hold(k)
            else:
                self._x = self._Ad_clamped @ self._x
        else:
            self._x = self._step_free(self._x, self.voltage_V)
        self._k = k
        self._reading = None
        self._noise_i += 1

    def _step_free(self, x: np.ndarray, voltage: float) -> np.ndarray:
        tau_v = self._torque_per_volt * voltage
        tc = self.true_parameters.coulomb_torque
        if tc == 0.0:
            return self._S[:self._nx] @ x + self._g_sum * tau_v
        y = self._S @ x
        inv_eps = 1.0 / self.true_parameters.coulomb_velocity
        tanh, mul = math.tanh, operator.mul
        u: list[float] = []
        for speed, row in zip(y[self._nx:].tolist(), self._e_rows, strict=True):
            speed += sum(map(mul, row, u))  # the earlier substeps' torques
            u.append(tau_v - tc * tanh(speed * inv_eps))
        return y[:self._nx] + self._G @ u

    def provenance(self) -> dict[str, Any]:
        """Kind, seed, model settings and the true parameters of this unit."""
        tp = self.true_parameters
        out: dict[str, Any] = {
            "kind": "virtual", "lab": self.lab, "seed": self.seed, "n_modes": self.n_modes,
            "sample_time_s": self.sample_time_s, "substeps": self._substeps,
            "noise": self.noise, "experiment": self.experiment,
            "model": "Euler-Bernoulli link, clamped-free assumed modes on a rotating hub; "
                     "SRV02 voltage-torque eq. 2.9; viscous + tanh-smoothed Coulomb friction",
            "sensors": {"encoder_counts_per_rev": _ENCODER_COUNTS,
                        "gauge_rad_per_V": _GAUGE_RAD_PER_V, "adc_bits": _ADC_BITS,
                        "adc_range_V": _ADC_RANGE_V,
                        "gauge_noise_V": tp.gauge_noise_V if self.noise else 0.0},
            "true_parameters": tp.as_dict(),
        }
        if self.experiment == "free_oscillation":
            out["free_oscillation"] = dict(self._options)
        return out

    # --- sensors --------------------------------------------------------------------
    def _next_noise(self) -> float:
        if self._noise_i >= self._noise.size:
            self._noise = (self._noise_ahead.pop(0) if self._noise_ahead
                           else self._noise_rng.standard_normal(4096))
            self._noise_i = 0
        return float(self._noise[self._noise_i])

    def noise_values(self, reads: int, *, waits: int | None = None,
                     use: bool = False) -> np.ndarray:
        """The gauge noise of the next ``reads`` samples, each read once, as :meth:`read` draws it.

        The values come from the unit's generator in the order the Python loop uses
        them (blocks of 4096, one value per sample).  With ``use`` they are consumed as
        ``reads`` readings and ``waits`` (default ``reads``) sample advances would
        consume them; otherwise the stream is left where it was (blocks drawn ahead
        are kept for later).  This is how a compiled run gets bit-identical noise.
        """
        waits = reads if waits is None else waits
        buf, i, taken = self._noise, self._noise_i, 0
        out = np.empty(reads)
        k = 0
        while k < reads:
            if i >= buf.size:
                if taken == len(self._noise_ahead):
                    self._noise_ahead.append(self._noise_rng.standard_normal(4096))
                buf, i = self._noise_ahead[taken], 0
                taken += 1
            c = min(buf.size - i, reads - k)
            out[k:k + c] = buf[i:i + c]
            k, i = k + c, i + c
        if use:
            self._noise, self._noise_i = buf, i - (reads - waits)
            del self._noise_ahead[:taken]
        return out

    def _measure(self) -> dict[str, float]:
        tp = self.true_parameters
        noise = self._next_noise()  # one draw per sample, however often read() is called
        xs = self._x.tolist()
        theta = xs[0]
        alpha = 0.0
        for w, eta in zip(self._gauge_weights, xs[1:self._nq], strict=True):
            alpha += w * eta
        if not (math.isfinite(theta) and math.isfinite(alpha)):
            return {"theta": math.nan, "alpha": math.nan}
        q = self._encoder_step
        counts = math.floor(theta / q + tp.encoder_phase)
        volts = (tp.gauge_gain * alpha + tp.gauge_offset) / _GAUGE_RAD_PER_V
        if self.noise:
            volts += tp.gauge_noise_V * noise
        code = min(max(round((volts + _ADC_RANGE_V) / self._adc_lsb), 0), self._adc_codes)
        volts_q = code * self._adc_lsb - _ADC_RANGE_V
        return {"theta": counts * q, "alpha": volts_q * _GAUGE_RAD_PER_V}

    # --- analysis extras (not visible to a controller) --------------------------------
    def _shape(self, eta: np.ndarray) -> Callable[[float | np.ndarray], np.ndarray]:
        L = self.true_parameters.Ll
        roots = self._integrals.beta_l

        def w(x: float | np.ndarray) -> np.ndarray:
            return sum(e * beam.mode_shape(x, r, L) for e, r in zip(eta, roots, strict=True))

        return w

    def true_state(self) -> dict[str, Any]:
        """The simulated state: hub angle and rate, modal coordinates, true link angles.

        Returns
        -------
        dict
            ``theta`` (rad), ``theta_dot`` (rad/s), ``modal_coordinates`` and
            ``modal_velocities`` (m, m/s), ``alpha_tip`` (``w(L)/L``, rad),
            ``alpha_gauge_ideal`` (noise-free, perfectly calibrated gauge reading, rad),
            ``deflection`` (callable ``w(x)`` in m for this instant), ``time_s``.
        """
        nq = self._nq
        eta = self._x[1:nq].copy()
        return {
            "theta": float(self._x[0]),
            "theta_dot": float(self._x[nq]),
            "modal_coordinates": eta,
            "modal_velocities": self._x[nq + 1:].copy(),
            "alpha_tip": float(np.dot(self._tip_weights, eta)),
            "alpha_gauge_ideal": float(np.dot(self._gauge_weights, eta)),
            "deflection": self._shape(eta),
            "time_s": self.time_s,
        }

    def set_state(self, *, theta: float | None = None, theta_dot: float | None = None,
                  modal_coordinates: Any = None, modal_velocities: Any = None) -> None:
        """Overwrite parts of the simulated state (initial conditions for analysis)."""
        nq = self._nq
        if theta is not None:
            self._x[0] = float(theta)
        if theta_dot is not None:
            self._x[nq] = float(theta_dot)
        for value, sl in ((modal_coordinates, slice(1, nq)),
                          (modal_velocities, slice(nq + 1, 2 * nq))):
            if value is not None:
                arr = np.asarray(value, dtype=float)
                if arr.shape != (self.n_modes,):
                    raise ValueError(f"expected {self.n_modes} modal values; got {arr.shape}")
                self._x[sl] = arr
        self._broken = not bool(np.all(np.isfinite(self._x)))
        self._reading = None

    def gauge_mode_weights(self) -> np.ndarray:
        """Ideal gauge reading (rad) per unit of each modal coordinate (m), for analysis.

        The reading is ``sum_i weight_i eta_i`` before gain error, offset, noise and
        quantization; with :meth:`linear_matrices` it gives the exact frequency response
        from voltage to the gauge.
        """
        return np.array(self._gauge_weights)

    def linear_matrices(self) -> dict[str, np.ndarray]:
        """Continuous-time matrices of the hub-free linear part (friction excluded).

        Returns
        -------
        dict
            ``M, D, K`` (second-order form, ``q = [theta, eta]``), ``A`` and
            ``B_torque`` (state ``[q, q']``, input: hub torque) and ``B_voltage``.
        """
        return {"M": self._M.copy(), "D": self._D.copy(), "K": self._K.copy(),
                "A": self._A.copy(), "B_torque": self._b_torque.copy(),
                "B_voltage": self._b_torque * self._torque_per_volt}
