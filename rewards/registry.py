"""The reward variants by name, and binding one to its parameters for the environment."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rewards import variants
from rewards.time_to_go import time_to_go
from rewards.measures import measure
from rewards.params import RewardParams
from sim.entities import Frame, Target
from sim.reward import RewardResult, tick_by_tick

RewardVariant = Callable[[Frame, Frame, Target, RewardParams], RewardResult]

# Adding a design: write its function in rewards/variants.py and add one line here.
VARIANTS: dict[str, RewardVariant] = {
    "initial": variants.initial,
    "angle_adjust_radius": variants.angle_adjust_radius,
    "angle_none": variants.angle_none,
    "angle_full_path": variants.angle_full_path,
    "velocity_tolerance": variants.velocity_tolerance,
    "velocity_reward": variants.velocity_reward,
    "velocity_terminal": variants.velocity_terminal,
    "final": variants.final,
    "time_to_go": time_to_go,  # not the thesis's: charges time (rewards/time_to_go.py)
}


THESIS_VARIANTS = ("initial", "angle_adjust_radius", "angle_none", "angle_full_path", "velocity_tolerance",
                   "velocity_reward", "velocity_terminal", "final")
"""The thesis's eight designs, in its order (the ablation's); ``VARIANTS`` has ours after them."""


class UnknownVariantError(ValueError):
    """No reward variant has this name."""


@dataclass(frozen=True)
class Reward:
    """A reward variant bound to its parameters: what ``SSLPathPlanningEnv(reward=...)`` takes.

    ``params.success_bonus`` (0 by default, as in the thesis) is added to the
    ``terminal`` term of the step that ends the episode, the same for every design.
    """

    name: str
    params: RewardParams
    variant: RewardVariant

    def __call__(self, previous: Frame, current: Frame, target: Target) -> RewardResult:
        result = self.variant(previous, current, target, self.params)
        bonus = self.params.success_bonus
        if bonus and result.terminated:
            terms = dict(result.terms)
            terms["terminal"] = terms.get("terminal", 0.0) + bonus
            return RewardResult(result.reward + bonus, True, terms)
        return result

    def over_ticks(self, frames: Sequence[Frame], target: Target) -> tuple[float, bool]:
        """The reward summed over the ticks from each frame to the next, up to the first that terminates, and
        whether one did: the floats of calling this reward tick by tick and adding each ``reward`` in order from
        0.0, as the environment's step sums them.

        Hindsight relabelling sums each stored transition's ticks once per relabelled goal. A design written on
        errors (``rewards.variants.on_errors``, every design of the thesis) is applied through its rule, each
        frame measured once; any other through the frame-level call.
        """
        rule = getattr(self.variant, "by_errors", None)
        if rule is None:
            return tick_by_tick(self, frames, target)
        total = 0.0
        params, bonus = self.params, self.params.success_bonus
        last = measure(frames[0], target)
        for frame in frames[1:]:
            now = measure(frame, target)
            result = rule(last, now, params)
            if result.terminated:
                total += result.reward + bonus if bonus else result.reward
                return total, True
            total += result.reward
            last = now
        return total, False


def names() -> list[str]:
    """The valid variant names: the thesis's eight in its order, then ours."""
    return list(VARIANTS)


def get(name: str, params: RewardParams | Mapping[str, Any] | None = None) -> Reward:
    """The variant ``name`` bound to ``params`` (a RewardParams, a mapping of overrides, or defaults)."""
    try:
        variant = VARIANTS[name]
    except KeyError:
        raise UnknownVariantError(
            f"unknown reward variant {name!r}; valid variants: {', '.join(VARIANTS)}"
        ) from None
    if params is None:
        params = RewardParams()
    elif not isinstance(params, RewardParams):
        params = RewardParams.from_mapping(params)
    return Reward(name, params, variant)
