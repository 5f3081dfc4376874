"""The lower bound (sim.lower_bound) and the envelope it uses (sim.limits.measure_envelope)."""

import math

import numpy as np
import pytest

from sim.entities import Command, Frame, Ball, Robot, Target
from sim.field import get_field
from sim.limits import ENVELOPE_DIRECTIONS, measure_envelope, measure_limits
from sim.lower_bound import lower_bound_s, travel_bound_s
from sim.world import World

A, V = 3.46, 2.5


def test_closed_form_on_the_diagonal():
    """Accelerate to V, cruise, brake to the speed tolerance, ending 0.10 m short of the target."""
    distance = math.hypot(5.8, 3.8) - 0.10
    ramps = V * V / (2 * A) + (V * V - 0.2**2) / (2 * A)
    expected = V / A + (V - 0.2) / A + (distance - ramps) / V
    bound = lower_bound_s(Robot(0, False, -2.9, -1.9, 0.0), Target(2.9, 1.9, 0.0), 0.10, 0.20, A, V)
    assert bound == pytest.approx(expected, abs=1e-9)


def test_short_trip_is_a_triangle():
    """No time to reach V: up at A, down at A to the end speed."""
    bound = travel_bound_s(0.5, 0.0, (-0.2, 0.2), A, V)
    # peak p with (2p^2 - 0.04) / (2A) = 0.5; time = p/A + (p - 0.2)/A
    peak = math.sqrt((2 * A * 0.5 + 0.04) / 2)
    assert bound == pytest.approx(peak / A + (peak - 0.2) / A, abs=1e-9)


def test_already_there_costs_nothing_and_a_start_speed_away_costs_more():
    assert lower_bound_s(Robot(0, False, 0.05, 0.0, 0.0), Target(0.0, 0.0, 0.0), 0.10, 0.20, A, V) == 0.0
    still = lower_bound_s(Robot(0, False, -2.0, 0.0, 0.0), Target(1.0, 0.0, 0.0), 0.10, 0.20, A, V)
    towards = lower_bound_s(Robot(0, False, -2.0, 0.0, 0.0, 1.5, 0.0), Target(1.0, 0.0, 0.0), 0.10, 0.20, A, V)
    away = lower_bound_s(Robot(0, False, -2.0, 0.0, 0.0, -1.5, 0.0), Target(1.0, 0.0, 0.0), 0.10, 0.20, A, V)
    assert towards < still < away


def test_a_moving_target_ending_at_speed_is_quicker_to_reach_than_stopping():
    start = Robot(0, False, -2.0, 0.0, 0.0)
    moving = lower_bound_s(start, Target(1.0, 0.0, 0.0, 2.0, 0.0), 0.10, 0.20, A, V)
    stopping = lower_bound_s(start, Target(1.0, 0.0, 0.0), 0.10, 0.20, A, V)
    assert moving < stopping
    # ...and the velocity change alone bounds it from below
    assert moving >= (2.0 - 0.2) / A - 1e-12


def test_bound_grows_with_distance():
    times = [travel_bound_s(d, 0.0, (-0.2, 0.2), A, V) for d in np.linspace(0.1, 7.0, 30)]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))


def test_the_envelope_is_the_maximum_over_headings_and_directions():
    """Every direction's peak acceleration and braking, measured alone, is within the envelope; the largest is near it."""
    envelope = measure_envelope(2.5)
    peaks = []
    for index in range(0, ENVELOPE_DIRECTIONS, 6):
        direction = 2 * math.pi * index / ENVELOPE_DIRECTIONS
        limits = measure_limits(direction, 2.5)
        assert limits.peak_acceleration_m_s2 <= envelope.max_acceleration_m_s2 + 1e-9
        assert limits.mean_braking_m_s2 <= envelope.max_acceleration_m_s2 + 1e-9
        peaks.append(limits.peak_acceleration_m_s2)
    assert max(peaks) == pytest.approx(3.455, abs=0.002)  # straight ahead or back
    # rotation can unload the busiest motor: the envelope is a little above the best straight-line direction
    assert max(peaks) <= envelope.max_acceleration_m_s2 <= 1.01 * max(peaks)
    assert envelope.max_speed_m_s == 2.5


def test_no_command_drives_the_robot_faster_than_the_cap():
    """Random capped commands with spin, each held 1 s, 20 s of 5 ms substeps: the speed never exceeds the cap."""
    rng = np.random.default_rng(0)
    world = World(get_field("div_a"), substep_s=0.005, substeps_per_step=1, ball_collides=False)
    world.reset(Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, 0.0, 0.0, 0.0),)))
    fastest = 0.0
    for step in range(4000):
        if step % 200 == 0:
            direction, spin = rng.uniform(-math.pi, math.pi), rng.uniform(-10.0, 10.0)
            command = Command(2.5 * math.cos(direction), 2.5 * math.sin(direction), spin)
        robot = world.step((command,)).blue[0]
        if abs(robot.x) > 5.0 or abs(robot.y) > 3.5:  # keep clear of the walls
            world.reset(Frame(0.0, Ball(0.0, 4.0), (robot._replace(x=0.0, y=0.0),)))
        fastest = max(fastest, math.hypot(robot.v_x, robot.v_y))
    assert fastest <= measure_envelope(2.5).max_speed_m_s * (1 + 1e-9)
    assert fastest > 2.4
