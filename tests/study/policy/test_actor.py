"""The deployed numpy actor gives the trained policy's actions."""

from pathlib import Path

import numpy as np
import pytest

from study.policy.actor import NumpyActor
from study.config import load
from study.learn.train import build_model
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("approach", ["control", "direct"])
def test_numpy_actor_matches_sb3_predict(approach, tmp_path):
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", approach, "zero", 0))
    model = build_model(config, env, seed=3)
    actor = NumpyActor.from_model(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        observation = rng.uniform(-1.2, 1.2, env.observation_space.shape).astype(np.float32)
        expected, _ = model.predict(observation, deterministic=True)
        np.testing.assert_allclose(actor(observation), expected, atol=1e-5)
    actor.save(tmp_path / "actor.npz")
    again = NumpyActor.load(tmp_path / "actor.npz")
    np.testing.assert_array_equal(again(observation), actor(observation))


def test_loading_a_file_that_is_not_an_actor_names_it(tmp_path):
    bad = tmp_path / "actor.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="actor.npz"):
        NumpyActor.load(bad)
