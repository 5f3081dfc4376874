"""The reward designs of the thesis as pure, named pieces, and ours that charges time (``time_to_go``).

``rewards.get("final", {"k_angle": 0.5})`` returns a reward object for
``SSLPathPlanningEnv(reward=...)``; ``rewards.names()`` lists the variants,
``rewards.THESIS_VARIANTS`` the thesis's eight.
"""

from rewards.measures import Errors, errors
from rewards.params import RewardParams, RewardParamsError
from rewards.registry import THESIS_VARIANTS, VARIANTS, Reward, UnknownVariantError, get, names

__all__ = [
    "THESIS_VARIANTS",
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
