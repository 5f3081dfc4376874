import math

import pytest

from sim.control import ControlParams, Motion, go_to_point, range_map, to_robot_command
from sim.entities import Robot, Target

PARAMS = ControlParams()  # v_max 2.5, v_pr 0.72, v_plb 0.1, a_ar 0.05, a_eps 0.1, kp 5


def robot_at(x=0.0, y=0.0, theta=0.0):
    return Robot(0, False, x, y, theta)


def test_far_away_drives_at_full_speed_towards_the_target():
    motion = go_to_point(robot_at(), Target(2.0, 0.0, 0.0), PARAMS)
    assert motion == pytest.approx(Motion(2.5, 0.0, 0.0))
    motion = go_to_point(robot_at(1.0, 1.0, math.pi / 2), Target(1.0, 3.0, math.pi / 2), PARAMS)
    assert motion == pytest.approx(Motion(0.0, 2.5, 0.0), abs=1e-12)


def test_inside_proportional_radius_speed_is_mapped_by_distance():
    # range_map(0.36, 0, 0.72, 0.1, 1) = 0.55, so 2.5 * 0.55 = 1.375 m/s.
    motion = go_to_point(robot_at(), Target(0.36, 0.0, 0.0), PARAMS)
    assert motion.v_x == pytest.approx(1.375)
    assert motion.v_y == pytest.approx(0.0)


def test_inside_proportional_radius_target_speed_is_a_floor():
    motion = go_to_point(robot_at(), Target(0.36, 0.0, 0.0, 2.0, 0.0), PARAMS)
    assert motion.v_x == pytest.approx(2.0)


def test_inside_angle_adjust_radius_only_the_heading_is_corrected():
    motion = go_to_point(robot_at(), Target(0.03, 0.0, 0.5, 0.1, 0.2), PARAMS)
    assert motion == pytest.approx(Motion(0.1, 0.2, 5.0 * 0.5))


def test_large_heading_error_stops_the_linear_motion():
    motion = go_to_point(robot_at(), Target(2.0, 0.0, math.pi - 0.1), PARAMS)
    assert math.hypot(motion.v_x, motion.v_y) == pytest.approx(0.0, abs=1e-12)
    assert motion.omega == pytest.approx(10.0)  # 5 * (pi - 0.1) capped at max_w


def test_quarter_turn_heading_error_scales_speed_hand_worked():
    # |smallest_angle_diff(pi - 0.1, pi/2)| = pi/2 - 0.1; times 2.5 / (pi - 0.1).
    motion = go_to_point(robot_at(), Target(2.0, 0.0, math.pi / 2), PARAMS)
    assert motion.v_x == pytest.approx((math.pi / 2 - 0.1) * 2.5 / (math.pi - 0.1))
    assert motion.omega == pytest.approx(5.0 * math.pi / 2)


def test_heading_error_wraps_around_pi():
    motion = go_to_point(robot_at(theta=math.pi - 0.05), Target(2.0, 0.0, -math.pi + 0.05), PARAMS)
    assert motion.omega == pytest.approx(5.0 * 0.1)


def test_range_map():
    assert range_map(0.0, 0.0, 0.72, 0.1, 1.0) == pytest.approx(0.1)
    assert range_map(0.72, 0.0, 0.72, 0.1, 1.0) == pytest.approx(1.0)


def test_field_motion_is_rotated_into_the_robot_frame():
    # Facing +y, a field +x motion is to the robot's right.
    command = to_robot_command(Motion(1.0, 0.0, 0.3), math.pi / 2)
    assert tuple(command) == pytest.approx((0.0, -1.0, 0.3), abs=1e-12)


def test_bad_params_are_rejected():
    with pytest.raises(ValueError, match="angle_kp"):
        ControlParams(angle_kp=0.0)
    with pytest.raises(ValueError, match="min_proportional_factor"):
        ControlParams(min_proportional_factor=1.5)
