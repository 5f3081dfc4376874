"""Training speed and inference latency: ``python -m study.tools.bench train|algorithms|updates|drift|inference|relabel|profile``.

``train`` trains two tasks with two configs in the same run, one after the
other on one core each time, and prints, per run:

* throughput: agent steps per wall second of training (periodic evaluations
  excluded), and simulated seconds per wall second (an agent step with
  ``env.action_repeat = n`` is n ticks of 25 ms);
* where the time goes: the gradient updates (SB3's ``train()``), the
  environment (``step`` and ``reset``), and the rest (SB3's own collection loop,
  action noise, the replay buffer, the policy's forward pass);
* time to solve: wall seconds of training until the deterministic policy's
  success on the fixed random targets of study/learn/solve.py reaches
  ``--solve-at`` (95 %), evaluated every ``train.eval_every`` steps; a run that
  does not get there within ``--budget-s`` says so.

The tasks are the issue's: ``initial`` with the control approach, ``final``
with the direct approach, both with target velocity zero. The configs are
``sb3_defaults`` (plain stable-baselines3 DDPG with its defaults as the thesis
trained it: net 400-300, one gradient step per agent step, batch 256, lr 1e-3,
gamma 0.99, action repeat 1, Gaussian noise 0.1, the thesis's observation) and
``default`` (params.yaml's default profile, trained as the study trains:
study/policy/algorithms.py's numpy ``predict``). Both use the default profile's reward weights, so the
comparison is of the training set-up alone. Ratios are default over
sb3_defaults from the same run. ``--out`` writes the figures as JSON (``study
tables`` copies the default config's time-to-solve into results/metrics.json).

``algorithms`` compares the cost of an agent step of ``train.algorithm``'s
choices (DDPG, TD3, SAC) on the default profile, ``final`` with the direct
approach: each trains ``--steps`` agent steps after ``learning_starts``, the
algorithms interleaved in ``--repeats`` rounds (so a noisy neighbour hits them
alike), one thread; it prints each one's median agent steps per second, its
ratio to DDPG's in the same run, and where the time goes (gradient updates,
``predict``, the environment, the rest of SB3's loop).

``updates`` compares the cost of an agent step under ``train.gradient_update``'s
two arms, SB3's own torch ``train`` and study/learn/numpy_update.py's, on a
target-velocity-zero stage and a moving one (its 128-128 network, batch 512 and
relabelling), each ``--steps`` agent steps after ``learning_starts``, the arms
interleaved in ``--repeats`` rounds, one thread; it prints each arm's median
agent steps per second, ``wall_per_step_vs_sb3`` (its wall time per agent step
over sb3's from the same run), and where the time goes.

``drift`` asks whether the numpy update is SB3's: from one model of a
target-velocity-zero stage (trained ``--warmup`` steps), two copies take the
same minibatches, one with the numpy update and one with SB3's, and a second
pair both with SB3's, one weight one float32 ulp apart; it prints the largest
parameter difference of each pair after each of ``--checkpoints`` updates.
Rounding alone separates both pairs at the same pace (the updates are chaotic).

``inference`` times one action of a trained model (``--model``, or a freshly
initialised one of the default net) three ways: SB3's ``predict``, the torch
actor under ``torch.inference_mode``, and the deployed numpy actor
(study/policy/actor.py); medians over repeats.

``relabel`` times hindsight relabelling (``HindsightGoals.relabelled``) of
``--episodes`` episodes that a moving-target planner drives (``--model``, a
trained ``final`` planner of ``--approach``, or an untrained one): with
``SSLPathPlanningEnv.retarget_many`` retargeting each episode at once, against
``retarget`` row by row, interleaved over ``--repeats`` rounds, one thread,
medians; it stops with an error if the two ever store different bytes. A trained
planner's short episodes are the small batches the moving stages relabel most.

``profile`` runs cProfile over ``--steps`` agent steps of a stage as it trains
(``zero`` or ``moving``, ``updates``' stages, after the untimed warm-up) and
prints the cumulative seconds of the parts a step is made of (the gradient
updates, the environment's ``step``, hindsight relabelling, the policy's
``predict``) with their shares of the profiled wall time, then the ``--top``
functions by cumulative time. The profiler inflates Python-heavy code (the
environment, relabelling) against compiled code (the products of the update), so
its shares say where to look, not what a cut would save: ``updates`` and
``step_bench`` measure that.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import DDPG
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from study import atomic
from study.config import NUMPY_UPDATE_ALGORITHMS, StudyConfig, load
from study.errors import StudyError
from study.learn.solve import PeriodicEvaluation
from study.learn.train import build_model, seed_everything
from study.stage import Stage, make_env
from study.tools import inputs

PROG = "python -m study.tools.bench"

TASKS = {
    "initial-control": Stage("initial", "control", "zero", 0),
    "final-direct": Stage("final", "direct", "zero", 0),
}
SB3_DEFAULTS = {  # stable-baselines3 2.x DDPG defaults; noise as the thesis's runs used it
    "learning_rate": 1e-3,
    "buffer_size": 1_000_000,
    "learning_starts": 100,
    "batch_size": 256,
    "tau": 0.005,
    "gamma": 0.99,
    "train_freq": 1,
    "gradient_steps": 1,
    "net_arch": [400, 300],
    "action_noise_sigma": 0.1,
}


def sb3_defaults(config: StudyConfig) -> StudyConfig:
    """The default profile with SB3's DDPG defaults and the thesis's 40 Hz agent and observation."""
    return dataclasses.replace(
        config,
        train=dataclasses.replace(config.train, **SB3_DEFAULTS),
        env=dataclasses.replace(config.env, action_repeat=1, relative_observation=False),
    )


class WallBudget(BaseCallback):
    """Stops training after ``budget_s`` wall seconds (evaluation time included)."""

    def __init__(self, budget_s: float) -> None:
        super().__init__()
        self.budget_s = budget_s
        self._start = 0.0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self._start < self.budget_s


def _timed(owner: Any, name: str, totals: dict[str, float], key: str) -> None:
    original = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        began = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[key] += time.perf_counter() - began

    setattr(owner, name, wrapper)


def bench_training(config: StudyConfig, stage: Stage, budget_s: float, solve_at: float,
                   algorithm: type[DDPG] | None = None) -> dict[str, Any]:
    """One training run of ``stage`` under ``config``: throughput, time split, time to solve."""
    seed_everything(stage.seed, config.train.torch_threads)
    env = make_env(config, stage)
    model = build_model(config, env, stage.seed, algorithm)
    totals = {"gradient_updates_s": 0.0, "environment_s": 0.0}
    _timed(model, "train", totals, "gradient_updates_s")
    _timed(env, "step", totals, "environment_s")
    _timed(env, "reset", totals, "environment_s")
    evaluations = PeriodicEvaluation(
        make_env(config, stage, config.evaluate.max_episode_steps),
        config.train.eval_every,
        config.train.eval_targets,
        stop_at_success=solve_at,
    )
    began = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=CallbackList([evaluations, WallBudget(budget_s)]))
    wall_s = time.perf_counter() - began
    training_s = wall_s - evaluations._evaluation_s
    steps = model.num_timesteps
    solved = evaluations.solved_at(solve_at)
    best = max(evaluations.records, key=lambda r: r.success_rate, default=None)
    return {
        "agent_steps": steps,
        "training_s": round(training_s, 2),
        "agent_steps_per_s": round(steps / training_s, 1),
        "simulated_s_per_s": round(steps * config.env.action_repeat * 0.025 / training_s, 2),
        "gradient_updates_share": round(totals["gradient_updates_s"] / training_s, 3),
        "environment_share": round(totals["environment_s"] / training_s, 3),
        "time_to_solve_s": round(solved.wall_s, 1) if solved else None,
        "steps_to_solve": solved.timestep if solved else None,
        "best_success_rate": best.success_rate if best else None,
        "final_success_rate": evaluations.records[-1].success_rate if evaluations.records else None,
    }


def train_main(args: argparse.Namespace) -> int:
    base = load(args.params, None)
    configs = {"sb3_defaults": sb3_defaults(base), "default": base}
    results: dict[str, dict[str, Any]] = {}
    for task in args.tasks:
        stage = TASKS[task]
        results[task] = {}
        for name in args.configs:
            print(f"{task} / {name}: training up to {args.budget_s:.0f} s ...", file=sys.stderr, flush=True)
            algorithm = DDPG if name == "sb3_defaults" else None  # None: train.algorithm's class
            figures = bench_training(configs[name], stage, args.budget_s, args.solve_at, algorithm)
            results[task][name] = figures
            print(f"{task} / {name}: {json.dumps(figures)}", flush=True)
        if {"sb3_defaults", "default"} <= set(results[task]):
            ours, theirs = results[task]["default"], results[task]["sb3_defaults"]
            ratios = {
                "agent_steps_per_s": round(ours["agent_steps_per_s"] / theirs["agent_steps_per_s"], 2),
                "simulated_s_per_s": round(ours["simulated_s_per_s"] / theirs["simulated_s_per_s"], 2),
            }
            results[task]["ratio_default_over_sb3_defaults"] = ratios
            print(f"{task}: default / sb3_defaults throughput {json.dumps(ratios)}", flush=True)
    report = {"budget_s": args.budget_s, "solve_at": args.solve_at, "tasks": results}
    if args.out is not None:
        atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _algorithm_round(config: StudyConfig, stage: Stage, algorithm: str, steps: int) -> dict[str, float]:
    """One timed training run of ``algorithm``: seconds per agent step and the share of each part."""
    update = config.train.gradient_update if algorithm in NUMPY_UPDATE_ALGORITHMS else "sb3"  # SAC: SB3's own
    config = dataclasses.replace(config, train=dataclasses.replace(
        config.train, algorithm=algorithm, gradient_update=update, total_timesteps=config.train.learning_starts + steps))
    seed_everything(stage.seed, config.train.torch_threads)
    env = make_env(config, stage)
    return _timed_training(build_model(config, env, stage.seed), env, config.train.learning_starts, steps)


def _timed_training(model, env, warmup_steps: int, steps: int, callback=None) -> dict[str, float]:
    """``steps`` agent steps of ``model`` after ``warmup_steps`` untimed ones: agent steps per second and the share
    of the gradient updates, ``predict``, the environment and the rest (SB3's loop, relabelling, buffer, noise)."""
    model.learn(total_timesteps=warmup_steps, callback=callback)  # the replay buffer's warm-up, not timed
    totals = {"gradient_updates_s": 0.0, "predict_s": 0.0, "environment_s": 0.0}
    _timed(model, "train", totals, "gradient_updates_s")
    _timed(model, "predict", totals, "predict_s")
    _timed(env, "step", totals, "environment_s")
    _timed(env, "reset", totals, "environment_s")
    began = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback)
    wall_s = time.perf_counter() - began
    figures = {"agent_steps_per_s": steps / wall_s}
    figures |= {key.replace("_s", "_share"): value / wall_s for key, value in totals.items()}
    figures["rest_share"] = 1.0 - sum(totals.values()) / wall_s
    return figures


UPDATE_STAGES = {"zero": Stage("final", "direct", "zero", 0), "moving": Stage("final", "direct", "random", 0)}
"""``updates``' stages: a target-velocity-zero one (64-64, batch 256) and a moving one (moving.train's 128-128, batch
512, with its hindsight relabelling)."""


def _stage_training(config: StudyConfig, stage: Stage, steps: int, **train: Any):
    """``stage`` set up as it trains (its moving.train overrides and relabelling) for ``steps`` agent steps after the
    replay buffer's warm-up, with ``train`` overriding fields of ``config.train``: the stage's config, the model, its
    environment and its relabelling callback (None where the stage relabels nothing)."""
    from study.learn.train import hindsight_goals

    config = config.for_stage(stage.target_velocity)
    config = dataclasses.replace(config, train=dataclasses.replace(
        config.train, total_timesteps=config.train.learning_starts + steps, **train))
    seed_everything(stage.seed, config.train.torch_threads)
    env = make_env(config, stage)
    model = build_model(config, env, stage.seed)
    return config, model, env, hindsight_goals(config, stage, env)


def _update_round(config: StudyConfig, stage: Stage, update: str, steps: int) -> dict[str, float]:
    """One timed training run of ``stage`` with ``train.gradient_update = update``: agent steps per second and
    where they go, as the stage trains (its moving.train overrides and relabelling included)."""
    config, model, env, callback = _stage_training(config, stage, steps, gradient_update=update)
    figures = _timed_training(model, env, config.train.learning_starts, steps, callback)
    return figures | {"updates": model._n_updates}  # the gradient updates of both parts, as before the shared helper


def updates_main(args: argparse.Namespace) -> int:
    """``train.gradient_update``'s arms (sb3, numpy) on each of ``--stages``, interleaved, one thread: the median
    agent steps per second, and each arm's wall time per agent step as a ratio to sb3's from the same run."""
    from study.config import GRADIENT_UPDATES

    config = load(args.params, None)
    report: dict[str, Any] = {"steps": args.steps, "repeats": args.repeats, "stages": {}}
    print(f"{args.steps} agent steps after the warm-up, median of {args.repeats} interleaved rounds, one thread:")
    for kind in args.stages:
        stage = UPDATE_STAGES[kind]
        rounds: dict[str, list[dict[str, float]]] = {update: [] for update in GRADIENT_UPDATES}
        for index in range(args.repeats):
            for update in GRADIENT_UPDATES:
                rounds[update].append(_update_round(config, stage, update, args.steps))
                print(f"{kind} round {index + 1}/{args.repeats} {update}: "
                      f"{rounds[update][-1]['agent_steps_per_s']:.0f} steps/s", file=sys.stderr, flush=True)
        medians = {update: statistics.median(r["agent_steps_per_s"] for r in rounds[update])
                   for update in GRADIENT_UPDATES}
        report["stages"][kind] = {"stage": stage.name}
        for update in GRADIENT_UPDATES:
            shares = {key: round(statistics.median(r[key] for r in rounds[update]), 3)
                      for key in rounds[update][0] if key.endswith("_share")}
            figures = {"agent_steps_per_s": round(medians[update], 1),
                       "wall_per_step_vs_sb3": round(medians["sb3"] / medians[update], 3), **shares}
            report["stages"][kind][update] = figures
            print(f"  {kind} ({stage.name}) {update}: {json.dumps(figures)}")
    if args.out is not None:
        atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _drift_pair(config: StudyConfig, stage: Stage, warmup_steps: int, numpy_twin: bool):
    """A stage's model after ``warmup_steps`` of training, and its twin: the same weights, Adam state and replay
    buffer, either with the numpy update (``numpy_twin``) or SB3's with one critic weight one float32 ulp up."""
    import copy

    import torch

    config = dataclasses.replace(config, train=dataclasses.replace(config.train, gradient_update="sb3"))
    seed_everything(stage.seed, config.train.torch_threads)
    reference = build_model(config, make_env(config, stage), stage.seed)  # SB3's own update, whatever the default
    reference.learn(total_timesteps=warmup_steps)
    twin_config = dataclasses.replace(config, train=dataclasses.replace(
        config.train, gradient_update="numpy" if numpy_twin else "sb3"))
    twin = build_model(twin_config, make_env(twin_config, stage), stage.seed)
    twin.policy.load_state_dict(copy.deepcopy(reference.policy.state_dict()))
    for name in ("actor", "critic"):  # deep copies: torch's load_state_dict would share the state's tensors
        getattr(twin, name).optimizer.load_state_dict(copy.deepcopy(getattr(reference, name).optimizer.state_dict()))
    twin.replay_buffer = copy.deepcopy(reference.replay_buffer)
    if not numpy_twin:
        with torch.no_grad():
            weight = next(twin.policy.critic.parameters())
            weight[0, 0] = float(np.nextafter(np.float32(weight[0, 0].item()), np.float32(np.inf)))
    return reference, twin


def drift_main(args: argparse.Namespace) -> int:
    """How far apart two trainings drift from the same state on the same minibatches: SB3's update against the
    numpy one, and SB3's against itself with one weight one ulp off, after each of ``--checkpoints`` updates."""
    import torch

    config = load(args.params, None)
    stage = UPDATE_STAGES["zero"]
    report: dict[str, Any] = {"stage": stage.name, "warmup_steps": args.warmup, "pairs": {}}
    for label, numpy_twin in (("numpy update vs SB3", True), ("SB3 vs SB3, one weight 1 ulp up", False)):
        reference, twin = _drift_pair(config, stage, args.warmup, numpy_twin)
        done, rows = 0, []
        for index, checkpoint in enumerate(args.checkpoints):
            for model in (reference, twin):
                np.random.seed(1000 + index)  # the same minibatches for both
                torch.manual_seed(1000 + index)
                model.train(gradient_steps=checkpoint - done, batch_size=config.train.batch_size)
            done = checkpoint
            gap = max((a - b).abs().max().item() for a, b in zip(reference.policy.state_dict().values(),
                                                                 twin.policy.state_dict().values(), strict=True))
            rows.append({"updates": checkpoint, "max_parameter_difference": gap})
            print(f"{label}: after {checkpoint} updates, largest parameter difference {gap:.3g}", flush=True)
        report["pairs"][label] = rows
    if args.out is not None:
        atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def algorithms_main(args: argparse.Namespace) -> int:
    from study.policy.algorithms import ALGORITHMS

    config = load(args.params, None)
    stage = Stage("final", "direct", "zero", 0)
    names = list(ALGORITHMS)
    rounds: dict[str, list[dict[str, float]]] = {name: [] for name in names}
    for index in range(args.repeats):
        for name in names:
            rounds[name].append(_algorithm_round(config, stage, name, args.steps))
            print(f"round {index + 1}/{args.repeats} {name}: {rounds[name][-1]['agent_steps_per_s']:.0f} steps/s",
                  file=sys.stderr, flush=True)
    report: dict[str, Any] = {"steps": args.steps, "repeats": args.repeats, "algorithms": {}}
    medians = {name: statistics.median(r["agent_steps_per_s"] for r in rounds[name]) for name in names}
    print(f"{args.steps} agent steps after the warm-up, median of {args.repeats} interleaved rounds, one thread:")
    for name in names:
        shares = {key: round(statistics.median(r[key] for r in rounds[name]), 3)
                  for key in rounds[name][0] if key.endswith("_share")}
        figures = {"agent_steps_per_s": round(medians[name], 1),
                   "ratio_to_ddpg": round(medians[name] / medians["ddpg"], 2), **shares}
        report["algorithms"][name] = figures
        print(f"  {name}: {json.dumps(figures)}")
    if args.out is not None:
        atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _median_us(call, observation: np.ndarray, repeats: int, calls: int) -> float:
    samples = []
    for _ in range(repeats):
        began = time.perf_counter()
        for _ in range(calls):
            call(observation)
        samples.append((time.perf_counter() - began) / calls * 1e6)
    return statistics.median(samples)


def inference_main(args: argparse.Namespace) -> int:
    import torch
    from stable_baselines3 import DDPG

    from study.policy.actor import NumpyActor
    from study.policy.algorithms import load_model

    torch.set_num_threads(1)
    config = load(args.params, None)
    stage = Stage("final", "direct", "zero", 0)
    if args.model is not None:
        model = load_model(args.model)
    else:
        model = build_model(config, make_env(config, stage), 0, DDPG)
    actor = NumpyActor.from_model(model)
    observation = make_env(config, stage).reset(seed=0)[0]
    torch_actor = model.policy.actor

    def torch_call(obs: np.ndarray) -> np.ndarray:
        with torch.inference_mode():
            return torch_actor(torch.as_tensor(obs).unsqueeze(0)).numpy()[0]

    timings = {
        "sb3_predict_us": _median_us(lambda o: model.predict(o, deterministic=True), observation, args.repeats, args.calls),
        "torch_actor_us": _median_us(torch_call, observation, args.repeats, args.calls),
        "numpy_actor_us": _median_us(actor, observation, args.repeats, args.calls),
    }
    net = [layer.shape[0] for layer, _ in actor.layers[:-1]]
    print(f"net {net}, one observation, median of {args.repeats} x {args.calls} calls, one thread:")
    for key, value in timings.items():
        print(f"  {key}: {value:.1f}")
    return 0


def relabel_main(args: argparse.Namespace) -> int:
    import torch

    from study.policy.algorithms import load_model
    from study.learn.hindsight import Transition
    from study.learn.train import hindsight_goals

    torch.set_num_threads(1)
    stage = Stage("final", args.approach, "random", 0)
    config = load(args.params, None).for_stage("random", args.approach)
    env = make_env(config, stage)
    if env.plan_observation is None or config.moving.hindsight_goals == 0:
        raise StudyError(f"--params {args.params}: the moving stages neither observe the plan nor relabel; set "
                         f"moving.plan_observation and moving.hindsight_goals, or pass the study's params.yaml")
    model = load_model(args.model) if args.model is not None else build_model(config, env, 0)
    noise = np.random.default_rng(0)
    episodes = []
    for episode in range(args.episodes):
        observation, _ = env.reset(seed=1_000 + episode)
        steps: list[Transition] = []
        for _ in range(env.max_episode_steps):
            action, _ = model.predict(observation, deterministic=True)
            action = np.clip(action + noise.normal(0.0, config.train.action_noise_sigma, action.shape), -1.0, 1.0)
            action = action.astype(np.float32)
            next_observation, _, terminated, truncated, info = env.step(action)
            steps.append(Transition(observation, next_observation, action, info["frames"], info["control_target"]))
            observation = next_observation
            if terminated or truncated:
                break
        episodes.append(steps)

    def one_by_one(observations, targets):
        return np.stack([env.retarget(observation, target) for observation, target in zip(observations, targets)])

    def relabel_all(batched: bool) -> tuple[float, list]:
        goals = hindsight_goals(config, stage, env)  # a fresh goal sampler: both ways draw the same goals
        goals.env = env if batched else _RowByRow(env, one_by_one)
        began = time.perf_counter()
        stored = [goals.relabelled(steps) for steps in episodes]
        return time.perf_counter() - began, stored

    timings: dict[bool, list[float]] = {True: [], False: []}
    stored = {}
    for _ in range(args.repeats):
        for batched in (True, False):
            seconds, stored[batched] = relabel_all(batched)
            timings[batched].append(seconds)
    for mine, theirs in zip(stored[True], stored[False], strict=True):
        for row, other in zip(mine, theirs, strict=True):
            if any(np.asarray(a).tobytes() != np.asarray(b).tobytes() for a, b in zip(row, other, strict=True)):
                raise SystemExit(f"{PROG} relabel: retarget_many stored other bytes than retarget row by row")
    lengths = [len(steps) for steps in episodes]
    transitions = sum(len(rows) for rows in stored[True])
    batched_ms = statistics.median(timings[True]) / len(episodes) * 1e3
    row_ms = statistics.median(timings[False]) / len(episodes) * 1e3
    print(f"final {args.approach} ({args.model or 'untrained'}): {len(episodes)} episodes, median "
          f"{statistics.median(lengths)} steps, {transitions} relabelled transitions; relabelled() "
          f"{batched_ms:.1f} ms per episode with retarget_many, {row_ms:.1f} row by row ({row_ms / batched_ms:.2f}x; "
          f"median of {args.repeats}, same bytes)")
    return 0


class _RowByRow:
    """The environment with ``retarget_many`` done one row at a time (the baseline ``relabel`` times)."""

    def __init__(self, env, retarget_many) -> None:
        self._env = env
        self.retarget_many = retarget_many

    def __getattr__(self, name: str):
        return getattr(self._env, name)


def _code_key(function: Any) -> tuple[str, int, str]:
    """The key under which pstats files ``function`` (a function or bound method): its file, first line and name."""
    code = function.__code__
    return code.co_filename, code.co_firstlineno, code.co_name


def profile_main(args: argparse.Namespace) -> int:
    """cProfile of ``--steps`` agent steps of one stage as it trains: the parts' cumulative seconds and the top
    functions."""
    stage = UPDATE_STAGES[args.stage]
    config, model, env, callback = _stage_training(load(args.params, None), stage, args.steps, torch_threads=1)
    model.learn(total_timesteps=config.train.learning_starts, callback=callback)  # the warm-up, not profiled
    parts = {"gradient_updates": model.train, "environment_step": env.unwrapped.step, "predict": model.predict}
    if callback is not None:
        parts["relabelling"] = type(callback)._on_step
    profiler = cProfile.Profile()
    began = time.perf_counter()
    profiler.runcall(model.learn, total_timesteps=args.steps, reset_num_timesteps=False, callback=callback)
    wall_s = time.perf_counter() - began
    stats = pstats.Stats(profiler, stream=sys.stdout)
    cumulative = {name: stats.stats.get(_code_key(function), (0, 0, 0.0, 0.0))[3] for name, function in parts.items()}
    report = {"stage": stage.name, "steps": args.steps, "profiled_wall_s": round(wall_s, 3),
              "parts": {name: {"cumulative_s": round(seconds, 3), "share": round(seconds / wall_s, 3)}
                        for name, seconds in cumulative.items()}}
    print(f"{stage.name}: {args.steps} agent steps under cProfile in {wall_s:.2f} s (the profiler inflates Python)")
    for name, figures in report["parts"].items():
        print(f"  {name:<17} {figures['cumulative_s']:7.2f} s  {figures['share']:6.1%}")
    stats.sort_stats("cumulative").print_stats(args.top)
    if args.out is not None:
        atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    train = commands.add_parser("train", help="throughput and time to solve, SB3 defaults vs the default config")
    train.add_argument("--params", type=Path, default=Path("params.yaml"))
    train.add_argument("--tasks", nargs="+", choices=list(TASKS), default=list(TASKS))
    train.add_argument("--configs", nargs="+", choices=["sb3_defaults", "default"], default=["sb3_defaults", "default"])
    train.add_argument("--budget-s", type=float, default=300.0, help="wall budget per run (default 300)")
    train.add_argument("--solve-at", type=float, default=0.95, help="success rate that counts as solved")
    train.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    train.set_defaults(handler=train_main)
    def interleaved(name: str, help_text: str, handler) -> argparse.ArgumentParser:
        """A subcommand timing arms in interleaved rounds of ``--steps`` agent steps."""
        command = commands.add_parser(name, help=help_text)
        command.add_argument("--params", type=Path, default=Path("params.yaml"))
        command.add_argument("--steps", type=int, default=5000, help="timed agent steps per run (default 5000)")
        command.add_argument("--repeats", type=int, default=3, help="interleaved rounds (default 3)")
        command.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
        command.set_defaults(handler=handler)
        return command

    interleaved("algorithms", "cost of an agent step: DDPG, TD3, SAC, interleaved", algorithms_main)
    updates = interleaved("updates", "cost of an agent step: SB3's update vs the numpy one, interleaved", updates_main)
    updates.add_argument("--stages", nargs="+", choices=list(UPDATE_STAGES), default=list(UPDATE_STAGES))
    drift = commands.add_parser("drift", help="how far the numpy update drifts from SB3's, against SB3 from itself")
    drift.add_argument("--params", type=Path, default=Path("params.yaml"))
    drift.add_argument("--warmup", type=int, default=3000, help="agent steps trained before the pair splits")
    drift.add_argument("--checkpoints", type=int, nargs="+", default=[1, 10, 100, 500, 2000],
                       help="update counts at which to compare (increasing)")
    drift.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    drift.set_defaults(handler=drift_main)
    inference = commands.add_parser("inference", help="microseconds per action: SB3, torch, numpy actor")
    inference.add_argument("--params", type=Path, default=Path("params.yaml"))
    inference.add_argument("--model", type=Path, default=None, help="a trained model.zip (default: untrained)")
    inference.add_argument("--repeats", type=int, default=7)
    inference.add_argument("--calls", type=int, default=2000)
    inference.set_defaults(handler=inference_main)
    relabel = commands.add_parser("relabel", help="hindsight relabelling: an episode at once vs row by row")
    relabel.add_argument("--params", type=Path, default=Path("params.yaml"))
    relabel.add_argument("--model", type=Path, default=None, help="a trained final model.zip (default: untrained)")
    relabel.add_argument("--approach", choices=["control", "direct"], default="direct")
    relabel.add_argument("--episodes", type=int, default=40)
    relabel.add_argument("--repeats", type=int, default=3)
    relabel.set_defaults(handler=relabel_main)
    profile = commands.add_parser("profile", help="cProfile of a stage's agent steps: where a step's time goes")
    profile.add_argument("--params", type=Path, default=Path("params.yaml"))
    profile.add_argument("--stage", choices=list(UPDATE_STAGES), default="moving")
    profile.add_argument("--steps", type=int, default=2000, help="profiled agent steps (default 2000)")
    profile.add_argument("--top", type=int, default=30, help="functions listed by cumulative time (default 30)")
    profile.add_argument("--out", type=Path, default=None, help="write the parts' figures as JSON here")
    profile.set_defaults(handler=profile_main)
    args = parser.parse_args(argv)
    return inputs.run(PROG, lambda: _checked(args).handler(args))


def _checked(args: argparse.Namespace) -> argparse.Namespace:
    """Every argument of the subcommand, before anything trains or is timed."""
    inputs.params(args.params)
    for flag in ("steps", "repeats", "calls", "episodes", "warmup", "top"):
        if hasattr(args, flag):
            inputs.integer(f"--{flag}", getattr(args, flag), 1)
    if hasattr(args, "checkpoints"):
        for value in args.checkpoints:
            inputs.integer("--checkpoints", value, 1)
        if list(args.checkpoints) != sorted(set(args.checkpoints)):
            raise StudyError(f"--checkpoints must increase, got {' '.join(map(str, args.checkpoints))}; "
                                    f"e.g. --checkpoints 1 10 100")
    if hasattr(args, "budget_s"):
        inputs.positive("--budget-s", args.budget_s)
        inputs.positive("--solve-at", args.solve_at, 1.0)
    if getattr(args, "model", None) is not None:
        inputs.model_zip("--model", args.model)
    if getattr(args, "out", None) is not None:
        inputs.output_file("--out", args.out, ".json")
    return args


if __name__ == "__main__":
    raise SystemExit(main())
