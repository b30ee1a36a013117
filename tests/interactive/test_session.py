"""The studio's session and what its page draws, without a browser."""

import numpy as np
import pytest

import flexlab
from flexlab.design.tuning_log import append_tuning_log
from flexlab.errors import FlexlabError
from flexlab.interactive.session import TuningSession, plot_stride
from flexlab.interactive.view import (
    band_columns,
    spec_rows,
    spec_segments,
    spec_table_html,
    trace_columns,
)
from flexlab.labs.registry import load_lab
from flexlab.tracking import run_tracking


@pytest.fixture(scope="module")
def link():
    return TuningSession("rotary-flexible-link", band=True)


def test_a_change_redesigns_and_resimulates_what_simulate_computes(link):
    out = link.set(q1=400, q2=700, q3=3, q4=0.5)
    assert out.ok and out.evaluation is link.current
    ref = flexlab.simulate("rotary-flexible-link", {"q1": 400, "q2": 700, "q3": 3, "q4": 0.5})
    for key, spec in ref.specs.items():
        assert link.current.stage.specs[key].value == spec.value
    assert link.band is not None and len(link.band.stages) == 4
    for key in ref.specs:  # the band's worst case includes the nominal plant
        assert link.band.worst[key] >= ref.specs[key].value


def test_a_bad_entry_keeps_the_last_good_design_and_names_its_control(link):
    link.set(q1=400, q2=700, q3=3, q4=0.5)
    good, n_log = link.current, len(link.log)
    out = link.set(q3=-2)
    assert not out.ok and out.knob == "q3"
    assert out.message == "state weight q3 must be zero or positive; got -2"
    assert link.current is good and link.values["q3"] == 3 and len(link.log) == n_log
    assert link.errors == {"q3": out.message}
    assert link.set(q3=4).ok and link.errors == {}
    bad = link.apply_bryson({"theta": 0.1, "alpha": 0, "theta_dot": 1, "alpha_dot": 0.5,
                             "Vm": 1})
    assert (bad.ok, bad.knob) == (False, "bryson")
    assert bad.message.startswith("the maximum of 'alpha' must be positive and finite")
    ok = link.apply_bryson({"theta": 0.1, "alpha": 0.1, "theta_dot": 1, "alpha_dot": 0.5,
                            "Vm": 1})
    assert ok.ok and [link.values[k] for k in ("q1", "q2", "q3", "q4", "r")] == \
        pytest.approx([100, 100, 1, 4, 1])


def test_the_log_is_design_lqr_logs_format(link, tmp_path):
    link.set(q1=123.0)
    row = link.log[-1]
    assert list(row)[:5] == ["time_utc", "lab", "q", "r", "K"]
    assert row["q"].split(";")[0] == "123" and row["lab"] == "rotary-flexible-link"
    gain = link.current.design.gain
    assert row["K"] == ";".join(f"{v:.6g}" for v in gain)
    assert list(row)[5:] == ["settling_time_s", "overshoot_percent", "max_abs_deflection_deg",
                             "max_abs_voltage_V", "all_specs_pass"]
    path = tmp_path / "log.csv"
    for r in link.log:
        append_tuning_log(path, r)
    assert link.log_csv() == path.read_text()


def test_the_carts_log_names_its_integral_action():
    s = TuningSession("linear-flexible-joint", band=False)
    s.set(integral="Ki set by hand", ki=300.0)
    lqi_row, hand = s.log
    assert len(lqi_row["q"].split(";")) == 5 and len(hand["q"].split(";")) == 4
    assert hand["ki"] == "300" and hand["Ki"] == "300" and lqi_row["ki"] == ""
    assert float(lqi_row["Ki"]) == pytest.approx(s.space.make(s.params).controller[
        "integral_gain"], rel=1e-5)
    # the metric columns are those of the lab's own simulation hook (design lqr --log)
    hook = load_lab("linear-flexible-joint").simulate_design
    assert set(hook(s.params, s.current.design.gain)) <= set(hand)


def test_a_run_on_the_virtual_rig_is_the_labs_tracking_experiment():
    s = TuningSession("rotary-flexible-joint", band=False)
    stage = s.run_on_rig("virtual", seed=3)
    lab = load_lab("rotary-flexible-joint")
    rig = lab.make_virtual_rig(3)
    ctrl = s.current.design.make_controller(s.setup.setpoint_samples(1e-3), sample_time_s=1e-3)
    ref = run_tracking("ref", rig, ctrl, s.setup)
    np.testing.assert_array_equal(stage.run["theta"], ref.run["theta"])
    assert stage.name == "virtual rig (seed 3)" and s.rig_runs[-1].stage is stage
    ok, why = s.real_rig_available()
    assert not ok
    with pytest.raises(FlexlabError) as err:
        lab.real_rig_factory()
    assert why == str(err.value)


def test_the_plotted_points_are_samples_of_the_run(link):
    stage = link.current.stage
    cols = trace_columns(stage)
    step = plot_stride(stage.run.time.size)
    assert step == 5 and cols["t"].size == 2000  # 10 s at 1 kHz, every 5th sample
    np.testing.assert_array_equal(cols["position"], np.degrees(stage.run["theta"])[::5])
    np.testing.assert_array_equal(cols["voltage"], stage.run["voltage_demand"][::5])
    band = band_columns(link.band, stage)
    assert np.all(band["deflection_lo"] <= cols["deflection"])
    assert np.all(band["deflection_hi"] >= cols["deflection"])


def test_the_specification_lines_of_the_link():
    setup = load_lab("rotary-flexible-link").config_type().tracking_setup()
    seg = spec_segments(setup)
    # the step from -30 to +30 deg at 2/0.66 s: PO 7.5 % of 60 deg -> 34.5 deg; the 2 %
    # band of 60 deg -> 30 +- 1.2 deg from 0.5 s after the step
    t1 = 2 / 0.66
    rows = list(zip(seg["position"]["x0"], seg["position"]["y0"], strict=True))
    assert any(abs(x - t1) < 1e-9 and abs(y - 34.5) < 1e-9 for x, y in rows)
    assert any(abs(x - t1 - 0.5) < 1e-9 and abs(y - 31.2) < 1e-9 for x, y in rows)
    assert sorted(seg["deflection"]["y0"]) == [-10.0, 10.0]
    assert sorted(seg["voltage"]["y0"]) == [-10.0, 10.0]
    assert load_lab("linear-flexible-joint").config_type().tracking_setup().deflection_key \
        not in {s.metric for s in load_lab("linear-flexible-joint").config_type()
                .tracking_setup().specs}


def test_the_spec_table_shows_limit_value_verdict_and_margin(link):
    ev = link.current
    rows = spec_rows(ev, link.band)
    html = spec_table_html(rows)
    for r in rows:
        spec = ev.stage.specs[r["key"]]
        assert r["margin"] == spec.spec.limit - spec.value
        assert f'data-spec="{r["key"]}" data-col="value" data-value="{spec.value!r}"' in html
    assert html.count('class="pass"') + html.count('class="fail"') == 2 * len(rows)
