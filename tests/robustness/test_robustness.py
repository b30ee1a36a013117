"""Robustness studies: the same numbers however they run, checked inputs, the report."""

import functools
import json
import re

import numpy as np
import pytest

from flexlab.errors import DataError, DesignError, ParameterError
from flexlab.labs import linear_flexible_joint as cart_lab
from flexlab.labs import rotary_flexible_link as link_lab
from flexlab.report.robustness import write_robustness_report
from flexlab.rigs.virtual_linear import VirtualLinearFlexibleJointRig
from flexlab.rigs.virtual_link import TwinParameters, VirtualFlexibleLinkRig
from flexlab.robustness import gain_from_results, load_distributions, run_robustness
from flexlab.sim.jit import have_numba
from flexlab.tracking import run_tracking

pytestmark = pytest.mark.skipif(not have_numba(), reason="studies run on the compiled twin")
K = (14.0, -30.0, 1.2, 0.45)


@pytest.fixture(scope="module")
def study():
    return run_robustness("rotary-flexible-link", runs=6, seed=20, gain=K, chunk_runs=4)


def test_a_run_is_the_lab_stage_on_that_twin_seed(study):
    # run 2 of a study with seed 20 is the twin unit of seed 22, tracked as the lab does
    config = link_lab.LabConfig()
    setup = config.tracking_setup()
    # the lab's own controller: its estimator (the Kalman filter of the nominal model)
    controller = link_lab.runtime_controller(np.array(K), setup.setpoint_samples(1e-3),
                                             sample_time_s=1e-3, config=config)
    stage = run_tracking("full_state", VirtualFlexibleLinkRig(seed=22), controller, setup)
    d = stage.to_dict()
    for key in ("settling_time_s", "overshoot_percent", "max_abs_deflection_deg",
                "max_abs_voltage_V"):
        assert study.values[key][2] == pytest.approx(d[key], abs=1e-9), key
    frac = study.pass_fraction
    assert set(frac) == {"settling_time", "overshoot", "deflection", "voltage"}
    v = study.values["settling_time_s"]
    assert frac["settling_time"] == pytest.approx(np.mean(v <= 0.5))


def test_chunking_and_a_two_worker_dask_cluster_give_identical_numbers(study):
    pytest.importorskip("dask.distributed")
    other = run_robustness("rotary-flexible-link", runs=6, seed=20, gain=K, chunk_runs=2,
                           dask_local=True, dask_processes=False)
    assert other.scheduler.startswith("dask LocalCluster (2 workers")
    for key, v in study.values.items():
        np.testing.assert_array_equal(other.values[key], v)
    a, b = study.to_dict(), other.to_dict()
    for d in (a, b):
        d.pop("elapsed_s"), d.pop("scheduler")
    assert a == b


def test_local_worker_processes_give_identical_numbers(study):
    other = run_robustness("rotary-flexible-link", runs=6, seed=20, gain=K, chunk_runs=3,
                           workers=2)
    assert other.scheduler == "local (compiled twin, 2 processes)"
    for key, v in study.values.items():
        np.testing.assert_array_equal(other.values[key], v)


def test_distributions_from_a_toml_file(tmp_path):
    f = tmp_path / "d.toml"
    f.write_text("[parameters.Ks]\nuniform = [0.9, 1.0]\n[parameters.coulomb_torque]\n"
                 "value = 0.03\n")
    dists = load_distributions(f, "rotary-flexible-link")
    assert dists == {"Ks": {"uniform": [0.9, 1.0]}, "coulomb_torque": {"value": 0.03}}
    res = run_robustness("rotary-flexible-link", runs=3, seed=0, gain=K, distributions=dists)
    assert res.to_dict()["distributions"] == dists
    # the drawn stiffness replaces the twin's: softer units deflect more than the defaults
    base = run_robustness("rotary-flexible-link", runs=3, seed=0, gain=K)
    assert np.all(res.values["max_abs_deflection_deg"]
                  != base.values["max_abs_deflection_deg"])
    f.write_text("[parameters.stiffness]\nuniform = [1, 2]\n")
    with pytest.raises(ParameterError, match="unknown twin parameter 'stiffness'"):
        load_distributions(f, "rotary-flexible-link")
    f.write_text("[parameters.Ks]\nuniform = [2, 1]\n")
    with pytest.raises(ParameterError, match="uniform needs low < high"):
        load_distributions(f, "rotary-flexible-link")
    f.write_text("[parameters.Ks\n")
    with pytest.raises(DataError, match="cannot read the distributions file"):
        load_distributions(f, "rotary-flexible-link")
    assert TwinParameters.draw(0).Ks != 0.95


def test_the_cart_runs_its_lqi_with_the_spring_deflection_derived():
    # the cart's default design is its LQI (K and Ki), its deflection dx = x_2 - x_c: run 1
    # of a study with seed 5 is the lab's LQI stage on the twin unit of seed 6
    config = cart_lab.LinearFlexibleJointConfig()
    design = cart_lab.default_design(cart_lab.nominal_parameters())
    gain, ki = design.lqi.gain, design.lqi.Ki
    res = run_robustness(cart_lab.LAB.id, runs=3, seed=5)
    assert res.gain == pytest.approx(tuple(gain), rel=1e-12)
    assert res.integral_gain == pytest.approx(ki, rel=1e-12)
    stage = cart_lab.run_cart_tracking("lqi_rig", VirtualLinearFlexibleJointRig(seed=6), gain,
                                       config, integral_gain=ki).to_dict()
    for key in ("settling_time_s", "overshoot_percent", "max_abs_deflection_mm",
                "max_abs_voltage_V"):
        assert res.values[key][1] == pytest.approx(stage[key], abs=1e-9), key
    assert res.values["steady_state_error_mm"][1] == pytest.approx(
        abs(stage["steady_state_error_mm"]), abs=1e-9)
    assert res.to_dict()["integral_gain"] == pytest.approx(ki)
    # four entries: the LQR stage (no integral action), as the lab's first stage runs it
    lqr = run_robustness(cart_lab.LAB.id, runs=1, seed=6, gain=design.gain)
    first = cart_lab.run_cart_tracking("lqr_rig", VirtualLinearFlexibleJointRig(seed=6),
                                       design.gain, config).to_dict()
    assert lqr.integral_gain == 0.0
    assert lqr.values["overshoot_percent"][0] == pytest.approx(first["overshoot_percent"],
                                                               abs=1e-9)


def test_bad_requests_are_refused_with_one_line(monkeypatch):
    with pytest.raises(DesignError, match="--runs must be a positive integer"):
        run_robustness("rotary-flexible-link", runs=0, gain=K)
    with pytest.raises(DesignError, match=re.escape(
            "the gain needs 4 finite entries (theta, alpha, theta_dot, alpha_dot); got [1, 2]")):
        run_robustness("rotary-flexible-link", runs=2, gain=(1.0, 2.0))
    with pytest.raises(DesignError, match=re.escape(
            "the gain needs 4 finite entries (x_c, x_2, x_c_dot, x_2_dot), or 5 with the "
            "integral gain Ki last; got [1, 2, 3, 4, 5, 6]")):
        run_robustness("linear-flexible-joint", runs=2, gain=(1, 2, 3, 4, 5, 6))
    with pytest.raises(DesignError, match="has no partial-state feedback stage"):
        run_robustness("linear-flexible-joint", runs=2, gain=(1, 2, 3, 4), partial=True)
    # a conditional integrator has no linear form: the cart's LQI cannot be compiled then
    monkeypatch.setattr(cart_lab, "LinearFlexibleJointConfig", functools.partial(
        cart_lab.LinearFlexibleJointConfig, integrator="conditional"))
    with pytest.raises(DesignError, match="linear-flexible-joint's is not linear"):
        run_robustness("linear-flexible-joint", runs=2)


def test_gain_from_results_and_the_report(study, tmp_path):
    p = tmp_path / "results.json"
    p.write_text(json.dumps({"lab": "rotary-flexible-link", "design": {"K": list(K)}}))
    lab, gain = gain_from_results(p)
    assert lab == "rotary-flexible-link" and gain.tolist() == list(K)
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(DataError, match="not a lab's results.json"):
        gain_from_results(tmp_path / "bad.json")
    html = write_robustness_report(study, tmp_path / "out" / "robustness.html").read_text()
    assert html.count("<figure ") == 4 and "6 twin units (seeds 20 to 25)" in html
    d = study.to_dict()
    assert d["runs"] == 6 and d["elapsed_s"] > 0
    assert d["worst_cases"][0]["twin_seed"] in range(20, 26)
