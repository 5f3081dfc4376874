"""DDPG whose ``predict`` is the numpy actor: the same actions without torch's per-call cost.

Profiling a default training stage put a quarter of its time in SB3's
``predict`` (tensor conversion, ``no_grad``, switching the policy's training
mode) on a 64-64 actor that a numpy forward pass computes in a few
microseconds. ``FastPredictDDPG`` overrides only ``predict``; everything else,
the saved zip included, is stable-baselines3's DDPG (``DDPG.load`` reads its
models). Its actions equal SB3's to float32 rounding (tests/study/test_ddpg.py).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3 import DDPG

from study.actor import NumpyActor


class FastPredictDDPG(DDPG):
    """SB3's DDPG; ``predict`` runs the actor through ``NumpyActor`` views of the live weights."""

    _numpy_actor: NumpyActor | None = None
    _numpy_actor_key: tuple[int, ...] = ()

    def _live_actor(self) -> NumpyActor:
        key = tuple(p.data_ptr() for p in self.policy.actor.mu.parameters())
        if self._numpy_actor is None or key != self._numpy_actor_key:
            self._numpy_actor = NumpyActor.from_model(self)
            self._numpy_actor_key = key
        return self._numpy_actor

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        """The deterministic action (DDPG has no other; exploration noise is added by SB3 outside)."""
        space = self.observation_space
        if not (isinstance(observation, np.ndarray) and isinstance(space, spaces.Box)
                and observation.shape[-len(space.shape):] == space.shape and self.device.type == "cpu"):
            return super().predict(observation, state, episode_start, deterministic)
        return self._live_actor()(observation), state

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_numpy_actor", "_numpy_actor_key"]
