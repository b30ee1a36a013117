"""QUARC-style MAT files: the validation model's response, velocities, the voltage demand."""

import numpy as np
import pytest
from scipy.io import loadmat

from flexlab.datafiles import read_run, read_signal
from flexlab.runs import Run

T = np.arange(0, 2, 1e-3)


def test_validation_mat_holds_the_model_response_as_the_scopes_save_it(tmp_path):
    theta, theta_m = 0.3 * np.sin(T), 0.29 * np.sin(T)
    alpha, alpha_m = 0.05 * np.cos(3 * T), 0.04 * np.cos(3 * T)
    run = Run(T, {"theta": theta, "alpha": alpha, "voltage": np.ones_like(T),
                  "voltage_demand": np.ones_like(T), "theta_model": theta_m,
                  "alpha_model": alpha_m})
    mat = loadmat(run.to_mat(tmp_path / "validation_step.mat"))
    # workbook 000 sec. 2.3.2 step 13: time, simulated, measured (degrees)
    np.testing.assert_allclose(mat["data_theta"], np.column_stack(
        [T, np.degrees(theta_m), np.degrees(theta)]))
    np.testing.assert_allclose(mat["data_alpha"], np.column_stack(
        [T, np.degrees(alpha_m), np.degrees(alpha)]))
    assert not np.isnan(mat["data_theta"]).any()
    assert "data_theta: time (s), simulated theta (deg), measured theta (deg)" in \
        mat["flexlab_columns"][0]
    back = read_run(tmp_path / "validation_step.mat")
    assert "setpoint" not in back.names  # the simulated column is not read as a setpoint
    np.testing.assert_allclose(back["theta_model"], theta_m, atol=1e-15)
    np.testing.assert_allclose(back["alpha_model"], alpha_m, atol=1e-15)
    np.testing.assert_allclose(read_signal(tmp_path / "validation_step.mat")[1], alpha,
                               atol=1e-15)


def test_tracking_mat_has_velocities_and_the_voltage_demand(tmp_path):
    run = Run(T, {"theta": 0.5 * T, "alpha": 0 * T, "setpoint": 0 * T + 0.5,
                  "theta_dot": 0 * T + 0.5, "alpha_dot": 0.1 * np.cos(T),
                  "voltage_demand": 12 * np.sin(T), "voltage": np.clip(12 * np.sin(T), -10, 10)})
    mat = loadmat(run.to_mat(tmp_path / "full_state.mat"))
    assert mat["data_theta"].shape == (T.size, 3)
    assert mat["data_theta"][0, 1] == pytest.approx(np.degrees(0.5))  # setpoint, degrees
    assert mat["data_theta_dot"][0, 1] == pytest.approx(np.degrees(0.5))  # deg/s
    np.testing.assert_allclose(mat["data_vm_demand"][:, 1], 12 * np.sin(T))
    assert mat["data_vm"][:, 1].max() == pytest.approx(10.0)
    back = read_run(tmp_path / "full_state.mat")
    for name in run.names:
        np.testing.assert_allclose(back[name], run[name], atol=1e-12)


def test_free_oscillation_mat_has_no_nan_column(tmp_path):
    run = Run(T, {"theta": 0 * T, "alpha": 0.1 * np.exp(-T) * np.cos(18 * T),
                  "voltage": 0 * T})
    mat = loadmat(run.to_mat(tmp_path / "free.mat"))
    assert mat["data_theta"].shape == (T.size, 2)
    assert not any(np.isnan(v).any() for k, v in mat.items() if k.startswith("data_"))


def test_cart_mat_in_millimetres_with_velocities(tmp_path):
    run = Run(T, {"x_c": 0.01 * T, "x_2": 0.02 * T, "x_d": 0 * T + 0.02, "dx": 0.01 * T,
                  "x_c_dot": 0 * T + 0.01, "x_2_dot": 0 * T + 0.02, "voltage": 0 * T,
                  "voltage_demand": 0 * T})
    mat = loadmat(run.to_mat(tmp_path / "lqr_rig.mat"))
    assert mat["data_x2"].shape[1] == 3 and mat["data_x2"][0, 1] == pytest.approx(20.0)
    assert mat["data_xc_dot"][0, 1] == pytest.approx(10.0)  # mm/s
    assert mat["data_x2_dot"][0, 1] == pytest.approx(20.0)
    back = read_run(tmp_path / "lqr_rig.mat")
    for name in run.names:
        np.testing.assert_allclose(back[name], run[name], atol=1e-12)


def hil_run():
    t = np.arange(0, 1, 1e-3)
    deadline = {"max_consecutive_misses": 10, "max_late_s": 0.02,
                "rule": "stop after 10 late samples in a row or one sample more than 20 ms late",
                "samples": t.size, "late_samples": 3, "max_lateness_s": 0.00412}
    return Run(t, {"theta": 0.1 * np.sin(9 * t), "voltage": np.ones_like(t)},
               {"rig": {"kind": "quanser", "deadline": deadline}})


RULE = ("deadline policy: stop after 10 late samples in a row or one sample more than 20 ms "
        "late; this run: 3 late samples of 1000, the latest 4.12 ms late")


def test_a_real_rig_s_files_carry_the_deadline_policy_and_the_readers_skip_it(tmp_path):
    run = hil_run()
    csv = run.to_csv(tmp_path / "stage.csv")
    lines = csv.read_text().splitlines()
    assert lines[0] == f"# flexlab: {RULE}"
    assert lines[1] == "time_s,theta_rad,voltage_V"
    back = read_run(csv)  # the comment is not the header
    np.testing.assert_allclose(back["theta"], run["theta"], rtol=1e-9)
    assert read_signal(csv, signal="theta")[0].size == 1000
    assert str(loadmat(run.to_mat(tmp_path / "stage.mat"))["flexlab_deadline"][0]) == RULE
    assert read_run(tmp_path / "stage.mat")["theta"].size == 1000
    # a twin's run has no deadline: no comment, no variable
    plain = Run(run.time, dict(run.signals)).to_csv(tmp_path / "twin.csv")
    assert plain.read_text().startswith("time_s,")
    assert "flexlab_deadline" not in loadmat(Run(run.time, dict(run.signals)).to_mat(
        tmp_path / "twin.mat"))


def test_numpy_style_commented_headers_are_still_the_header(tmp_path):
    from flexlab.csv_table import read_csv_table

    p = tmp_path / "np.csv"
    np.savetxt(p, np.column_stack([T, np.sin(T)]), delimiter=",", header="time_s,alpha_rad")
    assert p.read_text().startswith("# time_s,alpha_rad\n")
    header, data = read_csv_table(p)
    assert header == ["time_s", "alpha_rad"] and data.shape == (T.size, 2)
    q = tmp_path / "two.csv"  # a note, then numpy's commented header, then the numbers
    q.write_text("# recorded on bench 3\n" + p.read_text())
    header, data = read_csv_table(q)
    assert header == ["time_s", "alpha_rad"] and data.shape == (T.size, 2)
