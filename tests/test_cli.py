"""The command line: outputs, --json purity and one-line errors with non-zero exits."""

import json

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.runs import Run

LAB = "rotary-flexible-link"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_labs_json(capsys):
    code, out, err = run_cli(capsys, "labs", "--json")
    assert code == 0 and err == ""
    ids = [lab["id"] for lab in json.loads(out)["labs"]]
    assert ids[0] == LAB and "rotary-flexible-joint" in ids  # more labs register over time


def test_model_json_is_one_object(capsys):
    code, out, _ = run_cli(capsys, "model", "--lab", LAB, "--set", "Ks=1.2", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["A"][2][1] == pytest.approx(1.2 / 2.08e-3)
    assert data["stability"] == "marginally stable" and data["controllable"] is True
    assert len(data["open_loop_poles"]) == 4 and all(len(p) == 2 for p in data["open_loop_poles"])
    assert data["parameters"]["Ks"] == 1.2


def test_model_text(capsys):
    code, out, _ = run_cli(capsys, "model", "--lab", LAB)
    assert code == 0
    assert "stability: marginally stable" in out
    assert "controllability: rank 4 of 4 -> controllable" in out


def test_design_lqr_json(capsys):
    code, out, _ = run_cli(capsys, "design", "lqr", "--lab", LAB, "--q", "1,1,1,1", "--r", "1",
                           "--json", "--set", "Ks=1.0")
    assert code == 0
    data = json.loads(out)
    assert data["K"][0] == pytest.approx(1.0, rel=1e-9)
    assert all(p[0] < 0 for p in data["closed_loop_poles"])


@pytest.mark.parametrize("argv, message", [
    (["model", "--lab", "nope"], "flexlab: error: unknown lab 'nope'; available: "
     "rotary-flexible-link, "),  # the other labs follow
    (["model", "--lab", LAB, "--set", "Kss=1"], "flexlab: error: unknown parameter 'Kss' for "
     "rotary-flexible-link nominal; known names: Rm kt km Kg eta_g eta_m Jeq Beq ml Ll Jl Ks Bl"),
    (["model", "--lab", LAB, "--set", "ml=-0.1"],
     "flexlab: error: ml (link mass, kg) must be positive; got -0.1"),
    (["model", "--lab", LAB, "--set", "eta_m=1.2"],
     "flexlab: error: eta_m (motor efficiency, -) must lie in (0, 1]; got 1.2"),
    (["model", "--lab", LAB, "--set", "Ks"],
     "flexlab: error: --set expects NAME=VALUE (e.g. Ks=1.2); got 'Ks'"),
    (["design", "lqr", "--lab", LAB, "--q", "1,1,1", "--r", "1"],
     "flexlab: error: expected 4 state weights q1..q4, got 3: 1,1,1"),
    (["design", "lqr", "--lab", LAB, "--q", "1,-1,1,1", "--r", "1"],
     "flexlab: error: state weight q2 must be zero or positive; got -1"),
    (["design", "lqr", "--lab", LAB, "--q", "1,1,1,1", "--r", "0"],
     "flexlab: error: input weight R must be positive; got 0"),
    (["design", "lqr", "--lab", LAB, "--q", "1,a,1,1", "--r", "1"],
     "flexlab: error: --q expects comma-separated numbers (e.g. 400,1000,3,0); got '1,a,1,1'"),
    (["design", "lqr", "--lab", LAB, "--q", "0,1,1,1", "--r", "1"],
     "flexlab: error: no stabilizing LQR solution"),
    (["identify", "free-oscillation", "/nonexistent/x.csv", "--inertia", "0.0038"],
     "flexlab: error: data file not found: /nonexistent/x.csv"),
    (["run", "nope"], "flexlab: error: unknown lab 'nope'"),
    (["run", LAB, "--band", "0"], "flexlab: error: --band is a percentage in (0, 100), e.g. 2 "
     "or 5; got 0"),
    (["run", LAB, "--slew", "-3"], "flexlab: error: --slew is the rate limiter's slew per "
     "second on the unit wave, positive (the workbooks' 100), or 'none' for a plain square "
     "wave; got -3"),
    (["run", "linear-flexible-joint", "--estimator", "kalman"],
     "flexlab: error: linear-flexible-joint takes no --estimator"),
    (["run", LAB, "--set", "Jeq=0"], "flexlab: error: Jeq (equivalent servo inertia at the load "
     "gear, no load, kg*m^2) must be positive; got 0"),
])
def test_bad_input_is_one_line_and_nonzero(capsys, argv, message):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert out == ""
    assert err.startswith(message)
    assert err.count("\n") == 1 and "Traceback" not in err


def test_missing_option_is_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["design", "lqr", "--lab", LAB, "--q", "1,1,1,1"])
    assert exc.value.code == 2
    assert "the following arguments are required: --r" in capsys.readouterr().err


def test_identify_needs_exactly_one_inertia_source(capsys, tmp_path):
    code, _, err = run_cli(capsys, "identify", "free-oscillation", str(tmp_path / "a.csv"))
    assert code == 2
    assert err == ("flexlab: error: give exactly one of --inertia J (kg*m^2), --mass M (kg) or "
                   "--lab LAB\n")


def test_identify_wrong_columns(capsys, tmp_path):
    f = tmp_path / "bad.csv"
    f.write_text("time_s,beta_deg\n" + "\n".join(f"{i / 100},{i}" for i in range(20)) + "\n")
    code, out, err = run_cli(capsys, "identify", "free-oscillation", str(f), "--inertia", "0.004")
    assert code == 2 and out == ""
    assert "has no column for 'alpha'; columns found: time_s, beta_deg" in err


def synthetic_record(zeta=0.02, wn=18.0, n=5000, dt=1e-3, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    t_rel = np.clip(t - 0.5, 0, None)
    wd = wn * np.sqrt(1 - zeta**2)
    x = np.where(t < 0.5, 0.0, 0.15 * np.exp(-zeta * wn * t_rel) * np.cos(wd * t_rel))
    return t, x + 0.004 + rng.normal(0, 3e-4, n)


def test_identify_free_oscillation_csv_degrees_json(capsys, tmp_path):
    t, x = synthetic_record()
    f = tmp_path / "free.csv"
    np.savetxt(f, np.column_stack([t, np.degrees(x)]), delimiter=",", header="time_s,alpha_deg",
               comments="")
    code, out, _ = run_cli(capsys, "identify", "free-oscillation", str(f), "--inertia",
                           "0.0038038", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["natural_frequency_rad_s"] == pytest.approx(18.0, rel=3e-3)
    assert d["damping_ratio"] == pytest.approx(0.02, rel=0.15)
    assert d["stiffness_Nm_per_rad"] == pytest.approx(0.0038038 * 18.0**2, rel=6e-3)
    assert d["damped_frequency_rad_s"] < d["natural_frequency_rad_s"]
    assert len(d["peak_times_s"]) >= 3


def test_identify_from_mat_with_lab_inertia(capsys, tmp_path):
    t, x = synthetic_record(wn=17.0)
    f = tmp_path / "free.mat"
    Run(t, {"alpha": x}).to_mat(f)
    code, out, _ = run_cli(capsys, "identify", "free-oscillation", str(f), "--lab", LAB)
    assert code == 0
    import re
    wn = float(re.search(r"natural frequency: ([0-9.]+) rad/s", out).group(1))
    assert wn == pytest.approx(17.0, rel=3e-3)
    assert "stiffness:" in out and "N*m/rad" in out


def test_identify_flat_record_is_refused(capsys, tmp_path):
    f = tmp_path / "flat.csv"
    t = np.arange(2000) * 1e-3
    np.savetxt(f, np.column_stack([t, np.zeros_like(t)]), delimiter=",",
               header="time_s,alpha_rad", comments="")
    code, _, err = run_cli(capsys, "identify", "free-oscillation", str(f), "--inertia", "0.004")
    assert code == 2
    assert err.startswith("flexlab: error: no free oscillation found in 'alpha'")


def test_run_refuses_foreign_nonempty_output_folder(capsys, tmp_path):
    keep = tmp_path / "thesis"
    keep.mkdir()
    (keep / "chapter1.tex").write_text("precious")
    code, _, err = run_cli(capsys, "run", LAB, "--out", str(keep))
    assert code == 2
    assert "is not empty and holds no earlier flexlab results" in err
    assert (keep / "chapter1.tex").read_text() == "precious"
    assert sorted(p.name for p in keep.iterdir()) == ["chapter1.tex"]


def test_identify_translational_with_mass(capsys, tmp_path):
    t, x = synthetic_record(zeta=0.05, wn=30.0)
    f = tmp_path / "cart.csv"
    np.savetxt(f, np.column_stack([t, x * 0.1]), delimiter=",", header="time_s,x_2_m",
               comments="")
    code, out, _ = run_cli(capsys, "identify", "free-oscillation", str(f), "--mass", "0.5",
                           "--json")
    assert code == 0
    d = json.loads(out)
    assert d["stiffness_N_per_m"] == pytest.approx(0.5 * 30.0**2, rel=6e-3)
    assert d["damping_Ns_per_m"] == pytest.approx(2 * 0.05 * 30.0 * 0.5, rel=0.15)
