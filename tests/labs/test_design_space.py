"""Every lab's design space (Lab.design_space): checked against independent designs."""

import numpy as np
import pytest
import scipy.signal

import control
from flexlab.design.lqi import lqi
from flexlab.errors import DesignError
from flexlab.labs import LABS, load_lab
from flexlab.labs.design_space import Knob, closed_loop_poles
from flexlab.labs.parts import LabDesign

LAB_IDS = sorted(LABS)


@pytest.fixture(params=LAB_IDS)
def lab(request):
    return load_lab(request.param)


def test_every_lab_has_a_design_space_whose_presets_design_stable_loops(lab):
    space = lab.design_space()
    params = lab.nominal_parameters()
    model = lab.linear_model(params)
    assert space.method == lab.design_method
    assert space.presets, "the workbook's start is one click away"
    for values in [space.defaults(), *(space.preset(n) for n in space.presets)]:
        d = space.make(params, values)
        assert isinstance(d, LabDesign) and d.lab == lab.id
        assert d.reference_states == lab.reference_states
        assert np.all(np.asarray(d.design.closed_loop_poles).real < 0)
        assert np.all(np.linalg.eigvals(model.A - model.B @ d.gain[None, :]).real < 0)
        c = d.make_controller(np.zeros(3), sample_time_s=1e-3)
        u, signals = c.step(0, {n: 0.0 for n in model.outputs})
        assert u == 0.0 and "voltage_demand" in signals
    labels = [label for label, _ in space.plant_family(params)]
    assert len(set(labels)) == len(labels) >= 2
    for _, overrides in space.plant_family(params):
        params.replace(**overrides)  # valid parameters
    for k in space.knobs:
        assert k.low <= space.defaults()[k.name] <= k.high or k.scale == "log"


def test_the_link_starts_at_workbook_000s_identity_weights():
    lab = load_lab("rotary-flexible-link")
    params = lab.nominal_parameters()
    space = lab.design_space()
    assert space.preset("workbook start (000: Q = I, R = 1)") == space.defaults()
    m = lab.linear_model(params)
    K, _, _ = control.lqr(m.A, m.B, np.eye(4), 1.0)
    np.testing.assert_allclose(space.make(params).gain, np.ravel(K), rtol=1e-9)
    # Bryson's preset: lab 003's maxima 0.1 rad, 0.1 rad, 1 rad/s, 0.5 rad/s, 1 V
    b = space.preset("Bryson (lab 003 Part B)")
    assert [b["q1"], b["q2"], b["q3"], b["q4"], b["r"]] == pytest.approx([100, 100, 1, 4, 1])


def test_the_joint_places_workbook_001s_poles():
    lab = load_lab("rotary-flexible-joint")
    params = lab.nominal_parameters()
    d = lab.design_space().make(params)
    np.testing.assert_allclose(sorted(d.design.closed_loop_poles, key=lambda p: (p.real, p.imag)),
                               [-40, -30, -12 - 16j, -12 + 16j], atol=1e-8)
    m = lab.linear_model(params)
    ref = scipy.signal.place_poles(m.A, m.B, [-12 + 16j, -12 - 16j, -30, -40]).gain_matrix
    np.testing.assert_allclose(d.gain, ref.ravel(), rtol=1e-6)
    assert d.controller["velocity"] == "high-gain-observer"
    d2 = lab.design_space().make(params, {"estimator": "filtered-derivative"})
    assert d2.controller["velocity"] == "filtered-derivative"
    assert d2.make_controller(np.zeros(3), sample_time_s=1e-3).derivative_cutoff_rad_s


def test_the_carts_integral_actions():
    lab = load_lab("linear-flexible-joint")
    params = lab.nominal_parameters()
    space = lab.design_space()
    model = lab.linear_model(params)
    d = space.make(params)  # the lab's default LQI
    from flexlab.labs.linear_flexible_joint import DEFAULT_LQI_Q, DEFAULT_LQI_R

    ref = lqi(model, Q=np.diag(DEFAULT_LQI_Q), R=DEFAULT_LQI_R, output="x_2")
    np.testing.assert_allclose(d.gain, ref.gain, rtol=1e-12)
    assert d.controller["integral_gain"] == pytest.approx(ref.Ki, rel=1e-12)
    # the hand-set Ki: the augmented loop of lqi() with the LQI's own K and Ki has the
    # LQI's poles, so the poles of a hand-set Ki come from the same augmentation
    np.testing.assert_allclose(closed_loop_poles(model, ref.gain, integral_gain=ref.Ki,
                                                 output="x_2"),
                               np.sort_complex(ref.closed_loop_poles), rtol=1e-8)
    hand = space.make(params, {"integral": "Ki set by hand", "ki": 250.0, "q1": 1e3,
                               "q2": 1e5, "q3": 0, "q4": 0, "r": 1})
    assert hand.controller["integral_gain"] == 250.0
    K, _, _ = control.lqr(model.A, model.B, np.diag([1e3, 1e5, 0, 0]), 1.0)
    np.testing.assert_allclose(hand.gain, np.ravel(K), rtol=1e-9)
    assert hand.design.closed_loop_poles.size == 5
    none = space.make(params, {"integral": "none (LQR)"})
    assert none.controller["integral_gain"] == 0.0 and none.design.closed_loop_poles.size == 4
    assert space.active_knobs({"integral": "none (LQR)"}) == {"q1", "q2", "q3", "q4", "r"}
    assert "ki" in space.active_knobs({"integral": "Ki set by hand"})


@pytest.mark.parametrize("lab_id, values, message", [
    ("rotary-flexible-link", {"q2": -1}, r"^state weight q2 must be zero or positive; got -1$"),
    ("rotary-flexible-link", {"r": 0}, r"^input weight R must be positive; got 0$"),
    ("rotary-flexible-link", {"q1": 0}, r"^no stabilizing LQR solution: the weights leave an "
                                        r"unstable or marginal mode unobserved by the cost"),
    ("rotary-flexible-joint", {"p4": 2}, r"^every pole must lie in the left half-plane; got "
                                         r"\(-12\+16j\), \(-12-16j\), \(-30\+0j\), \(2\+0j\)$"),
    ("rotary-flexible-joint", {"zeta": 1.5}, r"^the damping ratio must lie in \(0, 1\)"),
    ("rotary-flexible-joint", {"p3": -30, "p4": -30}, r"^pole -30 is repeated 2 times"),
    ("linear-flexible-joint", {"q5": 0}, r"^the LQI weight q5 on the integral of the load-cart "
                                         r"error must be positive"),
    ("linear-flexible-joint", {"ki": "x"}, r"^Ki must be a number; got 'x'$"),
])
def test_a_bad_entry_is_the_methods_own_message(lab_id, values, message):
    lab = load_lab(lab_id)
    with pytest.raises(DesignError, match=message):
        lab.design_space().make(lab.nominal_parameters(), values)


def test_knob_checks():
    k = Knob("r", "R", 1.0, 1e-3, 1e3, scale="log", minimum=0.0, strict=True)
    with pytest.raises(DesignError, match=r"^R must be positive; got 0$"):
        k.check(0)
    with pytest.raises(DesignError, match=r"^R must be finite; got inf$"):
        k.check(float("inf"))
    assert k.check("2.5") == 2.5
    with pytest.raises(ValueError, match="need 0 < low < high on a log scale"):
        Knob("q", "q", 1.0, 0.0, 1.0, scale="log")
