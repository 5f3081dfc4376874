"""Every checkpoint of trained stages at rest scored on the route benchmark's tuning half, the random targets and
the diagonal (offline: no training). Asks whether another checkpoint than ``model.zip`` would meet a goal, i.e.
whether a gap is the model selection's or the learning's.

    .venv/bin/python results/bench/checkpoint_routes.py OUT.json RUN_DIR [RUN_DIR ...]   # e.g. results/runs/final-control-zero-0
    ONLY_KEPT=1 ... # model.zip only

Each RUN_DIR is a trained stage's directory (config.yaml, model.zip, checkpoints/model_<steps>_steps.zip), scored
on the default profile of this checkout's params.yaml through the evaluation's perception (study.scoring.evaluate),
two models at a time. Prints one line per model; OUT.json keeps the rows.
"""

import functools
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from study.tools.checkpoint_passes import models as checkpoints_then_kept  # first: study.tools pins the CPU code path

import numpy as np
import yaml

from study.config import resolve
from study.policy.actor import NumpyActor
from study.policy.algorithms import load_model
from study.report.route_table import time_over_bound
from study.scoring.evaluate import diagonal_runs, evaluation_env, random_target_runs, route_runs
from study.stage import Stage

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


def mean_x_bound(runs):
    ratios = [r for r in map(time_over_bound, runs) if r is not None]
    return round(float(np.mean(ratios)), 4) if ratios else None


@functools.cache
def stage_config(approach: str):
    """The default profile as a stage of ``approach`` at rest reads it, once per process."""
    return resolve(yaml.safe_load(PARAMS.read_text()), "default").for_stage("zero", approach)


def stage_of(run_dir) -> Stage:
    """The trained stage a run directory holds, from its config.yaml (at rest)."""
    keys = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())["stage"]
    return Stage(keys["variant"], keys["approach"], "zero", int(keys["seed"]))


def tuning_random_diagonal(config, stage: Stage, policy) -> dict:
    """``policy`` timed on the route benchmark's tuning half (by kind), the random targets and the diagonal, through
    the evaluation's perception: the figures of one row."""
    env = evaluation_env(config, stage, stage.variant, "zero", None)  # every run resets it with its own seed
    tuning = route_runs(config, env, policy, half="tuning")
    kinds = {}
    for run in tuning["runs"]:
        kinds.setdefault(run["kind"], []).append(run)
    random = random_target_runs(config, env, policy)
    diagonal = {situation: [r["time_ms"] for r in runs if r["completed"]]
                for situation, runs in diagonal_runs(config, env, policy).items()}
    return {"tuning_routes_x_bound": mean_x_bound(tuning["runs"]), "tuning_routes_success": tuning["success_rate"],
            "tuning_x_bound_by_kind": {kind: mean_x_bound(runs) for kind, runs in kinds.items()},
            "random_x_bound": mean_x_bound(random["runs"]), "random_success": random["success_rate"],
            "diagonal_mean_ms": {s: round(float(np.mean(t)), 1) if t else None for s, t in diagonal.items()},
            "diagonal_complete": {s: len(t) for s, t in diagonal.items()}}


def score(job):
    run_dir, path = job
    stage = stage_of(run_dir)
    actor = NumpyActor.from_model(load_model(path))

    def policy(observation, env):
        return actor(observation)

    return {"run": Path(run_dir).name, "model": Path(path).name,
            **tuning_random_diagonal(stage_config(stage.approach), stage, policy)}


def models(run_dir: Path) -> list[Path]:
    """The run's checkpoints in step order, then model.zip (study.tools.checkpoint_passes'); model.zip alone with
    ONLY_KEPT."""
    found = checkpoints_then_kept(run_dir)
    return found[-1:] if os.environ.get("ONLY_KEPT") else found


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out, run_dirs = Path(argv[0]), [Path(d) for d in argv[1:]]
    jobs = [(str(d), str(p)) for d in run_dirs for p in models(d)]
    rows = []
    with ProcessPoolExecutor(2) as pool:
        for row in pool.map(score, jobs):
            kinds = row["tuning_x_bound_by_kind"]
            print(row["run"], row["model"], "routes", row["tuning_routes_x_bound"], "hops", kinds.get("hop_half_turn"),
                  "near_wall", kinds.get("near_wall"), "random", row["random_x_bound"], "diagonal",
                  row["diagonal_mean_ms"], flush=True)
            rows.append(row)
    out.write_text(json.dumps({"argv": argv, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
