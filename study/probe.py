"""Training A/B probes for choosing a default profile: ``python -m study.probe``.

Not a DVC stage and imported by none (so it is in no stage's deps): a tool for
the evidence the project asks for before a training choice goes into the
default profile, at least two seeds per arm, every arm in one go on the same
machine. Each arm is the default profile with overrides (any dotted params key,
validated as params.yaml is, plus ``algorithm`` = ``ddpg`` or ``td3``, SB3's
classes with the project's numpy ``predict``); each (arm, approach, seed)
trains one stage without early stopping, with the periodic evaluation of
``study/solve.py`` every ``train.eval_every`` steps, and then the study's own
evaluation (``study.evaluate``: 20 diagonal runs and 30 random targets
through the evaluation's perception, the common criterion, each run's lower
bound) scores three policies of the run:

* ``best``: the first evaluation with the best success, what ``model.zip``
  keeps today;
* ``fastest``: among the evaluations with the best success, the one with the
  lowest mean time to the fixed targets;
* ``last``: the policy at the end of training.

Prints one row per run and writes them with ``--out`` (JSON). Runs go
``--jobs`` at a time, one torch thread each; wall times are shared-machine
figures. TD3 uses SB3's defaults for its own parameters (policy delay 2, target
noise 0.2 clipped at 0.5).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from gymnasium import spaces
from stable_baselines3 import TD3

from study import atomic
from study.actor import NumpyActor
from study.config import resolve
from study.ddpg import FastPredictDDPG
from study.evaluate import diagonal_runs, evaluation_env, random_target_runs
from study.solve import PeriodicEvaluation
from study.train import Stage, build_model, make_env, seed_everything


class FastPredictTD3(TD3):
    """SB3's TD3 with the numpy ``predict`` of ``study.ddpg`` (the same actor layout)."""

    _numpy_actor: NumpyActor | None = None
    _numpy_actor_key: tuple[int, ...] = ()
    _live_actor = FastPredictDDPG._live_actor

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        space = self.observation_space
        if not (isinstance(observation, np.ndarray) and isinstance(space, spaces.Box)
                and observation.shape[-len(space.shape):] == space.shape and self.device.type == "cpu"):
            return TD3.predict(self, observation, state, episode_start, deterministic)
        return self._live_actor()(observation), state


ALGORITHMS = {"ddpg": FastPredictDDPG, "td3": FastPredictTD3}


class EveryEvaluation(PeriodicEvaluation):
    """The periodic evaluation, keeping every evaluated policy's parameters (64-64 nets are small)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.states: list[dict] = []

    def evaluate(self) -> bool:
        keep_going = super().evaluate()
        self.states.append({k: v.detach().clone() for k, v in self.model.policy.state_dict().items()})
        return keep_going


def parse_arm(text: str) -> tuple[str, dict[str, Any]]:
    """``name`` or ``name:key=value;key=value`` (values read as YAML), e.g. ``td3:algorithm=td3;env.action_repeat=8``."""
    name, _, body = text.partition(":")
    overrides = {}
    for item in filter(None, body.split(";")):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--arm {text!r}: {item!r} is not key=value")
        overrides[key.strip()] = yaml.safe_load(value)
    return name, overrides


def arm_config(raw: dict[str, Any], overrides: dict[str, Any]):
    """The default profile with the arm's overrides, validated; and the algorithm's name."""
    raw = json.loads(json.dumps(raw))  # a deep copy
    algorithm = overrides.pop("algorithm", "ddpg")
    if algorithm not in ALGORITHMS:
        raise SystemExit(f"unknown algorithm {algorithm!r}; valid: {', '.join(ALGORITHMS)}")
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if section not in raw or not name:
            raise SystemExit(f"unknown params key {key!r}; use section.key, e.g. train.gamma")
        raw[section][name] = value
    return resolve(raw, "default"), algorithm


def _selected(records, states, rule: str) -> int:
    best = max(r.success_rate for r in records)
    candidates = [i for i, r in enumerate(records) if r.success_rate == best]
    if rule == "best":
        return candidates[0]
    return min(candidates, key=lambda i: records[i].mean_time_ms if records[i].mean_time_ms is not None else np.inf)


def _score(config, stage: Stage, actor: NumpyActor) -> dict[str, Any]:
    def policy(observation, env):
        return actor(observation)

    diagonal = diagonal_runs(config, evaluation_env(config, stage, stage.variant, "zero", None), policy)
    random = random_target_runs(config, evaluation_env(config, stage, stage.variant, stage.target_velocity, None), policy)
    row = {"random_success": random["success_rate"], "random_own_success": random["own_success_rate"],
           "random_mean_ms": random["mean_time_ms"]}
    for situation, runs in diagonal.items():
        done = [r["time_ms"] for r in runs if r["completed"]]
        row[f"{situation}_complete"] = f"{len(done)}/{len(runs)}"
        row[f"{situation}_mean_ms"] = round(float(np.mean(done)), 1) if done else None
    return row


def probe_run(job: tuple[str, dict[str, Any], dict[str, Any], str, str, int]) -> dict[str, Any]:
    """One (arm, variant, approach, seed): train without stopping, then score best, fastest and last."""
    arm, raw, overrides, variant, approach, seed = job
    config, algorithm = arm_config(raw, dict(overrides))
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, stop_at_success=None))
    stage = Stage(variant, approach, "zero", seed)
    seed_everything(seed, config.train.torch_threads)
    env = make_env(config, stage)
    model = build_model(config, env, seed, ALGORITHMS[algorithm])
    evaluations = EveryEvaluation(make_env(config, stage), config.train.eval_every, config.train.eval_targets)
    began = time.perf_counter()
    model.learn(total_timesteps=config.train.total_timesteps, callback=evaluations)
    wall_s = time.perf_counter() - began
    if evaluations.records[-1].timestep != model.num_timesteps:
        evaluations.evaluate()
    records = evaluations.records
    row: dict[str, Any] = {"arm": arm, "algorithm": algorithm, "variant": variant, "approach": approach, "seed": seed,
                           "steps": model.num_timesteps, "wall_s": round(wall_s, 1),
                           "best_eval_success": max(r.success_rate for r in records),
                           "first_eval_at_95": next((r.timestep for r in records if r.success_rate >= 0.95), None),
                           "last3_eval_success": round(float(np.mean([r.success_rate for r in records[-3:]])), 3)}
    for rule in ("best", "fastest", "last"):
        index = len(records) - 1 if rule == "last" else _selected(records, evaluations.states, rule)
        model.policy.load_state_dict(evaluations.states[index])
        scored = _score(config, stage, NumpyActor.from_model(model))
        row[rule] = {"timestep": records[index].timestep, "eval_mean_ms": records[index].mean_time_ms, **scored}
    return row


def _line(row: dict[str, Any]) -> str:
    parts = [f"{row['arm']:<12} {row['variant']}-{row['approach']}-{row['seed']} {row['wall_s']:>6.0f} s "
             f"best eval {row['best_eval_success']:.2f} (95 % at {row['first_eval_at_95']}), last 3 {row['last3_eval_success']:.2f}"]
    for rule in ("best", "fastest", "last"):
        r = row[rule]
        parts.append(f"  {rule:<8} @{r['timestep']:>6}: random {r['random_success']:.2f} (own {r['random_own_success']:.2f}), "
                     f"diagonal {r['right_angle_complete']} {r['right_angle_mean_ms']} / "
                     f"{r['opposite_angle_complete']} {r['opposite_angle_mean_ms']} ms")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study.probe", description=__doc__.splitlines()[0])
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    parser.add_argument("--arm", action="append", required=True, help="name[:key=value;...], repeatable")
    parser.add_argument("--variant", nargs="+", default=["final"])
    parser.add_argument("--approach", nargs="+", default=["control", "direct"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="write every row as JSON")
    args = parser.parse_args(argv)
    raw = yaml.safe_load(args.params.read_text())
    arms = [parse_arm(text) for text in args.arm]
    for _, overrides in arms:  # fail on a bad arm before anything trains
        arm_config(raw, dict(overrides))
    jobs = [(name, raw, overrides, variant, approach, seed) for name, overrides in arms
            for variant in args.variant for approach in args.approach for seed in args.seeds]
    rows = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(probe_run, jobs):
            print(_line(row), flush=True)
            rows.append(row)
    if args.out is not None:
        atomic.write_text(args.out, json.dumps({"argv": sys.argv[1:] if argv is None else argv, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
