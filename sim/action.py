"""The environment's action types, one per approach (in the style of HighwayEnv's action types).

* ``ControlAction`` (``approach="control"``): an intermediate target handed to
  the off-field control (thesis Algorithm 1), in field coordinates or as
  offsets from the final target (``control_action_origin``).
* ``DirectAction`` (``approach="direct"``): the command <v_x, v_y, omega> in the field frame.

Each has its ``space`` (a ``Box(-1, 1)``), ``validated`` (the action as
clipped floats, or ``ValueError``) and the mapping to the wheels, in two parts
because an action is held for ``action_repeat`` ticks: ``control_target``
once per action, ``command`` once per tick from the robot as perceived then.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from sim.control import ControlParams, Motion, go_to_point, to_robot_command
from sim.entities import Command, Robot, Target
from sim.field import Field
from sim.geometry import wrap_angle
from sim.options import APPROACHES, CONTROL_ACTION_ORIGINS, EnvOptions

ACTION_LIMIT = 1.0  # the box's bound: values beyond it are clipped to it


class ActionType:
    """What the two action types share: the box and the validation of an action."""

    approach: str
    size: int

    @property
    def space(self) -> spaces.Box:
        return spaces.Box(-ACTION_LIMIT, ACTION_LIMIT, shape=(self.size,), dtype=np.float32)

    def validated(self, action: np.ndarray) -> list[float]:
        """The action's values as floats clipped to the box; ``ValueError`` for a wrong shape, NaN or inf."""
        array = np.asarray(action, dtype=np.float64)
        if array.shape != (self.size,):
            raise ValueError(f"action must have shape {(self.size,)} for approach {self.approach!r}, got {array.shape}")
        values = array.tolist()
        for v in values:
            if not math.isfinite(v):
                raise ValueError(f"action contains NaN or inf: {values}")
        return [-ACTION_LIMIT if v < -ACTION_LIMIT else min(v, ACTION_LIMIT) for v in values]

    def control_target(self, values: list[float], target: Target) -> Target | None:
        """The intermediate target the action hands the control, once per action; None without a control."""
        raise NotImplementedError

    def command(self, values: list[float], robot: Robot, control_target: Target | None) -> Command:
        """The robot-frame wheel command of one tick, from the (perceived) robot and ``control_target``."""
        raise NotImplementedError


class ControlAction(ActionType):
    """<s_x, s_y, v_x, v_y, theta>: the intermediate target for ``sim.control.go_to_point``.

    Positions scale by the half field length and width (the box covers the
    field), velocities by ``max_velocity_m_s``, the angle by pi. With
    ``origin="target"`` the five values are offsets from the final target on
    the same scales, so action 0 hands the control the target itself.
    """

    approach = "control"
    size = 5

    def __init__(self, field: Field, max_velocity_m_s: float, control_params: ControlParams,
                 origin: str = "field") -> None:
        if origin not in CONTROL_ACTION_ORIGINS:
            raise ValueError(f"unknown control_action_origin {origin!r}; "
                             f"valid control action origins: {', '.join(CONTROL_ACTION_ORIGINS)}")
        self.field = field
        self.max_velocity_m_s = max_velocity_m_s
        self.control_params = control_params
        self.origin = origin

    def control_target(self, values: list[float], target: Target) -> Target:
        fld = self.field
        control_target = Target(
            values[0] * fld.half_length_m,
            values[1] * fld.half_width_m,
            values[4] * math.pi,
            values[2] * self.max_velocity_m_s,
            values[3] * self.max_velocity_m_s,
        )
        if self.origin == "target":
            control_target = Target(target.x + control_target.x, target.y + control_target.y,
                                    target.theta + control_target.theta,
                                    target.v_x + control_target.v_x, target.v_y + control_target.v_y)
        return control_target

    def command(self, values: list[float], robot: Robot, control_target: Target | None) -> Command:
        assert control_target is not None
        return to_robot_command(go_to_point(robot, control_target, self.control_params), robot.theta)

    def action(self, control_target: Target, target: Target) -> np.ndarray | None:
        """The action that hands the control ``control_target`` when the final target is ``target``.

        None when it would lie outside the box. The angle is wrapped: the
        control reads it modulo 2 pi.
        """
        fld = self.field
        origin = target if self.origin == "target" else Target(0.0, 0.0, 0.0)
        theta = wrap_angle(control_target.theta - origin.theta)
        values = ((control_target.x - origin.x) / fld.half_length_m, (control_target.y - origin.y) / fld.half_width_m,
                  (control_target.v_x - origin.v_x) / self.max_velocity_m_s,
                  (control_target.v_y - origin.v_y) / self.max_velocity_m_s, theta / math.pi)
        if any(not -ACTION_LIMIT <= v <= ACTION_LIMIT for v in values):
            return None
        return np.array(values, dtype=np.float32)


class DirectAction(ActionType):
    """<v_x, v_y, omega> in the field frame, scaled by the two maxima, rotated into the robot's frame each tick.

    A linear speed above ``max_velocity_m_s`` is scaled back to it (the box's
    corners would otherwise ask for sqrt(2) times it).
    """

    approach = "direct"
    size = 3

    def __init__(self, max_velocity_m_s: float, max_angular_velocity_rad_s: float) -> None:
        self.max_velocity_m_s = max_velocity_m_s
        self.max_angular_velocity_rad_s = max_angular_velocity_rad_s

    def control_target(self, values: list[float], target: Target) -> None:
        return None

    def motion(self, values: list[float]) -> Motion:
        """The field-frame command the action asks for, the speed capped."""
        v_x = values[0] * self.max_velocity_m_s
        v_y = values[1] * self.max_velocity_m_s
        speed = math.hypot(v_x, v_y)
        if speed > self.max_velocity_m_s:
            scale = self.max_velocity_m_s / speed
            v_x *= scale
            v_y *= scale
        return Motion(v_x, v_y, values[2] * self.max_angular_velocity_rad_s)

    def command(self, values: list[float], robot: Robot, control_target: Target | None) -> Command:
        return to_robot_command(self.motion(values), robot.theta)


def action_factory(options: EnvOptions) -> ControlAction | DirectAction:
    """The action type of ``options.approach``."""
    field = options.field
    assert not isinstance(field, str)  # EnvOptions stores the Field
    if options.approach == "control":
        assert options.control_params is not None  # EnvOptions stores the default
        return ControlAction(field, options.max_velocity_m_s, options.control_params, options.control_action_origin)
    if options.approach == "direct":
        return DirectAction(options.max_velocity_m_s, options.max_angular_velocity_rad_s)
    raise ValueError(f"unknown approach {options.approach!r}; valid approaches: {', '.join(APPROACHES)}")
