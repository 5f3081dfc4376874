"""The study's configuration: typed sections, profiles, validation. The one reader of params.yaml.

``params.yaml`` holds one section per stage family (``env``, ``control``,
``reward``, ``train``, ``evaluate``, ``matrix``) with the default profile's
values, and a ``profiles`` mapping whose entries override them (``thesis``,
``smoke``). The ``profile`` key picks one; ``dvc exp run -S profile=thesis``
switches without a code edit.

One home for each value: the sections are pydantic dataclasses with no
defaults, so every key must be written in params.yaml (``sim.control.ControlParams``
keeps its own defaults, being sim's, but params.yaml still lists each of its
fields). Each field's type and range sit in its annotation
(``Annotated[float, UNIT_OPEN_CLOSED]``: pydantic's ``gt``/``ge``/``lt``/``le``
constraints, worded by :class:`Range`), checked strictly (``"3"`` is no integer,
``true`` no number, NaN no value, an unknown key an error). ``resolve`` checks
the default profile and every entry of ``profiles``, whichever is selected: the
first problem pydantic finds (an unknown key, with a suggestion; a wrong type; an
out-of-range value; missing keys, named together) becomes a ``ConfigError`` in
this module's words (:func:`_message`), which the CLI turns into one message and
exit code 2. Checks that relate keys to each other or to the simulator follow
(:func:`_check_whole`).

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
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any

import annotated_types
import pydantic
import yaml
from pydantic import AfterValidator, ConfigDict, Field, PlainValidator
from pydantic_core import PydanticCustomError
from typing_extensions import TypedDict, is_typeddict

import rewards
from rewards.params import RewardParams, RewardParamsError
from sim.arrival import Tolerances
from sim.control import ControlParams
from sim.env import APPROACHES, CONTROL_ACTION_ORIGINS, RESIDUAL_TURNS, START_INSET_M, TARGET_VELOCITY_MODES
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


class Range(annotated_types.Interval):
    """The values a number may take, as pydantic's field constraints (``gt``/``ge``/``lt``/``le``), worded as the
    error message says them: ``Annotated[float, Range(gt=0, le=1)]`` "must lie in (0, 1]".

    A field may carry several (``POSITIVE, BELOW_PI``); a value that breaks one is named with that one's words.
    """

    def __str__(self) -> str:
        low, low_open = (self.gt, True) if self.gt is not None else (self.ge, False)
        high, high_open = (self.lt, True) if self.lt is not None else (self.le, False)
        if low is not None and high is not None:
            return (f"lie in {'(' if low_open else '['}{_number(low)}, "
                    f"{_number(high)}{')' if high_open else ']'}")
        if low is not None:
            return f"be {'>' if low_open else '>='} {_number(low)}"
        return f"be {'<' if high_open else '<='} {_number(high)}"

    def bound(self, constraint: str) -> Any:
        """The limit this range sets for ``constraint`` (``"gt"``, ``"ge"``, ``"lt"``, ``"le"``), or None."""
        return getattr(self, constraint, None)


POSITIVE = Range(gt=0)
NON_NEGATIVE = Range(ge=0)
AT_LEAST_ONE = Range(ge=1)
BELOW_PI = Range(lt=math.pi)
AT_MOST_PI = Range(le=math.pi)
UNIT_OPEN_CLOSED = Range(gt=0, le=1)
"""(0, 1]: a discount, a soft-update rate, a success rate."""
UNIT_OPEN = Range(gt=0, lt=1)
"""(0, 1): a learning rate."""
NON_EMPTY = Field(min_length=1)


def _invalid(detail: str) -> PydanticCustomError:
    """A check's failure; ``{where}`` in ``detail`` becomes the dotted key it failed at."""
    return PydanticCustomError("study", "{detail}", {"detail": detail})


def one_of(noun: str, choices: Callable[[], Sequence[str]]) -> AfterValidator:
    """A name from a set known at check time (the reward registry, the fields): "unknown field 'moon' ..."."""

    def check(value: str) -> str:
        valid = list(choices())
        if value not in valid:
            raise PydanticCustomError("choice", "unknown {noun}", {"noun": noun, "valid": valid})
        return value

    return AfterValidator(check)


def _distinct(values: list) -> list:
    if len(set(values)) != len(values):
        raise PydanticCustomError("distinct", "values repeat")
    return values


DISTINCT = AfterValidator(_distinct)

STRICT = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)
"""Every section: no type coercion (``"3"`` is no integer, ``true`` no number), no unknown key, finite numbers."""


def section(cls: type) -> type:
    """A params.yaml section: a frozen dataclass that pydantic validates on construction (and on
    ``dataclasses.replace``), under :data:`STRICT`."""
    return pydantic.dataclasses.dataclass(frozen=True, config=STRICT)(cls)


# ------------------------------------------------------------------ sections
THESIS_APPROACHES = ("control", "direct")
"""The approaches ``env.action_radius_m`` and ``env.plan_observation`` have a value for (the residual approach's
corrections have their scale, and it always observes the plan it corrects)."""


def _per_thesis_approach(missing: Any) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """An ``AfterValidator`` for a mapping of the thesis's approaches (no other key) to a value; one left out is ``missing``."""
    def check(values: dict[str, Any]) -> dict[str, Any]:
        for approach in values:
            if approach not in THESIS_APPROACHES:
                raise _invalid(f"unknown key {{where}}.{approach}{_suggest(approach, list(THESIS_APPROACHES))}")
        return {approach: values.get(approach, missing) for approach in THESIS_APPROACHES}
    return AfterValidator(check)


@section
class EnvConfig:
    """Environment settings shared by training and evaluation."""

    field: Annotated[str, one_of("field", lambda: sorted(FIELDS))]
    """Field name: hardware (6 x 4 m), div_b or div_a."""
    max_episode_steps: Annotated[int, POSITIVE]
    """Truncation limit of a training episode in 25 ms control ticks (1200 = 30 s, the thesis's)."""
    min_separation_m: Annotated[float, POSITIVE]
    """Minimum start distance between the robot and a random target (it must fit on the field)."""
    ball_collides: bool
    """Whether the ball is a physical obstacle; the thesis removed obstacles."""
    max_velocity_m_s: Annotated[float, POSITIVE]
    """Action and observation scale for linear velocity."""
    max_angular_velocity_rad_s: Annotated[float, POSITIVE]
    """Action and observation scale for angular velocity."""
    action_repeat: Annotated[int, AT_LEAST_ONE]
    """Control ticks of 25 ms per learned action (1 is the thesis's 40 Hz planner); at most max_episode_steps."""
    relative_observation: bool
    """Append the target relative to the robot to the thesis's observation (sim.env.relative_features)."""
    control_action_origin: Annotated[str, one_of("control action origin", lambda: list(CONTROL_ACTION_ORIGINS))]
    """Control approach's intermediate target: in field coordinates (the thesis's) or as offsets from the target."""
    action_radius_m: Annotated[dict[str, Annotated[float, POSITIVE] | None], _per_thesis_approach(None)]
    """Per approach (``control``, ``direct``; a missing one is null): within this distance of the target the
    learned action's reach shrinks in proportion to the distance, the control approach's offsets (with
    ``control_action_origin: target``) or the direct approach's linear command (sim.action), in the stages at
    rest; the residual approach's stages do not read it. null: off (the thesis's scales)."""
    plan_observation: Annotated[dict[str, bool], _per_thesis_approach(False)]
    """Per approach (``control``, ``direct``; a missing one is false): the stages at rest append the bang-bang
    follower's command to the observation (sim.env.plan_features), as ``moving.plan_observation`` does for random
    target velocities; the residual approach's stages always do. false: the thesis's observation."""
    reachable_targets: bool
    """Draw only random targets whose time-optimal trajectory from the start stays on the field and in time (sim.reachable)."""


def _check_noise_sigma(sigma: Any) -> float | dict[str, float]:
    """A finite non-negative number, or a mapping of each of ``sim.env.APPROACHES`` (no other key) to one."""
    per_approach = sigma if isinstance(sigma, dict) else {"": sigma}
    for approach, value in per_approach.items():
        key = f"{{where}}.{approach}" if approach else "{where}"
        if approach and approach not in APPROACHES:
            raise _invalid(f"unknown key {key}{_suggest(str(approach), list(APPROACHES))}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _invalid(f"{key} must be a number{' or a mapping of approaches to numbers' if not approach else ''}, "
                           f"got {type(value).__name__} {value!r}")
        if not math.isfinite(value) or value < 0:
            raise _invalid(f"{key} must be finite and >= 0, got {value!r}")
    missing = [approach for approach in APPROACHES if isinstance(sigma, dict) and approach not in sigma]
    if missing:
        raise _invalid(f"{{where}} has no sigma for {', '.join(missing)}: name every approach "
                       f"({', '.join(APPROACHES)}) or give one number for all")
    return {approach: float(sigma[approach]) for approach in APPROACHES} if isinstance(sigma, dict) else float(sigma)


WEIGHT_NAMES = ("k_distance", "k_angle", "k_velocity", "terminal_velocity_penalty",
                "k_time", "time_position_slack_m")  # the last two: time_to_go's


def _check_weights(weights: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    names = rewards.names()
    for variant, values in weights.items():
        if variant not in names:
            raise _invalid(f"unknown variant {{where}}.{variant}{_suggest(variant, names)}")
        for key, value in values.items():
            if key not in WEIGHT_NAMES:
                raise _invalid(f"unknown key {{where}}.{variant}.{key}{_suggest(key, list(WEIGHT_NAMES))}")
            if value < 0:
                raise _invalid(f"{{where}}.{variant}.{key} must be >= 0, got {value!r}")
    return weights


@section
class RewardConfig:
    """The training reward: tolerances shared by every variant, and each variant's own weights."""

    distance_tolerance_m: Annotated[float, POSITIVE]
    """DISTANCE_TOLERANCE: the reward's terminal state (training only; evaluate has its own)."""
    angle_tolerance_rad: Annotated[float, POSITIVE, BELOW_PI]
    """ANGLE_TOLERANCE."""
    velocity_tolerance_m_s: Annotated[float, POSITIVE]
    """VELOCITY_TOLERANCE."""
    success_bonus: Annotated[float, NON_NEGATIVE]
    """Added to every variant's reward on the step that reaches its terminal state (0: the thesis's)."""
    weights: Annotated[dict[str, dict[str, float]], AfterValidator(_check_weights)]
    """Per variant (every variant of the matrix needs an entry): k_distance, k_angle, k_velocity,
    terminal_velocity_penalty; a weight left out is RewardParams's 1, the thesis's Algorithm 2."""


@section
class EvaluateConfig:
    """The diagonal runs and the random-target runs (reference section 6)."""

    max_episode_steps: Annotated[int, POSITIVE]
    """Time limit of an evaluation run in 25 ms steps (1200 = 30 s, the thesis's)."""
    diagonal_runs: Annotated[int, POSITIVE]
    """Runs per diagonal situation (angle right from the start; opposite angle)."""
    random_targets: Annotated[int, NON_NEGATIVE]
    """Random targets for the success rate (0: none)."""
    pass_runs: Annotated[int, NON_NEGATIVE]
    """Stages with random target velocities: fixed runs like receiving a pass (study/scoring/passes.py, Table 4; 0: none)."""
    route_runs: Annotated[int, NON_NEGATIVE]
    """Runs per held-out route of the route benchmark (study/scoring/routes.py, routes.md), each with its own
    perception seed; every evaluation times them (0: none)."""
    position_noise_m: Annotated[float, NON_NEGATIVE]
    """Standard deviation of the observed positions, SSL-Vision-like (millimetres)."""
    angle_noise_rad: Annotated[float, NON_NEGATIVE, BELOW_PI]
    """Standard deviation of the observed headings (well under a degree)."""
    start_jitter_m: Annotated[float, NON_NEGATIVE]
    """Half-width of the uniform jitter of the diagonal start position."""
    start_jitter_rad: Annotated[float, NON_NEGATIVE, AT_MOST_PI]
    """Half-width of the uniform jitter of the diagonal start heading."""
    seed: Annotated[int, NON_NEGATIVE]
    """Base seed of the evaluation runs; run i uses seed + i."""
    distance_tolerance_m: Annotated[float, POSITIVE]
    """A run is complete within this distance of the target (reference section 6), whatever reward.* says."""
    angle_tolerance_rad: Annotated[float, POSITIVE, BELOW_PI]
    """... and this heading error (7.5 degrees)."""
    velocity_tolerance_m_s: Annotated[float, POSITIVE]
    """... and this speed error (norm of robot minus target velocity)."""
    velocity_estimate_window_s: Annotated[float, POSITIVE]
    """Perceived velocity = finite difference of two noisy vision fixes this far apart (sim.perception)."""


GRADIENT_UPDATES = ("sb3", "numpy")
"""``train.gradient_update``'s values."""
NUMPY_UPDATE_ALGORITHMS = ("ddpg", "td3")
"""The algorithms whose update study/learn/numpy_update.py implements."""

ALGORITHM_NAMES = ("ddpg", "td3", "sac")
"""``train.algorithm``'s values: the keys of study.policy.algorithms.ALGORITHMS (kept here so reading params
needs no torch)."""


@section
class TrainConfig:
    """The learning algorithm and its hyperparameters, named as stable-baselines3 names them; the run's budget."""

    algorithm: Annotated[str, one_of("algorithm", lambda: list(ALGORITHM_NAMES))]
    """ddpg (the thesis's), td3 or sac: stable-baselines3's classes (study/policy/algorithms.py)."""
    total_timesteps: Annotated[int, POSITIVE]
    """Environment steps per training stage."""
    learning_rate: Annotated[float, UNIT_OPEN]
    """Adam learning rate of actor and critic."""
    buffer_size: Annotated[int, POSITIVE]
    """Replay buffer capacity (at least batch_size)."""
    learning_starts: Annotated[int, NON_NEGATIVE]
    """Steps of pure exploration before the first update."""
    batch_size: Annotated[int, POSITIVE]
    """Minibatch size."""
    tau: Annotated[float, UNIT_OPEN_CLOSED]
    """Soft target-update coefficient."""
    gamma: Annotated[float, UNIT_OPEN_CLOSED]
    """Discount factor."""
    train_freq: Annotated[int, POSITIVE]
    """Environment steps between update rounds."""
    gradient_steps: Annotated[int, POSITIVE]
    """Gradient steps per update round."""
    policy_delay: Annotated[int, POSITIVE] | None
    """Gradient steps per update of the actor and of both targets (TD3's delayed policy updates, Fujimoto et al.
    2018); null: the algorithm's own (DDPG 1, TD3 2). Not for SAC, whose actor updates every step."""
    gradient_update: Annotated[str, one_of("gradient update", lambda: list(GRADIENT_UPDATES))]
    """Who computes a gradient step: ``sb3`` (stable-baselines3's own ``train``, in torch) or ``numpy``
    (study/learn/numpy_update.py: the same DDPG / TD3 update in numpy, to float32 rounding; not for sac)."""
    n_steps: Annotated[int, POSITIVE]
    """Steps of return before bootstrapping from the critic (SB3's n-step replay; 1 is plain DDPG's TD target)."""
    net_arch: Annotated[list[Annotated[int, POSITIVE]], NON_EMPTY]
    """Hidden layer sizes of actor and critic."""
    action_noise_sigma: Annotated[float | dict[str, float], PlainValidator(_check_noise_sigma)]
    """Standard deviation of the Gaussian exploration noise, in normalised action units (DDPG, TD3; SAC has its own):
    one number for every approach, or one per approach (``control``, ``direct``, ``residual``, each named), which
    ``StudyConfig.for_stage`` resolves to the stage's number (each approach's action has its own scales)."""
    torch_threads: Annotated[int, POSITIVE]
    """torch's intra-op threads per stage, and numpy's OpenBLAS's (one per core when stages run in parallel)."""
    checkpoint_every: Annotated[int, POSITIVE]
    """Steps between checkpoints."""
    eval_every: Annotated[int, POSITIVE]
    """Steps between evaluations of the deterministic policy on fixed random targets."""
    eval_targets: Annotated[int, AT_LEAST_ONE]
    """Fixed random targets per periodic evaluation (study/learn/solve.py)."""
    stop_at_success: Annotated[float, UNIT_OPEN_CLOSED] | None
    """Stop once the kept policy's success reaches this and ``patience`` evaluations did not beat it (null: never)."""
    patience: Annotated[int, AT_LEAST_ONE]
    """Evaluations in a row without a better policy (success, then mean time) before a solved stage stops."""
    evaluate_at_start: bool
    """Evaluate the untrained policy too, before the first step: a candidate for ``model.zip`` like every periodic
    evaluation (for the residual approach started at the follower, the follower itself)."""
    bc_alpha: Annotated[float, POSITIVE] | None
    """null: DDPG's and TD3's actor loss; a number alpha: TD3+BC's ``-alpha Q / mean|Q| + mean(a^2)`` with action 0
    as the behaviour (Fujimoto and Gu 2021; study/learn/numpy_update.py, the numpy update only)."""
    critic_burn_in: Annotated[int, NON_NEGATIVE]
    """Agent steps after ``learning_starts`` in which only the critic learns; the actor (and its target) update from
    then on (residual policy learning's burn-in, Silver et al. 2018; the numpy update only, 0: none)."""
    start_at_action_zero: bool
    """Zero the actor's output layer before training, whatever the approach, so the untrained policy acts 0: with
    the control approach and ``env.control_action_origin: target`` that is the no-RL control (the residual
    approach's own switch is ``residual.start_at_follower``)."""
    short_hop_fraction: Annotated[float, NON_NEGATIVE, Range(le=1)]
    """The share of the training episodes' random targets drawn as short hops from the start (``sim.env``'s
    ``short_hop_fraction``; 0: the uniform targets only). The periodic and final evaluations keep uniform targets."""
    short_hop_max_m: Annotated[float, POSITIVE]
    """The longest such hop (above ``env.min_separation_m``, the shortest)."""

    def noise_sigma(self, approach: str) -> float:
        """``action_noise_sigma`` of ``approach``: the one number, or the approach's of a per-approach mapping."""
        sigma = self.action_noise_sigma
        return sigma[check_approach(approach)] if isinstance(sigma, dict) else sigma


TrainOverrides = TypedDict(  # noqa: UP013 - the keys are TrainConfig's, read at import
    "TrainOverrides", typing.get_type_hints(TrainConfig, globalns=globals(), include_extras=True), total=False)
"""Some of ``train``'s keys, each checked as ``train`` checks it (``moving.train``)."""
TrainOverrides.__pydantic_config__ = ConfigDict(extra="forbid")


@section
class MovingConfig:
    """What only the stages with random target velocities read, on top of ``train``."""

    hindsight_goals: Annotated[int, NON_NEGATIVE]
    """Relabelled copies of each transition, goals the robot reached later (study/learn/hindsight.py; 0: none)."""
    train: TrainOverrides
    """Overrides of ``train`` keys for these stages only (``{}``: none); ``StudyConfig.for_stage`` applies them."""
    potential_shaping: bool
    """Progress terms as potential differences at these stages' discount (``RewardParams.progress_discount``)."""
    plan_observation: bool
    """Append the bang-bang follower's command to these stages' observation (``sim.env.plan_features``)."""


@section
class ResidualConfig:
    """What only the residual approach's stages read: the correction's size, its ticks, and ``train`` overrides
    (each stage's reward design is its entry's in ``matrix.residual_stages``)."""

    scale: Annotated[float, UNIT_OPEN_CLOSED]
    """The largest correction, as a fraction of the direct approach's command scales (``sim.action.ResidualAction``)."""
    action_repeat: Annotated[int, POSITIVE]
    """Control ticks each correction holds (``env.action_repeat`` for these stages only)."""
    turn: Annotated[str, one_of("residual turn", lambda: list(RESIDUAL_TURNS))]
    """What the third value corrects: ``omega``, the follower's angular velocity (at ``scale``), or ``heading``, the
    heading it turns to (offset from the target angle by up to ``heading_range_rad``)."""
    heading_range_rad: Annotated[float, POSITIVE, AT_MOST_PI]
    """With ``turn: heading``, the largest offset of the follower's heading goal (rad)."""
    start_at_follower: bool
    """Zero the actor's output layer before training, so the untrained policy's correction is 0: it starts as the
    follower (Silver et al. 2018 start the residual at zero) instead of at a random network's offsets."""
    potential_shaping: bool
    """Progress terms as potential differences at these stages' discount (``RewardParams.progress_discount``), with
    either target velocity: the shaped return's optimum is then the unshaped one's, arriving soonest, where plain
    differences also pay for early progress whatever it costs later (Ng et al. 1999)."""
    train: TrainOverrides
    """Overrides of ``train`` keys for these stages, with either target velocity (``moving.train``'s are not applied
    to them: ``StudyConfig.for_stage``)."""
    train_at_rest: TrainOverrides
    """Overrides of ``train`` keys on top of ``residual.train``'s for the residual stages with target velocity zero
    only (``{}``: none)."""


RESIDUAL_STAGE_KEYS = ("variant", "target_velocity", "seed")
MOVING_STAGE_KEYS = ("variant", "approach", "seed")
MATRIX_APPROACHES = ("control", "direct")
"""The approaches the study's stages, tables and plots know (``sim.env.APPROACHES`` also has ``residual``)."""


def _check_named_entry(name: str, stage: Any, keys: tuple[str, ...], check_values, dvc_stage: str) -> None:
    """One entry of a stage list: exactly ``keys`` (the last the seed), ``check_values(label, stage)`` on the
    others, a seed >= 0, and named by its values joined with '-' (the name is the DVC stage's ``dvc_stage@name``)."""
    label = f"{{where}}.{name}"
    if not isinstance(stage, dict) or set(stage) != set(keys):
        raise _invalid(f"{label} must be a mapping of exactly {', '.join(keys)}, got {stage!r}")
    check_values(label, stage)
    seed = stage[keys[-1]]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _invalid(f"{label}.seed must be an integer >= 0, got {seed!r}")
    expected = "-".join(str(stage[key]) for key in keys)
    if name != expected:
        raise _invalid(f"{label} must be named {expected} (its {', '.join(k.replace('_', ' ') for k in keys[:-1])} "
                       f"and seed): the name is the DVC stage's, {dvc_stage}@{expected}")


def _check_moving_values(label: str, stage: dict[str, Any]) -> None:
    variant, approach = stage["variant"], stage["approach"]
    if variant not in rewards.names():
        raise _invalid(f"unknown variant {variant!r} in {label}.variant{_suggest(str(variant), rewards.names())}")
    if approach not in MATRIX_APPROACHES:
        raise _invalid(f"unknown approach {approach!r} in {label}.approach (valid: {', '.join(MATRIX_APPROACHES)})")


def _check_residual_values(label: str, stage: dict[str, Any]) -> None:
    variant = stage["variant"]
    if variant not in rewards.names():
        raise _invalid(f"unknown variant {variant!r} in {label}.variant{_suggest(str(variant), rewards.names())}")
    if stage["target_velocity"] not in TARGET_VELOCITY_MODES:
        raise _invalid(f"unknown target velocity {stage['target_velocity']!r} in {label}.target_velocity "
                       f"(valid: {', '.join(TARGET_VELOCITY_MODES)})")


def _check_moving_stages(stages: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Each entry: variant, approach and seed, valid, and named ``<variant>-<approach>-<seed>`` (the stage's name)."""
    if not stages:
        raise _invalid("{where} must not be empty")
    for name, stage in stages.items():
        _check_named_entry(name, stage, MOVING_STAGE_KEYS, _check_moving_values, "train_moving")
    return stages


def _check_residual_stages(stages: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Each entry: variant, target velocity and seed, valid, and named ``<variant>-<target_velocity>-<seed>`` (the
    stage's name)."""
    for name, stage in stages.items():
        _check_named_entry(name, stage, RESIDUAL_STAGE_KEYS, _check_residual_values, "train_residual")
    return stages


@section
class MatrixConfig:
    """Which stages the study runs; dvc.yaml's matrices read these lists."""

    variants: Annotated[list[Annotated[str, one_of("variant", rewards.names)]], NON_EMPTY, DISTINCT]
    """Variants trained with target velocity zero."""
    approaches: Annotated[list[Annotated[str, one_of("approach", lambda: MATRIX_APPROACHES)]], NON_EMPTY, DISTINCT]
    """control and direct, the thesis's two (the residual approach's stages are ``residual_stages``)."""
    seeds: Annotated[list[Annotated[int, NON_NEGATIVE]], NON_EMPTY, DISTINCT]
    """Training seeds of the target-velocity-zero stages."""
    moving_stages: Annotated[dict[str, dict[str, Any]], AfterValidator(_check_moving_stages)]
    """Stages with random target velocities, by name ``<variant>-<approach>-<seed>``: each its variant, approach, seed."""
    residual_stages: Annotated[dict[str, dict[str, Any]], AfterValidator(_check_residual_stages)]
    """The residual approach's stages, by name ``<variant>-<target_velocity>-<seed>``: each its reward design, target
    velocity and seed; ``{}``: none."""

    @property
    def moving_variants(self) -> list[str]:
        """The variants of ``moving_stages``, in order of first appearance."""
        return list(dict.fromkeys(stage["variant"] for stage in self.moving_stages.values()))


ControlSection = section(type("ControlSection", (), {
    "__annotations__": {spec.name: float for spec in dataclasses.fields(ControlParams)}, "__module__": __name__}))
"""``control``'s keys as numbers (sim.control.ControlParams, sim's own dataclass, then checks their values)."""


SECTIONS: dict[str, type] = {
    "env": EnvConfig,
    "control": ControlParams,  # thesis Algorithm 1's constants, validated by sim.control
    "reward": RewardConfig,
    "train": TrainConfig,
    "evaluate": EvaluateConfig,
    "moving": MovingConfig,
    "residual": ResidualConfig,
    "matrix": MatrixConfig,
}

_BASELINE_PARAMS = ("env.field", "env.min_separation_m", "env.ball_collides", "env.max_velocity_m_s",
                    "env.max_angular_velocity_rad_s", "env.relative_observation", "env.reachable_targets", "control",
                    "evaluate")
_TRAIN_PARAMS = ("env", "control", "reward.distance_tolerance_m", "reward.angle_tolerance_rad",
                 "reward.velocity_tolerance_m_s", "reward.success_bonus", "reward.weights.{variant}", "train")
_EVALUATE_PARAMS = ("env.field", "env.min_separation_m", "env.ball_collides", "env.max_velocity_m_s",
                    "env.max_angular_velocity_rad_s", "env.action_repeat", "env.relative_observation",
                    "env.control_action_origin", "env.action_radius_m", "env.plan_observation",
                    "env.reachable_targets", "control", "reward.success_bonus", "reward.weights.{variant}", "evaluate")
STAGE_PARAMS: dict[str, tuple[str, ...]] = {
    "train": _TRAIN_PARAMS,
    "train_moving": (*_TRAIN_PARAMS, "moving"),  # random target velocities: the train stage's keys and moving
    "evaluate": _EVALUATE_PARAMS,
    "evaluate_moving": (*_EVALUATE_PARAMS, "moving.plan_observation"),  # the observation its model was trained with
    "train_residual": (*_TRAIN_PARAMS, "residual"),
    "evaluate_residual": (*_EVALUATE_PARAMS, "residual.scale", "residual.action_repeat", "residual.turn",
                          "residual.heading_range_rad"),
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
    residual: ResidualConfig
    matrix: MatrixConfig

    def to_dict(self) -> dict[str, Any]:
        """Plain data: every resolved value."""
        return asdict(self)

    def for_stage(self, target_velocity: str, approach: str | None = None) -> StudyConfig:
        """The config a stage trains and is evaluated with: ``train`` with ``moving.train``'s overrides for random
        target velocities; for the residual approach, with either target velocity, ``residual.train``'s instead
        (the residual stages read nothing of ``moving``), then with target velocity zero ``residual.train_at_rest``'s,
        and ``env.action_repeat`` set to ``residual.action_repeat``; a per-approach ``train.action_noise_sigma`` becomes
        the approach's number (with ``approach`` given). Applying it twice gives the same config."""
        check_target_velocity(target_velocity)
        if approach is not None and check_approach(approach) == "residual":
            at_rest = self.residual.train_at_rest if target_velocity == "zero" else {}
            stage = dataclasses.replace(
                self, train=dataclasses.replace(self.train, **{**self.residual.train, **at_rest}),
                env=dataclasses.replace(self.env, action_repeat=self.residual.action_repeat))
        elif target_velocity == "random" and self.moving.train:
            stage = dataclasses.replace(self, train=dataclasses.replace(self.train, **self.moving.train))
        else:
            stage = self
        if approach is not None:
            sigma = stage.train.noise_sigma(approach)
            stage = dataclasses.replace(stage, train=dataclasses.replace(stage.train, action_noise_sigma=sigma))
        return stage

    def _weights(self, variant: str) -> dict[str, float]:
        check_variant(variant)
        if variant not in self.reward.weights:
            raise ConfigError(f"reward.weights has no entry for variant {variant!r}; add `{variant}: {{}}` "
                              f"(RewardParams's weights of 1) or its weights to reward.weights in params.yaml")
        return self.reward.weights[variant]

    def progress_discount(self, target_velocity: str, approach: str | None = None) -> float:
        """``RewardParams.progress_discount`` of a stage: 1, or with ``moving.potential_shaping`` for random target
        velocities (``residual.potential_shaping`` for the residual approach, either target velocity) the stage's
        ``train.gamma`` per 25 ms tick (gamma ** (1 / env.action_repeat))."""
        check_target_velocity(target_velocity)
        if approach is not None and check_approach(approach) == "residual":
            shaped = self.residual.potential_shaping
        else:
            shaped = target_velocity == "random" and self.moving.potential_shaping
        if not shaped:
            return 1.0
        stage = self.for_stage(target_velocity, approach)
        return stage.train.gamma ** (1.0 / stage.env.action_repeat)

    def observes_plan(self, target_velocity: str, approach: str | None = None) -> bool:
        """Whether a stage trained with ``target_velocity`` observes the bang-bang follower's command: for random
        target velocities ``moving.plan_observation``, at rest ``env.plan_observation`` of the approach (false
        without one); always for the residual approach, whose action corrects that command."""
        check_target_velocity(target_velocity)
        if approach is not None and check_approach(approach) == "residual":
            return True
        if target_velocity == "random":
            return self.moving.plan_observation
        return approach is not None and self.env.plan_observation[approach]

    def reward_params(self, variant: str, target_velocity: str = "zero", approach: str | None = None) -> RewardParams:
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
            progress_discount=self.progress_discount(target_velocity, approach),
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


def _split(annotation: Any) -> tuple[Any, list[Any]]:
    """A type without its ``Annotated`` and ``| None`` wrappers, and the metadata they carried."""
    metadata: list[Any] = []
    while True:
        if typing.get_origin(annotation) is Annotated:
            annotation, *extra = typing.get_args(annotation)
            metadata.extend(extra)
        elif typing.get_origin(annotation) in (typing.Union, types.UnionType):
            (annotation,) = [arg for arg in typing.get_args(annotation) if arg is not type(None)]
        else:
            return annotation, metadata


def _keys(annotation: Any) -> dict[str, Any]:
    """A section's or a TypedDict's keys and their types ({} for anything else)."""
    if dataclasses.is_dataclass(annotation) or is_typeddict(annotation):
        return typing.get_type_hints(annotation, include_extras=True)
    return {}


def _at(cls: type, loc: Sequence[Any]) -> tuple[Any, list[Any]]:
    """The type (and its metadata) that a pydantic error's location ``loc`` points at inside section ``cls``."""
    annotation, metadata = _split(cls)
    for part in loc:
        keys = _keys(annotation)
        if part in keys:
            annotation = keys[part]
        elif typing.get_origin(annotation) is list:
            annotation = typing.get_args(annotation)[0]
        elif typing.get_origin(annotation) is dict:
            annotation = typing.get_args(annotation)[1 if part != "[key]" else 0]
        else:
            return Any, []
        annotation, metadata = _split(annotation)
    return annotation, metadata


_TYPE_WORDS = {"int_type": "an integer", "float_type": "a number", "string_type": "a string",
               "list_type": "a list", "dict_type": "a mapping", "dataclass_type": "a mapping",
               "bool_type": "true or false"}
_CONSTRAINTS = {"greater_than": "gt", "greater_than_equal": "ge", "less_than": "lt", "less_than_equal": "le"}


def _message(error: Mapping[str, Any], name: str, cls: type) -> str:
    """One pydantic error of section ``name`` (class ``cls``) in this module's words: the key's dotted path, what
    the value must be, the value, and the fix ("did you mean ...")."""
    loc = [part for part in error["loc"]]
    where = name + "".join(f"[{part}]" if isinstance(part, int) else f".{part}" for part in loc)
    kind, value = error["type"], error.get("input")
    got = f"got {type(value).__name__} {value!r}"
    if kind in ("unexpected_keyword_argument", "extra_forbidden"):
        parent, _ = _at(cls, loc[:-1])
        return f"unknown key {where}{_suggest(str(loc[-1]), list(_keys(parent)))}"
    if kind in _TYPE_WORDS:
        return f"{where} must be {_TYPE_WORDS[kind]}, {got if kind != 'bool_type' else f'got {value!r}'}"
    if kind == "finite_number":
        return f"{where} must be finite, got {value!r}"
    if kind == "too_short":
        return f"{where} must not be empty"
    if kind in _CONSTRAINTS:
        constraint = _CONSTRAINTS[kind]
        _, metadata = _at(cls, loc)
        limit = error["ctx"][constraint]
        words = next((str(item) for item in metadata if isinstance(item, Range) and item.bound(constraint) == limit),
                     f"be {dict(gt='>', ge='>=', lt='<', le='<=')[constraint]} {_number(limit)}")
        return f"{where} must {words}, got {value!r}"
    if kind == "distinct":
        return f"{where} must hold distinct values, got {value}"
    if kind == "choice":
        noun, valid = error["ctx"]["noun"], error["ctx"]["valid"]
        close = difflib.get_close_matches(str(value), valid, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        plural = noun + ("es" if noun.endswith(("s", "ch")) else "s")
        return f"unknown {noun} {value!r} in {where}{hint} (valid {plural}: {', '.join(valid)})"
    if kind == "study":
        return error["ctx"]["detail"].replace("{where}", where)
    return f"{where}: {error['msg']}, got {value!r}"  # pragma: no cover - a pydantic check this module does not use


def _validate(name: str, cls: type, values: Any) -> tuple[Any, list[str]]:
    """Section ``name`` built from ``values`` by pydantic: (the section, []) or (None, the names of its missing
    keys); any other error is a ConfigError in :func:`_message`'s words."""
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise ConfigError(f"section {name!r} must be a mapping of keys to values, got {values!r}")
    if not all(isinstance(key, str) for key in values):
        key = next(key for key in values if not isinstance(key, str))
        raise ConfigError(f"section {name!r} has key {key!r}: keys are names; quote it or rename it")
    try:
        return cls(**values), []
    except pydantic.ValidationError as error:
        problems = error.errors(include_url=False)
    wrong = [problem for problem in problems if problem["type"] != "missing"]
    if wrong:
        raise ConfigError(_message(wrong[0], name, cls)) from None
    return None, [f"{name}.{'.'.join(str(part) for part in problem['loc'])}" for problem in problems]


def _check_complete(name: str, cls: type, raw_values: Any, missing: Sequence[str]) -> None:
    if raw_values is None:
        known = [spec.name for spec in dataclasses.fields(cls)]
        raise ConfigError(f"params.yaml has no section {name!r}; add it to params.yaml with its keys "
                          f"{', '.join(known)}")
    if missing:
        raise ConfigError(f"{', '.join(missing)} {'is' if len(missing) == 1 else 'are'} missing; add "
                          f"{'it' if len(missing) == 1 else 'them'} to params.yaml (study/config.py's "
                          f"{SECTIONS[name].__name__} says what each means)")


VALIDATED: dict[str, type] = {**SECTIONS, "control": ControlSection}
"""The class pydantic validates each section with (``control``: its keys as numbers, then sim's ControlParams)."""


def _build(profile: str, sections: Mapping[str, Any]) -> StudyConfig:
    """One profile's sections, checked by pydantic key by key, then for completeness, then as a whole."""
    validated = {name: _validate(name, cls, sections.get(name)) for name, cls in VALIDATED.items()}
    for name, cls in VALIDATED.items():
        _check_complete(name, cls, sections.get(name), validated[name][1])
    built = {name: value for name, (value, _) in validated.items()}
    try:
        built["control"] = ControlParams(**asdict(built["control"]))
    except ValueError as error:  # ControlParams checks its own values
        raise ConfigError(f"control: {error}") from None
    config = StudyConfig(profile=profile, **built)
    _check_whole(config)
    return config


def _check_whole(config: StudyConfig) -> None:
    """Checks that relate keys to each other or to the simulator."""
    field_spec = FIELDS[config.env.field]
    playable_m = 2 * (min(field_spec.half_length_m, field_spec.half_width_m) - START_INSET_M)
    views = (("", config), ("with moving.train's overrides: ", config.for_stage("random")),
             ("with residual.train's and residual.train_at_rest's overrides: ", config.for_stage("zero", "residual")),
             ("with residual.train's overrides, random target velocities: ", config.for_stage("random", "residual")))
    for label, view in views:
        train = view.train
        if train.gradient_update == "numpy" and train.algorithm not in NUMPY_UPDATE_ALGORITHMS:
            raise ConfigError(f"{label}train.gradient_update numpy implements {' and '.join(NUMPY_UPDATE_ALGORITHMS)}, "
                              f"not {train.algorithm}: set train.gradient_update: sb3 for {train.algorithm}")
        if train.bc_alpha is not None and train.gradient_update != "numpy":
            raise ConfigError(f"{label}train.bc_alpha {train.bc_alpha} needs train.gradient_update numpy (SB3's own "
                              f"update has no such loss): set gradient_update: numpy or bc_alpha: null")
        if train.critic_burn_in and train.gradient_update != "numpy":
            raise ConfigError(f"{label}train.critic_burn_in {train.critic_burn_in} needs train.gradient_update numpy "
                              f"(SB3's own update has no burn-in): set gradient_update: numpy or critic_burn_in: 0")
        if train.policy_delay is not None and train.algorithm == "sac":
            raise ConfigError(f"{label}train.policy_delay {train.policy_delay} is DDPG's and TD3's (SAC updates its "
                              f"actor every step): set policy_delay: null for sac")
        if train.short_hop_fraction and not config.env.min_separation_m < train.short_hop_max_m < playable_m:
            raise ConfigError(f"{label}train.short_hop_max_m {train.short_hop_max_m} m must lie above "
                              f"env.min_separation_m ({config.env.min_separation_m} m, the shortest hop) and below "
                              f"{playable_m:.1f} m (the longest hop on field {config.env.field!r}): raise or lower it")
        if train.batch_size > train.buffer_size:
            raise ConfigError(f"{label}train.batch_size {train.batch_size} exceeds train.buffer_size "
                              f"{train.buffer_size}: a minibatch is drawn from the replay buffer; lower batch_size "
                              f"or raise buffer_size")
    env, train, evaluate, matrix = config.env, config.train, config.evaluate, config.matrix
    if env.min_separation_m >= playable_m:
        raise ConfigError(
            f"env.min_separation_m {env.min_separation_m} m does not fit on field {env.field!r} "
            f"(random starts and targets lie within {playable_m:.1f} m of each other there); lower it"
        )
    control_radius = env.action_radius_m["control"]
    if control_radius is not None and env.control_action_origin != "target":
        raise ConfigError(f"env.action_radius_m.control {control_radius} shrinks the control approach's offsets from "
                          f"the target: it needs env.control_action_origin: target, not {env.control_action_origin!r}; "
                          f"set the origin or action_radius_m.control: null")
    if env.action_repeat > env.max_episode_steps:
        raise ConfigError(f"env.action_repeat {env.action_repeat} exceeds env.max_episode_steps "
                          f"{env.max_episode_steps}: a training episode must hold at least one action; lower it")
    run_s = evaluate.max_episode_steps * CONTROL_TICK_S
    if evaluate.velocity_estimate_window_s >= run_s:
        raise ConfigError(f"evaluate.velocity_estimate_window_s {evaluate.velocity_estimate_window_s} s must be "
                          f"shorter than an evaluation run ({run_s:g} s, evaluate.max_episode_steps); lower it")
    if config.residual.action_repeat > env.max_episode_steps:
        raise ConfigError(f"residual.action_repeat {config.residual.action_repeat} exceeds env.max_episode_steps "
                          f"{env.max_episode_steps}: a training episode must hold at least one action; lower it")
    residual_variants = [stage["variant"] for stage in matrix.residual_stages.values()]
    missing = [v for v in dict.fromkeys([*matrix.variants, *matrix.moving_variants, *residual_variants])
               if v not in config.reward.weights]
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
