"""The path-planning environment of the thesis (chapter 4) on our pymunk simulator."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from sim.action import ControlAction, DirectAction, ResidualAction, action_factory
from sim.bangbang import BangBangLimits
from sim.control import ControlParams
from sim.entities import Ball, Frame, Robot, Target
from sim.field import Field
from sim.observation import (  # re-exported: study and the tests import these from sim.env
    MAX_BALL_SPEED_M_S,
    OBSERVATION_CLIP,
    PLAN_SIZE,
    RELATIVE_SIZE,
    Observation,
    observation_factory,
    observed_state,
    plan_features,
    plan_features_many,
    relative_features,
)
from sim.options import (  # re-exported likewise
    APPROACHES,
    CONTROL_ACTION_ORIGINS,
    RENDER_MODES,
    RESIDUAL_HEADING_RANGE_RAD,
    RESIDUAL_SCALE,
    RESIDUAL_TURNS,
    SHORT_HOP_MAX_M,
    START_INSET_M,
    TARGET_VELOCITY_MODES,
    EnvOptions,
)
from sim.reward import RewardFunction
from sim.robot import RobotSpec
from sim.world import BALL_RADIUS_M, World

__all__ = [
    "APPROACHES",
    "CONTROL_ACTION_ORIGINS",
    "MAX_BALL_SPEED_M_S",
    "MAX_TARGET_DRAWS",
    "OBSERVATION_CLIP",
    "PLAN_SIZE",
    "RELATIVE_SIZE",
    "RESIDUAL_HEADING_RANGE_RAD",
    "RESIDUAL_SCALE",
    "RESIDUAL_TURNS",
    "SHORT_HOP_MAX_M",
    "START_INSET_M",
    "TARGET_VELOCITY_MODES",
    "EnvOptions",
    "SSLPathPlanningEnv",
    "observed_state",
    "plan_features",
    "plan_features_many",
    "relative_features",
]

MAX_TARGET_DRAWS = 1000  # a target_filter rejecting this many in a row is an error, not bad luck


def _option(name: str) -> property:
    """The environment's read-only attribute ``name``: ``env.options.<name>``."""
    return property(lambda env: getattr(env.options, name), doc=f"``options.{name}`` (read-only).")


class SSLPathPlanningEnv(gym.Env):
    """Drive one SSL robot to a target position, angle and velocity.

    The task of the thesis "Exploring Reinforcement Learning in Path Planning
    for Omnidirectional Robot Soccer" (chapter 4) on the project's own pymunk
    simulator: an omnidirectional robot with four torque-limited omni wheels on
    an SSL field, one ball and optionally other robots that stand still.

    The environment composes its action type (``env.action_type``, from
    ``sim.action``) and its observation (``env.observation_type``, from
    ``sim.observation``) from its options (``env.options``, a frozen
    ``sim.options.EnvOptions``); the options also read as attributes
    (``env.approach``, ``env.plan_observation``, ...).

    ## Action Space
    ``Box(-1, 1)``; values outside are clipped, NaN or inf raise ``ValueError``
    (``sim.action.ActionType.validated``).

    * ``approach="control"`` (path planning for a given control;
      ``sim.action.ControlAction``): shape (5,), an intermediate target <s_x, s_y, v_x, v_y, theta> handed to the off-field
      control (thesis Algorithm 1, ``sim.control.go_to_point``). Positions scale
      by the half field length and width (so the box covers the field),
      velocities by ``max_velocity_m_s``, the angle by pi. With
      ``control_action_origin="target"`` (not the thesis's) the same five
      values are offsets from the final target, on the same scales: action 0
      hands the control the target itself, as the no-RL baseline does; with
      ``action_radius_m`` too, within that distance of the target every
      offset is multiplied by ``distance / action_radius_m``.
    * ``approach="direct"`` (single component; ``sim.action.DirectAction``): shape (3,), the command
      <v_x, v_y, omega> in the field frame, scaled by ``max_velocity_m_s`` and
      ``max_angular_velocity_rad_s``; a linear speed above ``max_velocity_m_s``
      is scaled back to it; with ``action_radius_m``, within that distance of
      the target the linear command is multiplied by ``distance /
      action_radius_m``. It is rotated into the robot's frame before it
      reaches the wheels.
    * ``approach="residual"`` (not the thesis's; ``sim.action.ResidualAction``): shape (3,), a
      correction <dv_x, dv_y, domega> to the bang-bang follower's command, on the direct
      approach's scales times ``residual_scale``. Every tick the follower
      (``sim.follow.follow_bangbang`` with ``residual_limits``, from the perceived robot and the
      velocity it last proposed) proposes the direct approach's action; the held correction is
      added, the sum clipped to the box and driven as the direct approach drives it. Action 0
      is the follower at the control's 40 Hz, tick for tick; a correction offsets its own
      tick's command only (the follower plans on from its own proposal). With
      ``residual_turn="heading"`` the third value is not added to omega: times
      ``residual_heading_range_rad`` it offsets the heading the follower turns to from the target
      angle, so a policy may face another way on the road and turn at the end (the follower's
      heading loop would cancel an omega correction at the next tick).

    ## Observation Space
    ``Box(-1.2, 1.2, (17 + 7 * extra_robots,), float32)``, thesis chapter 4.1
    (``sim.observation.ThesisObservation``), then the features switched on
    (``sim.observation.Observation`` composes them). Every value is divided by
    its maximum and clipped to +-1.2:

    | index | observation | divided by |
    |---|---|---|
    | 0, 1 | target position s_x, s_y | ``max_position_m`` (3.8 m on 6 x 4) |
    | 2, 3 | target velocity v_x, v_y | ``max_velocity_m_s`` |
    | 4, 5 | cos, sin of the target angle | 1 |
    | 6, 7 | ball position | ``max_position_m`` |
    | 8, 9 | ball velocity | 6.5 m/s (SSL kick limit) |
    | 10, 11 | controlled robot position | ``max_position_m`` |
    | 12, 13 | controlled robot velocity | ``max_velocity_m_s`` |
    | 14 | controlled robot angular velocity, rad/s | ``max_angular_velocity_rad_s`` |
    | 15, 16 | cos, sin of the controlled robot's angle | 1 |
    | 17 + 7k ... | the same 7 values for the other robots, blue then yellow | |

    With ``relative_observation=True`` (not the thesis's; the study's default
    profile) 7 values follow, computed from the ones above
    (``sim.observation.RelativeObservation``, ``relative_features``): target minus robot position /2, their distance /2,
    target minus robot velocity /2, cos and sin of the target angle minus the
    robot heading. They add features, not information (what they did to
    training is measured beside ``env.relative_observation`` in params.yaml).

    With ``plan_observation`` (bang-bang limits; not the thesis's) 3 values
    follow those: the bang-bang follower's field-frame command towards the
    target, <v_x, v_y, omega> scaled like the direct approach's action
    (``sim.observation.PlanObservation``, ``plan_features``:
    ``sim.follow.follow_bangbang`` from the observed robot
    state, at those limits, looking one action, ``action_repeat`` ticks, ahead).
    Again computed from the values above: a feature, not information.

    ## Rewards
    The environment receives its reward as an object (``sim.reward.RewardFunction``)
    called with the previous frame, the current frame and the target; it returns
    the reward, whether the episode terminates, and named terms. The study's
    designs are in the ``rewards`` package; the default, ``ReachPosition``, is a
    trivial sparse reward for the simulator's own tests.

    ## Starting State
    Drawn only from ``self.np_random``: the robot at rest at a uniform position
    at least 0.2 m inside the field lines with a uniform heading; the target at
    a uniform position at least ``min_separation_m`` from the robot (with
    probability ``short_hop_fraction``, 0 by default, a short hop instead: a
    uniform distance from ``min_separation_m`` to ``short_hop_max_m`` in a
    uniform direction, kept 0.2 m inside the lines), a uniform
    angle, and a velocity of zero (``target_velocity="zero"``) or of uniform
    direction and uniform magnitude up to ``max_velocity_m_s``
    (``target_velocity="random"``); the ball at rest and the other robots at
    rest, uniform, not overlapping. With ``target_filter`` (for example
    ``sim.reachable.ReachableTargets``: the time-optimal trajectory stays on
    the field and arrives in time) a drawn target the filter rejects is drawn
    again, position, angle and velocity alike, all from ``self.np_random``, so
    the same seed gives the same targets; ``targets_drawn`` and
    ``targets_rejected`` count the draws since construction.
    ``reset(options={"frame": Frame, "target": Target})`` starts from an
    explicit frame and target instead (either may be given alone; an explicit
    target is not filtered).

    ## Action Repeat
    With ``action_repeat=n`` each action is held for n control ticks of 25 ms:
    the control approach's intermediate target goes to Algorithm 1 at every
    tick (a planner at 40/n Hz above a 40 Hz controller), the direct approach's
    command is resent. The reward is summed over the ticks, termination is
    checked after every tick (so no pass through the tolerance is missed), and
    the episode's time stays exact in ``info["elapsed_ms"]``. n = 1 is the
    thesis's environment.

    ## Episode End
    Terminated when the reward says so; truncated after ``max_episode_steps``
    control ticks of 25 ms (1200 = 30 s), whatever the action repeat, so the
    time limit is the same simulated time.

    ## Perception
    ``perception`` (None: exact) maps the true frame to the frame a planner
    perceives, for example ``sim.perception.VisionNoise``. It is applied to
    every frame, once per 25 ms tick: the observation is built from the
    perceived frame, and the control approach's off-field control and the
    direct approach's rotation into the robot frame read the perceived robot,
    as they would on a real field. The reward (and so termination) is judged on
    the true frames. ``perceived_frame`` is the last one. Assign
    ``env.perception`` before ``reset`` to change it between episodes.

    ## Info
    ``elapsed_ms`` (simulated time since reset), ``is_success`` (terminated by
    the reward), ``reward_<term>`` for each reward term, ``command`` (the
    robot-frame ``Command`` sent to the wheels), ``control_target`` (the
    control approach's intermediate ``Target``; None for ``direct``) and
    ``frames`` (the true frame before the step, then after each of its ticks).

    ## Arguments
    Every argument is an ``EnvOptions`` field, validated there: an invalid
    value raises ``ValueError`` naming the argument and the valid values.

    * ``approach``: ``"control"``, ``"direct"`` or ``"residual"``.
    * ``field``: ``"hardware"`` (6 x 4 m, default), ``"div_b"``, ``"div_a"``, or a ``Field``.
    * ``reward``: the reward object; default ``ReachPosition()``.
    * ``target_velocity``: ``"zero"`` or ``"random"``.
    * ``n_blue``, ``n_yellow``: robots per team (the controlled robot is blue 0).
    * ``ball_collides``: False makes the ball a ghost, for an obstacle-free field.
    * ``robot_spec``, ``control_params``: physical and control constants.
    * ``max_velocity_m_s`` (2.5), ``max_angular_velocity_rad_s`` (10): action and
      observation scales.
    * ``min_separation_m``: minimum start distance to a random target.
    * ``short_hop_fraction`` (0): the share of random targets drawn as short hops, at most
      ``short_hop_max_m`` (1.2) from the robot; 0 draws exactly the uniform targets (no extra draw).
    * ``max_episode_steps``: truncation limit in 25 ms control ticks.
    * ``action_repeat``: control ticks per action (1, the thesis's, by default).
    * ``relative_observation``: append the 7 relative values (False, the thesis's, by default).
    * ``perception``: None (exact) or a callable from the true frame to the perceived one.
    * ``control_action_origin``: ``"field"`` (the thesis's: the intermediate target in field
      coordinates) or ``"target"`` (offsets from the final target); control approach only.
    * ``action_radius_m`` (None, the thesis's scales): within this distance of the target (the robot
      as perceived at each decision) the action's reach shrinks in proportion to the distance: the
      control approach's five offsets (``control_action_origin="target"`` only), the direct
      approach's linear command (``sim.action``); not for the residual approach.
    * ``target_filter``: None (every drawn target) or a predicate of (start robot, target)
      that a random target must pass.
    * ``plan_observation``: None (the thesis's) or the ``BangBangLimits`` of the follower
      whose command the observation appends.
    * ``residual_limits``: the ``BangBangLimits`` the residual approach's follower plans with
      (required for it, ignored otherwise); ``residual_scale`` (0.3): the largest correction,
      as a fraction of each maximum, in (0, 2]; ``residual_turn``: ``"omega"`` (the third value
      corrects the angular velocity, on the same scale) or ``"heading"`` (it offsets the follower's
      heading goal by up to ``residual_heading_range_rad``, pi/2, in (0, pi]).
    * ``render_mode``: None or ``"rgb_array"``.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 40}  # 40 Hz: one frame per 25 ms tick

    def __init__(
        self,
        approach: Literal["control", "direct", "residual"] = "control",
        field: str | Field = "hardware",
        reward: RewardFunction | None = None,
        target_velocity: Literal["zero", "random"] = "zero",
        n_blue: int = 1,
        n_yellow: int = 0,
        ball_collides: bool = True,
        robot_spec: RobotSpec | None = None,
        control_params: ControlParams | None = None,
        max_velocity_m_s: float = 2.5,
        max_angular_velocity_rad_s: float = 10.0,
        min_separation_m: float = 0.5,
        max_episode_steps: int = 1200,
        render_mode: str | None = None,
        action_repeat: int = 1,
        relative_observation: bool = False,
        perception: Callable[[Frame], Frame] | None = None,
        control_action_origin: Literal["field", "target"] = "field",
        target_filter: Callable[[Robot, Target], bool] | None = None,
        plan_observation: BangBangLimits | None = None,
        residual_limits: BangBangLimits | None = None,
        residual_scale: float = RESIDUAL_SCALE,
        residual_turn: Literal["omega", "heading"] = "omega",
        residual_heading_range_rad: float = RESIDUAL_HEADING_RANGE_RAD,
        short_hop_fraction: float = 0.0,
        short_hop_max_m: float = SHORT_HOP_MAX_M,
        action_radius_m: float | None = None,
    ) -> None:
        self.options = EnvOptions(
            approach=approach, field=field, reward=reward, target_velocity=target_velocity, n_blue=n_blue,
            n_yellow=n_yellow, ball_collides=ball_collides, robot_spec=robot_spec, control_params=control_params,
            max_velocity_m_s=max_velocity_m_s, max_angular_velocity_rad_s=max_angular_velocity_rad_s,
            min_separation_m=min_separation_m, max_episode_steps=max_episode_steps, render_mode=render_mode,
            action_repeat=action_repeat, relative_observation=relative_observation, perception=perception,
            control_action_origin=control_action_origin, target_filter=target_filter,
            plan_observation=plan_observation, residual_limits=residual_limits, residual_scale=residual_scale,
            residual_turn=residual_turn, residual_heading_range_rad=residual_heading_range_rad,
            short_hop_fraction=short_hop_fraction, short_hop_max_m=short_hop_max_m,
            action_radius_m=action_radius_m,
        )
        options = self.options
        self.targets_drawn = 0
        self.targets_rejected = 0
        self.world = World(self.field, options.robot_spec, n_blue=options.n_blue, n_yellow=options.n_yellow,
                           ball_collides=options.ball_collides)
        self.observation_type: Observation = observation_factory(options)
        self.action_type: ControlAction | DirectAction | ResidualAction = action_factory(options)
        self.observation_space = self.observation_type.space
        self.action_space = self.action_type.space

        self._step_ms = round(self.world.step_s * 1000.0, 9)
        self._frame: Frame | None = None
        self._perceived: Frame | None = None
        self._target: Target | None = None
        self._steps = 0
        self._trail: list[tuple[float, float]] = []
        self._control_target: Target | None = None

    # ---------------------------------------------------------------- options
    # Every option reads as the attribute it was before EnvOptions (study reads several); only perception is
    # assignable, the others are fixed at construction like the spaces built from them.
    approach = _option("approach")
    field = _option("field")  # the Field, also when given by name
    reward_function = _option("reward")
    target_velocity = _option("target_velocity")
    control_params = _option("control_params")
    max_velocity_m_s = _option("max_velocity_m_s")
    max_angular_velocity_rad_s = _option("max_angular_velocity_rad_s")
    min_separation_m = _option("min_separation_m")
    max_episode_steps = _option("max_episode_steps")
    render_mode = _option("render_mode")  # type: ignore[assignment]  # gym.Env's is a plain class attribute
    action_repeat = _option("action_repeat")
    relative_observation = _option("relative_observation")
    control_action_origin = _option("control_action_origin")
    target_filter = _option("target_filter")
    plan_observation = _option("plan_observation")
    residual_limits = _option("residual_limits")
    residual_scale = _option("residual_scale")
    residual_turn = _option("residual_turn")
    residual_heading_range_rad = _option("residual_heading_range_rad")
    short_hop_fraction = _option("short_hop_fraction")
    short_hop_max_m = _option("short_hop_max_m")
    action_radius_m = _option("action_radius_m")

    @property
    def perception(self) -> Callable[[Frame], Frame] | None:
        return self.options.perception

    @perception.setter
    def perception(self, perception: Callable[[Frame], Frame] | None) -> None:
        """Assignable between episodes (the evaluation draws a new noise per run); the options follow."""
        self.options = self.options.replace(perception=perception)

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"frame", "target"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; valid: 'frame', 'target'")
        frame = options.get("frame")
        target = options.get("target")
        if frame is None:
            frame = self._random_frame()
        elif not isinstance(frame, Frame):
            raise TypeError(f"reset option 'frame' must be a sim.Frame, got {type(frame).__name__}")
        if target is None:
            target = self._random_target(frame.blue[0])
        elif not isinstance(target, Target):
            raise TypeError(f"reset option 'target' must be a sim.Target, got {type(target).__name__}")
        if not all(math.isfinite(v) for v in target):
            raise ValueError(f"target has a NaN or inf value: {target}")
        self._frame = self.world.reset(frame._replace(time_s=0.0))
        self._perceived = self._perceive(self._frame)
        self._target = target
        self._steps = 0
        self._control_target = None
        self.action_type.reset()
        self._trail = [(self._frame.blue[0].x, self._frame.blue[0].y)]
        return self._observe(self._perceived), {"elapsed_ms": 0.0}

    def _perceive(self, frame: Frame) -> Frame:
        return frame if self.perception is None else self.perception(frame)

    def _uniform_point(self, inset_m: float) -> tuple[float, float]:
        hx = self.field.half_length_m - inset_m
        hy = self.field.half_width_m - inset_m
        return float(self.np_random.uniform(-hx, hx)), float(self.np_random.uniform(-hy, hy))

    def _random_frame(self) -> Frame:
        radius = self.world.robot_spec.radius_m
        placed: list[tuple[float, float, float]] = []  # x, y, keep-out radius

        def free_point(clearance_m: float) -> tuple[float, float]:
            for _ in range(1000):
                x, y = self._uniform_point(START_INSET_M)
                if all(math.hypot(x - px, y - py) > clearance_m + pr for px, py, pr in placed):
                    return x, y
            raise RuntimeError("could not place every body on the field without overlap")

        robots = []
        world = self.world
        for index in range(world.n_blue + world.n_yellow):
            x, y = free_point(radius + 0.05)
            placed.append((x, y, radius))
            theta = float(self.np_random.uniform(-math.pi, math.pi))
            yellow = index >= world.n_blue
            robots.append(Robot(index - world.n_blue if yellow else index, yellow, x, y, theta))
        bx, by = free_point(BALL_RADIUS_M + 0.05)
        return Frame(0.0, Ball(bx, by), tuple(robots[: world.n_blue]), tuple(robots[world.n_blue :]))

    def _random_target(self, robot: Robot) -> Target:
        for _ in range(MAX_TARGET_DRAWS):
            target = self._draw_target(robot)
            self.targets_drawn += 1
            if self.target_filter is None or self.target_filter(robot, target):
                return target
            self.targets_rejected += 1
        raise RuntimeError(f"target_filter {self.target_filter!r} rejected {MAX_TARGET_DRAWS} targets in a row "
                           f"from {robot}; loosen it or pass the target with reset(options={{'target': ...}})")

    def _draw_target(self, robot: Robot) -> Target:
        # The coin is drawn only when hops are on, so short_hop_fraction 0 leaves every draw as it was.
        if self.short_hop_fraction > 0.0 and self.np_random.random() < self.short_hop_fraction:
            x, y = self._hop_point(robot)
        else:
            for _ in range(1000):
                x, y = self._uniform_point(START_INSET_M)
                if math.hypot(x - robot.x, y - robot.y) >= self.min_separation_m:
                    break
            else:  # pragma: no cover - prevented by the constructor's check
                raise RuntimeError("could not place a target far enough from the robot")
        theta = float(self.np_random.uniform(-math.pi, math.pi))
        if self.target_velocity == "zero":
            return Target(x, y, theta)
        direction = float(self.np_random.uniform(-math.pi, math.pi))
        speed = float(self.np_random.uniform(0.0, self.max_velocity_m_s))
        return Target(x, y, theta, speed * math.cos(direction), speed * math.sin(direction))

    def _hop_point(self, robot: Robot) -> tuple[float, float]:
        """A short hop from ``robot``: a uniform distance in [min_separation_m, short_hop_max_m], a uniform
        direction, drawn again until it lies ``START_INSET_M`` inside the field lines."""
        hx = self.field.half_length_m - START_INSET_M
        hy = self.field.half_width_m - START_INSET_M
        for _ in range(1000):
            distance = float(self.np_random.uniform(self.min_separation_m, self.short_hop_max_m))
            direction = float(self.np_random.uniform(-math.pi, math.pi))
            x, y = robot.x + distance * math.cos(direction), robot.y + distance * math.sin(direction)
            if abs(x) <= hx and abs(y) <= hy:
                return x, y
        raise RuntimeError(f"could not place a short hop inside the field from {robot}")  # pragma: no cover

    # ------------------------------------------------------------------- step
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._frame is None or self._target is None:
            raise RuntimeError("call reset() before step()")
        # the values held for the action's ticks, from the robot as perceived at the decision (action_radius_m)
        values = self.action_type.decide(self.action_type.validated(action), self._target, self._perceived.blue[0])
        control_target = self.action_type.control_target(values, self._target)  # None: the direct approach
        total = 0.0
        terms: dict[str, float] = {}
        terminated = truncated = False
        frames = [self._frame]
        for _ in range(self.action_repeat):
            previous = self._frame
            robot = self._perceived.blue[0]  # what the planner and the control see of it
            command = self.action_type.command(values, robot, control_target)
            frame = self.world.step((command,))
            self._frame = frame
            frames.append(frame)
            self._perceived = self._perceive(frame)
            self._steps += 1
            result = self.reward_function(previous, frame, self._target)
            total += result.reward
            for name, value in result.terms.items():
                terms[name] = terms.get(name, 0.0) + value
            if self.render_mode is not None:
                self._trail.append((frame.blue[0].x, frame.blue[0].y))
            terminated = bool(result.terminated)
            truncated = not terminated and self._steps >= self.max_episode_steps
            if terminated or truncated:
                break
        info: dict[str, Any] = {
            "elapsed_ms": self._steps * self._step_ms,
            "is_success": terminated,
            "command": command,
            "control_target": control_target,
            "frames": tuple(frames),
        }
        for name, value in terms.items():
            info["reward_" + name] = value
        if self.render_mode is not None:
            self._control_target = control_target
        return self._observe(self._perceived), float(total), terminated, truncated, info

    # ------------------------------------------------------------ observation
    def _observe(self, frame: Frame) -> np.ndarray:
        target = self._target
        assert target is not None
        return self.observation_type.observe(frame, target)

    def retarget(self, observation: np.ndarray, target: Target) -> np.ndarray:
        """``observation`` as it would read with ``target`` as the episode's target (a new array).

        The target's six values are replaced and the features computed from
        the thesis's values recomputed (relative and plan features alike);
        everything else is the robot's, ball's and other robots' and stays.
        Hindsight relabelling (``study.learn.hindsight``) uses it.
        """
        return self.observation_type.retarget(observation, target)

    def retarget_many(self, observations: Sequence[np.ndarray], targets: Sequence[Target]) -> np.ndarray:
        """``retarget`` of each observation to its target, shape (n, observation size): the same values, bit for bit.

        The plan features of all rows are computed together
        (``plan_features_many``), several times faster than row by row.
        """
        return self.observation_type.retarget_many(observations, targets)

    def control_action(self, control_target: Target, target: Target, robot: Robot | None = None) -> np.ndarray | None:
        """The control approach's action that hands the control ``control_target`` when the episode's target is ``target``.

        With ``control_action_origin="field"`` the action does not depend on
        the target; with ``"target"`` it is the offset from it. None when the
        action would lie outside the action box (no action of this
        environment hands the control that intermediate target). Hindsight
        relabelling (``study.learn.hindsight``) re-expresses a stored action for
        another goal with it, so the relabelled transition is one the
        environment can produce (``ControlAction.action``). ``robot`` is the
        robot at the decision, which ``action_radius_m`` reads.
        """
        if not isinstance(self.action_type, ControlAction):
            raise ValueError(f"control_action needs approach 'control', not {self.approach!r}")  # noqa: TRY004 (as before)
        return self.action_type.action(control_target, target, robot)

    # ---------------------------------------------------------------- access
    @property
    def frame(self) -> Frame:
        """The current frame (after the last reset or step)."""
        if self._frame is None:
            raise RuntimeError("call reset() first")
        return self._frame

    @property
    def perceived_frame(self) -> Frame:
        """The current frame as the planner perceives it (the true one without ``perception``)."""
        if self._perceived is None:
            raise RuntimeError("call reset() first")
        return self._perceived

    @property
    def target(self) -> Target:
        """The episode's target."""
        if self._target is None:
            raise RuntimeError("call reset() first")
        return self._target

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        from sim.render import draw_frame

        return draw_frame(
            self.field,
            self.frame,
            self.target,
            robot_radius_m=self.world.robot_spec.radius_m,
            trail=self._trail,
            control_target=self._control_target,
        )

