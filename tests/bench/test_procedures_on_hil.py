"""The workbooks' by-hand stages on the HIL rig, with the fake board and a simulated person."""

import io
import math
import signal

import numpy as np
import pytest

from flexlab.bench.calibration import calibrate_gauge, calibrate_load_cart_encoder
from flexlab.bench.mode_shape import mode_shape_stage
from flexlab.bench.procedures import (
    joint_sweep_stage,
    linear_disturbance_stage,
    linear_free_response_stage,
    link_free_oscillation_stage,
    run_stage,
)
from flexlab.bench.prompt import Prompter
from flexlab.control import OpenLoop
from flexlab.identify.free_oscillation import identify_free_oscillation
from flexlab.identify.repeated import identify_repeated
from flexlab.identify.spectrum import amplitude_spectrum
from flexlab.identify.sweep import identify_sweep
from flexlab.params import FLEXGAGE_BEAM
from flexlab.rigs.hil import HILRig, default_wiring
from flexlab.rigs.loop import ExperimentInterrupted
from flexlab.rigs.sink import read_stream
from flexlab.signals import Chirp, sample_times


def hil(fake, lab, seed=1, **bench):
    b = fake.install(lab=lab, seed=seed, **bench)
    p = Prompter(yes=True, stdout=io.StringIO(), responders=[b.person])
    return b, p, HILRig(default_wiring(lab), host_clock=b.host_clock, prompter=p)


def test_link_free_oscillations_at_tip_middle_and_base(fake_quanser, tmp_path):
    bench, prompter, rig = hil(fake_quanser, "rotary-flexible-link", seed=4)
    runs = [link_free_oscillation_stage(rig, location=loc, prompter=prompter, out_dir=tmp_path)
            for loc in ("tip", "middle", "base")]
    assert [e for e in bench.plant.experiments] == [
        ("free_oscillation", {"location": loc}) for loc in ("tip", "middle", "base")]
    assert all(np.all(r["voltage"] == 0.0) for r in runs)
    assert bench.person.asked == ["link.free_oscillation"] * 3  # asked once per stage
    rep = identify_repeated([(r.time, r["alpha"]) for r in runs],
                            inertia=bench.plant.twin.true_parameters.Jl)
    assert rep.average.stiffness == pytest.approx(bench.plant.twin.true_parameters.Ks, rel=0.02)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"free_oscillation_{loc}.{ext}" for loc in ("tip", "middle", "base")
        for ext in ("csv", "mat"))  # the stream files were removed once these were written


def test_chirp_and_mode_shapes_from_the_measured_frequencies(fake_quanser, tmp_path):
    from flexlab.labs.link_vibration import dominant_peaks

    bench, prompter, rig = hil(fake_quanser, "rotary-flexible-link", seed=3)
    chirp = Chirp(amplitude=1.5, start_Hz=0.1, stop_Hz=24.1, duration_s=60.0)
    run = run_stage(rig, OpenLoop(chirp(sample_times(60.0, 1e-3))), stage="chirp",
                    duration_s=60.0, prompter=prompter, experiment="open_loop")
    peaks = dominant_peaks(amplitude_spectrum(run.time, run["alpha"]), count=2,
                           max_frequency_Hz=24.1)
    shapes = [mode_shape_stage(rig, mode=i + 1, frequency_rad_s=p.frequency_rad_s,
                               amplitude_V=a, duration_s=8.0, prompter=prompter,
                               out_dir=tmp_path)[0]
              for i, (p, a) in enumerate(zip(peaks, (1.0, 2.0), strict=True))]
    v = FLEXGAGE_BEAM.as_dict()
    for s, p in zip(shapes, peaks, strict=True):
        # eq. 1.26, omega = (bL)^2 sqrt(EI / (rho L^4)), solved for bL with rho L^4 = ml L^3
        expected = math.sqrt(p.frequency_rad_s / math.sqrt(v["E"] * v["I"] / (v["ml"] *
                                                                             v["Ll"] ** 3)))
        assert s.beta_l == pytest.approx(expected, rel=1e-12)
        assert s.response["alpha_dominant_Hz"] == pytest.approx(p.frequency_Hz, abs=0.34)
        assert s.response["alpha_amplitude_deg"] > 0.5
    assert shapes[0].nodes == () and len(shapes[1].nodes) == 1
    assert shapes[1].theory_nodes == (pytest.approx(0.7834, abs=1e-3),)
    # this unit's second mode (16.5 Hz) is below the catalogue beam's 21.9 Hz: a smaller
    # beta L, and the node of eq. 1.25 moves towards the tip (what the lab asks to explain)
    assert shapes[1].beta_l < shapes[1].theory_beta_l and shapes[1].nodes[0] > 0.8
    assert (tmp_path / "mode_shape_2.csv").exists()


def test_joint_sweep_identifies_the_spring(fake_quanser):
    from flexlab.labs.rotary_flexible_joint import LabConfig, SweepTracker

    bench, prompter, rig = hil(fake_quanser, "rotary-flexible-joint", seed=5)
    c = LabConfig()
    chirp = Chirp(amplitude=math.radians(c.sweep_amplitude_deg), start_Hz=c.sweep_start_Hz,
                  stop_Hz=c.sweep_stop_Hz, duration_s=c.sweep_duration_s)
    tracker = SweepTracker(chirp(sample_times(c.sweep_duration_s, 1e-3)),
                           kp=c.sweep_kp_V_per_rad, kd=c.sweep_kd_Vs_per_rad, sample_time_s=1e-3,
                           cutoff_rad_s=c.observer_cutoff_rad_s[0])
    run = joint_sweep_stage(rig, tracker, duration_s=c.sweep_duration_s, prompter=prompter)
    assert run.meta["stop_reason"] is None and bench.person.asked == ["joint.sweep"]
    tp = bench.plant.twin.true_parameters
    ident = identify_sweep(run.time, run["alpha"], inertia=tp.Jarm,
                           band_Hz=(0.5 * c.sweep_start_Hz, 1.5 * c.sweep_stop_Hz))
    assert ident.stiffness == pytest.approx(tp.Ks, rel=0.03)


def test_cart_free_response_and_push(fake_quanser, tmp_path):
    bench, prompter, rig = hil(fake_quanser, "linear-flexible-joint", seed=6)
    free = linear_free_response_stage(rig, compression_mm=25.0, prompter=prompter,
                                      out_dir=tmp_path)
    tp = bench.plant.twin.true_parameters
    ident = identify_free_oscillation(free.time, free["x_2"], inertia=tp.Mc2,
                                      kind="translational", name="x_2")
    assert ident.natural_frequency_rad_s == pytest.approx(math.sqrt(tp.Ks / tp.Mc2), rel=0.01)
    assert free.meta["rig"]["by_hand"] == {"initial_x2_m": -0.025}
    push = linear_disturbance_stage(rig, OpenLoop(np.zeros(3000)), stage="disturbance_lqr",
                                    duration_s=3.0, force_N=2.0, prompter=prompter,
                                    out_dir=tmp_path)
    assert bench.plant.experiments[-1] == ("closed_loop", {
        "disturbance_N": 2.0, "disturbance_start_s": 0.5, "disturbance_width_s": 0.2})
    assert np.max(np.abs(push["x_2"])) > 1e-3  # the finger moved the load cart
    assert bench.person.asked == ["linear.free_response", "linear.disturbance"]


def test_the_load_cart_encoder_from_a_ruler(fake_quanser):
    bench, prompter, rig = hil(fake_quanser, "linear-flexible-joint", seed=6,
                               plant={"encoder_steps": {"x_2": 20e-6}})
    cal, wiring = calibrate_load_cart_encoder(rig, prompter=prompter, distance_mm=100.0)
    # the person slid it 97 mm and read 97.0 on the ruler: 4850 counts of 20 um
    assert cal.distance_mm == 97.0 and cal.counts == 4850
    assert cal.m_per_count == pytest.approx(20e-6, rel=1e-9)
    assert wiring.encoder("x_2").m_per_count == cal.m_per_count
    assert cal.to_dict()["change_percent"] == pytest.approx(-12.08, abs=0.01)
    assert cal.ip02_distance_mm == pytest.approx(97.0, abs=0.03)  # the IP02 read the same move


def test_the_gauge_constant_from_a_ruler(fake_quanser):
    bench, prompter, rig = hil(fake_quanser, "rotary-flexible-link", seed=2)
    cal, wiring = calibrate_gauge(rig, prompter=prompter, tip_mm=30.0)
    gain = bench.plant.twin.true_parameters.gauge_gain
    L = FLEXGAGE_BEAM["Ll"]
    assert cal.rad_per_V == pytest.approx(math.atan(0.03 / L) / (0.03 / L) * 0.0606 / gain,
                                          rel=2e-3)
    assert wiring.gauge.rad_per_V == pytest.approx(cal.rad_per_V, rel=1e-3)


def test_a_stage_cut_by_sigterm_keeps_its_samples_and_leaves_zero_volts(fake_quanser, tmp_path):
    bench, prompter, rig = hil(fake_quanser, "rotary-flexible-link", seed=1, faults=[
        {"kind": "signal", "at_sample": 700, "signum": int(signal.SIGTERM)}])
    with pytest.raises(ExperimentInterrupted) as err:
        run_stage(rig, OpenLoop(np.full(2000, 0.5)), stage="validation_step", duration_s=2.0,
                  prompter=prompter, out_dir=tmp_path, experiment="open_loop")
    assert err.value.exit_code == 143 and bench.motor_writes[-1][2] == 0.0
    partial = tmp_path / "validation_step.partial.csv"
    stream = read_stream(tmp_path / "validation_step.stream.csv")
    assert partial.exists() and stream.time.size == 701 == err.value.run.time.size
    assert stream.meta["status"] == "interrupted"
