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

# first: study.tools (through checkpoint_routes) pins the CPU code path as in every study process
from checkpoint_routes import stage_config, stage_of, tuning_random_diagonal  # results/bench, beside this script

import numpy as np
import torch

from study.policy.algorithms import load_model

MODES = ("plain", "gated")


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
    stage = stage_of(run_dir)
    counts = {"pi": 0, "zero": 0}
    policy = acting(load_model(str(Path(run_dir) / "model.zip")), mode == "gated", counts)
    row = tuning_random_diagonal(stage_config(stage.approach), stage, policy)
    return {"run": Path(run_dir).name, "mode": mode, "routes": row["tuning_routes_x_bound"],
            "success": row["tuning_routes_success"], "kinds": row["tuning_x_bound_by_kind"],
            "random": row["random_x_bound"], "random_success": row["random_success"], "diag": row["diagonal_mean_ms"],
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
