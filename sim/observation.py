"""The environment's observation, as encodings it composes (in the style of HighwayEnv's observation types).

* ``ThesisObservation``: the thesis's vector (chapter 4.1), built from a frame and the target.
* ``RelativeObservation``: 7 values of the target relative to the robot (not the thesis's).
* ``PlanObservation``: 3 values, the bang-bang follower's command (not the thesis's).
* ``Observation``: the thesis's vector with the features that are switched on appended, in that order.

The two feature encodings read only the thesis's values (never the frame), so
they add features, not information, and ``Observation.retarget`` can recompute
them for another target. Each encoding has its ``size`` and ``space`` and an
``observe`` method; the environment composes them with ``observation_factory``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from sim.bangbang import BangBangLimits
from sim.control import Motion
from sim.entities import Frame, Robot, Target
from sim.follow import STEP_S, FollowGains, follow_bangbang, follow_commands
from sim.options import EnvOptions

OBSERVATION_CLIP = 1.2  # every value is clipped to +-this after scaling by its maximum
MAX_BALL_SPEED_M_S = 6.5  # SSL rules: the ball may not be kicked faster
TARGET_SIZE = 6  # the thesis's target values at the vector's start
ROBOT_SIZE = 7  # the thesis's values per robot
RELATIVE_SIZE = 7  # values relative_features appends
PLAN_SIZE = 3  # values plan_features appends


def _box(size: int) -> spaces.Box:
    return spaces.Box(-OBSERVATION_CLIP, OBSERVATION_CLIP, shape=(size,), dtype=np.float32)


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


def relative_features_many(observations: np.ndarray) -> np.ndarray:
    """``relative_features`` of each row of (n, the thesis's values), shape (n, 7), bit for bit.

    The same float32 operations element-wise (the distance through ``math.hypot`` per row, as there).
    """
    o = np.asarray(observations, dtype=np.float32)
    dx, dy = 0.5 * (o[:, 0] - o[:, 10]), 0.5 * (o[:, 1] - o[:, 11])
    cos_t, sin_t, cos_r, sin_r = o[:, 4], o[:, 5], o[:, 15], o[:, 16]
    distances = np.array([math.hypot(x, y) for x, y in zip(dx.tolist(), dy.tolist())], dtype=np.float32)
    return np.column_stack([dx, dy, distances.reshape(-1), 0.5 * (o[:, 2] - o[:, 12]), 0.5 * (o[:, 3] - o[:, 13]),
                            cos_t * cos_r + sin_t * sin_r, sin_t * cos_r - cos_t * sin_r]).astype(np.float32)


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


class ThesisObservation:
    """The thesis's vector: the target, the ball, then each robot (blue then yellow), each value scaled and clipped.

    See ``SSLPathPlanningEnv``'s observation table for the layout; the size is
    17 with the controlled robot alone and 7 more per other robot.
    """

    def __init__(self, max_position_m: float, max_velocity_m_s: float, max_angular_velocity_rad_s: float,
                 n_robots: int) -> None:
        self.n_robots = n_robots
        self.size = TARGET_SIZE + 4 + ROBOT_SIZE * n_robots  # the ball: position and velocity
        # Multiplying by the inverse (not dividing) is what the values have always been computed with.
        self._inv_position = 1.0 / max_position_m
        self._inv_velocity = 1.0 / max_velocity_m_s
        self._inv_angular = 1.0 / max_angular_velocity_rad_s
        self._inv_ball_speed = 1.0 / MAX_BALL_SPEED_M_S

    @property
    def space(self) -> spaces.Box:
        return _box(self.size)

    def target_values(self, target: Target) -> list[float]:
        """The vector's first six values: the target's position, velocity and angle, scaled (not clipped)."""
        p, v = self._inv_position, self._inv_velocity
        return [target.x * p, target.y * p, target.v_x * v, target.v_y * v, math.cos(target.theta), math.sin(target.theta)]

    def observe(self, frame: Frame, target: Target) -> np.ndarray:
        p, v, w = self._inv_position, self._inv_velocity, self._inv_angular
        ball = frame.ball
        values = [
            *self.target_values(target),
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
        return np.clip(observation, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=observation)

    def retarget(self, observation: np.ndarray, target: Target) -> np.ndarray:
        """The thesis's values of ``observation`` with ``target``'s six in place of the episode's (a new array)."""
        retargeted = np.array(observation[:self.size], dtype=np.float32, copy=True)
        retargeted[:TARGET_SIZE] = self.target_values(target)
        np.clip(retargeted[:TARGET_SIZE], -OBSERVATION_CLIP, OBSERVATION_CLIP, out=retargeted[:TARGET_SIZE])
        return retargeted

    def retarget_many(self, observations: Sequence[np.ndarray], targets: Sequence[Target]) -> np.ndarray:
        """``retarget`` of each observation to its target, shape (n, size), bit for bit (the same float32 casts)."""
        if not len(observations):
            return np.empty((0, self.size), dtype=np.float32)
        retargeted = np.stack([np.asarray(observation[:self.size], dtype=np.float32) for observation in observations])
        values = np.array([self.target_values(target) for target in targets], dtype=np.float32).reshape(-1, TARGET_SIZE)
        retargeted[:, :TARGET_SIZE] = np.clip(values, -OBSERVATION_CLIP, OBSERVATION_CLIP, out=values)
        return retargeted


class RelativeObservation:
    """``relative_features``: 7 values computed from the thesis's, appended with ``relative_observation``."""

    size = RELATIVE_SIZE

    @property
    def space(self) -> spaces.Box:
        return _box(self.size)

    def observe(self, thesis: np.ndarray) -> np.ndarray:
        return relative_features(thesis)

    def observe_many(self, thesis_rows: np.ndarray) -> np.ndarray:
        """``observe`` of each row of (n, thesis size), shape (n, 7)."""
        if not len(thesis_rows):
            return np.empty((0, self.size), dtype=np.float32)
        return relative_features_many(thesis_rows)


class PlanObservation:
    """``plan_features``: the bang-bang follower's 3 values, appended with ``plan_observation`` (its limits)."""

    size = PLAN_SIZE

    def __init__(self, limits: BangBangLimits, max_position_m: float, max_velocity_m_s: float,
                 max_angular_velocity_rad_s: float, action_repeat: int) -> None:
        self.limits = limits
        self.max_position_m = max_position_m
        self.max_velocity_m_s = max_velocity_m_s
        self.max_angular_velocity_rad_s = max_angular_velocity_rad_s
        # The follower looks one action ahead (the command is held for the action's ticks) and turns no faster
        # than the direct approach may command.
        self.gains = FollowGains(lookahead_s=action_repeat * STEP_S,
                                 max_angular_velocity_rad_s=max_angular_velocity_rad_s)

    @property
    def space(self) -> spaces.Box:
        return _box(self.size)

    def observe(self, thesis: np.ndarray) -> np.ndarray:
        return plan_features(thesis, self.max_position_m, self.max_velocity_m_s, self.max_angular_velocity_rad_s,
                             self.limits, self.gains)

    def observe_many(self, thesis_rows: np.ndarray) -> np.ndarray:
        """``observe`` of each row of (n, thesis size), shape (n, 3), bit for bit, planned together."""
        return plan_features_many(thesis_rows, self.max_position_m, self.max_velocity_m_s,
                                  self.max_angular_velocity_rad_s, self.limits, self.gains)


FeatureObservation = RelativeObservation | PlanObservation


class Observation:
    """The thesis's vector followed by each feature encoding's values, in the order given."""

    def __init__(self, thesis: ThesisObservation, features: Sequence[FeatureObservation] = ()) -> None:
        self.thesis = thesis
        self.features = tuple(features)
        self.size = thesis.size + sum(feature.size for feature in self.features)

    @property
    def space(self) -> spaces.Box:
        return _box(self.size)

    def feature(self, kind: type) -> FeatureObservation | None:
        """The feature encoding of class ``kind``, None when this observation has none."""
        return next((feature for feature in self.features if isinstance(feature, kind)), None)

    def observe(self, frame: Frame, target: Target) -> np.ndarray:
        return self.extend(self.thesis.observe(frame, target))

    def extend(self, thesis: np.ndarray) -> np.ndarray:
        """The thesis's values ``thesis`` with the features computed from them appended."""
        if not self.features:
            return thesis
        return np.concatenate([thesis, *(feature.observe(thesis) for feature in self.features)])

    def retarget(self, observation: np.ndarray, target: Target) -> np.ndarray:
        """``observation`` as it would read with ``target`` as the episode's target (a new array)."""
        return self.extend(self.thesis.retarget(observation, target))

    def retarget_many(self, observations: Sequence[np.ndarray], targets: Sequence[Target]) -> np.ndarray:
        """``retarget`` of each observation to its target, shape (n, size), bit for bit."""
        if len(observations) != len(targets):
            raise ValueError(f"retarget_many needs as many observations as targets, got {len(observations)} and "
                             f"{len(targets)}")
        base = self.thesis.retarget_many(observations, targets)
        if not self.features:
            return base
        return np.concatenate([base, *(feature.observe_many(base) for feature in self.features)], axis=1)


def observation_factory(options: EnvOptions) -> Observation:
    """The observation ``options`` ask for: the thesis's vector, then the relative values, then the plan's."""
    field = options.field
    assert not isinstance(field, str)  # EnvOptions stores the Field
    thesis = ThesisObservation(field.max_position_m, options.max_velocity_m_s, options.max_angular_velocity_rad_s,
                               options.n_blue + options.n_yellow)
    features: list[FeatureObservation] = []
    if options.relative_observation:
        features.append(RelativeObservation())
    if options.plan_observation is not None:
        features.append(PlanObservation(options.plan_observation, field.max_position_m, options.max_velocity_m_s,
                                        options.max_angular_velocity_rad_s, options.action_repeat))
    return Observation(thesis, features)
