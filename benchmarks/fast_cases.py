"""Benchmark cases 7-11: the closed-loop engine, batched LQR, batch metrics and the tuner.

Each case has a ``flexlab`` row the ``reference`` rows are compared with (ratio =
flexlab best / reference best, per run or per gain).  Rows marked "from case N" reuse a
timing measured earlier in the same benchmark run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.linalg
from cases import DT, DURATION_S, LAB, VMAX, Problem, Row, Settings, _maxdiff, _time
from timing import Timing, measure

import control
from flexlab.analysis.step_metrics import tracking_metrics
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.batch_lqr import batch_lqr, hamiltonian_lqr
from flexlab.design.lqr import lqr
from flexlab.labs import rotary_flexible_link as lab
from flexlab.rigs.loop import run_experiment
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.sim import kernels
from flexlab.sim.engine import MetricWindows, tracking_engine
from flexlab.tracking import TrackingSetup

N_BATCH = 1000
CUTOFFS = lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S


def _setup(p: Problem) -> TrackingSetup:
    s = lab.LabConfig().tracking_setup()
    return TrackingSetup(setpoint=p.wave, duration_s=DURATION_S, settling_band=0.02,
                         specs=s.specs, limits=s.limits)


def _engine(p: Problem, models=None):
    return tracking_engine(models or p.model, _setup(p), positions=("theta", "alpha"),
                           sample_time_s=DT, derivative_cutoff_rad_s=CUTOFFS,
                           zero_at_start=("alpha",))


def _gains(p: Problem, n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    q = np.array(p.Q.diagonal()) * 10 ** rng.uniform(-0.5, 0.5, size=(n, 4))
    return batch_lqr(p.model, Q=q, R=1.0).gains


def _first_call(cache_dir: str | None) -> dict:
    """First engine call in a fresh interpreter: numba compile (empty cache) or cache load."""
    code = (
        "import time, json; t0 = time.perf_counter()\n"
        "import numpy as np\n"
        "from flexlab.sim import engine, kernels\n"
        "from flexlab.labs import rotary_flexible_link as lab\n"
        "t1 = time.perf_counter(); m = lab.linear_model(lab.nominal_parameters())\n"
        "t2 = time.perf_counter()\n"
        "eng, sp, win = engine.tracking_engine(m, lab.LabConfig().tracking_setup(), "
        "positions=('theta', 'alpha'), sample_time_s=1e-3, "
        "derivative_cutoff_rad_s=lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S)\n"
        "k = np.array([20.0, -20.0, 2.0, 0.5])\n"
        "t3 = time.perf_counter(); eng.run(k, setpoint=sp, windows=win)\n"
        "t4 = time.perf_counter(); eng.run(np.tile(k, (16, 1)), setpoint=sp, windows=win)\n"
        "t5 = time.perf_counter()\n"
        "print(json.dumps({'import_s': t1 - t0, 'model_s': t2 - t1, 'scalar_kernel_s': t4 - t3,"
        " 'batch_kernel_s': t5 - t4, 'numba': kernels.HAVE_NUMBA}))\n")
    env = dict(os.environ)
    if cache_dir:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def case_engine_single(p: Problem, s: Settings, ref_rows: dict[str, Row]) -> list[Row]:
    name = "7 engine: one 10 s run, lab controller"
    eng, sp, win = _engine(p)
    K = p.K
    t_nb, res = _time(lambda: eng.run(K, setpoint=sp, windows=win, record=True), s, "loop")
    theta = res.trajectories["positions"][:, 0, 0, 0]
    t_np, res_np = _time(lambda: eng.run(K, setpoint=sp, windows=win, record=True,
                                         use_numba=False), s, "loop")
    t_nr, _ = _time(lambda: eng.run(K, setpoint=sp, windows=win), s, "micro")

    def reference():
        rig = LinearModelRig(p.model, lab=LAB, sample_time_s=DT, max_voltage_V=VMAX,
                             compiled=False)
        ctrl = StateFeedback(K, positions=("theta", "alpha"), setpoint=sp, sample_time_s=DT,
                             derivative_cutoff_rad_s=CUTOFFS, zero_at_start=("alpha",))
        return run_experiment(rig, ctrl, duration_s=DURATION_S)

    t_ref, run = _time(reference, s, "loop")
    diff = _maxdiff(theta, run["theta"])
    with tempfile.TemporaryDirectory() as tmp:
        compile_info = _first_call(tmp) if kernels.HAVE_NUMBA else None
    cached = _first_call(None)
    rows = [
        Row(name, f"flexlab engine ({res.kernel}), metrics only", "flexlab", t_nr,
            note="StateFeedback's filters, zeroing, +-10 V clip, metrics in the loop"),
        Row(name, f"flexlab engine ({res.kernel}), with trajectories", "info", t_nb,
            max_abs_diff=diff, diff_of="theta vs run_experiment (rad)"),
        Row(name, "flexlab engine, numpy kernel (no numba)", "reference", t_np,
            _maxdiff(res_np.trajectories["positions"][:, 0, 0, 0], theta), "theta (rad)"),
        Row(name, "flexlab run_experiment + StateFeedback", "reference", t_ref, diff,
            "theta (rad)", note="the reference path of run_tracking"),
    ]
    for key, label in (("3a control interconnect + input_output_response",
                        "control interconnect + i/o response (from case 3a)"),
                       ("3a scipy solve_ivp RK45 per sample (ZOH u)",
                        "scipy solve_ivp per sample (from case 3a)")):
        row = ref_rows.get(key)
        if row is not None:
            rows.append(Row(name, label, "reference", row.timing,
                            note="exact-state feedback: the same work without the filters"))
    first = Timing(cached["scalar_kernel_s"], cached["scalar_kernel_s"], 1, 1,
                   cached["scalar_kernel_s"])
    rows.append(Row(name, "first call in a fresh process (numba cache load)", "info", first,
                    note=f"batch kernel {cached['batch_kernel_s'] * 1e3:.0f} ms; import "
                         f"{cached['import_s'] * 1e3:.0f} ms", extra={"fresh_process": cached}))
    if compile_info:
        c = compile_info["scalar_kernel_s"] + compile_info["batch_kernel_s"]
        rows.append(Row(name, "first call with an empty numba cache (compile)", "info",
                        Timing(c, c, 1, 1, c),
                        note=f"scalar {compile_info['scalar_kernel_s']:.2f} s + batch "
                             f"{compile_info['batch_kernel_s']:.2f} s; once per install",
                        extra={"fresh_process_empty_cache": compile_info}))
    return rows


def case_engine_batch(p: Problem, s: Settings, single: list[Row]) -> list[Row]:
    name = f"8 engine: batch of {N_BATCH} runs (per run)"
    eng, sp, win = _engine(p)
    G = _gains(p, N_BATCH)
    t_b, res = measure(lambda: eng.run(G, setpoint=sp, windows=win), repeat=s.loop)
    per = _per(t_b, N_BATCH)
    models = [lab.linear_model(p.params.replace(Ks=p.params.Ks * f)) for f in (0.8, 1.0, 1.2)]
    eng3, _, _ = _engine(p, models)
    t_p, _ = measure(lambda: eng3.run(G[: N_BATCH // 3], setpoint=sp, windows=win),
                     repeat=s.loop)
    t_one = None
    if kernels.HAVE_NUMBA:  # the same batch on one core (the kernel spreads blocks over cores)
        import numba

        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            t_one, _ = measure(lambda: eng.run(G, setpoint=sp, windows=win), repeat=s.loop)
        finally:
            numba.set_num_threads(threads)
    t_np, res_np = measure(lambda: eng.run(G[:100], setpoint=sp, windows=win, use_numba=False),
                           repeat=1)
    diff = _maxdiff(res_np.settling_time_s, res.settling_time_s[:, :100])
    flops = 2 * (16 + 4) + 2 * 2 * 4 + 3 * 2 + 10  # per run and sample: A x + B u, C x, filters, K
    floor = flops * DURATION_S / DT / (2 * 8 * 2 * 2.6e9)  # 2 FMA ports x 8 doubles, 2.6 GHz
    cores = numba_threads()
    rows = [
        Row(name, f"flexlab engine ({res.kernel}), {N_BATCH} gains", "flexlab", per,
            note=f"time-major, vectorized across the gains, blocks over {cores} core(s); "
                 f"floor ~{floor * 1e6:.0f} us per run per core at its peak FMA rate "
                 f"({flops} flops per sample)",
            extra={"flop_floor_s": floor, "flops_per_sample": flops, "threads": cores}),
    ]
    if t_one is not None:
        rows.append(Row(name, f"flexlab engine, {N_BATCH} gains, one core", "info",
                        _per(t_one, N_BATCH), note="numba.set_num_threads(1)"))
    rows += [
        Row(name, f"flexlab engine, 3 plants x {N_BATCH // 3} gains", "info",
            _per(t_p, 3 * (N_BATCH // 3)), note="Ks -20 %, nominal, +20 %"),
        Row(name, "flexlab engine, numpy kernel (100 gains)", "reference", _per(t_np, 100),
            diff, "settling time (s)"),
    ]
    for r in single:
        if r.kind in ("flexlab", "reference") and r.timing is not None:
            rows.append(Row(name, r.label + " (one run, from case 7)", "reference", r.timing))
    return rows


def numba_threads() -> int:
    """Threads the batch kernel spreads its blocks over (1 without numba)."""
    if not kernels.HAVE_NUMBA:
        return 1
    import numba

    return int(numba.get_num_threads())


def _per(t: Timing, n: int) -> Timing:
    return Timing(t.best_s / n, t.median_s / n, t.repeat, t.number, t.first_call_s / n)


def case_batch_lqr(p: Problem, s: Settings) -> list[Row]:
    name = f"9 LQR: batch of {N_BATCH} weight sets (per gain)"
    rng = np.random.default_rng(1)
    q = 10 ** rng.uniform([0, 0, -1, -2], [3.5, 4, 1.5, 1], size=(N_BATCH, 4))
    t_b, b = measure(lambda: batch_lqr(p.model, Q=q, R=1.0), repeat=s.loop)
    t_1, b1 = _time(lambda: batch_lqr(p.model, Q=q[:1], R=1.0), s)
    A, B = np.array(p.model.A), np.array(p.model.B)
    t_h, (K_h, _, _, res_h) = _time(lambda: hamiltonian_lqr(A, B, q[0], 1.0), s)
    R = np.array([[1.0]])
    sub = q[:50]

    def each(fn):
        return np.array([fn(np.diag(v)) for v in sub])

    t_fx, K_fx = measure(lambda: each(lambda Q: lqr(p.model, Q=Q, R=R).gain), repeat=s.loop)
    t_ct, K_ct = measure(lambda: each(lambda Q: control.lqr(A, B, Q, R)[0][0]), repeat=s.loop)

    def care(Q):
        S = scipy.linalg.solve_continuous_are(A, B, Q, R)
        return np.linalg.solve(R, B.T @ S)[0]

    t_sp, K_sp = measure(lambda: each(care), repeat=s.loop)
    Kb = b.gains[:50]
    rel = float(np.max(np.abs(Kb - K_fx) / np.abs(K_fx).max(axis=1, keepdims=True)))
    return [
        Row(name, "flexlab batch_lqr (Hamiltonian eigenvectors)", "flexlab", _per(t_b, N_BATCH),
            note=f"all verified: {int(b.ok.sum())}/{N_BATCH} ok, max relative Riccati residual "
                 f"{b.residual.max():.1e}; max relative K difference to design.lqr {rel:.1e}",
            extra={"max_residual": float(b.residual.max()), "max_rel_K_diff": rel}),
        Row(name, "flexlab batch_lqr, one weight set", "info", t_1,
            note=f"residual {b1.residual[0]:.1e}; numpy call overhead dominates"),
        Row(name, "flexlab hamiltonian_lqr, one gain (checked)", "info", t_h,
            max_abs_diff=_maxdiff(K_h, b.gains[0]), diff_of="K vs batch",
            note=f"residual {res_h:.1e}; the single-gain path for interactive tuning"),
        Row(name, "flexlab design.lqr, one at a time", "reference", _per(t_fx, 50),
            _maxdiff(K_fx, Kb), "K"),
        Row(name, "control.lqr, one at a time", "reference", _per(t_ct, 50), _maxdiff(K_ct, Kb),
            "K"),
        Row(name, "scipy solve_continuous_are, one at a time", "reference", _per(t_sp, 50),
            _maxdiff(K_sp, Kb), "K"),
    ]


def case_batch_metrics(p: Problem, s: Settings) -> list[Row]:
    name = f"10 step metrics of {N_BATCH} runs (per run)"
    eng, sp, win = _engine(p)
    G = _gains(p, N_BATCH)
    full = eng.run(G[:1], setpoint=sp, windows=win, record=True)
    theta = full.trajectories["positions"][:, 0, 0, 0]
    alpha = full.trajectories["positions"][:, 1, 0, 0]
    u = full.trajectories["voltage_demand"][:, 0, 0]
    t = win.time
    steps = p.wave.steps(DURATION_S)
    t_tm, m = _time(lambda: tracking_metrics(t, theta, steps=steps, band=0.02, deflection=alpha,
                                             voltage=u), s)
    t_win, _ = _time(lambda: MetricWindows.from_steps(t, steps, band=0.02), s)
    t_with, _ = measure(lambda: eng.run(G, setpoint=sp, windows=win), repeat=s.loop)
    few = MetricWindows.from_steps(t, steps, band=0.02, skip_first=False)
    t_ct, _ = _time(lambda: [control.step_info(theta[a:b] - st.initial, t[a:b] - t[a],
                                               final_output=st.final - st.initial)
                             for a, b, st in zip(few.start, few.stop, steps, strict=False)], s)
    d = abs(full.settling_time_s[0, 0] - m.settling_time_s)
    return [
        Row(name, "flexlab engine: metrics accumulated in the loop", "flexlab",
            _per(t_with, N_BATCH), d, "worst settling time vs tracking_metrics (s)",
            note="time of the whole batched run (loop + metrics), per run"),
        Row(name, "flexlab MetricWindows.from_steps (once per batch)", "info", t_win),
        Row(name, "flexlab tracking_metrics on one recorded run", "reference", t_tm),
        Row(name, "control.step_info on each step of one run", "reference", t_ct,
            note="step_info has no initial value: each step shifted to start from 0"),
    ]


def case_tune(p: Problem, s: Settings, single: list[Row]) -> list[Row]:
    name = "11 auto-tune (rotary-flexible-link)"
    from flexlab.design.tune import tune

    problem = lab.tuning_problem()
    t_in, res = measure(lambda: tune(problem), repeat=1 if s.quick else 3)
    reps = 1 if s.quick else 3
    walls = []
    for _ in range(reps):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "flexlab.cli", "tune", "--lab", LAB, "--json"],
                       check=False, capture_output=True, text=True)
        walls.append(time.perf_counter() - t0)
    wall = Timing(min(walls), float(np.median(walls)), reps, 1, walls[0])
    runs = res.simulated_runs
    rows = [
        Row(name, "flexlab tune() in process (robust, margin 10 %)", "flexlab", t_in,
            note=f"{res.evaluated} weight sets, {runs} simulated 6.06 s runs, passed="
                 f"{res.passed}; K = [{', '.join(f'{v:.4g}' for v in res.K)}]",
            extra={"evaluated": res.evaluated, "simulated_runs": runs, "passed": res.passed}),
        Row(name, "flexlab tune --lab rotary-flexible-link (wall, fresh process)", "info", wall,
            note="Python start, imports, sympy model, numba cache load, tuning and the run on "
                 "the twin"),
    ]
    for r in single:
        if r.kind == "reference" and r.timing is not None:
            est = r.timing.best_s * runs * 6.06 / DURATION_S
            rows.append(Row(name, f"estimate: {runs} runs by {r.label.split(' (')[0]}",
                            "reference", Timing(est, est, 0, 0, est),
                            note="not run: the one-run time scaled to the tuner's runs"))
    return rows


def run_fast(p: Problem, s: Settings, rows: list[Row], progress) -> list[Row]:
    """Cases 7-11; ``rows`` are the earlier cases' rows (their timings are reused)."""
    by_label = {f"{r.case.split()[0]} {r.label}": r for r in rows}
    out: list[Row] = []
    progress("7 engine, one run (includes fresh-process first calls)")
    single = case_engine_single(p, s, by_label)
    out += single
    progress(f"8 engine, batch of {N_BATCH}")
    out += case_engine_batch(p, s, single)
    progress("9 batched LQR")
    out += case_batch_lqr(p, s)
    progress("10 batch metrics")
    out += case_batch_metrics(p, s)
    progress("11 auto-tune")
    out += case_tune(p, s, single)
    return out
