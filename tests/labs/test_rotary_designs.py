import numpy as np
import pytest

from flexlab.design.lqr import lqr
from flexlab.labs import rotary_designs as rd
from flexlab.labs import rotary_flexible_joint as joint
from flexlab.labs import rotary_flexible_link as link
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.signals import sample_times
from flexlab.tracking import run_tracking


def link_model(ks=1.2):
    return link.linear_model(link.nominal_parameters().replace(Ks=ks))


def test_kalman_state_feedback_on_its_own_model_is_exact_state_feedback():
    # separation: noise-free readings of the estimator's own model, estimate started at the
    # true (rest) state -> the loop is u = K (x_d - x) on the true state, sample for sample
    model = link_model()
    gain = lqr(model, Q=np.diag(rd.LINK_SIM_Q), R=rd.LINK_R).gain
    setup = link.LabConfig(tracking_duration_s=3.1).tracking_setup()
    ctrl = link.controller(gain, setup.setpoint_samples(1e-3), sample_time_s=1e-3,
                           estimator="kalman", model=model)
    stage = run_tracking("simulation", LinearModelRig(model, lab="x", sample_time_s=1e-3), ctrl,
                         setup)
    d = model.discretize(1e-3)
    ref = setup.setpoint(sample_times(3.1, 1e-3))
    x = np.zeros(4)
    theta = []
    for r in ref:
        theta.append(x[0])
        u = float(gain @ (np.array([r, 0, 0, 0]) - x))
        x = d.A @ x + d.B[:, 0] * min(max(u, -10), 10)
    np.testing.assert_allclose(stage.run["theta"], theta, atol=1e-10)
    out = stage.to_dict()
    assert out["settling_band_rule"] == "level"
    assert out["setpoint_measured_slew_deg_s"] == pytest.approx(3000.0, rel=1e-9)
    # the step-size band (+-1.2 deg) is twice the level band: it settles no later
    assert out["settling_time_step_band_s"] <= out["settling_time_s"]
    assert out["controller"]["velocity_estimate"].startswith("model-based")


def test_spec_set_003_step_puts_k1_times_30_deg_on_the_motor_at_once():
    model = link_model(1.1)
    gain = lqr(model, Q=np.diag([100.0, 100.0, 1.0, 4.0]), R=1.0).gain  # a Bryson-like design
    out = rd.check_spec_set_003(model, gain, make_controller=lambda g, sp: link.controller(
        g, sp, sample_time_s=1e-3, estimator="kalman", model=model))
    # u(0) = K1 (30 deg - 0): the largest demand of the step response
    assert out["metrics"]["max_abs_voltage_V"] == pytest.approx(gain[0] * np.pi / 6, rel=1e-9)
    assert out["settings"]["step_deg"] == 30.0 and out["settings"]["duration_s"] == 10.0
    assert out["run"].time[-1] == pytest.approx(9.999)
    assert set(out["specs"]) == {"settling_time_s", "overshoot_percent",
                                 "max_abs_deflection_deg", "max_abs_voltage_V"}


def test_lab_defaults_are_the_workbook_settings_and_the_documented_designs():
    lc, jc = link.LabConfig(), joint.LabConfig()
    for cfg, amplitude, band in ((lc, 30.0, 0.02), (jc, 20.0, 0.04)):
        assert cfg.slew_per_s == 100.0 and cfg.rate_limit_deg_s is None
        assert cfg.band_rule == "level" and cfg.settling_band == band
        assert cfg.tracking_duration_s == 10.0 and cfg.amplitude_deg == amplitude
        assert cfg.estimator == "kalman"
        assert np.degrees(cfg.tracking_setup().setpoint.output_rate_per_s) == \
            pytest.approx(100 * amplitude)
    assert (jc.zeta, jc.wn, jc.extra_poles) == (rd.JOINT_ZETA, rd.JOINT_WN,
                                                rd.JOINT_EXTRA_POLES)
    # 0.1.0's rate limit stays reachable as a named option
    old = link.LabConfig(rate_limit_deg_s=286.5).tracking_setup().setpoint
    assert old.slew_per_s is None and np.degrees(old.rate_limit_per_s) == pytest.approx(286.5)


def test_bad_lab_options_are_refused_before_any_experiment():
    from flexlab.errors import DesignError

    with pytest.raises(DesignError,
                       match="unknown estimator 'ekf'; choose 'kalman', 'filtered-derivative'$"):
        link.check_config(link.LabConfig(estimator="ekf"))
    with pytest.raises(DesignError, match="unknown band rule 'final'"):
        link.check_config(link.LabConfig(band_rule="final"))
    with pytest.raises(DesignError, match="unknown estimator 'ekf'; choose 'kalman', "
                                          "'high-gain-observer', 'filtered-derivative'"):
        joint.check_config(joint.LabConfig(estimator="ekf"))
