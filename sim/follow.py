"""A follower of the bang-bang trajectory: the no-learning planner at the physical limit.

Stateless, model-predictive: every step it plans the time-optimal trajectory
(``sim.bangbang.plan``) from the robot's *current* position and velocity to
the target's position and velocity, and commands

* feed-forward: the plan's velocity one step ahead, ``v_plan(dt)``. The drive
  reaches a commanded velocity as fast as its torque allows, so commanding the
  velocity the plan has at the end of the step makes the robot accelerate along
  the plan during the step;
* plus a proportional correction, ``position_kp`` times the gap between the
  plan's position one step ahead and where a uniform ramp from the current
  velocity to the feed-forward velocity would end. Along a bang-bang segment
  the ramp *is* the plan and the gap is zero; it is not where a switch of the
  plan or the arrival falls inside a 25 ms step, which the step cannot follow
  exactly, and there it pulls the robot onto the plan's position.

Replanning from the measured state absorbs every tracking error (a direction
with less acceleration than planned, rotation sharing the motors' torque) at
the next step, which is why no memory is needed. The heading is corrected by a
P loop capped at the angular limit, like ``sim.control.go_to_point``'s, towards
the target angle (``heading="target"``, the default) or, until the robot is
within ``turn_distance_m`` of the target, along the line to the target: front
first (``"travel_front"``) or whichever end of the robot is nearer
(``"travel_either"``). This robot accelerates fastest straight ahead or back
(3.455 m/s^2 against 2.27-2.95 in other directions), so facing the way it goes
and turning at the end can beat holding the target angle all the way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.bangbang import BangBangLimits, Trajectory2D, plan, states_at_many
from sim.control import Motion
from sim.entities import Robot, Target
from sim.geometry import smallest_angle_diff, smallest_angle_diffs

STEP_S = 0.025
"""The environment's step: the follower looks this far ahead."""
HEADING_MODES = ("target", "travel_front", "travel_either")
"""Where the follower points the robot on the way; see the module docstring."""


@dataclass(frozen=True)
class FollowGains:
    """Gains of the follower; see the module docstring for what each corrects."""

    position_kp: float = 10.0
    """1/s: velocity correction per metre of gap between plan and ramp one step ahead."""
    angle_kp: float = 5.0
    """1/s: the heading loop's gain, ``sim.control.ControlParams.angle_kp``'s default."""
    max_angular_velocity_rad_s: float = 10.0
    """Cap on the commanded angular velocity (the robot's max_w)."""
    lookahead_s: float = STEP_S
    """How far ahead the feed-forward velocity is read: one environment step."""
    position_slack_m: float = 0.02
    """Per axis: how far from the target a plan may end its last ramp instead of looping back.

    Time-optimal plans ride the edge where a millimetre of lead (observation
    noise, a 25 ms step) turns "ramp to the target velocity" into "go past, come
    back, run up again", seconds longer. Within this slack the planner keeps the
    ramp (``sim.bangbang.plan``'s ``position_slack_m``); 0.02 m per axis stays
    well inside the task's 0.10 m distance tolerance. On 60 random targets with
    random target velocities it lifts success from 0.78 (no slack) to 0.97.
    """

    heading: str = "target"
    """One of ``HEADING_MODES``: hold the target angle, or face along the line to the target."""
    turn_distance_m: float = 0.0
    """With a travel heading: within this distance of the target, turn to the target angle."""

    def __post_init__(self) -> None:
        if self.heading not in HEADING_MODES:
            raise ValueError(f"FollowGains.heading must be one of {', '.join(HEADING_MODES)}, got {self.heading!r}")
        for label in ("angle_kp", "max_angular_velocity_rad_s", "lookahead_s"):
            value = getattr(self, label)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"FollowGains.{label} must be positive and finite, got {value!r}")
        for label in ("position_kp", "position_slack_m", "turn_distance_m"):
            value = getattr(self, label)
            if not (value >= 0.0 and math.isfinite(value)):
                raise ValueError(f"FollowGains.{label} must be non-negative and finite, got {value!r}")


def clamp_target_velocity(target: Target, limits: BangBangLimits) -> Target:
    """The target with its velocity scaled down to the speed limit, if it asks for more."""
    speed = math.hypot(target.v_x, target.v_y)
    if speed <= limits.max_velocity_m_s:
        return target
    scale = limits.max_velocity_m_s / speed
    return target._replace(v_x=target.v_x * scale, v_y=target.v_y * scale)


def heading_goal(robot: Robot, target: Target, gains: FollowGains) -> float:
    """The heading the follower turns to now (``FollowGains.heading``)."""
    if gains.heading == "target":
        return target.theta
    dx, dy = target.x - robot.x, target.y - robot.y
    if math.hypot(dx, dy) <= gains.turn_distance_m:
        return target.theta
    travel = math.atan2(dy, dx)
    if gains.heading == "travel_either" and abs(smallest_angle_diff(robot.theta, travel)) > 0.5 * math.pi:
        return math.remainder(travel + math.pi, 2.0 * math.pi)  # back first: the nearer end
    return travel


def follow_bangbang(
    robot: Robot, target: Target, limits: BangBangLimits, gains: FollowGains | None = None
) -> Motion:
    """The field-frame motion that follows the time-optimal trajectory from ``robot`` to ``target``.

    A target velocity above ``limits.max_velocity_m_s`` is aimed at scaled down
    to the limit (the planner refuses what the robot cannot reach).
    """
    gains = gains or FollowGains()
    goal = clamp_target_velocity(target, limits)
    trajectory = plan(
        (robot.x, robot.y), (robot.v_x, robot.v_y), (goal.x, goal.y), (goal.v_x, goal.v_y), limits,
        position_slack_m=gains.position_slack_m,
    )
    return _command(robot, target, trajectory, gains)


def follow_bangbang_many(
    robots: Sequence[Robot], targets: Sequence[Target], limits: BangBangLimits, gains: FollowGains | None = None
) -> np.ndarray:
    """``follow_bangbang`` for each (robot, target) pair as an (n, 3) array of <v_x, v_y, omega>, bit for bit.

    The plans are made together (``sim.bangbang.states_at_many``), several
    times faster than one ``follow_bangbang`` call per pair.
    """
    if len(robots) != len(targets):
        raise ValueError(f"follow_bangbang_many needs as many robots as targets, got {len(robots)} and {len(targets)}")
    return follow_commands(
        np.array([(robot.x, robot.y) for robot in robots], dtype=float).reshape(-1, 2),
        np.array([(robot.v_x, robot.v_y) for robot in robots], dtype=float).reshape(-1, 2),
        np.array([robot.theta for robot in robots], dtype=float),
        np.array([(target.x, target.y) for target in targets], dtype=float).reshape(-1, 2),
        np.array([(target.v_x, target.v_y) for target in targets], dtype=float).reshape(-1, 2),
        np.array([target.theta for target in targets], dtype=float),
        limits, gains or FollowGains(),
    )


def follow_commands(
    robots_xy: np.ndarray, robots_v: np.ndarray, robots_theta: np.ndarray,
    targets_xy: np.ndarray, targets_v: np.ndarray, targets_theta: np.ndarray,
    limits: BangBangLimits, gains: FollowGains,
) -> np.ndarray:
    """``follow_bangbang_many`` on arrays: (n, 2) positions and velocities and (n,) headings of robots and targets."""
    speeds = np.array([math.hypot(v_x, v_y) for v_x, v_y in targets_v.tolist()], dtype=float).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):  # a target at rest: its row keeps its velocity
        scales = limits.max_velocity_m_s / speeds  # clamp_target_velocity's, for the rows over the limit
        goals_v = np.where((speeds <= limits.max_velocity_m_s)[:, None], targets_v, targets_v * scales[:, None])
    lead = gains.lookahead_s
    planned_xy, planned_v = states_at_many(robots_xy, robots_v, targets_xy, goals_v, limits, lead,
                                           position_slack_m=gains.position_slack_m)
    ramps = robots_xy + 0.5 * (robots_v + planned_v) * lead
    commands_v = planned_v + gains.position_kp * (planned_xy - ramps)
    cap = gains.max_angular_velocity_rad_s
    if gains.heading == "target":
        goals = np.asarray(targets_theta, dtype=float).reshape(-1)
    else:
        goals = np.array([heading_goal(Robot(0, False, x, y, theta), Target(target_x, target_y, target_theta), gains)
                          for (x, y), theta, (target_x, target_y), target_theta in zip(
                              robots_xy.tolist(), robots_theta.tolist(), targets_xy.tolist(), targets_theta.tolist())],
                         dtype=float).reshape(-1)
    # smallest_angle_diff and the cap element-wise: fmod is exact, and the rest is the same additions and products
    omegas = np.maximum(-cap, np.minimum(cap, gains.angle_kp * smallest_angle_diffs(robots_theta, goals)))
    return np.column_stack([commands_v, omegas])


def _command(robot: Robot, target: Target, trajectory: Trajectory2D, gains: FollowGains) -> Motion:
    """The follower's motion along ``trajectory``: feed-forward, position correction, heading loop."""
    lead = gains.lookahead_s
    x, y, v_x, v_y = trajectory.state_at(lead)
    ramp_x = robot.x + 0.5 * (robot.v_x + v_x) * lead
    ramp_y = robot.y + 0.5 * (robot.v_y + v_y) * lead
    v_x += gains.position_kp * (x - ramp_x)
    v_y += gains.position_kp * (y - ramp_y)
    omega = gains.angle_kp * smallest_angle_diff(robot.theta, heading_goal(robot, target, gains))
    cap = gains.max_angular_velocity_rad_s
    return Motion(v_x, v_y, max(-cap, min(cap, omega)))
