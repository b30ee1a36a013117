"""``flexlab rig init`` and ``flexlab rig check`` on the command line (the fake board for check)."""

import json

import pytest

from flexlab.cli import main
from flexlab.rigs.hil import default_wiring, load_wiring

LINK, JOINT, CART = "rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint"
SCRIPTED = ["--yes", "--responder", "fakebench:respond"]


def test_rig_init_writes_the_default_wiring_and_never_replaces_a_file(tmp_path, capsys,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["rig", "init", "--lab", CART]) == 0
    path = tmp_path / "wiring-linear-flexible-joint.toml"
    assert capsys.readouterr().out.startswith(f"wrote {path.name}: the Linear Flexible Joint "
                                              "bench on a Quanser Q2-USB '0' with a VoltPAQ-X1 "
                                              "(gain 1)")
    assert load_wiring(path) == default_wiring(CART)
    before = path.read_bytes()
    assert main(["rig", "init", "--lab", CART]) == 2
    assert "already exists" in capsys.readouterr().err and path.read_bytes() == before
    assert main(["rig", "init", "--lab", LINK, "--board", "q8_usb", "--amplifier", "VoltPAQ-X2",
                 "--out", "q8.toml", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    w = load_wiring(tmp_path / "q8.toml")
    assert shown["path"] == "q8.toml" and w.board_type == "q8_usb"
    # a gain-3 amplifier with its enable line; the Q8 accepts only tri-state on expiry
    assert (w.amplifier.gain, w.amplifier.enable_lines, w.amplifier.enable_expiration) == (
        3.0, (0,), "tristate")


def check(fake, tmp_path, lab, *args, plant=None, seed=2):
    fake.install(lab=lab, seed=seed, plant=plant or {})
    path = tmp_path / "bench.toml"
    if not path.exists():
        assert main(["rig", "init", "--lab", lab, "--out", str(path)]) == 0
    return path, main(["rig", "check", "--lab", lab, "--wiring", str(path), *SCRIPTED, *args])


def test_a_flipped_encoder_is_caught_and_the_file_corrected(fake_quanser, tmp_path, capsys):
    path, code = check(fake_quanser, tmp_path, LINK, "--no-calibrate",
                       plant={"encoder_signs": {"theta": -1}})
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert ("[fixed] theta by hand (encoder 0): read -45.0 deg for about 45.0 deg moved by "
            "hand: the sign was wrong; flipped") in out
    assert "[ok] motor: +1 V moved theta the positive way" in out  # with the corrected sign
    assert out[-1] == "rig check passed"
    assert load_wiring(path).encoder("theta").sign == -1
    backups = list(tmp_path.glob("bench.toml.before-check-*"))
    assert len(backups) == 1 and "sign = 1" in backups[0].read_text()
    # checked again against the corrected file: nothing to correct
    _, code = check(fake_quanser, tmp_path, LINK, "--no-calibrate",
                    plant={"encoder_signs": {"theta": -1}})
    assert code == 0 and "[ok] theta by hand (encoder 0)" in capsys.readouterr().out


def test_no_update_reports_the_correction_and_fails(fake_quanser, tmp_path, capsys):
    fake_quanser.install(lab=JOINT, seed=2)
    path = tmp_path / "bench.toml"
    assert main(["rig", "init", "--lab", JOINT, "--out", str(path)]) == 0
    before = path.read_bytes()
    fake_quanser.install(lab=JOINT, seed=2, plant={"motor_sign": -1})
    code = main(["rig", "check", "--lab", JOINT, "--wiring", str(path), *SCRIPTED,
                 "--no-update", "--no-calibrate"])
    out = capsys.readouterr().out.splitlines()
    assert code == 1
    assert out[-1] == f"--no-update: the corrections above were not written to {path}"
    assert any(line.startswith("[fixed] motor: +1 V moved theta the negative way") for line in out)
    assert path.read_bytes() == before and not list(tmp_path.glob("*.before-check-*"))


def test_swapped_encoders_are_a_mismatch_and_nothing_is_guessed(fake_quanser, tmp_path, capsys):
    path, code = check(fake_quanser, tmp_path, JOINT, "--no-calibrate",
                       plant={"encoders": {1: "theta", 0: "alpha"}})
    out = capsys.readouterr().out.splitlines()
    assert code == 1
    assert out[-1] == "rig check found mismatches: fix the wiring (or the file) and check again"
    assert load_wiring(path) == default_wiring(JOINT)


def test_the_records_of_a_check_go_into_an_output_folder(fake_quanser, tmp_path, capsys):
    path, code = check(fake_quanser, tmp_path, CART, "--out", str(tmp_path / "records"),
                       "--json", plant={"encoder_steps": {"x_2": 21e-6}})
    shown = json.loads(capsys.readouterr().out.splitlines()[-1])  # after rig init's line
    assert code == 0 and shown["passed"] and shown["written"]
    data = tmp_path / "records" / "data"
    assert sorted(p.name for p in data.glob("*.csv")) == [
        "check_motor.csv", "check_rest.csv", "check_x_2.csv", "check_x_c.csv",
        "ruler_load_cart.csv"]
    saved = json.loads((tmp_path / "records" / "results.json").read_text())
    assert saved["kind"] == "rig check" and saved["passed"] is True
    assert saved["calibrations"]["load_cart_encoder"]["um_per_count"] == pytest.approx(21.0,
                                                                                      rel=5e-3)
    assert load_wiring(path).encoder("x_2").m_per_count == pytest.approx(21e-6, rel=5e-3)
