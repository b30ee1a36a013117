"""CLI of the linear flexible joint lab: identify two-peaks and the design lqr tuning log."""

import csv
import json
import math

import pytest

from flexlab.cli import main

LAB = "linear-flexible-joint"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_two_peaks_agrees_with_the_closed_form(capsys):
    p1, p2, period, mass = 19.3, 11.2, 0.4602, 0.915
    code, out, err = run_cli(capsys, "identify", "two-peaks", "--p1", str(p1), "--p2", str(p2),
                             "--period", str(period), "--mass", str(mass), "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    delta = math.log(p1 / p2)
    zeta = delta / math.sqrt(4 * math.pi**2 + delta**2)
    wn = 2 * math.pi / period / math.sqrt(1 - zeta**2)
    assert d["damping_ratio"] == pytest.approx(zeta, rel=1e-9)
    assert d["natural_frequency_rad_s"] == pytest.approx(wn, rel=1e-9)
    assert d["stiffness_N_per_m"] == pytest.approx(mass * wn**2, rel=1e-9)
    assert d["damping_Ns_per_m"] == pytest.approx(2 * zeta * wn * mass, rel=1e-9)


def test_two_peaks_takes_the_mass_from_the_lab(capsys):
    code, out, _ = run_cli(capsys, "identify", "two-peaks", "--p1", "2", "--p2", "1",
                           "--period", "0.5", "--lab", LAB)
    assert code == 0 and "mass: 0.915 kg (Mc2 of the load cart" in out
    assert "stiffness:" in out and "N/m" in out


@pytest.mark.parametrize("argv, message", [
    (["--p1", "10", "--p2", "10", "--period", "0.5", "--mass", "1"], "the peaks do not decay"),
    (["--p1", "10", "--p2", "12", "--period", "0.5", "--mass", "1"], "p1 must be the larger"),
    (["--p1", "10", "--p2", "5", "--period", "0", "--mass", "1"],
     "the period must be positive and finite, got 0.0"),
    (["--p1", "10", "--p2", "5", "--period", "-0.3", "--mass", "1"],
     "the period must be positive"),
    (["--p1", "10", "--p2", "5", "--period", "0.5", "--mass", "0"],
     "the mass (kg) must be positive and finite, got 0.0"),
    (["--p1", "10", "--p2", "-5", "--period", "0.5", "--mass", "1"],
     "peak amplitudes must be positive"),
    (["--p1", "10", "--p2", "5", "--period", "0.5", "--mass", "1", "--lab", LAB],
     "give at most one of --mass M (kg) or --lab LAB"),
])
def test_two_peaks_bad_input(capsys, argv, message):
    code, out, err = run_cli(capsys, "identify", "two-peaks", *argv)
    assert code == 2 and out == "" and message in err and err.count("\n") == 1


def test_design_log_appends_rows_under_one_header(capsys, tmp_path):
    log = tmp_path / "tuning.csv"
    for q in ("30000,10000,0,300", "1000,100000,0,0"):
        code, out, _ = run_cli(capsys, "design", "lqr", "--lab", LAB, "--q", q, "--r", "1",
                               "--log", str(log))
        assert code == 0 and f"logged to {log}" in out
    rows = list(csv.DictReader(log.open()))
    assert log.read_text().count("time_utc") == 1 and len(rows) == 2
    assert rows[0]["q"] == "30000;10000;0;300" and rows[1]["q"] == "1000;100000;0;0"
    assert len(rows[0]["K"].split(";")) == 4
    assert float(rows[0]["settling_time_s"]) < 0.6 and rows[0]["all_specs_pass"] == "true"
    assert float(rows[0]["max_abs_voltage_V"]) < 10
    # the 40 mm edge of the workbook's square wave (no rate limiter) asks (K1 + K2) * 40 mm:
    # these weights give K1 + K2 = 318 V/m, a 12.7 V demand
    assert float(rows[1]["max_abs_voltage_V"]) == pytest.approx(12.71, abs=0.02)
    assert rows[1]["all_specs_pass"] == "false"


def test_design_log_without_a_simulation_hook_and_a_foreign_log(capsys, tmp_path):
    log = tmp_path / "rotary.csv"
    code, out, _ = run_cli(capsys, "design", "lqr", "--lab", "rotary-flexible-link", "--q",
                           "400,700,3,0.5", "--r", "1", "--log", str(log), "--json")
    assert code == 0 and json.loads(out)["tuning_log"]["row"]["lab"] == "rotary-flexible-link"
    assert log.read_text().splitlines()[0] == "time_utc,lab,q,r,K"
    code, _, err = run_cli(capsys, "design", "lqr", "--lab", LAB, "--q", "1000,100000,0,0",
                           "--r", "1", "--log", str(log))
    assert code == 2 and "give another --log file for this lab" in err


def test_run_integrator_option_is_refused_by_a_lab_without_an_lqi(capsys, tmp_path):
    code, out, err = run_cli(capsys, "run", "rotary-flexible-link", "--out",
                             str(tmp_path / "o"), "--integrator", "delayed")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "rotary-flexible-link takes no --integrator" in err
    assert not (tmp_path / "o").exists()
