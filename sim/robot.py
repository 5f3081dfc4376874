"""The omnidirectional SSL robot: wheel kinematics and the torque-limited drive.

Kinematics (thesis chapter 2.3, in rSim's notation): a wheel at angle ``a_i``
from the robot's front, counter-clockwise, turns at

    omega_i = (R * w - v_x * sin(a_i) + v_y * cos(a_i)) / r

for a robot-frame command <v_x, v_y, w>, with R the wheel's distance from the
centre and r the wheel radius. The thesis prints the same four equations with
its wheels numbered front-right, back-right, back-left, front-left and its
angles ``M`` measured from the lateral axis (60, 45, 45, 60 degrees).

Drive model. Each wheel's motor tracks its commanded speed like rSim's motor
joints: as fast as its torque allows. Every substep the drive asks for the body
acceleration that would reach the command within that substep, splits it into
the least-squares set of ground forces at the four wheels, adds the torque that
spins the wheels themselves up, and, if any motor would exceed its torque
limit, scales the whole request down until the busiest motor sits exactly at
its limit. So the direction of the request is kept, the achievable acceleration
depends on the direction of motion relative to the heading (the wheels are not
symmetric front to back), and translation and rotation share the same motor
torque. The resulting wheel forces act at the wheels; their sum is applied to
the body as a force at its centre plus a torque, which is the same thing.
Wheel speeds are capped by scaling the whole command, never one wheel alone,
so a capped command keeps its direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim.entities import Command


@dataclass(frozen=True)
class RobotSpec:
    """Physical constants of one robot; defaults are rSim's SSL robot (reference section 2)."""

    radius_m: float = 0.09
    """Body radius; also the wheels' distance from the centre in the kinematics."""
    height_m: float = 0.146
    """Body height (drawing only)."""
    mass_kg: float = 2.2
    """Total mass."""
    inertia_kg_m2: float | None = None
    """Moment of inertia about the vertical axis; None: a solid cylinder, m R^2 / 2."""
    wheel_angles_rad: tuple[float, ...] = tuple(math.radians(a) for a in (60.0, 135.0, 225.0, 300.0))
    """Wheel positions, counter-clockwise from the robot's front."""
    wheel_radius_m: float = 0.02475
    """Omni-wheel radius."""
    wheel_inertia_kg_m2: float = 4.0e-5
    """Rotating inertia of one wheel with its gearing, seen at the wheel axle.

    Calibrated so that the forward peak acceleration is rSim's measured
    3.45 m/s^2 (reference section 2); it stands for the wheel, rollers and
    gearbox that rSim models as separate bodies.
    """
    motor_torque_limit_n_m: float = 0.070
    """Maximum torque of one wheel motor."""
    motor_max_speed_rad_s: float = 163.05
    """Maximum wheel speed (4.035 m/s at the rim)."""

    def __post_init__(self) -> None:
        positive = {
            "radius_m": self.radius_m,
            "height_m": self.height_m,
            "mass_kg": self.mass_kg,
            "wheel_radius_m": self.wheel_radius_m,
            "motor_torque_limit_n_m": self.motor_torque_limit_n_m,
            "motor_max_speed_rad_s": self.motor_max_speed_rad_s,
        }
        if self.inertia_kg_m2 is not None:
            positive["inertia_kg_m2"] = self.inertia_kg_m2
        for label, value in positive.items():
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"RobotSpec.{label} must be positive and finite, got {value}")
        if self.wheel_inertia_kg_m2 < 0.0:
            raise ValueError("RobotSpec.wheel_inertia_kg_m2 must not be negative")
        if len(self.wheel_angles_rad) < 3:
            raise ValueError("RobotSpec.wheel_angles_rad needs at least three wheels")

    @property
    def body_inertia_kg_m2(self) -> float:
        if self.inertia_kg_m2 is not None:
            return self.inertia_kg_m2
        return 0.5 * self.mass_kg * self.radius_m**2

    def kinematics_matrix(self) -> np.ndarray:
        """J with rim speed_i = J[i] . <v_x, v_y, w>; wheel speed is rim speed / r."""
        angles = np.asarray(self.wheel_angles_rad)
        return np.stack(
            [-np.sin(angles), np.cos(angles), np.full_like(angles, self.radius_m)], axis=1
        )


def wheel_speeds(spec: RobotSpec, command: Command) -> tuple[float, ...]:
    """Wheel angular speeds, rad/s, for a robot-frame command (thesis chapter 2.3)."""
    r = spec.wheel_radius_m
    return tuple(
        (spec.radius_m * command.omega - command.v_x * math.sin(a) + command.v_y * math.cos(a)) / r
        for a in spec.wheel_angles_rad
    )


def body_velocity(spec: RobotSpec, speeds_rad_s: tuple[float, ...]) -> Command:
    """The least-squares robot-frame velocity that produces the given wheel speeds."""
    rim = spec.wheel_radius_m * np.asarray(speeds_rad_s, dtype=float)
    solution, *_ = np.linalg.lstsq(spec.kinematics_matrix(), rim, rcond=None)
    return Command(*(float(v) for v in solution))


@dataclass
class OmniDrive:
    """The drive of one robot: turns a command and the body's velocity into a wrench.

    Precomputes its matrices as plain floats: it runs every substep for every
    robot, and scalar Python is several times faster than numpy at this size.
    """

    spec: RobotSpec
    _speed_rows: tuple[tuple[float, float, float], ...] = field(init=False, repr=False)
    _torque_rows: tuple[tuple[float, float, float], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        spec = self.spec
        kinematics = spec.kinematics_matrix()
        mass_matrix = np.diag([spec.mass_kg, spec.mass_kg, spec.body_inertia_kg_m2])
        # Least-squares ground forces at the wheels for a body wrench (4 wheels, 3 DOF).
        allocation = kinematics @ np.linalg.inv(kinematics.T @ kinematics)
        r = spec.wheel_radius_m
        torque_per_acceleration = (
            r * allocation @ mass_matrix + (spec.wheel_inertia_kg_m2 / r) * kinematics
        )
        self._speed_rows = tuple(tuple(float(v) / r for v in row) for row in kinematics)
        self._torque_rows = tuple(tuple(float(v) for v in row) for row in torque_per_acceleration)

    def limit_command(self, command: Command) -> Command:
        """Scale a command down uniformly so that no wheel exceeds its top speed."""
        cx, cy, cw = command
        fastest = 0.0
        for jx, jy, jw in self._speed_rows:
            speed = abs(jx * cx + jy * cy + jw * cw)
            if speed > fastest:  # max() without its call: this runs every tick
                fastest = speed
        limit = self.spec.motor_max_speed_rad_s
        if fastest <= limit:
            return command
        scale = limit / fastest
        return Command(cx * scale, cy * scale, cw * scale)

    @property
    def torque_rows(self) -> tuple[tuple[float, float, float], ...]:
        """Each wheel's motor torque per unit of robot-frame body acceleration <a_x, a_y, alpha> (N m per m/s^2 and
        per rad/s^2): ``acceleration`` caps the largest at the motor's limit (``sim.world`` inlines it)."""
        return self._torque_rows

    def acceleration(
        self,
        v_x: float,
        v_y: float,
        omega: float,
        command: Command,
        dt_s: float,
    ) -> tuple[float, float, float]:
        """Robot-frame body acceleration <a_x, a_y, alpha> the motors deliver this substep.

        ``v_x, v_y, omega`` is the body's current robot-frame velocity; the
        command must already be speed-limited (see ``limit_command``).
        """
        a_x = (command[0] - v_x) / dt_s
        a_y = (command[1] - v_y) / dt_s
        alpha = (command[2] - omega) / dt_s
        busiest = 0.0
        for tx, ty, tw in self._torque_rows:
            torque = abs(tx * a_x + ty * a_y + tw * alpha)
            if torque > busiest:  # max() without its call: this runs every substep
                busiest = torque
        limit = self.spec.motor_torque_limit_n_m
        if busiest > limit:
            scale = limit / busiest
            return a_x * scale, a_y * scale, alpha * scale
        return a_x, a_y, alpha
