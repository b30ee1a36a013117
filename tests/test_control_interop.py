"""python-control both ways: StateSpace in (every design function), closed loops out."""

import numpy as np
import pytest

import control
from flexlab.design import lqr
from flexlab.design.batch_lqr import batch_lqr
from flexlab.design.bryson import bryson_weights
from flexlab.design.lqi import lqi
from flexlab.design.place import place
from flexlab.errors import DesignError
from flexlab.linear import LinearModel, as_linear_model
from flexlab.params import rotary_flexible_link_nominal
from flexlab.params.ip02 import linear_flexible_joint_nominal
from flexlab.params.rotflex import rotary_flexible_joint_nominal
from flexlab.plants import linear_flexible_joint, rotary_flexible_joint, rotary_flexible_link

Q_LINK = np.diag([400.0, 1000.0, 3.0, 0.0])


@pytest.fixture(scope="module")
def link():
    return rotary_flexible_link.linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))


def _plain_ss(m: LinearModel):
    return control.ss(m.A, m.B, m.C, m.D)


# --- LinearModel.from_control ---------------------------------------------------------
def test_from_control_continuous_with_generated_names(link):
    m = LinearModel.from_control(_plain_ss(link))
    assert m.dt is None
    assert m.states == ("x[0]", "x[1]", "x[2]", "x[3]")
    assert m.inputs == ("u[0]",) and m.outputs == ("y[0]", "y[1]")
    assert m.name == ""
    np.testing.assert_array_equal(m.A, link.A)
    np.testing.assert_array_equal(m.D, link.D)


def test_from_control_takes_the_systems_own_names(link):
    sys = link.to_control()
    m = LinearModel.from_control(sys)
    assert (m.states, m.inputs, m.outputs) == (link.states, link.inputs, link.outputs)
    assert m.name == "rotary_flexible_link"
    for M in "ABCD":
        np.testing.assert_array_equal(getattr(m, M), getattr(link, M))


def test_from_control_names_given_win(link):
    m = LinearModel.from_control(_plain_ss(link), state_names=("a", "b", "c", "d"),
                                 input_names=("V",), output_names=("p", "q"), name="plant")
    assert (m.states, m.inputs, m.outputs, m.name) == (("a", "b", "c", "d"), ("V",),
                                                      ("p", "q"), "plant")


def test_from_control_discrete_keeps_the_sample_time(link):
    d = link.discretize(0.002)
    m = LinearModel.from_control(d.to_control())
    assert m.dt == 0.002
    np.testing.assert_array_equal(m.A, d.A)


def test_from_control_unspecified_discrete_time_is_refused():
    with pytest.raises(DesignError, match=r"^the StateSpace is discrete with an unspecified "
                       r"sample time \(dt=True\); give it one, e.g. control.ss\(A, B, C, D, "
                       r"0.001\)$"):
        LinearModel.from_control(control.ss([[0.5]], [[1]], [[1]], [[0]], True))


def test_from_control_wrong_name_count(link):
    with pytest.raises(DesignError, match="^state_names has 2 names for 4 signals$"):
        LinearModel.from_control(_plain_ss(link), state_names=("a", "b"))


def test_not_a_state_space_is_refused():
    tf = control.tf([1], [1, 1])
    with pytest.raises(DesignError, match="^expected a LinearModel or a control.StateSpace; "
                       r"got TransferFunction \(convert it with control.ss\(...\)\)$"):
        as_linear_model(tf)


# --- design functions on a StateSpace ---------------------------------------------------
def test_lqr_on_a_state_space_equals_the_linear_model_and_python_control(link):
    on_model = lqr(link, Q=Q_LINK, R=1.0)
    on_ss = lqr(control.ss(link.A, link.B, link.C, link.D), Q=Q_LINK, R=1.0)
    np.testing.assert_allclose(on_ss.K, on_model.K, rtol=1e-12, atol=0)
    K_ctrl, _, _ = control.lqr(control.ss(link.A, link.B, link.C, link.D), Q_LINK, 1.0)
    np.testing.assert_allclose(on_ss.K, K_ctrl, rtol=1e-7)
    assert on_ss.states == ("x[0]", "x[1]", "x[2]", "x[3]")


def test_lqr_on_a_discrete_state_space_says_to_pass_the_continuous_one(link):
    with pytest.raises(DesignError, match="pass the continuous model"):
        lqr(link.discretize(0.001).to_control(), Q=Q_LINK, R=1.0)


def test_place_on_a_state_space():
    m = rotary_flexible_joint.linear_model(rotary_flexible_joint_nominal())
    poles = [-12 + 16j, -12 - 16j, -30, -40]
    on_ss = place(_plain_ss(m), poles=poles)
    np.testing.assert_allclose(on_ss.K, place(m, poles=poles).K, rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(m.A - m.B @ on_ss.K)),
                               np.sort_complex(np.array(poles)), rtol=1e-8)


def test_lqi_on_a_state_space_uses_its_output_labels():
    m = linear_flexible_joint.linear_model(linear_flexible_joint_nominal())
    Q = np.diag([1e4, 1e6, 0.0, 1e3, 1e8])
    on_model = lqi(m, Q=Q, R=0.5, output="x_2")
    on_ss = lqi(_plain_ss(m), Q=Q, R=0.5, output="y[1]")
    np.testing.assert_allclose(on_ss.K, on_model.K, rtol=1e-12)
    assert on_ss.Ki == pytest.approx(on_model.Ki, rel=1e-12)


def test_batch_lqr_on_a_state_space(link):
    q = np.array([[400.0, 1000, 3, 0], [1, 1, 1, 1]])
    batch = batch_lqr(_plain_ss(link), Q=q, R=1.0)
    for i in range(2):
        np.testing.assert_allclose(batch.K[i], lqr(link, Q=np.diag(q[i]), R=1.0).K, rtol=1e-8)


def test_bryson_names_from_a_state_space(link):
    w = bryson_weights({"theta": 0.1, "alpha": 0.1, "theta_dot": 1, "alpha_dot": 0.5, "Vm": 1},
                       model=link.to_control())
    assert w.q == pytest.approx((100, 100, 1, 4))
    with pytest.raises(DesignError, match="^give the names either as states= and inputs= or "
                       "as model=, not both$"):
        bryson_weights({}, model=link, states=link.states, inputs=link.inputs)


# --- results back to python-control -----------------------------------------------------
def test_lqr_closed_loop_from_the_servo_setpoint(link):
    d = lqr(link, Q=Q_LINK, R=1.0)
    cl = d.to_control(reference_states=("theta",))
    assert cl.input_labels == ["reference"]
    assert cl.output_labels == ["theta", "alpha", "Vm"]
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)),
                               np.sort_complex(d.closed_loop_poles), rtol=1e-9)
    # the servo angle has an integrator: it settles on the setpoint, the link straightens
    dc = np.ravel(control.dcgain(cl))
    assert dc[0] == pytest.approx(1.0, abs=1e-9)
    assert dc[1] == pytest.approx(0.0, abs=1e-9)
    assert dc[2] == pytest.approx(0.0, abs=1e-9)  # no voltage at rest
    # at t = 0+ the voltage jumps by K[0] times the step (u = K (x_d - x))
    assert cl.D[2, 0] == pytest.approx(d.gain[0], rel=1e-12)


def test_lqr_closed_loop_with_external_input_is_python_controls_convention(link):
    d = lqr(link, Q=Q_LINK, R=1.0)
    cl = d.closed_loop()
    assert cl.inputs == ("Vm_ext",)
    np.testing.assert_array_equal(cl.B, link.B)
    np.testing.assert_allclose(cl.A, link.A - link.B @ d.K, rtol=0, atol=1e-12)


def test_place_closed_loop_poles_are_the_desired_ones():
    m = rotary_flexible_joint.linear_model(rotary_flexible_joint_nominal())
    d = place(m, poles=[-12 + 16j, -12 - 16j, -30, -40])
    cl = d.to_control(reference_states=("theta",))
    np.testing.assert_allclose(np.sort_complex(control.poles(cl)),
                               np.sort_complex(d.desired_poles), rtol=1e-8)
    assert np.ravel(control.dcgain(cl))[0] == pytest.approx(1.0, abs=1e-9)


def test_lqi_closed_loop_tracks_with_zero_error_and_has_the_designs_poles():
    m = linear_flexible_joint.linear_model(linear_flexible_joint_nominal())
    d = lqi(m, Q=np.diag([1e4, 1e6, 0.0, 1e3, 1e8]), R=0.5)
    for ref in (None, ("x_c", "x_2")):
        cl = d.to_control(reference_states=ref)
        np.testing.assert_allclose(np.sort_complex(control.poles(cl)),
                                   np.sort_complex(d.closed_loop_poles), rtol=1e-7)
        dc = np.ravel(control.dcgain(cl))
        assert dc[cl.output_labels.index("x_2")] == pytest.approx(1.0, abs=1e-9)


def test_closed_loop_checks_its_inputs(link):
    d = lqr(link, Q=Q_LINK, R=1.0)
    with pytest.raises(DesignError, match=r"^reference_states must name states of the model "
                       r"\(theta, alpha, theta_dot, alpha_dot\); got phi$"):
        d.closed_loop(reference_states=("phi",))
    with pytest.raises(DesignError, match=r"^K must be 1x4 \(inputs x states\); got shape "
                       r"\(1, 3\)$"):
        link.closed_loop([1, 2, 3])
