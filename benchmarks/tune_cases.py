"""Case 17: the tuner on the labs whose controller is not the link's filtered derivatives.

The rotary flexible joint (high-gain observers, pole placement) and the linear flexible
joint (the plain LQI) are tuned through their runtime controllers' linear forms on the
form engine.  Per simulated 6.06 s run, ``tune()`` is compared with one run of the same
controller by ``run_tracking`` on a ``LinearModelRig``: the Python loop
(``compiled=False``) and the experiment loop's compiled path (the controller's linear
form, one run per call).  ``max|diff|`` is the largest difference of the chosen design's
spec values between the tuner and the Python loop.
"""

from __future__ import annotations

import sys

import numpy as np
from cases import Problem, Row, Settings
from timing import Timing, measure

from flexlab.design.tune import tune
from flexlab.labs.registry import load_lab
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.tracking import run_tracking

LABS = ("rotary-flexible-joint", "linear-flexible-joint")


def _one_run(lab, problem, res, compiled: bool):
    kw = {} if res.integral_gain is None else {"integral_gain": res.integral_gain}
    ctrl = lab.runtime_controller(res.K, problem.setup.setpoint_samples(1e-3),
                                  sample_time_s=1e-3, **kw)
    rig = LinearModelRig(problem.model_factory(problem.params), lab=lab.id, compiled=compiled)
    return run_tracking("bench", rig, ctrl, problem.setup)


def case_tune_lab(lab_id: str, s: Settings) -> list[Row]:
    name = f"17 auto-tune ({lab_id}), per simulated run"
    lab = load_lab(lab_id)
    problem = lab.tuning_problem()
    t_all, res = measure(lambda: tune(problem), repeat=0 if s.quick else 2)
    per = t_all.best_s / res.simulated_runs
    t_run = Timing(per, t_all.median_s / res.simulated_runs, t_all.repeat, 1,
                   t_all.first_call_s / res.simulated_runs)
    t_py, stage = measure(lambda: _one_run(lab, problem, res, False), repeat=0 if s.quick else 2)
    t_form, _ = measure(lambda: _one_run(lab, problem, res, True), repeat=1 if s.quick else 3)
    diff = max(abs(res.specs[k]["value"] - v.value) for k, v in stage.specs.items()
               if np.isfinite(v.value))
    return [
        Row(name, "flexlab tune(): the form engine, batched", "flexlab", t_run,
            max_abs_diff=diff, diff_of="spec values of the chosen design",
            note=f"{res.evaluated} candidates, {res.simulated_runs} runs in "
                 f"{t_all.best_s:.2f} s; {res.family}, passed={res.passed}",
            extra={"evaluated": res.evaluated, "simulated_runs": res.simulated_runs,
                   "tune_s": t_all.best_s, "passed": res.passed}),
        Row(name, "run_tracking, Python loop (compiled=False)", "reference", t_py),
        Row(name, "run_tracking, experiment loop compiled (one form per call)", "reference",
            t_form),
    ]


def run_tune(p: Problem, s: Settings, progress) -> list[Row]:
    """Case 17 for each lab."""
    out: list[Row] = []
    for lab_id in LABS:
        progress(f"17 auto-tune, {lab_id}")
        out += case_tune_lab(lab_id, s)
    return out


if __name__ == "__main__":  # case 17 alone: python benchmarks/tune_cases.py [--quick]
    from cases import _fill_ratios

    settings = Settings(quick="--quick" in sys.argv)
    rows = run_tune(Problem(), settings, lambda m: print(m, file=sys.stderr, flush=True))
    _fill_ratios(rows)
    for r in rows:
        ratio = "" if r.ratio is None else f"  flexlab/this {r.ratio:.3g}"
        print(f"{r.case} | {r.label}: {r.timing.best_s:.4g} s{ratio}  {r.note}")
