"""flexlab.simulate: the lab's controller on its model, on the fastest exact path.

The references are built independently: the lab module's own controller functions run
by run_tracking on a LinearModelRig, as ``flexlab run`` simulates.
"""

import dataclasses
import re

import numpy as np
import pytest

import flexlab
import flexlab.simulation as simulation
from flexlab.design.place import desired_poles, place
from flexlab.errors import DesignError
from flexlab.labs import rotary_flexible_joint as joint
from flexlab.labs import rotary_flexible_link as link
from flexlab.labs.linear_flexible_joint import LinearFlexibleJointConfig, feedback
from flexlab.labs.registry import load_lab
from flexlab.rigs.loop import SafetyLimits
from flexlab.rigs.model_rig import LinearModelRig
from flexlab.tracking import run_tracking

DT = 1e-3


def _reference(lab_id, controller, setup=None, params=None):
    lab = load_lab(lab_id)
    params = params if params is not None else lab.nominal_parameters()
    setup = setup or lab.config_type().tracking_setup()
    rig = LinearModelRig(lab.linear_model(params), lab=lab_id, sample_time_s=DT)
    return run_tracking("simulation", rig, controller, setup)


def _same(a, b, tol=1e-9):
    assert a.run.names == b.run.names or set(a.run.names) == set(b.run.names)
    assert a.run.time.shape == b.run.time.shape
    for name in b.run.names:
        np.testing.assert_allclose(a.run[name], b.run[name], rtol=0, atol=tol, err_msg=name)
    for key, spec in b.specs.items():
        assert a.specs[key].value == pytest.approx(spec.value, rel=1e-9, abs=1e-12), key
    assert a.stop_reason == b.stop_reason


def test_the_link_runs_on_the_engine_and_matches_the_loop():
    lab = load_lab("rotary-flexible-link")
    setup = lab.config_type().tracking_setup()
    gain = lab.design_space().make(lab.nominal_parameters(), {"q1": 400, "q2": 700, "q3": 3,
                                                               "q4": 0.5}).gain
    ref = _reference(lab.id, link.feedback(gain, setup, sample_time_s=DT,
                                           derivative_cutoff_rad_s=link.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S))
    got = flexlab.simulate(lab, {"q1": 400, "q2": 700, "q3": 3, "q4": 0.5})
    assert got.run.meta["simulation_path"] == "compiled engine"
    assert ref.run.meta.get("simulation_path") is None
    _same(got, ref)
    assert got.run.meta["controller"] == ref.run.meta["controller"]


def test_a_run_a_safety_limit_stops_ends_at_the_same_sample_on_both_paths():
    lab = load_lab("rotary-flexible-link")
    setup = dataclasses.replace(lab.config_type().tracking_setup(),
                                limits=SafetyLimits({"alpha": np.radians(3.0)}))
    got = flexlab.simulate(lab, {"q1": 400, "q2": 700, "q3": 3, "q4": 0.5}, setup=setup)
    gain = lab.design_space().make(lab.nominal_parameters(), {"q1": 400, "q2": 700, "q3": 3,
                                                               "q4": 0.5}).gain
    ref = _reference(lab.id, link.feedback(gain, setup, sample_time_s=DT,
                                           derivative_cutoff_rad_s=link.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S),
                     setup)
    assert got.run.meta["simulation_path"] == "compiled engine"
    assert ref.stop_reason and ref.stop_reason.startswith("stopped at t = ")
    assert re.search(r"\|alpha\| = 3\.\d deg exceeded the 3\.0 deg limit; output set to 0 V$",
                     ref.stop_reason)
    _same(got, ref)
    assert not got.passed


COMPILED_LOOP = "experiment loop, compiled (linear controller form)"


@pytest.mark.parametrize("estimator, path", [("filtered-derivative", "compiled engine"),
                                             ("high-gain-observer", COMPILED_LOOP)])
def test_the_joint_uses_the_engine_only_with_filtered_derivatives(estimator, path):
    got = flexlab.simulate("rotary-flexible-joint", {"estimator": estimator})
    setup = joint.RotaryFlexibleJointConfig().tracking_setup()
    model = joint.linear_model(joint.nominal_parameters())  # the studio starts at the
    gain = place(model, poles=desired_poles(zeta=0.6, wn=20.0, extra=(-30.0, -40.0))).gain
    # workbook's poles (001 sec. 3.1)
    ref = _reference("rotary-flexible-joint", joint.feedback(
        gain, setup, sample_time_s=DT, cutoff_rad_s=joint.DEFAULT_OBSERVER_CUTOFFS_RAD_S,
        observers=estimator == "high-gain-observer"))
    assert got.run.meta["simulation_path"] == path
    _same(got, ref)


def test_several_plants_on_the_loop_threads_give_the_serial_stages_in_order(monkeypatch):
    """The loop path runs a batch's plants on two threads: the same stages, in order."""
    plants = [("Ks -20 %", {"Ks": 0.8 * 1.3}), ("nominal", {}), ("Ks +20 %", {"Ks": 1.2 * 1.3})]
    design = {"estimator": "high-gain-observer"}
    monkeypatch.setattr(simulation, "LOOP_THREADS", 2)
    threaded = simulation.simulate_batch("rotary-flexible-joint", design, plants=plants)
    monkeypatch.setattr(simulation, "LOOP_THREADS", 1)
    serial = simulation.simulate_batch("rotary-flexible-joint", design, plants=plants)
    assert [s.name for s in threaded] == ["Ks -20 %", "nominal", "Ks +20 %"]
    assert threaded[0].run.meta["simulation_path"] == COMPILED_LOOP
    for a, b in zip(threaded, serial, strict=True):
        _same(a, b)
    assert threaded[0].metrics.settling_time_s != threaded[2].metrics.settling_time_s


def test_the_cart_lqi_runs_the_labs_own_controller_in_the_loop():
    lab = load_lab("linear-flexible-joint")
    d = lab.default_design(lab.nominal_parameters())
    got = flexlab.simulate(lab)  # the design space starts at the lab's default LQI
    config = LinearFlexibleJointConfig()
    setup = config.tracking_setup()
    ref = _reference(lab.id, feedback(d.lqi.gain, config, sample_time_s=DT, max_voltage_V=10.0,
                                      setpoint=setup.setpoint_samples(DT),
                                      integral_gain=d.lqi.Ki))
    # the workbook's plain integrator is linear: the experiment loop runs it compiled
    assert got.run.meta["simulation_path"] == COMPILED_LOOP
    _same(got, ref, tol=0)
    # the cart's run carries the derived spring deflection
    np.testing.assert_array_equal(got.run["dx"], got.run["x_2"] - got.run["x_c"])


def test_a_gain_a_design_and_knob_values_give_the_same_stage():
    lab = load_lab("rotary-flexible-link")
    d = lab.design_space().make(lab.nominal_parameters(), {"q1": 50})
    by_design = flexlab.simulate(lab, d)
    by_gain = flexlab.simulate(lab, d.gain)
    by_values = flexlab.simulate("rotary-flexible-link", {"q1": 50})
    _same(by_gain, by_design, tol=0)
    _same(by_values, by_design, tol=0)
    # the cart takes [K, Ki]
    cart = load_lab("linear-flexible-joint")
    dc = cart.default_design(cart.nominal_parameters())
    a = flexlab.simulate(cart, np.r_[dc.lqi.gain, dc.lqi.Ki])
    _same(a, flexlab.simulate(cart), tol=0)


def test_the_batch_runs_the_nominal_design_on_each_plant():
    lab = load_lab("rotary-flexible-link")
    params = lab.nominal_parameters()
    values = {"q1": 400, "q2": 700, "q3": 3, "q4": 0.5}
    stages = flexlab.simulate_batch(lab, values, plants=[("Ks +20 %", {"Ks": 1.2 * params.Ks}),
                                                         params])
    assert [s.name for s in stages] == ["Ks +20 %", "plant 1"]
    d = lab.design_space().make(params, values)
    setup = lab.config_type().tracking_setup()
    ctrl = link.feedback(d.gain, setup, sample_time_s=DT,
                         derivative_cutoff_rad_s=link.DEFAULT_DERIVATIVE_CUTOFFS_RAD_S)
    ref = _reference(lab.id, ctrl, params=params.replace(Ks=1.2 * params.Ks))
    _same(stages[0], ref)
    _same(stages[1], flexlab.simulate(lab, values))
    assert stages[0].metrics.max_abs_deflection != stages[1].metrics.max_abs_deflection


def test_a_faster_path_put_first_is_used(monkeypatch):
    calls = []

    def first(request):
        calls.append(request)
        return simulation.python_loop_path(request)

    monkeypatch.setattr(simulation, "PATHS", (first, *simulation.PATHS))
    stage = flexlab.simulate("rotary-flexible-link")
    assert len(calls) == 1 and calls[0].lab_id == "rotary-flexible-link"
    assert stage.run.meta["simulation_path"] == COMPILED_LOOP


def test_bad_designs_are_the_labs_own_errors():
    with pytest.raises(DesignError, match=r"^input weight R must be positive; got -1$"):
        flexlab.simulate("rotary-flexible-link", {"r": -1})
    with pytest.raises(DesignError, match=r"^unknown design value\(s\) q9; this LQR design "
                                          r"has q1, q2, q3, q4, r$"):
        flexlab.simulate("rotary-flexible-link", {"q9": 1})
    with pytest.raises(DesignError, match=r"^the gain needs 4 entries, one per state "):
        flexlab.simulate("rotary-flexible-link", [1.0, 2.0])
    with pytest.raises(DesignError, match="every pole must lie in the left half-plane"):
        flexlab.simulate("rotary-flexible-joint", {"p3": 5.0})
