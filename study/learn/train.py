"""``study train``: stable-baselines3 (``train.algorithm``: DDPG, TD3, SAC) on SSLPathPlanning-v0 for one stage.

A stage is (reward variant, approach, target-velocity mode, seed). It writes,
each file atomically, into its run directory:

* ``model.zip``: the trained model (SB3's format; study/policy/algorithms.py);
* ``config.yaml``: the params the stage read, the stage's identity, the env and
  train sections it trained with (``trained_with``: overrides applied) and the versions
  that shaped its bytes (python, the packages, the pinned CPU code path:
  ``study.dispatch.versions``);
* ``curve.csv``: one row per finished episode: timestep, steps, total reward, success;
* ``evals.csv``: the periodic evaluations on fixed random targets (study/learn/solve.py):
  timestep, success rate, mean completion time;
* ``checkpoints/``: the model every ``train.checkpoint_every`` steps (with stable bytes);
* ``resume/`` while it runs: the checkpoint a killed stage resumes from (study/learn/checkpoint.py).

``model.zip`` holds the policy of the best periodic evaluation, as SB3's
``EvalCallback`` keeps ``best_model``: the highest success, then the lowest
mean time to the fixed targets (study/learn/solve.py), because the policy that
first arrives is seldom the one that arrives fast. Training stops early once
the kept policy reaches ``train.stop_at_success`` and ``train.patience``
evaluations in a row have not beaten it.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import random
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sim.env import SSLPathPlanningEnv
from study import atomic, dispatch
from study.learn import checkpoint, numpy_update
from study.policy.algorithms import ALGORITHMS
from study.config import StudyConfig
from study.learn.hindsight import HINDSIGHT_STREAM, HindsightGoals
from study.learn.solve import PeriodicEvaluation
from study.learn.vec_env import training_env
from study.stage import Stage, make_env

OUTPUT_KIND = "train"
"""The run directory's ``train.complete.json`` records this stage's outputs as one set (``study.atomic``)."""


def seed_everything(seed: int, torch_threads: int) -> None:
    """The one seeding function: Python, numpy's legacy global, torch; and torch's (and numpy's OpenBLAS's) thread
    count."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)
    torch.set_num_threads(torch_threads)
    dispatch.set_openblas_threads(torch_threads)


class LearningCurve(BaseCallback):
    """Records every finished episode: timestep, steps, total reward, success."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[int, int, float, int]] = []
        self._episode_reward = 0.0
        self._episode_steps = 0

    def _on_step(self) -> bool:
        self._episode_reward += float(self.locals["rewards"][0])
        self._episode_steps += 1
        if self.locals["dones"][0]:
            info = self.locals["infos"][0]
            self.rows.append(
                (self.num_timesteps, self._episode_steps, self._episode_reward, int(bool(info.get("is_success"))))
            )
            self._episode_reward = 0.0
            self._episode_steps = 0
        return True

    def csv_text(self) -> str:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["timestep", "steps", "total_reward", "success"])
        for timestep, steps, total, success in self.rows:
            writer.writerow([timestep, steps, f"{total:.6f}", success])
        return buffer.getvalue()


def algorithm_class(config: StudyConfig) -> type[OffPolicyAlgorithm]:
    """``train.algorithm``'s class, with study/learn/numpy_update.py's ``train`` where ``train.gradient_update`` is
    numpy (the saved model is the plain class's: ``load_model`` reads it)."""
    cls = ALGORITHMS[config.train.algorithm]
    return numpy_update.with_numpy_update(cls) if config.train.gradient_update == "numpy" else cls


def build_model(config: StudyConfig, env: gym.Env | VecEnv, seed: int,
                algorithm: type[OffPolicyAlgorithm] | None = None) -> OffPolicyAlgorithm:
    """The stage's model, of ``train.algorithm``'s class unless ``algorithm`` names another.

    DDPG and TD3 explore with Gaussian action noise (``train.action_noise_sigma``,
    the env's approach's where it is given per approach);
    SAC explores by sampling its own policy and gets none. Each algorithm's own
    parameters (TD3's policy delay and target smoothing, SAC's entropy
    coefficient) are stable-baselines3's defaults.
    """
    train = config.train
    cls = algorithm_class(config) if algorithm is None else algorithm
    size = env.action_space.shape[0]
    approach = env.get_attr("approach")[0] if isinstance(env, VecEnv) else getattr(env.unwrapped, "approach", None)
    extra = {}
    if not issubclass(cls, SAC):
        # StudyConfig.for_stage resolved a stage's number; an unresolved mapping gets the env's approach's
        extra["action_noise"] = NormalActionNoise(np.zeros(size), np.full(size, train.noise_sigma(approach)))
    model = cls(
        "MlpPolicy",
        training_env(env),  # SB3's wrapping, without its deep copy of every step's info
        learning_rate=train.learning_rate,
        buffer_size=train.buffer_size,
        learning_starts=train.learning_starts,
        batch_size=train.batch_size,
        tau=train.tau,
        gamma=train.gamma,
        train_freq=(train.train_freq, "step"),
        gradient_steps=train.gradient_steps,
        n_steps=train.n_steps,
        policy_kwargs={"net_arch": list(train.net_arch)},
        seed=seed,
        device="cpu",
        verbose=0,
        **extra,
    )
    model.set_logger(quiet_logger())
    if train.start_at_action_zero or (approach == "residual" and config.residual.start_at_follower):
        start_at_zero(model)
    if train.policy_delay is not None:  # SB3's DDPG fixes 1 in its constructor; TD3 and DDPG's train read the attribute
        model.policy_delay = train.policy_delay
    if train.critic_burn_in:  # set only where used: the zip of every other stage keeps SB3's keys
        model.critic_burn_in = train.critic_burn_in
    if train.bc_alpha is not None:
        model.bc_alpha = train.bc_alpha
    return model


def start_at_zero(model: OffPolicyAlgorithm) -> None:
    """Zero the actor's output layer (weights and bias), and its target's: every action is 0 until it learns.

    For the residual approach action 0 is the follower's own command, so training starts from the hand-made
    planner; gradients still reach the zeroed layer (its inputs are the hidden activations), and through it the
    rest once it moves. SAC's actor: its mean layer (the log-std layer keeps its exploration).
    """
    actor = model.policy.actor
    output = actor.mu if isinstance(model, SAC) else [m for m in actor.mu if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        output.weight.zero_()
        output.bias.zero_()
    target = getattr(model.policy, "actor_target", None)
    if target is not None:
        target.load_state_dict(actor.state_dict())


def quiet_logger() -> Logger:
    """SB3's logger with no output: left to SB3, every ``learn`` call creates an empty ``SB3-<date>`` folder in the
    system's temporary directory (its default logger's folder), outside the run directory."""
    return Logger(folder=None, output_formats=[])


class Checkpoints(BaseCallback):
    """Every ``every`` steps: a model snapshot in checkpoints/ and the resume checkpoint (study/learn/checkpoint.py)."""

    def __init__(self, run_dir: Path, every: int, digest: str, curve: LearningCurve,
                 evaluations: PeriodicEvaluation, env: SSLPathPlanningEnv,
                 hindsight: HindsightGoals | None = None) -> None:
        super().__init__()
        self.hindsight = hindsight
        self.run_dir = run_dir
        self.every = every
        self.digest = digest
        self.curve = curve
        self.evaluations = evaluations
        self.env = env

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            steps = self.num_timesteps
            checkpoint.save_model(self.model, self.run_dir / checkpoint.CHECKPOINTS_DIR / f"model_{steps}_steps.zip")
            evaluations = self.evaluations
            state = checkpoint.RunState(
                digest=self.digest,
                timesteps=steps,
                curve_rows=list(self.curve.rows),
                evaluation_records=list(evaluations.records),
                best_success=evaluations.best_success,
                best_timestep=evaluations.best_timestep,
                best_state=evaluations.best_state,
                **checkpoint.capture_rng(self.env.np_random),
                hindsight_rng=self.hindsight.rng.bit_generator.state if self.hindsight is not None else None,
            )
            checkpoint.write_checkpoint(self.run_dir, self.model, state)
        return True


def _resume(out_dir: Path, digest: str, env: SSLPathPlanningEnv, curve: LearningCurve,
            evaluations: PeriodicEvaluation, algorithm: type[OffPolicyAlgorithm],
            hindsight: HindsightGoals | None = None) -> OffPolicyAlgorithm | None:
    """The model of the stage's last checkpoint with every other state restored, or None."""
    directory = checkpoint.latest_checkpoint(out_dir)
    if directory is None:
        return None
    state = checkpoint.read_state(directory)
    if state.digest != digest:
        print(f"{out_dir / checkpoint.RESUME_DIR} was written under another config or stage; starting over",
              file=sys.stderr)
        checkpoint.remove_checkpoints(out_dir)
        return None
    try:
        model = algorithm.load(directory / "model.zip", env=training_env(env), device="cpu")
        model.load_replay_buffer(directory / "replay_buffer.pkl")
    except Exception as error:  # noqa: BLE001 - SB3 raises several kinds for a damaged file
        raise checkpoint.CheckpointError(
            f"{directory} cannot be loaded ({error}); delete {out_dir / checkpoint.RESUME_DIR} to start over"
        ) from None
    curve.rows = list(state.curve_rows)
    evaluations.records = list(state.evaluation_records)
    evaluations.best_success = state.best_success
    evaluations.best_timestep = state.best_timestep
    evaluations.best_state = state.best_state
    env.np_random = np.random.Generator(np.random.PCG64())
    checkpoint.restore_rng(state, env.np_random)
    if hindsight is not None and state.hindsight_rng is not None:
        hindsight.rng.bit_generator.state = state.hindsight_rng
    model._last_obs = model.get_env().reset()  # a fresh episode where the killed run was interrupted
    model._last_episode_starts = np.ones((1,), dtype=bool)
    print(f"resuming {out_dir} from step {state.timesteps}", file=sys.stderr)
    return model


def hindsight_goals(config: StudyConfig, stage: Stage, env: SSLPathPlanningEnv) -> HindsightGoals | None:
    """The stage's hindsight relabelling (``moving.hindsight_goals``, random target velocities, not the residual
    approach), or None."""
    # A residual correction is relative to the follower's command towards the episode's own target: it cannot be
    # re-expressed for another goal (study.learn.hindsight), so residual stages never relabel.
    goals = config.moving.hindsight_goals if stage.target_velocity == "random" and stage.approach != "residual" else 0
    if goals == 0:
        return None
    return HindsightGoals(env, goals, np.random.default_rng([stage.seed, HINDSIGHT_STREAM]))


def episode_env(config: StudyConfig, stage: Stage) -> SSLPathPlanningEnv:
    """The env a stage's episodes are collected in: the stage's, with ``train.short_hop_fraction`` of its random
    targets drawn as short hops (the periodic and final evaluations keep the uniform targets)."""
    return make_env(config, stage, short_hop_fraction=config.train.short_hop_fraction)


def trained_with(stage_config: StudyConfig) -> dict[str, Any]:
    """The env and train sections a stage's model was trained with (``StudyConfig.for_stage``'s, overrides applied
    and a per-approach noise sigma resolved), for config.yaml beside the params it read."""
    return {"env": dataclasses.asdict(stage_config.env), "train": dataclasses.asdict(stage_config.train)}


def train(config: StudyConfig, stage: Stage, out_dir: Path, progress_bar: bool = True) -> dict[str, Any]:
    """Train one stage (resuming its last checkpoint if one is there) and write its outputs into ``out_dir``."""
    # Only the params this stage reads (dvc.yaml lists the same): the saved config and the resume digest
    # then change exactly when DVC reruns the stage.
    kind = stage.kind("train")
    resolved = {"stage": vars(stage) | {"name": stage.name}, "config": config.stage_params(kind, stage.variant)}
    config = config.for_stage(stage.target_velocity, stage.approach)  # moving.train's overrides, or residual.train's
    digest = checkpoint.config_digest(resolved)
    dispatch.check_torch()  # another CPU code path trains other bytes: refused before any step
    dispatch.check_numpy()
    seed_everything(stage.seed, config.train.torch_threads)
    env = episode_env(config, stage)
    curve = LearningCurve()
    evaluations = PeriodicEvaluation(
        make_env(config, stage),  # the training time limit: a solved policy needs far less
        config.train.eval_every,
        config.train.eval_targets,
        config.train.stop_at_success,
        config.train.patience,
        at_start=config.train.evaluate_at_start,
    )
    hindsight = hindsight_goals(config, stage, env)
    model = _resume(out_dir, digest, env, curve, evaluations, algorithm_class(config), hindsight)
    resumed = model is not None
    if model is None:
        model = build_model(config, env, stage.seed)
    else:
        model.set_logger(quiet_logger())  # a loaded model has SB3's default logger again
    remaining = config.train.total_timesteps - model.num_timesteps
    solved = resumed and evaluations.should_stop()
    if remaining > 0 and not solved:
        # Relabelling comes before the checkpoint, so a checkpoint's buffer holds the episodes finished by then.
        callbacks = [curve, evaluations, *([hindsight] if hindsight is not None else []),
                     Checkpoints(out_dir, config.train.checkpoint_every, digest, curve, evaluations, env, hindsight)]
        model.learn(
            total_timesteps=remaining,
            callback=CallbackList(callbacks),
            progress_bar=progress_bar,
            reset_num_timesteps=not resumed,
        )
    if not evaluations.records or evaluations.records[-1].timestep != model.num_timesteps:
        evaluations.evaluate()  # the final policy is a candidate too
    model.policy.load_state_dict(evaluations.best_state)
    # One unit with the checkpoints written on the way: a kill between two of these files leaves a set
    # that study.scoring and study.report refuse (study.atomic.verify), never a new model beside an old curve.
    with atomic.output_set(out_dir, OUTPUT_KIND, also=[checkpoint.CHECKPOINTS_DIR]) as outputs:
        checkpoint.save_model(model, outputs.path("model.zip"))
        atomic.write_text(outputs.path("config.yaml"),
                          yaml.safe_dump(resolved | {"trained_with": trained_with(config),
                                                     "versions": dispatch.versions()}, sort_keys=False))
        atomic.write_text(outputs.path("curve.csv"), curve.csv_text())
        atomic.write_text(outputs.path("evals.csv"), evaluations.csv_text())
    checkpoint.remove_checkpoints(out_dir)
    return {
        "stage": stage.name,
        "algorithm": config.train.algorithm,
        "episodes": len(curve.rows),
        "timesteps": model.num_timesteps,
        "best_success_rate": evaluations.best_success,
        "best_timestep": evaluations.best_timestep,
        "best_mean_time_ms": evaluations.best.mean_time_ms,
        "last3_success_rate": evaluations.last_mean_success(3),
        "evaluations": evaluations.records,
        "resumed": resumed,
        "targets_drawn": env.targets_drawn,  # this process's draws (after a resume, since the resume)
        "targets_rejected": env.targets_rejected,
        "hindsight_transitions": hindsight.added if hindsight is not None else 0,
    }
