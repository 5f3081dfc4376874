"""The reward designs of the thesis as pure, named pieces.

``rewards.get("final", {"k_angle": 0.5})`` returns a reward object for
``SSLPathPlanningEnv(reward=...)``; ``rewards.names()`` lists the variants.
"""

from rewards.measures import Errors, errors
from rewards.params import RewardParams, RewardParamsError
from rewards.registry import VARIANTS, Reward, UnknownVariantError, get, names

__all__ = [
    "VARIANTS",
    "Errors",
    "Reward",
    "RewardParams",
    "RewardParamsError",
    "UnknownVariantError",
    "errors",
    "get",
    "names",
]
