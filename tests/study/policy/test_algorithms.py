"""train.algorithm: DDPG, TD3 and SAC train a smoke stage, save, load, and act through the numpy predict as SB3 does."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import DDPG, SAC, TD3

from study import config as study_config
from study.policy.algorithms import ALGORITHMS, load_model, saved_algorithm
from study.config import load
from study.learn.train import build_model
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]
SB3_CLASSES = {"ddpg": DDPG, "td3": TD3, "sac": SAC}


def smoke(algorithm: str):
    config = load(ROOT / "params.yaml", "smoke")
    update = "sb3" if algorithm == "sac" else config.train.gradient_update  # SAC has no numpy update
    return dataclasses.replace(config, train=dataclasses.replace(config.train, algorithm=algorithm,
                                                                 gradient_update=update))


@pytest.fixture(scope="module", params=sorted(ALGORITHMS))
def trained(request):
    config = smoke(request.param)
    env = make_env(config, Stage("final", "direct", "zero", 0))
    model = build_model(config, env, seed=5)
    assert isinstance(model, SB3_CLASSES[request.param])
    assert model.algorithm_name == request.param
    model.learn(300)
    return request.param, model, env


def sb3_action(name, model, observation):
    return SB3_CLASSES[name].predict(model, observation, deterministic=True)[0]


def test_the_config_names_every_algorithm():
    assert set(study_config.ALGORITHM_NAMES) == set(ALGORITHMS)


def test_predict_matches_sb3_for_one_observation_and_a_batch(trained):
    name, model, env = trained
    rng = np.random.default_rng(1)
    batch = rng.uniform(-1.2, 1.2, (16, *env.observation_space.shape)).astype(np.float32)
    fast, _ = model.predict(batch, deterministic=True)
    assert fast.shape == (16, 3)
    np.testing.assert_allclose(fast, sb3_action(name, model, batch), atol=1e-5)
    one, _ = model.predict(batch[0], deterministic=True)
    assert one.shape == (3,)
    np.testing.assert_allclose(one, sb3_action(name, model, batch[0]), atol=1e-5)


def test_predict_follows_training_updates(trained):
    name, model, env = trained
    observation = env.reset(seed=2)[0]
    before, _ = model.predict(observation, deterministic=True)
    model.train(gradient_steps=20, batch_size=32)
    after, _ = model.predict(observation, deterministic=True)
    assert not np.array_equal(before, after)
    np.testing.assert_allclose(after, sb3_action(name, model, observation), atol=1e-5)


def test_the_saved_zip_loads_as_its_own_class_and_as_plain_sb3(trained, tmp_path):
    name, model, env = trained
    model.save(tmp_path / "model.zip")
    assert saved_algorithm(tmp_path / "model.zip") == name
    loaded = load_model(tmp_path / "model.zip")
    assert type(loaded) is ALGORITHMS[name]
    plain = SB3_CLASSES[name].load(tmp_path / "model.zip", device="cpu")
    observation = env.reset(seed=3)[0]
    expected = plain.predict(observation, deterministic=True)[0]
    np.testing.assert_allclose(loaded.predict(observation, deterministic=True)[0], expected, atol=1e-5)
    np.testing.assert_allclose(model.predict(observation, deterministic=True)[0], expected, atol=1e-5)


def test_a_plain_sb3_zip_is_recognised_by_its_policy(trained, tmp_path):
    name, model, env = trained
    config = smoke(name)
    plain = build_model(config, env, seed=5, algorithm=SB3_CLASSES[name])
    plain.save(tmp_path / "plain.zip")
    assert saved_algorithm(tmp_path / "plain.zip") == name


def test_sac_samples_when_not_deterministic(trained):
    name, model, env = trained
    observation = env.reset(seed=4)[0]
    model.set_random_seed(0)
    draws = np.array([model.predict(observation, deterministic=False)[0] for _ in range(5)])
    if name == "sac":
        assert np.ptp(draws, axis=0).max() > 1e-3  # SB3's sampling, not the numpy mode
    else:
        assert np.ptp(draws, axis=0).max() == 0.0  # deterministic actors; noise is added outside predict


@pytest.mark.parametrize("name", ["td3", "sac"])
def test_a_smoke_stage_trains_and_evaluates_with_the_algorithm(name, tmp_path):
    from study.scoring.learned import model_policy
    from study.learn.train import train

    config = smoke(name)
    stage = Stage("final", "direct", "zero", 0)
    summary = train(config, stage, tmp_path, progress_bar=False)
    assert summary["algorithm"] == name and summary["timesteps"] == config.train.total_timesteps
    saved = (tmp_path / "config.yaml").read_text()
    assert f"algorithm: {name}" in saved  # the resolved config beside the model names it
    act, algorithm = model_policy(tmp_path / "model.zip")
    assert algorithm == name
    model = load_model(tmp_path / "model.zip")
    observation = make_env(config, stage).reset(seed=1)[0]
    np.testing.assert_allclose(act(observation, None), sb3_action(name, model, observation), atol=1e-5)


@pytest.mark.parametrize(("approach", "sigma"), [("control", 0.05), ("direct", 0.2)])
def test_an_unresolved_per_approach_sigma_is_the_envs_approachs(approach, sigma):
    config = load(ROOT / "params.yaml", "smoke")  # train.action_noise_sigma per approach, not for_stage's number
    assert isinstance(config.train.action_noise_sigma, dict)
    model = build_model(config, make_env(config, Stage("final", approach, "zero", 0)), seed=5)
    assert np.array_equal(model.action_noise._sigma, np.full(3 if approach == "direct" else 5, sigma))
