"""The tuner at the workbook's settings, checked by a simulation written here from scratch.

The link lab's tracking experiment as seed 003 sets it: +-30 deg at 0.33 Hz through a
rate limiter of 3000 deg/s, 10 s, settling in a 2 % band of the commanded level, the
voltage judged on the demand.  The model is the one identified from a free oscillation
of twin unit 0.  The check below discretizes that model with scipy's zero-order hold,
makes the slewed square wave, steps the lab's runtime controller (the Kalman estimate
the rig runs) and measures the four specifications with its own few lines: none of
flexlab's loops, setpoint classes or metrics.
"""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from flexlab.control.state_feedback import OpenLoop
from flexlab.design.tune import tune
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.labs import rotary_flexible_link as lab
from flexlab.rigs.loop import run_experiment

DT = 1e-3
AMPLITUDE = np.radians(30.0)
SLEW = np.radians(3000.0)
PERIOD = 1 / 0.33


def slewed_square_wave(n: int) -> np.ndarray:
    """+-30 deg, starting upwards at t = 0, each edge slewed at 3000 deg/s."""
    t = np.arange(n) * DT
    target = np.where((t % PERIOD) < PERIOD / 2, AMPLITUDE, -AMPLITUDE)
    out = np.empty(n)
    level = 0.0
    for k in range(n):
        step = np.clip(target[k] - level, -SLEW * DT, SLEW * DT)
        level += step
        out[k] = level
    return out


def measure(theta, alpha, demand, setpoint):
    """ts (2 % of the level, from each switching instant), PO, max |alpha|, max |demand|."""
    t = np.arange(theta.size) * DT
    edges = [0.0] + [h * PERIOD / 2 for h in range(1, int(t[-1] / (PERIOD / 2)) + 1)]
    settling, overshoot = [], []
    for i, start in enumerate(edges):
        end = edges[i + 1] if i + 1 < len(edges) else t[-1] + DT
        if end - start < PERIOD / 2 - 1e-9:
            continue  # the last, incomplete level
        sel = (t >= start) & (t < end)
        target = setpoint[sel][-1]
        initial = theta[sel][0]
        outside = np.abs(theta[sel] - target) > 0.02 * abs(target)
        last = np.flatnonzero(outside)
        settling.append((last[-1] + 1) * DT if last.size else 0.0)
        beyond = (theta[sel] - target) * np.sign(target - initial)
        overshoot.append(100 * max(0.0, beyond.max()) / abs(target - initial))
    return max(settling), max(overshoot), np.degrees(np.abs(alpha).max()), np.abs(demand).max()


@pytest.fixture(scope="module")
def identified_params():
    rig = lab.make_virtual_rig(0)
    n = int(round(5.0 / DT))
    free = run_experiment(rig, OpenLoop(np.zeros(n)), duration_s=5.0,
                          experiment="free_oscillation")
    params = lab.nominal_parameters()
    ident = identify_free_oscillation(free.time, free["alpha"], inertia=params.Jl)
    return params.replace(Ks=ident.stiffness)


def test_the_tuned_gain_meets_the_link_specs_in_an_independent_zoh_simulation(
        identified_params):
    config = lab.RotaryFlexibleLinkConfig()
    assert config.estimator == "kalman" and config.tracking_duration_s == 10.0
    problem = lab.tuning_problem(identified_params, config=config)
    res = tune(problem, margin=0.1, n_global=256, n_local=128)
    assert res.passed

    model = lab.linear_model(identified_params)
    Ad, Bd, *_ = cont2discrete((model.A, model.B, model.C, model.D), DT, method="zoh")
    n = int(round(10.0 / DT))
    setpoint = slewed_square_wave(n)
    controller = lab.runtime_controller(np.asarray(res.K), setpoint, config=config,
                                        model=model, sample_time_s=DT)
    controller.reset()
    x = np.zeros(4)
    theta, alpha, demand = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        theta[k], alpha[k] = model.C @ x
        u, _ = controller.step(k, {"theta": theta[k], "alpha": alpha[k]})
        demand[k] = u
        x = Ad @ x + Bd[:, 0] * np.clip(u, -10.0, 10.0)
    ts, po, alpha_max, v_max = measure(theta, alpha, demand, setpoint)
    assert np.degrees(np.abs(np.diff(setpoint)).max() / DT) == pytest.approx(3000.0)
    assert ts <= 0.5 and po <= 7.5 and alpha_max <= 10.0 and v_max <= 10.0
    # and the tuner's own numbers are this simulation's
    assert res.specs["settling_time"]["value"] == pytest.approx(ts, abs=2 * DT)
    assert res.specs["overshoot"]["value"] == pytest.approx(po, abs=0.05)
    assert res.specs["deflection"]["value"] == pytest.approx(alpha_max, rel=1e-3)
    assert res.specs["voltage"]["value"] == pytest.approx(v_max, rel=1e-3)
