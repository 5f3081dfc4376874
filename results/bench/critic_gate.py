"""Offline: trained control stages' kept policies, plain and gated by their own critic against action 0.

    .venv/bin/python results/bench/critic_gate.py OUT.json RUN_DIR [RUN_DIR ...]   # e.g. results/runs/final-control-zero-0

At every decision the gated policy asks the model's critic (the minimum over its Q heads) whether action 0 (the
control approach's no-RL control: the off-field controller handed the target itself) is worth more than the actor's
action, and takes the better one: a one-step policy improvement over the pair {actor, no RL}. Both policies are
scored on the route benchmark's tuning half (by kind), the 30 random targets and the diagonal, through the
evaluation's perception, on the default profile of this checkout's params.yaml, two runs at a time. OUT.json keeps
one row per run and mode, with how often each action was taken.
"""
import functools, json, sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
import study.tools  # noqa: F401  first: pins the CPU code path as in every study process
import numpy as np, torch, yaml
from study.config import resolve
from study.policy.algorithms import load_model
from study.report.route_table import time_over_bound
from study.scoring.evaluate import diagonal_runs, evaluation_env, random_target_runs, route_runs
from study.stage import Stage
PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"

def mean_x(runs):
    r = [x for x in map(time_over_bound, runs) if x is not None]
    return round(float(np.mean(r)), 4) if r else None

def score(job):
    run_dir, mode = job
    keys = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())["stage"]
    stage = Stage(keys["variant"], keys["approach"], "zero", int(keys["seed"]))
    config = resolve(yaml.safe_load(PARAMS.read_text()), "default").for_stage("zero", stage.approach)
    model = load_model(str(Path(run_dir) / "model.zip"))
    pol = model.policy
    zero_scaled = torch.as_tensor(pol.scale_action(np.zeros(model.action_space.shape, np.float32)))[None]
    stats = {"pi": 0, "zero": 0}
    def policy(obs, env):
        with torch.no_grad():
            o = torch.as_tensor(np.asarray(obs, np.float32))[None]
            a = pol.actor(o)
            if mode == "gated":
                qa = torch.min(torch.cat(pol.critic(o, a), 1)).item()
                q0 = torch.min(torch.cat(pol.critic(o, zero_scaled.float()), 1)).item()
                if q0 > qa:
                    a = zero_scaled.float(); stats["zero"] += 1
                else:
                    stats["pi"] += 1
        return pol.unscale_action(a.numpy()[0]).astype(np.float32)
    env = evaluation_env(config, stage, stage.variant, "zero", None)
    tuning = route_runs(config, env, policy, half="tuning")
    kinds = {}
    for run in tuning["runs"]:
        kinds.setdefault(run["kind"], []).append(run)
    random = random_target_runs(config, env, policy)
    diag = {s: round(float(np.mean([r["time_ms"] for r in runs if r["completed"]])), 1) for s, runs in diagonal_runs(config, env, policy).items()}
    return {"run": Path(run_dir).name, "mode": mode, "routes": mean_x(tuning["runs"]), "success": tuning["success_rate"],
            "kinds": {k: mean_x(v) for k, v in kinds.items()}, "random": mean_x(random["runs"]), "random_success": random["success_rate"], "diag": diag, "stats": stats}

if __name__ == "__main__":
    out = Path(sys.argv[1]); dirs = sys.argv[2:]
    jobs = [(d, m) for d in dirs for m in ("plain", "gated")]
    rows = []
    with ProcessPoolExecutor(2) as pool:
        for row in pool.map(score, jobs):
            print(json.dumps(row), flush=True); rows.append(row)
    out.write_text(json.dumps(rows, indent=1))
