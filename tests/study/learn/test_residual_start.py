"""The residual approach's stages start as the follower: the actor's output layer zeroed (residual.start_at_follower)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from study.config import load
from study.learn.train import build_model
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("algorithm, update", [("ddpg", "numpy"), ("td3", "numpy"), ("sac", "sb3")])
def test_an_untrained_residual_policy_acts_0_the_followers_own_command(algorithm, update):
    config = load(ROOT / "params.yaml", "smoke").for_stage("zero", "residual")
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, algorithm=algorithm,
                                                                   gradient_update=update))
    env = make_env(config, Stage("final", "residual", "zero", 0))
    model = build_model(config, env, 0)
    observation, _ = env.reset(seed=3)
    action, _ = model.predict(observation, deterministic=True)
    assert np.all(action == 0.0)
    if hasattr(model.policy, "actor_target"):
        target = model.policy.actor_target(model.policy.obs_to_tensor(observation)[0]).detach().numpy()
        assert np.all(target == 0.0)


def test_without_the_start_at_the_follower_the_residual_starts_at_a_random_networks_correction():
    config = load(ROOT / "params.yaml", "smoke").for_stage("zero", "residual")
    config = dataclasses.replace(config, residual=dataclasses.replace(config.residual, start_at_follower=False))
    env = make_env(config, Stage("final", "residual", "zero", 0))
    observation, _ = env.reset(seed=3)
    action, _ = build_model(config, env, 0).predict(observation, deterministic=True)
    assert np.any(action != 0.0)


def test_the_thesis_approaches_keep_their_random_start():
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", "direct", "zero", 0))
    observation, _ = env.reset(seed=3)
    action, _ = build_model(config, env, 0).predict(observation, deterministic=True)
    assert np.any(action != 0.0)


def test_train_start_at_action_zero_starts_the_control_approach_at_the_no_rl_control():
    config = load(ROOT / "params.yaml", "smoke")
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, start_at_action_zero=True))
    assert config.env.control_action_origin == "target"  # action 0 hands the control the target itself
    env = make_env(config, Stage("final", "control", "zero", 0))
    observation, _ = env.reset(seed=3)
    action, _ = build_model(config, env, 0).predict(observation, deterministic=True)
    assert np.all(action == 0.0)
    assert env.action_type.control_target(action.tolist(), env.target) == env.target
