"""The reward's weights, tolerances and normalisation bounds, validated."""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from sim.arrival import THESIS_TOLERANCES


class RewardParamsError(ValueError):
    """A reward parameter is unknown, of the wrong type or out of range."""


NON_NEGATIVE = ("terminal_velocity_penalty", "success_bonus", "time_position_slack_m")
"""Parameters that may be 0 besides the weights ``k_*`` (every other must be positive)."""


@dataclass(frozen=True)
class RewardParams:
    """Constants of the reward designs (thesis chapter 4.2.2 and Algorithm 3).

    Tolerances default to the completion criteria of the diagonal runs
    (reference section 6: 0.10 m, 7.5 degrees, 0.20 m/s), so that what the
    agent is trained to reach is what the evaluation times. The thesis warns
    that tolerances "completely change the convergence"; these are the later
    public fork's distance and speed tolerances with the earlier version's
    angle tolerance, the tightest set under which the off-field control alone
    still completes the diagonal.

    The thesis tuned K_DISTANCE, K_ANGLE and K_VELOCITY by search and did not
    print them; all default to 1, which makes each term's largest possible
    episode total about 1 and reproduces Algorithm 2 exactly.
    """

    max_position_m: float = 3.8
    """MAX_POSITION: the field's position bound, max(W/2, L/2 + penalty depth); 3.8 m on 6 x 4."""
    max_velocity_m_s: float = 2.5
    """MAX_VELOCITY: the robot's top speed as the environment scales it."""
    distance_tolerance_m: float = THESIS_TOLERANCES.distance_m
    """DISTANCE_TOLERANCE: the target position counts as reached within this distance."""
    angle_tolerance_rad: float = THESIS_TOLERANCES.angle_rad
    """ANGLE_TOLERANCE: the target angle counts as reached within this error."""
    velocity_tolerance_m_s: float = THESIS_TOLERANCES.speed_m_s
    """VELOCITY_TOLERANCE: the target velocity counts as reached within this error (vector norm)."""
    k_distance: float = 1.0
    """K_DISTANCE: weight of the distance progress."""
    k_angle: float = 1.0
    """K_ANGLE: weight of the angle correction."""
    k_velocity: float = 1.0
    """K_VELOCITY: weight of the velocity-error progress."""
    terminal_velocity_penalty: float = 1.0
    """Constant of ``velocity_terminal``: penalty per m/s of velocity error on the terminal step."""
    success_bonus: float = 0.0
    """Paid on top of the design's own reward on the step that reaches the terminal state.

    Not in the thesis (0 reproduces it). Progress rewards make the last few
    centimetres into the tolerance worth almost nothing (Algorithm 2 pays 0
    there), so a short training budget learns to stop just outside it; a bonus
    makes arriving worth the trip."""
    angle_adjust_radius_m: float = 0.05
    """a_ar of the off-field control: ``angle_adjust_radius`` rewards the angle only inside it."""
    k_time: float = 1.0
    """K_TIME of ``time_to_go`` (not the thesis's): reward per second saved against the bang-bang plan."""
    time_plan_acceleration_m_s2: float = 2.353
    """``time_to_go``'s plan acceleration: the bang-bang follower's (measured along the diagonal, heading 0)."""
    time_position_slack_m: float = 0.0
    """``time_to_go``'s plan slack per axis (``sim.bangbang.plan``'s ``position_slack_m``; the follower plans with
    0.02): 0 plans to the exact state. A/B at rest (docs/defaults.md section 12): 0 kept a learned policy faster than
    the follower on 4 of 4 seeds, 0.02 on 1 of 4. Towards a moving target the exact plan jumps by seconds where a
    millimetre turns "ramp to the target velocity" into "go past, come back" (0.02 jumps less, not never)."""
    time_max_angular_velocity_rad_s: float = 10.0
    """``time_to_go``'s turning rate for the turn still to make (the robot's max_w)."""
    progress_discount: float = 1.0
    """Each progress term pays K * (last error - progress_discount * error), per 25 ms tick.

    1 is the thesis's plain difference. Below 1 it is potential-based shaping
    (Ng, Harada and Russell 1999: gamma * Phi(s') - Phi(s), with Phi = -K *
    error) at a per-tick discount: the shaping then leaves the best policy that
    of the success bonus alone, the fastest arrival, where the plain difference
    also pays for being near the target sooner (it favours driving straight at
    a moving target over the detour that meets it at speed)."""

    def __post_init__(self) -> None:
        for spec in fields(self):
            value = getattr(self, spec.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise RewardParamsError(
                    f"reward parameter {spec.name!r} must be a number, got {type(value).__name__} {value!r}"
                )
            if not math.isfinite(value):
                raise RewardParamsError(f"reward parameter {spec.name!r} must be finite, got {value}")
            if spec.name.startswith("k_") or spec.name in NON_NEGATIVE:
                if value < 0:
                    raise RewardParamsError(f"reward parameter {spec.name!r} must be >= 0, got {value}")
            elif value <= 0:
                raise RewardParamsError(f"reward parameter {spec.name!r} must be > 0, got {value}")
        if self.progress_discount > 1.0:
            raise RewardParamsError(
                f"reward parameter 'progress_discount' must be at most 1, got {self.progress_discount}"
            )
        if self.angle_tolerance_rad >= math.pi:
            raise RewardParamsError(
                f"reward parameter 'angle_tolerance_rad' must be below pi, got {self.angle_tolerance_rad}"
            )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> RewardParams:
        """Build from a mapping (a YAML section); unknown names fail with a suggestion."""
        known = [spec.name for spec in fields(cls)]
        for name in values:
            if name not in known:
                close = difflib.get_close_matches(str(name), known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else f"; valid names: {', '.join(known)}"
                raise RewardParamsError(f"unknown reward parameter {name!r}{hint}")
        return cls(**dict(values))
