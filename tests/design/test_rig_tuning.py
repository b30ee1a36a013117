import math

import pytest

from flexlab.design.rig_tuning import tune_weight_on_rig
from flexlab.errors import DesignError

LIMITS = {"settling_time_s": 0.5, "overshoot_percent": 7.5}


def fake_rig(c=5.0, window=(0.4, 1.0)):
    """Overshoot c / q3 %; settling 0.45 s inside the window of overshoot, 0.8 s outside."""
    calls = []

    def trial(q):
        po = c / q[2]
        calls.append(q[2])
        ts = 0.45 if window[0] <= po <= window[1] else 0.8
        return {"overshoot_percent": po, "settling_time_s": ts}, f"run {len(calls)}"

    return trial, calls


def test_bisection_finds_the_weight_of_the_target_overshoot():
    trial, calls = fake_rig()
    r = tune_weight_on_rig(trial, base_q=[100, 10, 1, 1], target_overshoot_percent=0.7,
                           limits=LIMITS, bounds=(1.0, 100.0), max_trials=20)
    # PO = 5 / q3 = 0.7 at q3 = 7.142857...
    assert r.chosen.q[2] == pytest.approx(5 / 0.7, rel=1e-4)
    assert r.chosen.q[:2] == (100.0, 10.0) and r.chosen.q[3] == 1.0
    assert len(r.trials) == len(calls) == 20 and r.runs[0] == "run 1"
    assert calls[0] == pytest.approx(10.0)  # the geometric middle of [1, 100]
    assert "bisection of q3" in r.rule and r.to_dict()["weight"] == "q3"


def test_the_chosen_trial_is_the_passing_one_nearest_the_target_not_the_fastest():
    def trial(q):  # faster settling at higher overshoot, all within the limits
        po = 8.0 / q[2]
        return {"overshoot_percent": po, "settling_time_s": 0.48 - 0.05 * po}, None

    r = tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=0.7,
                           limits=LIMITS, bounds=(2.0, 30.0), max_trials=6)
    distances = [abs(t.metrics["overshoot_percent"] - 0.7) for t in r.trials]
    assert r.chosen.metrics["overshoot_percent"] == r.trials[distances.index(min(distances))] \
        .metrics["overshoot_percent"]
    fastest = min(r.trials, key=lambda t: t.metrics["settling_time_s"])
    assert fastest is not r.chosen


def test_start_is_the_first_trial_and_no_pass_gives_the_largest_margin():
    def trial(q):
        return {"overshoot_percent": 3.0 / q[2], "settling_time_s": 0.4 + q[2] / 10}, None

    r = tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=0.7,
                           limits=LIMITS, bounds=(2.0, 30.0), max_trials=4, start=7.0)
    assert r.trials[0].q[2] == pytest.approx(7.0, rel=1e-12)
    assert not any(t.passed for t in r.trials)  # settling 0.6 s and more everywhere
    assert r.chosen.worst_ratio == min(t.worst_ratio for t in r.trials)


def test_a_stopped_run_counts_as_too_much_overshoot():
    seen = []

    def trial(q):
        seen.append(q[2])
        return {"overshoot_percent": math.inf, "settling_time_s": math.inf}, None

    tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1.0, limits=LIMITS,
                       bounds=(1.0, 16.0), max_trials=3)
    assert seen == pytest.approx([4.0, 8.0, math.sqrt(8 * 16)])  # more damping each time


def test_bad_tuning_options():
    trial, _ = fake_rig()
    with pytest.raises(DesignError, match="bounds must satisfy 0 < low < high"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1,
                           limits=LIMITS, bounds=(5.0, 1.0))
    with pytest.raises(DesignError, match="max_trials must be a positive integer"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1,
                           limits=LIMITS, max_trials=0)
    with pytest.raises(DesignError, match="target overshoot must be positive"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=0,
                           limits=LIMITS)
    with pytest.raises(DesignError, match="weight_index 4 is outside q1..q4"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1,
                           limits=LIMITS, weight_index=4)
    with pytest.raises(DesignError, match="the start 50.0 lies outside the bounds"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1,
                           limits=LIMITS, start=50.0)
    with pytest.raises(DesignError, match="give the specification limits"):
        tune_weight_on_rig(trial, base_q=[1, 1, 1, 1], target_overshoot_percent=1, limits={})
