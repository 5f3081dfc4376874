"""FastPredictDDPG acts as stable-baselines3's DDPG does, and its zip loads as one."""

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import DDPG

from study.config import load
from study.ddpg import FastPredictDDPG
from study.train import Stage, build_model, make_env

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def trained():
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", "direct", "zero", 0))
    model = build_model(config, env, seed=5)
    assert isinstance(model, FastPredictDDPG)
    model.learn(300)
    return model, env


def sb3_action(model, observation):
    return DDPG.predict(model, observation, deterministic=True)[0]


def test_predict_matches_sb3_for_one_observation_and_a_batch(trained):
    model, env = trained
    rng = np.random.default_rng(1)
    batch = rng.uniform(-1.2, 1.2, (16, *env.observation_space.shape)).astype(np.float32)
    fast, _ = model.predict(batch)
    assert fast.shape == (16, 3)
    np.testing.assert_allclose(fast, sb3_action(model, batch), atol=1e-5)
    one, _ = model.predict(batch[0], deterministic=True)
    assert one.shape == (3,)
    np.testing.assert_allclose(one, sb3_action(model, batch[0]), atol=1e-5)


def test_predict_follows_training_updates(trained):
    model, env = trained
    observation = env.reset(seed=2)[0]
    before, _ = model.predict(observation)
    model.train(gradient_steps=20, batch_size=32)
    after, _ = model.predict(observation)
    assert not np.array_equal(before, after)
    np.testing.assert_allclose(after, sb3_action(model, observation), atol=1e-5)


def test_the_saved_zip_loads_as_plain_ddpg(trained, tmp_path):
    model, env = trained
    model.save(tmp_path / "model.zip")
    plain = DDPG.load(tmp_path / "model.zip", device="cpu")
    observation = env.reset(seed=3)[0]
    np.testing.assert_allclose(plain.predict(observation, deterministic=True)[0], model.predict(observation)[0],
                               atol=1e-5)
