"""The benchmark cases: flexlab side by side with python-control and scipy.

Every case returns a list of :class:`Row`.  In each case the first ``flexlab`` row is
the one the references are compared with: ``ratio`` is flexlab's best time divided by
the reference's best time (above 1: flexlab is slower), and ``max_abs_diff`` is the
largest absolute difference between the reference's result and flexlab's, so that the
two did the same work.  ``info`` rows have no reference.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal
from scipy.integrate import solve_ivp
from timing import Timing, measure

import control
from flexlab.analysis.step_metrics import step_metrics, tracking_metrics
from flexlab.control.state_feedback import OpenLoop, StateFeedback
from flexlab.design.lqr import lqr
from flexlab.labs.rotary_flexible_link import DEFAULT_DERIVATIVE_CUTOFFS_RAD_S, LabConfig, run_lab
from flexlab.params.catalog import rotary_flexible_link_nominal
from flexlab.plants import rotary_flexible_link as plant
from flexlab.rigs.loop import run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig
from flexlab.signals import SquareWave, Step, sample_times

DT = 1e-3  # s, the labs' sample time
DURATION_S = 10.0
VMAX = 10.0
Q_DIAG = (500.0, 1000.0, 4.0, 0.5)
R_WEIGHT = 1.0
LAB = "rotary-flexible-link"


@dataclass(frozen=True)
class Settings:
    """How many times to repeat each kind of measurement."""

    quick: bool

    @property
    def micro(self) -> dict[str, float]:
        """Sub-millisecond calls: batches of at least ``min_batch_s``."""
        return {"repeat": 5, "min_batch_s": 0.005} if self.quick else \
            {"repeat": 15, "min_batch_s": 0.02}

    @property
    def loop(self) -> int:
        """Repeats of a ~10-300 ms call."""
        return 3 if self.quick else 7

    @property
    def slow(self) -> int:
        """Repeats of a ~1 s call (0: the warm-up call is the only measurement)."""
        return 0 if self.quick else 3


@dataclass
class Row:
    """One measured implementation of one case."""

    case: str
    label: str
    kind: str  # "flexlab", "reference" or "info"
    timing: Timing | None
    max_abs_diff: float | None = None
    diff_of: str = ""
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    ratio: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"case": self.case, "label": self.label, "kind": self.kind,
                "timing": self.timing.to_dict() if self.timing else None,
                "ratio_flexlab_over_this": self.ratio, "max_abs_diff": self.max_abs_diff,
                "diff_of": self.diff_of, "note": self.note, "extra": self.extra}


def _time(fn: Callable[[], Any], settings: Settings, kind: str = "micro"):
    if kind == "micro":
        return measure(fn, **settings.micro)
    return measure(fn, repeat=settings.loop if kind == "loop" else settings.slow)


def _maxdiff(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


# --- shared problem ---------------------------------------------------------------------
class Problem:
    """The 4-state link model, its LQR gain, the setpoint, and the discretized matrices."""

    def __init__(self) -> None:
        import time

        params = rotary_flexible_link_nominal()
        t0 = time.perf_counter()
        self.model = plant.linear_model(params)  # first call derives the model with sympy
        self.cold_model_s = time.perf_counter() - t0
        self.params = params
        self.Q = np.diag(Q_DIAG)
        self.R = np.array([[R_WEIGHT]])
        self.design = lqr(self.model, Q=self.Q, R=self.R)
        self.K = self.design.K[0].copy()
        disc = self.model.discretize(DT)
        self.Ad, self.Bd = np.array(disc.A), np.array(disc.B[:, 0])
        self.t = sample_times(DURATION_S, DT)
        self.wave = SquareWave(amplitude=math.radians(30.0), frequency_Hz=0.33,
                               rate_limit_per_s=math.radians(286.5))
        self.r = self.wave(self.t)
        # the same wave without the rate limit: large enough to saturate the amplifier
        self.r_sharp = SquareWave(amplitude=math.radians(30.0), frequency_Hz=0.33)(self.t)
        self.full_model = self.model.with_outputs(np.eye(4), np.zeros((4, 1)),
                                                  outputs=self.model.states)


class FullStateFeedback:
    """``u = K (x_d - x)`` on exact state readings (the flexlab Controller protocol)."""

    def __init__(self, gain: np.ndarray, setpoint: np.ndarray) -> None:
        self.k = [float(v) for v in gain]
        self.setpoint = setpoint.tolist()

    def reset(self) -> None:
        pass

    def step(self, k: int, readings: dict[str, float]) -> tuple[float, dict[str, float]]:
        ref = self.setpoint[k]
        k1, k2, k3, k4 = self.k
        u = (k1 * (ref - readings["theta"]) - k2 * readings["alpha"]
             - k3 * readings["theta_dot"] - k4 * readings["alpha_dot"])
        return u, {"setpoint": ref}


def _states_of(run) -> np.ndarray:
    return np.column_stack([run[n] for n in ("theta", "alpha", "theta_dot", "alpha_dot")])


# --- 1. LQR -----------------------------------------------------------------------------
def case_lqr(p: Problem, s: Settings) -> list[Row]:
    A, B, Q, R = p.model.A, p.model.B, p.Q, p.R
    name = "1 LQR (4 states)"
    t_fx, d = _time(lambda: lqr(p.model, Q=Q, R=R), s)
    K = d.K
    slycot = importlib.util.find_spec("slycot") is not None
    t_ct, (K_ct, _, _) = _time(lambda: control.lqr(A, B, Q, R), s)

    def scipy_lqr():
        S = scipy.linalg.solve_continuous_are(A, B, Q, R)
        return np.linalg.solve(R, B.T @ S)

    t_sp, K_sp = _time(scipy_lqr, s)

    def hamiltonian_lqr():
        # stable invariant subspace of the 8x8 Hamiltonian, by eigenvectors
        n = A.shape[0]
        Rinv_Bt = np.linalg.solve(R, B.T)
        H = np.block([[A, -B @ Rinv_Bt], [-Q, -A.T]])
        w, V = np.linalg.eig(H)
        Vs = V[:, w.real < 0]
        S = np.real(Vs[n:] @ np.linalg.inv(Vs[:n]))
        return Rinv_Bt @ ((S + S.T) / 2)

    t_h, K_h = _time(hamiltonian_lqr, s)
    ct_method = "slycot" if slycot else "scipy (slycot not installed)"
    return [
        Row(name, "flexlab.design.lqr", "flexlab", t_fx,
            note="checks weights, controllability rank (SVD), closed-loop poles"),
        Row(name, f"control.lqr [{ct_method}]", "reference", t_ct, _maxdiff(K_ct, K), "K"),
        Row(name, "scipy solve_continuous_are + solve", "reference", t_sp, _maxdiff(K_sp, K), "K"),
        Row(name, "numpy eig of the Hamiltonian", "reference", t_h, _maxdiff(K_h, K), "K",
            note="hand-written; no checks"),
    ]


# --- 2. ZOH -------------------------------------------------------------------------------
def case_zoh(p: Problem, s: Settings) -> list[Row]:
    m = p.model
    name = "2 exact ZOH (dt=1 ms)"
    t_fx, d = _time(lambda: m.discretize(DT), s)
    sys_c = m.to_control()
    t_ct, d_ct = _time(lambda: control.sample_system(sys_c, DT, method="zoh"), s)
    abcd = (m.A, m.B, m.C, m.D)
    t_sp, d_sp = _time(lambda: scipy.signal.cont2discrete(abcd, DT, method="zoh"), s)

    def diff(Ad, Bd) -> float:
        return max(_maxdiff(Ad, d.A), _maxdiff(Bd, d.B))

    return [
        Row(name, "LinearModel.discretize", "flexlab", t_fx,
            note="expm of the augmented matrix; builds a validated LinearModel"),
        Row(name, "control.sample_system(zoh)", "reference", t_ct, diff(d_ct.A, d_ct.B), "Ad, Bd"),
        Row(name, "scipy.signal.cont2discrete(zoh)", "reference", t_sp,
            diff(d_sp[0], d_sp[1]), "Ad, Bd"),
    ]


# --- 3. closed loop -------------------------------------------------------------------------
def _numpy_loop(p: Problem, vmax: float, r=None) -> tuple[np.ndarray, np.ndarray]:
    Ad, Bd, k = p.Ad, p.Bd, p.K
    r = p.r if r is None else r
    n = r.size
    x = np.zeros(4)
    X = np.empty((n, 4))
    U = np.empty(n)
    for i in range(n):
        X[i] = x
        u = k[0] * r[i] - k @ x
        u = min(max(u, -vmax), vmax)
        U[i] = u
        x = Ad @ x + Bd * u
    return X, U


def _control_interconnect(p: Problem):
    xn = [f"x[{i}]" for i in range(4)]
    plant_d = control.ss(p.Ad, p.Bd[:, None], np.eye(4), np.zeros((4, 1)), DT,
                         inputs=["u"], outputs=xn, name="plant")
    gain = np.concatenate([[p.K[0]], -p.K])[None, :]
    ctrl = control.ss(np.zeros((0, 0)), np.zeros((0, 5)), np.zeros((1, 0)), gain, DT,
                      inputs=["r", *xn], outputs=["v"], name="ctrl")
    sat = control.nlsys(None, lambda t, x, u, params: np.clip(u, -VMAX, VMAX),
                        inputs=["v"], outputs=["u"], dt=DT, name="sat")
    return control.interconnect([plant_d, ctrl, sat], inplist=["r"], outlist=[*xn, "u"],
                                name="closed_loop")


def _control_nlsys(p: Problem):
    Ad, Bd, k = p.Ad, p.Bd, p.K

    def update(t, x, u, params):
        v = min(max(k[0] * u[0] - k @ x, -VMAX), VMAX)
        return Ad @ x + Bd * v

    return control.nlsys(update, lambda t, x, u, params: x, inputs=["r"], outputs=4, states=4,
                         dt=DT, name="closed_loop_nl")


def _solve_ivp_zoh(p: Problem) -> np.ndarray:
    A, B, k, r = p.model.A, p.model.B[:, 0], p.K, p.r

    def f(t, x, u):
        return A @ x + B * u

    x = np.zeros(4)
    X = np.empty((r.size, 4))
    for i in range(r.size):
        X[i] = x
        u = min(max(k[0] * r[i] - k @ x, -VMAX), VMAX)
        x = solve_ivp(f, (0.0, DT), x, method="RK45", args=(u,), rtol=1e-10, atol=1e-12).y[:, -1]
    return X


def case_loop_full_state(p: Problem, s: Settings) -> list[Row]:
    name = "3a closed loop 10 s, sat., full state"

    def flexlab_run(r=p.r):
        rig = LinearModelRig(p.full_model, lab=LAB, sample_time_s=DT, max_voltage_V=VMAX,
                             compiled=False)
        return run_experiment(rig, FullStateFeedback(p.K, r), duration_s=DURATION_S)

    t_fx, run = _time(flexlab_run, s, "loop")
    X = _states_of(run)
    t_np, (X_np, U_np) = _time(lambda: _numpy_loop(p, VMAX), s, "loop")
    # accuracy only: the sharp square wave, which drives the amplifier into saturation
    X_sharp = _states_of(flexlab_run(p.r_sharp))
    X_sharp_np, U_sharp = _numpy_loop(p, VMAX, p.r_sharp)
    sharp_nl = control.input_output_response(_control_nlsys(p), p.t, p.r_sharp).outputs.T
    sharp = {"saturated_fraction": float(np.mean(np.abs(U_sharp) >= VMAX)),
             "diff_numpy": _maxdiff(X_sharp_np, X_sharp),
             "diff_control_nlsys": _maxdiff(sharp_nl, X_sharp)}
    cl = _control_interconnect(p)
    t_ic, resp = _time(lambda: control.input_output_response(cl, p.t, p.r), s, "slow")
    nl = _control_nlsys(p)
    t_nl, resp_nl = _time(lambda: control.input_output_response(nl, p.t, p.r), s, "slow")
    t_ivp, X_ivp = _time(lambda: _solve_ivp_zoh(p), s, "slow")
    umax = float(np.max(np.abs(U_np)))
    sat_frac = float(np.mean(np.abs(U_np) >= VMAX))
    diff_of = "x trajectory (rad, rad/s)"
    return [
        Row(name, "flexlab run_experiment + LinearModelRig", "flexlab", t_fx,
            note=f"u = K(x_d - x) on exact state readings; max|u| = {umax:.2f} V "
                 f"({100 * sat_frac:.1f} % saturated); without the rate limit "
                 f"{100 * sharp['saturated_fraction']:.1f} % saturated and max|diff| "
                 f"{sharp['diff_numpy']:.1e} (numpy), {sharp['diff_control_nlsys']:.1e} (nlsys)",
            extra={"max_abs_voltage_V": umax, "saturated_fraction": sat_frac,
                   "voltage_diff_vs_numpy": _maxdiff(run["voltage"], U_np),
                   "sharp_square_wave_check": sharp}),
        Row(name, "numpy exact-ZOH loop (plain Python)", "reference", t_np, _maxdiff(X_np, X),
            diff_of),
        Row(name, "control interconnect + input_output_response", "reference", t_ic,
            _maxdiff(resp.outputs[:4].T, X), diff_of,
            note="discrete plant, static gain, saturation nlsys"),
        Row(name, "control nlsys (one update fn) + i/o response", "reference", t_nl,
            _maxdiff(resp_nl.outputs.T, X), diff_of),
        Row(name, "scipy solve_ivp RK45 per sample (ZOH u)", "reference", t_ivp,
            _maxdiff(X_ivp, X), diff_of, note="rtol 1e-10, atol 1e-12; 10,000 calls"),
    ]


def _numpy_loop_filtered(p: Problem, cutoffs) -> tuple[np.ndarray, np.ndarray]:
    """The lab controller by hand: Tustin filtered derivatives of theta and alpha."""
    Ad, Bd, r = p.Ad, p.Bd, p.r
    k1, k2, k3, k4 = (float(v) for v in p.K)
    coef = []
    for wc in cutoffs:
        wt = wc * DT
        coef.append(((2.0 - wt) / (2.0 + wt), 2.0 * wc / (2.0 + wt)))
    (a1, b1), (a2, b2) = coef
    n = r.size
    x = np.zeros(4)
    Y = np.empty((n, 2))
    U = np.empty(n)
    v1 = v2 = 0.0
    prev1 = prev2 = None
    for i in range(n):
        th, al = float(x[0]), float(x[1])
        Y[i] = th, al
        if prev1 is not None:
            v1 = a1 * v1 + b1 * (th - prev1)
            v2 = a2 * v2 + b2 * (al - prev2)
        prev1, prev2 = th, al
        u = k1 * (r[i] - th) - k2 * al - k3 * v1 - k4 * v2
        u = min(max(u, -VMAX), VMAX)
        U[i] = u
        x = Ad @ x + Bd * u
    return Y, U


def case_loop_lab_controller(p: Problem, s: Settings, exact_theta: np.ndarray) -> list[Row]:
    name = "3b closed loop 10 s, lab controller"
    cutoffs = DEFAULT_DERIVATIVE_CUTOFFS_RAD_S

    def flexlab_run():
        rig = LinearModelRig(p.model, lab=LAB, sample_time_s=DT, max_voltage_V=VMAX,
                             compiled=False)
        ctrl = StateFeedback(p.K, positions=("theta", "alpha"), setpoint=p.r, sample_time_s=DT,
                             derivative_cutoff_rad_s=cutoffs)
        return run_experiment(rig, ctrl, duration_s=DURATION_S)

    t_fx, run = _time(flexlab_run, s, "loop")
    t_np, (Y, U) = _time(lambda: _numpy_loop_filtered(p, cutoffs), s, "loop")
    d = max(_maxdiff(Y[:, 0], run["theta"]), _maxdiff(Y[:, 1], run["alpha"]))
    effect = _maxdiff(run["theta"], exact_theta)
    return [
        Row(name, "flexlab run_experiment + StateFeedback", "flexlab", t_fx,
            note=f"velocities by FilteredDerivative ({cutoffs[0] / 2 / math.pi:.0f} Hz, "
                 f"{cutoffs[1] / 2 / math.pi:.0f} Hz), as the lab; max|theta - theta(3a)| = "
                 f"{math.degrees(effect):.2f} deg",
            extra={"theta_diff_vs_exact_state_rad": effect,
                   "voltage_diff_vs_numpy": _maxdiff(run["voltage"], U)}),
        Row(name, "numpy loop, same filters (plain Python)", "reference", t_np, d,
            "theta, alpha (rad)"),
    ]


def case_loop_linear(p: Problem, s: Settings) -> list[Row]:
    name = "3c linear loop 10 s, no saturation"

    def flexlab_run():
        rig = LinearModelRig(p.full_model, lab=LAB, sample_time_s=DT, max_voltage_V=math.inf,
                             compiled=False)
        return run_experiment(rig, FullStateFeedback(p.K, p.r), duration_s=DURATION_S)

    t_fx, run = _time(flexlab_run, s, "loop")
    X = _states_of(run)
    t_np, (X_np, _) = _time(lambda: _numpy_loop(p, math.inf), s, "loop")
    Acl = p.Ad - np.outer(p.Bd, p.K)
    Bcl = (p.Bd * p.K[0])[:, None]
    sys_cl = control.ss(Acl, Bcl, np.eye(4), np.zeros((4, 1)), DT)
    t_fr, resp = _time(lambda: control.forced_response(sys_cl, p.t, p.r), s, "loop")
    dl = (Acl, Bcl, np.eye(4), np.zeros((4, 1)), DT)
    t_dl, (_, Y_dl, _) = _time(lambda: scipy.signal.dlsim(dl, p.r[:, None], p.t), s, "loop")
    diff_of = "x trajectory"
    return [
        Row(name, "flexlab run_experiment + LinearModelRig (no limit)", "flexlab", t_fx),
        Row(name, "numpy exact-ZOH loop (plain Python)", "reference", t_np, _maxdiff(X_np, X),
            diff_of),
        Row(name, "control.forced_response (discrete closed loop)", "reference", t_fr,
            _maxdiff(resp.outputs.T, X), diff_of),
        Row(name, "scipy.signal.dlsim (discrete closed loop)", "reference", t_dl,
            _maxdiff(Y_dl, X), diff_of),
    ]


def case_loop_scaling(p: Problem, s: Settings) -> list[Row]:
    """Cost per sample of the experiment loop against the record length."""
    name = "3d run_experiment cost vs length"
    rows = []
    for dur in (2.0, 10.0, 20.0) if s.quick else (2.0, 10.0, 20.0, 40.0):
        n = int(round(dur / DT))
        u = np.zeros(n)

        def run(dur=dur, u=u):
            rig = LinearModelRig(p.model, lab=LAB, sample_time_s=DT, compiled=False)
            return run_experiment(rig, OpenLoop(u), duration_s=dur, experiment="open_loop")

        t, _ = measure(run, repeat=1 if s.quick or dur > 20 else 3)
        per = t.best_s / n
        rows.append(Row(name, f"open loop, {dur:g} s ({n} samples)", "info", t,
                        note=f"{per * 1e6:.1f} us per sample",
                        extra={"samples": n, "per_sample_s": per}))
    first = rows[0].extra["per_sample_s"]
    for row in rows[1:]:
        growth = row.extra["per_sample_s"] / first
        row.note += f" ({growth:.1f}x the 2 s record's)"
        row.extra["per_sample_growth_vs_2s"] = growth
    return rows


# --- 4. step metrics --------------------------------------------------------------------------
def case_step_metrics(p: Problem, s: Settings, tracking_run) -> list[Row]:
    name = "4 step metrics, 10 s record"
    # a 0 -> 1 rad step of the unsaturated closed loop, sampled at 1 kHz
    Acl = p.Ad - np.outer(p.Bd, p.K)
    sys_cl = control.ss(Acl, (p.Bd * p.K[0])[:, None], [[1.0, 0, 0, 0]], [[0.0]], DT)
    t = p.t
    y = control.forced_response(sys_cl, t, np.ones_like(t)).outputs
    t_fx, m = _time(lambda: step_metrics(t, y, step=Step(0.0, 0.0, 1.0)), s)
    t_ct, info = _time(lambda: control.step_info(y, t, final_output=1.0), s)
    d_ts = abs(info["SettlingTime"] - m.settling_time_s)
    d_os = abs(info["Overshoot"] - m.overshoot_percent)
    steps = p.wave.steps(DURATION_S)
    t_tr, _ = _time(lambda: tracking_metrics(tracking_run.time, tracking_run["theta"],
                                             steps=steps, deflection=tracking_run["alpha"],
                                             voltage=tracking_run["voltage"]), s)
    t_sq, _ = _time(lambda: p.wave(p.t), s)
    return [
        Row(name, "flexlab step_metrics (0 -> 1 step)", "flexlab", t_fx,
            note=f"Ts = {m.settling_time_s:.4f} s, OS = {m.overshoot_percent:.3f} %"),
        Row(name, "control.step_info (final_output=1)", "reference", t_ct, max(d_ts, d_os),
            "settling time (s) and overshoot (%)",
            note=f"dTs = {d_ts:.1e} s, dOS = {d_os:.1e} %: step_info takes the first sample "
                 "inside the band, flexlab interpolates the crossing; step_info has no initial "
                 "value, so only a 0 -> y1 step compares",
            extra={"settling_time_diff_s": d_ts, "overshoot_diff_percent": d_os,
                   "step_info": {k: float(v) for k, v in info.items()}}),
        Row(name, "flexlab tracking_metrics (square wave, 4 steps)", "info", t_tr),
        Row(name, "flexlab SquareWave(rate limit)(t), 10k samples", "info", t_sq,
            note="rate limiter is a Python loop over the samples"),
    ]


# --- 5. the virtual twin -----------------------------------------------------------------------
def case_twin(p: Problem, s: Settings) -> list[Row]:
    name = "5 virtual twin, 10 s at 1 kHz"
    t_new, _ = _time(lambda: VirtualFlexibleLinkRig(seed=0, sample_time_s=DT, compiled=False), s)
    n = p.t.size
    volts = (1.5 * np.sign(np.sin(2 * np.pi * 0.5 * p.t))).tolist()

    def raw_loop():
        rig = VirtualFlexibleLinkRig(seed=0, sample_time_s=DT, compiled=False)
        with rig:
            rig.prepare("open_loop")
            for k in range(n):
                rig.read()
                rig.write(volts[k])
                rig.wait()
        return rig.true_state()["theta"]

    t_raw, _ = _time(raw_loop, s, "loop")

    def tracking():
        rig = VirtualFlexibleLinkRig(seed=0, sample_time_s=DT, compiled=False)
        ctrl = StateFeedback(p.K, positions=("theta", "alpha"), setpoint=p.r, sample_time_s=DT,
                             derivative_cutoff_rad_s=DEFAULT_DERIVATIVE_CUTOFFS_RAD_S)
        return run_experiment(rig, ctrl, duration_s=DURATION_S)

    t_tr, run = _time(tracking, s, "loop")
    stop = run.meta.get("stop_reason")
    return [
        Row(name, "VirtualFlexibleLinkRig(seed=0) construction", "info", t_new),
        Row(name, "read/write/wait, open loop +-1.5 V", "info", t_raw,
            note=f"real-time factor {DURATION_S / t_raw.best_s:.0f}x",
            extra={"real_time_factor": DURATION_S / t_raw.best_s}),
        Row(name, "run_experiment + StateFeedback on the Python twin", "info", t_tr,
            note=f"real-time factor {DURATION_S / t_tr.best_s:.0f}x"
                 + (f"; stopped: {stop}" if stop else ""),
            extra={"real_time_factor": DURATION_S / t_tr.best_s, "stop_reason": stop}),
    ]


# --- 6. the whole lab --------------------------------------------------------------------------
def _import_time(module: str, repeat: int) -> Timing:
    code = ("import time; t = time.perf_counter(); import " + module +
            "; print(time.perf_counter() - t)")
    times = [float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                  text=True).stdout) for _ in range(max(1, repeat))]
    return Timing(min(times), float(np.median(times)), len(times), 1, times[0])


def case_lab(p: Problem, s: Settings) -> list[Row]:
    name = "6 run_lab(seed=0)"
    t_lab, res = _time(lambda: run_lab(config=LabConfig(seed=0)), s,
                       "slow" if s.quick else "loop")
    summary = res.results.get("summary", {})
    cold = Timing(p.cold_model_s, p.cold_model_s, 1, 1, p.cold_model_s)
    reps = 1 if s.quick else 3
    return [
        Row(name, "flexlab run_lab (whole workbook procedure)", "info", t_lab,
            note="free oscillation, identification, validation, design, simulation, full- and "
                 "partial-state runs on the twin; specs pass: "
                 + ", ".join(f"{k}={v}" for k, v in summary.items()),
            extra={"summary": summary}),
        Row(name, "first linear_model() in a process (sympy)", "info", cold,
            note="derivation cached per process (lru_cache)"),
        Row(name, "import flexlab.labs.rotary_flexible_link", "info",
            _import_time("flexlab.labs.rotary_flexible_link", reps),
            note="fresh interpreter, with the numpy and scipy modules it loads"),
    ]


def run_all(settings: Settings, progress: Callable[[str], None]) -> list[Row]:
    """Every case, in order."""
    progress("setup (model, gain, setpoint)")
    p = Problem()
    rows: list[Row] = []
    progress("1 LQR")
    rows += case_lqr(p, settings)
    progress("2 ZOH")
    rows += case_zoh(p, settings)
    progress("3a closed loop, full state (python-control and solve_ivp take ~1 s per run)")
    full = case_loop_full_state(p, settings)
    rows += full
    exact = _numpy_loop(p, VMAX)[0][:, 0]
    progress("3b closed loop, lab controller")
    rows += case_loop_lab_controller(p, settings, exact)
    progress("3c linear loop")
    rows += case_loop_linear(p, settings)
    progress("3d loop scaling")
    rows += case_loop_scaling(p, settings)
    progress("4 step metrics")
    rig = LinearModelRig(p.model, lab=LAB, sample_time_s=DT, compiled=False)
    ctrl = StateFeedback(p.K, positions=("theta", "alpha"), setpoint=p.r, sample_time_s=DT,
                         derivative_cutoff_rad_s=DEFAULT_DERIVATIVE_CUTOFFS_RAD_S)
    rows += case_step_metrics(p, settings, run_experiment(rig, ctrl, duration_s=DURATION_S))
    progress("5 virtual twin")
    rows += case_twin(p, settings)
    progress("6 run_lab")
    rows += case_lab(p, settings)
    from fast_cases import run_fast
    from tune_cases import run_tune
    from twin_cases import run_twin

    rows += run_fast(p, settings, rows, progress)
    rows += run_twin(p, settings, progress)
    rows += run_tune(p, settings, progress)
    _fill_ratios(rows)
    return rows


def _fill_ratios(rows: list[Row]) -> None:
    base: dict[str, Row] = {}
    for row in rows:
        if row.kind == "flexlab" and row.case not in base:
            base[row.case] = row
    for row in rows:
        ref = base.get(row.case)
        if row.kind == "reference" and ref and ref.timing and row.timing:
            row.ratio = ref.timing.best_s / row.timing.best_s

