"""The study's configuration: typed sections, profiles, validation. The one reader of params.yaml.

``params.yaml`` holds one section per stage family (``env``, ``control``,
``reward``, ``train``, ``evaluate``, ``matrix``) with the default profile's
values, and a ``profiles`` mapping whose entries override them (``thesis``,
``smoke``). The ``profile`` key picks one; ``dvc exp run -S profile=thesis``
switches without a code edit.

One home for each value: the dataclasses below have no defaults, so every key
must be written in params.yaml (``sim.control.ControlParams`` keeps its own
defaults, being sim's, but params.yaml still lists each of its fields). Each
field's range sits beside it (``_key``). ``resolve`` checks the default profile
and every entry of ``profiles``, whichever is selected: an unknown key (with a
suggestion), a wrong type, an out-of-range value or a missing key is a
``ConfigError``, which the CLI turns into one message and exit code 2.

``STAGE_PARAMS`` names the keys each kind of stage reads; dvc.yaml's
``params:`` lists are exactly these (tests/study/test_stage_params.py), and
``StudyConfig.stage_params`` gives a stage its own view of the config.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import yaml

import rewards
from rewards.params import RewardParams, RewardParamsError
from sim.arrival import Tolerances
from sim.control import ControlParams
from sim.env import APPROACHES, CONTROL_ACTION_ORIGINS, START_INSET_M, TARGET_VELOCITY_MODES
from sim.field import FIELDS
from sim.world import SUBSTEP_S, SUBSTEPS_PER_STEP
from study.errors import StudyError

CONTROL_TICK_S = SUBSTEP_S * SUBSTEPS_PER_STEP
"""The environment's 25 ms control tick, the unit of ``*.max_episode_steps``."""


class ConfigError(StudyError, ValueError):
    """params.yaml is malformed: the message names the key and the fix."""


# ------------------------------------------------------------------ ranges
def _number(value: float) -> str:
    return "pi" if value == math.pi else f"{value:g}"


@dataclass(frozen=True)
class Bounds:
    """The values a number may take: ``low`` and/or ``high``, each included unless ``*_open``."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __contains__(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (self.high is not None and (value >= self.high if self.high_open else value > self.high))

    def __str__(self) -> str:
        if self.low is not None and self.high is not None:
            return (f"lie in {'(' if self.low_open else '['}{_number(self.low)}, "
                    f"{_number(self.high)}{')' if self.high_open else ']'}")
        if self.low is not None:
            return f"be {'>' if self.low_open else '>='} {_number(self.low)}"
        return f"be {'<' if self.high_open else '<='} {_number(self.high)}"


POSITIVE = Bounds(0, low_open=True)
NON_NEGATIVE = Bounds(0)
AT_LEAST_ONE = Bounds(1)
BELOW_PI = Bounds(high=math.pi, high_open=True)
AT_MOST_PI = Bounds(high=math.pi)
UNIT_OPEN_CLOSED = Bounds(0, 1, low_open=True)
"""(0, 1]: a discount, a soft-update rate, a success rate."""


def _key(
    *bounds: Bounds,
    choices: Callable[[], Sequence[str]] | None = None,
    noun: str = "name",
    non_empty: bool = False,
    distinct: bool = False,
    check: Callable[[str, Any], None] | None = None,
) -> Any:
    """A required field and what its value may be (checked in order; a list's checks apply to each item)."""
    return dataclasses.field(metadata={"bounds": bounds, "choices": choices, "noun": noun, "non_empty": non_empty,
                                       "distinct": distinct, "check": check})


# ------------------------------------------------------------------ sections
@dataclass(frozen=True)
class EnvConfig:
    """Environment settings shared by training and evaluation."""

    field: str = _key(choices=lambda: sorted(FIELDS), noun="field")
    """Field name: hardware (6 x 4 m), div_b or div_a."""
    max_episode_steps: int = _key(POSITIVE)
    """Truncation limit of a training episode in 25 ms control ticks (1200 = 30 s, the thesis's)."""
    min_separation_m: float = _key(POSITIVE)
    """Minimum start distance between the robot and a random target (it must fit on the field)."""
    ball_collides: bool = _key()
    """Whether the ball is a physical obstacle; the thesis removed obstacles."""
    max_velocity_m_s: float = _key(POSITIVE)
    """Action and observation scale for linear velocity."""
    max_angular_velocity_rad_s: float = _key(POSITIVE)
    """Action and observation scale for angular velocity."""
    action_repeat: int = _key(AT_LEAST_ONE)
    """Control ticks of 25 ms per learned action (1 is the thesis's 40 Hz planner); at most max_episode_steps."""
    relative_observation: bool = _key()
    """Append the target relative to the robot to the thesis's observation (sim.env.relative_features)."""
    control_action_origin: str = _key(choices=lambda: list(CONTROL_ACTION_ORIGINS), noun="control action origin")
    """Control approach's intermediate target: in field coordinates (the thesis's) or as offsets from the target."""
    reachable_targets: bool = _key()
    """Draw only random targets whose time-optimal trajectory from the start stays on the field and in time (sim.reachable)."""


WEIGHT_NAMES = ("k_distance", "k_angle", "k_velocity", "terminal_velocity_penalty")


def _check_weights(where: str, weights: dict[str, dict[str, float]]) -> None:
    names = rewards.names()
    for variant, values in weights.items():
        if variant not in names:
            raise ConfigError(f"unknown variant {where}.{variant}{_suggest(variant, names)}")
        for key, value in values.items():
            if key not in WEIGHT_NAMES:
                raise ConfigError(f"unknown key {where}.{variant}.{key}{_suggest(key, list(WEIGHT_NAMES))}")
            if value < 0:
                raise ConfigError(f"{where}.{variant}.{key} must be >= 0, got {value!r}")


@dataclass(frozen=True)
class RewardConfig:
    """The training reward: tolerances shared by every variant, and each variant's own weights."""

    distance_tolerance_m: float = _key(POSITIVE)
    """DISTANCE_TOLERANCE: the reward's terminal state (training only; evaluate has its own)."""
    angle_tolerance_rad: float = _key(POSITIVE, BELOW_PI)
    """ANGLE_TOLERANCE."""
    velocity_tolerance_m_s: float = _key(POSITIVE)
    """VELOCITY_TOLERANCE."""
    success_bonus: float = _key(NON_NEGATIVE)
    """Added to every variant's reward on the step that reaches its terminal state (0: the thesis's)."""
    weights: dict[str, dict[str, float]] = _key(check=_check_weights)
    """Per variant (every variant of the matrix needs an entry): k_distance, k_angle, k_velocity,
    terminal_velocity_penalty; a weight left out is RewardParams's 1, the thesis's Algorithm 2."""


@dataclass(frozen=True)
class EvaluateConfig:
    """The diagonal runs and the random-target runs (reference section 6)."""

    max_episode_steps: int = _key(POSITIVE)
    """Time limit of an evaluation run in 25 ms steps (1200 = 30 s, the thesis's)."""
    diagonal_runs: int = _key(POSITIVE)
    """Runs per diagonal situation (angle right from the start; opposite angle)."""
    random_targets: int = _key(NON_NEGATIVE)
    """Random targets for the success rate (0: none)."""
    pass_runs: int = _key(NON_NEGATIVE)
    """Stages with random target velocities: fixed runs like receiving a pass (study/scoring/passes.py, Table 4; 0: none)."""
    position_noise_m: float = _key(NON_NEGATIVE)
    """Standard deviation of the observed positions, SSL-Vision-like (millimetres)."""
    angle_noise_rad: float = _key(NON_NEGATIVE, BELOW_PI)
    """Standard deviation of the observed headings (well under a degree)."""
    start_jitter_m: float = _key(NON_NEGATIVE)
    """Half-width of the uniform jitter of the diagonal start position."""
    start_jitter_rad: float = _key(NON_NEGATIVE, AT_MOST_PI)
    """Half-width of the uniform jitter of the diagonal start heading."""
    seed: int = _key(NON_NEGATIVE)
    """Base seed of the evaluation runs; run i uses seed + i."""
    distance_tolerance_m: float = _key(POSITIVE)
    """A run is complete within this distance of the target (reference section 6), whatever reward.* says."""
    angle_tolerance_rad: float = _key(POSITIVE, BELOW_PI)
    """... and this heading error (7.5 degrees)."""
    velocity_tolerance_m_s: float = _key(POSITIVE)
    """... and this speed error (norm of robot minus target velocity)."""
    velocity_estimate_window_s: float = _key(POSITIVE)
    """Perceived velocity = finite difference of two noisy vision fixes this far apart (sim.perception)."""


@dataclass(frozen=True)
class MovingConfig:
    """What only the stages with random target velocities read, on top of ``train``."""

    hindsight_goals: int = _key(NON_NEGATIVE)
    """Relabelled copies of each transition, goals the robot reached later (study/learn/hindsight.py; 0: none)."""
    train: dict[str, Any] = _key(check=lambda where, value: _check_section(where, TrainConfig, value))
    """Overrides of ``train`` keys for these stages only (``{}``: none); ``StudyConfig.for_stage`` applies them."""
    potential_shaping: bool = _key()
    """Progress terms as potential differences at these stages' discount (``RewardParams.progress_discount``)."""
    plan_observation: bool = _key()
    """Append the bang-bang follower's command to these stages' observation (``sim.env.plan_features``)."""


@dataclass(frozen=True)
class MatrixConfig:
    """Which stages the study runs; dvc.yaml's matrices read these lists."""

    variants: list[str] = _key(choices=rewards.names, noun="variant", non_empty=True, distinct=True)
    """Variants trained with target velocity zero."""
    approaches: list[str] = _key(choices=lambda: APPROACHES, noun="approach", non_empty=True, distinct=True)
    """control and direct."""
    seeds: list[int] = _key(NON_NEGATIVE, non_empty=True, distinct=True)
    """Training seeds of the target-velocity-zero stages."""
    moving_stages: dict[str, dict[str, Any]] = _key(check=lambda where, value: _check_moving_stages(where, value))
    """Stages with random target velocities, by name ``<variant>-<approach>-<seed>``: each its variant, approach, seed."""

    @property
    def moving_variants(self) -> list[str]:
        """The variants of ``moving_stages``, in order of first appearance."""
        return list(dict.fromkeys(stage["variant"] for stage in self.moving_stages.values()))


MOVING_STAGE_KEYS = ("variant", "approach", "seed")


def _check_moving_stages(where: str, stages: Mapping[str, Any]) -> None:
    """Each entry: variant, approach and seed, valid, and named ``<variant>-<approach>-<seed>`` (the stage's name)."""
    if not stages:
        raise ConfigError(f"{where} must not be empty")
    for name, stage in stages.items():
        label = f"{where}.{name}"
        if not isinstance(stage, Mapping) or set(stage) != set(MOVING_STAGE_KEYS):
            raise ConfigError(f"{label} must be a mapping of exactly {', '.join(MOVING_STAGE_KEYS)}, got {stage!r}")
        variant, approach, seed = (stage[key] for key in MOVING_STAGE_KEYS)
        if variant not in rewards.names():
            raise ConfigError(f"unknown variant {variant!r} in {label}.variant{_suggest(str(variant), rewards.names())}")
        if approach not in APPROACHES:
            raise ConfigError(f"unknown approach {approach!r} in {label}.approach (valid: {', '.join(APPROACHES)})")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"{label}.seed must be an integer >= 0, got {seed!r}")
        if name != f"{variant}-{approach}-{seed}":
            raise ConfigError(f"{label} must be named {variant}-{approach}-{seed} (its variant, approach and seed): "
                              f"the name is the DVC stage's, train_moving@{variant}-{approach}-{seed}")


@dataclass(frozen=True)
class TrainConfig:
    """The learning algorithm and its hyperparameters, named as stable-baselines3 names them; the run's budget."""

    algorithm: str = _key(choices=lambda: list(ALGORITHM_NAMES), noun="algorithm")
    """ddpg (the thesis's), td3 or sac: stable-baselines3's classes (study/policy/algorithms.py)."""
    total_timesteps: int = _key(POSITIVE)
    """Environment steps per training stage."""
    learning_rate: float = _key(Bounds(0, 1, low_open=True, high_open=True))
    """Adam learning rate of actor and critic."""
    buffer_size: int = _key(POSITIVE)
    """Replay buffer capacity (at least batch_size)."""
    learning_starts: int = _key(NON_NEGATIVE)
    """Steps of pure exploration before the first update."""
    batch_size: int = _key(POSITIVE)
    """Minibatch size."""
    tau: float = _key(UNIT_OPEN_CLOSED)
    """Soft target-update coefficient."""
    gamma: float = _key(UNIT_OPEN_CLOSED)
    """Discount factor."""
    train_freq: int = _key(POSITIVE)
    """Environment steps between update rounds."""
    gradient_steps: int = _key(POSITIVE)
    """Gradient steps per update round."""
    n_steps: int = _key(POSITIVE)
    """Steps of return before bootstrapping from the critic (SB3's n-step replay; 1 is plain DDPG's TD target)."""
    net_arch: list[int] = _key(POSITIVE, non_empty=True)
    """Hidden layer sizes of actor and critic."""
    action_noise_sigma: float = _key(NON_NEGATIVE)
    """Standard deviation of the Gaussian exploration noise, in normalised action units (DDPG, TD3; SAC has its own)."""
    torch_threads: int = _key(POSITIVE)
    """torch intra-op threads per stage (one per core when stages run in parallel)."""
    checkpoint_every: int = _key(POSITIVE)
    """Steps between checkpoints."""
    eval_every: int = _key(POSITIVE)
    """Steps between evaluations of the deterministic policy on fixed random targets."""
    eval_targets: int = _key(AT_LEAST_ONE)
    """Fixed random targets per periodic evaluation (study/learn/solve.py)."""
    stop_at_success: float | None = _key(UNIT_OPEN_CLOSED)
    """Stop once the kept policy's success reaches this and ``patience`` evaluations did not beat it (null: never)."""
    patience: int = _key(AT_LEAST_ONE)
    """Evaluations in a row without a better policy (success, then mean time) before a solved stage stops."""


ALGORITHM_NAMES = ("ddpg", "td3", "sac")
"""``train.algorithm``'s values: the keys of study.policy.algorithms.ALGORITHMS (kept here so reading params
needs no torch)."""

SECTIONS: dict[str, type] = {
    "env": EnvConfig,
    "control": ControlParams,  # thesis Algorithm 1's constants, validated by sim.control
    "reward": RewardConfig,
    "train": TrainConfig,
    "evaluate": EvaluateConfig,
    "moving": MovingConfig,
    "matrix": MatrixConfig,
}

_BASELINE_PARAMS = ("env.field", "env.min_separation_m", "env.ball_collides", "env.max_velocity_m_s",
                    "env.max_angular_velocity_rad_s", "env.relative_observation", "env.reachable_targets", "control",
                    "evaluate")
_TRAIN_PARAMS = ("env", "control", "reward.distance_tolerance_m", "reward.angle_tolerance_rad",
                 "reward.velocity_tolerance_m_s", "reward.success_bonus", "reward.weights.{variant}", "train")
_EVALUATE_PARAMS = ("env.field", "env.min_separation_m", "env.ball_collides", "env.max_velocity_m_s",
                    "env.max_angular_velocity_rad_s", "env.action_repeat", "env.relative_observation",
                    "env.control_action_origin", "env.reachable_targets", "control",
                    "reward.success_bonus", "reward.weights.{variant}", "evaluate")
STAGE_PARAMS: dict[str, tuple[str, ...]] = {
    "train": _TRAIN_PARAMS,
    "train_moving": (*_TRAIN_PARAMS, "moving"),  # random target velocities: the train stage's keys and moving
    "evaluate": _EVALUATE_PARAMS,
    "evaluate_moving": (*_EVALUATE_PARAMS, "moving.plan_observation"),  # the observation its model was trained with
    "baseline": _BASELINE_PARAMS,  # controllers at the control's own 40 Hz: no env.action_repeat
    "bangbang": _BASELINE_PARAMS,
    "bestknown": _BASELINE_PARAMS,
    "tables": (),
    "plots": (),
}
"""Per kind of stage, the dotted params.yaml keys it reads (``{variant}``: the stage's reward variant).

A stage's outputs depend on these values alone (and on ``profile``, which may
override any of them): dvc.yaml lists exactly these, and each stage hashes
``StudyConfig.stage_params(kind, variant)`` into what it writes.
"""


@dataclass(frozen=True)
class StudyConfig:
    """Everything one study run reads, resolved from params.yaml and its profile."""

    profile: str
    """The profile whose overrides were applied ("default": none)."""
    env: EnvConfig
    control: ControlParams
    reward: RewardConfig
    train: TrainConfig
    evaluate: EvaluateConfig
    moving: MovingConfig
    matrix: MatrixConfig

    def to_dict(self) -> dict[str, Any]:
        """Plain data: every resolved value."""
        return asdict(self)

    def for_stage(self, target_velocity: str) -> StudyConfig:
        """The config a stage trains with: ``train`` with ``moving.train``'s overrides for random target velocities."""
        check_target_velocity(target_velocity)
        if target_velocity != "random" or not self.moving.train:
            return self
        return dataclasses.replace(self, train=dataclasses.replace(self.train, **self.moving.train))

    def _weights(self, variant: str) -> dict[str, float]:
        check_variant(variant)
        if variant not in self.reward.weights:
            raise ConfigError(f"reward.weights has no entry for variant {variant!r}; add `{variant}: {{}}` "
                              f"(RewardParams's weights of 1) or its weights to reward.weights in params.yaml")
        return self.reward.weights[variant]

    def progress_discount(self, target_velocity: str) -> float:
        """``RewardParams.progress_discount`` of a stage: 1, or with ``moving.potential_shaping`` for random target
        velocities the stage's ``train.gamma`` per 25 ms tick (gamma ** (1 / env.action_repeat))."""
        check_target_velocity(target_velocity)
        if target_velocity != "random" or not self.moving.potential_shaping:
            return 1.0
        return self.for_stage(target_velocity).train.gamma ** (1.0 / self.env.action_repeat)

    def observes_plan(self, target_velocity: str) -> bool:
        """Whether a stage trained with ``target_velocity`` observes the bang-bang follower's command
        (``moving.plan_observation``, random target velocities only)."""
        check_target_velocity(target_velocity)
        return target_velocity == "random" and self.moving.plan_observation

    def reward_params(self, variant: str, target_velocity: str = "zero") -> RewardParams:
        """The variant's training RewardParams: shared tolerances, its own weights, bounds from env and control,
        the progress discount of a stage with ``target_velocity``."""
        return RewardParams(
            max_position_m=FIELDS[self.env.field].max_position_m,
            max_velocity_m_s=self.env.max_velocity_m_s,
            distance_tolerance_m=self.reward.distance_tolerance_m,
            angle_tolerance_rad=self.reward.angle_tolerance_rad,
            velocity_tolerance_m_s=self.reward.velocity_tolerance_m_s,
            success_bonus=self.reward.success_bonus,
            angle_adjust_radius_m=self.control.angle_adjust_radius_m,
            progress_discount=self.progress_discount(target_velocity),
            **self._weights(variant),
        )

    def evaluation_reward_params(self, variant: str) -> RewardParams:
        """``reward_params(variant)`` with the evaluation's tolerances (``evaluate.*``) instead of reward's: its
        progress terms plain (discount 1) whatever a stage trained with, which changes no termination."""
        evaluate = self.evaluate
        return dataclasses.replace(
            self.reward_params(variant),
            distance_tolerance_m=evaluate.distance_tolerance_m,
            angle_tolerance_rad=evaluate.angle_tolerance_rad,
            velocity_tolerance_m_s=evaluate.velocity_tolerance_m_s,
        )

    def evaluation_tolerances(self) -> Tolerances:
        """The evaluation's completion criterion (``evaluate.*_tolerance_*``), independent of training's reward."""
        evaluate = self.evaluate
        return Tolerances(evaluate.distance_tolerance_m, evaluate.angle_tolerance_rad,
                          evaluate.velocity_tolerance_m_s).check()

    def stage_params(self, kind: str, variant: str | None = None) -> dict[str, Any]:
        """The values a kind of stage reads (``STAGE_PARAMS[kind]``), nested as in params.yaml, plus ``profile``.

        ``variant`` fills ``{variant}`` and is required where a kind reads one
        (train, evaluate); kinds that read none ignore it.
        """
        if kind not in STAGE_PARAMS:
            raise ValueError(f"unknown stage kind {kind!r}; known: {', '.join(STAGE_PARAMS)}")
        keys = STAGE_PARAMS[kind]
        if any("{variant}" in key for key in keys):
            if variant is None:
                raise ValueError(f"stage kind {kind!r} reads a variant's params: pass variant")
            self._weights(variant)
        data = self.to_dict()
        view: dict[str, Any] = {"profile": self.profile}
        for key in keys:
            *parents, leaf = key.format(variant=variant).split(".")
            source, target = data, view
            for part in parents:
                source = source[part]
                target = target.setdefault(part, {})
            target[leaf] = source[leaf]
        return view


# ------------------------------------------------------------------ checking
def _suggest(name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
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
    if hint is Any:  # checked by the field's own check
        return value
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


def _check_value(where: str, value: Any, meta: Mapping[str, Any]) -> None:
    """A present, well-typed value against its field's ``_key`` spec."""
    if not meta:
        return
    if isinstance(value, list):
        if meta["non_empty"] and not value:
            raise ConfigError(f"{where} must not be empty")
        if meta["distinct"] and len(set(value)) != len(value):
            raise ConfigError(f"{where} must hold distinct values, got {value}")
        items = [(f"{where}[{i}]", item) for i, item in enumerate(value)]
    else:
        items = [(where, value)]
    for label, item in items:
        if item is None:  # an optional value (stop_at_success: null)
            continue
        for bounds in meta["bounds"]:
            if item not in bounds:
                raise ConfigError(f"{label} must {bounds}, got {item!r}")
        if meta["choices"] is not None:
            valid = list(meta["choices"]())
            if item not in valid:
                close = difflib.get_close_matches(str(item), valid, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                noun = meta["noun"]
                plural = noun + ("es" if noun.endswith(("s", "ch")) else "s")
                raise ConfigError(f"unknown {noun} {item!r} in {label}{hint} (valid {plural}: {', '.join(valid)})")
    if meta["check"] is not None:
        meta["check"](where, value)


def _check_section(name: str, cls: type, values: Any) -> dict[str, Any]:
    """Keys, types and ranges of the values present in one section (missing keys are checked later)."""
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ConfigError(f"section {name!r} must be a mapping of keys to values, got {values!r}")
    hints = typing.get_type_hints(cls)
    specs = {f.name: f for f in fields(cls)}
    checked = {}
    for key, value in values.items():
        if key not in specs:
            raise ConfigError(f"unknown key {name}.{key}{_suggest(str(key), list(specs))}")
        checked[key] = _check_type(f"{name}.{key}", value, hints[key])
        _check_value(f"{name}.{key}", checked[key], specs[key].metadata)
    return checked


def _check_complete(name: str, cls: type, raw_values: Any, checked: Mapping[str, Any]) -> None:
    known = [f.name for f in fields(cls)]
    if raw_values is None:
        raise ConfigError(f"params.yaml has no section {name!r}; add it to params.yaml with its keys "
                          f"{', '.join(known)}")
    missing = [f"{name}.{key}" for key in known if key not in checked]
    if missing:
        raise ConfigError(f"{', '.join(missing)} {'is' if len(missing) == 1 else 'are'} missing; add "
                          f"{'it' if len(missing) == 1 else 'them'} to params.yaml (study/config.py's "
                          f"{cls.__name__} says what each means)")


def _build(profile: str, sections: Mapping[str, Any]) -> StudyConfig:
    """One profile's sections, checked key by key, then for completeness, then as a whole."""
    checked = {name: _check_section(name, cls, sections.get(name)) for name, cls in SECTIONS.items()}
    for name, cls in SECTIONS.items():
        _check_complete(name, cls, sections.get(name), checked[name])
    built = {}
    for name, cls in SECTIONS.items():
        try:
            built[name] = cls(**checked[name])
        except (RewardParamsError, ValueError) as error:  # ControlParams checks its own values
            raise ConfigError(f"{name}: {error}") from None
    config = StudyConfig(profile=profile, **built)
    _check_whole(config)
    return config


def _check_whole(config: StudyConfig) -> None:
    """Checks that relate keys to each other or to the simulator."""
    for label, view in (("", config), ("with moving.train's overrides: ", config.for_stage("random"))):
        train = view.train
        if train.batch_size > train.buffer_size:
            raise ConfigError(f"{label}train.batch_size {train.batch_size} exceeds train.buffer_size "
                              f"{train.buffer_size}: a minibatch is drawn from the replay buffer; lower batch_size "
                              f"or raise buffer_size")
    env, train, evaluate, matrix = config.env, config.train, config.evaluate, config.matrix
    field_spec = FIELDS[env.field]
    playable_m = 2 * (min(field_spec.half_length_m, field_spec.half_width_m) - START_INSET_M)
    if env.min_separation_m >= playable_m:
        raise ConfigError(
            f"env.min_separation_m {env.min_separation_m} m does not fit on field {env.field!r} "
            f"(random starts and targets lie within {playable_m:.1f} m of each other there); lower it"
        )
    if env.action_repeat > env.max_episode_steps:
        raise ConfigError(f"env.action_repeat {env.action_repeat} exceeds env.max_episode_steps "
                          f"{env.max_episode_steps}: a training episode must hold at least one action; lower it")
    run_s = evaluate.max_episode_steps * CONTROL_TICK_S
    if evaluate.velocity_estimate_window_s >= run_s:
        raise ConfigError(f"evaluate.velocity_estimate_window_s {evaluate.velocity_estimate_window_s} s must be "
                          f"shorter than an evaluation run ({run_s:g} s, evaluate.max_episode_steps); lower it")
    missing = [v for v in dict.fromkeys([*matrix.variants, *matrix.moving_variants]) if v not in config.reward.weights]
    if missing:
        raise ConfigError(f"reward.weights has no entry for {', '.join(missing)} (in matrix); add "
                          f"`<variant>: {{}}` (RewardParams's weights of 1) or its weights to reward.weights")
    reward = config.reward
    for section, tolerances in (
        ("reward", Tolerances(reward.distance_tolerance_m, reward.angle_tolerance_rad, reward.velocity_tolerance_m_s)),
        ("evaluate", Tolerances(evaluate.distance_tolerance_m, evaluate.angle_tolerance_rad,
                                evaluate.velocity_tolerance_m_s)),
    ):
        try:
            tolerances.check()
        except ValueError as error:
            raise ConfigError(f"{section}: {error}") from None
    for variant in config.reward.weights:
        try:
            config.reward_params(variant, "random")
            config.evaluation_reward_params(variant)
        except RewardParamsError as error:
            raise ConfigError(f"reward.weights.{variant}: {error}") from None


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
    """Validate a parsed params.yaml, the default profile and every entry of ``profiles``; return the selected one.

    ``profile`` (if given) overrides the file's ``profile`` key. An error in a
    profile other than the default names it: ``profiles.thesis: train.gamma ...``.
    """
    if not isinstance(raw, Mapping):
        raise ConfigError("params.yaml must be a mapping of sections")
    allowed = [*SECTIONS, "profile", "profiles"]
    for key in raw:
        if key not in allowed:
            raise ConfigError(f"unknown section {key!r}{_suggest(str(key), allowed)}")
    profiles = raw.get("profiles")
    if profiles is None:
        profiles = {}
    if not isinstance(profiles, Mapping):
        raise ConfigError("'profiles' must map profile names to section overrides")
    for name, overrides in profiles.items():
        if not isinstance(name, str) or name == "default":
            raise ConfigError(f"profiles.{name}: profile names are strings other than 'default' (the top-level "
                              f"sections); rename it")
        if overrides is not None and not isinstance(overrides, Mapping):
            raise ConfigError(f"profiles.{name} must map sections to overrides, got {overrides!r}")
    chosen = profile if profile is not None else raw.get("profile", "default")
    valid_profiles = ["default", *profiles]
    if chosen not in valid_profiles:
        raise ConfigError(f"unknown profile {chosen!r}; valid profiles: {', '.join(valid_profiles)}")
    sections = {name: raw.get(name) for name in SECTIONS}
    configs = {"default": _build("default", sections)}
    for name, overrides in profiles.items():
        merged = _merge(sections, overrides or {}, f"profiles.{name}")
        try:
            configs[name] = _build(name, merged)
        except ConfigError as error:
            raise ConfigError(f"profiles.{name}: {error}") from None
    return configs[chosen]


class _ParamsLoader(yaml.SafeLoader):
    """PyYAML's safe loader, strict where it is silent: a key written twice in one mapping is refused (PyYAML keeps
    the last), and ``1e-3`` is the number it means (YAML 1.1, which PyYAML follows, reads a float without a dot as
    a string; YAML 1.2 and DVC's own params reader read it as the number)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise ConfigError(f"key {key!r} is written twice in one mapping (lines {seen[key]} and {line}); "
                                      f"keep one of them")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


_ParamsLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def parse_yaml(text: str) -> Any:
    """A params file's text as Python values, read by :class:`_ParamsLoader`'s rules (duplicate keys refused with
    their lines, ``1e-3`` a number). Raises ConfigError or yaml.YAMLError."""
    return yaml.load(text, Loader=_ParamsLoader)  # noqa: S506 - a SafeLoader subclass


def load(path: Path | str = "params.yaml", profile: str | None = None) -> StudyConfig:
    """Read, validate and resolve a params file; an error names the file."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path} is a directory; pass the params file itself, e.g. --params {path / 'params.yaml'}")
    if not path.is_file():
        raise ConfigError(f"{path} not found; run from the repository root or pass --params PATH")
    try:
        raw = parse_yaml(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"{path} is not valid YAML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path} cannot be read ({error}); pass a readable params file with --params") from None
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None
    if raw is not None and not isinstance(raw, Mapping):
        raise ConfigError(f"{path} must be a mapping of sections (train:, evaluate:, ...), "
                          f"got a YAML {type(raw).__name__}")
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
