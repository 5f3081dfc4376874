"""``study bestknown``: the best simple planner a small search finds, to bracket the optimum from above.

The lower bound (``study.scoring.bound``) says no planner can be faster; this stage
says how fast a planner that exists already is. It searches a small grid of
bang-bang follower strategies (``sim.follow``, direct approach, 40 Hz, the
evaluation's perception):

* heading: hold the target angle (``target``), or face along the line to the
  target, front first (``travel_front``) or with the nearer end
  (``travel_either``), turning to the target angle within a searched
  ``TURN_DISTANCES_M`` of it;
* the acceleration the trajectory is planned with, ``PLAN_ACCELERATIONS_M_S2``
  (2.35 m/s^2 is the diagonal's at heading 0, 3.45 straight ahead).

The search runs on tuning routes that the evaluation does not use: the
diagonal from its exact start (no jitter) in both situations, and
``TUNING_RANDOM_ROUTES`` random starts and targets with seeds from
``TUNING_SEED`` (apart from training, periodic evaluation and evaluation
seeds), each with its own perception seed. The best strategy is the one that
completes every tuning route with the lowest mean time over bound; the stage
then evaluates it on the study's diagonal runs and random targets like every
other planner, and eval.json carries the whole search (every strategy's
completions and mean ratio).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sim.bangbang import BangBangLimits
from sim.entities import Ball, Frame, Robot
from sim.follow import FollowGains
from study.scoring.bound import follower_policy
from study.config import StudyConfig
from study.scoring.evaluate import (
    SITUATIONS,
    run_bound_ms,
    planner_stage,
    diagonal_target,
    evaluate_policy,
    evaluation_env,
    perception,
    run_episode,
)

PLAN_ACCELERATIONS_M_S2 = (2.35, 2.7, 3.0, 3.2, 3.45)
"""Planned accelerations searched: from the diagonal's at heading 0 to straight ahead's."""
TURN_DISTANCES_M = (0.15, 0.3, 0.5, 0.8, 1.2)
"""Distances from the target at which a travel-facing strategy turns to the target angle."""
TUNING_SEED = 700_000
"""Seeds of the tuning routes: apart from training (0, 1, ...), solve (500,000) and evaluate (1,000,000)."""
TUNING_RANDOM_ROUTES = 8
"""Random tuning routes beside the two exact diagonal runs."""


@dataclass(frozen=True)
class Strategy:
    """One follower strategy of the search."""

    heading: str
    plan_acceleration_m_s2: float
    turn_distance_m: float = 0.0

    @property
    def name(self) -> str:
        turn = f", turn at {self.turn_distance_m:.2f} m" if self.heading != "target" else ""
        return f"{self.heading}, plan {self.plan_acceleration_m_s2:.2f} m/s^2{turn}"

    def policy(self, max_velocity_m_s: float):
        gains = FollowGains(heading=self.heading, turn_distance_m=self.turn_distance_m)
        return follower_policy(BangBangLimits(self.plan_acceleration_m_s2, max_velocity_m_s), gains)


def strategies() -> list[Strategy]:
    """The search grid: holding the target angle at each acceleration, and each travel heading and turn distance."""
    grid = [Strategy("target", a) for a in PLAN_ACCELERATIONS_M_S2]
    for heading, a, turn in itertools.product(("travel_front", "travel_either"), PLAN_ACCELERATIONS_M_S2,
                                               TURN_DISTANCES_M):
        grid.append(Strategy(heading, a, turn))
    return grid


def tuning_runs(config: StudyConfig, strategy: Strategy, n_random: int = TUNING_RANDOM_ROUTES) -> list[dict[str, Any]]:
    """The strategy on the tuning routes: each run's completion, time and bound."""
    stage = planner_stage("direct")
    env = evaluation_env(config, stage, None, "zero", action_repeat=1)
    policy = strategy.policy(env.max_velocity_m_s)
    runs = []
    start_x, start_y = env.field.diagonal_start_m
    target = diagonal_target(env)
    for index, (situation, theta) in enumerate(SITUATIONS.items()):
        start = Robot(0, False, start_x, start_y, theta)
        env.perception = perception(config, TUNING_SEED, index)
        record, _ = run_episode(env, policy, {"options": {"frame": Frame(0.0, Ball(0.0, 1.5), (start,)),
                                                          "target": target}})
        runs.append({"route": f"diagonal/{situation}", **record, "bound_ms": run_bound_ms(config, env, start, target)})
    for index in range(n_random):
        seed = TUNING_SEED + 100 + index
        env.perception = perception(config, seed)
        record, episode = run_episode(env, policy, {"seed": seed})
        runs.append({"route": f"random/{index}", **record, "bound_ms": run_bound_ms(config, env, episode.start, episode.target)})
    return runs


def search(config: StudyConfig, grid: list[Strategy] | None = None,
           n_random: int = TUNING_RANDOM_ROUTES) -> tuple[Strategy, list[dict[str, Any]]]:
    """Every strategy of ``grid`` on the tuning routes; the best one and the table of all."""
    table = []
    for strategy in grid if grid is not None else strategies():
        runs = tuning_runs(config, strategy, n_random)
        done = [r for r in runs if r["completed"]]
        ratio = sum(r["time_ms"] / r["bound_ms"] for r in done) / len(done) if done else None
        table.append({"strategy": asdict(strategy), "name": strategy.name, "completed": len(done), "routes": len(runs),
                      "mean_ratio_to_bound": None if ratio is None else round(ratio, 5), "runs": runs})
    complete = [row for row in table if row["completed"] == row["routes"]]
    if not complete:
        raise RuntimeError("no follower strategy completed every tuning route; the search grid needs a look")
    best = min(complete, key=lambda row: row["mean_ratio_to_bound"])
    return Strategy(**best["strategy"]), table


def evaluate_bestknown(config: StudyConfig, out_dir: Path) -> dict[str, Any]:
    """``study bestknown``: search, then evaluate the best strategy on the study's runs."""
    best, table = search(config)
    label = {"variant": None, "approach": "direct", "target_velocity": "zero", "seed": None,
             "name": "bestknown", "policy": "bestknown", "strategy": best.name}
    policy = best.policy(config.env.max_velocity_m_s)
    extra = {"search": {"best": asdict(best), "strategies": [{k: v for k, v in row.items() if k != "runs"}
                                                             for row in table]}}
    return evaluate_policy(config, planner_stage("direct"), policy, out_dir, label, "bestknown",
                           action_repeat=1, extra=extra)
