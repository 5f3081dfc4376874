"""What a per-situation choice of the follower's strategy could gain: ``python -m study.tools.strategy_oracle``.

The best known planner (``study.scoring.bestknown``) is the one strategy of a
small grid of bang-bang follower strategies (heading mode, planned
acceleration, turn distance) that is fastest over all its tuning routes, and
the bang-bang follower (``study.scoring.bound``) is another; each drives every
situation the same way. A planner that picked the strategy per situation could
be faster than both, and by how much says whether learning that choice (from
where the robot stands, faces and has to go) is worth trying. This tool times
the follower and every strategy of the grid on

* the diagonal from its exact start, in both situations;
* the route benchmark's **tuning** half (``study.scoring.routes``);
* ``--random-targets`` random targets drawn with seeds of its own,

each situation twice, under two perception seeds (``a`` and ``b``), and prints
per group of situations the mean time / lower bound on copy ``b`` of

* the follower and the best single strategy (chosen on ``a`` as the best known
  planner is chosen: every run complete, lowest mean time / bound);
* the per-situation best strategy chosen on ``a``: what a planner that knew
  each situation's fastest strategy could reach, without the luck of picking
  the fastest of many noisy runs;
* the per-situation best on ``b`` itself, which has that luck (an optimistic
  figure);

and on how many situations the choice made on ``a`` beats both the follower and
the best single strategy on ``b``. It reads no held-out route and no evaluation
seed. ``--out`` writes every run's time / bound as JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.entities import Ball, Frame, Robot, Target
from study import atomic
from study.tools import inputs

ORACLE_SEED = 800_000
"""Seeds of this tool's perception and random targets: apart from training (0, 1, ...), solve (500,000), the best
known planner's tuning (700,000) and evaluation (1,000,000)."""
COPIES = ("a", "b")
"""The two perception seeds each situation is run under: the choice is made on ``a``, timed on ``b``."""
GROUPS = ("diagonal", "routes", "random")
DEFAULT_RANDOM_TARGETS = 30
FOLLOWER = "follower"


@dataclass(frozen=True)
class Situation:
    name: str
    group: str
    seed: int
    start: Robot | None = None
    """None for a random target: the environment draws start and target from ``seed``."""
    target: Target | None = None


def situations(env: Any, config: Any, random_targets: int) -> list[Situation]:
    """The diagonal in both situations, the tuning routes, then the random targets, each with its own seed."""
    from study.scoring.evaluate import SITUATIONS, diagonal_target
    from study.scoring.routes import routes
    from study.stage import reachable_targets

    start_x, start_y = env.field.diagonal_start_m
    found = [Situation(f"diagonal/{name}", "diagonal", ORACLE_SEED + index, Robot(0, False, start_x, start_y, theta),
                       diagonal_target(env)) for index, (name, theta) in enumerate(SITUATIONS.items())]
    reachable = reachable_targets(config, config.evaluate.max_episode_steps)
    found += [Situation(route.name, "routes", ORACLE_SEED + 1_000 + index, route.start, route.target)
              for index, route in enumerate(routes("tuning", env.field, reachable))]
    found += [Situation(f"random/{index}", "random", ORACLE_SEED + 2_000 + index) for index in range(random_targets)]
    return found


def time_over_bound(config: Any, env: Any, policy: Any, situation: Situation, copy: int) -> float | None:
    """One run's time / lower bound, or None where it did not complete."""
    from study.scoring.evaluate import perception, run_bound_ms, run_episode

    env.perception = perception(config, situation.seed, copy)
    reset: dict[str, Any] = {"seed": situation.seed}
    if situation.start is not None:
        reset["options"] = {"frame": Frame(0.0, Ball(0.0, 1.5), (situation.start,)), "target": situation.target}
    record, episode = run_episode(env, policy, reset)
    if not record["completed"]:
        return None
    return record["time_ms"] / run_bound_ms(config, env, episode.start, episode.target)


def _mean(values: list[float | None]) -> float | None:
    return None if not values or any(v is None for v in values) else statistics.fmean(values)


def best_single(ratios: dict[str, list[float | None]]) -> str | None:
    """The strategy (not the follower) that completes every situation with the lowest mean, as the best known
    planner's search picks; None if none completes all."""
    complete = {label: _mean(values) for label, values in ratios.items() if label != FOLLOWER}
    complete = {label: mean for label, mean in complete.items() if mean is not None}
    return min(complete, key=complete.__getitem__) if complete else None


def _fastest(ratios: dict[str, list[float | None]], index: int) -> str | None:
    done = {label: values[index] for label, values in ratios.items() if values[index] is not None}
    return min(done, key=done.__getitem__) if done else None


def summary(found: list[Situation], ratios: dict[str, dict[str, list[float | None]]]) -> dict[str, Any]:
    """Per group: the follower, the best single strategy, the choice made on ``a`` and the best on ``b``, on ``b``."""
    on_a, on_b = ratios["a"], ratios["b"]
    single = best_single(on_a)
    chosen = [_fastest(on_a, index) for index in range(len(found))]
    groups: dict[str, Any] = {}
    for group in GROUPS:
        indices = [index for index, situation in enumerate(found) if situation.group == group]
        if not indices:
            continue
        choice = [on_b[chosen[i]][i] if chosen[i] is not None else None for i in indices]
        best_b = [on_b[label][i] for i in indices for label in [_fastest(on_b, i)] if label is not None]
        beats = sum(1 for i, value in zip(indices, choice) if value is not None
                    and all(on_b[other][i] is None or value < on_b[other][i] for other in (FOLLOWER, single)
                            if other is not None))
        groups[group] = {
            "situations": len(indices),
            "follower": _mean([on_b[FOLLOWER][i] for i in indices]),
            "best_single": _mean([on_b[single][i] for i in indices]) if single is not None else None,
            "chosen_on_a": _mean(choice),
            "best_on_b": _mean(best_b) if len(best_b) == len(indices) else None,
            "choice_beats_both": beats,
        }
    return {"best_single": single, "chosen_on_a": dict(zip([s.name for s in found], chosen)), "groups": groups}


def measure(config: Any, random_targets: int, strategies: int | None = None,
            progress: bool = False) -> dict[str, Any]:
    """Every policy on every situation under both copies, and the summary."""
    from study.scoring import bestknown
    from study.scoring.bound import follower_policy
    from study.scoring.evaluate import evaluation_env, planner_stage

    env = evaluation_env(config, planner_stage("direct"), None, "zero", action_repeat=1)
    grid = bestknown.strategies()[:strategies]
    policies = {FOLLOWER: follower_policy(None)} | {s.name: s.policy(env.max_velocity_m_s) for s in grid}
    found = situations(env, config, random_targets)
    ratios: dict[str, dict[str, list[float | None]]] = {copy: {} for copy in COPIES}
    for done, (label, policy) in enumerate(policies.items(), 1):
        for copy_index, copy in enumerate(COPIES):
            ratios[copy][label] = [time_over_bound(config, env, policy, s, copy_index) for s in found]
        if progress:
            print(f"{done}/{len(policies)} {label}", file=sys.stderr, flush=True)
    return {"situations": [s.name for s in found], "policies": list(policies), "ratios": ratios,
            "summary": summary(found, ratios)}


def report_lines(result: dict[str, Any]) -> list[str]:
    summary_ = result["summary"]
    lines = [f"{len(result['policies'])} policies (the follower and {len(result['policies']) - 1} strategies) on "
             f"{len(result['situations'])} situations, twice; best single strategy (on a): {summary_['best_single']}",
             "mean time / lower bound on copy b:",
             "group      n   follower  best single  chosen on a  best on b  choice beats both"]

    def cell(value: float | None) -> str:
        return "   -   " if value is None else f"{value:7.3f}"

    for group, row in summary_["groups"].items():
        lines.append(f"{group:9s} {row['situations']:3d}   {cell(row['follower'])}    {cell(row['best_single'])}"
                     f"      {cell(row['chosen_on_a'])}    {cell(row['best_on_b'])}   "
                     f"{row['choice_beats_both']} of {row['situations']}")
    return lines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m study.tools.strategy_oracle", description=__doc__.split("\n\n")[0])
    parser.add_argument("--random-targets", type=int, default=DEFAULT_RANDOM_TARGETS,
                        help=f"random tuning targets beside the diagonal and the tuning routes ({DEFAULT_RANDOM_TARGETS})")
    parser.add_argument("--strategies", type=int, default=None,
                        help="time only the first N strategies of the best known planner's grid (default: all)")
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    parser.add_argument("--profile", default=None, help="the params profile (default: params.yaml's own)")
    parser.add_argument("--out", type=Path, default=None, help="write every run's time / bound and the summary here")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    prog = "python -m study.tools.strategy_oracle"

    def body() -> int:
        inputs.integer("--random-targets", args.random_targets, 0)
        if args.strategies is not None:
            inputs.integer("--strategies", args.strategies, 1)
        if args.out is not None:
            inputs.output_file("--out", args.out, ".json")
        _, config = inputs.params(args.params, args.profile)
        result = measure(config, args.random_targets, args.strategies, progress=True)
        print("\n".join(report_lines(result)))
        if args.out is not None:
            atomic.write_text(args.out, json.dumps({"argv": sys.argv[1:] if argv is None else argv, **result},
                                                   indent=1) + "\n")
        return 0

    return inputs.run(prog, body)


if __name__ == "__main__":
    sys.exit(main())
