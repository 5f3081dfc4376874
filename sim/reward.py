"""What the environment expects of a reward, and a trivial one for the simulator's own tests.

The reward designs of the study live in the ``rewards`` package; ``sim`` knows
only this interface.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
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


def summed_over_ticks(reward: RewardFunction, frames: Sequence[Frame], target: Target) -> tuple[float, bool]:
    """``reward`` summed over the ticks from each of ``frames`` to the next, up to the first that terminates, and
    whether one did: each tick's ``reward`` added in order from 0.0, as the environment's step sums them.

    A reward with an ``over_ticks(frames, target)`` method of its own (``rewards.registry.Reward``: the same
    floats, faster) is asked through it, any other tick by tick. Hindsight relabelling sums stored transitions
    this way.
    """
    own = getattr(reward, "over_ticks", None)
    return own(frames, target) if own is not None else tick_by_tick(reward, frames, target)


def tick_by_tick(reward: RewardFunction, frames: Sequence[Frame], target: Target) -> tuple[float, bool]:
    """``summed_over_ticks`` by one ``reward`` call per tick, whatever methods the reward has."""
    total = 0.0
    for previous, current in zip(frames[:-1], frames[1:]):
        result = reward(previous, current, target)
        total += result.reward
        if result.terminated:
            return total, True
    return total, False


@dataclass(frozen=True)
class ReachPosition:
    """Sparse and trivial: 1 and the end when the robot is within ``tolerance_m`` of the target."""

    tolerance_m: float = 0.1

    def __call__(self, previous: Frame, current: Frame, target: Target) -> RewardResult:
        robot = current.blue[0]
        reached = math.hypot(target.x - robot.x, target.y - robot.y) <= self.tolerance_m
        reward = 1.0 if reached else 0.0
        return RewardResult(reward, reached, {"reached": reward})
