import math

import numpy as np
import pytest

import control
from flexlab.analysis.frequency import (
    analyze_state_feedback,
    bandwidth,
    loop_margins,
    loop_response,
    sweep_margins,
)
from flexlab.control.state_feedback import partial_state_gain
from flexlab.design.lqr import lqr
from flexlab.errors import SpecificationError
from flexlab.labs.rotary_flexible_link import linear_model, nominal_parameters
from flexlab.linear import LinearModel


def _tf_model(num, den) -> LinearModel:
    ss = control.tf2ss(control.tf(num, den))
    n = ss.nstates
    return LinearModel(ss.A, ss.B, ss.C, ss.D, tuple(f"x{i}" for i in range(n)), ("u",), ("y",))


def _series(num, den):
    """A model whose first state is the output and L(s) = num/den for K = C."""
    m = _tf_model(num, den)
    return m, np.asarray(m.C).ravel()


@pytest.fixture(scope="module")
def link():
    model = linear_model(nominal_parameters().replace(Ks=1.2))
    design = lqr(model, Q=np.diag([400.0, 700.0, 3.0, 0.5]), R=1.0)
    return model, design.gain


def test_third_order_loop_has_the_textbook_finite_gain_margin():
    # L = 2/(s+1)^3: phase -180 deg at sqrt(3) rad/s where |L| = 2/8 -> gm = 4 (12.04 dB)
    m, k = _series([2.0], [1.0, 3.0, 3.0, 1.0])
    for margins in (loop_margins(m, k), sweep_margins(m, k)):
        assert margins.gain_margin == pytest.approx(4.0, rel=1e-9)
        assert margins.gain_margin_dB == pytest.approx(20 * math.log10(4.0), rel=1e-9)
        assert margins.phase_crossover_rad_s == pytest.approx(math.sqrt(3.0), rel=1e-9)
        # |L| = 1 at w = sqrt(2^(2/3) - 1); pm = 180 - 3 atan(w)
        wgc = math.sqrt(2 ** (2 / 3) - 1)
        assert margins.gain_crossover_rad_s == pytest.approx(wgc, rel=1e-8)
        assert margins.phase_margin_deg == pytest.approx(180 - 3 * math.degrees(math.atan(wgc)),
                                                         rel=1e-8)


def test_first_and_second_order_loops_have_an_infinite_gain_margin():
    for num, den in (([2.0], [1.0, 1.0]), ([2.0], [1.0, 1.0, 0.0])):
        m, k = _series(num, den)
        for margins in (loop_margins(m, k), sweep_margins(m, k)):
            assert margins.gain_margin == float("inf") and margins.gain_margin_dB == float("inf")
            assert math.isnan(margins.phase_crossover_rad_s)


def test_no_gain_crossover_gives_an_infinite_phase_margin():
    m, k = _series([0.5], [1.0, 1.0])  # |L| < 1 everywhere
    assert loop_margins(m, k).phase_margin_deg == float("inf")
    assert sweep_margins(m, k).phase_margin_deg == float("inf")


def test_partial_state_zero_on_the_axis_is_not_a_phase_crossover(link):
    model, K = link
    Kp = partial_state_gain(K)
    # python-control reports a "gain margin" of ~1e14 at the link's frequency, where L = 0
    gm_raw = control.stability_margins(control.ss(model.A, model.B, Kp.reshape(1, -1), 0))[0]
    assert not math.isinf(gm_raw) and gm_raw > 1e10
    margins = loop_margins(model, Kp)
    assert margins.gain_margin == float("inf")
    wz = math.sqrt(1.2 / nominal_parameters().Jl)
    assert abs(loop_response(model, Kp, [wz])[0]) < 1e-9


@pytest.mark.parametrize("partial", [False, True])
def test_margins_and_bandwidth_agree_with_independent_computations(link, partial):
    model, K = link
    k = partial_state_gain(K) if partial else K
    a = analyze_state_feedback(model, k)
    # the sweep check
    assert a.check.phase_margin_deg == pytest.approx(a.margins.phase_margin_deg, abs=1e-6)
    assert a.check.gain_crossover_rad_s == pytest.approx(a.margins.gain_crossover_rad_s,
                                                         rel=1e-8)
    assert a.check.gain_margin == a.margins.gain_margin == float("inf")
    # an independent plain numpy sweep of L(jw): the smallest |pm| over |L| = 1
    w = np.logspace(-2, 4, 200001)
    Lw = loop_response(model, k, w)
    s = np.sign(np.abs(Lw) - 1)
    idx = np.nonzero(s[:-1] != s[1:])[0]
    pms = np.degrees(np.angle(-Lw[idx]))
    assert float(pms[np.argmin(np.abs(pms))]) == pytest.approx(a.margins.phase_margin_deg,
                                                               abs=0.05)
    # bandwidth: python-control, and the numpy sweep of |T|
    A_cl = model.A - np.outer(model.B[:, 0], k)
    cl = control.ss(A_cl, model.B * k[0], [[1, 0, 0, 0]], 0)
    assert a.bandwidth_rad_s == pytest.approx(float(control.bandwidth(cl)), rel=1e-6)
    assert 5.0 < a.bandwidth_rad_s < 15.0
    d = a.to_dict(with_bode=True)
    assert len(d["bode"]["omega_rad_s"]) == 400 and d["closed_loop_stable"]


def test_bad_inputs_are_refused(link):
    model, K = link
    with pytest.raises(SpecificationError, match="needs 4 entries"):
        loop_margins(model, K[:3])
    with pytest.raises(SpecificationError, match="all zeros"):
        loop_margins(model, np.zeros(4))
    with pytest.raises(SpecificationError, match="must be finite"):
        bandwidth(model, [np.nan, 0, 0, 0])
    with pytest.raises(SpecificationError, match="drop_dB must be negative"):
        bandwidth(model, K, drop_dB=3.0)
    with pytest.raises(SpecificationError, match="not stable"):
        bandwidth(model, -K)


def test_an_unstable_loop_warns_and_says_so(link):
    import warnings

    from flexlab.errors import FlexlabWarning

    model, _K = link
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        a = analyze_state_feedback(model, [-10.0, 0, 0, 0], label="full-state")
    poles = np.linalg.eigvals(model.A - model.B @ np.array([[-10.0, 0, 0, 0]]))
    assert max(poles.real) > 0  # independently: unstable
    assert [w.category for w in caught] == [FlexlabWarning]
    assert str(caught[0].message).startswith("the closed loop (full-state) is unstable (a pole "
                                             f"at {max(poles.real):.4g}")
    d = a.to_dict()
    assert d["stable"] is False and d["closed_loop_stable"] is False
    assert d["gain_margin_dB"] == math.inf and "do not measure" in d["warning"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a stable loop: no warning
        assert analyze_state_feedback(model, _K).to_dict()["stable"] is True


def test_absurd_gains_are_refused_before_any_linear_algebra(link):
    model, _ = link
    with pytest.raises(SpecificationError, match=r"the gain has an entry of 1e\+300, beyond "
                       r"1e\+06"):
        analyze_state_feedback(model, [1e300, 1e300, 1e300, 1e300])
