"""Tests of the virtual Rotary Flexible Link rig (digital twin)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexlab.plants import beam
from flexlab.rigs.base import Rig
from flexlab.rigs.virtual_link import TwinParameters, VirtualFlexibleLinkRig

DT = 1e-3
QUANTUM = 2 * math.pi / 4096


def run(rig, n, voltage=0.0):
    """Step the rig ``n`` samples with a constant (or callable of time) voltage."""
    out = np.empty((n, 2))
    for k in range(n):
        y = rig.read()
        out[k] = y["theta"], y["alpha"]
        rig.write(voltage(k * rig.sample_time_s) if callable(voltage) else voltage)
        rig.wait()
    return out


def chirp(t):
    return 2.0 * math.sin(2 * math.pi * (0.5 + 2.0 * t) * t)


def free_oscillation_frequency(alpha, t, start):
    """Mean frequency (rad/s) from interpolated upward zero crossings after ``start``."""
    sel = t >= start
    a, tt = alpha[sel] - np.mean(alpha[sel]), t[sel]
    i = np.nonzero((a[:-1] < 0) & (a[1:] >= 0))[0]
    tz = tt[i] - a[i] * (tt[i + 1] - tt[i]) / (a[i + 1] - a[i])
    return 2 * math.pi * (len(tz) - 1) / (tz[-1] - tz[0])


def test_implements_the_rig_protocol():
    rig = VirtualFlexibleLinkRig()
    assert isinstance(rig, Rig)
    assert rig.lab == "rotary-flexible-link"
    assert rig.sensor_names == ("theta", "alpha")
    assert rig.max_voltage_V == 10.0
    assert set(rig.read()) == {"theta", "alpha"}
    with pytest.raises(TypeError):
        VirtualFlexibleLinkRig(sed=1)
    with pytest.raises(TypeError):
        VirtualFlexibleLinkRig(1)
    with pytest.raises(ValueError, match="n_modes"):
        VirtualFlexibleLinkRig(n_modes=1)
    with pytest.raises(ValueError, match="sample_time_s"):
        VirtualFlexibleLinkRig(sample_time_s=0.0)


def test_same_seed_gives_identical_readings():
    runs = []
    for _ in range(2):
        rig = VirtualFlexibleLinkRig(seed=7)
        rig.prepare("open_loop")
        runs.append(run(rig, 1500, chirp))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = VirtualFlexibleLinkRig(seed=8)
    other.prepare("open_loop")
    assert not np.array_equal(runs[0], run(other, 1500, chirp))


def test_parameter_draws():
    draws = [TwinParameters.draw(s) for s in range(300)]
    ks = np.array([p.Ks for p in draws])
    assert len(set(ks)) == 300
    assert np.all((ks >= 0.96) & (ks <= 1.44))
    assert ks.min() < 1.0 and ks.max() > 1.4  # the whole +/-20 % range is used
    assert TwinParameters.draw(5) == TwinParameters.draw(5)
    # More modes only add damping ratios; the other values do not move.
    assert TwinParameters.draw(5, n_modes=6).Ks == TwinParameters.draw(5).Ks
    for p in draws:
        assert 0.011 <= p.Beq <= 0.017
        assert 0.01 <= p.zeta[0] <= 0.03 and all(0.01 <= z <= 0.04 for z in p.zeta[1:])
        assert abs(p.Jeq / 2.08e-3 - 1) <= 0.05
        assert abs(p.Rm / 2.6 - 1) <= 0.04 and abs(p.kt / 7.68e-3 - 1) <= 0.04
        assert 0.01 <= p.coulomb_torque <= 0.025
        assert abs(p.gauge_gain - 1) <= 0.03
        assert 0.1 <= abs(math.degrees(p.gauge_offset)) <= 0.4
        # Definition of the true Ks: first clamped mode with Jl = ml Ll^2 / 3.
        assert p.Jl * p.omega[0] ** 2 == pytest.approx(p.Ks, rel=1e-12)
        assert p.Bl == pytest.approx(2 * p.zeta[0] * p.omega[0] * p.Jl)


def test_provenance_records_the_truth():
    rig = VirtualFlexibleLinkRig(seed=3)
    prov = rig.provenance()
    assert prov["kind"] == "virtual" and prov["seed"] == 3 and prov["n_modes"] == 3
    assert prov["sample_time_s"] == DT
    tp = prov["true_parameters"]
    assert tp["Ks"] == rig.true_parameters.Ks and tp["seed"] == 3
    for key in ("omega_1_rad_s", "omega_2_rad_s", "omega_3_rad_s", "EI_effective",
                "zeta_1", "zeta_2", "zeta_3", "Beq", "Jeq", "Rm", "kt", "km",
                "coulomb_torque", "gauge_gain", "gauge_offset", "Bl"):
        assert math.isfinite(tp[key]), key
    assert tp["omega_2_rad_s"] / tp["omega_1_rad_s"] == pytest.approx(6.267, abs=1e-3)
    assert tp["EI_effective"] == pytest.approx(3 * tp["Ks"] * tp["Ll"] / 1.8751041**4,
                                               rel=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_clamped_free_oscillation_gives_the_true_stiffness(seed):
    rig = VirtualFlexibleLinkRig(seed=seed, noise=False)
    rig.prepare("free_oscillation")
    data = run(rig, 6000, voltage=5.0)  # the hub is held: the voltage does nothing
    assert np.all(data[:, 0] == 0.0)
    t = np.arange(6000) * DT
    omega = free_oscillation_frequency(data[:, 1], t, start=1.5)
    tp = rig.true_parameters
    assert omega == pytest.approx(math.sqrt(tp.Ks / tp.Jl), rel=0.01)
    assert tp.Jl * omega**2 == pytest.approx(tp.Ks, rel=0.02)


def test_free_oscillation_hold_and_release():
    rig = VirtualFlexibleLinkRig(seed=4, noise=False)
    rig.prepare("free_oscillation", release_time_s=0.8, tip_deflection_deg=8.0)
    tp = rig.true_parameters
    assert abs(rig.read()["alpha"] - tp.gauge_offset) < 1e-4  # starts straight
    run(rig, 400)
    state = rig.true_state()
    assert math.degrees(state["alpha_tip"]) == pytest.approx(8.0, rel=1e-9)  # held bent
    assert np.all(state["modal_velocities"] == 0.0)
    assert state["deflection"](tp.Ll) == pytest.approx(tp.Ll * math.radians(8.0))
    run(rig, 400)
    assert rig.time_s == pytest.approx(0.8)
    assert math.degrees(rig.true_state()["alpha_tip"]) == pytest.approx(8.0, rel=1e-9)
    run(rig, 30)  # released: it swings back
    assert math.degrees(rig.true_state()["alpha_tip"]) < 7.0
    assert rig.provenance()["free_oscillation"]["release_time_s"] == pytest.approx(0.8)


def test_free_oscillation_options_are_checked():
    rig = VirtualFlexibleLinkRig()
    with pytest.raises(ValueError, match="closed_loop, open_loop, free_oscillation"):
        rig.prepare("step")
    with pytest.raises(ValueError, match="valid options: release_time_s"):
        rig.prepare("free_oscillation", amplitude=3)
    with pytest.raises(ValueError, match="valid options: none"):
        rig.prepare("closed_loop", location="tip")
    with pytest.raises(ValueError, match="tip, middle, base"):
        rig.prepare("free_oscillation", location="end")
    with pytest.raises(ValueError, match="ramp_time_s"):
        rig.prepare("free_oscillation", release_time_s=0.2, ramp_time_s=0.3)


def spectrum(alpha):
    a = (alpha - alpha.mean()) * np.hanning(alpha.size)
    n = 8 * alpha.size  # zero padding: finer frequency grid for the peak position
    return np.fft.rfftfreq(n, DT), np.abs(np.fft.rfft(a, n))


def test_base_perturbation_shows_the_second_mode():
    rig = VirtualFlexibleLinkRig(seed=5)
    tp = rig.true_parameters
    f1, f2 = (w / (2 * math.pi) for w in tp.omega[:2])
    ratios = {}
    for location in ("tip", "base"):
        rig.prepare("free_oscillation", location=location, release_time_s=0.5)
        alpha = run(rig, 2000)[500:, 1]
        f, mag = spectrum(alpha)
        band2 = (f > 0.8 * f2) & (f < 1.2 * f2)
        k2 = np.argmax(np.where(band2, mag, 0.0))
        k1 = np.argmax(np.where((f > 0.5 * f1) & (f < 1.5 * f1), mag, 0.0))
        floor = np.median(mag[(f > 1.3 * f2) & (f < 0.8 * tp.omega[2] / (2 * math.pi))])
        assert f[k2] == pytest.approx(f2, rel=0.03), location
        assert mag[k2] > 30 * floor, location  # well above the gauge noise
        ratios[location] = mag[k2] / mag[k1]
    assert ratios["base"] > 3 * ratios["tip"]


def test_gauge_weights_higher_modes_by_their_root_strain():
    rig = VirtualFlexibleLinkRig(seed=0)
    b = beam.clamped_free_roots(3)
    for i in range(3):
        eta = np.zeros(3)
        eta[i] = 1e-3
        rig.set_state(modal_coordinates=eta)
        s = rig.true_state()
        expected = (b[i] / b[0]) ** 2 * (-1) ** i  # strain ratio times tip-sign ratio
        assert s["alpha_gauge_ideal"] / s["alpha_tip"] == pytest.approx(expected, rel=1e-9)


def test_gauge_noise_offset_and_quantization():
    rig = VirtualFlexibleLinkRig(seed=11)
    rig.prepare("closed_loop")
    alpha = run(rig, 4000)[:, 1]
    tp = rig.true_parameters
    assert np.mean(alpha) == pytest.approx(tp.gauge_offset, abs=2e-5)
    assert math.degrees(np.std(alpha)) == pytest.approx(0.007 * 0.0606 * 180 / math.pi,
                                                        rel=0.08)
    lsb = 20.0 / 2**16 * 0.0606
    codes = alpha / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    quiet = VirtualFlexibleLinkRig(seed=11, noise=False)
    assert np.ptp(run(quiet, 100)[:, 1]) == 0.0


def test_encoder_quantization():
    rig = VirtualFlexibleLinkRig(seed=2)
    rig.prepare("open_loop")
    theta = run(rig, 2000, voltage=1.0)[:, 0]
    assert theta[0] == 0.0
    counts = theta / QUANTUM
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    steps = np.diff(theta)
    assert np.min(steps[steps > 0]) == pytest.approx(QUANTUM, rel=1e-12)
    truth = rig.true_state()["theta"]
    assert abs(rig.read()["theta"] - truth) <= QUANTUM


def test_saturation():
    rig = VirtualFlexibleLinkRig()
    rig.write(24.0)
    assert rig.voltage_V == 10.0 and rig.commanded_voltage_V == 24.0
    rig.write(-12.5)
    assert rig.voltage_V == -10.0
    # 24 V and 10 V give the same motion.
    a, b = VirtualFlexibleLinkRig(seed=1), VirtualFlexibleLinkRig(seed=1)
    np.testing.assert_array_equal(run(a, 300, 24.0), run(b, 300, 10.0))


def test_positive_voltage_turns_ccw_and_the_link_lags():
    rig = VirtualFlexibleLinkRig(seed=6)
    rig.prepare("open_loop")
    data = run(rig, 1000, voltage=3.0)
    theta, alpha = data[:, 0], data[:, 1] - data[0, 1]
    assert theta[-1] > 1.0 and np.all(np.diff(theta) >= 0)
    first = np.nonzero(np.abs(alpha) > math.radians(0.5))[0][0]
    assert alpha[first] < 0 and first < 50
    assert np.min(alpha) < math.radians(-3)


def test_friction_dead_band():
    # Below Tc / (torque per volt) the hub does not move beyond creep.
    rig = VirtualFlexibleLinkRig(seed=9)
    tp = rig.true_parameters
    gain = tp.eta_g * tp.Kg * tp.eta_m * tp.kt / tp.Rm
    theta = run(rig, 2000, voltage=0.3 * tp.coulomb_torque / gain)[:, 0]
    assert abs(theta[-1]) < math.radians(0.5)
    rig.prepare("open_loop")
    assert run(rig, 2000, voltage=3 * tp.coulomb_torque / gain)[-1, 0] > math.radians(10)


def test_integration_matches_a_fine_reference():
    rig = VirtualFlexibleLinkRig(seed=3, noise=False)
    rig.prepare("open_loop")
    m = rig.linear_matrices()
    tp = rig.true_parameters

    def rhs(t, x, v):
        friction = tp.coulomb_torque * math.tanh(x[4] / tp.coulomb_velocity)
        return m["A"] @ x + m["B_voltage"] * v - m["B_torque"] * friction

    x = np.zeros(8)
    for k in range(400):
        v = chirp(k * DT) * 2
        rig.write(v)
        rig.wait()
        x = solve_ivp(rhs, (0, DT), x, args=(v,), rtol=1e-10, atol=1e-12).y[:, -1]
    s = rig.true_state()
    # First-order friction hold per 125 us substep: errors ~1e-4 of the motion, far
    # below one encoder count (1.5e-3 rad).
    assert abs(x[4]) > 1.0
    assert s["theta"] == pytest.approx(x[0], abs=1e-5)
    assert s["theta_dot"] == pytest.approx(x[4], abs=3e-4)
    np.testing.assert_allclose(s["modal_coordinates"], x[1:4], atol=1.5e-6)


def test_motor_off_after_an_exception():
    rig = VirtualFlexibleLinkRig()
    with pytest.raises(RuntimeError), rig as r:
        assert r is rig and rig.voltage_V == 0.0
        r.write(5.0)
        assert rig.voltage_V == 5.0
        raise RuntimeError("controller crashed")
    assert rig.voltage_V == 0.0
    with pytest.raises(KeyboardInterrupt), rig:
        rig.write(-7.0)
        raise KeyboardInterrupt
    assert rig.voltage_V == 0.0


def test_non_finite_state_gives_nan_readings():
    rig = VirtualFlexibleLinkRig()
    rig.set_state(theta_dot=float("inf"))
    rig.wait()
    y = rig.read()
    assert math.isnan(y["theta"]) and math.isnan(y["alpha"])
    rig.wait()  # keeps stepping without raising
    assert math.isnan(rig.read()["alpha"])
    rig.prepare("closed_loop")
    assert rig.read()["theta"] == 0.0
    rig.write(float("nan"))
    rig.wait()
    assert math.isnan(rig.read()["theta"])


@pytest.mark.parametrize("n_modes", [2, 5])
def test_other_mode_counts(n_modes):
    rig = VirtualFlexibleLinkRig(seed=1, n_modes=n_modes, noise=False)
    assert rig.true_parameters.Ks == TwinParameters.draw(1).Ks
    rig.prepare("free_oscillation")
    data = run(rig, 5000)
    tp = rig.true_parameters
    omega = free_oscillation_frequency(data[:, 1], np.arange(5000) * DT, start=1.5)
    assert omega == pytest.approx(math.sqrt(tp.Ks / tp.Jl), rel=0.01)
    assert len(rig.provenance()["true_parameters"]) > 0
    assert f"omega_{n_modes}_rad_s" in rig.provenance()["true_parameters"]


def test_a_proportional_loop_runs_ten_seconds_and_stops_short_of_its_target():
    # u = 2 (0.5 - theta): the servo climbs towards 0.5 rad from below and sticks where the
    # load gear's Coulomb friction balances the shrinking voltage, short of the target
    for seed in (0, 2):
        rig = VirtualFlexibleLinkRig(seed=seed)
        rig.prepare("closed_loop")
        for _ in range(10_000):
            y = rig.read()
            rig.write(-2.0 * y["theta"] + 1.0)
            rig.wait()
        assert rig.time_s == pytest.approx(10.0, abs=1e-9)
        counts = y["theta"] / (2 * np.pi / 4096)
        assert counts == pytest.approx(round(counts), abs=1e-9)  # an encoder reading
        assert 0.45 < y["theta"] < 0.5


def test_gauge_mode_weights_give_the_ideal_reading():
    rig = VirtualFlexibleLinkRig(seed=2)
    rig.prepare("open_loop")
    eta = np.array([1e-3, -2e-4, 5e-5])
    rig.set_state(modal_coordinates=eta)
    w = rig.gauge_mode_weights()
    assert float(w @ eta) == pytest.approx(rig.true_state()["alpha_gauge_ideal"], rel=1e-12)
    # root curvature ratio (beta_2 / beta_1)^2 = 6.27: mode 2 weighs 6.27 times mode 1
    assert w[1] / w[0] == pytest.approx((4.694091 / 1.875104) ** 2, rel=1e-5)
