"""The robot's translational limits along one direction, measured on the simulator itself.

The bang-bang bound (``sim.bangbang``) is only as honest as its limits, and
this robot's acceleration depends on the direction of motion relative to its
heading (``sim.robot``'s drive model), so the limits are measured, not
assumed: on an empty Division A field, with 5 ms steps, the robot at heading 0
is

* commanded from rest to ``speed_cap_m_s`` along the direction: the peak
  acceleration (largest one-step speed gain), the mean acceleration (the cap
  over the time taken to reach it) and the speed it reaches, which is the cap
  unless the wheels' top speed in that direction is lower;
* set moving at that speed and commanded to stop: the mean braking.

The cap is the environment's ``max_velocity_m_s`` (2.5 m/s): commands are
capped there, so faster speeds are out of the task's reach even where the
wheels could go faster. Deterministic (the same world and commands give
bit-identical frames) and fast (a few hundred physics steps).
"""

from __future__ import annotations

import math
from functools import lru_cache
from collections.abc import Iterable
from typing import NamedTuple

from sim.bangbang import BangBangLimits
from sim.entities import STOP, Ball, Command, Frame, Robot
from sim.field import get_field
from sim.robot import RobotSpec
from sim.world import World

MEASURE_STEP_S = 0.005
"""One physics substep per step: the speed is read every 5 ms."""
MEASURE_LIMIT_S = 3.0
"""Give up after this long: a direction that never reaches the cap reports the speed it holds."""
SETTLED_M_S = 1e-9
"""Speed change per step below which the speed has stopped rising (the wheels' limit)."""


class MeasuredLimits(NamedTuple):
    """What the simulator's robot does along one robot-frame direction."""

    direction_rad: float
    """Direction of motion in the robot frame (0: straight ahead, counter-clockwise)."""
    peak_acceleration_m_s2: float
    """Largest speed gain over one 5 ms step, from rest."""
    mean_acceleration_m_s2: float
    """Reachable speed over the time from rest to it."""
    mean_braking_m_s2: float
    """Reachable speed over the time from it to rest."""
    reachable_speed_m_s: float
    """The speed the robot reaches along the direction, at most the cap."""

    def bangbang(self) -> BangBangLimits:
        """The planner's limits: one acceleration serves speeding up and braking, so the lower of the two."""
        return BangBangLimits(
            min(self.mean_acceleration_m_s2, self.mean_braking_m_s2), self.reachable_speed_m_s
        )


def _world(spec: RobotSpec) -> World:
    return World(get_field("div_a"), spec, substep_s=MEASURE_STEP_S, substeps_per_step=1, ball_collides=False)


def _start_frame(direction_rad: float, speed_m_s: float) -> Frame:
    """The robot at heading 0, far enough behind the field centre to cover 3 s at the cap."""
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    return Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, -4.0 * c, -3.0 * s, 0.0, speed_m_s * c, speed_m_s * s),))


@lru_cache(maxsize=32)
def measure_limits(direction_rad: float, speed_cap_m_s: float = 2.5, robot_spec: RobotSpec | None = None) -> MeasuredLimits:
    """Measure the limits along ``direction_rad`` (robot frame, heading 0); see the module docstring."""
    if not math.isfinite(direction_rad):
        raise ValueError(f"direction_rad must be finite, got {direction_rad!r}")
    if not (speed_cap_m_s > 0.0 and math.isfinite(speed_cap_m_s)):
        raise ValueError(f"speed_cap_m_s must be positive and finite, got {speed_cap_m_s!r}")
    spec = robot_spec or RobotSpec()
    world = _world(spec)
    c, s = math.cos(direction_rad), math.sin(direction_rad)
    command = Command(speed_cap_m_s * c, speed_cap_m_s * s, 0.0)
    world.reset(_start_frame(direction_rad, 0.0))
    speed, peak, elapsed = 0.0, 0.0, 0.0
    for _ in range(round(MEASURE_LIMIT_S / MEASURE_STEP_S)):
        robot = world.step((command,)).blue[0]
        new_speed = robot.v_x * c + robot.v_y * s  # heading stays 0: robot frame = field frame
        gain = new_speed - speed
        peak = max(peak, gain / MEASURE_STEP_S)
        elapsed += MEASURE_STEP_S
        speed = new_speed
        if speed >= speed_cap_m_s * (1.0 - 1e-9) or gain < SETTLED_M_S:
            break
    reachable = speed_cap_m_s if speed >= speed_cap_m_s * (1.0 - 1e-9) else speed  # rounding: at the cap
    # The last step reaches the cap part-way through: count only the part spent at full acceleration.
    accelerating_s = elapsed - MEASURE_STEP_S + gain / peak if peak > 0.0 else elapsed
    world.reset(_start_frame(direction_rad, reachable))
    speed, elapsed, loss, largest_loss = reachable, 0.0, 0.0, 0.0
    for _ in range(round(MEASURE_LIMIT_S / MEASURE_STEP_S)):
        robot = world.step((STOP,)).blue[0]
        new_speed = robot.v_x * c + robot.v_y * s
        loss = speed - new_speed
        largest_loss = max(largest_loss, loss)
        elapsed += MEASURE_STEP_S
        speed = new_speed
        if abs(speed) <= 1e-9 * speed_cap_m_s:
            break
    braking_s = elapsed - MEASURE_STEP_S + (loss / largest_loss) * MEASURE_STEP_S
    return MeasuredLimits(direction_rad, peak, reachable / accelerating_s, reachable / braking_s, reachable)


ENVELOPE_DIRECTIONS = 144
"""Directions of the commanded motion relative to the heading, every 2.5 degrees."""
ENVELOPE_SPIN_COMMANDS_RAD_S = tuple(0.5 * k for k in range(-20, 21))
"""Angular velocities commanded with each translation, -10 to 10 rad/s: the wheels' torque is shared."""
ENVELOPE_SUBSTEPS = 4
"""5 ms steps per trial: the drive's acceleration does not depend on speed, so the first steps show it."""


class Envelope(NamedTuple):
    """The largest translational acceleration and speed the simulated robot reaches at all."""

    max_acceleration_m_s2: float
    """Largest norm of the velocity change per second over one 5 ms step, over every trial."""
    max_speed_m_s: float
    """The command's speed cap: the drive moves the velocity towards a capped command, never past it."""
    trials: int
    """How many (direction, spin command, start speed) trials were measured."""


@lru_cache(maxsize=8)
def measure_envelope(speed_cap_m_s: float = 2.5, robot_spec: RobotSpec | None = None) -> Envelope:
    """The acceleration and speed no command can exceed, measured on the simulator.

    Every trial starts the robot at heading 0 either at rest or moving at the
    cap in the opposite direction of the command (so the drive must first
    brake: a request twice the size), and commands ``speed_cap_m_s`` along one
    of ``ENVELOPE_DIRECTIONS`` robot-frame directions together with one of
    ``ENVELOPE_SPIN_COMMANDS_RAD_S`` (rotation can unload the busiest motor
    and so lift the translational acceleration a little in some directions).
    The largest field-frame velocity change per second over one 5 ms step is
    the envelope's acceleration: 3.46 m/s^2 for rSim's robot, 0.2 % above
    straight ahead's 3.455. A commanded stop from the cap is among the trials
    (spin 0, the opposite start). The drive's acceleration is torque-limited
    and independent of speed (``sim.robot.OmniDrive``), which the two start
    speeds show.
    """
    if not (speed_cap_m_s > 0.0 and math.isfinite(speed_cap_m_s)):
        raise ValueError(f"speed_cap_m_s must be positive and finite, got {speed_cap_m_s!r}")
    gains = envelope_gains(speed_cap_m_s, robot_spec or RobotSpec(), range(ENVELOPE_DIRECTIONS),
                           ENVELOPE_SPIN_COMMANDS_RAD_S)
    return Envelope(max(max(trial) for trial in gains), speed_cap_m_s, len(gains))


def envelope_gains(speed_cap_m_s: float, spec: RobotSpec, directions: Iterable[int], spins: Iterable[float],
                   rebuild: bool = False) -> list[tuple[float, ...]]:
    """Every trial's velocity change per second over each of its ``ENVELOPE_SUBSTEPS`` steps (``measure_envelope``'s
    trials for direction indices ``directions`` of ``ENVELOPE_DIRECTIONS``, spin commands ``spins``).

    The trials share one space (``World.reset(rebuild=False)``): the robot starts 3 m or more from every wall and
    touches nothing in 20 ms, so its motion is the rebuilt space's bit for bit (tests/sim/test_limits.py), and the
    11,808 trials cost a fraction of rebuilding the space (the walls included) for each.
    """
    world = _world(spec)
    trials = []
    for index in directions:
        direction = 2.0 * math.pi * index / ENVELOPE_DIRECTIONS
        c, s = math.cos(direction), math.sin(direction)
        for spin in spins:
            for start_speed in (0.0, -speed_cap_m_s):
                command = Command(speed_cap_m_s * c, speed_cap_m_s * s, spin)
                world.reset(_start_frame(direction, start_speed), rebuild=rebuild)
                v_x, v_y = start_speed * c, start_speed * s
                gains = []
                for _ in range(ENVELOPE_SUBSTEPS):
                    robot = world.step((command,)).blue[0]
                    gains.append(math.hypot(robot.v_x - v_x, robot.v_y - v_y) / MEASURE_STEP_S)
                    v_x, v_y = robot.v_x, robot.v_y
                trials.append(tuple(gains))
    return trials
