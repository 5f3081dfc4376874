"""A stage's identity and its environment: what learning and scoring both need, and nothing of either.

``Stage`` names one training stage (reward variant, approach, target-velocity
mode, seed); ``make_env`` wires its ``SSLPathPlanningEnv`` from the config
(reward, control, field, the feasibility filter of random targets and the plan
observation). ``study.learn`` trains on it and ``study.scoring`` evaluates on
it; this module imports neither, nor torch.
"""

from __future__ import annotations

from dataclasses import dataclass

import rewards
import sim
from sim.bangbang import BangBangLimits
from sim.env import SSLPathPlanningEnv
from sim.limits import measure_limits
from sim.reachable import TICK_S, ReachableTargets
from sim.reward import RewardFunction
from study.config import StudyConfig, check_approach, check_target_velocity, check_variant


@dataclass(frozen=True)
class Stage:
    """The identity of one training stage."""

    variant: str
    """Reward variant name (rewards.names())."""
    approach: str
    """control, direct or residual."""
    target_velocity: str
    """zero or random."""
    seed: int
    """Seed of the environment, the networks and the exploration noise."""

    def __post_init__(self) -> None:
        check_variant(self.variant)
        check_approach(self.approach)
        check_target_velocity(self.target_velocity)

    @property
    def name(self) -> str:
        return f"{self.variant}-{self.approach}-{self.target_velocity}-{self.seed}"

    def kind(self, verb: str) -> str:
        """The kind of DVC stage (``study.config.STAGE_PARAMS``) that runs ``verb`` (train, evaluate) for this
        stage: ``train``, ``train_moving`` (random target velocities) or ``train_residual``, and likewise."""
        if verb not in ("train", "evaluate"):
            raise ValueError(f"unknown verb {verb!r}; valid: train, evaluate")
        if self.approach == "residual":
            return f"{verb}_residual"
        return f"{verb}_moving" if self.target_velocity == "random" else verb


def make_env(
    config: StudyConfig,
    stage: Stage,
    max_episode_steps: int | None = None,
    render_mode: str | None = None,
    action_repeat: int | None = None,
    reward: RewardFunction | None = None,
    control_action_origin: str | None = None,
    plan_observation: bool | None = None,
    short_hop_fraction: float = 0.0,
    action_radius: bool | None = None,
) -> SSLPathPlanningEnv:
    """The stage's environment, wired from the config: reward, control and field.

    ``max_episode_steps`` defaults to the training limit ``env.max_episode_steps``,
    ``action_repeat`` to ``env.action_repeat`` (the baselines pass 1: they are
    controllers at the control's own 40 Hz), ``reward`` to the stage's design
    with the training reward's params (the evaluation passes its own),
    ``control_action_origin`` to ``env.control_action_origin`` (the no-RL
    baseline passes "field": it hands the control the target's coordinates,
    and ``env.action_radius_m`` is then not read),
    ``plan_observation`` to ``StudyConfig.observes_plan`` of the stage's target
    velocity (the evaluation passes the trained stage's: it also drives a
    model trained on moving targets to standing ones), and ``action_radius``
    (whether ``env.action_radius_m`` shrinks the action near the target) to
    the stage's target velocity being zero, likewise: a robot that must arrive
    moving keeps its reach, and the residual approach never reads it.
    ``short_hop_fraction`` (0: uniform targets only) draws that share of the
    random targets as short hops of at most ``train.short_hop_max_m``; the
    training env passes ``train.short_hop_fraction``, the evaluations keep 0. The residual approach's
    follower plans with ``follower_limits``, as ``study bangbang``'s does, and its
    corrections are at most ``residual.scale`` (its third value as ``residual.turn`` says); its ticks per action are
    ``residual.action_repeat`` in a config from ``StudyConfig.for_stage``.
    """
    env_config = config.env
    episode_steps = max_episode_steps or env_config.max_episode_steps
    if plan_observation is None:
        plan_observation = config.observes_plan(stage.target_velocity, stage.approach)
    if action_radius is None:
        action_radius = stage.target_velocity == "zero"
    origin = control_action_origin or env_config.control_action_origin
    # the control approach's radius shrinks offsets from the target (origin "target"); the direct approach's its
    # command whatever the control's origin; the residual approach's corrections have their own scale
    radius_read = action_radius and (stage.approach == "direct" or (stage.approach == "control" and origin == "target"))
    return SSLPathPlanningEnv(
        approach=stage.approach,
        field=sim.get_field(env_config.field),
        reward=reward if reward is not None else rewards.get(
            stage.variant, config.reward_params(stage.variant, stage.target_velocity, stage.approach)),
        target_velocity=stage.target_velocity,
        ball_collides=env_config.ball_collides,
        control_params=config.control,
        max_velocity_m_s=env_config.max_velocity_m_s,
        max_angular_velocity_rad_s=env_config.max_angular_velocity_rad_s,
        min_separation_m=env_config.min_separation_m,
        max_episode_steps=episode_steps,
        render_mode=render_mode,
        action_repeat=action_repeat or env_config.action_repeat,
        relative_observation=env_config.relative_observation,
        control_action_origin=origin,
        # not the no-RL baseline's (it hands the control field coordinates) nor the residual approach's
        action_radius_m=env_config.action_radius_m.get(stage.approach) if radius_read else None,
        target_filter=reachable_targets(config, episode_steps) if env_config.reachable_targets else None,
        plan_observation=follower_limits(config) if plan_observation else None,
        residual_limits=follower_limits(config) if stage.approach == "residual" else None,
        residual_scale=config.residual.scale,
        residual_turn=config.residual.turn,
        residual_heading_range_rad=config.residual.heading_range_rad,
        short_hop_fraction=short_hop_fraction,
        short_hop_max_m=config.train.short_hop_max_m,
    )


def follower_limits(config: StudyConfig) -> BangBangLimits:
    """The bang-bang follower's limits, measured along the field's diagonal at heading 0 (2.353 m/s^2, 2.5 m/s
    on this robot): those ``study bangbang`` plans with."""
    field = sim.get_field(config.env.field)
    return measure_limits(field.diagonal_direction_rad, config.env.max_velocity_m_s).bangbang()


def reachable_targets(config: StudyConfig, max_episode_steps: int) -> ReachableTargets:
    """The feasibility filter of random targets: reachable at the bang-bang follower's limits within the episode.

    The limits are those ``study bangbang``'s follower plans with (measured along
    the diagonal at heading 0, 2.353 m/s^2 and 2.5 m/s on this robot), so every
    target drawn is one that follower can reach; the field is the stage's.
    """
    return ReachableTargets(sim.get_field(config.env.field), follower_limits(config), max_episode_steps * TICK_S)
