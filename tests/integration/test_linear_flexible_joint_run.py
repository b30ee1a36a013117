"""A whole `flexlab run linear-flexible-joint` on the virtual rig, checked end to end."""

import json

import numpy as np
import pytest
from scipy.io import loadmat

from flexlab.cli import main
from flexlab.identify.free_oscillation import identify_two_peaks

STAGES = ("simulation", "lqr_rig", "lqi_simulation", "lqi_rig")
SPECS = ("settling_time", "overshoot", "steady_state_error", "voltage")


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lfj") / "out"
    code = main(["run", "linear-flexible-joint", "--out", str(out), "--seed", "0"])
    assert code == 0
    return out, json.loads((out / "results.json").read_text())


def test_results_have_the_rotary_structure_in_metres(lab_run):
    _, r = lab_run
    assert r["lab"] == "linear-flexible-joint"
    for key in ("parameters", "identification", "model", "design", "lqi_design", "disturbance",
                "summary", "rig", "config"):
        assert key in r
    for stage in STAGES:
        s = r[stage]
        for key in ("settling_time_s", "overshoot_percent", "steady_state_error_mm",
                    "max_abs_voltage_V", "max_abs_deflection_mm"):
            assert key in s
        assert set(s["specs"]) == set(SPECS) and len(s["steps"]) == 4
    assert r["model"]["system_type"] == 1 and r["model"]["stability"] == "marginally stable"
    assert len(r["design"]["K"]) == 4 and isinstance(r["lqi_design"]["Ki"], float)


def test_identified_stiffness_within_5_percent_and_used(lab_run):
    _, r = lab_run
    ident, true = r["identification"], r["rig"]["true_parameters"]
    assert ident["stiffness_N_per_m"] == pytest.approx(true["Ks"], rel=0.05)
    assert r["model"]["parameters"]["Ks"] == pytest.approx(ident["stiffness_N_per_m"])
    again = identify_two_peaks(ident["p1_mm"], ident["p2_mm"], ident["period_s"],
                               mass_or_inertia=ident["mass_kg"])
    assert again.stiffness_N_per_m == pytest.approx(ident["stiffness_N_per_m"], rel=1e-12)


def test_lqr_leaves_a_friction_error_and_the_workbooks_lqi_overshoots(lab_run):
    out, r = lab_run
    count_mm = r["lqi_rig"]["specs"]["steady_state_error"]["limit"]
    assert count_mm == pytest.approx(22.7485e-3)
    assert r["summary"]["simulation"]
    lqr = r["lqr_rig"]
    assert abs(lqr["steady_state_error_mm"]) > count_mm
    assert not lqr["specs"]["steady_state_error"]["pass"]
    assert all(v["pass"] for k, v in lqr["specs"].items() if k != "steady_state_error")
    # the workbook's plain integrator: the error area of every step is zero, so the rise
    # comes back as overshoot (no input within 10 V does better than 31.7 %); the
    # friction error is gone and the demand stays below 10 V
    lqi, design = r["lqi_rig"], r["lqi_design"]
    assert design["integrator"] == "plain" and design["workbook_integrator"]
    assert design["deviation"] is None and design["anti_windup"] == "none"
    assert lqi["controller"]["integrator"] == "plain" and lqi["controller"]["held_samples"] == 0
    assert abs(lqi["steady_state_error_mm"]) < count_mm and lqi["max_abs_voltage_V"] < 10
    assert lqi["overshoot_percent"] > 31.7 and not lqi["all_specs_pass"]
    # the workbook's setpoint: no rate limiter, each 40 mm edge in one sample
    assert r["config"]["rate_limit_mm_s"] is None and r["config"]["free_oscillation_s"] == 8.0
    rows = np.genfromtxt(out / "data" / "lqi_rig.csv", delimiter=",", names=True)
    jumps = np.abs(np.diff(rows["x_d_m"]))
    assert np.count_nonzero(jumps) == 3 and np.allclose(jumps[jumps > 0], 0.04)


def test_a_named_integrator_is_recorded_as_a_deviation():
    from flexlab.labs.linear_flexible_joint import LabConfig, run_lab

    r = run_lab(config=LabConfig(integrator="delayed", tracking_duration_s=3.04,
                                 disturbance_duration_s=1.0)).results
    d = r["lqi_design"]
    assert d["integrator"] == "delayed" and not d["workbook_integrator"]
    assert d["integral_delay_s"] == 0.65 and "named option" in d["deviation"]
    c = r["lqi_rig"]["controller"]
    assert c["integrator"] == "delayed" and c["integral_restarts"] == 2
    # 650 samples held after the start and after each of the two edges (the last level is
    # cut short by the end of the record: 3.04 s)
    assert c["held_samples"] == 650 + 650 + (3040 - 3031)
    assert r["lqi_rig"]["overshoot_percent"] < 10


def test_disturbance_rejection_reported_for_both(lab_run):
    _, r = lab_run
    for name in ("lqr", "lqi"):
        d = r["disturbance"][name]
        assert d["peak_displacement_mm"] > 2 and 0 < d["recovery_time_s"] < 2
        assert 0 < d["max_abs_voltage_V"] < 10 and d["stop_reason"] is None
    assert abs(r["disturbance"]["lqi"]["residual_error_mm"]) <= 22.7485e-3


def test_data_files_and_report(lab_run):
    out, _ = lab_run
    mat = loadmat(out / "data" / "lqi_rig.mat")
    assert mat["data_x2"].shape[1] == 3 and mat["data_xc"].shape[1] == 2
    assert mat["data_vm"].shape[1] == 2
    # mm, as the lab's scopes: the setpoint column is +-20
    assert np.nanmax(np.abs(mat["data_x2"][:, 1])) == pytest.approx(20.0)
    header = (out / "data" / "lqr_rig.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,x_c_m,x_2_m,x_d_m")
    html = (out / "report.html").read_text()
    for text in ("Ks = Mc2 ω_n²", "observability with C2", "Steps 20-21", "Steps 17-18",
                 "Step 8: the tuning trends", "Knowledge test", "simulated and actual"):
        assert text in html
    assert len(list((out / "figures").glob("*.png"))) == 7


def test_identify_free_oscillation_from_the_written_mat(lab_run, capsys):
    out, r = lab_run
    capsys.readouterr()
    code = main(["identify", "free-oscillation", str(out / "data" / "free_oscillation.mat"),
                 "--lab", "linear-flexible-joint", "--n-peaks", "2", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and "(mm -> m)" in d["read"]
    assert d["stiffness_N_per_m"] == pytest.approx(r["identification"]["stiffness_N_per_m"],
                                                   rel=1e-3)


def test_export_of_the_runs_results_runs_in_octave(lab_run, exported_run_in_octave):
    out, _ = lab_run
    exported_run_in_octave(out / "results.json", "linear-flexible-joint")
