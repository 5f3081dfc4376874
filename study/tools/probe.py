"""Training A/B probes for choosing a default profile: ``python -m study.tools.probe``.

Not a DVC stage and imported by none (so it is in no stage's deps): a tool for
the evidence the project asks for before a training choice goes into the
default profile, at least two seeds per arm, every arm in one go on the same
machine. Each arm is the default profile with overrides (any dotted params key,
``section.key`` or deeper, e.g. ``reward.weights.final.k_velocity=12``,
validated as params.yaml is; ``algorithm=td3`` is short for
``train.algorithm=td3``); each (arm, approach, seed)
trains one stage without early stopping, with the periodic evaluation of
``study/learn/solve.py`` every ``train.eval_every`` steps, and then the study's own
evaluation (``study.scoring.evaluate``: 20 diagonal runs and 30 random targets
through the evaluation's perception, the common criterion, each run's lower
bound) scores three policies of the run:

* ``best``: the first evaluation with the best success, what ``model.zip``
  kept before issue 13;
* ``fastest``: among the evaluations with the best success, the one with the
  lowest mean time to the fixed targets: what ``model.zip`` keeps now
  (``study.learn.solve.selection_key``);
* ``last``: the policy at the end of training.

Prints one row per run and writes them with ``--out`` (JSON). ``--copy-plan``
trains nothing: it scores, on the same runs, a direct planner that returns
its observation's plan features (``moving.plan_observation``), the follower's
command held for the action's ticks, to set the learned planners beside it; ``--follower`` scores
the residual approach's action 0 (the bang-bang follower) and ``--bestknown`` the best known
planner (its strategy searched as ``study bestknown`` searches it), the two hand-made planners a
learned one must beat, on the same runs and the same tuning routes; ``--no-rl`` the thesis's no-RL
control, which the thesis's two approaches must beat. Runs go
``--jobs`` at a time, one torch thread each; wall times are shared-machine
figures. TD3 and SAC use SB3's defaults for their own parameters (TD3: policy
delay 2, target noise 0.2 clipped at 0.5; SAC: automatic entropy coefficient).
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
from stable_baselines3.common.callbacks import CallbackList

from study import atomic
from study.errors import DamagedInputError, StudyError
from study.tools import inputs
from study.policy.actor import NumpyActor
from study.config import StudyConfig, resolve
from study.report.route_table import time_over_bound
from study.scoring.evaluate import diagonal_runs, evaluation_env, pass_target_runs, random_target_runs, route_runs
from study.learn.solve import PeriodicEvaluation, selection_key
from sim.env import PLAN_SIZE
from study.learn.train import build_model, episode_env, hindsight_goals, seed_everything
from study.stage import Stage, make_env


PROBE_PASS_SEED_OFFSET = 500_000
"""The probe's pass-like runs use ``evaluate.seed + PROBE_PASS_SEED_OFFSET`` as their seed: routes apart
from Table 4's (which use ``evaluate.seed``), so a choice made on them is judged on routes it was not tuned on."""
PROBE_PASS_RUNS = 20
"""Pass-like runs per scored policy of a moving-target probe (Table 4 has ``evaluate.pass_runs``)."""
WITHIN_X_PLAN = 1.15
"""Table 4's goal: a pass-like run within 1.15x of its bang-bang plan."""


def pass_ratios(config: StudyConfig, stage: Stage, policy, seed_offset: int, runs: int) -> tuple[int, list[float]]:
    """``runs`` pass-like runs drawn from ``evaluate.seed + seed_offset``: how many, and each complete one's time
    over its bang-bang plan."""
    drawn = dataclasses.replace(config, evaluate=dataclasses.replace(
        config.evaluate, seed=config.evaluate.seed + seed_offset, pass_runs=runs))
    passes = pass_target_runs(drawn, evaluation_env(drawn, stage, stage.variant, "random", None), policy)
    return passes["n"], [r["time_ms"] / r["plan_ms"] for r in passes["runs"] if r["completed"]]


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
    """``name`` or ``name:key=value;key=value`` (values read as YAML), e.g. ``td3:algorithm=td3;env.action_repeat=8``;
    a key may go deeper than its section, e.g. ``reward.weights.final.k_velocity=12``."""
    name, _, body = text.partition(":")
    if not name.strip():
        raise StudyError(f"--arm {text!r} has no name; write name[:key=value;...], e.g. td3:algorithm=td3")
    overrides = {}
    for item in filter(None, body.split(";")):
        key, sep, value = item.partition("=")
        if not sep:
            raise StudyError(f"--arm {text!r}: {item!r} is not key=value; write e.g. train.gamma=0.9")
        try:
            overrides[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise StudyError(f"--arm {text!r}: the value of {key.strip()!r} ({value!r}) is not a YAML value; "
                             f"quote it or write e.g. [64, 64]") from None
    return name, overrides


def arm_config(raw: dict[str, Any], overrides: dict[str, Any]):
    """The default profile with the arm's overrides, validated; and the algorithm's name."""
    raw = json.loads(json.dumps(raw))  # a deep copy
    if "algorithm" in overrides:  # shorthand for train.algorithm
        overrides["train.algorithm"] = overrides.pop("algorithm")
    for key, value in overrides.items():
        section, *path = key.split(".")
        if section not in raw or not path or not all(path):
            raise StudyError(f"unknown params key {key!r}; use section.key, e.g. train.gamma, or deeper, "
                             f"e.g. reward.weights.final.k_velocity")
        parent = raw[section]
        for depth, name in enumerate(path[:-1]):  # a deeper key replaces one value inside a mapping
            if not isinstance(parent, dict) or name not in parent:
                raise StudyError(f"unknown params key {key!r}: {'.'.join([section, *path[:depth + 1]])} is not "
                                 f"in params.yaml")
            parent = parent[name]
        if not isinstance(parent, dict):
            raise StudyError(f"unknown params key {key!r}: {'.'.join([section, *path[:-1]])} holds a value, not keys")
        parent[path[-1]] = value
    config = resolve(raw, "default")
    return config, config.train.algorithm


def _selected(records, states, rule: str) -> int:
    if rule == "best":  # the rule before issue 13: the first evaluation with the best success
        best = max(r.success_rate for r in records)
        return next(i for i, r in enumerate(records) if r.success_rate == best)
    # study/learn/solve.py's rule: the best success, then the lowest mean time; the earliest among exact ties
    return max(range(len(records)), key=lambda i: (selection_key(records[i]), -i))


TUNING_HALF = "tuning"
"""The route benchmark's half a probe may read (study.scoring.routes); the evaluate stages time the other one."""


def _mean_x_bound(runs: list[dict[str, Any]]) -> float | None:
    ratios = [r for r in map(time_over_bound, runs) if r is not None]
    return round(float(np.mean(ratios)), 4) if ratios else None


def _by_kind(runs: list[dict[str, Any]]) -> dict[str, float | None]:
    """``_mean_x_bound`` per route kind (long, hop_half_turn, ...), in the benchmark's order: where a planner wins
    and loses, since the hand-made planners lead on different kinds."""
    kinds: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        kinds.setdefault(run["kind"], []).append(run)
    return {kind: _mean_x_bound(members) for kind, members in kinds.items()}


def _score(config, stage: Stage, actor) -> dict[str, Any]:
    """The study's evaluation of one policy (``actor(observation)``), plus the route benchmark's tuning half."""
    return _score_policy(config, stage, lambda observation, env: actor(observation), stage.variant)


def _score_policy(config, stage: Stage, policy, design: str | None, action_repeat: int | None = None,
                  control_action_origin: str | None = None) -> dict[str, Any]:
    """``_score`` of ``policy(observation, env)``; ``design`` None for a planner that reads the frame (a baseline)."""
    diagonal_env = evaluation_env(config, stage, design, "zero", action_repeat, control_action_origin)
    diagonal = diagonal_runs(config, diagonal_env, policy)
    random = random_target_runs(config, evaluation_env(config, stage, design, stage.target_velocity, action_repeat,
                                                       control_action_origin), policy)
    tuning = route_runs(config, diagonal_env, policy, half=TUNING_HALF)
    row = {"random_success": random["success_rate"], "random_own_success": random["own_success_rate"],
           "random_mean_ms": random["mean_time_ms"], "random_mean_x_bound": _mean_x_bound(random["runs"]),
           "tuning_routes_complete": f"{round(tuning['success_rate'] * tuning['n'])}/{tuning['n']}",
           "tuning_routes_mean_x_bound": _mean_x_bound(tuning["runs"]),
           "tuning_routes_x_bound_by_kind": _by_kind(tuning["runs"])}
    if stage.target_velocity == "random":
        n, ratios = pass_ratios(config, stage, policy, PROBE_PASS_SEED_OFFSET, PROBE_PASS_RUNS)
        row.update({"pass_complete": f"{len(ratios)}/{n}",
                    "pass_mean_x_plan": round(float(np.mean(ratios)), 3) if ratios else None,
                    "pass_median_x_plan": round(float(np.median(ratios)), 3) if ratios else None,
                    "pass_worst_x_plan": round(float(max(ratios)), 3) if ratios else None,
                    "pass_within_1_15": sum(x <= WITHIN_X_PLAN for x in ratios)})
    for situation, runs in diagonal.items():
        done = [r["time_ms"] for r in runs if r["completed"]]
        row[f"{situation}_complete"] = f"{len(done)}/{len(runs)}"
        row[f"{situation}_mean_ms"] = round(float(np.mean(done)), 1) if done else None
    return row


def probe_run(job: tuple[Any, ...]) -> dict[str, Any]:
    """One (arm, variant, approach, seed): train without stopping, then score best, fastest and last, and for each
    of the job's budgets (its eighth entry, if any) the policy model.zip's rule keeps among the evaluations up to it
    (``within_<budget>``: a shorter training is the run's first steps, ``study.tools.shorter_budget``)."""
    arm, raw, overrides, variant, approach, target_velocity, seed, *rest = job
    budgets: tuple[int, ...] = tuple(rest[0]) if rest else ()
    config, _ = arm_config(raw, dict(overrides))
    config = config.for_stage(target_velocity, approach)  # moving.train's overrides, or the residual approach's
    algorithm = config.train.algorithm
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, stop_at_success=None))
    stage = Stage(variant, approach, target_velocity, seed)
    seed_everything(seed, config.train.torch_threads)
    env = episode_env(config, stage)  # as study train collects its episodes
    model = build_model(config, env, seed)
    evaluations = EveryEvaluation(make_env(config, stage), config.train.eval_every, config.train.eval_targets,
                                  at_start=config.train.evaluate_at_start)
    hindsight = hindsight_goals(config, stage, env)
    began = time.perf_counter()
    model.learn(total_timesteps=config.train.total_timesteps,
                callback=CallbackList([evaluations, *([hindsight] if hindsight is not None else [])]))
    wall_s = time.perf_counter() - began
    if evaluations.records[-1].timestep != model.num_timesteps:
        evaluations.evaluate()
    records = evaluations.records
    row: dict[str, Any] = {"arm": arm, "overrides": overrides, "algorithm": algorithm, "variant": variant, "approach": approach,
                           "target_velocity": target_velocity, "seed": seed,
                           "steps": model.num_timesteps, "wall_s": round(wall_s, 1),
                           "best_eval_success": max(r.success_rate for r in records),
                           "first_eval_at_95": next((r.timestep for r in records if r.success_rate >= 0.95), None),
                           "last3_eval_success": round(float(np.mean([r.success_rate for r in records[-3:]])), 3)}
    scored_at: dict[int, dict[str, Any]] = {}  # by evaluation index: a policy kept by two rules is scored once
    choices = [(rule, len(records) - 1 if rule == "last" else _selected(records, evaluations.states, rule))
               for rule in ("best", "fastest", "last")]
    for budget in budgets:
        within = [i for i, r in enumerate(records) if r.timestep <= budget]
        if within:
            choices.append((f"within_{budget}", within[_selected([records[i] for i in within], None, "fastest")]))
    for rule, index in choices:
        if index not in scored_at:
            model.policy.load_state_dict(evaluations.states[index])
            scored_at[index] = _score(config, stage, NumpyActor.from_model(model))
        row[rule] = {"timestep": records[index].timestep, "eval_mean_ms": records[index].mean_time_ms,
                     **scored_at[index]}
    return row


def _line(row: dict[str, Any]) -> str:
    parts = [f"{row['arm']:<12} {row['variant']}-{row['approach']}-{row['seed']} {row['wall_s']:>6.0f} s "
             f"best eval {row['best_eval_success']:.2f} (95 % at {row['first_eval_at_95']}), last 3 {row['last3_eval_success']:.2f}"]
    for rule in ("best", "fastest", "last"):
        r = row[rule]
        parts.append(f"  {rule:<8} @{r['timestep']:>6}: random {r['random_success']:.2f} (own {r['random_own_success']:.2f}), "
                     f"diagonal {r['right_angle_complete']} {r['right_angle_mean_ms']} / "
                     f"{r['opposite_angle_complete']} {r['opposite_angle_mean_ms']} ms"
                     + (f", passes {r['pass_complete']} mean {r['pass_mean_x_plan']}x worst {r['pass_worst_x_plan']}x"
                        if "pass_complete" in r else ""))
    return "\n".join(parts)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}x"


def follower_row(config: StudyConfig, target_velocity: str = "zero") -> dict[str, Any]:
    """``_score``'s row for the residual approach's action 0 (the bang-bang follower at ``residual.action_repeat``
    ticks, no training): the base a residual policy must beat."""
    stage = Stage("final", "residual", target_velocity, 0)
    config = config.for_stage(target_velocity, "residual")
    return _score(config, stage, lambda observation: np.zeros(3, dtype=np.float32))


def bestknown_row(config: StudyConfig) -> tuple[str, dict[str, Any]]:
    """The best known planner's strategy (``study.scoring.bestknown``'s search, about 13 s) and ``_score``'s row for it,
    at the control's 40 Hz as its stage drives it: the other hand-made planner a residual policy must beat."""
    from study.scoring.bestknown import search
    from study.scoring.evaluate import planner_stage

    best, _ = search(config)
    return best.name, _score_policy(config, planner_stage("direct"), best.policy(config.env.max_velocity_m_s),
                                    design=None, action_repeat=1)


def no_rl_row(config: StudyConfig) -> dict[str, Any]:
    """``_score``'s row for the thesis's no-RL control (the off-field control handed the target, at its 40 Hz, as
    ``study baseline`` drives it): the planner the thesis's two approaches must beat on every route."""
    from study.scoring.evaluate import no_rl_policy, planner_stage

    return _score_policy(config, planner_stage("control"), no_rl_policy, design=None, action_repeat=1,
                         control_action_origin="field")


def copy_plan_row(config: StudyConfig) -> dict[str, Any]:
    """``_score``'s row for the direct planner that sends its plan features: no training, moving targets."""
    config = dataclasses.replace(config, moving=dataclasses.replace(config.moving, plan_observation=True))
    return _score(config, Stage("final", "direct", "random", 0), lambda observation: observation[-PLAN_SIZE:])


def report(paths: list[Path], rule: str = "fastest") -> str:
    """A Markdown table of probe rows (``--out`` files), scored by ``rule``'s policy, with each arm's means per approach."""
    rows = [row for path in paths for row in json.loads(path.read_text())["rows"]]
    lines = ["| arm | overrides | run | best evaluation (mean of last 3) | kept at step | noisy random-target success "
             "| diagonal complete, right / opposite | diagonal mean ms, right / opposite | random targets x bound "
             "| tuning routes complete, x bound | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    arms: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        arms.setdefault(row["arm"], []).append(row)
        r = row[rule]
        overrides = "; ".join(f"{k}={v}" for k, v in row.get("overrides", {}).items()) or "-"
        lines.append(f"| {row['arm']} | {overrides} | {row['variant']} {row['approach']} {row['seed']} "
                     f"| {row['best_eval_success']:.2f} ({row['last3_eval_success']:.2f}) | {r['timestep']} "
                     f"| {r['random_success']:.2f} | {r['right_angle_complete']} / {r['opposite_angle_complete']} "
                     f"| {_ms(r['right_angle_mean_ms'])} / {_ms(r['opposite_angle_mean_ms'])} "
                     f"| {_ratio(r.get('random_mean_x_bound'))} "
                     f"| {r.get('tuning_routes_complete', '-')}, {_ratio(r.get('tuning_routes_mean_x_bound'))} "
                     f"| {row['wall_s']:.0f} |")
    lines += ["", "| arm | approach | runs | best evaluation, per seed | noisy random-target success, per seed "
              "| diagonal runs complete | diagonal mean ms, right / opposite (runs with all complete) "
              "| random targets x bound, per seed | tuning routes x bound, per seed |",
              "|---|---|---|---|---|---|---|---|---|"]
    groups = {(arm, m["approach"]): [r for r in members if r["approach"] == m["approach"]]
              for arm, members in arms.items() for m in members}
    for (arm, approach), members in groups.items():
        complete = sum(int(m[rule][f"{s}_complete"].split("/")[0]) for m in members for s in ("right_angle", "opposite_angle"))
        total = sum(int(m[rule][f"{s}_complete"].split("/")[1]) for m in members for s in ("right_angle", "opposite_angle"))
        means = []
        for situation in ("right_angle", "opposite_angle"):
            values = [m[rule][f"{situation}_mean_ms"] for m in members
                      if m[rule][f"{situation}_complete"].split("/")[0] == m[rule][f"{situation}_complete"].split("/")[1]]
            means.append(f"{np.mean(values):.0f} ({len(values)})" if values else "-")
        best = " / ".join(f"{m['best_eval_success']:.2f}" for m in members)
        success = " / ".join(f"{m[rule]['random_success']:.2f}" for m in members)
        random_x = " / ".join(_ratio(m[rule].get("random_mean_x_bound")) for m in members)
        routes_x = " / ".join(f"{_ratio(m[rule].get('tuning_routes_mean_x_bound'))} "
                              f"({m[rule].get('tuning_routes_complete', '-')})" for m in members)
        lines.append(f"| {arm} | {approach} | {len(members)} | {best} | {success} | {complete}/{total} "
                     f"| {means[0]} / {means[1]} | {random_x} | {routes_x} |")
    by_kind = {key: members for key, members in groups.items()
               if all("tuning_routes_x_bound_by_kind" in m[rule] for m in members)}  # older files lack it
    if by_kind:
        kinds = list(dict.fromkeys(kind for members in by_kind.values() for m in members
                                   for kind in m[rule]["tuning_routes_x_bound_by_kind"]))
        lines += ["", "Tuning routes by kind, mean time x bound, per seed:", "",
                  "| arm | approach | " + " | ".join(kinds) + " |", "|---|---|" + "---|" * len(kinds)]
        for (arm, approach), members in by_kind.items():
            cells = [" / ".join(_ratio(m[rule]["tuning_routes_x_bound_by_kind"].get(kind)) for m in members)
                     for kind in kinds]
            lines.append(f"| {arm} | {approach} | " + " | ".join(cells) + " |")
    moving = {key: members for key, members in groups.items() if all("pass_complete" in m[rule] for m in members)}
    if moving:
        lines += ["", f"Pass-like runs apart from Table 4's (seed offset {PROBE_PASS_SEED_OFFSET}), time as a multiple "
                  "of the bang-bang plan:", "",
                  "| arm | approach | complete, per seed | mean x plan, per seed | median x plan, per seed "
                  "| worst x plan, per seed | within 1.15x, per seed |", "|---|---|---|---|---|---|---|"]
        def cells(members: list[dict[str, Any]], key: str, fmt: str = "{:.2f}") -> str:
            return " / ".join("-" if m[rule][key] is None else fmt.format(m[rule][key]) for m in members)

        for (arm, approach), members in moving.items():
            lines.append(f"| {arm} | {approach} | {cells(members, 'pass_complete', '{}')} "
                         f"| {cells(members, 'pass_mean_x_plan')} | {cells(members, 'pass_median_x_plan')} "
                         f"| {cells(members, 'pass_worst_x_plan')} | {cells(members, 'pass_within_1_15', '{}')} |")
    return "\n".join(lines) + "\n"


PROG = "python -m study.tools.probe"
REPORT_FIX = "pass JSON files that python -m study.tools.probe --out wrote"


def _report_files(paths: list[Path], rule: str) -> None:
    """Every ``--report`` file read and tabulated on its own first, so a damaged one is named."""
    for path in paths:
        data = inputs.json_mapping("--report", path, REPORT_FIX, keys=("rows",))
        if not isinstance(data["rows"], list) or not all(isinstance(row, dict) for row in data["rows"]):
            raise DamagedInputError(f"--report {path}: 'rows' is not a list of rows; {REPORT_FIX}")
        # a rule beyond the three every row has (a within_<N> one, or a misspelt one) is named before the table
        missing = next((row.get("arm") for row in data["rows"] if rule not in row), False)
        if rule not in ("best", "fastest", "last") and missing is not False:
            known = [key for key in data["rows"][0] if key in ("best", "fastest", "last") or key.startswith("within_")]
            raise StudyError(f"--rule {rule}: the row of arm {missing!r} in {path} has no such policy (it has "
                             f"{', '.join(known)}); a within_<N> rule needs a probe run with --budgets N")
        try:
            report([path], rule)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as error:
            raise DamagedInputError(f"--report {path} has a row without what the table needs "
                                    f"({type(error).__name__}: {error}); {REPORT_FIX}") from None


def check_arms(raw: dict[str, Any], texts: list[str]) -> list[tuple[str, dict[str, Any]]]:
    """Every ``--arm`` parsed and its config validated (a bad one names itself), before anything trains."""
    arms = []
    for text in texts:
        name, overrides = parse_arm(text)
        if name in (other for other, _ in arms):
            raise StudyError(f"--arm {text!r}: the arm name {name!r} is given twice; give each arm its own name")
        try:
            arm_config(raw, dict(overrides))
        except StudyError as error:
            raise type(error)(f"--arm {text!r}: {error}") from None
        arms.append((name, overrides))
    return arms


def _check(args: argparse.Namespace) -> None:
    """Every training argument, before any worker starts."""
    from study.config import check_approach, check_variant

    for flag, values, check in (("--variant", args.variant, check_variant), ("--approach", args.approach, check_approach)):
        for value in values:
            try:
                check(value)
            except StudyError as error:
                raise type(error)(f"{flag} {value}: {error}") from None
    for seed in args.seeds:
        inputs.integer("--seeds", seed, 0)
    inputs.integer("--jobs", args.jobs, 1)
    for budget in args.budgets:
        inputs.integer("--budgets", budget, 1)
    if args.out is not None:
        inputs.output_file("--out", args.out, ".json")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    parser.add_argument("--report", type=Path, nargs="+", default=None,
                        help="print a Markdown table of earlier --out files instead of training")
    parser.add_argument("--rule", default="fastest",
                        help="which policy of each run --report scores: best, fastest (the one model.zip keeps), "
                             "last, or within_<N> (the one model.zip keeps of a training cut at N steps, "
                             "where the probe ran with --budgets N)")
    parser.add_argument("--budgets", type=int, nargs="+", default=[],
                        help="also score, per run, the policy model.zip's rule keeps among the evaluations up to each "
                             "of these steps (a training cut there)")
    parser.add_argument("--arm", action="append", help="name[:key=value;...], repeatable")
    parser.add_argument("--variant", nargs="+", default=["final"])
    parser.add_argument("--approach", nargs="+", default=["control", "direct"])
    parser.add_argument("--target-velocity", choices=["zero", "random"], default="zero")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="write every row as JSON")
    parser.add_argument("--copy-plan", action="store_true",
                        help="score the direct planner that sends its observation's plan features (no training)")
    parser.add_argument("--follower", action="store_true",
                        help="score the residual approach's action 0, the bang-bang follower (no training)")
    parser.add_argument("--bestknown", action="store_true",
                        help="score the best known planner (its strategy searched as its stage searches; no training)")
    parser.add_argument("--no-rl", action="store_true",
                        help="score the thesis's no-RL control, as study baseline drives it (no training)")
    args = parser.parse_args(argv)
    if args.report is None and not (args.copy_plan or args.follower or args.bestknown or args.no_rl) and not args.arm:
        parser.error("--arm is required (or --report FILE...)")
    return inputs.run(PROG, lambda: _main(args, argv))


def _main(args: argparse.Namespace, argv: list[str] | None) -> int:
    if args.report is not None:
        _report_files(args.report, args.rule)
        print(report(args.report, args.rule), end="")
        return 0
    raw, config = inputs.params(args.params, "default")  # the arms override the default profile
    if args.copy_plan:
        print(json.dumps(copy_plan_row(config), indent=1))
        return 0
    if args.follower:
        print(json.dumps(follower_row(config, args.target_velocity), indent=1))
        return 0
    if args.no_rl:
        print(json.dumps(no_rl_row(config), indent=1))
        return 0
    if args.bestknown:
        strategy, row = bestknown_row(config)
        print(json.dumps({"strategy": strategy, **row}, indent=1))
        return 0
    _check(args)  # fail on a bad variant, approach, seed, --jobs, --out or arm before anything trains
    arms = check_arms(raw, args.arm)
    for text, (_, overrides) in zip(args.arm, arms):
        arm, _ = arm_config(raw, dict(overrides))
        for variant in args.variant:  # each variant has its weights under this arm's params
            try:
                for approach in args.approach:
                    arm.for_stage(args.target_velocity, approach).reward_params(variant, args.target_velocity, approach)
            except StudyError as error:
                raise type(error)(f"--arm {text!r}, --variant {variant}: {error}") from None
    jobs = [(name, raw, overrides, variant, approach, args.target_velocity, seed, tuple(args.budgets))
            for name, overrides in arms for variant in args.variant for approach in args.approach
            for seed in args.seeds]
    rows: list[dict[str, Any]] = []
    record = {"argv": sys.argv[1:] if argv is None else argv, "runs_planned": len(jobs), "rows": rows}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for row in pool.map(probe_run, jobs):
            print(_line(row), flush=True)
            rows.append(row)
            if args.out is not None:  # after every run, so a probe stopped midway keeps the rows it finished
                atomic.write_text(args.out, json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
