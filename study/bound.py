"""The physical limit in the study: the bang-bang bound of a run and the bang-bang policy.

``bound_ms`` is the time-optimal bang-bang time (``sim.bangbang``) from a run's
start state (position and velocity) to its target's position and velocity,
under the limits measured on the simulator along the diagonal
(``diagonal_limits``). It is computed to the target's exact point, although a
run completes within 0.10 m of it: the planner's optimum to the tolerance
circle's edge would be a few per cent shorter (0.1 m of 6.93 m on the
diagonal), so a ratio of 1.00 is not quite reachable and a ratio near 1
already means a planner at the limit. It is translational only: the target
angle and the start heading (0 or pi on the diagonal) change only how the robot
turns on the way, which these limits leave out, so both diagonal situations
share one bound. The same diagonal limits are used for random targets, whose
directions differ; the bound there is a yardstick, not a proof.

``bangbang_policy`` drives the *direct* approach's environment along that
trajectory with ``sim.follow.follow_bangbang``: its action is the field-frame
<v_x, v_y, omega> divided by the environment's scales. It reads the robot's
state from the (noisy) observation, as the learned policies do, and the target
from the environment, as the no-RL baseline does.
"""

from __future__ import annotations

import math

import numpy as np

from sim.bangbang import BangBangLimits, minimum_time_s
from sim.entities import Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.follow import FollowGains, clamp_target_velocity, follow_bangbang
from sim.limits import measure_limits

DIAGONAL_DIRECTION_RAD = math.atan2(1.9 - -1.9, 2.9 - -2.9)
"""The diagonal from (-2.9, -1.9) to (2.9, 1.9), seen by a robot at heading 0: about 33.2 degrees."""
OBSERVED_ROBOT = slice(10, 17)
"""Observation indices of the controlled robot: x, y, v_x, v_y, omega, cos, sin (sim.env's table)."""


def diagonal_limits(env: SSLPathPlanningEnv) -> BangBangLimits:
    """The limits measured along the diagonal, speeds capped at the environment's ``max_velocity_m_s``."""
    return measure_limits(DIAGONAL_DIRECTION_RAD, env.max_velocity_m_s, env.world.robot_spec).bangbang()


def bound_ms(start_robot: Robot, target: Target, limits: BangBangLimits) -> float:
    """The bang-bang minimum time, ms, from the robot's start state to the target's position and velocity.

    A target velocity above the limit is taken at the limit (``sim.follow.clamp_target_velocity``).
    """
    goal = clamp_target_velocity(target, limits)
    seconds = minimum_time_s(
        (start_robot.x, start_robot.y), (start_robot.v_x, start_robot.v_y),
        (goal.x, goal.y), (goal.v_x, goal.v_y), limits,
    )
    return round(seconds * 1000.0, 3)


def observed_robot(observation: np.ndarray, env: SSLPathPlanningEnv) -> Robot:
    """The controlled robot as the observation shows it (positions and headings carry the noise)."""
    x, y, v_x, v_y, omega, cos_t, sin_t = (float(v) for v in observation[OBSERVED_ROBOT])
    scale_p = env.field.max_position_m
    scale_v = env.max_velocity_m_s
    return Robot(0, False, x * scale_p, y * scale_p, math.atan2(sin_t, cos_t),
                 v_x * scale_v, v_y * scale_v, omega * env.max_angular_velocity_rad_s)


def bangbang_policy(observation: np.ndarray, env: SSLPathPlanningEnv) -> np.ndarray:
    """The bang-bang follower's action for the direct approach."""
    if env.approach != "direct":
        raise ValueError(f"bangbang_policy acts in the direct approach, got approach {env.approach!r}")
    # An action held for several control ticks (the env's action_repeat) must look that far ahead.
    held_s = getattr(env, "action_repeat", 1) * env.world.step_s
    gains = FollowGains(max_angular_velocity_rad_s=env.max_angular_velocity_rad_s, lookahead_s=held_s)
    motion = follow_bangbang(observed_robot(observation, env), env.target, diagonal_limits(env), gains)
    return np.array(
        [motion.v_x / env.max_velocity_m_s, motion.v_y / env.max_velocity_m_s,
         motion.omega / env.max_angular_velocity_rad_s],
        dtype=np.float32,
    )
