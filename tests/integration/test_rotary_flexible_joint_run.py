"""A whole `flexlab run rotary-flexible-joint` on the virtual rig, checked end to end."""

import json

import numpy as np
import pytest
import scipy.signal
from scipy.io import loadmat

from flexlab.cli import main

SPECS = ("settling_time", "overshoot", "deflection", "voltage")
STAGES = ("simulation", "full_state", "partial_state")


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("joint") / "out"
    assert main(["run", "rotary-flexible-joint", "--out", str(out), "--seed", "0"]) == 0
    return out, json.loads((out / "results.json").read_text())


def test_identified_stiffness_within_5_percent_of_the_twin(lab_run):
    _, r = lab_run
    ks, true = r["identification"]["stiffness_Nm_per_rad"], r["rig"]["true_parameters"]["Ks"]
    assert ks == pytest.approx(true, rel=0.05)
    assert r["model"]["parameters"]["Ks"] == pytest.approx(ks)
    assert r["identification"]["n_fft"] == 16384 and r["identification"]["peaks"]


def test_design_places_the_specified_poles(lab_run):
    _, r = lab_run
    # the default: zeta 0.75, wn 14 rad/s (-10.5 +- 9.26j) with the workbook's -30 and -40;
    # the workbook's own zeta 0.6, wn 20 (-12 +- 16j) is designed as workbook_design
    wd = 14 * np.sqrt(1 - 0.75**2)
    for d, want in ((r["design"], [-10.5 + wd * 1j, -10.5 - wd * 1j, -30, -40]),
                    (r["workbook_design"], [-12 + 16j, -12 - 16j, -30, -40])):
        want = np.sort_complex(want)
        got = np.sort_complex([complex(a, b) for a, b in d["closed_loop_poles"]])
        np.testing.assert_allclose(got, want, rtol=1e-8)
        A, B = np.array(r["model"]["A"]), np.array(r["model"]["B"])
        ref = scipy.signal.place_poles(A, B, want).gain_matrix.ravel()
        np.testing.assert_allclose(d["K"], ref, rtol=1e-6)
        for key in ("T", "Tc", "Tc_inv", "W", "Kc", "A_companion", "B_companion",
                    "characteristic_polynomial"):
            assert key in d
        # workbook 001: W = T Tc^-1 and K = Kc W^-1
        np.testing.assert_allclose(d["W"], np.array(d["T"]) @ np.array(d["Tc_inv"]), rtol=1e-9)
        np.testing.assert_allclose(np.array(d["Kc"]) @ np.linalg.inv(d["W"]), d["K"], rtol=1e-6)


def test_every_spec_passes_in_simulation_and_on_the_rig(lab_run):
    _, r = lab_run
    for stage in STAGES:
        s = r[stage]
        assert set(s["specs"]) == set(SPECS)
        assert s["settling_band_percent"] == pytest.approx(4.0)
        assert s["settling_band_rule"] == "level"
        assert s["setpoint_measured_slew_deg_s"] == pytest.approx(2000.0, rel=1e-9)
        assert len(s["steps"]) == 6
    for stage in ("simulation", "full_state"):
        assert r[stage]["all_specs_pass"], (stage, r[stage]["specs"])
    # without the arm feedback the arm swings longer: partial state settles too slowly
    assert not r["partial_state"]["specs"]["settling_time"]["pass"]
    assert (r["partial_state"]["settling_time_s"] > r["full_state"]["settling_time_s"] + 0.1)


def test_the_workbook_poles_fail_at_the_workbooks_setpoint(lab_run):
    _, r = lab_run
    wb = r["workbook_design"]
    for stage in ("simulation", "full_state"):
        assert not wb[stage]["specs"]["deflection"]["pass"]
        assert not wb[stage]["specs"]["voltage"]["pass"]
        assert wb[stage]["max_abs_deflection_deg"] > 14.0


def test_the_estimators_compared(lab_run):
    _, r = lab_run
    ve = r["velocity_estimation"]
    assert ve["estimator"] == "kalman"
    for name in ("kalman", "observer", "filtered_derivative"):
        assert ve[name]["all_specs_pass"], name
    # model-based < second-order observer < first-order filter in encoder-count ripple
    assert (ve["kalman"]["voltage_ripple_rms_V"] < ve["observer"]["voltage_ripple_rms_V"]
            < ve["filtered_derivative"]["voltage_ripple_rms_V"])


def test_outputs_and_the_identify_command_on_them(lab_run, capsys):
    out, r = lab_run
    for name in ("sine_sweep", "validation_step", "validation_pulse", *STAGES):
        assert (out / "data" / f"{name}.csv").is_file()
        assert "data_alpha" in loadmat(out / "data" / f"{name}.mat")
    assert (out / "figures" / "fig2_power_spectrum.png").is_file()
    html = (out / "report.html").read_text()
    assert "Workbook Table 2" in html and "transformation matrix" in html
    capsys.readouterr()
    assert main(["identify", "sweep", str(out / "data" / "sine_sweep.mat"),
                 "--lab", "rotary-flexible-joint", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["stiffness_Nm_per_rad"] == pytest.approx(
        r["identification"]["stiffness_Nm_per_rad"], rel=1e-3)
    assert set(got) >= {"natural_frequency_rad_s", "natural_frequency_Hz", "peaks"}
    assert main(["identify", "sweep", str(out / "data" / "validation_step.csv"),
                 "--inertia", "0.0039"]) == 2
    assert "no clear resonance" in capsys.readouterr().err


def test_design_place_command(capsys):
    assert main(["design", "place", "--lab", "rotary-flexible-joint", "--zeta", "0.6", "--wn",
                 "20", "--extra-poles=-30,-40", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert set(got) >= {"K", "closed_loop_poles", "T", "Tc", "W", "Kc"}
    assert main(["design", "place", "--lab", "rotary-flexible-joint",
                 "--poles=-12+16j,-12-16j,-30,-40"]) == 0
    assert "closed-loop poles" in capsys.readouterr().out
    assert main(["design", "place", "--lab", "rotary-flexible-joint",
                 "--poles=-12+16j,-30,-40,-50"]) == 2
    assert "has no conjugate" in capsys.readouterr().err
    assert main(["run", "rotary-flexible-joint", "--q", "1,1,1,1", "--out", "/nonexistent/x"]) == 2


def test_export_of_the_runs_results_runs_in_octave(lab_run, exported_run_in_octave):
    out, _ = lab_run
    exported_run_in_octave(out / "results.json", "rotary-flexible-joint")
