"""One set of CLI conventions across the commands: lists, --lab, --plot, per-lab options."""

import json

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.design.lqi import lqi
from flexlab.design.place import place
from flexlab.labs import load_lab


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("poles", [
    ["--poles", "-12+16j", "-12-16j", "-30", "-40"],
    ["--poles", "-12+16j,-12-16j,-30,-40"],
    ["--poles=-12+16j,-12-16j,-30,-40"],
    ["--zeta", "0.6", "--wn", "20", "--extra-poles", "-30,-40"],
    ["--zeta", "0.6", "--wn", "20", "--extra-poles", "-30", "-40"],
])
def test_negative_lists_need_no_equals_sign(capsys, poles):
    code, out, err = run_cli(capsys, "design", "place", "--lab", "rotary-flexible-joint",
                             *poles, "--json")
    assert code == 0, err
    d = json.loads(out)
    lab = load_lab("rotary-flexible-joint")
    expected = place(lab.linear_model(lab.nominal_parameters()),
                     poles=[-12 + 16j, -12 - 16j, -30, -40]).gain
    np.testing.assert_allclose(d["K"], expected, rtol=1e-12)


def test_a_negative_gain_list_for_analyze_frequency(capsys):
    code, out, _ = run_cli(capsys, "analyze", "frequency", "--lab", "rotary-flexible-link",
                           "--gain", "-22.4,19.5,-2.2,0.55", "--json")
    assert code == 0 and json.loads(out)["closed_loop_stable"] is False


def test_design_lqi_matches_the_library(capsys):
    code, out, _ = run_cli(capsys, "design", "lqi", "--lab", "linear-flexible-joint",
                           "--q", "1e4", "1e6", "0", "1e3", "1e8", "--r", "0.5", "--json")
    assert code == 0
    d = json.loads(out)
    lab = load_lab("linear-flexible-joint")
    ref = lqi(lab.linear_model(lab.nominal_parameters()), Q=np.diag([1e4, 1e6, 0, 1e3, 1e8]),
              R=0.5, output="x_2")
    assert d["output"] == "x_2"
    np.testing.assert_allclose(d["K"], ref.gain, rtol=1e-12)
    assert d["Ki"] == pytest.approx(ref.Ki, rel=1e-12)


def test_two_peaks_without_a_mass_gives_damping_and_frequencies(capsys):
    code, out, _ = run_cli(capsys, "identify", "two-peaks", "--p1", "19.3", "--p2", "11.2",
                           "--period", "0.46", "--json")
    assert code == 0
    d = json.loads(out)
    delta = np.log(19.3 / 11.2)
    zeta = 1 / np.sqrt(1 + (2 * np.pi / delta) ** 2)
    assert d["damping_ratio"] == pytest.approx(zeta, rel=1e-12)
    assert d["natural_frequency_rad_s"] == pytest.approx(2 * np.pi / 0.46 / np.sqrt(1 - zeta**2),
                                                         rel=1e-12)
    assert not any(k.startswith(("stiffness", "damping_N", "mass")) for k in d)


def test_labs_params_lists_what_set_accepts(capsys):
    code, out, _ = run_cli(capsys, "labs", "--params", "rotary-flexible-joint", "--json")
    assert code == 0
    rows = json.loads(out)["parameters"]
    names = [r["name"] for r in rows]
    assert {"Jarm", "Ks", "Beq", "kt", "km"} <= set(names)
    assert next(r for r in rows if r["name"] == "Jarm")["derived"] is True
    code, _, err = run_cli(capsys, "labs", "--params", "no-such-lab")
    assert code == 2 and "unknown lab 'no-such-lab'" in err


@pytest.mark.parametrize("argv, message", [
    (["run", "--lab", "rotary-flexible-joint", "--q", "1,1,1,1"],
     "rotary-flexible-joint takes no --q: it designs its gain by pole placement"),
    (["run", "rotary-flexible-link", "--zeta", "0.6"],
     "rotary-flexible-link takes no --zeta: it designs its gain by LQR"),
    (["run", "rotary-flexible-link", "--lab", "rotary-flexible-joint"],
     "two labs given: rotary-flexible-link and --lab rotary-flexible-joint"),
    (["run", "rotary-flexible-joint", "--zeta", "abc"],
     "--zeta expects comma-separated numbers"),
    (["beam", "--lab", "rotary-flexible-link", "--plot", "modes.jpeg"],
     "--plot modes.jpeg: give a file ending in .png, .svg, .pdf"),
    (["tune", "--lab", "rotary-flexible-link", "--sweep", "q1", "--plot", "/no/such/x.png"],
     "the folder /no/such does not exist"),
    (["beam", "--lab", "linear-flexible-joint"],
     "linear-flexible-joint has none"),
])
def test_option_errors_are_one_line(capsys, argv, message, tmp_path):
    code, _, err = run_cli(capsys, *argv, "--out", str(tmp_path / "o")) if argv[0] == "run" \
        else run_cli(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_beam_plot_format_follows_the_extension(capsys, tmp_path):
    for name in ("modes.svg", "modes.pdf"):
        code, out, _ = run_cli(capsys, "beam", "--lab", "rotary-flexible-link", "--plot",
                               str(tmp_path / name), "--json")
        assert code == 0 and json.loads(out)["plot"].endswith(name)
    assert (tmp_path / "modes.svg").read_text().lstrip().startswith("<?xml")
    assert (tmp_path / "modes.pdf").read_bytes().startswith(b"%PDF")
