"""The bang-bang follower drives the real environment (direct approach) to targets at rest and moving."""

import math

import numpy as np
import pytest

from sim.arrival import THESIS_TOLERANCES, arrived
from sim.bangbang import BangBangLimits
from sim.control import Motion
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.follow import FollowGains, follow_bangbang
from sim.limits import measure_limits

VELOCITY_TOLERANCE_M_S = THESIS_TOLERANCES.speed_m_s


def drive(start: Robot, target: Target, max_steps: int = 200) -> tuple[int, Robot]:
    """Follow until the task's tolerances all hold; the step count and the robot then."""
    env = SSLPathPlanningEnv(approach="direct", ball_collides=False)
    env.reset(seed=0, options={"frame": Frame(0.0, Ball(0.0, 1.5), (start,)), "target": target})
    limits = measure_limits(math.atan2(3.8, 5.8)).bangbang()
    for step in range(1, max_steps + 1):
        motion = follow_bangbang(env.frame.blue[0], target, limits)
        env.step(np.array([motion.v_x / 2.5, motion.v_y / 2.5, motion.omega / 10.0], dtype=np.float32))
        robot = env.frame.blue[0]
        if arrived(robot, target):
            return step, robot
    return max_steps + 1, env.frame.blue[0]


def test_from_rest_to_a_target_at_rest():
    steps, robot = drive(Robot(0, False, -2.0, -1.0, 0.0), Target(1.5, 0.5, 1.0))
    assert steps <= 120, "3.8 m should take about 2.3 s"
    assert math.hypot(robot.v_x, robot.v_y) <= VELOCITY_TOLERANCE_M_S


def test_arrives_at_a_non_zero_target_velocity():
    target = Target(1.0, 0.8, -0.5, 1.2, -1.0)
    steps, robot = drive(Robot(0, False, -2.0, -1.0, math.pi), target)
    assert steps <= 120
    assert math.hypot(robot.v_x - 1.2, robot.v_y + 1.0) <= VELOCITY_TOLERANCE_M_S


def test_heading_loop_is_capped_and_the_motion_is_field_frame():
    limits = BangBangLimits(2.0, 2.5)
    motion = follow_bangbang(Robot(0, False, 0.0, 0.0, math.pi), Target(2.0, 0.0, 0.0), limits)
    assert isinstance(motion, Motion)
    assert abs(motion.omega) == pytest.approx(10.0)  # 5 * pi capped
    assert motion.v_x > 0.0 and motion.v_y == pytest.approx(0.0, abs=1e-9)


def test_limits_are_measured_deterministically_and_capped():
    first = measure_limits(0.3, 2.5)
    again = measure_limits.__wrapped__(0.3, 2.5)  # bypass the cache: a fresh world
    assert first == again
    assert first.reachable_speed_m_s == 2.5
    assert measure_limits(0.0).peak_acceleration_m_s2 == pytest.approx(3.45, abs=0.01)  # rSim's forward peak
    assert measure_limits(0.0, 10.0).reachable_speed_m_s == pytest.approx(4.66, abs=0.01)  # the wheels' limit


def test_bad_gains_and_limits_raise():
    with pytest.raises(ValueError, match="angle_kp must be positive"):
        FollowGains(angle_kp=0.0)
    with pytest.raises(ValueError, match="speed_cap_m_s must be positive"):
        measure_limits(0.0, -1.0)


@pytest.mark.parametrize("gains", [FollowGains(), FollowGains(lookahead_s=0.2),
                                   FollowGains(heading="travel_either", turn_distance_m=0.15)],
                         ids=["default", "one action ahead", "travel heading"])
def test_follow_bangbang_many_gives_each_pairs_motion_to_the_bit(gains):
    from sim.follow import follow_bangbang_many

    rng = np.random.default_rng(4)
    limits = BangBangLimits(2.353, 2.5)
    robots = [Robot(0, False, *rng.uniform(-3.0, 3.0, 2), rng.uniform(-3.1, 3.1), *rng.uniform(-2.5, 2.5, 2))
              for _ in range(300)]
    targets = [Target(*rng.uniform(-3.0, 3.0, 2), rng.uniform(-3.1, 3.1), *rng.uniform(-2.7, 2.7, 2))
               for _ in range(300)]  # some faster than the limit: aimed at scaled down
    robots = [Robot(0, False, *map(float, robot[2:])) for robot in robots]
    targets = [Target(*map(float, target)) for target in targets]
    expected = np.array([tuple(follow_bangbang(robot, target, limits, gains)) for robot, target in zip(robots, targets)])
    assert follow_bangbang_many(robots, targets, limits, gains).tobytes() == expected.tobytes()
