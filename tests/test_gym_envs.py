"""The Gymnasium environments of the three twins."""

import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexlab.gym
from flexlab.analysis.specs import check_specs
from flexlab.analysis.step_metrics import tracking_metrics
from flexlab.gym import ENV_IDS, LabPolicy, TwinEnv
from flexlab.labs.registry import load_lab
from flexlab.rigs.virtual_link import TwinParameters, VirtualFlexibleLinkRig
from flexlab.tracking import run_tracking

pytestmark = pytest.mark.filterwarnings("ignore:.*Box.*:UserWarning")


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_registered_and_passes_gymnasiums_checker(env_id):
    env = gym.make(env_id)
    assert env.unwrapped.lab == ENV_IDS[env_id]
    check_env(env.unwrapped)
    assert env.action_space.low.tolist() == [-10.0] and env.action_space.high.tolist() == [10.0]
    env.close()


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_random_policy_runs_10000_steps(env_id):
    env = gym.make(env_id)
    env.action_space.seed(5)
    obs, _ = env.reset(seed=5)
    episodes, terminated_count = 1, 0
    for _ in range(10_000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert np.isfinite(reward) and reward <= 0
        if terminated or truncated:
            terminated_count += terminated
            obs, _ = env.reset()
            episodes += 1
    assert episodes >= 2  # 10,000 steps are more than one 6.06 s episode
    env.close()


def _metrics(env: TwinEnv):
    run = env.episode_run()
    task = env.task
    deflection = run["dx"] if "dx" in run else run[task.deflection[0]]
    m = tracking_metrics(run.time, run[task.position], steps=task.setpoint.steps(env.duration_s),
                         band=task.settling_band, band_rule=task.band_rule,
                         deflection=deflection,
                         voltage=run["voltage_demand"])
    values = {"settling_time_s": m.settling_time_s, "overshoot_percent": m.overshoot_percent,
              "max_abs_deflection_deg": np.degrees(m.max_abs_deflection),
              "max_abs_voltage_V": m.max_abs_voltage_V,
              "steady_state_error_mm": abs(m.steady_state_error) * 1e3}
    return run, check_specs(task.specs, values)


def _episode(env: TwinEnv, policy: LabPolicy, seed: int):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += reward
        done = terminated or truncated
    return total, terminated


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_an_episode_is_the_labs_tracking_run(env_id):
    env = gym.make(env_id).unwrapped
    policy = LabPolicy(env)
    _, terminated = _episode(env, policy, seed=11)
    assert not terminated
    run, specs = _metrics(env)
    setup = load_lab(env.lab).config_type().tracking_setup()
    assert run.time.size == env.max_steps == round(setup.duration_s / 1e-3)
    assert set(specs) == {s.key for s in setup.specs}


def test_the_joints_own_controller_meets_the_specs_in_the_env():
    # the joint's default placement passes on every unit 0-9 of its twin (the link's
    # model-tuned design and the cart's plain LQI do not: docs/labs/*.md)
    env = gym.make("flexlab/RotaryFlexibleJoint-v0").unwrapped
    _, terminated = _episode(env, LabPolicy(env), seed=11)
    assert not terminated
    _, specs = _metrics(env)
    failed = {k: (v.value, v.spec.limit) for k, v in specs.items() if not v.passed}
    assert not failed, failed


def test_a_fixed_lqr_policy_tuned_for_its_unit_meets_the_link_specs_in_the_env():
    # the link lab's own procedure on unit 4 of the twin (q3 tuned in simulation, then on
    # that unit), its gain then fixed as the policy of an environment on the same unit
    from flexlab.labs import rotary_flexible_link as link
    from flexlab.labs.design_space import state_feedback_design
    from flexlab.labs.link_design import tune_in_simulation_then_on_rig
    from flexlab.labs.parts import LabDesign
    from flexlab.rigs.model_rig import LinearModelRig

    params = link.nominal_parameters()
    model = link.linear_model(params)
    setup = link.LabConfig().tracking_setup()
    sp = setup.setpoint_samples(1e-3)
    rig = VirtualFlexibleLinkRig(seed=4)

    def make(gain, partial=False):
        return link.runtime_controller(gain, sp, sample_time_s=1e-3, model=model)

    flow = tune_in_simulation_then_on_rig(
        model, setup, make_controller=make,
        simulation_rig=lambda: LinearModelRig(model, lab=link.LAB.id),
        on_rig=lambda name, ctrl, what: run_tracking(name, rig, ctrl, setup))
    K = flow.design.gain
    design = LabDesign(link.LAB.id, params, model, state_feedback_design(model, K),
                       lambda sp_, dt, vmax, integral: link.runtime_controller(
                           K, sp_, sample_time_s=dt, max_voltage_V=vmax, model=model),
                       rule=flow.rule, reference_states=("theta",),
                       control_law=link.CONTROL_LAW, controller={})
    env = TwinEnv("rotary-flexible-link", randomize=False, unit_seed=4)
    _, terminated = _episode(env, LabPolicy(env, design=design), seed=0)
    assert not terminated
    _, specs = _metrics(env)
    failed = {k: (v.value, v.spec.limit) for k, v in specs.items() if not v.passed}
    assert not failed, failed


def test_env_episode_is_the_labs_tracking_run_on_the_same_unit():
    # the environment and the lab's experiment loop give the same samples on one unit
    env = TwinEnv("rotary-flexible-link", randomize=False, unit_seed=4)
    policy = LabPolicy(env)
    _episode(env, policy, seed=0)
    from flexlab.labs import rotary_flexible_link as lab

    setup = lab.LabConfig().tracking_setup()
    controller = lab.runtime_controller(policy.design.gain, setup.setpoint_samples(1e-3),
                                        sample_time_s=1e-3, model=policy.design.model)
    stage = run_tracking("full_state", VirtualFlexibleLinkRig(seed=4), controller, setup)
    run = env.episode_run()
    # the policy sees float32 observations: its Kalman estimate differs by about 1e-5 V
    for name in ("theta", "alpha", "voltage_demand", "voltage", "setpoint"):
        np.testing.assert_allclose(run[name], stage.run[name], rtol=1e-6, atol=1e-5)


def test_reset_seed_draws_the_unit_reproducibly():
    env = TwinEnv("rotary-flexible-link")
    obs_a, info_a = env.reset(seed=3)
    steps_a = [env.step(np.array([2.0]))[0] for _ in range(50)]
    obs_b, info_b = env.reset(seed=3)
    steps_b = [env.step(np.array([2.0]))[0] for _ in range(50)]
    assert info_a["unit_seed"] == info_b["unit_seed"]
    np.testing.assert_array_equal(np.array(steps_a), np.array(steps_b))
    _, info_c = env.reset(seed=4)
    assert info_c["unit_seed"] != info_a["unit_seed"]
    assert info_c["true_parameters"]["Ks"] != info_a["true_parameters"]["Ks"]
    # the unit is the twin's own parameter draw
    assert info_a["true_parameters"]["Ks"] == TwinParameters.draw(info_a["unit_seed"]).Ks
    _, info_d = env.reset(options={"unit_seed": 17})
    assert info_d["true_parameters"]["Ks"] == TwinParameters.draw(17).Ks


def test_a_software_limit_terminates_with_the_motor_off():
    env = TwinEnv("linear-flexible-joint")
    env.reset(seed=0)
    for _ in range(env.max_steps):
        obs, reward, terminated, truncated, info = env.step(np.array([10.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert re.fullmatch(r"stopped at t = 0\.\d{3} s: \|x_c\| = 15\d\.\d mm exceeded the "
                        r"150\.0 mm limit; output set to 0 V", info["stop_reason"])
    assert reward < -env.limit_penalty
    assert env.rig.voltage_V == 0.0
    assert abs(obs[0]) > 1.0  # x_c beyond its limit of 1 (150 mm)


def test_reward_formula_on_one_step():
    env = TwinEnv("rotary-flexible-link", randomize=False)
    env.reset(seed=0)
    obs, reward, *_ , info = env.step(np.array([3.0]))
    sp, theta, alpha = info["setpoint"], info["readings"]["theta"], info["readings"]["alpha"]
    want = -(((sp - theta) / np.radians(30)) ** 2 + (alpha / np.radians(10)) ** 2
             + 0.1 * (3.0 / 10.0) ** 2)
    assert reward == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(obs, np.array([theta / np.radians(30), alpha / np.radians(25),
                                              sp / np.radians(30)], dtype=np.float32))


def test_vector_env_of_the_python_twins():
    envs = gym.make_vec("flexlab/RotaryFlexibleJoint-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=[1, 2])
    obs, reward, terminated, truncated, _ = envs.step(np.array([[1.0], [-1.0]], dtype=np.float32))
    assert obs.shape == (2, 3) and reward.shape == (2,)
    envs.close()


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match=r"^reward_weights are three weights >= 0 \(tracking, "
                       r"deflection, voltage\); got \(1.0, -1.0, 0.1\)$"):
        TwinEnv("rotary-flexible-joint", reward_weights=(1.0, -1.0, 0.1))
    env = TwinEnv("rotary-flexible-joint")
    with pytest.raises(ValueError, match="^unknown reset option"):
        env.reset(options={"seed": 1})
    assert flexlab.gym.ENV_IDS["flexlab/LinearFlexibleJoint-v0"] == "linear-flexible-joint"


def test_without_gymnasium_the_import_says_how_to_install():
    import subprocess
    import sys

    code = "import sys; sys.modules['gymnasium'] = None; import flexlab.gym"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode != 0
    assert done.stderr.strip().splitlines()[-1] == (
        "flexlab.errors.MissingDependencyError: the Gymnasium environments need gymnasium: "
        'pip install "flexlab[gym]"')
