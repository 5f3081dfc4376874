"""study.learn.vec_env: training without SB3's deep copy of the infos trains the same bytes."""

import dataclasses
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from study.config import load
from study.learn.train import build_model, seed_everything
from study.learn.vec_env import FreshInfoDummyVecEnv, training_env
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


class Infos(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.seen = []

    def _on_step(self) -> bool:
        info = self.locals["infos"][0]
        self.seen.append((info["elapsed_ms"], info["frames"], info.get("terminal_observation", np.zeros(1)).tolist()))
        return True


def _trained(stage: Stage, wrap) -> tuple[dict, np.ndarray, list]:
    config = load(ROOT / "params.yaml", "smoke").for_stage(stage.target_velocity, stage.approach)
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, learning_starts=100))
    seed_everything(0, 1)
    model = build_model(config, wrap(make_env(config, stage)), 0)
    infos = Infos()
    model.learn(total_timesteps=600, callback=infos)
    buffer = model.replay_buffer
    return model.policy.state_dict(), buffer.observations[:buffer.pos].copy(), infos.seen


def test_the_training_env_trains_the_bytes_sb3s_own_wrapping_trains():
    stage = Stage("final", "control", "zero", 0)
    ours = _trained(stage, lambda env: env)  # build_model wraps it in FreshInfoDummyVecEnv
    sb3 = _trained(stage, lambda env: DummyVecEnv([lambda: Monitor(env)]))  # SB3's wrapping, deep copies
    assert ours[0].keys() == sb3[0].keys()
    for key in ours[0]:
        assert ours[0][key].numpy().tobytes() == sb3[0][key].numpy().tobytes()
    np.testing.assert_array_equal(ours[1], sb3[1])
    assert ours[2] == sb3[2] and any(terminal != [0.0] for _, _, terminal in ours[2])  # episodes ended


def test_training_env_wraps_as_sb3_does_and_leaves_a_vec_env_alone():
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", "direct", "zero", 0))
    wrapped = training_env(env)
    assert isinstance(wrapped, FreshInfoDummyVecEnv) and isinstance(wrapped.envs[0], Monitor)
    assert wrapped.envs[0].env is env
    assert training_env(wrapped) is wrapped
    assert training_env(Monitor(env)).envs[0].env is env  # not monitored twice
