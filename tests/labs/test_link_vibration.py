import json

import numpy as np
import pytest

from flexlab.cli import main
from flexlab.identify.spectrum import amplitude_spectrum
from flexlab.labs import link_vibration as lv
from flexlab.params.catalog import FLEXGAGE_BEAM, rotary_flexible_link_nominal
from flexlab.plants import beam
from flexlab.rigs.virtual_link import VirtualFlexibleLinkRig


def test_roots_frequencies_and_nodes_from_the_catalog():
    th = lv.beam_theory(n_modes=3).to_dict()
    assert np.round(th["beta_L"], 4).tolist() == [1.8751, 4.6941, 7.8548]
    b = FLEXGAGE_BEAM
    scale = np.sqrt(b.E * b.I / (b.ml / b.Ll * b.Ll**4))
    np.testing.assert_allclose(th["natural_frequencies_rad_s"][:2],
                               np.array([1.875104, 4.694091]) ** 2 * scale, rtol=1e-6)
    assert th["natural_frequencies_Hz"][0] == pytest.approx(3.494, abs=1e-3)
    assert th["node_positions"][0] == []
    assert th["node_positions"][1] == pytest.approx([0.7834], abs=1e-4)
    assert th["node_positions"][2] == pytest.approx([0.5035, 0.8677], abs=1e-4)


def test_eq_1_25_agrees_with_the_library_shape():
    L = 0.419
    x = np.linspace(0, L, 101)
    for r in beam.clamped_free_roots(3):
        np.testing.assert_allclose(lv.lab_mode_shape(x, r, L), beam.mode_shape(x, r, L),
                                   atol=1e-9)


def test_amplitude_spectrum_scaling_on_a_known_sine():
    t = np.arange(60000) * 1e-3
    s = amplitude_spectrum(t, 0.3 * np.sin(2 * np.pi * 18.5 * t) + 0.1)
    k = int(np.argmax(s.values))
    assert s.frequency_Hz[k] == pytest.approx(18.5) and s.values[k] == pytest.approx(0.3)


def test_bad_beam_inputs():
    from flexlab.errors import ParameterError

    with pytest.raises(ParameterError, match="positive E"):
        lv.beam_theory({"E": -1, "I": 1e-12, "ml": 0.065, "Ll": 0.419})
    with pytest.raises(ParameterError, match="from 1 to 20"):
        lv.beam_theory(n_modes=0)


@pytest.fixture(scope="module")
def twin_runs():
    rig = VirtualFlexibleLinkRig(seed=0)
    rep, runs = lv.repeated_free_oscillation(rig, inertia=rotary_flexible_link_nominal().Jl)
    chirp = lv.chirp_experiment(rig, limit_rad=np.radians(25))
    shapes = [lv.mode_shape_experiment(rig, mode=i + 1, frequency_rad_s=p.frequency_rad_s,
                                       amplitude_V=lv.MODE_SINE_AMPLITUDES_V[i])
              for i, p in enumerate(chirp.peaks)]
    return rig, rep, runs, chirp, shapes


def test_perturbation_locations_excite_different_mode_content(twin_runs):
    _, _, runs, _, _ = twin_runs
    # the base push excites the second mode more: more high-frequency content on the gauge
    def hf_ratio(run):
        s = amplitude_spectrum(run.time, run["alpha"])
        return s.values[s.frequency_Hz > 10].sum() / s.values[s.frequency_Hz <= 10].sum()
    assert hf_ratio(runs["base"]) > 1.5 * hf_ratio(runs["tip"])


def test_averaged_identification_within_3_percent_of_the_twin(twin_runs):
    rig, rep, _, _, _ = twin_runs
    assert len(rep.records) == 3
    assert rep.average.stiffness == pytest.approx(rig.true_parameters.Ks, rel=0.03)
    assert rep.average.damping_ratio == pytest.approx(rig.true_parameters.zeta[0], rel=0.3)


def test_chirp_peaks_match_the_twins_true_modes(twin_runs):
    rig, _, _, chirp, _ = twin_runs
    assert chirp.run.meta.get("stop_reason") is None
    assert np.degrees(np.abs(chirp.run["alpha"]).max()) < 20
    truth = lv.twin_modes(rig)
    f1, f2 = (p.frequency_Hz for p in chirp.peaks)
    # like with like: the hub-free gauge response, not the clamped link
    assert f1 == pytest.approx(truth["gauge_response_peaks_Hz"][0], rel=0.05)
    assert f2 == pytest.approx(truth["gauge_response_peaks_Hz"][1], rel=0.01)
    assert f2 == pytest.approx(truth["hub_free_natural_Hz"][1], rel=0.01)
    assert abs(f1 / truth["clamped_Hz"][0] - 1) > 0.05  # the hub moves the first mode


def test_mode_shapes_on_the_twin(twin_runs):
    _, _, _, _, shapes = twin_runs
    s1, s2 = shapes
    assert s1.measured_nodes == () and s1.theory_nodes == ()
    assert len(s2.measured_nodes) == 1
    assert s2.measured_nodes[0] == pytest.approx(s2.theory_nodes[0], abs=0.1)
    # as seen from the bench, the second mode's node is the clamped one within 1 % of L
    assert s2.seen_nodes[0] == pytest.approx(s2.theory_nodes[0], abs=0.01)
    assert len(s1.seen_nodes) == 1 and s1.seen_nodes[0] < 0.2  # the hub-free pivot
    assert np.corrcoef(s1.measured, s1.theory)[0, 1] > 0.999
    assert np.corrcoef(s2.measured, s2.theory)[0, 1] > 0.95


def test_cli_beam_and_analyze_frequency(capsys, tmp_path):
    assert main(["beam", "--lab", "rotary-flexible-link", "--json", "--modes", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.round(out["beta_L"], 4).tolist() == [1.8751, 4.6941, 7.8548]
    assert out["node_positions"][1] == pytest.approx([0.7834], abs=1e-4)
    assert main(["beam", "--lab", "rotary-flexible-link", "--set", "Ll=0.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["inputs"]["Ll"] == 0.5
    assert main(["beam", "--lab", "rotary-flexible-link", "--set", "Ks=1"]) == 2
    assert "accepts" in capsys.readouterr().err
    assert main(["analyze", "frequency", "--lab", "rotary-flexible-link", "--gain",
                 "22.36,-19.51,2.259,0.5514", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["gain_margin_dB"] == "inf" and isinstance(out["phase_margin_deg"], float)
    assert out["phase_margin_deg"] == pytest.approx(out["check"]["phase_margin_deg"], abs=1e-6)
    assert main(["analyze", "frequency", "--lab", "rotary-flexible-link", "--gain", "1,2"]) == 2
    assert "needs 4 entries" in capsys.readouterr().err


def test_cli_lqr_with_bryson(capsys):
    args = ["design", "lqr", "--lab", "rotary-flexible-link", "--json", "--bryson",
            "theta=0.1,alpha=0.1,theta_dot=1,alpha_dot=0.5,voltage=1"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.diag(out["Q"]) == pytest.approx([100, 100, 1, 4])
    assert out["bryson"]["Q_positive_semidefinite"] and out["K"][0] == pytest.approx(10, rel=0.02)
    assert main([*args, "--q", "1,1,1,1", "--r", "1"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["design", "lqr", "--lab", "rotary-flexible-link", "--bryson", "theta=0"]) == 2
    assert "error" in capsys.readouterr().err


def test_cli_identify_several_records(capsys, tmp_path, twin_runs):
    _, rep, runs, _, _ = twin_runs
    paths = []
    for loc, run in runs.items():
        paths.append(str(run.to_csv(tmp_path / f"{loc}.csv")))
    assert main(["identify", "free-oscillation", *paths, "--lab", "rotary-flexible-link",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["records"]) == 3
    assert out["average"]["stiffness_Nm_per_rad"] == pytest.approx(rep.average.stiffness)
    assert main(["identify", "free-oscillation", paths[0], "--lab", "rotary-flexible-link",
                 "--json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert single["file"] == paths[0] and "records" not in single


def test_the_compiled_mode_shape_run_logs_the_python_twins_states():
    """The state log of a compiled sine run is the Python twin's, sample by sample."""
    shapes = []
    for compiled in (True, False):
        rig = VirtualFlexibleLinkRig(seed=3, compiled=compiled)
        shapes.append(lv.mode_shape_experiment(rig, mode=1, frequency_rad_s=20.0,
                                               amplitude_V=1.0, duration_s=2.0, fit_s=1.0))
        assert rig.true_state_log is None  # the log is switched off after the run
    fast, slow = shapes
    np.testing.assert_allclose(fast.run["alpha"], slow.run["alpha"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.measured, slow.measured, rtol=0, atol=1e-9)
    assert fast.measured_nodes == pytest.approx(slow.measured_nodes, abs=1e-9)
