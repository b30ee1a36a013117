"""rig check on the fake bench: a right wiring passes, wrong ones are caught or corrected."""

import io
import math

import pytest

from flexlab.bench.prompt import Prompter
from flexlab.rigs.hil import HILRig, load_wiring, rig_check, rig_init


def check(fake, lab, tmp_path, *, calibrate=True, **bench_config):
    bench = fake.install(lab=lab, seed=2, **bench_config)
    path = tmp_path / "wiring.toml"
    if not path.exists():
        rig_init(lab, path)
    prompter = Prompter(yes=True, stdout=io.StringIO(), responders=[bench.person])
    report = rig_check(load_wiring(path), prompter=prompter, path=path, calibrate=calibrate,
                       rig_factory=lambda w: HILRig(w, host_clock=bench.host_clock))
    return bench, report, path


def statuses(report):
    return {f.item: f.status for f in report.findings}


def test_a_rightly_wired_link_passes_and_its_gauge_is_calibrated(fake_quanser, tmp_path):
    bench, report, path = check(fake_quanser, "rotary-flexible-link", tmp_path)
    assert report.passed, report.lines()
    assert statuses(report) == {"theta at rest (encoder 0)": "ok",
                                "gauge at rest (analog input 1)": "fixed",
                                "theta by hand (encoder 0)": "ok", "alpha by hand (gauge)": "ok",
                                "motor": "ok", "gauge constant": "fixed"}
    tp = bench.plant.twin.true_parameters
    w = load_wiring(path)
    assert w.gauge.offset_V == pytest.approx(tp.gauge_offset / 0.0606, abs=2e-3)
    assert w.gauge.rad_per_V == pytest.approx(0.0606 / tp.gauge_gain, rel=3e-3)
    assert report.backup.exists() and report.lines()[-1] == "rig check passed"
    assert bench.person.asked[:3] == ["check.rest", "check.move", "check.move"]


def test_a_flipped_encoder_is_caught_and_corrected(fake_quanser, tmp_path):
    bench, report, path = check(fake_quanser, "rotary-flexible-link", tmp_path, calibrate=False,
                                plant={"encoder_signs": {"theta": -1}})
    by_hand = next(f for f in report.findings if f.item == "theta by hand (encoder 0)")
    assert by_hand.status == "fixed"
    assert by_hand.detail.startswith("read -45.0 deg for about 45.0 deg moved by hand: the sign "
                                     "was wrong; flipped")
    assert statuses(report)["motor"] == "ok"  # judged with the corrected encoder
    assert load_wiring(path).encoder("theta").sign == -1
    _, again, _ = check(fake_quanser, "rotary-flexible-link", tmp_path, calibrate=False,
                        plant={"encoder_signs": {"theta": -1}})
    assert statuses(again)["theta by hand (encoder 0)"] == "ok" and again.passed


def test_a_flipped_motor_is_corrected(fake_quanser, tmp_path):
    _, report, path = check(fake_quanser, "rotary-flexible-joint", tmp_path, calibrate=False,
                            plant={"motor_sign": -1})
    assert statuses(report)["motor"] == "fixed" and load_wiring(path).motor.sign == -1
    assert report.passed


def test_swapped_encoder_channels_and_a_1x_encoder_are_mismatches(fake_quanser, tmp_path):
    _, report, path = check(fake_quanser, "rotary-flexible-joint", tmp_path, calibrate=False,
                            plant={"encoders": {1: "theta", 0: "alpha"}})
    assert not report.passed
    # turning the servo moves what the file calls the arm: beyond the arm's limit at once
    theta = next(f for f in report.findings if f.item.startswith("theta by hand"))
    assert theta.status == "mismatch"
    assert "|alpha| = 45.0 deg exceeded the 30.0 deg limit of the wiring file" in theta.detail
    alpha = next(f for f in report.findings if f.item.startswith("alpha by hand"))
    assert alpha.status == "mismatch" and alpha.detail.startswith("did not change")
    assert load_wiring(path).encoder("theta").channel == 0  # nothing guessed into the file
    other = tmp_path / "one_x"
    other.mkdir()
    _, report, _ = check(fake_quanser, "rotary-flexible-link", other, calibrate=False,
                         plant={"encoder_steps": {"theta": 2 * math.pi / 1024}})
    theta = next(f for f in report.findings if f.item == "theta by hand (encoder 0)")
    assert theta.status == "mismatch" and "about a quarter of the movement" in theta.detail
    assert report.lines()[-1].startswith("rig check found mismatches")


def test_the_cart_check_calibrates_the_load_cart_encoder(fake_quanser, tmp_path):
    _, report, path = check(fake_quanser, "linear-flexible-joint", tmp_path,
                            plant={"encoder_steps": {"x_2": 21e-6}})
    assert report.passed, report.lines()
    assert statuses(report)["load-cart encoder gain"] == "fixed"
    assert load_wiring(path).encoder("x_2").m_per_count == pytest.approx(21e-6, rel=5e-3)
    assert report.to_dict()["calibrations"]["load_cart_encoder"]["distance_mm"] == 97.0
