"""A design that charges time: each tick costs its duration, shaped by the bang-bang time still to go.

Not the thesis's. The thesis's designs pay progress, never time, and a planner
trained on them moves away from a time-optimal base (docs/defaults.md section
10). This one pays, per 25 ms tick and times ``K_TIME`` (per second),

    T(previous) - progress_discount * T(current) - tick

where ``T`` is the time the bang-bang trajectory (``sim.bangbang.plan`` at
``time_plan_acceleration_m_s2`` and ``max_velocity_m_s``, ending its last ramp
within ``time_position_slack_m`` per axis of the target, as the follower plans)
takes from the robot's position and velocity to the target's, or the turn still
to make at
``time_max_angular_velocity_rad_s`` beyond the angle tolerance, whichever is
longer; ``T`` is 0 on the terminal step (within the distance, angle and velocity
tolerances, as ``final``'s last branch). Summed over an episode the shaping
terms telescope (potential-based shaping, Ng, Harada and Russell 1999, with
Phi = -T): the return is ``K_TIME`` times the first state's planned time less
the time taken, plus the success bonus, so the best policy arrives soonest, and
a tick that follows the plan exactly is paid about 0. A correction to the
bang-bang follower (the residual approach) is paid, tick by tick, the time it
saves or loses against the plan.
"""

from __future__ import annotations

from rewards.measures import errors
from rewards.params import RewardParams
from sim.bangbang import BangBangLimits, plan_time_s
from sim.entities import Frame, Target
from sim.follow import clamp_target_velocity
from sim.reward import RewardResult

TICK_S = 0.025
"""One environment tick: what each tick is charged."""

_recent: list[tuple[Frame, Target, RewardParams, float]] = []
"""The last two frames' times to go, with the target and params they were planned for (by identity: a tick's
previous frame is the one planned as current a tick before, so ``time_to_go`` looks it up first and each frame is
planned once)."""


def planned_time_s(frame: Frame, target: Target, params: RewardParams) -> float:
    """``T``: the bang-bang time from the controlled robot's state to the target's, or the turn beyond the
    angle tolerance at the angular limit, whichever is longer (s)."""
    for kept_frame, kept_target, kept_params, kept in _recent:
        if kept_frame is frame and kept_target is target and kept_params is params:
            return kept
    robot = frame.blue[0]
    limits = BangBangLimits(params.time_plan_acceleration_m_s2, params.max_velocity_m_s)
    goal = clamp_target_velocity(target, limits)  # as the follower aims: a target speed over the limit scaled to it
    travel = plan_time_s((robot.x, robot.y), (robot.v_x, robot.v_y), (goal.x, goal.y), (goal.v_x, goal.v_y), limits,
                         position_slack_m=params.time_position_slack_m)
    turn = max(0.0, errors(frame, target).angle_rad - params.angle_tolerance_rad) / params.time_max_angular_velocity_rad_s
    result = max(travel, turn)
    _recent[:] = [*_recent[-1:], (frame, target, params, result)]
    return result


def time_to_go(previous: Frame, current: Frame, target: Target, params: RewardParams) -> RewardResult:
    """Each tick charged its duration, shaped by the bang-bang time to go (see the module docstring).

    Terminal within the distance, angle and velocity tolerances (``final``'s
    terminal state); its one term, ``time``, is the total.
    """
    now = errors(current, target)
    terminated = (now.distance_m <= params.distance_tolerance_m and now.velocity_m_s <= params.velocity_tolerance_m_s
                  and now.angle_rad <= params.angle_tolerance_rad)
    # The previous frame first: it is the last tick's current one, still remembered (planned first, the current
    # frame would push it out of ``_recent`` and every frame would be planned twice).
    before = planned_time_s(previous, target, params)
    remaining = 0.0 if terminated else planned_time_s(current, target, params)
    value = params.k_time * (before - params.progress_discount * remaining - TICK_S)
    return RewardResult(value, terminated, {"time": value})
