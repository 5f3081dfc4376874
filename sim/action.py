"""The environment's action types, one per approach (in the style of HighwayEnv's action types).

* ``ControlAction`` (``approach="control"``): an intermediate target handed to
  the off-field control (thesis Algorithm 1), in field coordinates or as
  offsets from the final target (``control_action_origin``).
* ``DirectAction`` (``approach="direct"``): the command <v_x, v_y, omega> in the field frame.
* ``ResidualAction`` (``approach="residual"``, not the thesis's): a bounded correction to the
  bang-bang follower's command (residual policy learning: Silver et al. 2018, Johannink et al.
  2019), so that action 0 is the hand-made planner.

Each has its ``space`` (a ``Box(-1, 1)``), ``validated`` (the action as
clipped floats, or ``ValueError``) and the mapping to the wheels, in two parts
because an action is held for ``action_repeat`` ticks: ``control_target``
once per action, ``command`` once per tick from the robot as perceived then;
``reset`` at the start of each episode (the residual follower's memory).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from sim.bangbang import BangBangLimits
from sim.control import ControlParams, Motion, go_to_point, to_robot_command
from sim.entities import Command, Robot, Target
from sim.field import Field
from sim.follow import STEP_S, FollowGains, follow_bangbang
from sim.geometry import wrap_angle
from sim.options import APPROACHES, CONTROL_ACTION_ORIGINS, RESIDUAL_HEADING_RANGE_RAD, RESIDUAL_TURNS, EnvOptions

ACTION_LIMIT = 1.0  # the box's bound: values beyond it are clipped to it


def _check_radius(radius_m: float | None) -> None:
    if radius_m is not None and (isinstance(radius_m, bool) or not 0.0 < radius_m < math.inf):
        raise ValueError(f"radius_m must be None or a positive finite distance, got {radius_m!r}")


def near_target_factor(radius_m: float, target: Target, robot: Robot) -> float:
    """``min(1, distance / radius_m)``: what an action type with ``radius_m`` multiplies its values by, the robot
    ``distance`` from the target at the decision."""
    return min(1.0, math.hypot(target.x - robot.x, target.y - robot.y) / radius_m)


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

    def decide(self, values: list[float], target: Target, robot: Robot) -> list[float]:
        """The values held for the action's ticks, from the validated ones, the target and the robot as perceived at
        the decision: the same values unless an action type's ``radius_m`` shrinks them near the target."""
        return values

    def control_target(self, values: list[float], target: Target) -> Target | None:
        """The intermediate target the action hands the control, once per action; None without a control."""
        raise NotImplementedError

    def command(self, values: list[float], robot: Robot, control_target: Target | None) -> Command:
        """The robot-frame wheel command of one tick, from the (perceived) robot and ``control_target``."""
        raise NotImplementedError

    def reset(self) -> None:
        """A new episode begins (an action type with memory forgets it)."""


class ControlAction(ActionType):
    """<s_x, s_y, v_x, v_y, theta>: the intermediate target for ``sim.control.go_to_point``.

    Positions scale by the half field length and width (the box covers the
    field), velocities by ``max_velocity_m_s``, the angle by pi. With
    ``origin="target"`` the five values are offsets from the final target on
    the same scales, so action 0 hands the control the target itself.

    ``radius_m`` (with ``origin="target"`` only; None: off, the thesis's
    scales everywhere): within that distance of the target (the robot as
    perceived at the decision) all five offsets shrink in proportion to the
    distance, by ``near_target_factor``. A unit of action then moves the
    intermediate target by the distance still to go rather than by half the
    field: near the target an offset of 0.02 is 6 cm and 0.02 pi rad (3.6 degrees) on
    the thesis's scales, a large part of the completion tolerances (0.10 m, 7.5
    degrees), and the learned policies dither there for several decisions;
    with the radius the control alone finishes the last centimetres, as it
    does for no RL.
    """

    approach = "control"
    size = 5

    def __init__(self, field: Field, max_velocity_m_s: float, control_params: ControlParams,
                 origin: str = "field", radius_m: float | None = None) -> None:
        if origin not in CONTROL_ACTION_ORIGINS:
            raise ValueError(f"unknown control_action_origin {origin!r}; "
                             f"valid control action origins: {', '.join(CONTROL_ACTION_ORIGINS)}")
        _check_radius(radius_m)
        if radius_m is not None and origin != "target":
            raise ValueError(f"a control action's radius_m shrinks its offsets from the target: it needs origin "
                             f"'target', not {origin!r}")
        self.field = field
        self.max_velocity_m_s = max_velocity_m_s
        self.control_params = control_params
        self.origin = origin
        self.radius_m = radius_m

    def decide(self, values: list[float], target: Target, robot: Robot) -> list[float]:
        if self.radius_m is None:
            return values
        factor = near_target_factor(self.radius_m, target, robot)
        return [value * factor for value in values]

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

    def action(self, control_target: Target, target: Target, robot: Robot | None = None) -> np.ndarray | None:
        """The action that hands the control ``control_target`` when the final target is ``target`` (and the robot
        at the decision is ``robot``, read with ``radius_m``).

        None when it would lie outside the box, or, with the robot on the target itself (no offset possible), when
        ``control_target`` is not the target. The angle is wrapped: the control reads it modulo 2 pi.
        """
        fld = self.field
        origin = target if self.origin == "target" else Target(0.0, 0.0, 0.0)
        theta = wrap_angle(control_target.theta - origin.theta)
        values = ((control_target.x - origin.x) / fld.half_length_m, (control_target.y - origin.y) / fld.half_width_m,
                  (control_target.v_x - origin.v_x) / self.max_velocity_m_s,
                  (control_target.v_y - origin.v_y) / self.max_velocity_m_s, theta / math.pi)
        if self.radius_m is not None:
            if robot is None:
                raise ValueError("a control action with radius_m needs the robot at the decision to invert it")
            factor = near_target_factor(self.radius_m, target, robot)
            if factor == 0.0:
                return np.zeros(self.size, dtype=np.float32) if not any(values) else None
            values = tuple(value / factor for value in values)
        if any(not -ACTION_LIMIT <= v <= ACTION_LIMIT for v in values):
            return None
        return np.array(values, dtype=np.float32)


class DirectAction(ActionType):
    """<v_x, v_y, omega> in the field frame, scaled by the two maxima, rotated into the robot's frame each tick.

    A linear speed above ``max_velocity_m_s`` is scaled back to it (the box's
    corners would otherwise ask for sqrt(2) times it).

    ``radius_m`` (None: off, the thesis's scales everywhere): within that
    distance of the target (the robot as perceived at the decision) the
    linear command, capped as above, shrinks in proportion to the distance
    (``near_target_factor``), so the speed is at most ``max_velocity_m_s``
    times distance over radius: near the target a unit of action is a speed
    the robot can stop from within the completion tolerances, where on the
    thesis's scale 0.02 of it is 0.05 m/s. The angular command keeps its scale.
    """

    approach = "direct"
    size = 3

    def __init__(self, max_velocity_m_s: float, max_angular_velocity_rad_s: float,
                 radius_m: float | None = None) -> None:
        _check_radius(radius_m)
        self.max_velocity_m_s = max_velocity_m_s
        self.max_angular_velocity_rad_s = max_angular_velocity_rad_s
        self.radius_m = radius_m

    def decide(self, values: list[float], target: Target, robot: Robot) -> list[float]:
        if self.radius_m is None:
            return values
        norm = math.hypot(values[0], values[1])
        shrink = near_target_factor(self.radius_m, target, robot) * (min(1.0, 1.0 / norm) if norm > 0.0 else 1.0)
        return [values[0] * shrink, values[1] * shrink, values[2]]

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


class ResidualAction(ActionType):
    """<dv_x, dv_y, domega>: a correction added to the bang-bang follower's command, tick by tick.

    Every tick the follower (``sim.follow.follow_bangbang`` planned with
    ``limits`` towards the episode's target, looking one tick ahead, turning no
    faster than ``max_angular_velocity_rad_s``) proposes a command in the
    direct approach's units, from the perceived robot's position and heading
    and the velocity it last proposed (the perceived one on an episode's first
    tick), as ``study``'s bang-bang baseline plans. The action, times ``scale``
    and held for the action's ticks, is added to that proposal; the sum is
    clipped to the box and driven as ``DirectAction`` drives it. Action 0 is
    the follower's own command at every tick, so an untrained residual policy
    starts as the hand-made planner, as the control approach's action 0 (with
    ``control_action_origin="target"``) is the no-RL control.

    The follower plans on from its own proposal, not from the corrected
    command: a correction is an offset on this tick's command and nothing more.
    Planning from the corrected command made every correction part of the next
    tick's starting velocity, so a held correction accumulated like an
    acceleration: a constant 0.05 (1.5 % of the top speed) doubled the mean
    time to 20 random targets (2124 to 4225 ms), and every residual training
    collapsed in its first few hundred updates (docs/defaults.md section 10).

    With ``turn="heading"`` the third value is not added to the follower's omega: times ``heading_range_rad``
    it offsets the heading the follower turns to (the target angle, ``FollowGains.heading="target"``), and
    the follower's heading loop turns there. An omega correction moves the heading by at most
    ``scale * max_angular_velocity_rad_s / angle_kp`` (0.6 rad at 0.3, 10 rad/s and 5/s) before the loop
    cancels it; a heading offset lets a policy face along its way and turn at the end, as the best known
    planner does, or hold the target angle, whichever the situation favours.

    The proposal passes through float32, as a direct-approach policy's action does, so action 0 gives the ticks
    of the follower acting as a direct policy at the control's 40 Hz exactly.
    """

    approach = "residual"
    size = 3

    def __init__(self, limits: BangBangLimits, max_velocity_m_s: float, max_angular_velocity_rad_s: float,
                 scale: float, turn: str = "omega", heading_range_rad: float = RESIDUAL_HEADING_RANGE_RAD) -> None:
        if turn not in RESIDUAL_TURNS:
            raise ValueError(f"unknown residual turn {turn!r}; valid residual turns: {', '.join(RESIDUAL_TURNS)}")
        self.limits = limits
        self.scale = scale
        self.turn = turn
        self.heading_range_rad = heading_range_rad
        self.direct = DirectAction(max_velocity_m_s, max_angular_velocity_rad_s)
        self.gains = FollowGains(lookahead_s=STEP_S, max_angular_velocity_rad_s=max_angular_velocity_rad_s)
        self._last_velocity: tuple[float, float] | None = None

    def reset(self) -> None:
        self._last_velocity = None

    def validated(self, action: np.ndarray) -> list[float]:
        """As every action type's, but a correction outside the box is an error, not clipped: it would otherwise
        pass for a bounded one."""
        values = super().validated(action)
        raw = np.asarray(action, dtype=np.float64).tolist()
        if raw != values:
            raise ValueError(f"a residual correction must lie in [-{ACTION_LIMIT:g}, {ACTION_LIMIT:g}] (the box; "
                             f"residual_scale sets its size), got {raw}")
        return values

    def control_target(self, values: list[float], target: Target) -> Target:
        return target  # where the follower plans to; the learned values only correct its command

    def proposal(self, robot: Robot, target: Target) -> np.ndarray:
        """The follower's command for this tick in the direct approach's units (float32), before the correction;
        remembers its velocity, which the next tick plans from whatever the correction."""
        direct = self.direct
        planning = robot if self._last_velocity is None else robot._replace(
            v_x=self._last_velocity[0], v_y=self._last_velocity[1])
        motion = follow_bangbang(planning, target, self.limits, self.gains)
        speed = math.hypot(motion.v_x, motion.v_y)
        cap = min(1.0, direct.max_velocity_m_s / speed) if speed > 0.0 else 1.0  # the direct approach's cap
        self._last_velocity = (motion.v_x * cap, motion.v_y * cap)
        return np.array([motion.v_x / direct.max_velocity_m_s, motion.v_y / direct.max_velocity_m_s,
                         motion.omega / direct.max_angular_velocity_rad_s], dtype=np.float32)

    def command(self, values: list[float], robot: Robot, control_target: Target | None) -> Command:
        assert control_target is not None
        goal = control_target
        if self.turn == "heading" and values[2] != 0.0:  # the third value moves the heading goal, not the omega
            goal = control_target._replace(theta=control_target.theta + values[2] * self.heading_range_rad)
        v_x, v_y, omega = self.proposal(robot, goal).tolist()
        if self.turn == "omega":
            omega += self.scale * values[2]
        corrected = [v_x + self.scale * values[0], v_y + self.scale * values[1], omega]  # action 0: the follower
        clipped = [-ACTION_LIMIT if v < -ACTION_LIMIT else min(v, ACTION_LIMIT) for v in corrected]  # as validated
        return self.direct.command(clipped, robot, None)


def action_factory(options: EnvOptions) -> ControlAction | DirectAction | ResidualAction:
    """The action type of ``options.approach``."""
    field = options.field
    assert not isinstance(field, str)  # EnvOptions stores the Field
    if options.approach == "control":
        assert options.control_params is not None  # EnvOptions stores the default
        return ControlAction(field, options.max_velocity_m_s, options.control_params, options.control_action_origin,
                             options.action_radius_m)
    if options.approach == "direct":
        return DirectAction(options.max_velocity_m_s, options.max_angular_velocity_rad_s, options.action_radius_m)
    if options.approach == "residual":
        assert options.residual_limits is not None  # EnvOptions requires them
        return ResidualAction(options.residual_limits, options.max_velocity_m_s, options.max_angular_velocity_rad_s,
                              options.residual_scale, options.residual_turn, options.residual_heading_range_rad)
    raise ValueError(f"unknown approach {options.approach!r}; valid approaches: {', '.join(APPROACHES)}")
