"""What the environment expects of a reward, and a trivial one for the simulator's own tests.

The reward designs of the study live in the ``rewards`` package; ``sim`` knows
only this interface.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple, Protocol

from sim.entities import Frame, Target


class RewardResult(NamedTuple):
    """One step's reward, whether the episode ends there, and its named terms."""

    reward: float
    terminated: bool
    terms: Mapping[str, float]
    """The reward's parts (for example distance, angle, velocity, terminal); the
    environment copies them into ``info`` as ``reward_<name>``."""


class RewardFunction(Protocol):
    """Called once per step with the previous frame, the current frame and the target."""

    def __call__(self, previous: Frame, current: Frame, target: Target) -> RewardResult: ...


@dataclass(frozen=True)
class ReachPosition:
    """Sparse and trivial: 1 and the end when the robot is within ``tolerance_m`` of the target."""

    tolerance_m: float = 0.1

    def __call__(self, previous: Frame, current: Frame, target: Target) -> RewardResult:
        robot = current.blue[0]
        reached = math.hypot(target.x - robot.x, target.y - robot.y) <= self.tolerance_m
        reward = 1.0 if reached else 0.0
        return RewardResult(reward, reached, {"reached": reward})
