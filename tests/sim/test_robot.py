import math

import pytest

from sim.entities import Ball, Command, Frame, Robot
from sim.field import get_field
from sim.robot import OmniDrive, RobotSpec, body_velocity, wheel_speeds
from sim.world import World

SPEC = RobotSpec()
R_OVER_r = 0.09 / 0.02475


def test_wheel_speeds_forward_hand_worked():
    # omega_i = -v_x sin(a_i) / r for a pure forward command, wheels at 60/135/225/300 degrees.
    speeds = wheel_speeds(SPEC, Command(1.0, 0.0, 0.0))
    assert speeds == pytest.approx((-34.99091, -28.56998, 28.56998, 34.99091), abs=1e-4)


def test_wheel_speeds_sideways_and_rotation_hand_worked():
    assert wheel_speeds(SPEC, Command(0.0, 1.0, 0.0)) == pytest.approx(
        (20.20202, -28.56998, -28.56998, 20.20202), abs=1e-4
    )
    assert wheel_speeds(SPEC, Command(0.0, 0.0, 1.0)) == pytest.approx((R_OVER_r,) * 4)


def test_wheel_speeds_match_the_thesis_equations():
    # Thesis chapter 2.3 numbers its wheels front-right, back-right, back-left, front-left
    # with angles M of 60, 45, 45, 60 degrees from the lateral axis.
    v_x, v_y, w = 0.7, -1.3, 2.0
    r, big_r = SPEC.wheel_radius_m, SPEC.radius_m
    m1, m2, m3, m4 = (math.radians(a) for a in (60, 45, 45, 60))
    thesis = (
        math.sin(m1) / r * v_x + math.cos(m1) / r * v_y + big_r / r * w,  # front-right, 300 deg
        math.sin(m2) / r * v_x - math.cos(m2) / r * v_y + big_r / r * w,  # back-right, 225 deg
        -math.sin(m3) / r * v_x - math.cos(m3) / r * v_y + big_r / r * w,  # back-left, 135 deg
        -math.sin(m4) / r * v_x + math.cos(m4) / r * v_y + big_r / r * w,  # front-left, 60 deg
    )
    ours = wheel_speeds(SPEC, Command(v_x, v_y, w))  # order 60, 135, 225, 300
    assert (ours[3], ours[2], ours[1], ours[0]) == pytest.approx(thesis)


def test_body_velocity_inverts_wheel_speeds():
    command = Command(1.1, -0.4, 3.0)
    assert tuple(body_velocity(SPEC, wheel_speeds(SPEC, command))) == pytest.approx(tuple(command))


def test_command_over_wheel_speed_limit_is_scaled_keeping_direction():
    drive = OmniDrive(SPEC)
    limited = drive.limit_command(Command(6.0, 0.0, 4.0))
    assert max(abs(s) for s in wheel_speeds(SPEC, limited)) == pytest.approx(163.05)
    assert limited.omega / limited.v_x == pytest.approx(4.0 / 6.0)
    assert drive.limit_command(Command(1.0, 0.0, 0.0)) == Command(1.0, 0.0, 0.0)


def test_no_motor_exceeds_its_torque_limit():
    drive = OmniDrive(SPEC)
    a = drive.acceleration(0.0, 0.0, 0.0, Command(2.5, 1.0, 5.0), 0.005)
    torque_rows = drive._torque_rows
    torques = [abs(tx * a[0] + ty * a[1] + tw * a[2]) for tx, ty, tw in torque_rows]
    assert max(torques) == pytest.approx(SPEC.motor_torque_limit_n_m)
    # Direction of the request is kept.
    assert a[1] / a[0] == pytest.approx(1.0 / 2.5)


def test_bad_spec_is_rejected():
    with pytest.raises(ValueError, match="mass_kg"):
        RobotSpec(mass_kg=0.0)


def run_from_rest(command: Command, steps: int, theta: float = 0.0) -> list[Frame]:
    world = World(get_field("div_a"))  # big enough not to hit a wall in two seconds
    world.reset(Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, -5.0, -3.5, theta),)))
    return [world.step((command,)) for _ in range(steps)]


def speed_profile(frames: list[Frame]) -> list[float]:
    return [math.hypot(f.blue[0].v_x, f.blue[0].v_y) for f in frames]


def time_to_reach(frames: list[Frame], speed: float) -> float:
    return next(f.time_s for f, s in zip(frames, speed_profile(frames)) if s >= speed)


# The README's dynamics table, as `python -m study.tools.sim_bench` prints it. The simulator is deterministic, so these
# are regression figures for our model, not bands around rSim's (the README sets the two side by side).
# Times are frame times, multiples of the 25 ms step: 5 ms fails on a one-step shift. The peak acceleration
# is held to rel 1e-3 (3.5 mm/s^2); speeds to half the last digit the bench prints.
STEP_S = 0.025  # one control step: 5 substeps of 5 ms
TIME_TOLERANCE_S = 0.005
PEAK_FORWARD_ACCELERATION_M_S2 = 3.455  # bench: 3.4548 (the README's table rounds it to 3.45)
TO_90_PERCENT_AHEAD_S = 0.675  # bench: 0.675 (27 steps)
TO_90_PERCENT_SIDEWAYS_S = 0.775  # bench: 0.775 (31 steps)
TO_90_PERCENT_AT_40_DEG_S = 1.000  # bench: 1.000 (40 steps)
TOP_SPEED_AHEAD_M_S = 4.660  # bench: 4.65978
SPEED_TOLERANCE_M_S = 5e-4
ANGULAR_TOLERANCE_RAD_S = 5e-4  # bench: 10.000 rad/s commanded 10 (10.0 exactly)


def test_forward_acceleration_is_the_benchs_figure():
    frames = run_from_rest(Command(2.5, 0.0, 0.0), 60)
    speeds = [0.0, *speed_profile(frames)]
    peak = max((b - a) / STEP_S for a, b in zip(speeds, speeds[1:]))
    assert peak == pytest.approx(PEAK_FORWARD_ACCELERATION_M_S2, rel=1e-3)
    assert time_to_reach(frames, 0.9 * 2.5) == pytest.approx(TO_90_PERCENT_AHEAD_S, abs=TIME_TOLERANCE_S)
    assert speeds[-1] == pytest.approx(2.5, abs=1e-6)


def test_acceleration_depends_on_direction_as_the_bench_measures():
    # rSim: 0.70 s straight ahead, 0.95 s sideways, 1.0 s at 35-45 degrees; ours is quicker sideways.
    ahead = time_to_reach(run_from_rest(Command(2.5, 0.0, 0.0), 60), 2.25)
    sideways = time_to_reach(run_from_rest(Command(0.0, 2.5, 0.0), 60), 2.25)
    angle = math.radians(40.0)
    diagonal = time_to_reach(
        run_from_rest(Command(2.5 * math.cos(angle), 2.5 * math.sin(angle), 0.0), 60), 2.25
    )
    assert ahead == pytest.approx(TO_90_PERCENT_AHEAD_S, abs=TIME_TOLERANCE_S)
    assert sideways == pytest.approx(TO_90_PERCENT_SIDEWAYS_S, abs=TIME_TOLERANCE_S)
    assert diagonal == pytest.approx(TO_90_PERCENT_AT_40_DEG_S, abs=TIME_TOLERANCE_S)


def test_top_speed_is_the_busiest_wheels_limit():
    # Flat out straight ahead the 60 and 300 degree wheels saturate first: v = omega_max r / sin(60 deg).
    frames = run_from_rest(Command(10.0, 0.0, 0.0), 80)
    closed_form = SPEC.motor_max_speed_rad_s * SPEC.wheel_radius_m / math.sin(math.radians(60.0))
    assert frames[-1].blue[0].v_x == pytest.approx(TOP_SPEED_AHEAD_M_S, abs=SPEED_TOLERANCE_M_S)
    assert frames[-1].blue[0].v_x == pytest.approx(closed_form, rel=1e-9)
    assert frames[-1].blue[0].v_y == pytest.approx(0.0, abs=1e-9)


def test_ten_rad_per_s_is_tracked():
    frames = run_from_rest(Command(0.0, 0.0, 10.0), 20)
    assert frames[-1].blue[0].v_theta == pytest.approx(10.0, abs=ANGULAR_TOLERANCE_RAD_S)
    assert math.hypot(frames[-1].blue[0].x + 5.0, frames[-1].blue[0].y + 3.5) < 1e-6


def test_rotation_competes_with_translation_for_torque():
    straight = speed_profile(run_from_rest(Command(2.5, 0.0, 0.0), 10))[-1]
    # Spinning up to 10 rad/s takes its share of motor torque: less speed after 0.25 s.
    turning = speed_profile(run_from_rest(Command(2.5, 0.0, 10.0), 10))[-1]
    assert turning < 0.95 * straight
