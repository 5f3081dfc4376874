"""``study tables``: the thesis's Tables 1 to 3, the ablation table and metrics.json.

Reads every run directory under ``--runs`` (``eval.json``, ``curve.csv``,
``config.yaml``) and writes Markdown and CSV into ``--out``, each atomically.
Tables 1 to 3 show the runs of the lowest seed, as the thesis shows one
trained model per column, with the mean over all seeds beneath; the ablation
table aggregates every stage over its seeds.
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from study import thesis
from study.stats import mean_and_interval, steps_to_converge
from study.atomic import write_text

COLUMN_TITLES = {"no_rl": "Without RL (ms)", "control": "With aid of control (ms)", "direct": "Without aid of control (ms)"}


class MissingResultsError(FileNotFoundError):
    """A run the tables need has not been evaluated."""


def load_runs(runs_dir: Path) -> list[dict[str, Any]]:
    """Every evaluated run directory: its eval.json, plus its learning curve where there is one."""
    if not runs_dir.is_dir():
        raise MissingResultsError(f"{runs_dir} not found; run the train and evaluate stages first")
    runs = []
    for eval_path in sorted(runs_dir.glob("*/eval.json")):
        try:
            data = json.loads(eval_path.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"{eval_path} is not valid JSON ({error}); rerun its evaluate stage") from None
        curve_path = eval_path.parent / "curve.csv"
        if curve_path.is_file():
            with curve_path.open() as handle:
                rows = list(csv.DictReader(handle))
            data["curve"] = {
                "timestep": [int(r["timestep"]) for r in rows],
                "steps": [int(r["steps"]) for r in rows],
                "total_reward": [float(r["total_reward"]) for r in rows],
                "success": [int(r["success"]) for r in rows],
            }
        data["dir"] = str(eval_path.parent)
        runs.append(data)
    return runs


def _times(run: dict[str, Any], situation: str) -> list[float | None]:
    return [r["time_ms"] for r in run["diagonal"][situation]]


def _pick(runs: list[dict[str, Any]], variant: str, approach: str, target_velocity: str = "zero") -> list[dict]:
    chosen = [
        r for r in runs
        if r["stage"]["policy"] == "ddpg" and r["stage"]["variant"] == variant
        and r["stage"]["approach"] == approach and r["stage"]["target_velocity"] == target_velocity
    ]
    return sorted(chosen, key=lambda r: r["stage"]["seed"])


def _baseline(runs: list[dict[str, Any]]) -> list[dict]:
    return [r for r in runs if r["stage"]["policy"] == "no_rl"]


def _fmt(value: float | None) -> str:
    return "timeout" if value is None else f"{value:.0f}"


def _mean_text(values: list[float | None]) -> str:
    done = [v for v in values if v is not None]
    if not done:
        return "all timed out"
    text = f"{sum(done) / len(done):.1f}"
    return text if len(done) == len(values) else f"{text} ({len(done)}/{len(values)} complete)"


def comparison_table(
    runs: list[dict[str, Any]], variant: str, situation: str, columns: list[str],
    thesis_runs: dict[str, list[int]], thesis_means: dict[str, float],
) -> tuple[list[str], list[list[str]]]:
    """Rows of a thesis-layout table: one per run, a mean row, the thesis's means and our all-seed means."""
    per_column: dict[str, list[dict]] = {}
    for column in columns:
        per_column[column] = _baseline(runs) if column == "no_rl" else _pick(runs, variant, column)
        if not per_column[column]:
            raise MissingResultsError(
                f"no evaluated run for {variant}/{column}; run its train and evaluate stages"
                if column != "no_rl" else "no baseline run; run `study baseline`"
            )
    first = {c: _times(per_column[c][0], situation) for c in columns}
    n_runs = len(next(iter(first.values())))
    header = ["run"]
    for column in columns:
        header += [f"{COLUMN_TITLES[column]}", f"thesis {COLUMN_TITLES[column]}"]
    rows = []
    for i in range(n_runs):
        row = [str(i + 1)]
        for column in columns:
            thesis_value = thesis_runs[column][i] if i < len(thesis_runs[column]) else None
            row += [_fmt(first[column][i]), "" if thesis_value is None else str(thesis_value)]
        rows.append(row)
    mean_row = ["mean"]
    for column in columns:
        mean_row += [_mean_text(first[column]), f"{thesis_means[column]:.1f}"]
    rows.append(mean_row)
    all_seeds = ["mean, all seeds"]
    for column in columns:
        values = [t for run in per_column[column] for t in _times(run, situation)]
        seeds = len(per_column[column])
        count = "no training" if column == "no_rl" else f"{seeds} seed{'s' if seeds != 1 else ''}"
        all_seeds += [f"{_mean_text(values)} [{count}]", ""]
    rows.append(all_seeds)
    return header, rows


def ablation_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[str]], list[dict[str, Any]]]:
    groups: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for run in runs:
        stage = run["stage"]
        if stage["policy"] == "ddpg":
            groups[(stage["variant"], stage["approach"], stage["target_velocity"])].append(run)
    header = ["variant", "approach", "target velocity", "seeds", "success rate (95% CI)",
              "steps to converge", "diagonal time ms (95% CI)", "diagonal complete"]
    rows, records = [], []
    for (variant, approach, mode), members in sorted(groups.items()):
        successes = [m["random_targets"]["success_rate"] for m in members]
        converge = [
            steps_to_converge(m["curve"]["timestep"], m["curve"]["success"]) if "curve" in m else None
            for m in members
        ]
        mean_times, complete, total = [], 0, 0
        for m in members:
            times = _times(m, "right_angle")
            done = [t for t in times if t is not None]
            complete += len(done)
            total += len(times)
            mean_times.append(sum(done) / len(done) if done else None)
        s_mean, s_low, s_high = mean_and_interval(successes)
        t_mean, t_low, t_high = mean_and_interval(mean_times)
        reached = [c for c in converge if c is not None]
        rows.append([
            variant, approach, mode, str(len(members)),
            _interval(s_mean, s_low, s_high, "{:.2f}"),
            (f"{sum(reached) / len(reached):.0f}" if reached else "not reached")
            + (f" ({len(reached)}/{len(members)} seeds)" if reached and len(reached) < len(members) else ""),
            _interval(t_mean, t_low, t_high, "{:.0f}"),
            f"{complete}/{total}",
        ])
        records.append({"variant": variant, "approach": approach, "target_velocity": mode,
                        "seeds": len(members), "success_rate": s_mean,
                        "steps_to_converge": converge, "diagonal_mean_ms": t_mean})
    return header, rows, records


def _interval(mean: float | None, low: float | None, high: float | None, fmt: str) -> str:
    if mean is None:
        return "n/a"
    if low is None:
        return fmt.format(mean)
    return f"{fmt.format(mean)} ({fmt.format(low)} to {fmt.format(high)})"


def markdown(title: str, header: list[str], rows: list[list[str]]) -> str:
    lines = [f"# {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def csv_text(header: list[str], rows: list[list[str]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


TABLES = {
    "table1": ("Table 1: angle_full_path, control vs direct, angle right from the start",
               "angle_full_path", "right_angle", ["control", "direct"], thesis.TABLE1, thesis.TABLE1_MEANS),
    "table2": ("Table 2: final reward, angle right from the start",
               "final", "right_angle", ["no_rl", "control", "direct"], thesis.TABLE2, thesis.TABLE2_MEANS),
    "table3": ("Table 3: final reward, starting with the opposite angle",
               "final", "opposite_angle", ["no_rl", "control", "direct"], thesis.TABLE3, thesis.TABLE3_MEANS),
}


def write_tables(runs_dir: Path, out_dir: Path, metrics_path: Path) -> dict[str, Any]:
    """Build every table from the evaluated runs; write them and metrics.json."""
    runs = load_runs(runs_dir)
    outputs: dict[str, str] = {}
    metrics: dict[str, Any] = {}
    for name, (title, variant, situation, columns, thesis_runs, thesis_means) in TABLES.items():
        header, rows = comparison_table(runs, variant, situation, columns, thesis_runs, thesis_means)
        outputs[f"{name}.md"] = markdown(title, header, rows)
        outputs[f"{name}.csv"] = csv_text(header, rows)
        for column in columns:
            chosen = _baseline(runs) if column == "no_rl" else _pick(runs, variant, column)
            values = [t for run in chosen for t in _times(run, situation) if t is not None]
            metrics[f"{name}_{column}_mean_ms"] = round(sum(values) / len(values), 1) if values else None
    header, rows, records = ablation_table(runs)
    outputs["ablation.md"] = markdown("Ablation: every stage over its seeds", header, rows)
    outputs["ablation.csv"] = csv_text(header, rows)
    for record in records:
        key = f"{record['variant']}_{record['approach']}_{record['target_velocity']}"
        metrics[f"success_rate_{key}"] = record["success_rate"]
    for filename, text in outputs.items():
        write_text(out_dir / filename, text)
    write_text(metrics_path, json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    return metrics
