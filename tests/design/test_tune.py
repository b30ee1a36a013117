"""The LQR tuner against the specification checks of the reference loop."""

import dataclasses
import json

import numpy as np
import pytest

from flexlab.analysis.specs import Spec
from flexlab.cli import main
from flexlab.control.state_feedback import StateFeedback
from flexlab.design.lqr import lqr
from flexlab.design.tune import confirm_on_rig, sweep, tune
from flexlab.errors import DesignError
from flexlab.labs import rotary_flexible_link as lab
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.tracking import TrackingSetup, run_tracking

#: flexlab 0.1.0's experiment (286.5 deg/s, the step-size band, 6.06 s), on which a
#: filtered-derivative design keeps a 10 % margin everywhere: the tuner's own tests.
OLD_EXPERIMENT = lab.LabConfig(rate_limit_deg_s=286.5, band_rule="step",
                               tracking_duration_s=6.06, estimator="filtered-derivative")


@pytest.fixture(scope="module")
def problem():
    return lab.tuning_problem(config=OLD_EXPERIMENT)


def _reference(problem, K, params=None):
    model = problem.model_factory(params if params is not None else problem.params)
    controller = StateFeedback(K, positions=problem.positions,
                               setpoint=problem.setup.setpoint_samples(1e-3), sample_time_s=1e-3,
                               zero_at_start=problem.zero_at_start,
                               derivative_cutoff_rad_s=problem.derivative_cutoff_rad_s)
    return run_tracking("check", LinearModelRig(model, lab=problem.lab), controller,
                        problem.setup)


@pytest.mark.parametrize("criterion", ["least-voltage", "robust"])
def test_tuned_design_passes_every_spec_with_the_margin_on_the_reference_loop(problem,
                                                                             criterion):
    res = tune(problem, margin=0.1, criterion=criterion, n_global=256, n_local=128)
    assert res.passed and res.blocking is None
    assert res.evaluated == 257 + 128
    K = lqr(problem.model_factory(problem.params), Q=np.diag(res.q), R=res.r).gain
    np.testing.assert_allclose(res.K, K, rtol=1e-9)
    stage = _reference(problem, K)
    for key, spec in stage.specs.items():
        assert spec.value <= 0.9 * spec.spec.limit, key
        assert res.specs[key]["value"] == pytest.approx(spec.value, abs=1e-9)
        assert res.specs[key]["pass_with_margin"]
    assert res.worst_case["plants"][0] == "nominal"
    if criterion == "robust":
        assert len(res.worst_case["plants"]) == 1 + len(problem.robust_family)
        # the worst case over the family, checked on the reference loop for one plant
        label, values = problem.robust_family[1]
        fam = _reference(problem, K, problem.params.replace(**values))
        margin = min(1 - s.value / s.spec.limit for s in fam.specs.values())
        i = res.worst_case["plants"].index(label)
        assert res.worst_case["margin_per_plant"][i] == pytest.approx(margin, abs=1e-9)
        assert res.worst_case["worst_margin"] <= margin + 1e-12


def test_least_voltage_chooses_less_voltage_than_robust(problem):
    lv = tune(problem, criterion="least-voltage", n_global=256, n_local=128)
    rb = tune(problem, criterion="robust", n_global=256, n_local=128)
    assert lv.metrics["max_abs_voltage_V"] <= rb.metrics["max_abs_voltage_V"] + 1e-12
    assert rb.worst_case["worst_margin"] >= lv.worst_case["worst_margin"] - 1e-12


def test_a_spec_that_cannot_be_met_names_the_blocking_spec_and_by_how_much(problem):
    specs = tuple(dataclasses.replace(s, limit=0.15) if s.key == "settling_time" else s
                  for s in problem.setup.specs)
    setup = dataclasses.replace(problem.setup, specs=specs)
    hard = dataclasses.replace(problem, setup=setup)
    res = tune(hard, margin=0.1, criterion="least-voltage", n_global=128, n_local=64)
    assert not res.passed
    b = res.blocking
    assert b["spec"] == "settling_time"
    assert b["target"] == pytest.approx(0.135)
    assert b["value"] > 0.135
    assert b["excess"] == pytest.approx(b["value"] - 0.135)
    assert b["excess_percent_of_target"] == pytest.approx(100 * (b["value"] / 0.135 - 1))
    assert "none met every specification" in res.rule


def test_sweep_tabulates_gains_and_metrics_against_the_reference(problem):
    rows = sweep(problem, "q2", values=[100.0, 700.0, 5000.0])
    assert [r["q2"] for r in rows] == [100.0, 700.0, 5000.0]
    q = list(problem.base_q)
    q[1] = 5000.0
    ref = lqr(problem.model_factory(problem.params), Q=np.diag(q), R=1.0).gain
    np.testing.assert_allclose(rows[2]["K"], ref, rtol=1e-9)
    stage = _reference(problem, ref)
    assert rows[2]["max_abs_deflection_deg"] == pytest.approx(
        stage.specs["deflection"].value, abs=1e-9)
    # more weight on alpha: less deflection
    d = [r["max_abs_deflection_deg"] for r in rows]
    assert d[0] > d[1] > d[2]
    assert len(sweep(problem, "r")) == 13


def test_bad_inputs_are_refused(problem):
    with pytest.raises(DesignError, match=r"margin is a fraction of each limit in \[0, 1\).*"
                                          r"got -0.1"):
        tune(problem, margin=-0.1)
    with pytest.raises(DesignError, match="unknown criterion 'fastest'; choose one of "
                                          "least-voltage, robust"):
        tune(problem, criterion="fastest")
    with pytest.raises(DesignError, match="unknown weight 'q9' to sweep; choose one of "
                                          "q1, q2, q3, q4, r"):
        sweep(problem, "q9")
    with pytest.raises(DesignError, match="sweep values must be finite and non-negative"):
        sweep(problem, "q1", values=[-1.0])


def test_tuning_problem_uses_the_labs_tracking_setup():
    config = lab.LabConfig(settling_band=0.05)
    p = lab.tuning_problem(config=config)
    assert p.setup.settling_band == 0.05
    assert p.derivative_cutoff_rad_s == lab.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S
    assert p.zero_at_start == ("alpha",)
    assert [s.key for s in p.setup.specs] == [s.key for s in lab.SPECS]
    assert isinstance(p.setup, TrackingSetup) and isinstance(p.setup.specs[0], Spec)


def test_cli_tune_confirms_on_the_twin(capsys):
    code = main(["tune", "--lab", "rotary-flexible-link", "--json"])
    out = json.loads(capsys.readouterr().out)
    # at the workbook's setpoint the filtered-derivative design passes in simulation; the
    # twin's verdict decides the exit status (1 when the rig misses a specification)
    assert out["passed"] and out["criterion"] == "robust"
    assert code == (0 if out["rig"]["all_specs_pass"] else 1)
    assert out["candidates_evaluated"] == 1537
    assert out["rig"]["seed"] == 0
    assert set(out["rig"]["specs"]) == {"settling_time", "overshoot", "deflection",
                                        "voltage"}
    problem = lab.tuning_problem()
    assert np.degrees(problem.setup.setpoint.output_rate_per_s) == pytest.approx(3000.0)
    assert problem.setup.band_rule == "level"
    res = tune(problem)
    assert out["K"] == pytest.approx(res.K.tolist(), rel=1e-12)
    again = confirm_on_rig(problem, res, seed=0)
    for key, spec in again["specs"].items():  # the same twin run (inf: it never settled)
        got, want = float(spec["value"]), float(out["rig"]["specs"][key]["value"])
        assert got == want or abs(got - want) <= 1e-12, key


def test_cli_sweep_table_and_plot(capsys, tmp_path):
    png = tmp_path / "q2.png"
    assert main(["tune", "--lab", "rotary-flexible-link", "--sweep", "q2", "--plot",
                 str(png)]) == 0
    text = capsys.readouterr().out
    assert "gains and simulated metrics versus q2" in text
    assert len([ln for ln in text.splitlines() if ln.strip().endswith(("pass", "FAIL"))]) == 13
    assert png.stat().st_size > 10_000
    assert main(["tune", "--lab", "rotary-flexible-link", "--sweep", "q9"]) == 2
    assert "unknown weight 'q9'" in capsys.readouterr().err
    assert main(["tune", "--lab", "rotary-flexible-link", "--margin", "-0.2"]) == 2
    assert "got -0.2" in capsys.readouterr().err
