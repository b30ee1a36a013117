"""Cases 12-16: the compiled twins next to the Python twins, the whole lab, robustness.

12. one 10 s closed-loop run of each twin, compiled and Python, and their agreement;
13. a batch of twin variants (the link's tracking stage) per run, against case 12's
    Python run;
14. the whole rotary-flexible-link lab (``run_lab``, no figures) compiled and with
    ``FLEXLAB_TWIN=python``, and the largest difference of their results;
15. robustness studies: runs per second here and on a two-worker Dask LocalCluster;
16. the first compiled call in a fresh process (numba cache load) and with an empty
    cache (compilation).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
from cases import DT, Problem, Row, Settings, _time
from timing import Timing

from flexlab.control.integral import IntegralStateFeedback
from flexlab.control.observer import HighGainObserver
from flexlab.control.state_feedback import StateFeedback
from flexlab.labs import rotary_flexible_link as link_lab
from flexlab.rigs import compiled
from flexlab.rigs.loop import run_experiment
from flexlab.rigs.virtual_joint import VirtualFlexibleJointRig
from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig
from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig
from flexlab.signals import sample_times
from flexlab.sim.engine import MetricWindows

N_VARIANTS = 1000
DURATION = 10.0


def _controllers(p: Problem, n: int):
    """One 10 s controller per twin: the link's and the joint's state feedback, the cart's LQR."""
    cut = link_lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S
    r = p.r[:n]
    return {
        "link": lambda: StateFeedback(p.K, positions=("theta", "alpha"), setpoint=r,
                                      sample_time_s=DT, derivative_cutoff_rad_s=cut,
                                      zero_at_start=("alpha",)),
        "joint": lambda: StateFeedback(
            [30.0, -25.0, 1.2, 0.1], positions=("theta", "alpha"), setpoint=r * 2 / 3,
            sample_time_s=DT, velocity_estimators=[
                HighGainObserver(sample_time_s=DT, cutoff_rad_s=314.0) for _ in range(2)]),
        "linear": lambda: IntegralStateFeedback([900.0, 2500.0, 30.0, 5.0],
                                                setpoint=0.02 * np.sign(np.sin(2.07 * p.t[:n])),
                                                sample_time_s=DT),
    }


RIGS = {"link": VirtualFlexibleLinkRig, "joint": VirtualFlexibleJointRig,
        "linear": VirtualLinearFlexibleJointRig}


def case_single(p: Problem, s: Settings) -> tuple[list[Row], dict[str, Timing]]:
    name = "12 twin, one 10 s closed-loop run"
    n = int(round(DURATION / DT))
    rows, python = [], {}
    for kind, make in _controllers(p, n).items():
        cls = RIGS[kind]
        rig_c, rig_p = cls(seed=0), cls(seed=0, compiled=False)
        form = make().linear_form(n)

        def kernel(rig=rig_c, form=form):
            rig.prepare("closed_loop")
            return compiled.run_on_twin(rig, form, n, {})

        t_k, _ = _time(kernel, s)
        t_c, run_c = _time(lambda rig=rig_c, make=make: run_experiment(
            rig, make(), duration_s=DURATION), s, "loop")
        t_p, run_p = _time(lambda rig=rig_p, make=make: run_experiment(
            rig, make(), duration_s=DURATION), s, "slow" if kind != "linear" else "loop")
        python[kind] = t_p
        diff = {k: float(np.max(np.abs(run_c[k] - run_p[k]))) for k in run_p.signals}
        worst = max(diff.values())
        read = max(diff[k] for k in rig_c.sensor_names)
        rows += [
            Row(name, f"{kind}: compiled run_experiment (whole Run)", "flexlab", t_c,
                note=f"real-time factor {DURATION / t_c.best_s:.0f}x"),
            Row(name, f"{kind}: compiled kernel alone (run_on_twin)", "info", t_k,
                note=f"real-time factor {DURATION / t_k.best_s:.0f}x"),
            Row(name, f"{kind}: Python twin run_experiment", "reference", t_p, worst,
                "every signal (rad, V, m)",
                note="readings " + ("equal" if read == 0 else f"max|diff| {read:.1e}"),
                extra={"max_abs_diff_per_signal": diff}),
        ]
    return rows, python


def case_batch(p: Problem, s: Settings, python: dict[str, Timing]) -> list[Row]:
    name = f"13 twin, batch of {N_VARIANTS} variants (per run)"
    setup = link_lab.LabConfig().tracking_setup()
    t = sample_times(setup.duration_s, DT)
    windows = MetricWindows.from_steps(t, setup.setpoint.steps(setup.duration_s), band=0.02)
    ctrl = StateFeedback(p.K, positions=("theta", "alpha"), setpoint=setup.setpoint(t),
                         sample_time_s=DT,
                         derivative_cutoff_rad_s=link_lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S,
                         zero_at_start=("alpha",))
    form = ctrl.linear_form(t.size)
    t0 = time.perf_counter()
    rigs = [VirtualFlexibleLinkRig(seed=i) for i in range(N_VARIANTS)]
    build = time.perf_counter() - t0

    def batch():
        return compiled.run_twin_batch(rigs, [form], windows=windows, signal="theta",
                                       deflection="alpha", limits=dict(setup.limits.max_abs))

    t_b, res = _time(batch, s, "slow")
    per = Timing(t_b.best_s / N_VARIANTS, t_b.median_s / N_VARIANTS, t_b.repeat, N_VARIANTS,
                 t_b.first_call_s / N_VARIANTS)
    scale = setup.duration_s / DURATION  # case 12 ran 10 s, the tracking stage 6.06 s
    ref = python["link"]
    ref6 = Timing(ref.best_s * scale, ref.median_s * scale, ref.repeat, 1, ref.first_call_s)
    return [
        Row(name, f"link: run_twin_batch, {setup.duration_s:g} s tracking runs", "flexlab", per,
            note=f"{N_VARIANTS} runs in {t_b.best_s:.2f} s (both cores); "
                 f"{int(np.sum(res.stopped_at >= 0))} stopped",
            extra={"batch_s": t_b.best_s}),
        Row(name, "link: building the 1000 Python twins (parameters, matrices)", "info",
            Timing(build / N_VARIANTS, build / N_VARIANTS, 1, N_VARIANTS, build),
            note=f"{build:.2f} s in all"),
        Row(name, "link: Python twin run_experiment (case 12, scaled to 6.06 s)", "reference",
            ref6),
    ]


def _results_diff(a, b, path="") -> tuple[float, str]:
    """Largest relative difference of two results trees (timings excluded)."""
    worst = (0.0, "")
    if isinstance(a, dict):
        for k in a:
            if k in b and k != "elapsed_s":
                worst = max(worst, _results_diff(a[k], b[k], f"{path}/{k}"))
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            worst = max(worst, _results_diff(x, y, f"{path}[{i}]"))
    elif isinstance(a, float) and isinstance(b, float) and a != b:
        worst = (abs(a - b) / max(abs(a), abs(b)), path)
    return worst


def case_lab(p: Problem, s: Settings) -> list[Row]:
    name = "14 run_lab(rotary-flexible-link, seed=0), no figures"
    cfg = link_lab.LabConfig(seed=0)
    t_c, res_c = _time(lambda: link_lab.run_lab(config=cfg), s, "slow")
    os.environ[compiled.ENV_VAR] = "python"
    try:
        t_p, res_p = _time(lambda: link_lab.run_lab(config=cfg), s, "slow")
    finally:
        os.environ.pop(compiled.ENV_VAR)
    rel, where = _results_diff(res_c.results, res_p.results)
    return [
        Row(name, "compiled twin (default)", "flexlab", t_c),
        Row(name, "FLEXLAB_TWIN=python (the Python twin)", "reference", t_p,
            note=f"results.json largest relative difference {rel:.1e} ({where})",
            extra={"results_max_rel_diff": rel, "where": where}),
    ]


def case_robustness(p: Problem, s: Settings) -> list[Row]:
    from flexlab.robustness import run_robustness

    name = "15 robustness, rotary-flexible-link (per run)"
    runs = 1000 if s.quick else 2000
    K = tuple(p.K)
    rows = []
    local = run_robustness(link_lab.LAB.id, runs=runs, seed=0, gain=K)
    rows.append(Row(name, f"local, compiled twin, {runs} runs", "flexlab",
                    Timing(local.elapsed_s / runs, local.elapsed_s / runs, 1, runs,
                           local.elapsed_s),
                    note=f"{runs / local.elapsed_s:.0f} runs/s; all specs pass "
                         f"{100 * local.all_pass_fraction:.1f} %"))
    rows.append(_robustness_command(K, runs, local))
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return rows
    for processes in (True, False):
        d = run_robustness(link_lab.LAB.id, runs=runs, seed=0, gain=K, dask_local=True,
                           dask_processes=processes)
        same = all(np.array_equal(d.values[k], v) for k, v in local.values.items())
        rows.append(Row(name, f"{d.scheduler}, {runs} runs (cluster start included)",
                        "reference", Timing(d.elapsed_s / runs, d.elapsed_s / runs, 1, runs,
                                            d.elapsed_s),
                        note=f"{runs / d.elapsed_s:.0f} runs/s; numbers identical to local: "
                             f"{same}"))
    return rows


def _robustness_command(K, runs: int, local) -> Row:
    """``flexlab robustness`` in a fresh process (numba cache on disk): the whole command,
    imports, the study and the report, next to the library's study of the same units."""
    name = "15 robustness, rotary-flexible-link (per run)"
    with tempfile.TemporaryDirectory() as tmp:
        exe = shutil.which("flexlab", path=os.path.dirname(sys.executable)) or "flexlab"
        argv = [exe, "robustness", "--lab", link_lab.LAB.id,
                f"--gain={','.join(repr(float(k)) for k in K)}", "--runs", str(runs),
                "--out", os.path.join(tmp, "study"), "--json"]
        t0 = time.perf_counter()
        out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
        wall = time.perf_counter() - t0
    d = json.loads(out)
    same = d["pass_fraction"] == local.pass_fraction
    return Row(name, f"flexlab robustness command, {runs} runs (fresh process, report "
                     "written)", "info", Timing(wall / runs, wall / runs, 1, runs, wall),
               note=f"{wall:.1f} s wall, of which the study {d['elapsed_s']:.1f} s; pass "
                    f"fractions equal to the library's: {same}",
               extra={"wall_s": wall, "study_s": d["elapsed_s"]})


def _fresh(code: str, env: dict) -> float:
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, env=env).stdout
    return float(out.strip().splitlines()[-1])


def case_first_call(p: Problem, s: Settings) -> list[Row]:
    name = "16 compiled twin, first call in a fresh process"
    code = ("import time, numpy as np\n"
            "from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig\n"
            "from flexlab.control.state_feedback import StateFeedback\n"
            "from flexlab.rigs.loop import run_experiment\n"
            "c = StateFeedback([10, -20, 1, 0.5], positions=('theta', 'alpha'), "
            "setpoint=np.zeros(100), sample_time_s=1e-3)\n"
            "t = time.perf_counter()\n"
            "run_experiment(VirtualFlexibleLinkRig(seed=0), c, duration_s=0.1)\n"
            "print(time.perf_counter() - t)\n")
    env = dict(os.environ)
    warm = _fresh(code, env)
    with tempfile.TemporaryDirectory() as tmp:
        cold = _fresh(code, dict(env, NUMBA_CACHE_DIR=tmp))
    return [
        Row(name, "link twin, numba cache on disk (load)", "info",
            Timing(warm, warm, 1, 1, warm)),
        Row(name, "link twin, empty numba cache (compile, once after install)", "info",
            Timing(cold, cold, 1, 1, cold), extra={"compile_s": cold}),
    ]


def run_twin(p: Problem, s: Settings, progress) -> list[Row]:
    """Cases 12-16."""
    progress("12 compiled twins, one run each (the Python twins take ~0.5 s a run)")
    single, python = case_single(p, s)
    out = list(single)
    progress(f"13 compiled twin, batch of {N_VARIANTS}")
    out += case_batch(p, s, python)
    progress("14 whole lab, compiled and Python twins")
    out += case_lab(p, s)
    progress("15 robustness, local and on a LocalCluster")
    out += case_robustness(p, s)
    progress("16 first compiled call (fresh processes, one compiles)")
    out += case_first_call(p, s)
    return out


if __name__ == "__main__":  # the twin cases alone: python benchmarks/twin_cases.py [--quick]
    from cases import _fill_ratios

    settings = Settings(quick="--quick" in sys.argv)
    rows = run_twin(Problem(), settings, lambda m: print(m, file=sys.stderr, flush=True))
    _fill_ratios(rows)
    import run as runner

    print(runner.table(rows))
    if "--json" in sys.argv:
        path = sys.argv[sys.argv.index("--json") + 1]
        with open(path, "w") as fh:
            json.dump([r.to_dict() for r in rows], fh, indent=2, default=float)
