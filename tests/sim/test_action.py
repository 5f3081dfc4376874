"""The action types on their own, and as the environment composes them."""

import math

import numpy as np
import pytest

from sim.action import ActionType, ControlAction, DirectAction, ResidualAction, action_factory
from sim.follow import FollowGains, follow_bangbang
from sim.limits import measure_limits
from sim.control import ControlParams, go_to_point, to_robot_command
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.field import get_field
from sim.options import APPROACHES, EnvOptions

FIELD = get_field("hardware")  # half length 3 m, half width 2 m
PARAMS = ControlParams()
GOAL = Target(1.5, -0.5, 1.0, 0.4, -0.2)
LIMITS = measure_limits(FIELD.diagonal_direction_rad, 2.5).bangbang()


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


def _held_target(action, values, robot):
    return action.control_target(action.decide(values, GOAL, robot), GOAL)


def test_a_radius_shrinks_the_control_offsets_with_the_distance_left_and_leaves_the_target_alone():
    plain = ControlAction(FIELD, 2.5, PARAMS, origin="target")
    radius = ControlAction(FIELD, 2.5, PARAMS, origin="target", radius_m=0.5)
    values = [0.5, -0.25, 0.2, -0.4, 0.5]
    far = Robot(0, False, GOAL.x - 0.6, GOAL.y, 0.0)  # beyond the radius: the thesis's scales, bit for bit
    assert radius.decide(values, GOAL, far) == values and plain.decide(values, GOAL, far) is values
    assert _held_target(radius, values, far) == plain.control_target(values, GOAL)
    near = Robot(0, False, GOAL.x, GOAL.y + 0.2, 0.0)  # 0.2 m of 0.5: every offset times 0.4
    expected = Target(GOAL.x + 0.4 * 1.5, GOAL.y - 0.4 * 0.5, GOAL.theta + 0.4 * 0.5 * math.pi,
                      GOAL.v_x + 0.4 * 0.5, GOAL.v_y - 0.4 * 1.0)
    assert _held_target(radius, values, near) == pytest.approx(expected)
    on_target = Robot(0, False, GOAL.x, GOAL.y, 2.0)
    assert _held_target(radius, [1.0, -1.0, 1.0, -1.0, 1.0], on_target) == GOAL  # the control alone
    for robot in (far, near):
        back = radius.action(_held_target(radius, values, robot), GOAL, robot)
        np.testing.assert_allclose(back, values, atol=1e-6)
    assert radius.action(_held_target(radius, values, far), GOAL, near) is None  # beyond near's box
    np.testing.assert_array_equal(radius.action(GOAL, GOAL, on_target), np.zeros(5, dtype=np.float32))
    assert radius.action(GOAL._replace(x=GOAL.x + 0.01), GOAL, on_target) is None
    with pytest.raises(ValueError, match="needs the robot at the decision"):
        radius.action(GOAL, GOAL)


def test_a_radius_shrinks_the_direct_speed_after_its_cap_and_keeps_the_turn():
    plain, radius = DirectAction(2.5, 10.0), DirectAction(2.5, 10.0, radius_m=0.5)
    far, near = Robot(0, False, GOAL.x + 0.5, GOAL.y, 0.0), Robot(0, False, GOAL.x + 0.1, GOAL.y, 0.0)
    assert radius.decide([1.0, 1.0, -0.5], GOAL, far) == pytest.approx([2 ** -0.5, 2 ** -0.5, -0.5])
    assert radius.decide([0.3, -0.4, 0.7], GOAL, far) == [0.3, -0.4, 0.7]
    held = radius.decide([1.0, 1.0, -0.5], GOAL, near)  # the capped unit speed times 0.1 / 0.5
    assert math.hypot(*radius.motion(held)[:2]) == pytest.approx(0.2 * 2.5) and held[2] == -0.5
    assert plain.decide([1.0, 1.0, -0.5], GOAL, near) == [1.0, 1.0, -0.5]
    assert radius.decide([0.0, 0.0, 1.0], GOAL, near) == [0.0, 0.0, 1.0]


@pytest.mark.parametrize(("approach", "origin", "radius", "message"), [
    ("control", "field", 0.5, "needs control_action_origin 'target'"), ("control", "target", 0.0, "positive"),
    ("direct", "target", -1.0, "positive"), ("direct", "field", math.nan, "positive"),
    ("control", "target", math.inf, "positive"), ("residual", "target", 0.5, "residual_scale")])
def test_a_radius_needs_a_positive_finite_distance_and_the_target_origin_and_is_not_the_residuals(
        approach, origin, radius, message):
    with pytest.raises(ValueError, match=f"action_radius_m.*{message}|{message}.*"):
        EnvOptions(approach=approach, control_action_origin=origin, action_radius_m=radius, residual_limits=LIMITS)
    if approach != "residual":
        with pytest.raises(ValueError, match="radius_m"):
            if approach == "control":
                ControlAction(FIELD, 2.5, PARAMS, origin=origin, radius_m=radius)
            else:
                DirectAction(2.5, 10.0, radius_m=radius)


def test_the_environment_shrinks_the_offsets_by_the_robot_it_perceives_at_the_decision():
    env = SSLPathPlanningEnv(approach="control", control_action_origin="target", action_radius_m=1.0,
                             action_repeat=4)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, GOAL.x - 0.5, GOAL.y, 0.3),))
    env.reset(options={"frame": start, "target": GOAL})
    action = np.array([0.2, -0.2, 0.0, 0.0, 0.1], dtype=np.float32)
    info = env.step(action)[4]
    factor = 0.5  # the start is 0.5 m from the target, half the radius
    assert info["control_target"] == pytest.approx(GOAL._replace(
        x=GOAL.x + factor * float(action[0]) * 3.0, y=GOAL.y + factor * float(action[1]) * 2.0,
        theta=GOAL.theta + factor * float(action[4]) * math.pi))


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
    kinds = {approach: type(action_factory(EnvOptions(approach=approach, residual_limits=LIMITS)))
             for approach in APPROACHES}
    assert kinds == {"control": ControlAction, "direct": DirectAction, "residual": ResidualAction}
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


def _residual(scale=0.3):
    return ResidualAction(LIMITS, 2.5, 10.0, scale)


def test_residual_action_0_commands_the_follower_and_plans_from_its_own_last_command():
    residual = _residual()
    robot = Robot(0, False, -2.0, 0.5, 0.3, 0.4, -0.1, 0.2)
    gains = FollowGains(lookahead_s=0.025, max_angular_velocity_rad_s=10.0)
    first = follow_bangbang(robot, GOAL, LIMITS, gains)
    direct = DirectAction(2.5, 10.0)
    as_direct = np.array([first.v_x / 2.5, first.v_y / 2.5, first.omega / 10.0], dtype=np.float32)  # a policy's
    assert residual.command([0.0, 0.0, 0.0], robot, GOAL) == direct.command(direct.validated(as_direct), robot, None)
    # the next tick plans from the velocity commanded (capped at 2.5 m/s), not from the perceived one
    moved = robot._replace(x=robot.x + 0.01, v_x=9.0, v_y=9.0)
    speed = math.hypot(first.v_x, first.v_y)
    cap = min(1.0, 2.5 / speed)
    second = follow_bangbang(moved._replace(v_x=first.v_x * cap, v_y=first.v_y * cap), GOAL, LIMITS, gains)
    as_direct = np.array([second.v_x / 2.5, second.v_y / 2.5, second.omega / 10.0], dtype=np.float32)
    assert residual.command([0.0, 0.0, 0.0], moved, GOAL) == direct.command(direct.validated(as_direct), moved, None)
    residual.reset()  # a new episode plans from the perceived velocity again
    assert residual.command([0.0, 0.0, 0.0], robot, GOAL) == _residual().command([0.0, 0.0, 0.0], robot, GOAL)


def test_a_correction_offsets_only_its_own_tick_the_follower_plans_on_from_its_proposal():
    robot = Robot(0, False, -2.0, 0.5, 0.3, 0.4, -0.1, 0.2)
    moved = robot._replace(x=robot.x + 0.01, y=robot.y - 0.02)
    corrected, plain = _residual(), _residual()
    corrected.command([0.8, -0.6, 0.4], robot, GOAL)
    plain.command([0.0, 0.0, 0.0], robot, GOAL)
    # the next tick's proposal, and its command under action 0, are the uncorrected follower's
    np.testing.assert_array_equal(corrected.proposal(moved, GOAL), plain.proposal(moved, GOAL))
    assert corrected.command([0.0, 0.0, 0.0], moved, GOAL) == plain.command([0.0, 0.0, 0.0], moved, GOAL)


@pytest.mark.parametrize("scale", [0.1, 0.3, 1.0])
def test_a_residual_correction_moves_the_command_by_at_most_its_scale(scale):
    rng = np.random.default_rng(7)
    direct = DirectAction(2.5, 10.0)
    for _ in range(200):
        robot = Robot(0, False, *rng.uniform(-1.5, 1.5, 2), rng.uniform(-3, 3), *rng.uniform(-2, 2, 2),
                      rng.uniform(-5, 5))
        values = rng.uniform(-1, 1, 3).tolist()
        residual = _residual(scale)
        proposal = residual.proposal(robot, GOAL)
        residual.reset()
        command = residual.command(values, robot, GOAL)
        corrected = np.clip(proposal.astype(np.float64) + scale * np.array(values), -1, 1)
        assert command == direct.command(corrected.tolist(), robot, None)
        base = direct.motion(np.clip(proposal.astype(np.float64), -1, 1).tolist())
        moved = direct.motion(corrected.tolist())
        # the field-frame command moves by at most the scale of each maximum (the speed cap only shortens it)
        assert abs(moved.omega - base.omega) <= scale * 10.0 + 1e-9
        assert math.hypot(moved.v_x - base.v_x, moved.v_y - base.v_y) <= scale * 2.5 * math.sqrt(2) + 1e-9


def test_a_residual_correction_outside_the_box_or_not_finite_is_refused():
    residual = _residual()
    assert residual.validated(np.array([1.0, -1.0, 0.5], dtype=np.float32)) == [1.0, -1.0, 0.5]
    with pytest.raises(ValueError, match=r"residual correction must lie in \[-1, 1\].*got \[1.5, 0.0, 0.0\]"):
        residual.validated(np.array([1.5, 0.0, 0.0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        residual.validated(np.array([math.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"shape \(3,\) for approach 'residual'"):
        residual.validated(np.zeros(5))


def test_the_residual_approach_needs_its_follower_limits_and_a_sane_scale():
    with pytest.raises(ValueError, match="approach 'residual' needs residual_limits"):
        EnvOptions(approach="residual")
    for scale in (0.0, -0.3, 2.5, math.nan, True):
        with pytest.raises(ValueError, match="residual_scale must be a number in"):
            EnvOptions(approach="residual", residual_limits=LIMITS, residual_scale=scale)
    env = SSLPathPlanningEnv(approach="residual", residual_limits=LIMITS, residual_scale=0.5)
    assert env.action_type.scale == 0.5 and env.residual_limits is LIMITS and env.action_space.shape == (3,)


def test_the_environment_resets_the_residual_followers_memory_each_episode():
    env = SSLPathPlanningEnv(approach="residual", residual_limits=LIMITS, action_repeat=4)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -2.0, 0.5, 0.3),))
    first = [env.reset(options={"frame": start, "target": GOAL})[0]]
    for _ in range(5):
        first.append(env.step(np.zeros(3, dtype=np.float32))[0])
    again = [env.reset(options={"frame": start, "target": GOAL})[0]]
    for _ in range(5):
        again.append(env.step(np.zeros(3, dtype=np.float32))[0])
    np.testing.assert_array_equal(np.array(first), np.array(again))


def _heading_residual(heading_range_rad=0.5 * math.pi):
    return ResidualAction(LIMITS, 2.5, 10.0, 0.3, turn="heading", heading_range_rad=heading_range_rad)


def test_a_heading_turn_at_action_0_is_the_follower_tick_for_tick():
    robot = Robot(0, False, -2.0, 0.5, 0.3, 0.4, -0.1, 0.2)
    moved = robot._replace(x=robot.x + 0.01, y=robot.y - 0.02, theta=0.35)
    heading, omega = _heading_residual(), _residual()
    for state in (robot, moved):
        assert heading.command([0.0, 0.0, 0.0], state, GOAL) == omega.command([0.0, 0.0, 0.0], state, GOAL)


def test_a_heading_turn_moves_the_followers_heading_goal_not_its_omega():
    robot = Robot(0, False, -2.0, 0.5, 0.3, 0.4, -0.1, 0.2)
    gains = FollowGains(lookahead_s=0.025, max_angular_velocity_rad_s=10.0)
    direct = DirectAction(2.5, 10.0)
    for value, heading_range in ((0.5, 0.5 * math.pi), (-1.0, 0.5 * math.pi), (1.0, math.pi)):
        turned = GOAL._replace(theta=GOAL.theta + value * heading_range)
        motion = follow_bangbang(robot, turned, LIMITS, gains)  # the follower turning to the offset heading
        as_direct = np.array([motion.v_x / 2.5, motion.v_y / 2.5, motion.omega / 10.0], dtype=np.float32)
        expected = np.clip(as_direct.astype(np.float64) + [0.3 * 0.4, 0.3 * -0.2, 0.0], -1.0, 1.0).tolist()
        command = _heading_residual(heading_range).command([0.4, -0.2, value], robot, GOAL)
        assert command == direct.command(expected, robot, None)
    # the heading loop holds an offset goal where an omega correction is cancelled: at the target angle already,
    # half the range asks the loop to turn at its cap towards target + pi/4 (5 /s x 0.785 rad = 3.9 rad/s)
    at_angle = robot._replace(theta=GOAL.theta)
    turning = _heading_residual().command([0.0, 0.0, 0.5], at_angle, GOAL)
    held = _residual().command([0.0, 0.0, 0.0], at_angle, GOAL)
    assert turning.omega == pytest.approx(5.0 * 0.25 * math.pi, rel=1e-6) and held.omega == pytest.approx(0.0, abs=1e-9)


def test_a_bad_turn_or_heading_range_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown residual_turn 'yaw'; valid residual turns: omega, heading"):
        EnvOptions(approach="residual", residual_limits=LIMITS, residual_turn="yaw")
    for heading_range in (0.0, -1.0, 3.5, math.nan, True):
        with pytest.raises(ValueError, match=r"residual_heading_range_rad must be a number in \(0, pi\]"):
            EnvOptions(approach="residual", residual_limits=LIMITS, residual_turn="heading",
                       residual_heading_range_rad=heading_range)
    with pytest.raises(ValueError, match="unknown residual turn 'yaw'"):
        ResidualAction(LIMITS, 2.5, 10.0, 0.3, turn="yaw")
    env = SSLPathPlanningEnv(approach="residual", residual_limits=LIMITS, residual_turn="heading",
                             residual_heading_range_rad=1.0)
    assert env.action_type.turn == "heading" and env.action_type.heading_range_rad == 1.0
    assert env.residual_turn == "heading" and env.residual_heading_range_rad == 1.0


def test_a_heading_turns_velocity_correction_keeps_its_bound_and_its_offset_stays_within_the_range():
    rng = np.random.default_rng(11)
    direct = DirectAction(2.5, 10.0)
    gains = FollowGains(lookahead_s=0.025, max_angular_velocity_rad_s=10.0)
    for _ in range(100):
        robot = Robot(0, False, *rng.uniform(-1.5, 1.5, 2), rng.uniform(-3, 3), *rng.uniform(-2, 2, 2),
                      rng.uniform(-5, 5))
        values = rng.uniform(-1, 1, 3).tolist()
        command = _heading_residual().command(values, robot, GOAL)
        base = direct.motion(np.clip(_heading_residual().proposal(robot, GOAL).astype(np.float64), -1, 1).tolist())
        moved = direct.motion(_field_values(command, robot))
        assert math.hypot(moved.v_x - base.v_x, moved.v_y - base.v_y) <= 0.3 * 2.5 * math.sqrt(2) + 1e-6
        # the omega is the follower's heading loop towards a goal at most the range from the target angle
        offsets = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 181)
        loops = [follow_bangbang(robot, GOAL._replace(theta=GOAL.theta + o), LIMITS, gains).omega for o in offsets]
        assert min(loops) - 1e-3 <= moved.omega <= max(loops) + 1e-3


def _field_values(command, robot):
    """A command's field-frame velocity and omega, in the direct approach's units."""
    from sim.geometry import robot_to_field

    v_x, v_y = robot_to_field(command.v_x, command.v_y, robot.theta)
    return [v_x / 2.5, v_y / 2.5, command.omega / 10.0]
