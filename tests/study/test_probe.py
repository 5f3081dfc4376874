"""The A/B probe tool (study.probe): arms are validated params overrides; TD3 acts as SB3's."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3 import TD3

from study.config import ConfigError, load
from study.probe import FastPredictTD3, arm_config, parse_arm
from study.train import Stage, build_model, make_env

ROOT = Path(__file__).resolve().parents[2]
RAW = yaml.safe_load((ROOT / "params.yaml").read_text())


def test_an_arm_overrides_dotted_keys_and_names_its_algorithm():
    name, overrides = parse_arm("td3-r2:algorithm=td3;env.action_repeat=2;train.gamma=0.9")
    assert name == "td3-r2" and overrides == {"algorithm": "td3", "env.action_repeat": 2, "train.gamma": 0.9}
    config, algorithm = arm_config(RAW, overrides)
    assert algorithm == "td3" and config.env.action_repeat == 2 and config.train.gamma == 0.9
    assert RAW["env"]["action_repeat"] != 2  # the parsed params are not modified


@pytest.mark.parametrize("arm", ["x:train.gama=0.9", "x:algorithm=ppo", "x:gamma=0.9"])
def test_a_bad_arm_is_refused_before_anything_trains(arm):
    with pytest.raises((SystemExit, ConfigError)):
        arm_config(RAW, parse_arm(arm)[1])


def test_td3_fast_predict_matches_sb3():
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", "direct", "zero", 0))
    model = build_model(config, env, seed=3, algorithm=FastPredictTD3)
    model.learn(200)
    batch = np.random.default_rng(0).uniform(-1.2, 1.2, (8, *env.observation_space.shape)).astype(np.float32)
    np.testing.assert_allclose(model.predict(batch)[0], TD3.predict(model, batch, deterministic=True)[0], atol=1e-5)
