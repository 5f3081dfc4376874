"""Free flight (sim.free_flight, World(free_flight=True)): the same frames, to the bit, as Chipmunk alone."""

import math
import random
import struct

import numpy as np
import pytest

from sim.entities import Ball, Command, Frame, Robot
from sim.field import get_field
from sim.free_flight import ACCELERATION_SLACK, Clearance, LeafBox, max_linear_acceleration_m_s2, reach_m
from sim.robot import OmniDrive, RobotSpec
from sim.world import World, wall_segments

FIELD = get_field("div_a")


def frame_bits(frame: Frame) -> bytes:
    values = [frame.time_s, *frame.ball]
    for robot in (*frame.blue, *frame.yellow):
        values += [robot.x, robot.y, robot.theta, robot.v_x, robot.v_y, robot.v_theta]
    return struct.pack(f"{len(values)}d", *values)


def twin_worlds(ball_collides: bool) -> tuple[World, World]:
    return World(FIELD, ball_collides=ball_collides), World(FIELD, ball_collides=ball_collides, free_flight=False)


def first_difference(flying: World, stepping: World, frames, command_at, steps: int) -> int | None:
    """Drive both worlds ``steps`` steps: ``frames`` maps a step index to (frame, rebuild) for a reset there, and
    ``command_at`` gives a step's command from its index and the last frame."""
    last = None
    for index in range(steps):
        if index in frames:
            frame, rebuild = frames[index]
            outs = [world.reset(frame, rebuild=rebuild) for world in (flying, stepping)]
        else:
            command = command_at(index, last)
            outs = [world.step((command,)) for world in (flying, stepping)]
        if frame_bits(outs[0]) != frame_bits(outs[1]):
            return index
        last = outs[1]
    return None


def random_run(seed: int, ball_collides: bool, steps: int = 300):
    rng = random.Random(seed)
    hx, hy = FIELD.wall_half_length_m - 0.2, FIELD.wall_half_width_m - 0.2

    def start() -> Frame:
        robot = Robot(0, False, rng.uniform(-hx, hx), rng.uniform(-hy, hy), rng.uniform(-3.0, 3.0),
                      rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-2.0, 2.0))
        return Frame(0.0, Ball(rng.uniform(-hx, hx), rng.uniform(-hy, hy)), (robot,), ())

    frames = {0: (start(), True)}
    for index in range(100, steps, 100):  # resets that keep the space, and ones that build a new one
        frames[index] = (start(), rng.random() < 0.5)
    commands, command = [], None
    for index in range(steps):
        if index % 20 == 0:
            command = Command(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-6.0, 6.0))
        commands.append(command)
    return frames, lambda index, _frame: commands[index], steps


class CornerDriver:
    """Drives at a corner, a goal or a goal post and now and then elsewhere: it bounces, leaves and comes back."""

    steps = 240

    def __init__(self, rng: random.Random, aim_x: float, aim_y: float) -> None:
        self.rng, self.aim_x, self.aim_y = rng, aim_x, aim_y
        self.command = Command(0.0, 0.0, 0.0)

    def __call__(self, index: int, frame: Frame) -> Command:
        if index % 12 == 1:
            rng, robot = self.rng, frame.blue[0]
            if rng.random() < 0.7:
                aim = (self.aim_x - robot.x, self.aim_y - robot.y)
            else:
                aim = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0))
            scale = rng.uniform(0.2, 3.0) / (math.hypot(*aim) or 1.0)
            v_x, v_y = aim[0] * scale, aim[1] * scale
            c, s = math.cos(robot.theta), math.sin(robot.theta)
            self.command = Command(c * v_x + s * v_y, c * v_y - s * v_x, rng.uniform(-4.0, 4.0))
        return self.command


def corner_run(seed: int, ball_collides: bool):
    rng = random.Random(seed)
    hx, hy = FIELD.wall_half_length_m, FIELD.wall_half_width_m
    gx, gy = FIELD.half_length_m, FIELD.goal_width_m / 2
    aims = [(hx, hy), (-hx, hy), (hx, -hy), (-hx, -hy), (gx + 0.1, 0.0), (-gx - 0.1, 0.0), (gx, gy), (-gx, -gy)]
    aim_x, aim_y = rng.choice(aims)
    start_x = aim_x * rng.uniform(0.5, 0.9)
    start_y = aim_y * rng.uniform(0.5, 0.9) if aim_y else rng.uniform(-0.3, 0.3)
    ball = Ball(aim_x * 0.93 + rng.uniform(-0.1, 0.1), aim_y * 0.93 + rng.uniform(-0.1, 0.1))
    start = Frame(0.0, ball, (Robot(0, False, start_x, start_y, rng.uniform(-3.0, 3.0)),), ())
    return {0: (start, True)}, CornerDriver(rng, aim_x, aim_y), CornerDriver.steps


@pytest.mark.parametrize("ball_collides", [True, False])
def test_random_runs_give_chipmunks_frames_bit_for_bit(ball_collides):
    flown = 0
    for seed in range(40):
        flying, stepping = twin_worlds(ball_collides)
        assert first_difference(flying, stepping, *random_run(seed, ball_collides)) is None, seed
        flown += flying.free_flight_steps
    assert flown > 0.5 * 40 * 300  # most steps are flown: the test tests the flight


@pytest.mark.parametrize("ball_collides", [True, False])
def test_drives_into_corners_and_goals_give_chipmunks_frames_bit_for_bit(ball_collides):
    stepped = 0
    for seed in range(150):
        flying, stepping = twin_worlds(ball_collides)
        assert first_difference(flying, stepping, *corner_run(seed, ball_collides)) is None, seed
        stepped += CornerDriver.steps - flying.free_flight_steps
    assert stepped > 0.2 * 150 * CornerDriver.steps  # many steps touch a wall or the ball, or might: Chipmunk steps them


def test_the_corner_runs_fail_without_replaying_the_broad_phase(monkeypatch):
    # Without the replay, the robot's box in Chipmunk's tree is the one from before the flight: two contacts
    # at once are then solved in another order on some runs. So the corner runs test the replay.
    monkeypatch.setattr(World, "_catch_up", _catch_up_without_replay)
    failures = 0
    for seed in range(150):
        flying, stepping = twin_worlds(True)
        failures += first_difference(flying, stepping, *corner_run(seed, True)) is not None
    assert failures > 0


_replaying_catch_up = World._catch_up


def _catch_up_without_replay(world: World) -> None:
    world._reinsertion = None
    _replaying_catch_up(world)


def test_a_world_of_several_robots_never_flies():
    world = World(FIELD, n_yellow=1)
    world.reset(Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, 0.0, 0.0, 0.0),), (Robot(0, True, -2.0, 0.0, 0.0),)))
    for _ in range(20):
        world.step((Command(1.0, 0.0, 0.0),), (Command(-1.0, 0.0, 0.0),))
    assert not world.free_flight and world.free_flight_steps == 0


def test_a_robot_pressed_against_a_wall_is_stepped_by_chipmunk():
    world = World(FIELD)
    world.reset(Frame(0.0, Ball(0.0, 2.0), (Robot(0, False, FIELD.wall_half_length_m - 0.3, 0.0, 0.0),), ()))
    for _ in range(80):
        world.step((Command(1.0, 0.0, 0.0),))
    flown = world.free_flight_steps
    for _ in range(40):
        world.step((Command(1.0, 0.0, 0.0),))
    assert flown > 0 and world.free_flight_steps == flown


def test_clearance_matches_measuring_every_wall():
    rng = np.random.default_rng(3)
    for field in (get_field("div_a"), get_field("hardware")):
        clearance = Clearance(field, wall_segments(field))
        for x, y in zip(rng.uniform(-field.wall_half_length_m, field.wall_half_length_m, 4000),
                        rng.uniform(-field.wall_half_width_m, field.wall_half_width_m, 4000)):
            assert clearance.gap_m(x, y) == pytest.approx(clearance.exact_gap_m(x, y), abs=1e-12)


def test_max_linear_acceleration_bounds_every_request_and_is_reached():
    spec = RobotSpec()
    drive = OmniDrive(spec)
    bound = max_linear_acceleration_m_s2(drive.torque_rows, spec.motor_torque_limit_n_m)
    reached = 0.0
    for direction in np.linspace(-math.pi, math.pi, 721):
        for spin in (-50.0, 0.0, 50.0):
            a_x, a_y, _ = drive.acceleration(0.0, 0.0, 0.0, Command(1e3 * math.cos(direction),
                                                                     1e3 * math.sin(direction), spin), 1.0)
            reached = max(reached, math.hypot(a_x, a_y))
    assert reached <= bound
    assert reached > 0.97 * bound / ACCELERATION_SLACK


def test_degenerate_wheels_give_no_bound():
    assert max_linear_acceleration_m_s2([(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (0.0, 1.0, 0.0)], 0.07) == math.inf


def test_reach_is_the_farthest_a_body_gets_in_its_substeps():
    dt, steps, speed, acceleration = 0.005, 5, 1.3, 3.8
    x, v = 0.0, speed
    for _ in range(steps):  # Chipmunk's order: the position with the old velocity, then the velocity
        x += v * dt
        v += acceleration * dt
    assert reach_m(speed, acceleration, dt, steps) == pytest.approx(x)


def test_leaf_box_reinserts_only_when_the_circle_leaves_it():
    box = LeafBox(0.09, 0.0, 0.0, 1.0, 0.0)
    assert box.right == pytest.approx(0.09 + 0.1 * 1.0, rel=1e-6)  # pushed ahead by a tenth of the velocity
    assert box.left == pytest.approx(-0.09 - 0.018, rel=1e-6)  # behind: a tenth of its size
    assert not box.update(0.09, 0.0, 1.0, 0.0)
    assert box.update(0.2, 0.0, 1.0, 0.0)
    assert box.contains(0.2, 0.0)
