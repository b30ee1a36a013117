"""Wiring files: defaults of the workbooks' boards, a commented TOML, one line per bad value."""

import math

import pytest
import tomllib

from flexlab.errors import ParameterError
from flexlab.rigs.hil.wiring import default_wiring, parse_wiring
from flexlab.rigs.hil.wiring_file import load_wiring, rig_init, update_wiring, wiring_toml

LABS = ("rotary-flexible-link", "rotary-flexible-joint", "linear-flexible-joint")


@pytest.mark.parametrize("lab", LABS)
@pytest.mark.parametrize("board", ["q2_usb", "q8_usb"])
def test_defaults_round_trip_through_the_commented_file(lab, board, tmp_path):
    w = default_wiring(lab, board=board)
    path = rig_init(lab, tmp_path / "w.toml", board=board)
    text = path.read_text()
    assert text.startswith("# flexlab wiring of the ") and "rig check --lab " + lab in text
    assert load_wiring(path, lab=lab) == w
    assert load_wiring(path).source == str(path)


def test_the_defaults_are_the_manuals_numbers():
    link = default_wiring("rotary-flexible-link")
    assert link.encoder("theta").counts_per_rev == 4096 and link.gauge.rad_per_V == 0.0606
    assert link.amplifier.gain == 1.0 and link.amplifier.enable_lines == ()
    assert link.limits == {"alpha": pytest.approx(math.radians(25)),
                           "theta": pytest.approx(math.radians(180))}
    cart = default_wiring("linear-flexible-joint")
    assert cart.encoder("x_c").unit_per_count == pytest.approx(22.7485e-6)
    assert cart.encoder("x_2").channel == 1
    q8 = default_wiring("rotary-flexible-joint", board="q8_usb", amplifier="VoltPAQ-X2")
    assert q8.amplifier.enable_expiration == "tristate" and q8.amplifier.gain == 3.0
    assert (q8.watchdog_timeout_s, q8.deadline.max_late_s, q8.sample_time_s) == (0.05, 0.02, 1e-3)


def test_rig_init_never_replaces_a_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("my notes")
    with pytest.raises(ParameterError, match=f"^{path} already exists; choose another --out or "
                                             "remove it first$"):
        rig_init("rotary-flexible-link", path)
    assert path.read_text() == "my notes"
    with pytest.raises(ParameterError, match="the folder .*nowhere does not exist"):
        rig_init("rotary-flexible-link", tmp_path / "nowhere" / "w.toml")


def _with(lab, edit):
    data = tomllib.loads(wiring_toml(default_wiring(lab)))
    edit(data)
    return data


BAD = [
    ("rotary-flexible-link", lambda d: d["encoders"]["theta"].update(sign=2),
     "[encoders.theta] sign must be 1 or -1; got 2"),
    ("rotary-flexible-link", lambda d: d["encoders"]["theta"].update(channel=2),
     "[encoders.theta] channel must be an integer from 0 to 1; got 2"),
    ("rotary-flexible-link", lambda d: d["motor"].update(chanel=0),
     "unknown key 'chanel' in [motor]; valid keys: analog_output, sign, max_voltage_V"),
    ("rotary-flexible-link", lambda d: d["gauge"].update(rad_per_V=0),
     "[gauge] rad_per_V must be a number in (0, 1] rad/V; got 0"),
    ("rotary-flexible-link", lambda d: d["amplifier"].update(gain=0.0),
     "[amplifier] gain must be a number in (0, 50] V/V; got 0.0"),
    ("rotary-flexible-link", lambda d: d["amplifier"].update(enable_lines=[0, 0]),
     "[amplifier] enable_lines must be a list of distinct digital outputs from 0 to 7; "
     "got [0, 0]"),
    ("rotary-flexible-link", lambda d: d["amplifier"].update(enable_expiration="high"),
     "[amplifier] enable_expiration must be one of 'low', 'tristate'; got 'high'"),
    ("rotary-flexible-link", lambda d: d.update(sample_time_ms=0),
     "[top level] sample_time_ms must be a number in [0.1, 10] ms; got 0"),
    ("rotary-flexible-link", lambda d: d["watchdog"].update(timeout_ms=1.5),
     "[watchdog] timeout_ms must be a number in [2, 500] ms; got 1.5"),
    ("rotary-flexible-link", lambda d: d["deadline"].update(max_late_ms=0.5),
     "[deadline] max_late_ms must be a number in (1, 1000] ms; got 0.5"),
    ("rotary-flexible-link", lambda d: d["limits"].update(alpha_deg=-1),
     "[limits] alpha_deg must be a number in (0, 180] deg; got -1"),
    ("rotary-flexible-link", lambda d: d["limits"].update(x_c_mm=100),
     "unknown key 'x_c_mm' in [limits]; valid keys: alpha_deg, theta_deg"),
    ("rotary-flexible-link", lambda d: d["board"].update(type="q4"),
     "[board] type must be one of 'q2_usb', 'q8_usb', 'qpid_e'; got 'q4'"),
    ("rotary-flexible-link", lambda d: d["encoders"].pop("theta"),
     "[encoders.theta] is missing (its channel, sign and resolution)"),
    ("rotary-flexible-joint", lambda d: d["encoders"]["alpha"].update(channel=0),
     "two encoders are on channel 0; each needs its own"),
    ("rotary-flexible-joint", lambda d: d.update(gauge={"analog_input": 1}),
     "the rotary-flexible-joint lab has no strain gauge; remove [gauge]"),
    ("rotary-flexible-joint", lambda d: d["encoders"].update(x_c={"channel": 1}),
     "unknown encoder [encoders.x_c]; the rotary-flexible-joint lab reads theta, alpha"),
    ("linear-flexible-joint", lambda d: d["encoders"]["x_2"].update(um_per_count=0),
     "[encoders.x_2] um_per_count must be a number in (0, 1000] um; got 0"),
    ("linear-flexible-joint", lambda d: d.update(lab="cart"),
     "lab must be one of rotary-flexible-link, rotary-flexible-joint, linear-flexible-joint; "
     "got 'cart'"),
]


@pytest.mark.parametrize(("lab", "edit", "message"), BAD)
def test_every_bad_value_is_one_clear_line(lab, edit, message):
    with pytest.raises(ParameterError) as err:
        parse_wiring(_with(lab, edit), source="bench.toml")
    assert str(err.value) == f"bench.toml: {message}"


def test_file_errors(tmp_path):
    with pytest.raises(ParameterError, match=r"^wiring file .*w\.toml not found; write one with "
                                             r"'flexlab rig init --lab LAB --out .*w\.toml'$"):
        load_wiring(tmp_path / "w.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("lab = \n")
    with pytest.raises(ParameterError, match=r"bad\.toml: not valid TOML: "):
        load_wiring(bad)
    good = rig_init("rotary-flexible-joint", tmp_path / "joint.toml")
    with pytest.raises(ParameterError, match="is the wiring of the rotary-flexible-joint lab, not "
                                             "of rotary-flexible-link; use 'flexlab rig init "
                                             "--lab rotary-flexible-link' to write one"):
        load_wiring(good, lab="rotary-flexible-link")


def test_an_update_keeps_the_previous_file(tmp_path):
    path = rig_init("rotary-flexible-joint", tmp_path / "joint.toml")
    before = path.read_text()
    w = default_wiring("rotary-flexible-joint").with_encoder("alpha", sign=-1)
    written, backup = update_wiring(w, path)
    assert load_wiring(written).encoder("alpha").sign == -1
    assert backup.read_text() == before and backup.name.startswith("joint.toml.before-check-")
