"""The lab contract, checked mechanically on every registered lab.

A new lab passes these by writing its modules and one registry line; nothing here names
a lab.  The checks are cheap (no whole lab runs here: tests/integration does that once per
lab, and checks the report and results through the same contract).
"""

import dataclasses

import numpy as np
import pytest

from flexlab.errors import FlexlabError, ParameterError
from flexlab.labs import LABS, Lab, LabConfig, OscillatingBody, load_lab
from flexlab.linear import LinearModel
from flexlab.params.core import ParameterSet
from flexlab.rigs.base import Rig
from flexlab.tracking import TrackingSetup

LAB_IDS = sorted(LABS)


@pytest.fixture(params=LAB_IDS)
def lab(request) -> Lab:
    return load_lab(request.param)


def test_the_registry_entry_and_the_contract_agree(lab):
    info = LABS[lab.id]
    assert isinstance(lab, Lab)
    assert (lab.title, lab.plant, lab.workbook) == (info.title, info.plant, info.workbook)
    assert lab.design_method


def test_configuration_is_a_frozen_keyword_only_lab_config(lab):
    assert issubclass(lab.config_type, LabConfig)
    config = lab.config_type()
    assert {"seed", "overrides"} <= set(lab.config_fields())
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.seed = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        lab.config_type(0)  # keyword-only
    plain = config.to_dict()
    assert "overrides" not in plain and plain["seed"] == 0
    lab.check_config(config)  # the defaults are valid


def test_make_config_refuses_an_option_the_lab_does_not_take(lab):
    with pytest.raises(ParameterError, match=rf"^{lab.id} has no option not_an_option; its "
                                             r"options: seed, overrides, "):
        lab.make_config(not_an_option=1)
    assert lab.make_config(seed=4).seed == 4


def test_parameters_model_and_oscillating_body(lab):
    params = lab.nominal_parameters()
    assert isinstance(params, ParameterSet)
    model = lab.linear_model(params)
    assert isinstance(model, LinearModel) and model.dt is None
    assert model.is_controllable()
    assert model.B.shape == (model.n_states, 1)
    body = lab.oscillating_body(params)
    assert isinstance(body, OscillatingBody)
    assert body.kind in ("rotary", "translational") and body.value > 0
    # overrides go through the parameter set's validation
    with pytest.raises(ParameterError):
        lab.parameters({"no_such_parameter": 1.0})


def test_virtual_rig_implements_the_rig_protocol(lab):
    rig = lab.make_virtual_rig(0)
    assert isinstance(rig, Rig)
    assert rig.lab == lab.id
    assert rig.sample_time_s == pytest.approx(1e-3)
    outputs = lab.linear_model(lab.nominal_parameters()).outputs
    assert set(outputs) <= set(rig.sensor_names)
    with rig:
        rig.prepare("closed_loop")
        readings = rig.read()
        assert set(readings) == set(rig.sensor_names)
        assert all(np.isfinite(v) for v in readings.values())
        rig.write(0.0)
        rig.wait()
    assert rig.provenance()["kind"]


def test_tracking_setup_measures_what_the_model_outputs(lab):
    setup = lab.config_type().tracking_setup()
    assert isinstance(setup, TrackingSetup)
    outputs = lab.linear_model(lab.nominal_parameters()).outputs
    assert setup.position.signal in outputs
    assert setup.deflection.signal in outputs or setup.deflection.signal in setup.derived
    metrics = {"settling_time_s", "overshoot_percent", setup.deflection_key,
               "max_abs_voltage_V", setup.error_key}
    for spec in setup.specs:
        assert spec.metric in metrics, spec
    assert len({s.key for s in setup.specs}) == len(setup.specs)


def test_real_rig_factory_is_a_one_line_error_without_the_sdk(lab):
    try:
        factory = lab.real_rig_factory()
    except FlexlabError as exc:  # no SDK here, or no driver for this lab yet
        assert "\n" not in str(exc)
    else:
        assert callable(factory)


def test_the_real_rig_is_the_hil_rig_with_the_lab_s_wiring(lab, fake_quanser, tmp_path):
    import io

    from flexlab.bench.prompt import Prompter
    from flexlab.rigs.hil import HILRig, rig_init

    prompter = Prompter(yes=True, stdout=io.StringIO())
    rig = lab.real_rig_factory(prompter=prompter)()
    assert isinstance(rig, HILRig) and rig.lab == lab.id and rig.prompter is prompter
    assert set(lab.linear_model(lab.nominal_parameters()).outputs) <= set(rig.sensor_names)
    own = rig_init(lab.id, tmp_path / "own.toml")
    assert lab.real_rig_factory(own, prompter=prompter)().wiring.source == str(own)
    other = next(i for i in LAB_IDS if i != lab.id)
    with pytest.raises(FlexlabError, match=f"is the wiring of the {other} lab, not of {lab.id}"):
        lab.real_rig_factory(rig_init(other, tmp_path / "other.toml"), prompter=prompter)


def test_default_design_and_its_controller(lab):
    params = lab.nominal_parameters()
    d = lab.default_design(params)
    model = lab.linear_model(params)
    assert d.lab == lab.id and d.gain.shape == (model.n_states,)
    assert set(d.reference_states) <= set(model.states)
    assert d.reference_states == lab.reference_states
    # the design stabilizes the model
    assert np.all(np.linalg.eigvals(model.A - model.B @ d.gain[None, :]).real < 0)
    # and the lab's controller applies it: at rest on the setpoint, no voltage
    setpoint = np.full(5, 0.01)
    c = d.make_controller(setpoint, sample_time_s=1e-3)
    c.reset()
    readings = {name: (0.01 if name in d.reference_states else 0.0)
                for name in model.outputs}
    u, signals = c.step(0, readings)
    assert u == pytest.approx(0.0, abs=1e-12) and "voltage_demand" in signals


def test_optional_capabilities_are_callable_or_absent(lab):
    params = lab.nominal_parameters()
    if lab.tuning_problem is not None:
        problem = lab.tuning_problem(params)
        assert problem.lab == lab.id
    if lab.beam_parameters is not None:
        assert {"E", "I", "ml", "Ll"} <= set(lab.beam_parameters().as_dict())
    if not lab.frequency_analysis:
        assert lab.frequency_analysis_note
