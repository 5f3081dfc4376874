"""The action types on their own, and as the environment composes them."""

import math

import numpy as np
import pytest

from sim.action import ActionType, ControlAction, DirectAction, action_factory
from sim.control import ControlParams, go_to_point, to_robot_command
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.field import get_field
from sim.options import APPROACHES, EnvOptions

FIELD = get_field("hardware")  # half length 3 m, half width 2 m
PARAMS = ControlParams()
GOAL = Target(1.5, -0.5, 1.0, 0.4, -0.2)


@pytest.mark.parametrize(("action_type", "size"), [
    (ControlAction(FIELD, 2.5, PARAMS), 5),
    (DirectAction(2.5, 10.0), 3),
])
def test_each_action_type_has_its_box(action_type, size):
    space = action_type.space
    assert space.shape == (size,) and space.dtype == np.float32
    assert np.all(space.low == -1.0) and np.all(space.high == 1.0)


def test_validated_clips_to_the_box_and_refuses_wrong_shapes_and_nan():
    direct = DirectAction(2.5, 10.0)
    assert direct.validated(np.array([2.0, -3.0, 0.5])) == [1.0, -1.0, 0.5]
    assert all(type(v) is float for v in direct.validated(np.array([0.1, 0.2, 0.3], dtype=np.float32)))
    with pytest.raises(ValueError, match=r"shape \(3,\) for approach 'direct', got \(5,\)"):
        direct.validated(np.zeros(5))
    with pytest.raises(ValueError, match="NaN or inf"):
        direct.validated(np.array([0.0, math.inf, 0.0]))


def test_control_action_in_field_coordinates_scales_by_the_half_field_and_the_speed():
    action = ControlAction(FIELD, 2.5, PARAMS, origin="field")
    target = action.control_target([0.5, -0.25, 0.2, -0.4, 0.5], GOAL)
    assert target == pytest.approx(Target(1.5, -0.5, 0.5 * math.pi, 0.5, -1.0))


def test_control_action_from_the_target_adds_the_offsets_to_it():
    action = ControlAction(FIELD, 2.5, PARAMS, origin="target")
    assert action.control_target([0.0] * 5, GOAL) == GOAL  # action 0: the target itself
    target = action.control_target([0.5, -0.25, 0.2, -0.4, 0.5], GOAL)
    assert target == pytest.approx(Target(1.5 + 1.5, -0.5 - 0.5, 1.0 + 0.5 * math.pi, 0.4 + 0.5, -0.2 - 1.0))


@pytest.mark.parametrize("origin", ["field", "target"])
def test_control_action_inverts_control_target_and_refuses_what_lies_outside(origin):
    action = ControlAction(FIELD, 2.5, PARAMS, origin=origin)
    values = [0.25, -0.5, 0.2, -0.4, 0.5]
    back = action.action(action.control_target(values, GOAL), GOAL)
    np.testing.assert_allclose(back, values, atol=1e-6)
    assert action.action(Target(10.0, 0.0, 0.0), GOAL) is None  # 10 m: beyond every action


def test_control_action_commands_what_the_control_makes_of_its_target():
    action = ControlAction(FIELD, 2.5, PARAMS)
    robot = Robot(0, False, -1.0, 0.5, 0.3, 0.2, 0.0, 0.0)
    expected = to_robot_command(go_to_point(robot, GOAL, PARAMS), robot.theta)
    assert action.command([0.0] * 5, robot, GOAL) == expected


def test_direct_action_caps_the_speed_and_rotates_into_the_robot():
    direct = DirectAction(2.5, 10.0)
    motion = direct.motion([1.0, 1.0, -0.5])
    assert math.hypot(motion.v_x, motion.v_y) == pytest.approx(2.5)
    assert motion.v_x == pytest.approx(2.5 / math.sqrt(2)) and motion.omega == -5.0
    assert direct.motion([0.4, -0.2, 0.0])[:2] == pytest.approx((1.0, -0.5))  # under the cap: as asked
    command = direct.command([1.0, 0.0, 0.1], Robot(0, False, 0.0, 0.0, math.pi / 2), None)
    assert command.v_x == pytest.approx(0.0, abs=1e-12) and command.v_y == pytest.approx(-2.5)  # field +x: its right
    assert command.omega == pytest.approx(1.0)
    assert direct.control_target([1.0, 0.0, 0.0], GOAL) is None


def test_unknown_origin_is_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match="control_action_origin 'robot'; valid control action origins: field, target"):
        ControlAction(FIELD, 2.5, PARAMS, origin="robot")


def test_factory_builds_one_action_type_per_approach():
    kinds = {approach: type(action_factory(EnvOptions(approach=approach))) for approach in APPROACHES}
    assert kinds == {"control": ControlAction, "direct": DirectAction}
    assert all(issubclass(kind, ActionType) and kind.approach == name for name, kind in kinds.items())
    control = action_factory(EnvOptions(control_action_origin="target", max_velocity_m_s=2.0))
    assert control.origin == "target" and control.max_velocity_m_s == 2.0 and control.field is FIELD


@pytest.mark.parametrize("origin", ["field", "target"])
def test_the_environment_acts_through_its_action_type(origin):
    env = SSLPathPlanningEnv(approach="control", control_action_origin=origin)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -2.0, 0.5, 0.3),))
    env.reset(options={"frame": start, "target": GOAL})
    robot = env.perceived_frame.blue[0]
    action = np.array([0.1, -0.25, 0.2, 0.0, -0.1], dtype=np.float32)
    values = env.action_type.validated(action)
    expected_target = env.action_type.control_target(values, GOAL)
    expected_command = env.action_type.command(values, robot, expected_target)
    info = env.step(action)[4]
    assert info["control_target"] == expected_target and info["command"] == expected_command
    assert env.action_space == env.action_type.space
