"""The design study: the workbook's start computed like an independent LQR, one knob at a
time, the tuning log's monotone progress, and the re-tune when a rig misses a spec."""

import numpy as np
import pytest
import scipy.linalg

from flexlab.labs.design_study import (
    DesignStudy,
    one_at_a_time,
    rehydrate_study,
    retune_on_rig,
    simulate_case,
    vary_each,
    worst_margin,
)
from flexlab.labs.registry import load_lab
from flexlab.labs.workbook_designs import LINK_START
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.tracking import run_tracking

LINK = load_lab("rotary-flexible-link")
PARAMS = LINK.nominal_parameters()
SETUP = LINK.config_type().tracking_setup()
#: Weights that meet every specification on the nominal model at the workbook's settings
#: (the one-at-a-time tuning's result from Bryson's design).
REFERENCE = {"q1": 100.0, "q2": 1000.0, "q3": 1.0, "q4": 0.4, "r": 1 / 3}


def test_the_workbook_start_is_the_riccati_gain_of_q_i_r_1():
    case = simulate_case(LINK, PARAMS, LINK_START, label="start", author="workbook",
                         setup=SETUP)
    model = LINK.linear_model(PARAMS)
    P = scipy.linalg.solve_continuous_are(model.A, model.B, np.eye(4), np.eye(1))
    assert case.gain == pytest.approx((model.B.T @ P).ravel(), rel=1e-9)
    d = case.to_dict()
    assert d["Q_diagonal"] == [1.0, 1.0, 1.0, 1.0] and d["R"] == 1.0
    assert not d["all_specs_pass"]  # the workbook: "these will not give you the desired response"


def test_worst_margin_is_the_smallest_share_of_a_limit_left():
    case = simulate_case(LINK, PARAMS, REFERENCE, label="ref", author="x", setup=SETUP)
    shares = [(v.spec.limit - abs(v.value)) / v.spec.limit for v in case.stage.specs.values()]
    assert worst_margin(case.stage) == pytest.approx(min(shares))
    tighter = {"settling_time": 0.45}
    ts = case.stage.specs["settling_time"].value
    assert worst_margin(case.stage, tighter) == pytest.approx(min(min(shares),
                                                                  (0.45 - ts) / 0.45))


def test_a_step_that_never_settles_still_ranks_by_its_remaining_error():
    slow = simulate_case(LINK, PARAMS, LINK_START, label="a", author="x", setup=SETUP)
    slower = simulate_case(LINK, PARAMS, {**LINK_START, "q1": 0.1}, label="b", author="x",
                           setup=SETUP)
    assert np.isinf(slow.stage.metrics.settling_time_s)
    assert worst_margin(slower.stage) < worst_margin(slow.stage) < -1.0


def test_one_knob_at_a_time_improves_the_worst_margin_at_every_step():
    start = simulate_case(LINK, PARAMS, LINK_START, label="start", author="workbook",
                          setup=SETUP)
    log = one_at_a_time(LINK, PARAMS, start, setup=SETUP, knobs=("q1", "q2", "q3", "q4", "r"))
    margins = [worst_margin(start.stage)] + [worst_margin(s.case.stage) for s in log.steps]
    assert all(b > a for a, b in zip(margins, margins[1:], strict=False))
    assert log.met and log.result.stage.passed
    for prev, step in zip([start, *[s.case for s in log.steps]], log.steps, strict=False):
        changed = [k for k in prev.values if prev.values[k] != step.case.values[k]]
        assert len(changed) == 1  # one knob at a time
    d = log.to_dict()
    assert d["met"] and len(d["steps"]) == len(log.steps)


def test_raising_r_lowers_the_gain_and_each_q_moves_by_a_decade():

    base = simulate_case(LINK, PARAMS, LINK_START, label="start", author="workbook",
                         setup=SETUP)
    variations = vary_each(LINK, PARAMS, base, setup=SETUP,
                             knobs=("q1", "q2", "q3", "q4", "r"), values_of={})
    assert len(variations) == 10
    for v in variations:
        ratio = v.case.values[v.knob] / base.values[v.knob]
        assert ratio == pytest.approx(10.0 if v.direction == "up" else 0.1)
    norm = {v.direction: np.linalg.norm(v.case.gain) for v in variations if v.knob == "r"}
    assert norm["up"] < np.linalg.norm(base.gain) < norm["down"]


def _rig(beq):
    return LinearModelRig(LINK.linear_model(PARAMS.replace(Beq=beq)), lab=LINK.id,
                          sample_time_s=1e-3)


def _on(rig, name):
    """Run a gain on ``rig`` with the controller the study simulates with."""
    def run(gain):
        made = LINK.design_space().make(PARAMS, REFERENCE, gain=gain)
        ctrl = made.make_controller(SETUP.setpoint_samples(1e-3), sample_time_s=1e-3)
        return run_tracking(name, rig, ctrl, SETUP)
    return run


def test_retune_when_the_rig_misses_a_specification():
    case = simulate_case(LINK, PARAMS, REFERENCE, label="flexlab's", author="tuner",
                         setup=SETUP)
    assert case.stage.passed
    rig = _rig(0.03)  # much more friction than the design model: the rig is slower
    measured = _on(rig, "full_state")(case.gain)
    assert not measured.specs["settling_time"].passed
    study = DesignStudy("LQR", case, case.label, (), case)
    retune = retune_on_rig(LINK, PARAMS, study, simulated=case.stage, measured=measured,
                           run_on_rig=_on(rig, "full_state_retuned"))
    lost = measured.specs["settling_time"].value - case.stage.specs["settling_time"].value
    assert retune.needed and retune.tightened_limits["settling_time"] == pytest.approx(
        0.5 - lost)
    assert retune.stage is not None and retune.stage.name == "full_state_retuned"
    assert retune.stage.specs["settling_time"].value < measured.specs["settling_time"].value
    assert retune.to_dict()["rig_stage"] == "full_state_retuned"


def test_no_retune_when_the_rig_meets_every_specification():
    case = simulate_case(LINK, PARAMS, REFERENCE, label="flexlab's", author="tuner",
                         setup=SETUP)
    measured = _on(_rig(PARAMS.Beq), "full_state")(case.gain)
    study = DesignStudy("LQR", case, case.label, (), case)

    def never(gain):
        raise AssertionError("no rig run expected")

    retune = retune_on_rig(LINK, PARAMS, study, simulated=case.stage, measured=measured,
                           run_on_rig=never)
    assert not retune.needed and retune.stage is None
    assert "no re-tuning was needed" in retune.reason


def test_the_study_again_from_its_record_draws_the_same_runs():
    from flexlab.labs.workbook_designs import cart_study

    cart = load_lab("linear-flexible-joint")
    config = cart.config_type()
    params = cart.nominal_parameters()
    setup = config.tracking_setup()
    study = cart_study(cart, params, config, setup)
    again = rehydrate_study(cart, params, study.to_dict(), setup=setup)
    for a, b in zip(study.variations, again.variations, strict=True):
        assert np.array_equal(a.case.stage.run["x_2"], b.case.stage.run["x_2"])
    assert np.array_equal(study.start.gain, again.start.gain)
    assert again.to_dict()["start"] == study.to_dict()["start"]
