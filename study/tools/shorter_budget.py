"""What a shorter training budget would have kept: ``python -m study.tools.shorter_budget``.

Each training stage evaluates its policy every ``train.eval_every`` steps on fixed targets
(``evals.csv``: step, success, mean time) and keeps the best evaluation's policy in
``model.zip`` (``study.learn.solve.selection_key``: success first, then the sooner mean
arrival, the earliest among ties). Training is deterministic and nothing before a step
depends on the budget (constant learning rate and action noise; the checkpoints only read
the weights), so a stage trained for N steps is the full stage's first N steps, and the
policy it would keep is the best of the evaluations up to N. This tool reads every
``evals.csv`` under ``--runs`` and prints, for each of ``--budgets``, how many stages would
keep the same policy as the full budget, the mean success of the kept policies and the median
of their mean time over the full budget's kept policy's, on those fixed targets (not on the
study's diagonal, random targets or routes). It trains nothing and writes nothing; in no stage.

    python -m study.tools.shorter_budget --runs results/runs --budgets 60000 70000 80000
"""

from __future__ import annotations

import argparse
import csv
import statistics
from dataclasses import dataclass
from pathlib import Path

from study.errors import DamagedInputError, StudyError

PROG = "python -m study.tools.shorter_budget"
KINDS = ("zero", "random", "residual")
"""Which stages' curves to read: the thesis's approaches at rest or with random target velocities, or the
residual approach's (run directories ``<variant>-<approach>-<zero|random>-<seed>``)."""


@dataclass(frozen=True)
class Evaluation:
    timestep: int
    success_rate: float
    mean_time_ms: float | None


def read_evaluations(path: Path) -> list[Evaluation]:
    """The rows of one stage's evals.csv (``DamagedInputError`` naming the file if they are not its columns)."""
    try:
        with path.open(newline="") as handle:
            rows = [Evaluation(int(row["timestep"]), float(row["success_rate"]),
                               float(row["mean_time_ms"]) if row["mean_time_ms"] else None)
                    for row in csv.DictReader(handle)]
    except (KeyError, TypeError, ValueError) as error:
        raise DamagedInputError(f"{path} is not a stage's evals.csv ({error}); rerun its training stage") from None
    if not rows:
        raise DamagedInputError(f"{path} holds no evaluation; rerun its training stage")
    return rows


def kept(evaluations: list[Evaluation], budget: int | None = None) -> Evaluation | None:
    """The evaluation whose policy a training of ``budget`` steps would keep (None: the whole run); None when no
    evaluation lies within the budget."""
    from study.learn.solve import selection_key  # model.zip's own rule (imports SB3: only once there is work)

    within = [e for e in evaluations if budget is None or e.timestep <= budget]
    return max(within, key=selection_key) if within else None  # max: the first of equal keys, the earliest


def stage_kind(name: str) -> str | None:
    """``zero``, ``random`` or ``residual`` for a run directory's name; None for the planners' runs."""
    parts = name.split("-")
    if len(parts) < 4 or parts[-2] not in ("zero", "random"):
        return None
    return "residual" if parts[-3] == "residual" else parts[-2]


def summary(curves: dict[str, list[Evaluation]], budgets: list[int]) -> list[dict]:
    """Per budget: the stages, how many keep the full budget's policy, the kept policies' mean success, the median
    ratio of their mean time to the full budget's kept policy's (where both arrived), and the median kept step."""
    rows = []
    for budget in budgets:
        same, successes, ratios, steps = 0, [], [], []
        for evaluations in curves.values():
            full, cut = kept(evaluations), kept(evaluations, budget)
            if cut is None:
                continue
            same += cut == full
            successes.append(cut.success_rate)
            steps.append(cut.timestep)
            if cut.mean_time_ms is not None and full.mean_time_ms is not None:
                ratios.append(cut.mean_time_ms / full.mean_time_ms)
        rows.append({"budget": budget, "stages": len(successes), "same_policy": same,
                     "mean_success": statistics.mean(successes) if successes else None,
                     "median_time_ratio": statistics.median(ratios) if ratios else None,
                     "median_kept_step": statistics.median(steps) if steps else None})
    return rows


def markdown(rows: list[dict], kind: str) -> str:
    lines = [f"| budget (agent steps) | {kind} stages | same policy as the full budget | mean success of the kept "
             "policy | median mean time / the full budget's | median step kept |", "|---|---|---|---|---|---|"]
    for row in rows:
        success = "-" if row["mean_success"] is None else f"{row['mean_success']:.3f}"
        ratio = "-" if row["median_time_ratio"] is None else f"{row['median_time_ratio']:.3f}x"
        step = "-" if row["median_kept_step"] is None else f"{row['median_kept_step']:,.0f}"
        lines.append(f"| {row['budget']:,} | {row['stages']} | {row['same_policy']} | {success} | {ratio} | {step} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("results/runs"), help="a study's results/runs/")
    parser.add_argument("--budgets", type=int, nargs="+", default=[60000, 70000, 75000, 80000])
    parser.add_argument("--kind", choices=KINDS, default="zero")
    args = parser.parse_args(argv)
    from study.tools import inputs

    def body() -> int:
        runs = inputs.input_dir("--runs", args.runs, "pass a study's results/runs/ (study repro writes it)")
        if any(budget <= 0 for budget in args.budgets):
            raise StudyError(f"--budgets {args.budgets}: each budget is a positive number of agent steps")
        curves = {path.parent.name: read_evaluations(path) for path in sorted(runs.glob("*/evals.csv"))
                  if stage_kind(path.parent.name) == args.kind}
        if not curves:
            raise StudyError(f"--runs {runs} holds no evals.csv of a {args.kind!r} stage; pass a study's results/runs/ "
                             f"after its training stages")
        print(markdown(summary(curves, sorted(args.budgets)), args.kind))
        return 0

    return inputs.run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
