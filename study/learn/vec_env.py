"""The one-environment ``DummyVecEnv`` the study trains in, without SB3's deep copy of every step's ``info``.

SB3 wraps a gymnasium env in ``Monitor`` and ``DummyVecEnv`` (``BaseAlgorithm._wrap_env``), and
``DummyVecEnv.step_wait`` returns ``deepcopy`` of the step's info dicts: a guard for environments that
reuse or mutate an info dict after returning it. ``SSLPathPlanningEnv`` builds a new dict each step, of
immutable values (frames, commands and targets are NamedTuples of floats; numbers; a fresh observation
array), so copying each dict's top level gives the callbacks and the replay buffer the same values. The
deep copy walked the step's frames (nine of them at 8 ticks per action), a few per cent of a training step.
Nothing trained changes: the same bytes (tests/study/learn/test_vec_env.py).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn


class FreshInfoDummyVecEnv(DummyVecEnv):
    """``DummyVecEnv`` whose ``step_wait`` copies each info dict's top level instead of deep-copying it."""

    def step_wait(self) -> VecEnvStepReturn:
        # SB3's step_wait (stable_baselines3 2.x), the copy of the infos aside.
        for index in range(self.num_envs):
            obs, self.buf_rews[index], terminated, truncated, self.buf_infos[index] = self.envs[index].step(
                self.actions[index])
            self.buf_dones[index] = terminated or truncated
            self.buf_infos[index]["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[index]:
                self.buf_infos[index]["terminal_observation"] = obs
                obs, self.reset_infos[index] = self.envs[index].reset()
            self._save_obs(index, obs)
        return (self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones),
                [dict(info) for info in self.buf_infos])


def training_env(env: gym.Env | VecEnv) -> VecEnv:
    """``env`` as SB3 would wrap it (``Monitor`` inside a one-env ``DummyVecEnv``), in ``FreshInfoDummyVecEnv``;
    a VecEnv as it is."""
    if isinstance(env, VecEnv):
        return env
    monitored = env if is_wrapped(env, Monitor) else Monitor(env)
    return FreshInfoDummyVecEnv([lambda: monitored])
