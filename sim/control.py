"""The off-field control: thesis Algorithm 1, a simplification of RobôCIn's go-to-point.

A pure function of the robot's state, a target and the control's constants. It
returns the motion in the *field* frame; ``to_robot_command`` turns that into
the robot-frame command the wheels execute (rSoccer sent the field-frame
velocity as if it were robot-frame, a defect not copied here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from sim.entities import Command, Robot, Target
from sim.geometry import field_to_robot, smallest_angle_diff


@dataclass(frozen=True)
class ControlParams:
    """Constants of Algorithm 1; defaults are RobôCIn's (reference section 3)."""

    max_velocity_m_s: float = 2.5
    """v_max. RobôCIn uses 2.2; the thesis's environment drove at 2.5, which reproduces its
    no-RL column (reference section 6)."""
    proportional_radius_m: float = 0.72
    """v_pr: inside this distance the speed is scaled down with the distance."""
    min_proportional_factor: float = 0.1
    """v_plb: the speed factor at zero distance."""
    angle_adjust_radius_m: float = 0.05
    """a_ar: inside this distance only the heading is corrected."""
    angle_tolerance_rad: float = 0.1
    """a_eps: heading error at which the linear speed has dropped to zero."""
    angle_kp: float = 5.0
    """ANGLE_KP: proportional gain of the heading loop, 1/s."""
    max_angular_velocity_rad_s: float = 10.0
    """Cap on the commanded angular velocity (the robot's max_w)."""

    def __post_init__(self) -> None:
        for label in (
            "max_velocity_m_s",
            "proportional_radius_m",
            "angle_adjust_radius_m",
            "angle_tolerance_rad",
            "angle_kp",
            "max_angular_velocity_rad_s",
        ):
            value = getattr(self, label)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"ControlParams.{label} must be positive and finite, got {value}")
        if not 0.0 <= self.min_proportional_factor <= 1.0:
            raise ValueError("ControlParams.min_proportional_factor must lie in [0, 1]")
        if self.angle_tolerance_rad >= math.pi:
            raise ValueError("ControlParams.angle_tolerance_rad must be below pi")


class Motion(NamedTuple):
    """A velocity <v_x, v_y, omega> in the field frame."""

    v_x: float
    """m/s along the field's x."""
    v_y: float
    """m/s along the field's y."""
    omega: float
    """rad/s."""


def range_map(value: float, in_min: float, in_max: float, out_min: float, out_max: float) -> float:
    """Map ``value`` linearly from [in_min, in_max] to [out_min, out_max] (RANGEMAPPER)."""
    return out_min + (value - in_min) * (out_max - out_min) / (in_max - in_min)


def go_to_point(robot: Robot, target: Target, params: ControlParams) -> Motion:
    """Thesis Algorithm 1: the field-frame motion that drives ``robot`` to ``target``."""
    max_velocity = params.max_velocity_m_s
    target_speed = math.hypot(target.v_x, target.v_y)
    dx = target.x - robot.x
    dy = target.y - robot.y
    distance = math.hypot(dx, dy)
    angle_error = smallest_angle_diff(robot.theta, target.theta)
    omega = params.angle_kp * angle_error
    omega_cap = params.max_angular_velocity_rad_s
    omega = max(-omega_cap, min(omega_cap, omega))
    if distance <= params.proportional_radius_m:
        max_velocity *= range_map(
            distance, 0.0, params.proportional_radius_m, params.min_proportional_factor, 1.0
        )
        max_velocity = max(max_velocity, target_speed)
    if distance > params.angle_adjust_radius_m:
        heading = math.atan2(dy, dx)
        limit = math.pi - params.angle_tolerance_rad
        speed = abs(smallest_angle_diff(limit, angle_error)) * max_velocity / limit
        return Motion(speed * math.cos(heading), speed * math.sin(heading), omega)
    return Motion(target.v_x, target.v_y, omega)


def to_robot_command(motion: Motion, theta_rad: float) -> Command:
    """Rotate a field-frame motion into the command of a robot facing ``theta_rad``."""
    v_x, v_y = field_to_robot(motion.v_x, motion.v_y, theta_rad)
    return Command(v_x, v_y, motion.omega)
