"""``study tables``: the thesis's Tables 1 to 3, the ablation table, the findings and metrics.json.

Reads every run directory under ``--runs`` (``eval.json``, ``curve.csv``,
``config.yaml``) and writes Markdown and CSV into ``--out``, each atomically.
Tables 1 to 3 show the runs of the lowest seed, as the thesis shows one
trained model per column, with the mean over all seeds beneath; the ablation
table aggregates every stage over its seeds.

The yardsticks: every completion time is followed by its ratio to its run's
lower bound (``bound_ms`` in eval.json, see ``study.scoring.bound``: no policy on this
simulator completes the run sooner, so every ratio is above 1), and Tables 1 to
3 gain the bound, the best known planner (``study bestknown``) and the bang-bang
follower (``study bangbang``), which the thesis does not have. Every time, on the
diagonal and on the random targets, is under the one common criterion (the
final reward's distance, heading and speed tolerances, ``study.scoring.evaluate``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from study.report import findings, route_table, thesis
from study import atomic
from study.atomic import write_text
from study.errors import DamagedInputError, MissingInputError
from study.report.stats import mean_and_interval, steps_to_converge, stratified_interval

COLUMN_TITLES = {"no_rl": "Without RL (ms)", "control": "With aid of control (ms)", "direct": "Without aid of control (ms)",
                 "residual": "Residual over the follower (ms)", "bestknown": "Best known planner (ms)",
                 "bangbang": "Bang-bang (ms)", "control_time_to_go": "With aid of control (time_to_go) (ms)",
                 "direct_time_to_go": "Without aid of control (time_to_go) (ms)"}
DESIGN_COLUMNS = {"control_time_to_go": ("control", "time_to_go"), "direct_time_to_go": ("direct", "time_to_go")}
"""Learned columns of another design than their table's (key: approach and design): the thesis's two approaches with
ours that charges time (rewards/time_to_go.py), trained at rest beside ``final`` (matrix.variants), in Tables 2-3 and
routes.md beside ``final``'s columns."""
PLANNERS = {"no_rl": "baseline", "bestknown": "best known planner", "bangbang": "bang-bang"}
"""The columns of planners that are not trained, with the stage that makes each."""
DISPLAY_NAMES = {"ddpg": "DDPG", "td3": "TD3", "sac": "SAC", "ddpg+bc": "DDPG+BC", "td3+bc": "TD3+BC"}
"""How the tables spell train.algorithm's values and ``study.scoring.learned.algorithm_label``'s (``+bc``: TD3+BC's
actor loss)."""
BOUND_TITLE = "lower bound (ms)"
RATIO_NOTE = ("Each time is followed by its ratio to the run's lower bound (x bound): the least time in which "
              "any policy on this simulator can bring the robot from the run's start to within 0.10 m and "
              "0.20 m/s of the target, with the largest acceleration the simulated robot reaches in any "
              "direction, at any heading, speed and rotation (3.46 m/s^2) and the 2.5 m/s command cap "
              "(study.scoring.bound, sim.lower_bound). A run is complete when distance, heading and speed all lie "
              "within the evaluation's tolerances (0.10 m, 7.5 degrees, 0.20 m/s). Best known planner: the best "
              "bang-bang follower strategy of a small search on tuning routes (study bestknown); bang-bang: the "
              "follower holding the target angle. The thesis has neither, nor the bound.")


class MissingResultsError(MissingInputError):
    """A run the tables need has not been evaluated."""


CONVERGED_SUCCESS = 0.9  # issue 4: success reaches 90 %
BOOTSTRAP_SEED = 0
"""The seed of every stratified bootstrap interval in the tables: the same runs, the same intervals."""
ABLATION_NOTE = (
    "Success, common criterion: the evaluate stage's random targets (the evaluation's perception noise), "
    "complete when distance, heading and speed all lie within the evaluation's tolerances (0.10 m, "
    "7.5 degrees, 0.20 m/s) within the time limit: the one measure every design and planner is scored by, "
    "as on the diagonal. Its time: the mean over completed runs, and its ratio to each run's lower bound. "
    "Success, own criterion: the same runs scored by the design's own termination (for initial: the distance "
    "alone) under the same tolerances. Both are means over every run (each seed on the same targets) with a "
    "95 % stratified bootstrap interval (each target a stratum, its seeds resampled within it, 10,000 resamples; "
    "Agarwal et al. 2021; none for a planner without training, which has one run per target). IQM: the "
    "interquartile mean over the same runs with the same interval, of success and of time over the bound "
    "(a timeout infinitely slow: the IQM is inf when over a quarter of the runs time out). Algorithm: "
    "train.algorithm of the stage's model. Best evaluation during training: the highest success of the "
    "periodic evaluations on the fixed noise-free targets under the design's own training termination "
    "(evals.csv), mean over seeds; model.zip keeps that evaluation's policy (the soonest on those targets "
    "among equals). Last 3 evaluations: the mean success of the last three, which shows whether the best was "
    "a lucky peak. Steps to converge: the first periodic evaluation at 90 % or more. Diagonal: angle right from the "
    "start, common criterion, mean time over completed runs and its ratio to each run's lower bound."
)


EVALUATION_FILES = ("eval.json", "runs.mcap")
"""What the tables and figures read of an evaluation stage's outputs (the figures read runs.mcap)."""
TRAINING_FILES = ("curve.csv", "evals.csv")
"""What the tables and figures read of a training stage's outputs, beside its eval.json."""


def load_runs(runs_dir: Path) -> list[dict[str, Any]]:
    """Every evaluated run directory: its eval.json, plus its learning curve where there is one."""
    if not runs_dir.is_dir():
        raise MissingResultsError(f"{runs_dir} not found; run the train and evaluate stages first")
    runs = []
    for eval_path in sorted(runs_dir.glob("*/eval.json")):
        run_dir = eval_path.parent
        # a set cut by a kill (study.atomic): never tabulate a new eval.json beside an old log or model
        evaluated = [name for name in EVALUATION_FILES if (run_dir / name).is_file()]
        atomic.verify(run_dir, "evaluate", f"the evaluate stage of {run_dir}", only=evaluated)
        trained = [name for name in TRAINING_FILES if (run_dir / name).is_file()]
        if trained:
            atomic.verify(run_dir, "train", f"the train stage of {run_dir}, then its evaluate stage", only=trained)
        try:
            data = json.loads(eval_path.read_text())
        except json.JSONDecodeError as error:
            raise DamagedInputError(f"{eval_path} is not valid JSON ({error}); rerun its evaluate stage") from None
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
        evals_path = eval_path.parent / "evals.csv"
        if evals_path.is_file():
            with evals_path.open() as handle:
                rows = list(csv.DictReader(handle))
            data["evals"] = {
                "timestep": [int(r["timestep"]) for r in rows],
                "success_rate": [float(r["success_rate"]) for r in rows],
            }
        data["dir"] = str(eval_path.parent)
        runs.append(data)
    return runs


def _times(run: dict[str, Any], situation: str) -> list[float | None]:
    return [r["time_ms"] for r in run["diagonal"][situation]]


def learned_runs(runs: list[dict[str, Any]], variant: str, approach: str, target_velocity: str = "zero") -> list[dict]:
    """The learned planners of one design, approach and target-velocity mode, by seed.

    The residual approach's runs are taken whatever design trained them: a
    study trains it with one per target velocity (``matrix.residual_stages``'
    entries), and its column stands beside ``variant``'s in every table, its
    title naming its design (``residual_design``). Residual runs of two designs
    are an error.
    """
    chosen = [
        r for r in runs
        if r["stage"]["policy"] == "learned" and (approach == "residual" or r["stage"]["variant"] == variant)
        and r["stage"]["approach"] == approach and r["stage"]["target_velocity"] == target_velocity
    ]
    if approach == "residual":
        residual_design(chosen)
    return sorted(chosen, key=lambda r: r["stage"]["seed"])


def residual_design(runs: list[dict[str, Any]]) -> str | None:
    """The reward design of the residual approach's runs among ``runs`` (None: there are none)."""
    designs = sorted({r["stage"]["variant"] for r in runs
                      if r["stage"]["policy"] == "learned" and r["stage"]["approach"] == "residual"})
    if len(designs) > 1:
        dirs = ", ".join(sorted(str(r.get("dir", "?")) for r in runs if r["stage"]["approach"] == "residual"))
        raise DamagedInputError(f"the residual approach's runs were trained with {len(designs)} designs "
                                f"({', '.join(designs)}; {dirs}); a study trains it with one per target velocity "
                                f"(matrix.residual_stages): remove the runs of the other")
    return designs[0] if designs else None


def _baseline(runs: list[dict[str, Any]]) -> list[dict]:
    return [r for r in runs if r["stage"]["policy"] == "no_rl"]


def _bangbang(runs: list[dict[str, Any]], target_velocity: str = "zero") -> list[dict]:
    return [r for r in runs if r["stage"]["policy"] == "bangbang" and r["stage"]["target_velocity"] == target_velocity]


def _bestknown(runs: list[dict[str, Any]]) -> list[dict]:
    return [r for r in runs if r["stage"]["policy"] == "bestknown"]


def column_runs(runs: list[dict[str, Any]], variant: str, column: str) -> list[dict]:
    """The runs of one column of Tables 1-3: a learned approach of ``variant``, or a planner without RL."""
    if column == "no_rl":
        return _baseline(runs)
    if column == "bangbang":
        return _bangbang(runs)
    if column == "bestknown":
        return _bestknown(runs)
    if column in DESIGN_COLUMNS:
        approach, design = DESIGN_COLUMNS[column]
        return learned_runs(runs, design, approach)
    return learned_runs(runs, variant, column)


def diagonal_times(runs: list[dict[str, Any]], variant: str, column: str, situation: str
                   ) -> list[list[float | None]] | None:
    """Per diagonal run (a stratum: the same start and target for every planner), each seed's time in ms (None for a
    timeout), for one column of Tables 1-3; None when no run fills the column."""
    members = column_runs(runs, variant, column)
    if not members:
        return None
    per_member = [_times(m, situation) for m in members]
    count = min(len(times) for times in per_member)
    return [[times[k] for times in per_member] for k in range(count)]


def run_ratios(run: dict[str, Any], situation: str) -> list[float | None]:
    """Each run's time over its bound; None for a timeout or an eval.json from before the bound."""
    return [r["time_ms"] / r["bound_ms"] if r["time_ms"] is not None and r.get("bound_ms") else None
            for r in run["diagonal"][situation]]


def _bounds(run: dict[str, Any], situation: str) -> list[float | None]:
    return [r.get("bound_ms") for r in run["diagonal"][situation]]


def _first_bounds(candidates: list[dict[str, Any]], situation: str) -> list[float | None]:
    """The bounds of the first run that has them (eval.json files from before the bound have none)."""
    for run in candidates:
        bounds = _bounds(run, situation)
        if all(b is not None for b in bounds):
            return bounds
    return _bounds(candidates[0], situation)


def _ratio_text(ratios: list[float | None]) -> str:
    done = [r for r in ratios if r is not None]
    return f" ({sum(done) / len(done):.2f}x)" if done else ""


def _fmt(value: float | None, ratio: float | None = None) -> str:
    if value is None:
        return "timeout"
    return f"{value:.0f}" + ("" if ratio is None else f" ({ratio:.2f}x)")


def _mean_text(values: list[float | None], ratios: list[float | None] | None = None) -> str:
    done = [v for v in values if v is not None]
    if not done:
        return "all timed out"
    text = f"{sum(done) / len(done):.1f}" + _ratio_text(ratios or [])
    return text if len(done) == len(values) else f"{text} ({len(done)}/{len(values)} complete)"


def _mean_ratio(ratios: list[float | None]) -> float | None:
    done = [r for r in ratios if r is not None]
    return round(sum(done) / len(done), 4) if done else None


def _algorithm(run: dict[str, Any]) -> str:
    return run["stage"].get("algorithm", "")


def _column_title(column: str, runs: list[dict[str, Any]]) -> str:
    """The column's title; a learned column names its algorithm(s), e.g. "Without aid of control, DDPG (ms)"."""
    title = COLUMN_TITLES[column]
    if column in PLANNERS:
        return title
    names = sorted({DISPLAY_NAMES.get(_algorithm(r), _algorithm(r)) for r in runs} - {""})
    if column == "residual" and (design := residual_design(runs)):
        title = title.replace(" (ms)", f" ({design}) (ms)")  # its stages' design, which may not be the table's
    return title.replace(" (ms)", f", {'/'.join(names)} (ms)") if names else title


def comparison_table(
    runs: list[dict[str, Any]], variant: str, situation: str, columns: list[str],
    thesis_runs: dict[str, list[int]], thesis_means: dict[str, float],
) -> tuple[list[str], list[list[str]]]:
    """Rows of a thesis-layout table: one per run, a mean row, the thesis's means and our all-seed means.

    A column without a thesis counterpart (``bangbang``) gets no thesis column;
    the ``bound (ms)`` column is the runs' bound (the same start and target for
    every policy, so it is read from the first column whose runs carry it).
    """
    per_column = {column: column_runs(runs, variant, column) for column in columns}
    present = [c for c in columns if per_column[c]]
    first = {c: _times(per_column[c][0], situation) for c in present}
    ratios = {c: run_ratios(per_column[c][0], situation) for c in present}
    bounds = _first_bounds([per_column[c][0] for c in present], situation) if present else []
    n_runs = len(next(iter(first.values()))) if present else len(next(iter(thesis_runs.values()), []))
    header = ["run", BOUND_TITLE]
    for column in columns:
        header.append(_column_title(column, per_column[column]))
        if column in thesis_runs:
            header.append(f"thesis {COLUMN_TITLES[column]}")
    rows = []
    for i in range(n_runs):
        row = [str(i + 1), "" if i >= len(bounds) or bounds[i] is None else f"{bounds[i]:.0f}"]
        for column in columns:
            row.append(_fmt(first[column][i], ratios[column][i]) if column in first else ABSENT)
            if column in thesis_runs:
                thesis_value = thesis_runs[column][i] if i < len(thesis_runs[column]) else None
                row.append("" if thesis_value is None else str(thesis_value))
        rows.append(row)
    known_bounds = [b for b in bounds if b is not None]
    mean_row = ["mean", f"{sum(known_bounds) / len(known_bounds):.1f}" if known_bounds else ""]
    for column in columns:
        mean_row.append(_mean_text(first[column], ratios[column]) if column in first else ABSENT)
        if column in thesis_runs:
            mean_row.append(f"{thesis_means[column]:.1f}")
    rows.append(mean_row)
    all_seeds = ["mean, all seeds", ""]
    for column in columns:
        values = [t for run in per_column[column] for t in _times(run, situation)]
        all_ratios = [r for run in per_column[column] for r in run_ratios(run, situation)]
        seeds = len(per_column[column])
        count = "no training" if column in PLANNERS else f"{seeds} seed{'s' if seeds != 1 else ''}"
        all_seeds.append(f"{_mean_text(values, all_ratios)} [{count}]" if seeds else ABSENT)
        if column in thesis_runs:
            all_seeds.append("")
    rows.append(all_seeds)
    return header, rows


ABSENT = "absent"
"""A column's cells when no evaluated run fills it (a reduced matrix); the table's note names the stages."""
PLANNER_STAGES = {"no_rl": "baseline", "bestknown": "bestknown", "bangbang": "bangbang@zero"}
"""The DVC stage that fills each planner column of Tables 1-3."""


def filling_stages(variant: str, column: str, target_velocity: str = "zero") -> str:
    """The DVC stages (as ``study repro`` takes them) that would fill a column: one per seed for a learned one."""
    if column in PLANNER_STAGES:
        return PLANNER_STAGES[column]
    if column == "residual":  # its design is its matrix.residual_stages entry's, not the table's
        return f"evaluate_residual@<variant>-{target_velocity}-<seed>"
    if column in DESIGN_COLUMNS:  # its own design, not the table's
        column, variant = DESIGN_COLUMNS[column]
    verb = "evaluate" if target_velocity == "zero" else "evaluate_moving"
    return f"{verb}@{variant}-{column}-<seed>"


def absent_note(runs: list[dict[str, Any]], variant: str, columns: list[str]) -> str | None:
    """"Absent: ..." naming each column no run fills and the stages that would, or None when every column has runs."""
    absent = [c for c in columns if not column_runs(runs, variant, c)]
    if not absent:
        return None
    return "Absent (no evaluated run): " + "; ".join(
        f"{COLUMN_TITLES[c].removesuffix(' (ms)')}: run `study repro {filling_stages(variant, c)}`" for c in absent) + "."


def _steps_to_converge(run: dict[str, Any]) -> int | None:
    """First periodic evaluation (noise-free, fixed targets) at CONVERGED_SUCCESS; else the training curve's."""
    if "evals" in run:
        evals = run["evals"]
        return next((t for t, s in zip(evals["timestep"], evals["success_rate"], strict=True)
                     if s >= CONVERGED_SUCCESS), None)
    if "curve" in run:
        return steps_to_converge(run["curve"]["timestep"], run["curve"]["success"])
    return None


def _success(member: dict[str, Any], key: str) -> float | None:
    random = member["random_targets"]
    return random.get(key) if random["n"] else None


def _random_strata(members: list[dict[str, Any]], score: str) -> list[list[float]] | None:
    """Per random target (a stratum: the same start and target for every stage, study.scoring.evaluate), each
    member's (seed's) score: 1.0 or 0.0 for ``completed`` / ``own_completed``, time over the bound for ``ratio``
    (a timeout infinitely slow). None when the members have no random targets."""
    per_member = [m["random_targets"]["runs"] for m in members if m["random_targets"]["n"]]
    if not per_member:
        return None
    count = min(len(runs) for runs in per_member)

    def value(run: dict[str, Any]) -> float:
        if score == "ratio":
            return run["time_ms"] / run["bound_ms"] if run["completed"] and run.get("bound_ms") else math.inf
        return 1.0 if run[score] else 0.0

    return [[value(runs[k]) for runs in per_member] for k in range(count)]


def _row_means(rows: np.ndarray) -> np.ndarray:
    return rows.mean(axis=1)


def _stratified(strata: list[list[float]] | None, statistic=None) -> tuple[float | None, float | None, float | None]:
    """The statistic (default the IQM) of the strata's scores and its 95 % stratified bootstrap interval; None
    without scores. An interval of one run per stratum (a planner without training, or one seed) is the point."""
    if strata is None:
        return None, None, None
    with np.errstate(invalid="ignore"):
        point, low, high = stratified_interval(strata, statistic, seed=BOOTSTRAP_SEED)
    if all(len(stratum) == 1 for stratum in strata):
        return point, None, None
    return point, low, high


def _ablation_row(label: tuple[str, str, str, str], members: list[dict[str, Any]], trained: bool) -> tuple[list[str], dict]:
    algorithm, variant, approach, mode = label
    random_times = [_success(m, "mean_time_ms") for m in members]
    random_ratios = [_mean_ratio([r["time_ms"] / r["bound_ms"] if r["completed"] else None
                                  for r in m["random_targets"]["runs"]]) for m in members]
    converge = [_steps_to_converge(m) for m in members]
    curves = [m["evals"]["success_rate"] for m in members if m.get("evals", {}).get("success_rate")]
    best = [max(curve) for curve in curves]
    last3 = [sum(curve[-3:]) / len(curve[-3:]) for curve in curves]
    mean_times, mean_ratios, complete, total = [], [], 0, 0
    for m in members:
        times = _times(m, "right_angle")
        done = [t for t in times if t is not None]
        complete += len(done)
        total += len(times)
        mean_times.append(sum(done) / len(done) if done else None)
        mean_ratios.append(_mean_ratio(run_ratios(m, "right_angle")))
    completed = _random_strata(members, "completed")
    c_mean, c_low, c_high = _stratified(completed, _row_means)
    o_mean, o_low, o_high = _stratified(_random_strata(members, "own_completed"), _row_means)
    s_iqm = _stratified(completed)
    r_iqm = _stratified(_random_strata(members, "ratio"))
    rt_mean, _, _ = mean_and_interval(random_times)
    rr_mean, _, _ = mean_and_interval(random_ratios)
    t_mean, t_low, t_high = mean_and_interval(mean_times)
    r_mean, r_low, r_high = mean_and_interval(mean_ratios)
    reached = [c for c in converge if c is not None]
    if trained:
        converge_text = (f"{sum(reached) / len(reached):.0f}" if reached else "not reached") + (
            f" ({len(reached)}/{len(members)} seeds)" if reached and len(reached) < len(members) else "")
    else:
        converge_text = "no training"
    row = [
        variant, approach, mode, DISPLAY_NAMES.get(algorithm, algorithm) if trained else "none",
        str(len(members)) if trained else "no training",
        _interval(c_mean, c_low, c_high, "{:.2f}"),
        _interval(*s_iqm, "{:.2f}"),
        "n/a" if rt_mean is None else f"{rt_mean:.0f}" + ("" if rr_mean is None else f" ({rr_mean:.2f}x)"),
        _interval(*r_iqm, "{:.2f}x"),
        _interval(o_mean, o_low, o_high, "{:.2f}"),
        (f"{sum(best) / len(best):.2f}" if best else ("no training" if not trained else "n/a")),
        (f"{sum(last3) / len(last3):.2f}" if last3 else ("no training" if not trained else "n/a")),
        converge_text,
        _interval(t_mean, t_low, t_high, "{:.0f}"),
        _interval(r_mean, r_low, r_high, "{:.2f}x"),
        f"{complete}/{total}",
    ]
    record = {"variant": variant, "approach": approach, "target_velocity": mode, "algorithm": algorithm,
              "seeds": len(members), "success_rate": c_mean, "own_success_rate": o_mean,
              "random_mean_ms": rt_mean, "random_mean_ratio_to_bound": rr_mean,
              "success_iqm": s_iqm[0], "random_ratio_iqm": r_iqm[0],
              "best_evaluation_success": (sum(best) / len(best)) if best else None,
              "best_evaluation_per_seed": best,
              "last3_evaluation_success": (sum(last3) / len(last3)) if last3 else None,
              "steps_to_converge": converge, "diagonal_mean_ms": t_mean, "diagonal_mean_ratio_to_bound": r_mean}
    return row, record


def ablation_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[str]], list[dict[str, Any]]]:
    """Every trained stage over its seeds, then the planners without training (no RL, best known, bang-bang)."""
    groups: dict[tuple[str, str, str, str], list[dict]] = defaultdict(list)
    for run in runs:
        stage = run["stage"]
        if stage["policy"] == "learned":
            groups[(_algorithm(run), stage["variant"], stage["approach"], stage["target_velocity"])].append(run)
    header = ["variant", "approach", "target velocity", "algorithm", "seeds", "success, common criterion (95% CI)",
              "success IQM (95% CI)", "random-target time ms (x bound)", "random-target time / bound IQM (95% CI)",
              "success, own criterion (95% CI)",
              "best evaluation during training", "last 3 evaluations", "steps to converge", "diagonal time ms (95% CI)",
              "diagonal time / bound (95% CI)", "diagonal complete"]
    rows, records = [], []
    for label, members in sorted(groups.items(), key=lambda item: (item[0][1:], item[0][0])):
        row, record = _ablation_row(label, members, trained=True)
        rows.append(row)
        records.append(record)
    planners = [("no RL", "control", "zero", _baseline(runs), "no_rl"),
                ("best known planner", "direct", "zero", _bestknown(runs), "bestknown")]
    planners += [("bang-bang", "direct", mode, _bangbang(runs, mode), "bangbang") for mode in ("zero", "random")]
    for name, approach, mode, members, key in planners:
        if members:
            row, record = _ablation_row(("", name, approach, mode), members, trained=False)
            rows.append(row)
            records.append({**record, "variant": key})
    return header, rows, records


def _interval(mean: float | None, low: float | None, high: float | None, fmt: str) -> str:
    def text(value: float) -> str:  # an IQM of times is infinite when over a quarter of the runs time out
        return "inf" if math.isinf(value) else fmt.format(value)

    if mean is None:
        return "n/a"
    if low is None:
        return text(mean)
    return f"{text(mean)} ({text(low)} to {text(high)})"


def _finite(value: float | None) -> float | None:
    """metrics.json holds no infinity (JSON has none): an infinite IQM is written as null."""
    return None if value is None or math.isinf(value) else round(value, 4)


def markdown(title: str, header: list[str], rows: list[list[str]], note: str | None = None) -> str:
    lines = [f"# {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    if note:  # after the table, so the header stays where the thesis layout has it
        lines += ["", note]
    return "\n".join(lines) + "\n"


def csv_text(header: list[str], rows: list[list[str]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


TABLES = {
    "table1": ("Table 1: angle_full_path, control vs direct, angle right from the start",
               "angle_full_path", "right_angle", ["no_rl", "control", "direct", "bestknown", "bangbang"], thesis.TABLE1,
               thesis.TABLE1_MEANS),
    "table2": ("Table 2: final reward, angle right from the start",
               "final", "right_angle", ["no_rl", "control", "direct", *DESIGN_COLUMNS, "residual", "bestknown",
                                        "bangbang"],
               thesis.TABLE2, thesis.TABLE2_MEANS),
    "table3": ("Table 3: final reward, starting with the opposite angle",
               "final", "opposite_angle", ["no_rl", "control", "direct", *DESIGN_COLUMNS, "residual", "bestknown",
                                           "bangbang"],
               thesis.TABLE3, thesis.TABLE3_MEANS),
}


PASS_GOAL_RATIO = 1.15  # issue 15: the learned final within 1.15x of the bang-bang plan on every run
PASS_NOTE = ("Moving targets like receiving a pass (study/scoring/passes.py): the robot starts at rest and must be at the "
             "reception point moving at the given speed along (x) or across (y) the field, facing a passer, within "
             "the evaluation's tolerances (0.10 m, 7.5 degrees, 0.20 m/s of the target velocity), through the "
             "evaluation's perception noise; the same 10 seeded runs for every planner, each reachable under "
             "sim.reachable. Bang-bang plan: the time-optimal bang-bang trajectory's duration at the follower's "
             "limits (2.35 m/s^2, 2.5 m/s), the bang-bang bound each time is divided by (x plan); a planner may "
             "beat it by facing where it drives. Lower bound: the study's bound (no policy on this simulator is "
             "faster; study.scoring.bound). Bang-bang: the follower of that plan. Learned columns: every stage trained "
             "with random target velocities, its lowest seed; the rows beneath give every seed.")


def _pass_runs(run: dict[str, Any]) -> list[dict[str, Any]]:
    return run.get("passes", {}).get("runs", [])


def _pass_cell(record: dict[str, Any]) -> str:
    if not record["completed"]:
        return "timeout"
    return f"{record['time_ms']:.0f} ({record['time_ms'] / record['plan_ms']:.2f}x)"


def _pass_summary(members: list[dict[str, Any]]) -> dict[str, Any]:
    records = [r for m in members for r in _pass_runs(m)]
    done = [r for r in records if r["completed"]]
    plan_ratios = [r["time_ms"] / r["plan_ms"] for r in done]
    bound_ratios = [r["time_ms"] / r["bound_ms"] for r in done]
    return {"runs": len(records), "complete": len(done),
            "mean_ms": round(sum(r["time_ms"] for r in done) / len(done), 1) if done else None,
            "mean_ratio_to_plan": round(sum(plan_ratios) / len(plan_ratios), 3) if done else None,
            "worst_ratio_to_plan": round(max(plan_ratios), 3) if done else None,
            "mean_ratio_to_bound": round(sum(bound_ratios) / len(bound_ratios), 3) if done else None}


def pass_table(runs: list[dict[str, Any]]) -> tuple[list[str], list[list[str]], dict[str, Any]] | None:
    """Table 4: the pass-like runs of the bang-bang follower and every planner trained with random velocities.

    None when no evaluated run has them (no stage with random target velocities, or ``evaluate.pass_runs`` 0).
    """
    follower = [r for r in _bangbang(runs, "random") if _pass_runs(r)]
    learned = [r for r in runs if r["stage"]["policy"] == "learned" and r["stage"]["target_velocity"] == "random"
               and _pass_runs(r)]
    if not follower and not learned:
        return None
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for run in sorted(learned, key=lambda r: (r["stage"]["variant"], r["stage"]["approach"], r["stage"]["seed"])):
        groups[(run["stage"]["variant"], run["stage"]["approach"])].append(run)
    columns: list[tuple[str, list[dict[str, Any]]]] = [("bang-bang", follower)] if follower else []
    columns += [(f"{variant} {approach}, {DISPLAY_NAMES.get(_algorithm(ms[0]), _algorithm(ms[0]))}", ms)
                for (variant, approach), ms in groups.items()]
    reference = _pass_runs(columns[0][1][0])
    header = ["run", "direction", "speed (m/s)", BOUND_TITLE, "bang-bang plan (ms)"]
    header += [f"{name} (ms, x plan)" for name, _ in columns]
    rows = []
    for i, record in enumerate(reference):
        row = [str(i + 1), record["direction"], f"{record['target_speed_m_s']:.2f}", f"{record['bound_ms']:.0f}",
               f"{record['plan_ms']:.0f}"]
        for _, members in columns:
            member_runs = _pass_runs(members[0])
            row.append(_pass_cell(member_runs[i]) if i < len(member_runs) else "")
        rows.append(row)
    summaries = {name: (_pass_summary(members[:1]), _pass_summary(members)) for name, members in columns}
    n_plan = sum(r["plan_ms"] for r in reference) / len(reference)
    n_bound = sum(r["bound_ms"] for r in reference) / len(reference)

    def summary_row(label: str, cell, means: bool = False) -> list[str]:
        return [label, "", "", f"{n_bound:.1f}" if means else "", f"{n_plan:.1f}" if means else ""] + [
            cell(summaries[name][0]) for name, _ in columns]

    def ratio(value: float | None) -> str:
        return "-" if value is None else f"{value:.2f}x"

    rows.append(summary_row("complete", lambda s: f"{s['complete']}/{s['runs']}"))
    rows.append(summary_row("mean", lambda s: "-" if s["mean_ms"] is None
                            else f"{s['mean_ms']:.1f} ({s['mean_ratio_to_plan']:.2f}x)", means=True))
    rows.append(summary_row("worst x plan", lambda s: ratio(s["worst_ratio_to_plan"])))
    rows.append(summary_row("mean x lower bound", lambda s: ratio(s["mean_ratio_to_bound"])))
    seeds = {name: len(members) for name, members in columns}
    rows.append(["all seeds: complete, mean (x plan), worst", "", "", "", ""] + [
        f"{summaries[name][1]['complete']}/{summaries[name][1]['runs']}, "
        + ("-" if summaries[name][1]["mean_ms"] is None else
           f"{summaries[name][1]['mean_ms']:.1f} ({summaries[name][1]['mean_ratio_to_plan']:.2f}x), "
           f"{summaries[name][1]['worst_ratio_to_plan']:.2f}x")
        + (f" [{seeds[name]} seed{'s' if seeds[name] != 1 else ''}]" if name != "bang-bang" else " [no training]")
        for name, _ in columns])
    metrics: dict[str, Any] = {}
    for (name, members) in columns:
        key = "bangbang" if name == "bang-bang" else "_".join(name.split(",")[0].split())
        summary = summaries[name][1]
        metrics[f"table4_{key}_complete"] = summary["complete"] / summary["runs"] if summary["runs"] else None
        metrics[f"table4_{key}_mean_ms"] = summary["mean_ms"]
        metrics[f"table4_{key}_worst_ratio_to_plan"] = summary["worst_ratio_to_plan"]
        metrics[f"table4_{key}_mean_ratio_to_bound"] = summary["mean_ratio_to_bound"]
    metrics["table4_plan_mean_ms"] = round(n_plan, 1)
    return header, rows, metrics


ROUTE_VARIANT = "final"
"""The design whose learned planners routes.md times beside the planners without training."""
ROUTE_COLUMNS = ("no_rl", "bangbang", "bestknown", "control", "direct", *DESIGN_COLUMNS, "residual")
ROUTE_NOTE = ("The route benchmark's held-out routes (study/scoring/routes.py; no training, model selection or A/B "
              "reads them), every planner with target velocity zero, learned planners with the final reward (the "
              "residual approach with its stages' design, and the thesis's two approaches with time_to_go, each "
              "named in its title) over all their seeds. A cell: runs "
              "complete under the common criterion, and their mean time over each run's lower bound. IQM: the interquartile mean of time / bound over every run (a timeout slower "
              "than any) with its 95 % stratified bootstrap interval, each route a stratum. A route counts as "
              "faster when the planner's mean time / bound on it is lower, a route with a timeout counting as "
              "infinitely slow; the hand-made planners are the bang-bang follower and the best known planner.")


def route_columns(runs: list[dict[str, Any]]) -> list[route_table.Column]:
    """routes.md's columns: the planners without training, then the learned ``ROUTE_VARIANT`` of each approach."""
    columns = []
    for column in ROUTE_COLUMNS:
        members = column_runs(runs, ROUTE_VARIANT, column)
        design = residual_design(members) if column == "residual" else None
        title = COLUMN_TITLES[column].replace(" (ms)", f" ({design})" if design else "")
        columns.append((column, title, members))
    return columns


def _strata(members: list[dict[str, Any]], runs_of) -> list[list[float | None]] | None:
    """Per stratum (the k-th run of ``runs_of(member)``, the same start and target for every planner), the times of
    every member; None without members."""
    if not members or not all(runs_of(m) for m in members):
        return None
    per_member = [runs_of(m) for m in members]
    count = min(len(r) for r in per_member)
    return [[r[k]["time_ms"] for r in per_member] for k in range(count)]


def _route_strata(members: list[dict[str, Any]]) -> list[list[float | None]] | None:
    """Per held-out route, the times of every member's runs on it; None without route runs."""
    if not members or not all(m.get("routes", {}).get("runs") for m in members):
        return None
    strata: dict[str, list[float | None]] = {}
    for member in members:
        for run in member["routes"]["runs"]:
            strata.setdefault(run["route"], []).append(run["time_ms"])
    return list(strata.values())


def planner_times(runs: list[dict[str, Any]]) -> findings.PlannerTimes:
    """The learned ``final`` planners' and the hand-made planners' times, per setting and stratum, for the
    [planner] finding (``findings.hand_made_row``)."""
    zero = {c: column_runs(runs, ROUTE_VARIANT, c) for c in (*findings.LEARNED_PLANNERS, *findings.HAND_MADE_PLANNERS)}
    moving = {c: learned_runs(runs, ROUTE_VARIANT, c, "random") for c in findings.LEARNED_PLANNERS}
    moving["bangbang"] = _bangbang(runs, "random")
    settings = {f"diagonal {s}": {c: _strata(m, lambda r, s=s: r["diagonal"][s]) for c, m in zero.items()}
                for s in ("right_angle", "opposite_angle")}
    settings["random targets"] = {c: _strata(m, lambda r: r["random_targets"]["runs"]) for c, m in zero.items()}
    settings["routes"] = {c: _route_strata(m) for c, m in zero.items()}
    settings["passes"] = {c: _strata(m, _pass_runs) for c, m in moving.items()}
    return {setting: {c: strata for c, strata in planners.items() if strata}
            for setting, planners in settings.items()}


def bench_metrics(bench_path: Path | None) -> dict[str, Any]:
    """The default config's time-to-solve figures from ``python -m study.tools.bench train --out`` (if run)."""
    if bench_path is None or not bench_path.is_file():
        return {}
    try:
        report = json.loads(bench_path.read_text())
        tasks = report["tasks"]
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ValueError(f"{bench_path} is not a study.tools.bench train report ({error}); rerun the bench") from None
    metrics: dict[str, Any] = {}
    for task, configs in tasks.items():
        for config_name in ("default", "sb3_defaults"):
            figures = configs.get(config_name)
            if figures is not None:
                key = task.replace("-", "_")
                metrics[f"time_to_solve_s_{key}_{config_name}"] = figures.get("time_to_solve_s")
                metrics[f"train_agent_steps_per_s_{key}_{config_name}"] = figures.get("agent_steps_per_s")
    return metrics


def write_tables(runs_dir: Path, out_dir: Path, metrics_path: Path, bench_path: Path | None = None) -> dict[str, Any]:
    """Build every table from the evaluated runs; write them and metrics.json (with the bench's figures if given)."""
    runs = evaluated_runs(runs_dir)
    outputs: dict[str, str] = {}
    absences: list[str] = []
    metrics: dict[str, Any] = bench_metrics(bench_path)
    for name, (title, variant, situation, columns, thesis_runs, thesis_means) in TABLES.items():
        header, rows = comparison_table(runs, variant, situation, columns, thesis_runs, thesis_means)
        absent = absent_note(runs, variant, columns)
        if absent is not None:
            absences.append(f"{name}: {absent}")
        outputs[f"{name}.md"] = markdown(title, header, rows, RATIO_NOTE if absent is None else f"{absent} {RATIO_NOTE}")
        outputs[f"{name}.csv"] = csv_text(header, rows)
        for column in columns:
            chosen = column_runs(runs, variant, column)
            values = [t for run in chosen for t in _times(run, situation) if t is not None]
            metrics[f"{name}_{column}_mean_ms"] = round(sum(values) / len(values), 1) if values else None
            ratios = [r for run in chosen for r in run_ratios(run, situation)]
            metrics[f"{name}_{column}_mean_ratio_to_bound"] = _mean_ratio(ratios)
        firsts = [chosen[0] for column in columns if (chosen := column_runs(runs, variant, column))]
        bounds = [b for b in _first_bounds(firsts, situation) if b is not None] if firsts else []
        metrics[f"{name}_bound_mean_ms"] = round(sum(bounds) / len(bounds), 1) if bounds else None
    passes = pass_table(runs)
    if passes is not None:
        header, rows, pass_metrics = passes
        outputs["table4.md"] = markdown("Table 4: moving targets like receiving a pass", header, rows, PASS_NOTE)
        outputs["table4.csv"] = csv_text(header, rows)
        metrics.update(pass_metrics)
    else:  # written anyway, so an old Table 4 never stands beside new tables
        absent = (f"Absent (no evaluated run with pass-like runs): run `study repro bangbang@random "
                  f"{filling_stages('final', 'control', 'random')} {filling_stages('final', 'direct', 'random')}`.")
        absences.append(f"table4: {absent}")
        outputs["table4.md"] = f"# Table 4: moving targets like receiving a pass\n\n{absent}\n"
        outputs["table4.csv"] = csv_text(["run"], [])
    on_routes = route_table.route_table(route_columns(runs))
    if on_routes is not None:
        header, rows, route_metrics = on_routes
        outputs["routes.md"] = markdown("Routes off the diagonal: the held-out route benchmark", header, rows,
                                        ROUTE_NOTE)
        outputs["routes.csv"] = csv_text(header, rows)
        metrics.update(route_metrics)
    else:  # written anyway, so an old route table never stands beside new tables
        absent = "Absent (no evaluated run timed the held-out routes): set evaluate.route_runs above 0 and rerun."
        absences.append(f"routes: {absent}")
        outputs["routes.md"] = f"# Routes off the diagonal: the held-out route benchmark\n\n{absent}\n"
        outputs["routes.csv"] = csv_text(["route"], [])
    header, rows, records = ablation_table(runs)
    outputs["ablation.md"] = markdown("Ablation: every stage over its seeds", header, rows, ABLATION_NOTE)
    outputs["ablation.csv"] = csv_text(header, rows)
    for record in records:
        key = f"{record['variant']}_{record['approach']}_{record['target_velocity']}"
        metrics[f"success_rate_{key}"] = record["success_rate"]
        metrics[f"own_success_rate_{key}"] = record["own_success_rate"]
        metrics[f"random_ratio_to_bound_{key}"] = record["random_mean_ratio_to_bound"]
        metrics[f"success_iqm_{key}"] = _finite(record["success_iqm"])
        metrics[f"random_ratio_iqm_{key}"] = _finite(record["random_ratio_iqm"])
        if record.get("best_evaluation_success") is not None:
            metrics[f"best_evaluation_success_{key}"] = record["best_evaluation_success"]
            metrics[f"last3_evaluation_success_{key}"] = record["last3_evaluation_success"]
        metrics[f"diagonal_ratio_to_bound_{key}"] = record["diagonal_mean_ratio_to_bound"]
    finding_rows = findings.findings_rows(records, lambda variant, column, situation: diagonal_times(
        runs, variant, column, situation))
    finding_rows.append(findings.hand_made_row(planner_times(runs)))
    outputs["findings.md"] = markdown("The thesis's findings, checked", findings.HEADER, finding_rows, findings.NOTE)
    outputs["findings.csv"] = csv_text(findings.HEADER, finding_rows)
    for filename, text in outputs.items():
        write_text(out_dir / filename, text)
    write_text(metrics_path, json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    for line in absences:  # a reduced matrix: every table is written, these columns marked absent
        print(line, file=sys.stderr)
    return metrics


def evaluated_runs(runs_dir: Path) -> list[dict[str, Any]]:
    """``load_runs``, refusing a directory with no evaluated run: tables and figures of nothing would overwrite the
    committed ones with empty ones."""
    runs = load_runs(runs_dir)
    if not runs:
        raise MissingResultsError(f"{runs_dir} holds no evaluated run (no */eval.json); run the study first "
                                  f"(study repro), or pass the runs directory with --runs")
    return runs
