"""``study evaluate``, ``study baseline``, ``study bangbang``: diagonal runs and random targets for one policy.

One perception, one criterion, one bound for every planner:

* Perception: every planner reads the state through ``sim.perception.VisionNoise``
  (positions, headings and velocities, the velocities as a vision tracker's
  finite difference estimates them; figures in ``evaluate`` of params.yaml and
  in that module's docstring): the learned policies' observation, the
  off-field control inside the environment (the control approach and the
  no-RL baseline), and the bang-bang followers. Its generator is a stream of
  its own (``PERCEPTION_STREAM``), apart from the environment's ``np_random``
  that draws random starts and targets and from the diagonal's start jitter.
* Criterion: a run is complete when the *common* criterion holds, the final
  reward's: distance, heading and speed within the evaluation's own
  tolerances (``evaluate.*_tolerance_*``, the thesis's 0.10 m, 7.5 degrees,
  0.20 m/s, independent of the training reward's). Its time is the simulated
  ms until then; a run still incomplete at the time limit is a timeout, never
  dropped. This is the one success measure every design and planner is
  scored by, on the diagonal and on the random targets alike. Beside it each
  run records the design's *own* criterion (its termination, under the same
  evaluation tolerances): ``own_completed`` and ``own_time_ms``. The episode
  runs on until the common criterion holds, which implies every design's own,
  so the own time is the first tick the design would have ended the episode.
* Bound: every run carries ``bound_ms``, the lower bound from its start to its
  completion set (``study.scoring.bound``).

The diagonal runs are reference section 6's (``sim.field``'s diagonal on the
hardware field: (-2.9, -1.9) to (2.9, 1.9), target angle 0, target velocity
zero): situation ``right_angle`` starts at heading 0, ``opposite_angle`` at
pi, each run seeded (``evaluate.seed`` + i) with a small start jitter. Random
targets: ``evaluate.random_targets`` episodes from seeded random starts with the
stage's target-velocity mode. Routes: ``evaluate.route_runs`` runs of each route
of the route benchmark's held-out half (``study.scoring.routes``: long runs,
short hops with a half turn, sideways runs, runs near a wall, U-turns), which no
training, model selection or A/B reads.

Writes ``eval.json`` (every run) and ``runs.mcap`` (every run step by step:
pose, velocity, command, control target, target, reward terms; see
``study.scoring.logs``) into the run directory, atomically.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import rewards
from sim.arrival import Tolerances, arrived
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.perception import VisionNoise
from sim.reward import RewardFunction, RewardResult
from study import atomic
from study.scoring import logs
from study.scoring.bound import bangbang_policy, bound_ms, envelope
from study.config import StudyConfig
from study.scoring.passes import PASS_SEED_OFFSET, pass_run
from study.scoring.routes import routes
from study.stage import Stage, make_env, reachable_targets

Policy = Callable[[np.ndarray, SSLPathPlanningEnv], np.ndarray]

SITUATIONS = {"right_angle": 0.0, "opposite_angle": math.pi}
PERCEPTION_STREAM = 1
"""Second word of the perception generator's seed: ``default_rng([run seed, ..., PERCEPTION_STREAM])``."""
JITTER_STREAM = 2
"""Second word of the diagonal start jitter's seed."""
OUTPUT_KIND = "evaluate"
"""The run directory's ``evaluate.complete.json`` records eval.json and runs.mcap as one set (``study.atomic``)."""
RANDOM_TARGET_SEED_OFFSET = 10_000
"""Random target i uses seed ``evaluate.seed + RANDOM_TARGET_SEED_OFFSET + i``, apart from the diagonal's."""
ROUTE_SEED_OFFSET = 30_000
"""Run r of held-out route i uses seed ``evaluate.seed + ROUTE_SEED_OFFSET + i * evaluate.route_runs + r``
(study.scoring.passes uses 20,000)."""
ROUTE_HALF = "held_out"
"""The half of the route benchmark every evaluation times: no training, selection or A/B reads it."""


def no_rl_policy(observation: np.ndarray, env: SSLPathPlanningEnv) -> np.ndarray:
    """The thesis's "without RL": the off-field control handed the real target itself."""
    target, field = env.target, env.field
    return np.array(
        [
            target.x / field.half_length_m,
            target.y / field.half_width_m,
            target.v_x / env.max_velocity_m_s,
            target.v_y / env.max_velocity_m_s,
            target.theta / math.pi,
        ],
        dtype=np.float32,
    )


@dataclass
class Scored:
    """The evaluation's reward: terminates on the common criterion, notes the design's own.

    ``design`` (None for planners without one) is the stage's reward under the
    evaluation tolerances: its terms go into the log, and the first tick its
    termination holds is kept in ``own_time_ms``.
    """

    tolerances: Tolerances
    design: RewardFunction | None = None
    own_time_ms: float | None = None

    def start_episode(self) -> None:
        self.own_time_ms = None

    def __call__(self, previous: Frame, current: Frame, target: Target) -> RewardResult:
        done = arrived(current.blue[0], target, self.tolerances)
        if self.design is None:
            if done and self.own_time_ms is None:
                self.own_time_ms = round(current.time_s * 1000.0, 3)
            return RewardResult(0.0, done, {})
        own = self.design(previous, current, target)
        if own.terminated and self.own_time_ms is None:
            self.own_time_ms = round(current.time_s * 1000.0, 3)
        return RewardResult(own.reward, done, own.terms)


def perception(config: StudyConfig, *seed_words: int) -> VisionNoise:
    """The evaluation's perception for one run, on its own stream of the run's seed."""
    evaluate = config.evaluate
    return VisionNoise(np.random.default_rng([*seed_words, PERCEPTION_STREAM]), evaluate.position_noise_m,
                       evaluate.angle_noise_rad, evaluate.velocity_estimate_window_s)


def run_episode(
    env: SSLPathPlanningEnv, policy: Policy, reset_kwargs: dict[str, Any],
) -> tuple[dict[str, Any], logs.EpisodeLog]:
    """One episode; returns its record and its log (the start, then robot, command, reward per step).

    With a ``Scored`` reward the record also holds the design's own completion.
    """
    scored = env.reward_function if isinstance(env.reward_function, Scored) else None
    if scored is not None:
        scored.start_episode()
    observation, _ = env.reset(**reset_kwargs)
    previous = env.frame.blue[0]
    episode = logs.EpisodeLog(env.target, previous)
    path_m = 0.0
    while True:
        observation, _, terminated, truncated, info = env.step(policy(observation, env))
        robot = env.frame.blue[0]
        path_m += math.hypot(robot.x - previous.x, robot.y - previous.y)
        episode.record(robot, info)
        previous = robot
        if terminated or truncated:
            break
    record = {
        "completed": bool(terminated),
        "time_ms": round(info["elapsed_ms"], 3) if terminated else None,
        "timeout": not terminated,
        "steps": episode.steps,
        "path_length_m": round(path_m, 4),
    }
    if scored is not None:
        record["own_completed"] = scored.own_time_ms is not None
        record["own_time_ms"] = scored.own_time_ms
    return record, episode


def run_bound_ms(config: StudyConfig, env: SSLPathPlanningEnv, start: Robot, target: Target) -> float:
    """The run's lower bound under the evaluation's tolerances and the env's measured envelope."""
    tolerances = config.evaluation_tolerances()
    return bound_ms(start, target, tolerances.distance_m, tolerances.speed_m_s, envelope(env))


def diagonal_target(env: SSLPathPlanningEnv) -> Target:
    """The diagonal's target: its end, angle 0, zero velocity (reference section 6)."""
    return Target(*env.field.diagonal_end_m, 0.0)


def diagonal_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None
) -> dict[str, list]:
    """Both situations' runs; each is written to ``log`` (as ``diagonal/<situation>/<run>``) if given."""
    evaluate = config.evaluate
    target = diagonal_target(env)
    start_x, start_y = env.field.diagonal_start_m
    results: dict[str, list] = {}
    for situation_index, (situation, start_theta) in enumerate(SITUATIONS.items()):
        results[situation] = []
        for run in range(evaluate.diagonal_runs):
            seed = evaluate.seed + run
            jitter_rng = np.random.default_rng([seed, situation_index, JITTER_STREAM])
            jitter = evaluate.start_jitter_m
            start = Robot(
                0,
                False,
                start_x + float(jitter_rng.uniform(-jitter, jitter)),
                start_y + float(jitter_rng.uniform(-jitter, jitter)),
                start_theta + float(jitter_rng.uniform(-evaluate.start_jitter_rad, evaluate.start_jitter_rad)),
            )
            env.perception = perception(config, seed, situation_index)
            frame = Frame(0.0, Ball(0.0, 1.5), (start,))
            record, episode = run_episode(env, policy, {"seed": seed, "options": {"frame": frame, "target": target}})
            results[situation].append({"run": run, "seed": seed, **record, "bound_ms": run_bound_ms(config, env, start, target)})
            if log is not None:
                log.add_run(f"diagonal/{situation}/{run}", episode, {"kind": "diagonal", "situation": situation,
                                                                     "run": run, "episode_seed": seed, **record})
    return results


def _rate_and_mean(runs: list[dict[str, Any]], completed: str, time: str) -> tuple[float | None, float | None]:
    times = [r[time] for r in runs if r[completed]]
    return ((len(times) / len(runs)) if runs else None), (float(np.mean(times)) if times else None)


def random_target_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None
) -> dict[str, Any]:
    """The random-target runs; each is written to ``log`` (as ``random/<index>``) if given."""
    evaluate = config.evaluate
    runs = []
    drawn, rejected = env.targets_drawn, env.targets_rejected
    for index in range(evaluate.random_targets):
        seed = evaluate.seed + RANDOM_TARGET_SEED_OFFSET + index
        env.perception = perception(config, seed)
        record, episode = run_episode(env, policy, {"seed": seed})
        runs.append({"run": index, "seed": seed, **record,
                     "bound_ms": run_bound_ms(config, env, episode.start, episode.target)})
        if log is not None:
            log.add_run(f"random/{index}", episode, {"kind": "random", "run": index, "episode_seed": seed, **record})
    success, mean_ms = _rate_and_mean(runs, "completed", "time_ms")
    own_success, own_mean_ms = _rate_and_mean(runs, "own_completed", "own_time_ms")
    return {
        "n": len(runs),
        "success_rate": success,
        "mean_time_ms": mean_ms,
        "own_success_rate": own_success,
        "own_mean_time_ms": own_mean_ms,
        "targets_drawn": env.targets_drawn - drawn,
        "targets_rejected": env.targets_rejected - rejected,  # by env.reachable_targets' filter
        "runs": runs,
    }


def pass_target_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None
) -> dict[str, Any]:
    """Table 4's pass-like runs (``study.scoring.passes``); each is written to ``log`` (as ``pass/<index>``) if given.

    Each run records, beside the completion and time, its lower bound
    (``bound_ms``) and the time-optimal bang-bang plan's duration at the
    follower's limits (``plan_ms``), the reception speed and direction.
    """
    evaluate = config.evaluate
    reachable = reachable_targets(config, evaluate.max_episode_steps)
    runs = []
    for index in range(evaluate.pass_runs):
        seed = evaluate.seed + PASS_SEED_OFFSET + index
        run = pass_run(seed, index, env.field, reachable)
        env.perception = perception(config, seed)
        frame = Frame(0.0, Ball(0.0, 0.0), (run.start,))
        record, episode = run_episode(env, policy, {"seed": seed, "options": {"frame": frame, "target": run.target}})
        target = run.target
        runs.append({"run": index, "seed": seed, "direction": run.direction,
                     "target_speed_m_s": round(math.hypot(target.v_x, target.v_y), 4), **record,
                     "bound_ms": run_bound_ms(config, env, run.start, target),
                     "plan_ms": round(run.plan_s * 1000.0, 3)})
        if log is not None:
            log.add_run(f"pass/{index}", episode, {"kind": "pass", "run": index, "episode_seed": seed,
                                                   "direction": run.direction, **record})
    success, mean_ms = _rate_and_mean(runs, "completed", "time_ms")
    return {"n": len(runs), "success_rate": success, "mean_time_ms": mean_ms, "runs": runs}


def route_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None,
    half: str = ROUTE_HALF,
) -> dict[str, Any]:
    """``evaluate.route_runs`` runs of each route of ``half`` (study.scoring.routes, targets at rest); each is written
    to ``log`` (as ``route/<route name>/<run>``) if given.

    Every run starts at the route's start at rest, with its own perception seed; it records the route's name and
    kind beside the completion, time and lower bound.
    """
    evaluate = config.evaluate
    reachable = reachable_targets(config, evaluate.max_episode_steps)
    runs = []
    for index, route in enumerate(routes(half, env.field, reachable)):
        for run in range(evaluate.route_runs):
            seed = evaluate.seed + ROUTE_SEED_OFFSET + index * evaluate.route_runs + run
            env.perception = perception(config, seed)
            frame = Frame(0.0, Ball(0.0, 0.0), (route.start,))
            record, episode = run_episode(env, policy, {"seed": seed, "options": {"frame": frame,
                                                                                  "target": route.target}})
            runs.append({"route": route.name, "kind": route.kind, "run": run, "seed": seed, **record,
                         "bound_ms": run_bound_ms(config, env, route.start, route.target)})
            if log is not None:
                log.add_run(f"route/{route.name}/{run}", episode, {"kind": "route", "route": route.name,
                                                                   "route_kind": route.kind, "run": run,
                                                                   "episode_seed": seed, **record})
    success, mean_ms = _rate_and_mean(runs, "completed", "time_ms")
    return {"half": half, "n": len(runs), "success_rate": success, "mean_time_ms": mean_ms, "runs": runs}


def log_identity(config: StudyConfig, label: dict[str, Any], kind: str) -> dict[str, Any]:
    """What every run in a stage's runs.mcap carries: the stage label and the hash of the params it reads.

    Only the params the stage reads (``StudyConfig.stage_params``), and no git
    revision: the file's bytes are a function of the stage's inputs, which
    dvc.lock records with their hashes.
    """
    variant = label.get("variant") if kind in ("evaluate", "evaluate_moving", "evaluate_residual") else None
    return {**{("stage" if k == "name" else k): v for k, v in label.items()},
            "profile": config.profile, "params_sha256": logs.params_hash(config.stage_params(kind, variant))}


def evaluation_env(config: StudyConfig, stage: Stage, design: str | None, target_velocity: str,
                   action_repeat: int | None, control_action_origin: str | None = None) -> SSLPathPlanningEnv:
    """The stage's environment at the evaluation's time limit, scored by ``Scored``.

    The design's logged reward terms are its plain progress differences
    (``RewardParams.progress_discount`` 1) whatever the stage trained with:
    the evaluate stage reads no ``train`` key and of ``moving`` only
    ``plan_observation``, and the discount changes no termination. A learned
    planner (``design`` given) observes what ``stage`` trained with, whatever
    ``target_velocity`` the runs have, and its action near the target shrinks
    as it did in training (``env.action_radius_m``, stages at rest only); the
    baselines read the frame, not the observation, and observe the thesis's
    values.
    """
    scored = Scored(config.evaluation_tolerances(),
                    rewards.get(design, config.evaluation_reward_params(design)) if design is not None else None)
    return make_env(config, dataclasses.replace(stage, target_velocity=target_velocity),
                    config.evaluate.max_episode_steps, action_repeat=action_repeat, reward=scored,
                    control_action_origin=control_action_origin,
                    plan_observation=design is not None and config.observes_plan(stage.target_velocity, stage.approach),
                    action_radius=design is not None and stage.target_velocity == "zero")


def evaluate_policy(
    config: StudyConfig,
    stage: Stage,
    policy: Policy,
    out_dir: Path,
    label: dict[str, Any],
    kind: str,
    design: str | None = None,
    write_log: bool = True,
    action_repeat: int | None = None,
    extra: dict[str, Any] | None = None,
    control_action_origin: str | None = None,
) -> dict[str, Any]:
    """Diagonal, random-target, held-out route (and, with random target velocities, pass-like) runs of ``policy``;
    writes eval.json (with ``extra``) and runs.mcap.

    ``design`` names the reward whose own criterion is recorded beside the
    common one (None for the baselines). ``action_repeat`` defaults to the
    trained agents' ``env.action_repeat``; the baselines pass 1, as
    controllers at the control's own 40 Hz. ``kind`` names the stage's params
    view for the log's identity. ``control_action_origin`` defaults to
    ``env.control_action_origin``; the no-RL baseline passes "field".
    """
    diagonal_env = evaluation_env(config, stage, design, "zero", action_repeat, control_action_origin)
    random_env = evaluation_env(config, stage, design, stage.target_velocity, action_repeat, control_action_origin)
    moving = stage.target_velocity == "random" and config.evaluate.pass_runs > 0
    timed_routes = config.evaluate.route_runs > 0
    # runs.mcap and eval.json as one unit (study.atomic.output_set): study.report refuses a mismatched pair
    with atomic.output_set(out_dir, OUTPUT_KIND) as outputs:
        if write_log:
            with logs.LogWriter(outputs.path("runs.mcap"), log_identity(config, label, kind), diagonal_env.field) as log:
                diagonal = diagonal_runs(config, diagonal_env, policy, log)
                random = random_target_runs(config, random_env, policy, log)
                passes = pass_target_runs(config, random_env, policy, log) if moving else None
                on_routes = route_runs(config, diagonal_env, policy, log) if timed_routes else None
        else:
            diagonal = diagonal_runs(config, diagonal_env, policy)
            random = random_target_runs(config, random_env, policy)
            passes = pass_target_runs(config, random_env, policy) if moving else None
            on_routes = route_runs(config, diagonal_env, policy) if timed_routes else None
        summary = {"stage": label, **(extra or {}), "diagonal": diagonal, "random_targets": random}
        if passes is not None:
            summary["passes"] = passes
        if on_routes is not None:
            summary["routes"] = on_routes
        atomic.write_text(outputs.path("eval.json"), json.dumps(summary, indent=1) + "\n")
    return summary


def planner_stage(approach: str, target_velocity: str = "zero") -> Stage:
    """The stage of a planner without a reward design: only its approach and target-velocity mode count."""
    return Stage("final", approach, target_velocity, 0)


def evaluate_baseline(config: StudyConfig, out_dir: Path) -> dict[str, Any]:
    """``study baseline``: the off-field control alone on the same runs (no RL)."""
    label = {"variant": None, "approach": "control", "target_velocity": "zero", "seed": None,
             "name": "baseline", "policy": "no_rl"}
    return evaluate_policy(config, planner_stage("control"), no_rl_policy, out_dir, label, "baseline", action_repeat=1,
                           control_action_origin="field")


def evaluate_bangbang(config: StudyConfig, out_dir: Path, target_velocity: str = "zero") -> dict[str, Any]:
    """``study bangbang``: the bang-bang follower (study.scoring.bound) on the same runs, direct approach.

    ``target_velocity`` picks the random targets' mode: "random" shows that,
    unlike the learned planners, it also arrives at non-zero target velocities.
    The diagonal runs are the same in both (target velocity zero).
    """
    label = {"variant": None, "approach": "direct", "target_velocity": target_velocity, "seed": None,
             "name": f"bangbang-{target_velocity}", "policy": "bangbang"}
    return evaluate_policy(config, planner_stage("direct", target_velocity), bangbang_policy, out_dir, label,
                           "bangbang", action_repeat=1)
