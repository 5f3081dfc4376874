"""The study's configuration: typed sections, profiles, validation. The one reader of params.yaml.

``params.yaml`` holds one section per stage family (``env``, ``control``,
``reward``, ``train``, ``evaluate``) with the default profile's values, and a
``profiles`` mapping whose entries override them (``thesis``, ``smoke``). The
``profile`` key picks one; ``dvc exp run -S profile=thesis`` switches without a
code edit. Every value is checked against the dataclasses below before
anything runs: an unknown key (with a suggestion), a wrong type or an
out-of-range value is a ``ConfigError``, which the CLI turns into one message
and exit code 2.
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

import rewards
from rewards.params import RewardParams, RewardParamsError
from sim.control import ControlParams
from sim.env import APPROACHES, START_INSET_M, TARGET_VELOCITY_MODES
from sim.field import FIELDS


class ConfigError(ValueError):
    """params.yaml is malformed: the message names the key and the fix."""


@dataclass(frozen=True)
class EnvConfig:
    """Environment settings shared by training and evaluation."""

    field: str = "hardware"
    """Field name: hardware (6 x 4 m), div_b or div_a."""
    max_episode_steps: int = 1200
    """Truncation limit of a training episode in 25 ms control ticks (1200 = 30 s, the thesis's)."""
    min_separation_m: float = 0.5
    """Minimum start distance between the robot and a random target."""
    ball_collides: bool = False
    """Whether the ball is a physical obstacle; the thesis removed obstacles."""
    max_velocity_m_s: float = 2.5
    """Action and observation scale for linear velocity."""
    max_angular_velocity_rad_s: float = 10.0
    """Action and observation scale for angular velocity."""
    action_repeat: int = 1
    """Control ticks of 25 ms per learned action (1 is the thesis's 40 Hz planner)."""
    relative_observation: bool = False
    """Append the target relative to the robot to the thesis's observation (sim.env.relative_features)."""


WEIGHT_NAMES = ("k_distance", "k_angle", "k_velocity", "terminal_velocity_penalty")


@dataclass(frozen=True)
class RewardConfig:
    """Tolerances shared by every variant, and each variant's own weights."""

    distance_tolerance_m: float = 0.10
    """DISTANCE_TOLERANCE (reference section 6's completion criterion)."""
    angle_tolerance_rad: float = 0.1309
    """ANGLE_TOLERANCE, 7.5 degrees."""
    velocity_tolerance_m_s: float = 0.20
    """VELOCITY_TOLERANCE."""
    success_bonus: float = 0.0
    """Added to every variant's reward on the step that reaches its terminal state (0: the thesis's)."""
    weights: dict[str, dict[str, float]] = field(default_factory=dict)
    """Per variant: k_distance, k_angle, k_velocity, terminal_velocity_penalty (missing ones are 1)."""


@dataclass(frozen=True)
class EvaluateConfig:
    """The diagonal runs and the random-target runs (reference section 6)."""

    max_episode_steps: int = 1200
    """Time limit of an evaluation run in 25 ms steps (1200 = 30 s, the thesis's)."""
    diagonal_runs: int = 10
    """Runs per diagonal situation (angle right from the start; opposite angle)."""
    random_targets: int = 50
    """Random targets for the success rate."""
    position_noise_m: float = 0.002
    """Standard deviation of the observed positions, SSL-Vision-like (millimetres)."""
    angle_noise_rad: float = 0.005
    """Standard deviation of the observed headings (well under a degree)."""
    start_jitter_m: float = 0.02
    """Half-width of the uniform jitter of the diagonal start position."""
    start_jitter_rad: float = 0.02
    """Half-width of the uniform jitter of the diagonal start heading."""
    seed: int = 1_000_000
    """Base seed of the evaluation runs; run i uses seed + i."""


@dataclass(frozen=True)
class MatrixConfig:
    """Which stages the study runs; dvc.yaml's matrices read these lists."""

    variants: list[str] = field(default_factory=lambda: list(rewards.names()))
    """Variants trained with target velocity zero."""
    moving_variants: list[str] = field(
        default_factory=lambda: ["velocity_tolerance", "velocity_reward", "velocity_terminal", "final"]
    )
    """Variants also trained with random (non-zero) target velocities."""
    approaches: list[str] = field(default_factory=lambda: list(APPROACHES))
    """control and direct."""
    seeds: list[int] = field(default_factory=lambda: [0, 1])
    """Training seeds of the target-velocity-zero stages."""
    moving_seeds: list[int] = field(default_factory=lambda: [0])
    """Training seeds of the random-target-velocity stages."""


@dataclass(frozen=True)
class TrainConfig:
    """DDPG hyperparameters, named as stable-baselines3 names them, and the run's budget."""

    total_timesteps: int = 100_000
    """Environment steps per training stage."""
    learning_rate: float = 1e-3
    """Adam learning rate of actor and critic."""
    buffer_size: int = 200_000
    """Replay buffer capacity."""
    learning_starts: int = 2_000
    """Steps of pure exploration before the first update."""
    batch_size: int = 256
    """Minibatch size."""
    tau: float = 0.005
    """Soft target-update coefficient."""
    gamma: float = 0.99
    """Discount factor."""
    train_freq: int = 4
    """Environment steps between update rounds."""
    gradient_steps: int = 2
    """Gradient steps per update round."""
    n_steps: int = 1
    """Steps of return before bootstrapping from the critic (SB3's n-step replay; 1 is plain DDPG's TD target)."""
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """Hidden layer sizes of actor and critic."""
    action_noise_sigma: float = 0.2
    """Standard deviation of the Gaussian exploration noise, in normalised action units."""
    torch_threads: int = 1
    """torch intra-op threads per stage (one per core when stages run in parallel)."""
    checkpoint_every: int = 20_000
    """Steps between checkpoints."""
    eval_every: int = 5_000
    """Steps between evaluations of the deterministic policy on fixed random targets."""
    eval_targets: int = 30
    """Fixed random targets per periodic evaluation (study/solve.py)."""
    stop_at_success: float | None = None
    """Stop the stage once a periodic evaluation reaches this success rate (null: never)."""


@dataclass(frozen=True)
class StudyConfig:
    """Everything one study run reads, resolved from params.yaml and its profile."""

    profile: str = "default"
    """The profile whose overrides were applied."""
    env: EnvConfig = field(default_factory=EnvConfig)
    control: ControlParams = field(default_factory=ControlParams)
    reward: RewardConfig = field(default_factory=RewardConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)
    matrix: MatrixConfig = field(default_factory=MatrixConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain data, for saving the resolved config beside a model."""
        return asdict(self)

    def reward_params(self, variant: str) -> RewardParams:
        """The variant's RewardParams: shared tolerances, its own weights, bounds from env and control."""
        check_variant(variant)
        return RewardParams(
            max_position_m=FIELDS[self.env.field].max_position_m,
            max_velocity_m_s=self.env.max_velocity_m_s,
            distance_tolerance_m=self.reward.distance_tolerance_m,
            angle_tolerance_rad=self.reward.angle_tolerance_rad,
            velocity_tolerance_m_s=self.reward.velocity_tolerance_m_s,
            success_bonus=self.reward.success_bonus,
            angle_adjust_radius_m=self.control.angle_adjust_radius_m,
            **self.reward.weights.get(variant, {}),
        )


SECTIONS: dict[str, type] = {
    "env": EnvConfig,
    "control": ControlParams,  # thesis Algorithm 1's constants, validated by sim.control
    "reward": RewardConfig,
    "train": TrainConfig,
    "evaluate": EvaluateConfig,
    "matrix": MatrixConfig,
}


def _suggest(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else f"; valid keys: {', '.join(known)}"


def _check_type(where: str, value: Any, annotation: Any) -> Any:
    hint = annotation
    origin = typing.get_origin(hint)
    if origin is list:
        (item,) = typing.get_args(hint)
        if not isinstance(value, list):
            raise ConfigError(f"{where} must be a list, got {type(value).__name__} {value!r}")
        return [_check_type(f"{where}[{i}]", v, item) for i, v in enumerate(value)]
    if origin is dict:
        key_type, value_type = typing.get_args(hint)
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where} must be a mapping, got {type(value).__name__} {value!r}")
        return {
            _check_type(f"{where} key", k, key_type): _check_type(f"{where}.{k}", v, value_type)
            for k, v in value.items()
        }
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None:
            return None
        return _check_type(where, value, options[0])
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} must be an integer, got {type(value).__name__} {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where} must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {type(value).__name__} {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported type {hint!r}")  # pragma: no cover


def _build_section(name: str, cls: type, values: Any) -> Any:
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ConfigError(f"section {name!r} must be a mapping of keys to values, got {values!r}")
    hints = typing.get_type_hints(cls)
    known = [f.name for f in fields(cls)]
    checked = {}
    for key, value in values.items():
        if key not in known:
            raise ConfigError(f"unknown key {name}.{key}{_suggest(str(key), known)}")
        checked[key] = _check_type(f"{name}.{key}", value, hints[key])
    try:
        return cls(**checked)
    except (RewardParamsError, ValueError) as error:
        raise ConfigError(str(error)) from None


def _merge(base: Mapping[str, Any], override: Mapping[str, Any], where: str) -> dict[str, Any]:
    merged = dict(base)
    for key, value in override.items():
        if key not in SECTIONS:
            raise ConfigError(f"unknown section {where}.{key}{_suggest(str(key), list(SECTIONS))}")
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}.{key} must be a mapping, got {value!r}")
        merged[key] = {**(merged.get(key) or {}), **value}
    return merged


def resolve(raw: Mapping[str, Any], profile: str | None = None) -> StudyConfig:
    """Validate a parsed params.yaml and apply its profile (or ``profile`` if given)."""
    if not isinstance(raw, Mapping):
        raise ConfigError("params.yaml must be a mapping of sections")
    allowed = [*SECTIONS, "profile", "profiles"]
    for key in raw:
        if key not in allowed:
            raise ConfigError(f"unknown section {key!r}{_suggest(str(key), allowed)}")
    profiles = raw.get("profiles") or {}
    if not isinstance(profiles, Mapping):
        raise ConfigError("'profiles' must map profile names to section overrides")
    chosen = profile if profile is not None else raw.get("profile", "default")
    valid_profiles = ["default", *profiles]
    if chosen not in valid_profiles:
        raise ConfigError(f"unknown profile {chosen!r}; valid profiles: {', '.join(valid_profiles)}")
    sections = {name: raw.get(name) or {} for name in SECTIONS}
    if chosen != "default":
        sections = _merge(sections, profiles[chosen] or {}, f"profiles.{chosen}")
    built = {name: _build_section(name, cls, sections[name]) for name, cls in SECTIONS.items()}
    env: EnvConfig = built["env"]
    if env.field not in FIELDS:
        raise ConfigError(f"env.field {env.field!r} is unknown; valid fields: {', '.join(sorted(FIELDS))}")
    _check_reward(built["reward"])
    _check_matrix(built["matrix"])
    evaluate: EvaluateConfig = built["evaluate"]
    if evaluate.max_episode_steps <= 0:
        raise ConfigError(f"evaluate.max_episode_steps must be > 0, got {evaluate.max_episode_steps}")
    if evaluate.diagonal_runs <= 0 or evaluate.random_targets < 0:
        raise ConfigError("evaluate.diagonal_runs must be > 0 and evaluate.random_targets >= 0")
    for key in ("position_noise_m", "angle_noise_rad", "start_jitter_m", "start_jitter_rad"):
        if getattr(evaluate, key) < 0:
            raise ConfigError(f"evaluate.{key} must be >= 0, got {getattr(evaluate, key)}")
    train: TrainConfig = built["train"]
    for key in ("total_timesteps", "buffer_size", "batch_size", "train_freq", "gradient_steps", "n_steps",
                "torch_threads", "checkpoint_every", "eval_every", "eval_targets"):
        if getattr(train, key) <= 0:
            raise ConfigError(f"train.{key} must be > 0, got {getattr(train, key)}")
    if not 0.0 < train.learning_rate < 1.0:
        raise ConfigError(f"train.learning_rate must lie in (0, 1), got {train.learning_rate}")
    if not (0.0 < train.gamma <= 1.0 and 0.0 < train.tau <= 1.0):
        raise ConfigError("train.gamma and train.tau must lie in (0, 1]")
    if train.learning_starts < 0 or train.action_noise_sigma < 0:
        raise ConfigError("train.learning_starts and train.action_noise_sigma must be >= 0")
    if not train.net_arch or any(size <= 0 for size in train.net_arch):
        raise ConfigError(f"train.net_arch must be a non-empty list of positive sizes, got {train.net_arch}")
    if train.stop_at_success is not None and not 0.0 < train.stop_at_success <= 1.0:
        raise ConfigError(f"train.stop_at_success must lie in (0, 1] or be null, got {train.stop_at_success}")
    if env.action_repeat <= 0:
        raise ConfigError(f"env.action_repeat must be >= 1, got {env.action_repeat}")
    for key in ("max_velocity_m_s", "max_angular_velocity_rad_s", "min_separation_m"):
        if getattr(env, key) <= 0:
            raise ConfigError(f"env.{key} must be > 0, got {getattr(env, key)}")
    field_spec = FIELDS[env.field]
    playable_m = 2 * (min(field_spec.half_length_m, field_spec.half_width_m) - START_INSET_M)
    if env.min_separation_m >= playable_m:
        raise ConfigError(
            f"env.min_separation_m {env.min_separation_m} m does not fit on field {env.field!r} "
            f"(random starts and targets lie within {playable_m:.1f} m of each other there); lower it"
        )
    if env.max_episode_steps <= 0:
        raise ConfigError(f"env.max_episode_steps must be > 0, got {env.max_episode_steps}")
    return StudyConfig(profile=chosen, **built)


def _check_reward(reward: RewardConfig) -> None:
    for key in ("distance_tolerance_m", "angle_tolerance_rad", "velocity_tolerance_m_s"):
        if getattr(reward, key) <= 0:
            raise ConfigError(f"reward.{key} must be > 0, got {getattr(reward, key)}")
    if reward.success_bonus < 0:
        raise ConfigError(f"reward.success_bonus must be >= 0, got {reward.success_bonus}")
    names = rewards.names()
    for variant, weights in reward.weights.items():
        if variant not in names:
            raise ConfigError(f"unknown variant reward.weights.{variant}{_suggest(variant, names)}")
        for key, value in weights.items():
            if key not in WEIGHT_NAMES:
                raise ConfigError(f"unknown key reward.weights.{variant}.{key}{_suggest(key, list(WEIGHT_NAMES))}")
            if value < 0:
                raise ConfigError(f"reward.weights.{variant}.{key} must be >= 0, got {value}")


def _check_matrix(matrix: MatrixConfig) -> None:
    for variant in [*matrix.variants, *matrix.moving_variants]:
        if variant not in rewards.names():
            raise ConfigError(f"unknown variant {variant!r} in matrix{_suggest(variant, rewards.names())}")
    for approach in matrix.approaches:
        if approach not in APPROACHES:
            raise ConfigError(f"unknown approach {approach!r} in matrix.approaches; valid: {', '.join(APPROACHES)}")
    for key in ("seeds", "moving_seeds"):
        seeds = getattr(matrix, key)
        if not seeds or any(seed < 0 for seed in seeds) or len(set(seeds)) != len(seeds):
            raise ConfigError(f"matrix.{key} must be distinct non-negative integers, got {seeds}")


def load(path: Path | str = "params.yaml", profile: str | None = None) -> StudyConfig:
    """Read, validate and resolve a params file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path} not found; run from the repository root or pass --params PATH")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"{path} is not valid YAML: {error}") from None
    return resolve(raw or {}, profile)


def check_choice(kind: str, value: str, valid: typing.Iterable[str]) -> str:
    """A name from a fixed set, or a ConfigError listing the set."""
    valid = list(valid)
    if value not in valid:
        raise ConfigError(f"unknown {kind} {value!r}; valid: {', '.join(valid)}")
    return value


def check_variant(name: str) -> str:
    return check_choice("reward variant", name, rewards.names())


def check_approach(name: str) -> str:
    return check_choice("approach", name, APPROACHES)


def check_target_velocity(name: str) -> str:
    return check_choice("target-velocity mode", name, TARGET_VELOCITY_MODES)


