"""``flexlab robustness``: the command end to end on each lab, its files, --json, --dask,
--from a run's results.json, and the refusals the corpus cannot express."""

import functools
import json
import sys

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.jsonio import json_ready
from flexlab.labs import linear_flexible_joint as cart_lab
from flexlab.labs import load_lab
from flexlab.robustness import default_gain, robustness_labs
from flexlab.sim.jit import have_numba
from flexlab.tracking import run_tracking

pytestmark = pytest.mark.skipif(not have_numba(), reason="studies run on the compiled twin")
LINK, JOINT, CART = "rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint"
SPEC_KEYS = {LINK: {"settling_time", "overshoot", "deflection", "voltage"},
             JOINT: {"settling_time", "overshoot", "deflection", "voltage"},
             CART: {"settling_time", "overshoot", "steady_state_error", "voltage"}}


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def study(capsys, tmp_path, lab, *extra, name="out"):
    code, out, err = run_cli(capsys, "robustness", "--lab", lab, "--out", tmp_path / name,
                             "--json", *extra)
    assert code == 0, err
    return json.loads(out)


def test_every_lab_can_be_studied():
    assert robustness_labs() == (LINK, JOINT, CART)


@pytest.mark.parametrize("lab", [LINK, JOINT, CART])
def test_a_study_of_each_lab_writes_its_report_and_json(lab, capsys, tmp_path):
    d = study(capsys, tmp_path, lab, "--runs", 20, "--seed", 40)
    assert d["runs"] == 20 and d["seed"] == 40 and d["twin_seeds"] == [40, 59]
    assert d["elapsed_s"] > 0 and d["scheduler"] == "local (compiled twin)"
    assert set(d["pass_fraction"]) == SPEC_KEYS[lab]
    # the lab's default design on its nominal model (the cart's: its LQI, K then Ki)
    gain = default_gain(lab)[0]
    np.testing.assert_allclose([*d["gain"], d["integral_gain"]][:gain.size], gain, rtol=1e-12)
    assert (d["integral_gain"] != 0) == (lab == CART)
    for key, spec in d["specs"].items():
        assert 0 <= spec["pass_fraction"] <= 1 and spec["pass_fraction"] == d["pass_fraction"][key]
        assert spec["worst_twin_seed"] in range(40, 60)
    assert d["all_specs_pass_fraction"] <= min(d["pass_fraction"].values())
    out = tmp_path / "out"
    saved = json.loads((out / "robustness.json").read_text())
    assert saved == {k: v for k, v in d.items() if k not in ("out", "results", "report")}
    assert d["report"] == str(out / "robustness.html")
    html = (out / "robustness.html").read_text()
    title = load_lab(lab).title
    assert f"Robustness of a {title} design over 20 twin units (seeds 40 to 59)" in html
    assert html.count("<figure ") == len(SPEC_KEYS[lab])  # one histogram per specification
    assert html.count('src="data:image/png;base64,') >= len(SPEC_KEYS[lab])
    for s in load_lab(lab).config_type().tracking_setup().specs:
        assert f'alt="histogram of {s.metric} with the limit {s.limit:g} {s.unit}"' in html


def test_the_text_table(capsys, tmp_path):
    code, out, err = run_cli(capsys, "robustness", "--lab", JOINT, "--runs", 3, "--out",
                             tmp_path / "t")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == ("rotary-flexible-joint: 3 twin units (twin seeds 0 to 2), full-state "
                        "feedback")
    assert lines[2].startswith("design: poles placed: zeta 0.75, wn 14 rad/s")
    assert lines[4].split()[:5] == ["Servo", "angle", "settling", "time", "<="]
    assert any(line.split()[:2] == ["every", "specification"] for line in lines)
    assert lines[-1] == (f"wrote {tmp_path / 't' / 'robustness.html'} and "
                         f"{tmp_path / 't' / 'robustness.json'}")
    assert "runs in" in lines[-2] and "on local (compiled twin)" in lines[-2]
    assert "designing the lab's default controller" in err


def test_one_unit_is_the_lab_stage_on_the_python_twin(capsys, tmp_path, monkeypatch):
    """With --runs 1 the worst value is that unit's: it is the joint's tracking stage run
    on the Python twin of the same seed with the same gain."""
    d = study(capsys, tmp_path, JOINT, "--runs", 1, "--seed", 7)
    monkeypatch.setenv("FLEXLAB_TWIN", "python")
    lab = load_lab(JOINT)
    setup = lab.config_type().tracking_setup()
    ctrl = lab.runtime_controller(np.array(d["gain"]), setup.setpoint_samples(1e-3),
                                  sample_time_s=1e-3)
    values = run_tracking("full_state", lab.make_virtual_rig(7), ctrl, setup).to_dict()
    for spec in d["specs"].values():
        assert spec["worst"] == pytest.approx(abs(values[spec["metric"]]), abs=1e-9)
        assert spec["pass_fraction"] == float(values[spec["metric"]] <= spec["limit"])


def test_a_two_worker_dask_cluster_gives_the_same_numbers(capsys, tmp_path):
    pytest.importorskip("dask.distributed")
    gain = "14,-30,1.2,0.45"
    local = study(capsys, tmp_path, LINK, "--runs", 24, "--seed", 3, "--gain", gain,
                  name="local")
    dask = study(capsys, tmp_path, LINK, "--runs", 24, "--seed", 3, "--gain", gain, "--dask",
                 name="dask")
    assert dask["scheduler"] == "dask LocalCluster (2 workers, processes)"
    for d in (local, dask):
        for key in ("elapsed_s", "scheduler", "out", "results", "report"):
            d.pop(key)
    assert dask == local


def test_dask_missing_is_one_line_naming_the_extra(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if absent
    code, out, err = run_cli(capsys, "robustness", "--lab", JOINT, "--runs", 2, "--dask",
                             "--out", tmp_path / "x")
    assert (code, out) == (2, "")
    assert err == ("flexlab: error: running on a Dask cluster needs dask.distributed: "
                   "pip install 'flexlab[dask]'\n")
    assert not (tmp_path / "x").exists()


def test_a_lab_whose_controller_is_not_linear_is_refused(capsys, tmp_path, monkeypatch):
    # the cart with its conditional integrator: no linear form, no compiled study
    monkeypatch.setattr(cart_lab, "LinearFlexibleJointConfig", functools.partial(
        cart_lab.LinearFlexibleJointConfig, integrator="conditional"))
    code, out, err = run_cli(capsys, "robustness", "--lab", CART, "--runs", 2, "--out",
                             tmp_path / "x")
    assert (code, out) == (2, "")
    assert err == ("flexlab: error: a robustness study runs the lab's tracking controller "
                   "compiled, which needs it in linear form; linear-flexible-joint's is not "
                   "linear (its integrator is conditional or reset at each setpoint step)\n")


def test_from_the_results_json_of_flexlab_run(capsys, tmp_path):
    run_out = tmp_path / "run"
    code, out, err = run_cli(capsys, "run", LINK, "--seed", 2, "--out", run_out, "--json")
    assert code == 0, err
    design = json.loads((run_out / "results.json").read_text())["design"]["K"]
    d = study(capsys, tmp_path, LINK, "--runs", 2, "--seed", 2, "--from",
              run_out / "results.json")
    assert d["gain"] == design and d["integral_gain"] == 0.0
    assert d["design"] == f"the design of {run_out / 'results.json'}"
    # the same gain given by hand is the same study
    given = study(capsys, tmp_path, LINK, "--runs", 2, "--seed", 2, "--gain",
                  ",".join(repr(k) for k in design), name="given")
    assert given["specs"] == d["specs"]


def test_from_the_cart_results_takes_its_lqi(capsys, tmp_path):
    """The cart's run ends with the LQI: --from takes its K and Ki (lqi_design)."""
    lab = load_lab(CART)
    result = lab.run(lab.make_config(seed=1), progress=lambda msg: None)
    path = tmp_path / "results.json"
    path.write_text(json.dumps(json_ready(result.results)))
    d = study(capsys, tmp_path, CART, "--runs", 2, "--from", path)
    lqi = result.results["lqi_design"]
    assert d["gain"] == pytest.approx(lqi["K"], rel=1e-15)
    assert d["integral_gain"] == pytest.approx(lqi["Ki"], rel=1e-15)


def test_an_earlier_study_is_kept_and_a_users_file_left_alone(capsys, tmp_path):
    out = tmp_path / "o"
    study(capsys, tmp_path, JOINT, "--runs", 2, name="o")
    (out / "notes.txt").write_text("mine")
    study(capsys, tmp_path, JOINT, "--runs", 3, name="o")
    assert (out / "notes.txt").read_text() == "mine"
    kept = list((out / "earlier-runs").glob("*/robustness.json"))
    assert len(kept) == 1 and json.loads(kept[0].read_text())["runs"] == 2
    assert json.loads((out / "robustness.json").read_text())["runs"] == 3


def test_stopped_runs_fail_every_spec_and_read_as_infinite(capsys, tmp_path, monkeypatch):
    """A gain that lets the link bend past its 25 deg limit: the units the Python twin stops
    are the ones the study counts as stopped, and their values stay infinite (never NaN)."""
    d = study(capsys, tmp_path, LINK, "--runs", 4, "--gain", "60,-5,1,0")
    monkeypatch.setenv("FLEXLAB_TWIN", "python")
    lab = load_lab(LINK)
    setup = lab.config_type().tracking_setup()
    stopped = []
    for seed in range(4):
        ctrl = lab.runtime_controller(np.array([60.0, -5, 1, 0]), setup.setpoint_samples(1e-3),
                                      sample_time_s=1e-3)
        stage = run_tracking("full_state", lab.make_virtual_rig(seed), ctrl, setup)
        stopped.append(stage.run.meta["stop_reason"] is not None)
    assert any(stopped) and d["stopped_runs"] == sum(stopped)
    worst = {w["twin_seed"]: w for w in d["worst_cases"]}
    for seed in range(4):
        assert worst[seed]["stopped"] == stopped[seed]
        if stopped[seed]:
            assert worst[seed]["worst_ratio_to_limit"] == "inf"
            assert set(worst[seed]["failed"]) == SPEC_KEYS[LINK]
    assert "nan" not in json.dumps(d)
    code, out, _ = run_cli(capsys, "robustness", "--lab", LINK, "--runs", 4, "--gain",
                           "60,-5,1,0", "--out", tmp_path / "text")
    assert code == 0
    assert f"{sum(stopped)} runs stopped by a safety limit (they fail every specification)" in out
