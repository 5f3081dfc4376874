"""When a robot has arrived at its target state: the completion criterion of the study's runs.

One home for the thesis's tolerances (reference section 6): a run is complete
when the distance to the target position is within 0.10 m, the heading error
within 7.5 degrees and the speed error (the norm of robot minus target
velocity) within 0.20 m/s, all at the same 25 ms tick. The reward designs
(``rewards``) gate their termination on the same three errors; the study's
evaluation (``study.scoring.evaluate``) and the demo (``study.tools.demo``) score runs with
``arrived``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sim.entities import Robot, Target
from sim.geometry import smallest_angle_diff


class Tolerances(NamedTuple):
    """How close to the target state counts as arrived."""

    distance_m: float
    """Largest distance between robot and target positions."""
    angle_rad: float
    """Largest absolute heading error."""
    speed_m_s: float
    """Largest norm of robot velocity minus target velocity."""

    def check(self) -> Tolerances:
        """These tolerances, or a ValueError naming the bad one."""
        for name, value in zip(self._fields, self, strict=True):
            if not (isinstance(value, (int, float)) and value > 0.0 and math.isfinite(value)):
                raise ValueError(f"tolerance {name} must be positive and finite, got {value!r}")
        if self.angle_rad >= math.pi:
            raise ValueError(f"tolerance angle_rad must be below pi, got {self.angle_rad!r}")
        return self


THESIS_TOLERANCES = Tolerances(distance_m=0.10, angle_rad=math.radians(7.5), speed_m_s=0.20)
"""Reference section 6: 0.10 m, 7.5 degrees, 0.20 m/s."""


class ArrivalErrors(NamedTuple):
    """How far a robot is from its target state."""

    distance_m: float
    angle_rad: float
    """Absolute smallest heading difference, in [0, pi]."""
    speed_m_s: float


def arrival_errors(robot: Robot, target: Target) -> ArrivalErrors:
    """The robot's distance, heading and speed errors to ``target``."""
    return ArrivalErrors(
        math.hypot(target.x - robot.x, target.y - robot.y),
        abs(smallest_angle_diff(robot.theta, target.theta)),
        math.hypot(target.v_x - robot.v_x, target.v_y - robot.v_y),
    )


def arrived(robot: Robot, target: Target, tolerances: Tolerances = THESIS_TOLERANCES) -> bool:
    """Whether distance, heading and speed errors all lie within ``tolerances``."""
    e = arrival_errors(robot, target)
    return e.distance_m <= tolerances.distance_m and e.angle_rad <= tolerances.angle_rad and e.speed_m_s <= tolerances.speed_m_s
