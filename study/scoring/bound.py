"""The study's yardsticks: a run's lower bound, and the followers that bracket the optimum from above.

``bound_ms`` is ``sim.lower_bound``'s time from a run's start state to its
completion set (within the evaluation's distance and speed tolerances of the
target), under the envelope measured on the simulator (``envelope``: the
largest translational acceleration in any direction relative to any heading,
at any speed and with any rotation, 3.46 m/s^2 on rSim's robot, and the
command's speed cap, 2.5 m/s). No policy on this simulator can complete a run
sooner; why, and what the bound leaves out (the turn, the heading tolerance,
the weaker directions), is in ``sim.lower_bound``'s docstring. It is 3400.3 ms
on the diagonal, for both start headings.

From above, two planners that read the state as every other planner does
(the perceived frame, ``sim.perception``) and act in the direct approach:

* ``bangbang_policy``: the bang-bang follower (``sim.follow``) with the limits
  measured along the diagonal at heading 0 (2.353 m/s^2), holding the target
  angle: the ``bangbang`` stages;
* ``follower_policy(limits, gains)``: any follower strategy; ``study.scoring.bestknown``
  searches a small grid of them (face the direction of travel, turn to the
  target angle at a searched distance, plan with a searched acceleration) for
  the best known planner.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from sim.bangbang import BangBangLimits
from sim.entities import Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.field import Field
from sim.follow import FollowGains, follow_bangbang
from sim.limits import Envelope, measure_envelope, measure_limits
from sim.lower_bound import lower_bound_s

Policy = Callable[[np.ndarray, SSLPathPlanningEnv], np.ndarray]


def envelope(env: SSLPathPlanningEnv) -> Envelope:
    """The environment's robot's envelope (cached per process), speeds capped where the commands cap them."""
    cap = max(env.max_velocity_m_s, env.control_params.max_velocity_m_s)
    return measure_envelope(cap, env.world.robot_spec)


def bound_ms(start: Robot, target: Target, distance_tolerance_m: float, speed_tolerance_m_s: float,
             limits: Envelope) -> float:
    """The lower bound, ms, from ``start`` to within the tolerances of ``target`` (``sim.lower_bound``)."""
    seconds = lower_bound_s(start, target, distance_tolerance_m, speed_tolerance_m_s,
                            limits.max_acceleration_m_s2, limits.max_speed_m_s)
    return round(seconds * 1000.0, 3)


def diagonal_direction_rad(field: Field) -> float:
    """The diagonal's direction as a robot at heading 0 sees it: about 33.2 degrees on the 6 x 4 m field."""
    return field.diagonal_direction_rad


def diagonal_limits(env: SSLPathPlanningEnv) -> BangBangLimits:
    """The limits measured along the diagonal at heading 0, speeds capped at ``max_velocity_m_s``."""
    return measure_limits(diagonal_direction_rad(env.field), env.max_velocity_m_s, env.world.robot_spec).bangbang()


def follower_policy(limits: BangBangLimits | None, gains: FollowGains | None = None) -> Policy:
    """A bang-bang follower in the direct approach: plans with ``limits`` (None: the diagonal's), steers by ``gains``.

    It reads the robot's position and heading from the perceived frame and the
    target from the environment, as the no-RL baseline reads the target. It
    plans from the velocity it last commanded rather than from the perceived
    one (from the perceived one only on an episode's first step), as SSL
    planners continue their previous trajectory: the drive reaches a commanded
    velocity within a tick unless it is torque-limited, while a vision
    estimate's noise (0.057 m/s per axis in the study's perception), fed
    straight back into a time-optimal plan, made the follower take 5325 to
    5850 ms on the diagonal (noise seeds 0-2) against 3800 with exact
    perception; planning from its own command it took 3775 under the same noise. An action held for ``action_repeat`` ticks looks that far
    ahead. The returned policy keeps that one velocity between calls and so
    serves one environment at a time.
    """
    template = gains or FollowGains()
    last_command: list[tuple[float, float] | None] = [None]

    def act(observation: np.ndarray, env: SSLPathPlanningEnv) -> np.ndarray:
        if env.approach != "direct":
            raise ValueError(f"a follower acts in the direct approach, got approach {env.approach!r}")
        seen = env.perceived_frame
        robot = seen.blue[0]
        if seen.time_s == 0.0:  # a new episode
            last_command[0] = None
        if last_command[0] is not None:
            robot = robot._replace(v_x=last_command[0][0], v_y=last_command[0][1])
        held_s = env.action_repeat * env.world.step_s
        step_gains = dataclasses.replace(
            template, max_angular_velocity_rad_s=env.max_angular_velocity_rad_s, lookahead_s=held_s
        )
        plan_limits = limits if limits is not None else diagonal_limits(env)
        motion = follow_bangbang(robot, env.target, plan_limits, step_gains)
        speed = math.hypot(motion.v_x, motion.v_y)
        scale = min(1.0, env.max_velocity_m_s / speed) if speed > 0.0 else 1.0  # the env caps it likewise
        last_command[0] = (motion.v_x * scale, motion.v_y * scale)
        return np.array(
            [motion.v_x / env.max_velocity_m_s, motion.v_y / env.max_velocity_m_s,
             motion.omega / env.max_angular_velocity_rad_s],
            dtype=np.float32,
        )

    return act


bangbang_policy: Policy = follower_policy(None)
"""The bang-bang follower of the ``bangbang`` stages: the diagonal's limits, holding the target angle."""
