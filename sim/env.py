"""The path-planning environment of the thesis (chapter 4) on our pymunk simulator."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim.bangbang import BangBangLimits
from sim.control import ControlParams, Motion, go_to_point, to_robot_command
from sim.entities import Ball, Command, Frame, Robot, Target
from sim.field import Field, get_field
from sim.follow import STEP_S, FollowGains, follow_bangbang, follow_commands
from sim.geometry import wrap_angle
from sim.reward import ReachPosition, RewardFunction
from sim.robot import RobotSpec
from sim.world import BALL_RADIUS_M, World

APPROACHES = ("control", "direct")
CONTROL_ACTION_ORIGINS = ("field", "target")
TARGET_VELOCITY_MODES = ("zero", "random")
OBSERVATION_CLIP = 1.2
MAX_BALL_SPEED_M_S = 6.5  # SSL rules: the ball may not be kicked faster
START_INSET_M = 0.2  # random starts and targets keep this far inside the field lines
RELATIVE_SIZE = 7  # values relative_features appends
PLAN_SIZE = 3  # values plan_features appends
MAX_TARGET_DRAWS = 1000  # a target_filter rejecting this many in a row is an error, not bad luck


def relative_features(observation: np.ndarray) -> np.ndarray:
    """The target relative to the controlled robot, from the thesis's observation values alone.

    Target minus robot position and velocity (halved, so the field's diagonal
    and opposite full speeds stay within +-1), the distance on the same scale,
    and the cos and sin of the target angle minus the robot's heading. Being a
    function of the thesis's values, it adds no information, only features a
    small network would otherwise have to learn (observation noise applied to
    the thesis's values carries over when this is recomputed from them).
    """
    o = observation
    dx, dy = 0.5 * (o[0] - o[10]), 0.5 * (o[1] - o[11])
    cos_t, sin_t, cos_r, sin_r = o[4], o[5], o[15], o[16]
    return np.array(
        [
            dx,
            dy,
            math.hypot(dx, dy),
            0.5 * (o[2] - o[12]),
            0.5 * (o[3] - o[13]),
            cos_t * cos_r + sin_t * sin_r,
            sin_t * cos_r - cos_t * sin_r,
        ],
        dtype=np.float32,
    )


def observed_state(observation: np.ndarray, max_position_m: float, max_velocity_m_s: float) -> tuple[Robot, Target]:
    """The controlled robot (position, heading, velocity) and the target as the thesis's observation values read."""
    o = observation
    target = Target(float(o[0]) * max_position_m, float(o[1]) * max_position_m, math.atan2(o[5], o[4]),
                    float(o[2]) * max_velocity_m_s, float(o[3]) * max_velocity_m_s)
    robot = Robot(0, False, float(o[10]) * max_position_m, float(o[11]) * max_position_m, math.atan2(o[16], o[15]),
                  float(o[12]) * max_velocity_m_s, float(o[13]) * max_velocity_m_s)
    return robot, target


def plan_features(
    observation: np.ndarray,
    max_position_m: float,
    max_velocity_m_s: float,
    max_angular_velocity_rad_s: float,
    limits: BangBangLimits,
    gains: FollowGains,
) -> np.ndarray:
    """The bang-bang follower's field-frame command <v_x, v_y, omega>, from the thesis's observation values alone.

    ``sim.follow.follow_bangbang`` from the observed robot to the observed
    target: the time-optimal trajectory's velocity ``gains.lookahead_s`` ahead
    with its position correction, and the heading loop. Scaled like the direct
    approach's action (a speed above ``max_velocity_m_s`` scaled back to it),
    so a direct planner that returns these values sends the follower's command.
    Like ``relative_features`` it adds no information the observation lacks,
    only a feature that a small network would otherwise have to learn: here
    the answer of a planner the study already has.
    """
    robot, target = observed_state(observation, max_position_m, max_velocity_m_s)
    return _plan_values(follow_bangbang(robot, target, limits, gains), max_velocity_m_s, max_angular_velocity_rad_s)


def plan_features_many(
    observations: np.ndarray,
    max_position_m: float,
    max_velocity_m_s: float,
    max_angular_velocity_rad_s: float,
    limits: BangBangLimits,
    gains: FollowGains,
) -> np.ndarray:
    """``plan_features`` of each row of ``observations`` (n, the thesis's values), shape (n, 3), bit for bit.

    The plans are made together (``sim.follow.follow_commands``), which is
    what makes hindsight relabelling's few hundred recomputations per episode cheap.
    """
    o = np.asarray(observations, dtype=np.float32).astype(float)  # float32 to float64 is exact, as float() is
    headings = [math.atan2(sin_v, cos_v) for cos_v, sin_v in o[:, [15, 16]].tolist()]
    target_headings = [math.atan2(sin_v, cos_v) for cos_v, sin_v in o[:, [4, 5]].tolist()]
    commands = follow_commands(o[:, [10, 11]] * max_position_m, o[:, [12, 13]] * max_velocity_m_s,
                               np.array(headings, dtype=float).reshape(-1), o[:, [0, 1]] * max_position_m,
                               o[:, [2, 3]] * max_velocity_m_s, np.array(target_headings, dtype=float).reshape(-1),
                               limits, gains)
    v = commands[:, :2]
    speeds = np.array([math.hypot(v_x, v_y) for v_x, v_y in v.tolist()], dtype=float).reshape(-1, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(speeds > max_velocity_m_s, v * max_velocity_m_s / speeds, v)
    values = np.column_stack([v / max_velocity_m_s, commands[:, 2] / max_angular_velocity_rad_s]).astype(np.float32)
    return np.clip(values, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=values)


def _plan_values(motion: Motion, max_velocity_m_s: float, max_angular_velocity_rad_s: float) -> np.ndarray:
    """A follower command scaled like the direct approach's action (a speed above the limit scaled back to it)."""
    v_x, v_y = motion.v_x, motion.v_y
    speed = math.hypot(v_x, v_y)
    if speed > max_velocity_m_s:
        v_x, v_y = v_x * max_velocity_m_s / speed, v_y * max_velocity_m_s / speed
    values = np.array([v_x / max_velocity_m_s, v_y / max_velocity_m_s, motion.omega / max_angular_velocity_rad_s],
                      dtype=np.float32)
    return np.clip(values, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=values)


class SSLPathPlanningEnv(gym.Env):
    """Drive one SSL robot to a target position, angle and velocity.

    The task of the thesis "Exploring Reinforcement Learning in Path Planning
    for Omnidirectional Robot Soccer" (chapter 4) on the project's own pymunk
    simulator: an omnidirectional robot with four torque-limited omni wheels on
    an SSL field, one ball and optionally other robots that stand still.

    ## Action Space
    ``Box(-1, 1)``; values outside are clipped, NaN or inf raise ``ValueError``.

    * ``approach="control"`` (path planning for a given control): shape (5,),
      an intermediate target <s_x, s_y, v_x, v_y, theta> handed to the off-field
      control (thesis Algorithm 1, ``sim.control.go_to_point``). Positions scale
      by the half field length and width (so the box covers the field),
      velocities by ``max_velocity_m_s``, the angle by pi. With
      ``control_action_origin="target"`` (not the thesis's) the same five
      values are offsets from the final target, on the same scales: action 0
      hands the control the target itself, as the no-RL baseline does.
    * ``approach="direct"`` (single component): shape (3,), the command
      <v_x, v_y, omega> in the field frame, scaled by ``max_velocity_m_s`` and
      ``max_angular_velocity_rad_s``; a linear speed above ``max_velocity_m_s``
      is scaled back to it. It is rotated into the robot's frame before it
      reaches the wheels.

    ## Observation Space
    ``Box(-1.2, 1.2, (17 + 7 * extra_robots,), float32)``, thesis chapter 4.1.
    Every value is divided by its maximum and clipped to +-1.2:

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
    (``relative_features``): target minus robot position /2, their distance /2,
    target minus robot velocity /2, cos and sin of the target angle minus the
    robot heading. They add features, not information (what they did to
    training is measured beside ``env.relative_observation`` in params.yaml).

    With ``plan_observation`` (bang-bang limits; not the thesis's) 3 values
    follow those: the bang-bang follower's field-frame command towards the
    target, <v_x, v_y, omega> scaled like the direct approach's action
    (``plan_features``: ``sim.follow.follow_bangbang`` from the observed robot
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
    a uniform position at least ``min_separation_m`` from the robot, a uniform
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
    * ``approach``: ``"control"`` or ``"direct"``.
    * ``field``: ``"hardware"`` (6 x 4 m, default), ``"div_b"``, ``"div_a"``, or a ``Field``.
    * ``reward``: the reward object; default ``ReachPosition()``.
    * ``target_velocity``: ``"zero"`` or ``"random"``.
    * ``n_blue``, ``n_yellow``: robots per team (the controlled robot is blue 0).
    * ``ball_collides``: False makes the ball a ghost, for an obstacle-free field.
    * ``robot_spec``, ``control_params``: physical and control constants.
    * ``max_velocity_m_s`` (2.5), ``max_angular_velocity_rad_s`` (10): action and
      observation scales.
    * ``min_separation_m``: minimum start distance to a random target.
    * ``max_episode_steps``: truncation limit in 25 ms control ticks.
    * ``action_repeat``: control ticks per action (1, the thesis's, by default).
    * ``relative_observation``: append the 7 relative values (False, the thesis's, by default).
    * ``perception``: None (exact) or a callable from the true frame to the perceived one.
    * ``control_action_origin``: ``"field"`` (the thesis's: the intermediate target in field
      coordinates) or ``"target"`` (offsets from the final target); control approach only.
    * ``target_filter``: None (every drawn target) or a predicate of (start robot, target)
      that a random target must pass.
    * ``plan_observation``: None (the thesis's) or the ``BangBangLimits`` of the follower
      whose command the observation appends.
    * ``render_mode``: None or ``"rgb_array"``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(
        self,
        approach: Literal["control", "direct"] = "control",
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
    ) -> None:
        if approach not in APPROACHES:
            raise ValueError(f"unknown approach {approach!r}; valid approaches: {', '.join(APPROACHES)}")
        if target_velocity not in TARGET_VELOCITY_MODES:
            raise ValueError(
                f"unknown target_velocity {target_velocity!r}; valid modes: {', '.join(TARGET_VELOCITY_MODES)}"
            )
        if control_action_origin not in CONTROL_ACTION_ORIGINS:
            raise ValueError(f"unknown control_action_origin {control_action_origin!r}; "
                             f"valid: {', '.join(CONTROL_ACTION_ORIGINS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; valid: None, 'rgb_array'")
        for label, value in (
            ("max_velocity_m_s", max_velocity_m_s),
            ("max_angular_velocity_rad_s", max_angular_velocity_rad_s),
            ("min_separation_m", min_separation_m),
        ):
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{label} must be positive and finite, got {value}")
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be at least 1, got {max_episode_steps}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) or action_repeat < 1:
            raise ValueError(f"action_repeat must be an integer >= 1, got {action_repeat!r}")
        self.action_repeat = action_repeat
        self.control_action_origin = control_action_origin
        self.target_filter = target_filter
        self.targets_drawn = 0
        self.targets_rejected = 0
        self.relative_observation = bool(relative_observation)
        self.plan_observation = plan_observation
        self.perception = perception
        self.approach = approach
        self.field = field if isinstance(field, Field) else get_field(field)
        self.reward_function: RewardFunction = reward if reward is not None else ReachPosition()
        self.target_velocity = target_velocity
        self.control_params = control_params or ControlParams()
        self.max_velocity_m_s = float(max_velocity_m_s)
        self.max_angular_velocity_rad_s = float(max_angular_velocity_rad_s)
        # The follower looks one action ahead (the command is held for the action's ticks) and turns no faster
        # than the direct approach may command.
        self._plan_gains = FollowGains(lookahead_s=action_repeat * STEP_S,
                                       max_angular_velocity_rad_s=self.max_angular_velocity_rad_s)
        self.min_separation_m = float(min_separation_m)
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.world = World(
            self.field, robot_spec, n_blue=n_blue, n_yellow=n_yellow, ball_collides=ball_collides
        )
        playable = 2 * (min(self.field.half_length_m, self.field.half_width_m) - START_INSET_M)
        if self.min_separation_m >= playable:
            raise ValueError(f"min_separation_m {min_separation_m} does not fit on field {self.field.name!r}")

        self.observation_space = spaces.Box(
            -OBSERVATION_CLIP, OBSERVATION_CLIP, shape=(self._thesis_size + (RELATIVE_SIZE if self.relative_observation else 0)
                   + (PLAN_SIZE if plan_observation is not None else 0),),
            dtype=np.float32,
        )
        action_size = 5 if approach == "control" else 3
        self.action_space = spaces.Box(-1.0, 1.0, shape=(action_size,), dtype=np.float32)

        self._inv_position = 1.0 / self.field.max_position_m
        self._inv_velocity = 1.0 / self.max_velocity_m_s
        self._inv_angular = 1.0 / self.max_angular_velocity_rad_s
        self._inv_ball_speed = 1.0 / MAX_BALL_SPEED_M_S
        self._step_ms = round(self.world.step_s * 1000.0, 9)
        self._frame: Frame | None = None
        self._perceived: Frame | None = None
        self._target: Target | None = None
        self._steps = 0
        self._trail: list[tuple[float, float]] = []
        self._control_target: Target | None = None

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

    # ------------------------------------------------------------------- step
    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._frame is None or self._target is None:
            raise RuntimeError("call reset() before step()")
        values = self._validated_action(action)
        control_target = None
        if self.approach == "control":
            fld = self.field
            control_target = Target(
                values[0] * fld.half_length_m,
                values[1] * fld.half_width_m,
                values[4] * math.pi,
                values[2] * self.max_velocity_m_s,
                values[3] * self.max_velocity_m_s,
            )
            if self.control_action_origin == "target":
                goal = self._target
                control_target = Target(goal.x + control_target.x, goal.y + control_target.y,
                                        goal.theta + control_target.theta,
                                        goal.v_x + control_target.v_x, goal.v_y + control_target.v_y)
        total = 0.0
        terms: dict[str, float] = {}
        terminated = truncated = False
        frames = [self._frame]
        for _ in range(self.action_repeat):
            previous = self._frame
            robot = self._perceived.blue[0]  # what the planner and the control see of it
            if control_target is None:
                command = self._direct_command(values, robot.theta)
            else:
                command = to_robot_command(go_to_point(robot, control_target, self.control_params), robot.theta)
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

    def _validated_action(self, action: np.ndarray) -> list[float]:
        array = np.asarray(action, dtype=np.float64)
        if array.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape} for approach {self.approach!r}, "
                f"got {array.shape}"
            )
        values = array.tolist()
        for v in values:
            if not math.isfinite(v):
                raise ValueError(f"action contains NaN or inf: {values}")
        return [-1.0 if v < -1.0 else min(v, 1.0) for v in values]

    def _direct_command(self, values: list[float], theta: float) -> Command:
        v_x = values[0] * self.max_velocity_m_s
        v_y = values[1] * self.max_velocity_m_s
        speed = math.hypot(v_x, v_y)
        if speed > self.max_velocity_m_s:
            scale = self.max_velocity_m_s / speed
            v_x *= scale
            v_y *= scale
        return to_robot_command(Motion(v_x, v_y, values[2] * self.max_angular_velocity_rad_s), theta)

    # ------------------------------------------------------------ observation
    def _target_values(self, target: Target) -> list[float]:
        """The observation's first six values: the target's position, velocity and angle, scaled."""
        p, v = self._inv_position, self._inv_velocity
        return [target.x * p, target.y * p, target.v_x * v, target.v_y * v, math.cos(target.theta), math.sin(target.theta)]

    def _observe(self, frame: Frame) -> np.ndarray:
        target = self._target
        assert target is not None
        p, v, w = self._inv_position, self._inv_velocity, self._inv_angular
        ball = frame.ball
        values = [
            *self._target_values(target),
            ball.x * p,
            ball.y * p,
            ball.v_x * self._inv_ball_speed,
            ball.v_y * self._inv_ball_speed,
        ]
        for robot in frame.blue + frame.yellow:
            values += (
                robot.x * p,
                robot.y * p,
                robot.v_x * v,
                robot.v_y * v,
                robot.v_theta * w,
                math.cos(robot.theta),
                math.sin(robot.theta),
            )
        observation = np.array(values, dtype=np.float32)
        np.clip(observation, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=observation)
        return self._append_features(observation)

    def _append_features(self, observation: np.ndarray) -> np.ndarray:
        """The thesis's values with the optional features computed from them appended."""
        parts = [observation]
        if self.relative_observation:
            parts.append(relative_features(observation))
        if self.plan_observation is not None:
            parts.append(plan_features(observation, self.field.max_position_m, self.max_velocity_m_s,
                                       self.max_angular_velocity_rad_s, self.plan_observation, self._plan_gains))
        return np.concatenate(parts) if len(parts) > 1 else observation

    def retarget(self, observation: np.ndarray, target: Target) -> np.ndarray:
        """``observation`` as it would read with ``target`` as the episode's target (a new array).

        The target's six values are replaced and the relative features
        recomputed (relative and plan features alike); everything else is the
        robot's, ball's and other robots' and stays. Hindsight relabelling
        (``study.learn.hindsight``) uses it.
        """
        return self._append_features(self._retargeted_values(observation, target))

    def retarget_many(self, observations: Sequence[np.ndarray], targets: Sequence[Target]) -> np.ndarray:
        """``retarget`` of each observation to its target, shape (n, observation size): the same values, bit for bit.

        The plan features of all rows are computed together
        (``plan_features_many``), several times faster than row by row.
        """
        if len(observations) != len(targets):
            raise ValueError(f"retarget_many needs as many observations as targets, got {len(observations)} and "
                             f"{len(targets)}")
        rows = [self._retargeted_values(observation, target) for observation, target in zip(observations, targets)]
        base = np.stack(rows) if rows else np.empty((0, self._thesis_size), dtype=np.float32)
        parts = [base]
        if self.relative_observation:
            parts.append(np.stack([relative_features(row) for row in rows]) if rows
                         else np.empty((0, RELATIVE_SIZE), dtype=np.float32))
        if self.plan_observation is not None:
            parts.append(plan_features_many(base, self.field.max_position_m, self.max_velocity_m_s,
                                            self.max_angular_velocity_rad_s, self.plan_observation, self._plan_gains))
        return np.concatenate(parts, axis=1) if len(parts) > 1 else base

    @property
    def _thesis_size(self) -> int:
        """How many of the observation's values are the thesis's: 17 and 7 per other robot."""
        return 10 + 7 * (self.world.n_blue + self.world.n_yellow)

    def _retargeted_values(self, observation: np.ndarray, target: Target) -> np.ndarray:
        """The thesis's values of ``observation`` with ``target``'s six in place of the episode's (a new array)."""
        retargeted = np.array(observation[:self._thesis_size], dtype=np.float32, copy=True)
        retargeted[:6] = self._target_values(target)
        np.clip(retargeted[:6], -OBSERVATION_CLIP, OBSERVATION_CLIP, out=retargeted[:6])
        return retargeted

    def control_action(self, control_target: Target, target: Target) -> np.ndarray | None:
        """The control approach's action that hands the control ``control_target`` when the episode's target is ``target``.

        With ``control_action_origin="field"`` the action does not depend on
        the target; with ``"target"`` it is the offset from it. None when the
        action would lie outside the action box (no action of this
        environment hands the control that intermediate target). Hindsight
        relabelling (``study.learn.hindsight``) re-expresses a stored action for
        another goal with it, so the relabelled transition is one the
        environment can produce.
        """
        if self.approach != "control":
            raise ValueError(f"control_action needs approach 'control', not {self.approach!r}")
        fld = self.field
        origin = target if self.control_action_origin == "target" else Target(0.0, 0.0, 0.0)
        theta = wrap_angle(control_target.theta - origin.theta)  # the control reads the angle modulo 2 pi
        values = ((control_target.x - origin.x) / fld.half_length_m, (control_target.y - origin.y) / fld.half_width_m,
                  (control_target.v_x - origin.v_x) / self.max_velocity_m_s,
                  (control_target.v_y - origin.v_y) / self.max_velocity_m_s, theta / math.pi)
        if any(not -1.0 <= v <= 1.0 for v in values):
            return None
        return np.array(values, dtype=np.float32)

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

