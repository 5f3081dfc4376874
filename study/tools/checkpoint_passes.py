"""Every checkpoint of a trained moving-target stage scored on pass-like runs: is the kept policy the fast one?

``python -m study.tools.checkpoint_passes results/runs/final-direct-random-1 [more run dirs] [--out scores.json]``

A stage keeps the policy of its periodic evaluation with the best success on
the fixed random training targets, then their lowest mean time
(``study.learn.solve``). On moving targets the checkpoints of one run drive
pass-like runs at very different speeds, and the one kept need not be the
fastest. This scores ``model.zip`` and each ``checkpoints/model_<steps>_steps.zip``
of each run directory, without training, on three sets of pass-like runs
(``study.scoring.passes``, drawn from their seeds, each run reachable):

* ``selection``: ``--runs`` runs from ``evaluate.seed + SELECTION_SEED_OFFSET``,
  a set for choosing a checkpoint on;
* ``held_out``: ``--runs`` runs from ``evaluate.seed + study.tools.probe.PROBE_PASS_SEED_OFFSET``,
  the probe's held-out runs, for judging that choice;
* ``table4``: Table 4's own ``evaluate.pass_runs`` runs (``evaluate.seed``).

For each set: runs complete, and the mean, worst and count within 1.15x of
each run's bang-bang plan over the complete ones. Then, per run directory, the
checkpoint the selection set would pick (most complete, then lowest mean) and
what the kept ``model.zip`` and that pick score on the other two sets. It reads
``--params`` for the evaluation (the stage's own identity comes from the run's
``config.yaml``), writes nothing but ``--out``, and is in no stage's deps.

Two more questions, each a flag (``python -m study.tools.probe --copy-plan`` scores the
plan's own command, held like an action, on the probe's runs):

* ``--average K [K ...]``: the actor averaged over the run's last K checkpoints
  (every weight and bias the mean of theirs), the offline form of a
  Polyak-averaged actor kept for evaluation. Never picked by the selection set.
* ``--exact-perception``: every set driven without the evaluation's vision noise
  (``evaluate.position_noise_m`` and ``angle_noise_rad`` 0; the start jitter stays),
  to separate what the noise costs from what the planner does.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from study import atomic
from study.errors import DamagedInputError, MissingInputError, StudyError
from study.tools import inputs

SELECTION_SEED_OFFSET = 700_000
"""The selection set's seeds: apart from Table 4's (offset 0) and the probe's held-out runs (500,000)."""
SETS = ("selection", "held_out", "table4")


def _steps(path: Path) -> int:
    return int(path.stem.split("_")[1])


def models(run_dir: Path) -> list[Path]:
    """The run's checkpoints in step order, then ``model.zip`` (the kept policy)."""
    kept = run_dir / "model.zip"
    if not kept.is_file():
        raise MissingInputError(f"{kept} not found; train the stage first (dvc repro -s train_moving@<stage>)")
    found = sorted(run_dir.glob("checkpoints/model_*_steps.zip"), key=_steps) + [kept]
    for path in found:
        inputs.model_zip("model", path, "retrain the stage (dvc repro -s train_moving@<stage>) or remove the damaged file")
    return found


def stage_of(run_dir: Path):
    """The run's ``Stage``, from its ``config.yaml``; only moving-target stages have pass-like runs."""
    from study.stage import Stage

    path = run_dir / "config.yaml"
    if not path.is_file():
        raise MissingInputError(f"{path} not found; {run_dir} is not a trained stage's directory")
    fix = f"retrain the stage (dvc repro -s train_moving@<stage>) or pass another run directory"
    try:
        stage = yaml.safe_load(path.read_text())["stage"]
        keys = {key: stage[key] for key in ("variant", "approach", "target_velocity", "seed")}
        int(keys["seed"])
    except (yaml.YAMLError, OSError, UnicodeDecodeError, KeyError, TypeError, ValueError) as error:
        raise DamagedInputError(f"{path} has no readable stage ({type(error).__name__}: {error}); {fix}") from None
    if stage["target_velocity"] != "random":
        raise StudyError(f"{run_dir} trained with target velocity {stage['target_velocity']!r}; pass-like runs "
                         f"score the stages with random target velocities (results/runs/*-random-*)")
    return Stage(stage["variant"], stage["approach"], "random", int(stage["seed"]))


def pass_scores(config, stage, policy, seed_offset: int, runs: int) -> dict[str, Any]:
    """``runs`` pass-like runs from ``evaluate.seed + seed_offset``: complete, mean / worst x plan, within 1.15x."""
    from study.tools.probe import WITHIN_X_PLAN, pass_ratios

    n, ratios = pass_ratios(config, stage, policy, seed_offset, runs)
    return {"runs": n, "complete": len(ratios),
            "mean_x_plan": round(float(np.mean(ratios)), 3) if ratios else None,
            "worst_x_plan": round(float(max(ratios)), 3) if ratios else None,
            "within_1_15": sum(x <= WITHIN_X_PLAN for x in ratios)}


def _offsets(config, runs: int) -> dict[str, tuple[int, int]]:
    from study.tools.probe import PROBE_PASS_SEED_OFFSET

    return {"selection": (SELECTION_SEED_OFFSET, runs), "held_out": (PROBE_PASS_SEED_OFFSET, runs),
            "table4": (0, config.evaluate.pass_runs)}


def _scored(config, stage, offsets: dict[str, tuple[int, int]], act) -> dict[str, Any]:
    def policy(observation, env):
        return act(observation)

    return {name: pass_scores(config, stage, policy, offset, n) for name, (offset, n) in offsets.items()}


def averaged_actor(actors):
    """One actor whose every weight and bias is the mean of ``actors``' (the same layout, e.g. one run's checkpoints)."""
    from study.policy.actor import NumpyActor

    if len({tuple(w.shape for w, _ in actor.layers) for actor in actors}) > 1:
        raise StudyError("the actors to average have different layouts")
    layers = []
    for same_layer in zip(*(actor.layers for actor in actors)):  # the i-th (weights, bias) of every actor
        weights, biases = zip(*same_layer)
        layers.append((np.mean(weights, axis=0), np.mean(biases, axis=0)))
    return NumpyActor(layers, actors[0].low, actors[0].high)


def score_run(config, run_dir: Path, runs: int, averages: tuple[int, ...] = ()) -> list[dict[str, Any]]:
    """One row per model of ``run_dir``: its step (None for model.zip) and its scores on the three sets; then one
    row per K of ``averages``: the actor averaged over the last K checkpoints (``average_of`` K, steps None)."""
    from study.policy.actor import NumpyActor
    from study.policy.algorithms import load_model

    stage = stage_of(run_dir)
    offsets = _offsets(config, runs)
    rows, checkpoint_actors = [], []
    for path in models(run_dir):
        actor = NumpyActor.from_model(load_model(path))
        steps = None if path.name == "model.zip" else _steps(path)
        if steps is not None:
            checkpoint_actors.append(actor)
        rows.append({"run": run_dir.name, "model": path.name, "steps": steps, "average_of": None,
                     **_scored(config, stage, offsets, actor)})
    for k in averages:
        if k > len(checkpoint_actors):
            continue  # a short run has fewer checkpoints than asked; the report shows which averages exist
        rows.append({"run": run_dir.name, "model": f"average of the last {k} checkpoints", "steps": None,
                     "average_of": k, **_scored(config, stage, offsets, averaged_actor(checkpoint_actors[-k:]))})
    return rows


def without_noise(config):
    """``config`` with the evaluation's vision noise off (positions and angles exact; the start jitter kept)."""
    return dataclasses.replace(config, evaluate=dataclasses.replace(config.evaluate, position_noise_m=0.0,
                                                                    angle_noise_rad=0.0))


def _rank(scores: dict[str, Any]) -> tuple[int, float]:
    return scores["complete"], -(scores["mean_x_plan"] if scores["mean_x_plan"] is not None else float("inf"))


def picked(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The checkpoint (not model.zip, not an average) the selection set picks: most complete, then lowest mean; the
    earliest on ties."""
    candidates = [row for row in rows if row["steps"] is not None] or rows
    return max(candidates, key=lambda row: _rank(row["selection"]))  # max keeps the first of equals


def _cell(scores: dict[str, Any]) -> str:
    if scores["mean_x_plan"] is None:
        return f"{scores['complete']}/{scores['runs']}"
    return (f"{scores['complete']}/{scores['runs']}, {scores['mean_x_plan']:.2f}x, worst {scores['worst_x_plan']:.2f}x, "
            f"{scores['within_1_15']} within")


def report_lines(rows: list[dict[str, Any]]) -> list[str]:
    """A Markdown table of every model, then per run the kept policy against the selection set's pick."""
    lines = ["| run | model | selection set | held-out set | Table 4's runs |", "|---|---|---|---|---|"]
    lines += [f"| {row['run']} | {row['model']} | {' | '.join(_cell(row[name]) for name in SETS)} |" for row in rows]
    lines += ["", "| run | policy | held-out set | Table 4's runs |", "|---|---|---|---|"]
    for run in dict.fromkeys(row["run"] for row in rows):
        members = [row for row in rows if row["run"] == run]
        kept = next(row for row in members if row["model"] == "model.zip")
        pick = picked(members)
        lines.append(f"| {run} | kept (model.zip) | {_cell(kept['held_out'])} | {_cell(kept['table4'])} |")
        lines.append(f"| {run} | selection set's pick ({pick['model']}) | {_cell(pick['held_out'])} "
                     f"| {_cell(pick['table4'])} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study.tools.checkpoint_passes", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dirs", type=Path, nargs="+", help="trained moving-target stages, e.g. "
                        "results/runs/final-direct-random-1")
    parser.add_argument("--runs", type=int, default=20, help="pass-like runs in the selection and held-out sets (20)")
    parser.add_argument("--params", type=Path, default=Path("params.yaml"))
    parser.add_argument("--profile", default=None, help="the params profile (default: params.yaml's own)")
    parser.add_argument("--average", type=int, nargs="+", default=[], metavar="K",
                        help="also score each run's actor averaged over its last K checkpoints")
    parser.add_argument("--exact-perception", action="store_true", help="drive every set without the vision noise")
    parser.add_argument("--out", type=Path, default=None, help="write every row as JSON")
    args = parser.parse_args(argv)
    from study.config import load

    try:
        inputs.integer("--runs", args.runs, 1)
        if args.out is not None:
            inputs.output_file("--out", args.out, ".json")
        if any(k < 1 for k in args.average):
            raise StudyError(f"--average takes checkpoint counts of at least 1, got {args.average}")
        config = load(args.params, args.profile).for_stage("random")
        if args.exact_perception:
            config = without_noise(config)
        for run_dir in args.run_dirs:  # every input checked before anything is scored
            stage_of(run_dir)
            models(run_dir)
        rows = [row for run_dir in args.run_dirs for row in score_run(config, run_dir, args.runs, tuple(args.average))]
    except StudyError as error:
        print(f"python -m study.tools.checkpoint_passes: {error}", file=sys.stderr)
        return 2
    print("\n".join(report_lines(rows)))
    if args.out is not None:
        atomic.write_text(args.out, json.dumps({"argv": sys.argv[1:] if argv is None else argv, "rows": rows},
                                               indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
