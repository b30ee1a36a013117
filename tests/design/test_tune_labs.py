"""The tuner on the rotary flexible joint (pole placement) and the linear flexible joint (LQI,
LQR), checked against the Python reference loop, the lab's controllers and the twins."""

import dataclasses
import json

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.design.lqi import lqi
from flexlab.design.lqr import lqr
from flexlab.design.tune import confirm_on_rig, evaluate, sweep, tune
from flexlab.design.tune_report import tuning_text
from flexlab.design.tuning_forms import gain_forms
from flexlab.errors import DesignError
from flexlab.labs.registry import load_lab
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.tracking import run_tracking

JOINT, CART = "rotary-flexible-joint", "linear-flexible-joint"


def _reference(lab, problem, K, ki=None, params=None):
    """The lab's controller on the Python loop of the design model (no compiled path)."""
    model = problem.model_factory(params if params is not None else problem.params)
    kw = {} if ki is None else {"integral_gain": ki}
    ctrl = lab.runtime_controller(np.asarray(K), problem.setup.setpoint_samples(1e-3),
                                  sample_time_s=1e-3, **kw)
    return run_tracking("check", LinearModelRig(model, lab=lab.id, compiled=False), ctrl,
                        problem.setup)


def _twin(lab, problem, K, seed, ki=None):
    """The tracking experiment with the gain on a fresh twin of ``seed``."""
    kw = {} if ki is None else {"integral_gain": ki}
    rig = lab.make_virtual_rig(seed)
    ctrl = lab.runtime_controller(np.asarray(K), problem.setup.setpoint_samples(1e-3),
                                  sample_time_s=1e-3, **kw)
    return run_tracking("twin", rig, ctrl, problem.setup)


@pytest.fixture(scope="module")
def joint():
    lab = load_lab(JOINT)
    problem = lab.tuning_problem()
    return lab, problem, tune(problem)


@pytest.fixture(scope="module")
def cart_lqi():
    lab = load_lab(CART)
    problem = lab.tuning_problem()
    return lab, problem, tune(problem, n_global=512, n_local=256)


@pytest.fixture(scope="module")
def cart_lqr():
    lab = load_lab(CART)
    problem = lab.tuning_problem(integral=False)
    return lab, problem, tune(problem, n_global=256, n_local=128)


# --- the rotary flexible joint: zeta and wn ------------------------------------------------
def test_joint_design_passes_every_spec_with_the_margin_on_the_reference_loop(joint):
    lab, problem, res = joint
    assert res.passed and res.blocking is None and res.family == "pole placement"
    assert res.criterion == "robust" and res.evaluated == 257 + 128
    stage = _reference(lab, problem, res.K)
    for key, spec in stage.specs.items():
        assert spec.value <= 0.9 * spec.spec.limit, key
        assert res.specs[key]["value"] == pytest.approx(spec.value, abs=1e-9), key
    # the worst case over the family, one plant checked on the reference loop
    label, values = problem.robust_family[0]
    fam = _reference(lab, problem, res.K, params=problem.params.replace(**values))
    margin = min(1 - s.value / s.spec.limit for s in fam.specs.values())
    i = res.worst_case["plants"].index(label)
    assert res.worst_case["margin_per_plant"][i] == pytest.approx(margin, abs=1e-9)


def test_joint_gain_places_the_requested_poles(joint):
    lab, problem, res = joint
    zeta, wn = res.parameters["zeta"], res.parameters["wn"]
    assert 0.4 <= zeta <= 0.95 and 5 <= wn <= 40
    wd = wn * np.sqrt(1 - zeta**2)
    want = np.sort_complex(np.array([-zeta * wn + 1j * wd, -zeta * wn - 1j * wd, -30, -40]))
    model = lab.linear_model(problem.params)
    got = np.sort_complex(np.linalg.eigvals(model.A - model.B @ res.K[None, :]))
    np.testing.assert_allclose(got, want, rtol=1e-8)
    placed = np.sort_complex(np.array([complex(*p) for p in res.closed_loop_poles]))
    np.testing.assert_allclose(placed, want, rtol=1e-8)
    assert res.design["extra_poles"] == [-30.0, -40.0]


@pytest.mark.parametrize("seed", [0, 3])
def test_joint_confirmation_is_the_twins_measurement(joint, seed):
    lab, problem, res = joint
    rig = confirm_on_rig(problem, res, seed=seed)
    stage = _twin(lab, problem, res.K, seed)
    assert rig["kind"] == "virtual" and rig["seed"] == seed
    for key, spec in stage.specs.items():
        assert rig["specs"][key]["value"] == pytest.approx(spec.value, abs=1e-12), key
    assert rig["all_specs_pass"] == stage.passed


def test_joint_least_voltage_asks_less_voltage_than_robust(joint):
    _, problem, robust = joint
    cheap = tune(problem, criterion="least-voltage")
    assert cheap.passed
    assert cheap.metrics["max_abs_voltage_V"] <= robust.metrics["max_abs_voltage_V"] + 1e-12
    assert cheap.worst_case["worst_margin"] <= robust.worst_case["worst_margin"] + 1e-12


def test_joint_extra_poles_scaled_are_searched_and_placed():
    lab = load_lab(JOINT)
    problem = lab.tuning_problem(scale_extra_poles=True, extra_poles=(-35.0, -45.0))
    assert problem.weight_names == ("zeta", "wn", "extra_scale")
    res = tune(problem, n_global=128, n_local=64, criterion="least-voltage")
    s = res.parameters["extra_scale"]
    assert res.design["extra_poles"] == pytest.approx([-35.0 * s, -45.0 * s])
    model = lab.linear_model(problem.params)
    got = np.linalg.eigvals(model.A - model.B @ res.K[None, :])
    for p in (-35.0 * s, -45.0 * s):
        assert np.min(np.abs(got - p)) < 1e-6 * abs(p)


def test_joint_sweeps_follow_the_physics(joint):
    _, problem, _ = joint
    rows = sweep(problem, "wn", values=[12.0, 16.0, 20.0, 25.0, 30.0, 35.0])
    ts = [r["settling_time_s"] for r in rows]
    assert np.all(np.diff(ts) < 0), ts  # faster pair, faster settling
    # K1 = d0 / (b0 of theta): the constant coefficient zeta-free, wn^2 * 30 * 40
    k1 = np.array([r["K"][0] for r in rows])
    wn = np.array([r["wn"] for r in rows])
    np.testing.assert_allclose(k1 / k1[0], (wn / wn[0]) ** 2, rtol=1e-9)
    rows = sweep(problem, "zeta", values=[0.45, 0.55, 0.65, 0.75])
    po = [r["overshoot_percent"] for r in rows]
    assert np.all(np.diff(po) < 0), po  # more damping, less overshoot
    from flexlab.labs.rotary_flexible_joint import RotaryFlexibleJointConfig

    wn0 = RotaryFlexibleJointConfig().wn  # the lab's own dominant frequency, held
    assert rows[0]["poles"][0] == pytest.approx([-0.45 * wn0, wn0 * np.sqrt(1 - 0.45**2)])
    with pytest.raises(DesignError, match="unknown parameter 'q1' to sweep; choose one of "
                                          "zeta, wn"):
        sweep(problem, "q1")
    with pytest.raises(DesignError, match="unknown parameter 'r' to sweep"):
        sweep(problem, "r")


# --- the linear flexible joint: the workbook's LQI -----------------------------------------
def test_cart_lqi_blocks_and_says_which_spec_and_by_how_much(cart_lqi):
    lab, problem, res = cart_lqi
    assert res.family == "LQI" and not res.passed
    # the specifications and the integrator are the lab's, untouched
    assert [(s.key, s.limit) for s in problem.setup.specs] == \
        [(s.key, s.limit) for s in lab.config_type().tracking_setup().specs]
    assert lab.config_type().integrator == "plain"
    b = res.blocking
    spec = res.specs[b["spec"]]
    assert b["value"] == spec["value"] and b["target"] == pytest.approx(0.9 * spec["limit"])
    assert b["excess"] == pytest.approx(b["value"] - b["target"])
    assert min(s["margin"] for s in res.specs.values()) == spec["margin"]
    assert b["others_met"] == all(s["pass_with_margin"] for k, s in res.specs.items()
                                  if k != b["spec"])
    assert b["note"] and "31.7 %" in b["note"]
    # the blocking value is the reference loop's, with the design's own K and Ki
    d = lqi(lab.linear_model(problem.params), Q=np.diag(res.q), R=res.r, output="x_2")
    np.testing.assert_allclose(res.K, d.gain, rtol=1e-8)
    assert res.integral_gain == pytest.approx(d.Ki, rel=1e-8)
    stage = _reference(lab, problem, res.K, ki=res.integral_gain)
    for key, s in stage.specs.items():
        assert res.specs[key]["value"] == pytest.approx(s.value, abs=1e-9), key
    assert stage.run.meta["controller"]["integrator"] == "plain"


def test_cart_lqi_no_candidate_meets_overshoot_and_steady_state_error_together(cart_lqi):
    """The plain integrator's zero net error area: a step without steady-state error comes
    back as overshoot; every searched candidate fails one of the two."""
    _, problem, res = cart_lqi
    q = np.vstack([problem.base_q, np.geomspace([1e2, 1e1, 1e-2, 1.0, 1e3],
                                                [1e6, 1e6, 1e3, 1e4, 1e8], 64)])
    ev = evaluate(problem, q)
    po = ev["values"]["overshoot_percent"][0]
    ess = ev["values"]["steady_state_error_mm"][0]
    limit = {s.key: s.limit for s in problem.setup.specs}
    assert not np.any((po <= limit["overshoot"]) & (ess <= limit["steady_state_error"]))
    offs = {t["spec"]: t for t in res.blocking["trade_offs"]}
    assert set(offs) == {s.key for s in problem.setup.specs} - {res.blocking["spec"]}


def test_cart_fewest_failing_rule_fails_no_more_specs_than_the_worst_margin_rule(cart_lqi):
    _, problem, res = cart_lqi
    other = tune(dataclasses.replace(problem, closest="worst-margin"), n_global=512,
                 n_local=256)
    failing = sum(not s["pass_with_margin"] for s in res.specs.values())
    assert failing <= sum(not s["pass_with_margin"] for s in other.specs.values())


def test_cart_confirmation_is_the_twins_measurement(cart_lqi):
    lab, problem, res = cart_lqi
    rig = confirm_on_rig(problem, res, seed=2)
    stage = _twin(lab, problem, res.K, 2, ki=res.integral_gain)
    for key, spec in stage.specs.items():
        assert rig["specs"][key]["value"] == pytest.approx(spec.value, abs=1e-12), key


def test_cart_lqr_stage_passes_in_simulation_and_its_twin_is_measured(cart_lqr):
    lab, problem, res = cart_lqr
    assert res.family == "LQR" and res.passed and res.integral_gain is None
    K = lqr(lab.linear_model(problem.params), Q=np.diag(res.q), R=res.r).gain
    np.testing.assert_allclose(res.K, K, rtol=1e-8)
    stage = _reference(lab, problem, K)
    for key, spec in stage.specs.items():
        assert spec.value <= 0.9 * spec.spec.limit, key
        assert res.specs[key]["value"] == pytest.approx(spec.value, abs=1e-9), key
    # the spring deflection (a derived signal) is measured as the lab measures it
    assert res.metrics["max_abs_deflection_mm"] == pytest.approx(
        stage.metrics.max_abs_deflection * 1e3, abs=1e-9)
    rig = confirm_on_rig(problem, res, seed=0)
    twin = _twin(lab, problem, K, 0)
    assert rig["specs"]["steady_state_error"]["value"] == pytest.approx(
        twin.specs["steady_state_error"].value, abs=1e-12)


def test_cart_sweep_of_the_integral_weight(cart_lqi):
    _, problem, _ = cart_lqi
    rows = sweep(problem, "q5", values=[1e4, 3e4, 1e5, 3e5, 1e6])
    ki = [r["Ki"] for r in rows]
    po = [r["overshoot_percent"] for r in rows]
    assert np.all(np.diff(ki) > 0) and np.all(np.diff(po) > 0)
    assert [len(r["K"]) for r in rows] == [4] * 5 and rows[0]["q"][4] == 1e4


def test_forms_built_from_the_basis_equal_the_controllers_own():
    for lab_id, ki in ((JOINT, None), (CART, 480.0)):
        lab = load_lab(lab_id)
        sp = lab.config_type().tracking_setup().setpoint_samples(1e-3)
        gains = np.array([[27.5, -12.5, 2.7, 1.7], [150.0, 26.0, 8.2, 8.9]])
        if ki is not None:
            gains = np.column_stack([gains, [ki, 2 * ki]])
        forms = gain_forms(lab.runtime_controller, gains, setpoint=sp, sample_time_s=1e-3,
                           n_samples=sp.size, integral=ki is not None)
        for row, form in zip(gains, forms, strict=True):
            kw = {} if ki is None else {"integral_gain": row[-1]}
            own = lab.runtime_controller(row[:4], sp, sample_time_s=1e-3, **kw).linear_form(
                sp.size)
            for name in ("A", "By", "Br", "C", "Dy", "Dr", "z0", "Z0y"):
                np.testing.assert_allclose(getattr(form, name), getattr(own, name),
                                           rtol=1e-12, atol=1e-9, err_msg=name)
            assert list(form.signals) == list(own.signals)


def test_a_controller_not_affine_in_its_gains_gets_its_own_form_per_candidate():
    lab = load_lab(JOINT)
    sp = lab.config_type().tracking_setup().setpoint_samples(1e-3)

    def odd(K, setpoint, *, sample_time_s):  # the estimator's matrix depends on K1
        ctrl = lab.runtime_controller(K, setpoint, sample_time_s=sample_time_s)

        class Odd:
            def linear_form(self, n):
                f = ctrl.linear_form(n)
                return dataclasses.replace(f, A=f.A * (1 + 1e-3 * K[0]))
        return Odd()

    gains = np.array([[27.5, -12.5, 2.7, 1.7], [40.0, -15.0, 4.2, 3.0]])
    forms = gain_forms(odd, gains, setpoint=sp, sample_time_s=1e-3, n_samples=sp.size)
    for row, form in zip(gains, forms, strict=True):
        own = odd(row, sp, sample_time_s=1e-3).linear_form(sp.size)
        np.testing.assert_array_equal(form.A, own.A)
        np.testing.assert_array_equal(form.C, own.C)


def test_refusals():
    lab = load_lab(CART)
    problem = lab.tuning_problem()
    with pytest.raises(DesignError, match="linear-flexible-joint defines no plant family for "
                                          "the robust criterion"):
        tune(dataclasses.replace(problem, robust_family=()), criterion="robust")
    with pytest.raises(DesignError, match="the tuner tunes the workbook's plain integrator; "
                                          "the 'delayed' integrator is not a linear"):
        lab.tuning_problem(config=lab.make_config(integrator="delayed"))
    joint = load_lab(JOINT)
    with pytest.raises(DesignError, match="the tuner searches zeta and wn of the dominant "
                                          "pair; this configuration gives its four poles"):
        joint.tuning_problem(config=joint.make_config(poles=(-12 + 16j, -12 - 16j, -30, -40)))


# --- the command line ----------------------------------------------------------------------
def test_cli_joint_tunes_and_confirms(capsys, joint):
    _, _, res = joint
    assert main(["tune", "--lab", JOINT, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["family"] == "pole placement" and "chosen_q" not in out
    assert out["chosen"] == pytest.approx(res.parameters, rel=1e-12)
    assert out["K"] == pytest.approx(res.K.tolist(), rel=1e-12)
    assert out["rig"]["all_specs_pass"] and out["rig"]["seed"] == 0
    text = tuning_text(JOINT, res, None)
    assert text.startswith("pole placement tuning of rotary-flexible-joint: criterion robust")
    assert f"zeta = {res.parameters['zeta']:.4g}, wn = " in text
    assert "extra poles -30, -40" in text and "evaluated 385 pole sets" in text


def test_cli_cart_reports_the_blocking_spec_and_exits_1(capsys, cart_lqi, cart_lqr):
    assert main(["tune", "--lab", CART, "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["family"] == "LQI" and not out["passed"] and out["Ki"] > 0
    assert out["blocking"]["spec"] in {"overshoot", "steady_state_error"}
    assert out["rig"]["kind"] == "virtual" and not out["rig"]["all_specs_pass"]
    _, problem, res = cart_lqi
    text = tuning_text(CART, res, None, problem.notes)
    assert f"{res.blocking['label']} blocks: best" in text and "why: " in text
    _, problem, res = cart_lqr
    rig = confirm_on_rig(problem, res, seed=0)
    text = tuning_text(CART, res, rig, problem.notes)
    assert text.startswith("LQR tuning of linear-flexible-joint") and "Ki" not in text
    assert "(u = K (x_ref - x), x_ref = [x_d, x_d, 0, 0])" in text
    assert "steady_state_error on the rig: the model has no Coulomb friction" in text


def test_cli_sweeps_of_the_new_labs(capsys, tmp_path):
    png = tmp_path / "wn.png"
    assert main(["tune", "--lab", JOINT, "--sweep", "wn", "--zeta", "0.7", "--plot",
                 str(png)]) == 0
    text = capsys.readouterr().out
    assert "versus wn (other parameters fixed)" in text and png.stat().st_size > 10_000
    assert len([ln for ln in text.splitlines() if ln.strip().endswith(("pass", "FAIL"))]) == 13
    assert main(["tune", "--lab", CART, "--sweep", "q5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["family"] == "LQI" and len(out["rows"]) == 13 and "Ki" in out["rows"][0]
    assert out["rows"][6]["q5"] == pytest.approx(load_lab(CART).config_type().lqi_weights()[0][4])
