import math

import pytest

from sim.entities import STOP, Ball, Command, Frame, Robot
from sim.field import get_field
from sim.world import World

FIELD = get_field("hardware")


def one_robot_frame(x=0.0, y=0.0, theta=0.0, ball=Ball(1.0, 1.0)):
    return Frame(0.0, ball, (Robot(0, False, x, y, theta),))


def run(world, frame, commands):
    world.reset(frame)
    return [world.step((c,)) for c in commands]


def test_same_start_and_commands_give_bit_identical_frames():
    commands = [Command(2.0 * math.sin(i / 7), 1.5 * math.cos(i / 5), 3.0 * math.sin(i / 3)) for i in range(300)]
    world = World(FIELD, n_yellow=2)
    start = Frame(
        0.0,
        Ball(0.5, 0.0),
        (Robot(0, False, -1.0, 0.0, 0.3),),
        (Robot(0, True, 0.0, 0.2, 0.0), Robot(1, True, 1.0, -0.5, 1.0)),
    )
    first = run(world, start, commands)
    second = run(World(FIELD, n_yellow=2), start, commands)
    third = run(world, start, commands)  # the same world again: no state survives a reset
    assert first == second == third


def test_walls_keep_a_robot_on_the_field():
    frames = run(World(FIELD), one_robot_frame(), [Command(2.5, 0.0, 0.0)] * 200)
    robot = frames[-1].blue[0]
    assert robot.x < FIELD.wall_half_length_m - 0.09 + 0.01
    assert abs(robot.v_x) < 0.1  # pressed against the wall


def test_robot_pushes_the_ball():
    frames = run(World(FIELD), one_robot_frame(ball=Ball(0.5, 0.0)), [Command(1.0, 0.0, 0.0)] * 40)
    assert frames[-1].ball.x > 0.6


def test_ghost_ball_is_not_pushed():
    frames = run(World(FIELD, ball_collides=False), one_robot_frame(ball=Ball(0.5, 0.0)), [Command(1.0, 0.0, 0.0)] * 40)
    assert frames[-1].ball == Ball(0.5, 0.0, 0.0, 0.0)


def test_rolling_ball_slows_down_and_stops():
    frames = run(World(FIELD), one_robot_frame(ball=Ball(0.0, 1.0, 1.0, 0.0), x=-2.0), [STOP] * 200)
    speeds = [math.hypot(f.ball.v_x, f.ball.v_y) for f in frames]
    assert speeds[0] < 1.0
    assert speeds[-1] == 0.0
    assert frames[-1].ball.x == pytest.approx(1.0 / (2 * 0.3), abs=0.05)  # v^2 / (2 a)


def test_robots_collide():
    world = World(FIELD, n_yellow=1)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -0.5, 0.0, 0.0),), (Robot(0, True, 0.0, 0.0, 0.0),))
    world.reset(start)
    for _ in range(60):
        frame = world.step((Command(1.5, 0.0, 0.0),))
    blue, yellow = frame.blue[0], frame.yellow[0]
    assert math.hypot(blue.x - yellow.x, blue.y - yellow.y) >= 2 * 0.09 - 0.01
    assert yellow.x > 0.05  # pushed


def test_time_advances_25_ms_per_step():
    frames = run(World(FIELD), one_robot_frame(), [STOP] * 4)
    assert [round(f.time_s, 9) for f in frames] == [0.025, 0.05, 0.075, 0.1]


def test_reset_rejects_wrong_robot_count_and_bodies_outside_walls():
    world = World(FIELD)
    with pytest.raises(ValueError, match="this world has 1 and 0"):
        world.reset(Frame(0.0, Ball(0, 0), (Robot(0, False, 0, 0, 0), Robot(1, False, 1, 0, 0))))
    with pytest.raises(ValueError, match="outside the field walls"):
        world.reset(one_robot_frame(x=5.0))


@pytest.mark.parametrize("wheels_deg", [(60.0, 135.0, 225.0, 300.0), (90.0, 210.0, 330.0)])
def test_the_inlined_drive_moves_the_robots_as_the_drives_own_acceleration(monkeypatch, wheels_deg):
    from sim.robot import OmniDrive, RobotSpec

    spec = RobotSpec(wheel_angles_rad=tuple(math.radians(a) for a in wheels_deg))
    start = Frame(0.0, Ball(0.3, 0.2, 1.0, 0.5), (Robot(0, False, -1.0, 0.5, 0.3, 0.4, -0.2, 1.0),),
                  (Robot(0, True, 1.5, -0.5, 2.0),))
    commands = [((Command(2.5 * math.cos(k), 1.5, 8.0 * math.sin(k)),), (Command(-1.0, 0.5 * k, -3.0),))
                for k in range(40)]

    def run() -> list[Frame]:
        world = World(get_field("hardware"), spec, n_yellow=1)
        world.reset(start)
        return [world.step(*pair) for pair in commands]

    inlined = run()
    rows = OmniDrive.torque_rows.fget
    monkeypatch.setattr(OmniDrive, "torque_rows", property(lambda drive: (*rows(drive), (0.0, 0.0, 0.0)) * 2))
    through_drive = run()  # more than four rows: World.step calls OmniDrive.acceleration
    assert inlined == through_drive
    assert any(abs(frame.blue[0].v_theta) > 1.0 for frame in inlined)  # the commands did turn and drive the robot
