"""Offline: trained control stages' kept policies, plain and gated by their own critic against action 0.

    .venv/bin/python results/bench/critic_gate.py OUT.json RUN_DIR [RUN_DIR ...]   # e.g. results/runs/final-control-zero-0

At every decision the gated policy asks the model's critic (the minimum over its Q heads) whether action 0 (the
control approach's no-RL control: the off-field controller handed the target itself) is worth more than the actor's
action, and takes the better one: a one-step policy improvement over the pair {actor, no RL}. Both policies are
scored on the route benchmark's tuning half (by kind), the 30 random targets and the diagonal, through the
evaluation's perception, on the default profile of this checkout's params.yaml, two runs at a time. OUT.json keeps
one row per run and mode, with how often each action was taken.
"""

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import study.tools  # noqa: F401  first: pins the CPU code path as in every study process

import numpy as np
import torch
import yaml

from study.config import resolve
from study.policy.algorithms import load_model
from study.report.route_table import time_over_bound
from study.scoring.evaluate import diagonal_runs, evaluation_env, random_target_runs, route_runs
from study.stage import Stage

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
MODES = ("plain", "gated")


def mean_x_bound(runs):
    ratios = [r for r in map(time_over_bound, runs) if r is not None]
    return round(float(np.mean(ratios)), 4) if ratios else None


def acting(model, gated: bool, counts: dict[str, int]):
    """The model's deterministic actor as an evaluation policy; ``gated``: action 0 wherever its critic (the lowest
    of its Q heads) values it above the actor's action. ``counts`` tallies the actions taken ("pi", "zero")."""
    policy = model.policy
    zero = torch.as_tensor(policy.scale_action(np.zeros(model.action_space.shape, np.float32))).float()[None]

    def act(observation, env):
        with torch.no_grad():
            obs = torch.as_tensor(np.asarray(observation, np.float32))[None]
            action = policy.actor(obs)
            if gated:
                q_actor = torch.min(torch.cat(policy.critic(obs, action), 1)).item()
                q_zero = torch.min(torch.cat(policy.critic(obs, zero), 1)).item()
                taken = "zero" if q_zero > q_actor else "pi"
                counts[taken] += 1
                if taken == "zero":
                    action = zero
        return policy.unscale_action(action.numpy()[0]).astype(np.float32)

    return act


def score(job):
    run_dir, mode = job
    keys = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())["stage"]
    stage = Stage(keys["variant"], keys["approach"], "zero", int(keys["seed"]))
    config = resolve(yaml.safe_load(PARAMS.read_text()), "default").for_stage("zero", stage.approach)
    counts = {"pi": 0, "zero": 0}
    policy = acting(load_model(str(Path(run_dir) / "model.zip")), mode == "gated", counts)
    env = evaluation_env(config, stage, stage.variant, "zero", None)  # every run resets it with its own seed
    tuning = route_runs(config, env, policy, half="tuning")
    kinds = {}
    for run in tuning["runs"]:
        kinds.setdefault(run["kind"], []).append(run)
    random = random_target_runs(config, env, policy)
    diagonal = {situation: round(float(np.mean([r["time_ms"] for r in runs if r["completed"]])), 1)
                for situation, runs in diagonal_runs(config, env, policy).items()}
    return {"run": Path(run_dir).name, "mode": mode, "routes": mean_x_bound(tuning["runs"]),
            "success": tuning["success_rate"], "kinds": {kind: mean_x_bound(runs) for kind, runs in kinds.items()},
            "random": mean_x_bound(random["runs"]), "random_success": random["success_rate"], "diag": diagonal,
            "stats": counts}


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out, run_dirs = Path(argv[0]), argv[1:]
    rows = []
    with ProcessPoolExecutor(2) as pool:
        for row in pool.map(score, [(d, mode) for d in run_dirs for mode in MODES]):
            print(json.dumps(row), flush=True)
            rows.append(row)
    out.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
