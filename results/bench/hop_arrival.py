"""When a planner meets each part of the common criterion on the tuning half's short hops with a half turn.

For each trained run directory given, and for no RL on the same runs, every ``hop_half_turn`` route of the
route benchmark's *tuning* half (``study.scoring.routes``; the held-out half is never read) is driven twice
under the evaluation's perception (seeds 7,000,000 and 7,000,001), and the first tick from which the robot
stays within the evaluation's distance, angle and speed tolerances to the end is printed per criterion,
with the completion time and the run's lower bound (all ms). Run from the repository root::

    .venv/bin/python results/bench/hop_arrival.py /path/to/results/runs/final-control-zero-0 [...]

A model needs the stage's ``model.zip`` (DVC's cache or a fresh study's ``results/runs``). No stage reads this file.
"""
import math
import statistics
import sys
from pathlib import Path

from study import dispatch

dispatch.impose()  # before numpy: the pinned CPU code path

from sim.entities import Ball, Frame
from study.config import load
from study.scoring.evaluate import evaluation_env, no_rl_policy, perception, planner_stage, run_bound_ms
from study.scoring.learned import model_policy
from study.scoring.routes import routes
from study.stage import Stage, reachable_targets

SEEDS = (7_000_000, 7_000_001)
CRITERIA = ("position", "angle", "speed")


def held_from(flags: list[bool]) -> int | None:
    """The first index from which every flag is true to the end (None if the last is false)."""
    start = None
    for index, flag in enumerate(flags):
        if not flag:
            start = None
        elif start is None:
            start = index
    return start


def arrival(config, env, policy, route, seed) -> dict[str, float | None]:
    env.perception = perception(config, seed)
    observation, _ = env.reset(seed=seed, options={"frame": Frame(0.0, Ball(0.0, 0.0), (route.start,)),
                                                   "target": route.target})
    tolerances, target = config.evaluation_tolerances(), route.target
    times, within = [], {name: [] for name in CRITERIA}
    while True:
        observation, _, terminated, truncated, info = env.step(policy(observation, env))
        robot = env.frame.blue[0]
        times.append(env.frame.time_s * 1000.0)
        within["position"].append(math.hypot(robot.x - target.x, robot.y - target.y) <= tolerances.distance_m)
        within["angle"].append(abs(math.remainder(robot.theta - target.theta, 2 * math.pi)) <= tolerances.angle_rad)
        within["speed"].append(math.hypot(robot.v_x - target.v_x, robot.v_y - target.v_y) <= tolerances.speed_m_s)
        if terminated or truncated:
            break
    out = {name: (None if (i := held_from(flags)) is None else times[i]) for name, flags in within.items()}
    out["done"] = info["elapsed_ms"] if terminated else None
    out["bound"] = run_bound_ms(config, env, route.start, route.target)
    return out


def mean(values) -> str:
    values = [v for v in values if v is not None]
    return f"{statistics.fmean(values):.0f}" if values else "-"


def main(run_dirs: list[Path]) -> None:
    config = load("params.yaml")
    no_rl_env = evaluation_env(config, planner_stage("control"), None, "zero", 1, "field")
    hops = [r for r in routes("tuning", no_rl_env.field, reachable_targets(config, config.evaluate.max_episode_steps))
            if r.kind == "hop_half_turn"]
    planners = [("no RL", no_rl_env, no_rl_policy)]
    for run_dir in run_dirs:
        variant, approach, velocity, seed = run_dir.name.rsplit("-", 3)
        env = evaluation_env(config, Stage(variant, approach, velocity, int(seed)), variant, "zero", None)
        planners.append((run_dir.name, env, model_policy(run_dir / "model.zip", env)[0]))
    print("| planner | route | position ms | angle ms | speed ms | done ms | bound ms |")
    print("|---|---|---|---|---|---|---|")
    for name, env, policy in planners:
        rows = []
        for route in hops:
            runs = [arrival(config, env, policy, route, seed) for seed in SEEDS]
            rows.extend(runs)
            print(f"| {name} | {route.name} | " + " | ".join(mean(r[k] for r in runs) for k in
                                                         (*CRITERIA, "done", "bound")) + " |")
        print(f"| {name} | mean | " + " | ".join(mean(r[k] for r in rows) for k in (*CRITERIA, "done", "bound")) + " |")


if __name__ == "__main__":
    main([Path(arg) for arg in sys.argv[1:]])
