"""Which target states a robot can reach: the feasibility filter of random targets.

A target state <s_x, s_y, v_x, v_y> with a non-zero velocity is not always
reachable: a target next to the field line that moves towards it at 2 m/s
needs a run-up, and the run-up may lie outside the field (the thesis's
reason, chapter 5.3, why its planners did not converge). ``ReachableTargets``
asks the time-optimal generator (``sim.bangbang.plan``) for the trajectory
from the start at rest to the target's position and velocity, under the
limits a bang-bang follower plans with, and accepts the target when

* the trajectory, sampled every ``sample_s`` (one 25 ms tick), keeps the
  robot's centre ``inset_m`` inside the field lines, and
* it arrives within ``time_limit_s``.

It is conservative in one way only: a slower route that stays inside where
the time-optimal one does not is rejected. A target it accepts, a planner at
those limits can reach (the bang-bang follower does, ``study bangbang``).
Pure math on floats, no randomness: what the environment draws and rejects
is a function of its seed alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.bangbang import BangBangLimits, plan
from sim.entities import Robot, Target
from sim.field import Field

TICK_S = 0.025
"""The environment's control tick: the trajectory is checked at this spacing."""


@dataclass(frozen=True)
class ReachableTargets:
    """Accepts a target state when its time-optimal trajectory from rest stays on the field and in time."""

    field: Field
    """Where the robot's centre must stay: inside its field lines."""
    limits: BangBangLimits
    """The planner's acceleration and speed (``sim.limits.measure_limits(...).bangbang()``)."""
    time_limit_s: float
    """The latest arrival accepted (an episode's time limit)."""
    inset_m: float = 0.0
    """How far inside the field lines the centre must stay (0: on the lines is inside)."""
    sample_s: float = TICK_S
    """Spacing of the checked trajectory points."""

    def __post_init__(self) -> None:
        for label in ("time_limit_s", "sample_s"):
            value = getattr(self, label)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"ReachableTargets.{label} must be positive and finite, got {value!r}")
        if not (self.inset_m >= 0.0 and math.isfinite(self.inset_m)):
            raise ValueError(f"ReachableTargets.inset_m must be non-negative and finite, got {self.inset_m!r}")

    def arrival_s(self, start: Robot, target: Target) -> float | None:
        """The time-optimal arrival, s, or None when the target is unreachable (see the module docstring)."""
        speed = math.hypot(target.v_x, target.v_y)
        if speed > self.limits.max_velocity_m_s:
            return None
        trajectory = plan((start.x, start.y), (start.v_x, start.v_y), (target.x, target.y),
                          (target.v_x, target.v_y), self.limits)
        total = trajectory.total_time_s
        if not (total <= self.time_limit_s):  # inf included
            return None
        _, positions, _ = trajectory.sample(self.sample_s)
        hx = self.field.half_length_m - self.inset_m
        hy = self.field.half_width_m - self.inset_m
        if (abs(positions[:, 0]) > hx).any() or (abs(positions[:, 1]) > hy).any():
            return None
        return total

    def __call__(self, start: Robot, target: Target) -> bool:
        """Whether ``target`` is reachable from ``start``."""
        return self.arrival_s(start, target) is not None
