"""``study evaluate`` and ``study baseline``: diagonal runs and random targets for one policy.

The diagonal runs are reference section 6's: hardware field, start near
(-2.9, -1.9), target (2.9, 1.9) at angle 0 with zero velocity; situation
``right_angle`` starts at heading 0, ``opposite_angle`` at pi. Run i is seeded
(``evaluate.seed`` + i): its start is jittered a little and the policy sees
SSL-Vision-like noise on positions and headings, so runs differ as the
thesis's do. A run is complete when the final reward's tolerances all hold
(distance, heading, speed); its time is the simulated milliseconds until then.
A run that reaches the time limit is reported as a timeout, never dropped.

Random targets: ``evaluate.random_targets`` episodes from seeded random starts
with the stage's own reward and target-velocity mode; success is the stage's
own termination before the time limit.

Writes ``eval.json`` (every run) and ``runs.mcap`` (every run step by step:
pose, velocity, command, control target, target, reward terms; see
``study.logs``) into the run directory, atomically.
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
from sim.entities import Ball, Frame, Robot, Target
from sim.env import RELATIVE_SIZE, SSLPathPlanningEnv, relative_features
from study import atomic, logs
from study.actor import NumpyActor
from study.bound import bangbang_policy, bound_ms, diagonal_limits
from study.config import StudyConfig
from study.train import Stage, make_env

Policy = Callable[[np.ndarray, SSLPathPlanningEnv], np.ndarray]

DIAGONAL_START = (-2.9, -1.9)  # (-L/2 + 0.1, -W/2 + 0.1) on the 6 x 4 m field
DIAGONAL_TARGET = Target(2.9, 1.9, 0.0)
SITUATIONS = {"right_angle": 0.0, "opposite_angle": math.pi}
OBSERVED_ROBOT_POSITION = (10, 11)
OBSERVED_BALL_POSITION = (6, 7)
OBSERVED_ROBOT_HEADING = (15, 16)


def model_policy(model_path: Path) -> Policy:
    """The trained model's deterministic action, from its actor as the robot runs it (study/actor.py).

    The numpy forward pass gives SB3's ``predict(deterministic=True)`` to float32
    rounding at a few microseconds instead of 120-200.
    """
    from stable_baselines3 import DDPG

    if not model_path.is_file():
        raise FileNotFoundError(f"{model_path} not found; run `study train` for this stage first")
    try:
        model = DDPG.load(model_path, device="cpu")
    except Exception as error:  # SB3 raises several kinds for a damaged zip
        raise ValueError(f"{model_path} is not a loadable stable-baselines3 model: {error}") from None
    actor = NumpyActor.from_model(model)

    def act(observation: np.ndarray, env: SSLPathPlanningEnv) -> np.ndarray:
        return actor(observation)

    return act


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
class ObservationNoise:
    """SSL-Vision-like noise on the observed positions and headings."""

    position_m: float
    angle_rad: float
    max_position_m: float
    rng: np.random.Generator
    relative: bool = False
    """Whether the observation ends with sim.env.relative_features (recomputed after the noise)."""

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        noisy = observation.copy()
        for index in (*OBSERVED_ROBOT_POSITION, *OBSERVED_BALL_POSITION):
            noisy[index] += self.rng.normal(0.0, self.position_m) / self.max_position_m
        cos_i, sin_i = OBSERVED_ROBOT_HEADING
        turn = self.rng.normal(0.0, self.angle_rad)
        c, s = math.cos(turn), math.sin(turn)
        noisy[cos_i], noisy[sin_i] = c * observation[cos_i] - s * observation[sin_i], s * observation[cos_i] + c * observation[sin_i]
        noisy = np.clip(noisy, -1.2, 1.2).astype(np.float32)
        if self.relative:  # the relative values follow from the noisy ones, as the robot would compute them
            noisy[-RELATIVE_SIZE:] = relative_features(noisy)
        return noisy


def run_episode(
    env: SSLPathPlanningEnv,
    policy: Policy,
    noise: ObservationNoise | None,
    reset_kwargs: dict[str, Any],
) -> tuple[dict[str, Any], logs.EpisodeLog]:
    """One episode; returns its record and its log (the start, then robot, command, reward per step)."""
    observation, _ = env.reset(**reset_kwargs)
    previous = env.frame.blue[0]
    episode = logs.EpisodeLog(env.target, previous)
    path_m = 0.0
    while True:
        seen = noise(observation) if noise is not None else observation
        observation, _, terminated, truncated, info = env.step(policy(seen, env))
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
    return record, episode


def diagonal_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None
) -> dict[str, list]:
    """Both situations' runs; each is written to ``log`` (as ``diagonal/<situation>/<run>``) if given."""
    evaluate = config.evaluate
    limits = diagonal_limits(env)  # measured once (cached) on the simulator
    results: dict[str, list] = {}
    for situation, start_theta in SITUATIONS.items():
        results[situation] = []
        for run in range(evaluate.diagonal_runs):
            seed = evaluate.seed + run
            rng = np.random.default_rng([seed, int(start_theta > 0)])
            jitter = evaluate.start_jitter_m
            start = Robot(
                0,
                False,
                DIAGONAL_START[0] + float(rng.uniform(-jitter, jitter)),
                DIAGONAL_START[1] + float(rng.uniform(-jitter, jitter)),
                start_theta + float(rng.uniform(-evaluate.start_jitter_rad, evaluate.start_jitter_rad)),
            )
            noise = ObservationNoise(
                evaluate.position_noise_m, evaluate.angle_noise_rad, env.field.max_position_m, rng, env.relative_observation
            )
            frame = Frame(0.0, Ball(0.0, 1.5), (start,))
            record, episode = run_episode(env, policy, noise, {"seed": seed, "options": {"frame": frame, "target": DIAGONAL_TARGET}})
            results[situation].append({"run": run, "seed": seed, **record,
                                       "bound_ms": bound_ms(start, DIAGONAL_TARGET, limits)})
            if log is not None:
                log.add_run(f"diagonal/{situation}/{run}", episode, {"kind": "diagonal", "situation": situation,
                                                                     "run": run, "episode_seed": seed, **record})
    return results


def random_target_runs(
    config: StudyConfig, env: SSLPathPlanningEnv, policy: Policy, log: logs.LogWriter | None = None
) -> dict[str, Any]:
    """The random-target runs; each is written to ``log`` (as ``random/<index>``) if given."""
    evaluate = config.evaluate
    limits = diagonal_limits(env)
    runs = []
    for index in range(evaluate.random_targets):
        seed = evaluate.seed + 10_000 + index
        env.reset(seed=seed)  # the episode's start and target, for its bound; run_episode resets alike
        run_bound_ms = bound_ms(env.frame.blue[0], env.target, limits)
        noise = ObservationNoise(
            evaluate.position_noise_m, evaluate.angle_noise_rad, env.field.max_position_m, np.random.default_rng(seed),
            env.relative_observation,
        )
        record, episode = run_episode(env, policy, noise, {"seed": seed})
        runs.append({"run": index, "seed": seed, **record, "bound_ms": run_bound_ms})
        if log is not None:
            log.add_run(f"random/{index}", episode, {"kind": "random", "run": index, "episode_seed": seed, **record})
    times = [r["time_ms"] for r in runs if r["completed"]]
    return {
        "n": len(runs),
        "success_rate": (len(times) / len(runs)) if runs else None,
        "mean_time_ms": float(np.mean(times)) if times else None,
        "runs": runs,
    }


def log_identity(config: StudyConfig, label: dict[str, Any]) -> dict[str, Any]:
    """What every run in a stage's runs.mcap carries: the stage label, the params hash, the git revision."""
    return {**{("stage" if k == "name" else k): v for k, v in label.items()},
            "profile": config.profile, "params_sha256": logs.params_hash(config.to_dict()),
            "git_revision": logs.git_revision()}


def evaluate_policy(
    config: StudyConfig,
    stage: Stage,
    policy: Policy,
    out_dir: Path,
    label: dict[str, Any],
    write_log: bool = True,
    action_repeat: int | None = None,
) -> dict[str, Any]:
    """Diagonal and random-target runs of ``policy``; writes eval.json and (unless not asked) runs.mcap.

    ``action_repeat`` defaults to the trained agents' ``env.action_repeat``; the
    baselines pass 1, as controllers at the control's own 40 Hz.
    """
    limit = config.evaluate.max_episode_steps
    diagonal_env = make_env(config, dataclasses.replace(stage, target_velocity="zero"), limit, action_repeat=action_repeat)
    diagonal_env.reward_function = rewards.get("final", config.reward_params("final"))  # completion criterion
    random_env = make_env(config, stage, limit, action_repeat=action_repeat)
    if write_log:
        with (
            atomic.replacing(out_dir / "runs.mcap") as temporary,
            logs.LogWriter(temporary, log_identity(config, label), diagonal_env.field) as log,
        ):
            diagonal = diagonal_runs(config, diagonal_env, policy, log)
            random = random_target_runs(config, random_env, policy, log)
    else:
        diagonal = diagonal_runs(config, diagonal_env, policy)
        random = random_target_runs(config, random_env, policy)
    summary = {"stage": label, "diagonal": diagonal, "random_targets": random}
    atomic.write_text(out_dir / "eval.json", json.dumps(summary, indent=1) + "\n")
    return summary


def evaluate_stage(config: StudyConfig, stage: Stage, run_dir: Path) -> dict[str, Any]:
    """``study evaluate``: the trained model of ``stage`` in ``run_dir``."""
    policy = model_policy(run_dir / "model.zip")
    label = {**vars(stage), "name": stage.name, "policy": "ddpg"}
    return evaluate_policy(config, stage, policy, run_dir, label)


def evaluate_baseline(config: StudyConfig, out_dir: Path) -> dict[str, Any]:
    """``study baseline``: the off-field control alone on the same runs (final reward's criteria)."""
    stage = Stage("final", "control", "zero", 0)
    label = {"variant": "final", "approach": "control", "target_velocity": "zero", "seed": None,
             "name": "baseline", "policy": "no_rl"}
    return evaluate_policy(config, stage, no_rl_policy, out_dir, label, action_repeat=1)


def evaluate_bangbang(config: StudyConfig, out_dir: Path, target_velocity: str = "zero") -> dict[str, Any]:
    """``study bangbang``: the bang-bang follower (study.bound) on the same runs, direct approach.

    ``target_velocity`` picks the random targets' mode: "random" shows that,
    unlike the learned planners, it also arrives at non-zero target velocities.
    The diagonal runs are the same in both (target velocity zero).
    """
    stage = Stage("final", "direct", target_velocity, 0)
    label = {"variant": "final", "approach": "direct", "target_velocity": target_velocity, "seed": None,
             "name": f"bangbang-{target_velocity}", "policy": "bangbang"}
    return evaluate_policy(config, stage, bangbang_policy, out_dir, label, action_repeat=1)
