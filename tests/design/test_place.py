import numpy as np
import pytest
import scipy.signal

from flexlab.design.place import desired_poles, dominant_poles, place
from flexlab.errors import DesignError
from flexlab.linear import LinearModel
from flexlab.params.rotflex import rotary_flexible_joint_nominal
from flexlab.plants.rotary_flexible_joint import linear_model


def _companion_example():
    # workbook 001 eqs. 3.6-3.9: A and B already in companion form (the OCR lost the signs
    # of A's last row; [3, -1, -5] is the one that gives the printed gain K = [9, 10, 1])
    return LinearModel([[0, 1, 0], [0, 0, 1], [3, -1, -5]], [[0], [0], [1]], [[1, 0, 0]],
                       [[0]], ("x1", "x2", "x3"), ("u",), ("y",))


def test_workbook_companion_example_gives_9_10_1():
    r = place(_companion_example(), poles=[-1, -2, -3])
    np.testing.assert_allclose(r.gain, [9.0, 10.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(r.characteristic_polynomial, [1, 6, 11, 6])
    np.testing.assert_allclose(r.open_loop_polynomial, [1, 5, 1, -3])
    np.testing.assert_allclose(r.W, np.eye(3), atol=1e-12)  # already in companion form
    np.testing.assert_allclose(r.Kc.ravel(), [9, 10, 1], atol=1e-9)
    np.testing.assert_allclose(np.sort(r.closed_loop_poles.real), [-3, -2, -1], atol=1e-9)


def test_joint_design_matches_scipy_and_places_the_poles():
    model = linear_model(rotary_flexible_joint_nominal().replace(Ks=1.05))
    poles = desired_poles(zeta=0.6, wn=20.0, extra=[-30, -40])
    r = place(model, poles=poles)
    ref = scipy.signal.place_poles(model.A, model.B, poles).gain_matrix
    np.testing.assert_allclose(r.K, ref, rtol=1e-6)
    assert r.reference_relative_difference < 1e-6
    np.testing.assert_allclose(np.sort_complex(r.closed_loop_poles), np.sort_complex(poles),
                               rtol=1e-8)
    # workbook 001 sec. 3.2.3: W = T Tc^-1, then W^-1 A W = A_bar and W^-1 B = B_bar;
    # sec. 3.2.4 step 3: K = Kc W^-1
    Winv = np.linalg.inv(r.W)
    np.testing.assert_allclose(Winv @ model.A @ r.W, r.A_companion, atol=1e-6)
    np.testing.assert_allclose(Winv @ model.B, r.B_companion, atol=1e-9)
    np.testing.assert_allclose(r.W @ r.Tc, r.T, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(r.Tc_inv @ r.Tc, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(r.W_inv, Winv, rtol=1e-9)
    np.testing.assert_allclose(np.atleast_2d(r.Kc) @ Winv, r.K, rtol=1e-9)
    # the companion gain alone places the poles of the companion system
    companion_poles = np.linalg.eigvals(r.A_companion - r.B_companion @ np.atleast_2d(r.Kc))
    np.testing.assert_allclose(np.sort_complex(companion_poles), np.sort_complex(poles),
                               rtol=1e-6)
    d = r.to_dict()
    assert set(d) >= {"K", "closed_loop_poles", "T", "Tc", "Tc_inv", "W", "W_inv", "Kc",
                      "desired_poles"}
    np.testing.assert_allclose(d["W"], r.T @ np.linalg.inv(r.Tc))


def test_companion_transformation_by_hand_for_a_two_state_model():
    # A = [[0, 1], [-2, -3]] has det(sI - A) = s^2 + 3 s + 2; with B = [1, 1]': T = [[1, 1],
    # [1, -5]], Tc = [[0, 1], [1, -3]], Tc^-1 = [[3, 1], [1, 0]], W = T Tc^-1 = [[4, 1],
    # [-2, 1]]; for poles -4, -5 (s^2 + 9 s + 20): Kc = [18, 6], K = Kc W^-1 = [5, 1]
    m = LinearModel([[0, 1], [-2, -3]], [[1], [1]], [[1, 0]], [[0]], ("a", "b"), ("u",), ("y",))
    r = place(m, poles=[-4, -5])
    np.testing.assert_allclose(r.T, [[1, 1], [1, -5]], atol=1e-12)
    np.testing.assert_allclose(r.Tc, [[0, 1], [1, -3]], atol=1e-12)
    np.testing.assert_allclose(r.Tc_inv, [[3, 1], [1, 0]], atol=1e-12)
    np.testing.assert_allclose(r.W, [[4, 1], [-2, 1]], atol=1e-12)
    np.testing.assert_allclose(r.Kc.ravel(), [18, 6], atol=1e-12)
    np.testing.assert_allclose(r.gain, [5, 1], atol=1e-12)


def test_dominant_poles_of_the_specification():
    assert dominant_poles(zeta=0.6, wn=20) == (complex(-12, 16), complex(-12, -16))
    poly = np.real(np.poly(desired_poles(zeta=0.6, wn=20, extra=[-30, -40])))
    np.testing.assert_allclose(poly, [1, 94, 3280, 56800, 480000])  # (s^2+24s+400)(s+30)(s+40)
    with pytest.raises(DesignError, match="damping ratio must lie in"):
        dominant_poles(zeta=1.2, wn=20)


def test_bad_pole_sets_are_refused_with_reasons():
    model = linear_model(rotary_flexible_joint_nominal())
    with pytest.raises(DesignError, match="complex pole -12\\+16j has no conjugate"):
        place(model, poles=[-12 + 16j, -30, -40, -50])
    with pytest.raises(DesignError, match="pole -30 is repeated 2 times but the model has 1"):
        place(model, poles=[-30, -30, -40, -50])
    with pytest.raises(DesignError, match="give 4 poles; got 3"):
        place(model, poles=[-1, -2, -3])


def test_uncontrollable_model_is_refused():
    m = LinearModel([[-1, 0], [0, -2]], [[1], [0]], [[1, 0]], [[0]], ("a", "b"), ("u",), ("y",))
    with pytest.raises(DesignError, match="not controllable"):
        place(m, poles=[-3, -4])


@pytest.mark.parametrize("poles, message", [
    ([1, 2, -3, -4], "pole 1 is in the right half-plane: the closed loop would not be stable; "
     "give every pole a negative real part (e.g. -30)"),
    ([0.5 + 3j, 0.5 - 3j, -3, -4], "pole 0.5+3j is in the right half-plane"),
    ([0, -2, -3, -4], "pole 0 is on the imaginary axis"),
    ([-1e7, -2, -3, -4], "pole -1e+07 is beyond 1e+06 rad/s from the origin"),
])
def test_poles_that_cannot_make_a_stable_lab_loop_are_refused(poles, message):
    model = linear_model(rotary_flexible_joint_nominal())
    with pytest.raises(DesignError) as exc:
        place(model, poles=poles)
    assert str(exc.value).startswith(message)
