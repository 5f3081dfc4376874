"""Every option of ``sim.env.SSLPathPlanningEnv``, validated once, in one frozen dataclass.

The environment keeps its ``EnvOptions`` as ``env.options`` and builds its
observation (``sim.observation``) and action (``sim.action``) from it. Like
the physics modules this one imports no gymnasium: the options are plain values.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from sim.bangbang import BangBangLimits
from sim.control import ControlParams
from sim.entities import Frame, Robot, Target
from sim.field import Field, get_field
from sim.reward import ReachPosition, RewardFunction
from sim.robot import RobotSpec

APPROACHES = ("control", "direct", "residual")  # sim.action's action types
RESIDUAL_SCALE = 0.3
"""The residual approach's default correction: at most 0.3 of each maximum on top of the follower's command."""
RESIDUAL_TURNS = ("omega", "heading")
"""What the residual approach's third value corrects (``sim.action.ResidualAction``): the follower's angular
velocity, or the heading it turns to."""
RESIDUAL_HEADING_RANGE_RAD = 0.5 * math.pi
"""With ``residual_turn="heading"``: the largest offset of the follower's heading goal from the target angle."""
CONTROL_ACTION_ORIGINS = ("field", "target")  # what the control approach's action is relative to
TARGET_VELOCITY_MODES = ("zero", "random")
RENDER_MODES = ("rgb_array",)
START_INSET_M = 0.2  # random starts and targets keep this far inside the field lines
SHORT_HOP_MAX_M = 1.2
"""The longest short hop a random target may be drawn as (``short_hop_fraction``): the route benchmark's hops
are 0.5-1.2 m (``study.scoring.routes.HOP_M``)."""


def _choice(name: str, value: object, valid: tuple[str, ...], noun: str) -> None:
    if value not in valid:
        raise ValueError(f"unknown {name} {value!r}; valid {noun}: {', '.join(valid)}")


def _optional_callable(name: str, value: object, what: str) -> None:
    if value is not None and not callable(value):
        raise ValueError(f"{name} must be None or {what}, got {type(value).__name__}")


@dataclass(frozen=True)
class EnvOptions:
    """The environment's options; see ``SSLPathPlanningEnv``'s "Arguments" for what each means.

    ``field`` may be given by name and is stored as the ``Field``; ``reward``
    and ``control_params`` left None are stored as their defaults
    (``ReachPosition()``, ``ControlParams()``); the three scales are stored as
    floats and the two counts of steps as ints. ``robot_spec`` None stays None
    (``sim.world.World`` takes its default). Invalid values raise
    ``ValueError`` naming the option and what is valid. Change one with
    ``dataclasses.replace`` (validated again).
    """

    approach: Literal["control", "direct", "residual"] = "control"
    field: str | Field = "hardware"
    reward: RewardFunction | None = None
    target_velocity: Literal["zero", "random"] = "zero"
    n_blue: int = 1
    n_yellow: int = 0
    ball_collides: bool = True
    robot_spec: RobotSpec | None = None
    control_params: ControlParams | None = None
    max_velocity_m_s: float = 2.5
    max_angular_velocity_rad_s: float = 10.0
    min_separation_m: float = 0.5
    max_episode_steps: int = 1200
    render_mode: str | None = None
    action_repeat: int = 1
    relative_observation: bool = False
    perception: Callable[[Frame], Frame] | None = None
    control_action_origin: Literal["field", "target"] = "field"
    target_filter: Callable[[Robot, Target], bool] | None = None
    plan_observation: BangBangLimits | None = None
    residual_limits: BangBangLimits | None = None
    residual_scale: float = RESIDUAL_SCALE
    residual_turn: Literal["omega", "heading"] = "omega"
    residual_heading_range_rad: float = RESIDUAL_HEADING_RANGE_RAD
    short_hop_fraction: float = 0.0
    short_hop_max_m: float = SHORT_HOP_MAX_M
    action_radius_m: float | None = None

    def __post_init__(self) -> None:
        # The first checks and their messages are the environment's from before it had EnvOptions, in that order.
        _choice("approach", self.approach, APPROACHES, "approaches")
        _choice("target_velocity", self.target_velocity, TARGET_VELOCITY_MODES, "modes")
        _choice("control_action_origin", self.control_action_origin, CONTROL_ACTION_ORIGINS, "control action origins")
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {self.render_mode!r}; valid: None, "
                             f"{', '.join(repr(m) for m in RENDER_MODES)}")
        for name in ("max_velocity_m_s", "max_angular_velocity_rad_s", "min_separation_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")  # noqa: TRY004
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        for name, least in (("max_episode_steps", 1), ("action_repeat", 1), ("n_blue", 1), ("n_yellow", 0)):
            value = getattr(self, name)  # numbers.Integral: numpy's integers too
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
        field = self.field if isinstance(self.field, Field) else get_field(self.field)  # names the valid fields
        _optional_callable("reward", self.reward, "a sim.reward.RewardFunction")
        _optional_callable("perception", self.perception, "a callable from the true frame to the perceived one")
        _optional_callable("target_filter", self.target_filter, "a predicate of (start robot, target)")
        if self.plan_observation is not None and not isinstance(self.plan_observation, BangBangLimits):
            raise ValueError(f"plan_observation must be None or a sim.bangbang.BangBangLimits, "
                             f"got {type(self.plan_observation).__name__}")
        if self.residual_limits is not None and not isinstance(self.residual_limits, BangBangLimits):
            raise ValueError(f"residual_limits must be None or a sim.bangbang.BangBangLimits, "
                             f"got {type(self.residual_limits).__name__}")
        if self.approach == "residual" and self.residual_limits is None:
            raise ValueError("approach 'residual' needs residual_limits: the BangBangLimits its follower plans with "
                             "(e.g. sim.limits.measure_limits(field.diagonal_direction_rad, 2.5).bangbang())")
        scale = self.residual_scale
        if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not (0.0 < scale <= 2.0):
            raise ValueError(f"residual_scale must be a number in (0, 2], got {scale!r}")
        _choice("residual_turn", self.residual_turn, RESIDUAL_TURNS, "residual turns")
        heading_range = self.residual_heading_range_rad
        if (isinstance(heading_range, bool) or not isinstance(heading_range, numbers.Real)
                or not (0.0 < heading_range <= math.pi)):
            raise ValueError(f"residual_heading_range_rad must be a number in (0, pi], got {heading_range!r}")
        radius = self.action_radius_m
        if radius is not None:
            if isinstance(radius, bool) or not isinstance(radius, numbers.Real) or not (0.0 < radius < math.inf):
                raise ValueError(f"action_radius_m must be None or a positive finite number, got {radius!r}")
            if self.approach == "control" and self.control_action_origin != "target":
                raise ValueError("action_radius_m shrinks the control approach's offsets from the target: it needs "
                                 f"control_action_origin 'target', not {self.control_action_origin!r}")
            if self.approach == "residual":
                raise ValueError("action_radius_m is the control and direct approaches'; the residual approach's "
                                 "corrections are bounded by residual_scale")
        if self.robot_spec is not None and not isinstance(self.robot_spec, RobotSpec):
            raise ValueError(f"robot_spec must be None or a sim.robot.RobotSpec, got {type(self.robot_spec).__name__}")
        if self.control_params is not None and not isinstance(self.control_params, ControlParams):
            raise ValueError(f"control_params must be None or a sim.control.ControlParams, "
                             f"got {type(self.control_params).__name__}")
        playable = 2 * (min(field.half_length_m, field.half_width_m) - START_INSET_M)
        if self.min_separation_m >= playable:
            raise ValueError(f"min_separation_m {self.min_separation_m} does not fit on field {field.name!r}")
        hop_fraction = self.short_hop_fraction
        if (isinstance(hop_fraction, bool) or not isinstance(hop_fraction, numbers.Real)
                or not (0.0 <= hop_fraction <= 1.0)):
            raise ValueError(f"short_hop_fraction must be a number in [0, 1], got {hop_fraction!r}")
        hop_max = self.short_hop_max_m  # read with hops on only
        if hop_fraction > 0.0 and (isinstance(hop_max, bool) or not isinstance(hop_max, numbers.Real)
                                   or not math.isfinite(hop_max) or not (self.min_separation_m < hop_max < playable)):
            raise ValueError(f"short_hop_max_m must be a number above min_separation_m ({self.min_separation_m}) "
                             f"and below the field's playable {playable:g} m, got {hop_max!r}")
        resolved = {
            "field": field,
            "reward": self.reward if self.reward is not None else ReachPosition(),
            "control_params": self.control_params or ControlParams(),
            "max_velocity_m_s": float(self.max_velocity_m_s),
            "max_angular_velocity_rad_s": float(self.max_angular_velocity_rad_s),
            "min_separation_m": float(self.min_separation_m),
            "max_episode_steps": int(self.max_episode_steps),
            "action_repeat": int(self.action_repeat),
            "n_blue": int(self.n_blue),
            "n_yellow": int(self.n_yellow),
            "relative_observation": bool(self.relative_observation),
            "residual_scale": float(self.residual_scale),
            "residual_heading_range_rad": float(self.residual_heading_range_rad),
            "short_hop_fraction": float(self.short_hop_fraction),
            "short_hop_max_m": float(self.short_hop_max_m),
            "action_radius_m": None if radius is None else float(radius),
        }
        for name, value in resolved.items():
            object.__setattr__(self, name, value)  # frozen: the one place the stored values are set

    def replace(self, **changes: object) -> EnvOptions:
        """These options with ``changes``, validated again."""
        return dataclasses.replace(self, **changes)
