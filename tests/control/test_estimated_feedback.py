import numpy as np
import pytest

from flexlab.control.estimated_feedback import EstimatedStateFeedback
from flexlab.control.kalman import KalmanEstimator
from flexlab.control.linear_form import execute_form
from flexlab.design.estimator import encoder_noise_rad, gauge_noise_rad, kalman_filter
from flexlab.params import rotary_flexible_link_nominal
from flexlab.plants.rotary_flexible_link import linear_model

DT = 1e-3


def design(model=None):
    model = model or linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))
    return kalman_filter(model, sample_time_s=DT,
                         measurement_noise=[encoder_noise_rad(), gauge_noise_rad()],
                         input_noise=1.0)


def test_estimate_converges_to_the_true_state_of_its_model():
    model = linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))
    disc = model.discretize(DT)
    est = KalmanEstimator(design(model))
    rng = np.random.default_rng(3)
    x = np.array([0.1, 0.02, 1.0, -2.0])  # moving: the estimate starts at rest
    u_prev = 0.0
    errors = []
    for k in range(8000):  # the slowest error mode decays at about 5.7 rad/s
        xh = est.update(model.C @ x, u_prev)
        errors.append(np.abs(xh - x).max() / max(1.0, np.abs(x).max()))
        u = float(np.sin(0.01 * k) * 3 + rng.normal())
        x = disc.A @ x + disc.B[:, 0] * u
        u_prev = u
    # noise-free readings of the estimator's own model: the initial velocity error decays
    assert errors[0] == pytest.approx(1.0)  # |alpha_dot| error 2 rad/s over |x| = 2
    assert max(errors[-500:]) < 1e-11


def test_linear_form_reproduces_step():
    rng = np.random.default_rng(7)
    n = 1500
    setpoint = np.repeat([0.3, -0.5, 0.5], n // 3)
    for partial in (False, True):
        c = EstimatedStateFeedback([30.0, -60.0, 4.0, 1.5], estimator=KalmanEstimator(design()),
                                   positions=("theta", "alpha"), setpoint=setpoint,
                                   partial=partial, zero_at_start=("alpha",))
        c.reset()
        readings = np.column_stack([np.cumsum(rng.normal(0, 0.01, n)),
                                    0.004 + rng.normal(0, 0.02, n)])
        rec = {"voltage_demand": [], "setpoint": [], "theta_dot": [], "alpha_dot": [],
               "theta_estimate": [], "alpha_estimate": []}
        for k in range(n):
            u, sig = c.step(k, {"theta": readings[k, 0], "alpha": readings[k, 1]})
            rec_order = list(sig)  # the form lists its signals in step()'s order
            for name in rec:
                rec[name].append(sig[name])
        demand = np.array(rec["voltage_demand"])
        assert np.abs(demand).max() > 10  # the clip is exercised
        form = c.linear_form(n)
        out = execute_form(form, {"theta": readings[:, 0], "alpha": readings[:, 1]},
                           max_voltage_V=10.0)
        np.testing.assert_allclose(out.demand, demand, rtol=0, atol=1e-11)
        np.testing.assert_allclose(out.applied, np.clip(demand, -10, 10), rtol=0, atol=1e-11)
        for name, values in rec.items():
            np.testing.assert_allclose(out.signals[name], values, rtol=0, atol=1e-11,
                                       err_msg=name)
        assert list(out.signals) == list(rec_order)
        assert out.zeros == {"alpha": readings[0, 1]}
        assert form.zero_at_start == (False, True)
        assert form.description["type"].startswith("partial" if partial else "full")


def test_first_sample_uses_the_readings_and_the_law():
    c = EstimatedStateFeedback([10.0, -5.0, 1.0, 0.5], estimator=KalmanEstimator(design()),
                               positions=("theta", "alpha"), setpoint=[0.2],
                               zero_at_start=("alpha",))
    c.reset()
    u, sig = c.step(0, {"theta": 0.05, "alpha": 0.01})
    # alpha zeroed at its first reading, velocities start at 0: u = 10 (0.2 - 0.05)
    assert u == pytest.approx(1.5)
    assert sig["alpha_estimate"] == 0.0 and sig["theta_dot"] == 0.0
    assert c.describe()["zeroed_at_start"] == {"alpha": 0.01}
    assert "Kalman" in c.describe()["estimator"]["type"]


def test_bad_controller_options():
    est = KalmanEstimator(design())
    with pytest.raises(ValueError,
                       match=r"gain needs 4 entries for positions \('theta', 'alpha'\)"):
        EstimatedStateFeedback([1, 2, 3], estimator=est, positions=("theta", "alpha"),
                               setpoint=[0])
    with pytest.raises(ValueError, match="zero_at_start names unknown positions: beta"):
        EstimatedStateFeedback([1, 2, 3, 4], estimator=est, positions=("theta", "alpha"),
                               setpoint=[0], zero_at_start=("beta",))
    with pytest.raises(ValueError, match="the estimator has 4 states and 2 outputs"):
        EstimatedStateFeedback([1, 2], estimator=est, positions=("theta",), setpoint=[0])
    with pytest.raises(ValueError, match="n_samples must be a positive integer"):
        EstimatedStateFeedback([1, 2, 3, 4], estimator=est, positions=("theta", "alpha"),
                               setpoint=[0]).linear_form(0)


def test_a_compiled_run_records_the_zero_it_took_as_the_python_loop_does():
    """The compiled loop hands the zero it took back to the controller, so the run's
    provenance (and what is computed from it: the link's simulation from the measured
    initial state) is the Python loop's."""
    from flexlab.rigs.loop import run_experiment
    from flexlab.rigs.model_rig import LinearModelRig

    model = linear_model(rotary_flexible_link_nominal().replace(Ks=1.2))
    described = []
    for compiled in (True, False):
        rig = LinearModelRig(model, lab="rotary-flexible-link", sample_time_s=DT,
                             x0=[0.0, 0.004, 0.0, 0.0], compiled=compiled)
        c = EstimatedStateFeedback([10.0, -5.0, 1.0, 0.5], estimator=KalmanEstimator(design()),
                                   positions=("theta", "alpha"), setpoint=[0.2],
                                   zero_at_start=("alpha",))
        run = run_experiment(rig, c, duration_s=0.2)
        described.append(c.describe())
        assert c.describe()["zeroed_at_start"] == {"alpha": pytest.approx(run["alpha"][0])}
    assert described[0]["zeroed_at_start"] == described[1]["zeroed_at_start"]
