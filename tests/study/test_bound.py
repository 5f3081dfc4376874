"""The bound in the study: bound_ms, the bang-bang policy on the direct env, the diagonal's limits."""

import math

import numpy as np
import pytest

from sim.entities import Robot, Target
from sim.env import SSLPathPlanningEnv
from study.bound import DIAGONAL_DIRECTION_RAD, bangbang_policy, bound_ms, diagonal_limits, observed_robot


@pytest.fixture(scope="module")
def env():
    environment = SSLPathPlanningEnv(approach="direct", ball_collides=False)
    environment.reset(seed=3)
    return environment


def test_diagonal_limits_are_measured_along_the_diagonal(env):
    limits = diagonal_limits(env)
    assert DIAGONAL_DIRECTION_RAD == pytest.approx(math.radians(33.23), abs=1e-3)
    assert limits.max_velocity_m_s == env.max_velocity_m_s  # the robot reaches the cap there
    assert 2.0 < limits.max_acceleration_m_s2 < 3.45  # below the forward peak: the wheels sit at an angle


def test_bound_on_the_diagonal_is_the_straight_line_closed_form(env):
    limits = diagonal_limits(env)
    d = math.hypot(5.8, 3.8)
    closed = d / limits.max_velocity_m_s + limits.max_velocity_m_s / limits.max_acceleration_m_s2
    for heading in (0.0, math.pi):  # translational: the heading does not enter
        value = bound_ms(Robot(0, False, -2.9, -1.9, heading), Target(2.9, 1.9, 0.0), limits)
        assert value == pytest.approx(1000.0 * closed, abs=1.0)


def test_bound_to_a_moving_target_is_shorter_than_to_rest_when_running_through(env):
    limits = diagonal_limits(env)
    start = Robot(0, False, -2.0, 0.0, 0.0)
    assert bound_ms(start, Target(1.0, 0.0, 0.0, 2.0, 0.0), limits) < bound_ms(start, Target(1.0, 0.0, 0.0), limits)


def test_policy_action_is_the_direct_approach_scaled_action(env):
    observation, _ = env.reset(seed=4)
    robot = observed_robot(observation, env)
    assert (robot.x, robot.y) == pytest.approx((env.frame.blue[0].x, env.frame.blue[0].y), abs=1e-5)
    action = bangbang_policy(observation, env)
    assert action.shape == (3,) and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0 + 1e-6)


def test_policy_refuses_the_control_approach():
    environment = SSLPathPlanningEnv(approach="control")
    observation, _ = environment.reset(seed=0)
    with pytest.raises(ValueError, match="direct approach"):
        bangbang_policy(observation, environment)
