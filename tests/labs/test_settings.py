"""Each lab's settings beside its workbook's: the defaults are the workbook's, every option
that changes one is named as a deviation."""

import pytest

from flexlab.cli.run import _design_options
from flexlab.labs.registry import LABS, load_lab


def _deviations(lab, **options):
    config = lab.make_config(**options)
    return [s.name for s in lab.workbook_settings(config) if s.deviation]


@pytest.mark.parametrize("lab_id", list(LABS))
def test_every_lab_lists_its_settings_with_sources(lab_id):
    lab = load_lab(lab_id)
    settings = lab.workbook_settings(lab.config_type())
    names = [s.name for s in settings]
    assert len(names) == len(set(names)) >= 5
    assert all(s.source for s in settings)
    assert {"setpoint amplitude", "setpoint rate limiter", "settling band"} <= set(names)
    assert all(s.why for s in settings if s.deviation)  # a default deviation says why


def test_the_defaults_deviate_only_where_the_lab_says_why():
    assert _deviations(load_lab("rotary-flexible-link")) == ["state estimate"]
    assert _deviations(load_lab("rotary-flexible-joint")) == ["closed-loop poles",
                                                               "state estimate"]
    assert _deviations(load_lab("linear-flexible-joint")) == []


def test_options_that_change_a_workbook_setting_are_deviations():
    link = load_lab("rotary-flexible-link")
    assert _deviations(link, estimator="filtered-derivative") == []
    assert _deviations(link, estimator="filtered-derivative", slew_per_s=None,
                       band_rule="step") == ["setpoint rate limiter", "settling band"]
    assert "tracking run length" in _deviations(link, estimator="filtered-derivative",
                                                tracking_duration_s=6.06)
    assert "LQR weights" in _deviations(link, q=(1.0, 1.0, 1.0, 1.0))
    joint = load_lab("rotary-flexible-joint")
    assert _deviations(joint, zeta=0.6, wn=20.0, estimator="high-gain-observer") == []
    cart = load_lab("linear-flexible-joint")
    assert _deviations(cart, integrator="conditional") == ["LQI integrator"]
    assert _deviations(cart, slew_per_s=100.0) == ["setpoint rate limiter"]


def test_the_rate_limiter_setting_states_the_output_rate():
    link = load_lab("rotary-flexible-link")
    rows = {s.name: s for s in link.workbook_settings(link.config_type())}
    assert rows["setpoint rate limiter"].value == "slew 100 /s on the unit wave (3000 deg/s)"
    rows = {s.name: s for s in link.workbook_settings(link.make_config(rate_limit_deg_s=286.5))}
    assert rows["setpoint rate limiter"].value == "rate limit 286.5 deg/s on the output"


def test_run_options_reach_the_configuration(monkeypatch):
    import argparse

    link = load_lab("rotary-flexible-link")
    args = argparse.Namespace(**{name: None for name in (
        "q", "r", "lqi_q", "lqi_r", "poles", "zeta", "wn", "extra_poles", "integrator")},
        slew_per_s="none", band_rule="step", estimator="filtered-derivative")
    assert _design_options(args, link) == {"slew_per_s": None, "band_rule": "step",
                                           "estimator": "filtered-derivative"}
    args.slew_per_s = "50"
    assert _design_options(args, link)["slew_per_s"] == 50.0
