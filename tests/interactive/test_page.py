"""The studio page's widgets drive the session and the plots (Panel, no browser)."""

import numpy as np
import pytest

pn = pytest.importorskip("panel")

import flexlab  # noqa: E402
from flexlab.interactive.page import StudioPage  # noqa: E402
from flexlab.interactive.view import trace_columns  # noqa: E402


def test_typing_a_weight_redraws_what_simulate_computes():
    page = StudioPage("rotary-flexible-link")
    page.controls["q1"].entry.value = 400.0
    assert page.session.values["q1"] == 400.0
    ref = trace_columns(flexlab.simulate("rotary-flexible-link", {"q1": 400.0}))
    data = page.sources["sim"].data
    np.testing.assert_array_equal(np.asarray(data["position"]), ref["position"])
    assert page.controls["q1"].slider.value == pytest.approx(np.log10(400.0))
    assert len(page.sources["band"].data["t"]) == ref["t"].size  # the band, synchronously
    assert 'data-evaluation="2"' in page.status.object.replace("'", '"')


def test_a_bad_entry_shows_its_message_beside_its_control_and_keeps_the_plot():
    page = StudioPage("rotary-flexible-link")
    before = np.asarray(page.sources["sim"].data["position"]).copy()
    page.controls["r"].entry.value = -1.0
    assert "input weight R must be positive; got -1" in page.controls["r"].error.object
    assert page.controls["q1"].error.object == ""
    np.testing.assert_array_equal(np.asarray(page.sources["sim"].data["position"]), before)
    page.controls["r"].entry.value = 2.0  # a good entry clears it
    assert page.controls["r"].error.object == ""


def test_moving_a_log_slider_sets_the_power_of_ten():
    page = StudioPage("rotary-flexible-link")
    page.controls["q2"].slider.value = 2.0  # live on the compiled path
    assert page.session.values["q2"] == 100.0 and page.controls["q2"].entry.value == 100.0


def test_the_carts_inactive_knobs_are_disabled():
    page = StudioPage("linear-flexible-joint")
    assert page.controls["ki"].slider.disabled is False or page.session.values["integral"] \
        .startswith("LQI")
    page.choices["integral"].value = "none (LQR)"
    assert page.controls["q5"].slider.disabled and page.controls["ki"].entry.disabled
    assert not page.controls["q1"].slider.disabled
    assert page.live  # the workbook's plain LQI is linear: the compiled loop runs it live


def test_a_preset_sets_every_knob():
    page = StudioPage("rotary-flexible-link")
    page.controls["q1"].entry.value = 50.0
    page._do(lambda: page.session.apply_preset("workbook start (000: Q = I, R = 1)"), "preset")
    assert [page.controls[k].entry.value for k in ("q1", "q2", "q3", "q4", "r")] == [1.0] * 5
