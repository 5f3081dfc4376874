"""The study's learning algorithms: stable-baselines3's DDPG, TD3 and SAC with a numpy ``predict``.

``train.algorithm`` names one of ``ALGORITHMS``. Each class is SB3's own,
overriding only ``predict``: profiling a default training stage put a quarter
of its time in SB3's ``predict`` (tensor conversion, ``no_grad``, switching the
policy's training mode) on a 64-64 actor that a numpy forward pass
(``study.policy.actor.NumpyActor``) computes in a few microseconds. The actions equal
SB3's to float32 rounding (tests/study/policy/test_algorithms.py), and the saved zip
is SB3's format: ``DDPG.load``, ``TD3.load`` and ``SAC.load`` read it.

* DDPG and TD3 act deterministically; exploration is SB3's action noise,
  added outside ``predict``, so every training step takes the numpy path.
* SAC samples from its squashed Gaussian while it trains: the numpy path
  serves ``deterministic=True`` only (evaluations, the deployed actor), and
  sampling stays SB3's. Its deterministic action is tanh of the Gaussian's
  mean, the same layout as the others' actor.

``load_model`` reads a saved model with the class it was trained with (the
zip records the study's name for it, ``algorithm_name``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gymnasium import spaces
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.save_util import load_from_zip_file

from study.policy.actor import NumpyActor


class NumpyPredict:
    """Mixin: ``predict`` through ``NumpyActor`` views of the live weights, where that gives SB3's action."""

    algorithm_name = ""
    numpy_when_stochastic = True
    """False where ``predict(deterministic=False)`` samples (SAC): then SB3's own predict serves it."""
    _numpy_actor: NumpyActor | None = None
    _numpy_actor_key: tuple[int, ...] = ()
    _numpy_actor_parameters: tuple[object, list] | None = None

    def _live_actor(self) -> NumpyActor:
        # The views stay valid while every parameter keeps its storage (an optimizer step or load_state_dict
        # writes in place); the key catches a module replaced (a load) or a parameter re-pointed (.data = ...).
        actor = self.policy.actor
        if self._numpy_actor_parameters is None or self._numpy_actor_parameters[0] is not actor:
            self._numpy_actor_parameters = (actor, list(actor.parameters()))
        key = tuple(p.data_ptr() for p in self._numpy_actor_parameters[1])
        if self._numpy_actor is None or key != self._numpy_actor_key:
            self._numpy_actor = NumpyActor.from_model(self)
            self._numpy_actor_key = key
        return self._numpy_actor

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        space = self.observation_space
        if not ((deterministic or self.numpy_when_stochastic) and isinstance(observation, np.ndarray)
                and isinstance(space, spaces.Box) and observation.shape[-len(space.shape):] == space.shape
                and self.device.type == "cpu"):
            return super().predict(observation, state, episode_start, deterministic)
        return self._live_actor()(observation), state

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.algorithm_name = type(self).algorithm_name  # an instance attribute, so the zip records it

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_numpy_actor", "_numpy_actor_key", "_numpy_actor_parameters"]


class FastPredictDDPG(NumpyPredict, DDPG):
    """SB3's DDPG (the thesis's algorithm)."""


class FastPredictTD3(NumpyPredict, TD3):
    """SB3's TD3: twin critics, delayed actor updates, target policy smoothing (SB3's defaults)."""


class FastPredictSAC(NumpyPredict, SAC):
    """SB3's SAC with its automatic entropy coefficient."""

    numpy_when_stochastic = False


ALGORITHMS: dict[str, type[OffPolicyAlgorithm]] = {"ddpg": FastPredictDDPG, "td3": FastPredictTD3,
                                                   "sac": FastPredictSAC}
"""``train.algorithm`` -> class."""
for _name, _cls in ALGORITHMS.items():
    _cls.algorithm_name = _name


class UnknownModelError(ValueError):
    """A zip that is not a model of one of ``ALGORITHMS``."""


def saved_algorithm(path: Path | str) -> str:
    """The ``train.algorithm`` name of a saved model: recorded by the study, else told by its policy class."""
    data, _, _ = load_from_zip_file(path, device="cpu", load_data=True, print_system_info=False)
    if data is None:
        raise UnknownModelError(f"{path} holds no model data")
    name = data.get("algorithm_name")
    if name in ALGORITHMS:
        return name
    policy = getattr(data.get("policy_class"), "__module__", "")
    if policy.startswith("stable_baselines3.sac"):
        return "sac"
    if policy.startswith("stable_baselines3.td3"):  # SB3's DDPG is TD3 with one critic and no delay
        single = (data.get("policy_kwargs") or {}).get("n_critics") == 1
        return "ddpg" if single and data.get("policy_delay") == 1 else "td3"
    raise UnknownModelError(f"{path} is not a DDPG, TD3 or SAC model (policy {policy or 'unknown'})")


def load_model(path: Path | str) -> OffPolicyAlgorithm:
    """A saved DDPG, TD3 or SAC model, on the CPU, as the class it was trained with."""
    return ALGORITHMS[saved_algorithm(path)].load(path, device="cpu")
