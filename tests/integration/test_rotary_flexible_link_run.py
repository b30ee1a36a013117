"""A whole `flexlab run rotary-flexible-link` on the virtual rig, checked end to end."""

import json
import re

import numpy as np
import pytest
from scipy.io import loadmat

from flexlab.cli import main

SPECS = ("settling_time", "overshoot", "deflection", "voltage")
STAGES = ("simulation", "full_state", "partial_state")


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab") / "out"
    code = main(["run", "rotary-flexible-link", "--out", str(out), "--seed", "0"])
    assert code == 0
    return out, json.loads((out / "results.json").read_text())


def test_results_json_has_the_promised_fields(lab_run):
    _, r = lab_run
    assert r["lab"] == "rotary-flexible-link"
    for key in ("Ks", "Bl", "Beq", "Jeq"):
        assert key in r["rig"]["true_parameters"]
    for key in ("natural_frequency_rad_s", "damping_ratio", "stiffness_Nm_per_rad",
                "damping_Nms_per_rad"):
        assert isinstance(r["identification"][key], float)
    m = r["model"]
    assert np.array(m["A"]).shape == (4, 4) and np.array(m["B"]).shape == (4, 1)
    assert np.array(m["C"]).shape == (2, 4) and np.array(m["D"]).shape == (2, 1)
    assert all(len(p) == 2 for p in m["open_loop_poles"])
    assert set(r["validation"]) >= {"fit_percent_theta", "fit_percent_alpha"}
    assert np.array(r["design"]["Q"]).shape == (4, 4) and len(r["design"]["K"]) == 4
    assert len(r["design"]["closed_loop_poles"]) == 4
    for stage in STAGES:
        s = r[stage]
        for key in ("settling_time_s", "overshoot_percent", "max_abs_deflection_deg",
                    "max_abs_voltage_V", "steady_state_error_deg"):
            assert key in s
        assert set(s["specs"]) == set(SPECS)
        for spec in s["specs"].values():
            assert set(spec) >= {"limit", "value", "pass"}
        # 10 s (seed 003): 0->30 and five +-30 steps; the seventh, cut at 10 s, is not measured
        assert len(s["steps"]) == 6
        assert s["settling_band_rule"] == "level"
        assert s["setpoint_measured_slew_deg_s"] == pytest.approx(3000.0, rel=1e-9)
        assert s["settling_time_step_band_s"] <= s["settling_time_s"]


def test_the_workbook_procedure_and_its_comparisons_are_recorded(lab_run):
    out, r = lab_run
    # q3 tuned in simulation, the simulation's design run on the rig, q3 tuned on the rig
    sim, rig = r["simulation_design"], r["design"]["rig_tuning"]
    assert len(sim["tuning"]["trials"]) == len(rig["trials"]) == 8
    assert set(sim["on_the_rig"]["specs"]) == set(SPECS)
    assert r["design"]["weights"]["chosen_q"][2] == rig["chosen"]["q"][2]
    for i in range(1, 9):
        assert (out / "data" / f"rig_tuning_trial_{i}.csv").is_file()
    # the estimators side by side, and seed 003's own specification set
    assert r["estimation"]["estimator"] == "kalman"
    assert set(r["estimation"]["full_state_filtered_derivative"]["specs"]) == set(SPECS)
    assert r["full_state"]["controller"]["estimator"]["type"].startswith("steady-state Kalman")
    s003 = r["spec_set_003"]
    assert s003["settings"]["step_deg"] == 30.0 and set(s003["specs"]) == {
        "settling_time_s", "overshoot_percent", "max_abs_deflection_deg",
        "max_abs_voltage_V"}
    # a pure 30 deg step asks K1 * 30 deg of the motor at t = 0
    assert s003["metrics"]["max_abs_voltage_V"] == pytest.approx(
        r["design"]["K"][0] * np.pi / 6, rel=1e-9)


def test_identified_stiffness_within_5_percent_of_the_twin(lab_run):
    _, r = lab_run
    ks, true = r["identification"]["stiffness_Nm_per_rad"], r["rig"]["true_parameters"]["Ks"]
    assert ks == pytest.approx(true, rel=0.05)
    assert r["model"]["parameters"]["Ks"] == pytest.approx(ks)
    # the model's A(3,2) is Ks/Jeq with the identified Ks
    assert r["model"]["A"][2][1] == pytest.approx(ks / 2.08e-3)


def test_default_design_meets_every_spec_in_simulation_and_on_the_rig(lab_run):
    _, r = lab_run
    for stage in ("simulation", "full_state"):
        assert all(r[stage]["specs"][k]["pass"] for k in SPECS), (stage, r[stage]["specs"])
    assert r["full_state"]["specs"]["settling_time"]["limit"] == 0.5
    assert r["full_state"]["specs"]["overshoot"]["limit"] == 7.5
    assert r["full_state"]["specs"]["deflection"]["limit"] == 10.0
    assert r["full_state"]["specs"]["voltage"]["limit"] == 10.0


def test_results_hold_the_workbook_start_q_i_r_1_designed_on_the_identified_model(lab_run):
    """Workbook 000 sec. 3.4.1 step 1: the gain of Q = I, R = 1 on this run's model, checked
    against the Riccati equation solved here from results.json's own A and B."""
    import scipy.linalg

    _, r = lab_run
    start = r["design_study"]["start"]
    assert start["Q_diagonal"] == [1.0, 1.0, 1.0, 1.0] and start["R"] == 1.0
    A, B = np.array(r["model"]["A"]), np.array(r["model"]["B"])
    assert A[2][1] == pytest.approx(r["identification"]["stiffness_Nm_per_rad"] / 2.08e-3)
    P = scipy.linalg.solve_continuous_are(A, B, np.eye(4), np.eye(1))
    assert start["K"] == pytest.approx((B.T @ P).ravel().tolist(), rel=1e-8)
    def ordered(poles):
        return sorted(poles, key=lambda p: (round(p.real, 6), p.imag))

    poles = np.linalg.eigvals(A - B @ np.array([start["K"]]))
    shown = [complex(a, b) for a, b in start["closed_loop_poles"]]
    assert np.allclose(ordered(poles), ordered(shown))
    assert start["all_specs_pass"] is False  # too slow, as the workbook warns
    d = r["design_study"]
    assert {v["knob"] for v in d["variations"]} == {"q1", "q2", "q3", "q4", "r"}
    assert d["tuning"]["met"]
    assert d["implemented"]["author"] == "flexlab: q3 tuned in simulation, then on the rig"
    assert d["implemented"]["K"] == pytest.approx(r["design"]["K"], rel=1e-9)
    assert "retune" not in d  # the rig tuning did steps 9-12 (workbook 000 sec. 3.4.2)


def test_partial_state_feedback_deflects_the_link_more(lab_run):
    _, r = lab_run
    full = r["full_state"]["max_abs_deflection_deg"]
    part = r["partial_state"]["max_abs_deflection_deg"]
    assert part > 1.25 * full
    assert r["partial_state"]["controller"]["K"][1] == 0.0
    assert r["partial_state"]["controller"]["K"][3] == 0.0


def test_report_is_self_contained_with_tables_and_numbered_figures(lab_run):
    out, _ = lab_run
    html = (out / "report.html").read_text()
    assert "Workbook Table 1: modelling results" in html
    assert "Workbook Table 2: control results" in html
    figures = re.findall(r"<b>Figure (\d+):</b>", html)
    assert figures == [str(i) for i in range(1, len(figures) + 1)] and len(figures) >= 8
    assert html.count('<svg ') == len(figures)  # inline vector figures
    assert not re.search(r'src="(?!data:)', html)  # nothing loaded from elsewhere
    assert not re.search(r'href="(?!#)', html)  # links stay in the page
    pngs = sorted((out / "figures").glob("*.png"))
    assert len(pngs) == len(figures) == len(list((out / "figures").glob("*.svg")))
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)


def test_data_as_csv_and_quarc_style_mat(lab_run):
    out, r = lab_run
    for name in ("free_oscillation", "validation_step", "validation_pulse", *STAGES):
        assert (out / "data" / f"{name}.csv").is_file()
        mat = loadmat(out / "data" / f"{name}.mat")
        # validation: time, simulated, measured (workbook 000 sec. 2.3.2 step 13)
        assert mat["data_alpha"].shape[1] == (3 if name.startswith("validation") else 2)
        assert mat["data_vm"].shape[1] == 2
    mat = loadmat(out / "data" / "full_state.mat")
    theta = mat["data_theta"]
    assert theta.shape[1] == 3  # time, setpoint, measured
    assert np.nanmax(theta[:, 1]) == pytest.approx(30.0)  # degrees, as QUARC scopes
    header = (out / "data" / "full_state.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,") and "theta_rad" in header and "voltage_V" in header


def test_identify_command_on_the_saved_free_oscillation(lab_run, capsys):
    out, r = lab_run
    capsys.readouterr()
    code = main(["identify", "free-oscillation", str(out / "data" / "free_oscillation.mat"),
                 "--lab", "rotary-flexible-link", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stiffness_Nm_per_rad"] == pytest.approx(
        r["identification"]["stiffness_Nm_per_rad"], rel=2e-3)


def test_rerun_keeps_the_earlier_result(lab_run, capsys):
    out, first = lab_run
    before = {p.name for p in out.parent.iterdir()}
    code = main(["run", "rotary-flexible-link", "--out", str(out), "--seed", "1", "--json"])
    assert code == 0
    captured = capsys.readouterr()
    printed = json.loads(captured.out)  # one JSON object, nothing else
    assert printed["rig"]["seed"] == 1
    assert json.loads((out / "results.json").read_text())["rig"]["seed"] == 1
    assert {p.name for p in out.parent.iterdir()} == before  # no temporary folders left
    kept = list((out / "earlier-runs").iterdir())
    assert len(kept) == 1 and "kept the earlier result (" in captured.err
    assert json.loads((kept[0] / "results.json").read_text()) == first
    assert {p.name for p in (kept[0] / "data").iterdir()} == \
        {p.name for p in (out / "data").iterdir()}


def test_interrupted_run_writes_nothing(tmp_path, monkeypatch, capsys):
    import dataclasses

    import flexlab.labs.rotary_flexible_link as lab
    from flexlab.labs.registry import LabInfo

    def interrupted(**kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(LabInfo, "load",
                        lambda self: dataclasses.replace(lab.LAB, procedure=interrupted))
    out = tmp_path / "out"
    assert main(["run", "rotary-flexible-link", "--out", str(out)]) == 130
    assert capsys.readouterr().err.endswith("flexlab: interrupted (Ctrl-C); nothing was "
                                            "written\n")
    assert list(tmp_path.iterdir()) == []


def test_report_failure_keeps_the_data_and_names_it(tmp_path, monkeypatch):
    import flexlab.report.lab_report as lab_report

    def broken(*args, **kwargs):
        raise RuntimeError("figure backend exploded")

    monkeypatch.setattr(lab_report, "build_report", broken)
    from flexlab.errors import OutputError
    from flexlab.labs.rotary_flexible_link import LabConfig, run_lab
    from flexlab.report.outputs import write_lab_outputs

    result = run_lab(config=LabConfig(seed=2))
    out = tmp_path / "out"
    with pytest.raises(OutputError, match="the report could not be built \\(RuntimeError: "
                       "figure backend exploded\\); the data and results.json are in"):
        write_lab_outputs(result, out)
    saved = json.loads((out / "results.json").read_text())
    assert saved["output_failures"] == [{"what": "report",
                                         "error": "RuntimeError: figure backend exploded"}]
    assert saved["identification"] == result.results["identification"]
    assert {p.stem for p in (out / "data").glob("*.csv")} == set(result.runs)
    assert (out / "data" / "runs.json").is_file()  # the provenance a rebuild needs
    assert not (out / "report.html").exists()
    marker = json.loads((out / ".flexlab-output").read_text())
    assert marker["state"] == "failed" and marker["failures"][0]["what"] == "report"


def test_vibration_analysis_is_in_the_results_and_the_report(lab_run):
    out, r = lab_run
    modes, fa = r["modes"], r["frequency_analysis"]
    assert np.round(modes["beam_theory"]["beta_L"], 4).tolist() == [1.8751, 4.6941, 7.8548]
    first = modes["comparison"][0]
    assert first["chirp_peak_Hz"] == pytest.approx(first["twin_response_peak_Hz"], rel=0.05)
    avg = r["repeated_free_oscillation"]["average"]["stiffness_Nm_per_rad"]
    assert avg == pytest.approx(r["rig"]["true_parameters"]["Ks"], rel=0.03)
    assert [row["label"] for row in r["repeated_free_oscillation"]["table_B1"]] == [
        "tip", "middle", "base", "average"]
    assert modes["table_B2"][0]["mode"] == 2
    for case in ("full_state", "partial_state"):
        assert fa[case]["gain_margin_dB"] == "inf"  # JSON infinity convention
        assert fa[case]["phase_margin_deg"] == pytest.approx(fa[case]["check"]
                                                             ["phase_margin_deg"], abs=1e-6)
    for name in ("chirp", "mode_shape_1", "mode_shape_2", "free_oscillation_base"):
        assert (out / "data" / f"{name}.csv").is_file()
    html = (out / "report.html").read_text()
    assert "Table B.1" in html and "Table B.2" in html and "Bandwidth and stability" in html


def test_export_of_the_runs_results_runs_in_octave(lab_run, exported_run_in_octave):
    out, _ = lab_run
    exported_run_in_octave(out / "results.json", "rotary-flexible-link")
