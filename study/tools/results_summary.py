"""The summary tables of docs/results.md and the README, printed from a study's committed tables and metrics.

The pages quote the study's figures; this prints them from ``results/tables/*.csv`` and
``results/metrics.json`` so that a new study's pages are copied, never retyped:

    python -m study.tools.results_summary                     # the committed results/
    python -m study.tools.results_summary --results /tmp/fresh2/results

Three Markdown tables: Tables 1-3 on the diagonal (docs/results.md), the ablation's success by design and
approach (docs/results.md), and the README's headline table. Reads only; writes nothing; in no stage.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path

from study.report.tables import COLUMN_TITLES, DESIGN_COLUMNS

PROG = "python -m study.tools.results_summary"
TABLE_SITUATIONS = {"table1": "`angle_full_path`, angle right from the start", "table2": "`final`, angle right from "
                    "the start", "table3": "`final`, opposite angle"}
PLANNER_TITLES = ("Without RL (ms)", "Best known planner (ms)", "Bang-bang (ms)")
THESIS_DESIGNS = ("initial", "angle_adjust_radius", "angle_none", "angle_full_path", "velocity_tolerance",
                  "velocity_reward", "velocity_terminal", "final")
OUR_DESIGNS = ("time_to_go",)
"""Ours, not the thesis's: an ablation row only where the study trained it."""
DESIGNS = THESIS_DESIGNS + OUR_DESIGNS


def read_csv(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        return list(csv.reader(handle))


def _learned_title(header: list[str], prefix: str) -> str:
    return next(title for title in header if title.startswith(prefix) and not title.startswith("thesis"))


RESIDUAL = "Residual over the follower"
"""The residual approach's column title prefix: its columns and rows appear only where a study has them."""


def _has_residual(tables: Path) -> bool:
    return any(title.startswith(RESIDUAL) for title in read_csv(tables / "table2.csv")[0])


TIME_TO_GO = {key: COLUMN_TITLES[key].removesuffix(" (ms)") for key in DESIGN_COLUMNS}
"""The thesis's approaches with ``time_to_go`` (study.report.tables.DESIGN_COLUMNS): metric key and column title
prefix. Their columns appear only where a study has them."""


def _time_to_go_titles(header: list[str]) -> dict[str, str | None]:
    """Each ``TIME_TO_GO`` column's title in a table's header (None where the table lacks it)."""
    return {key: next((t for t in header if t.startswith(prefix)), None) for key, prefix in TIME_TO_GO.items()}


def _has_time_to_go(tables: Path) -> bool:
    """Whether Table 2 has a ``TIME_TO_GO`` column with runs (a reduced matrix marks its cells ``absent``)."""
    rows = read_csv(tables / "table2.csv")
    return any(title is not None and rows[-1][rows[0].index(title)] != "absent"
               for title in _time_to_go_titles(rows[0]).values())


def _trained_design(metrics: dict, mode: str) -> str | None:
    """The design the residual approach trained with for ``mode`` (its matrix.residual_stages entries'), from the
    metrics' ``success_rate_`` keys; None where the study has no residual run of ``mode``."""
    suffix = f"_residual_{mode}"
    return next((key.removeprefix("success_rate_").removesuffix(suffix) for key in metrics
                 if key.startswith("success_rate_") and key.endswith(suffix)), None)


def _residual_design(metrics: dict, mode: str) -> str:
    """``_trained_design``, ``final`` where the study has no residual run of ``mode``."""
    return _trained_design(metrics, mode) or "final"


def _designs(metrics: dict) -> str:
    """The residual column's design: one, or the one at rest and the one with moving targets where a study has
    residual runs of both and they differ."""
    design, moving_design = _residual_design(metrics, "zero"), _trained_design(metrics, "random")
    return f"`{design}`" if moving_design in (None, design) else f"`{design}` (moving targets: `{moving_design}`)"


def _all_seeds(cell: str) -> tuple[str, str]:
    """'4318.8 (1.27x) [2 seeds]' -> ('4318.8 (1.27x)', '2 seeds'); a partial one keeps its '(k/n complete)'."""
    match = re.fullmatch(r"(.*?) \[(.*)\]", cell)
    return (match.group(1), match.group(2)) if match else (cell, "")


def diagonal_rows(tables: Path, metrics: dict) -> list[str]:
    """docs/results.md's Tables 1-3 summary: bound, then each column's all-seed mean (ours / thesis)."""
    residual, time_to_go = _has_residual(tables), _has_time_to_go(tables)
    lines = ["| table | situation | lower bound (ms) | no RL (ms), ours / thesis | with control (ms), ours / thesis | "
             "single component (ms), ours / thesis | "
             + ("`time_to_go`, with control (ms) | `time_to_go`, single component (ms) | " if time_to_go else "")
             + ("residual over the follower (ms) | " if residual else "")
             + "best known planner (ms) | bang-bang (ms) |",
             "|---|---|---|---|---|---|---|---|" + ("---|" * (residual + 2 * time_to_go))]
    for name, situation in TABLE_SITUATIONS.items():
        rows = read_csv(tables / f"{name}.csv")
        header, mean, every = rows[0], rows[-2], rows[-1]
        runs = len(rows) - 3  # the header, the mean row and the all-seeds row aside

        def column(title: str, learned: bool = False) -> str:
            value, seeds = _all_seeds(every[header.index(title)])
            thesis = f"thesis {title.split(',')[0]}{' (ms)' if ',' in title else ''}"
            ours = value
            if learned and seeds.endswith(("seed", "seeds")) and "complete" not in value:
                count = int(seeds.split()[0]) * runs
                ours = f"{value}, {count} of {count}"
            return ours + (f" / {mean[header.index(thesis)]}" if thesis in header else (" / -" if learned or
                                                                                        "RL" in title else ""))

        control = _learned_title(header, "With aid of control")
        direct = _learned_title(header, "Without aid of control")
        extra = ""
        if time_to_go:
            extra += "".join(f"{column(title, True).removesuffix(' / -') if title else '-'} | "
                             for title in _time_to_go_titles(header).values())
        if residual:
            title = next((t for t in header if t.startswith(RESIDUAL)), None)
            extra += f"{column(title, True).removesuffix(' / -') if title else '-'} | "
        lines.append(f"| {name[-1]} | {situation} | {metrics.get(f'{name}_bound_mean_ms')} | "
                     f"{column('Without RL (ms)')} | {column(control, True)} | {column(direct, True)} | {extra}"
                     f"{column('Best known planner (ms)')} | {column('Bang-bang (ms)')} |")
    return lines


def ablation_rows(tables: Path) -> list[str]:
    """docs/results.md's ablation summary: common success (own; best / last three evaluations) per design."""
    rows = read_csv(tables / "ablation.csv")
    header = rows[0]
    records = {(r[0], r[1], r[2]): dict(zip(header, r, strict=True)) for r in rows[1:]}

    def first(value: str) -> str:
        return value.split(" (")[0]

    def cell(record: dict | None) -> str:
        if record is None:
            return "-"
        return (f"{first(record['success, common criterion (95% CI)'])} "
                f"({first(record['success, own criterion (95% CI)'])}; {record['best evaluation during training']} / "
                f"{record['last 3 evaluations']})")

    lines = ["| design | control | direct |", "|---|---|---|"]
    for design in DESIGNS:
        if design in OUR_DESIGNS and not any((design, a, "zero") in records for a in ("control", "direct")):
            continue
        lines.append(f"| `{design}` | {cell(records.get((design, 'control', 'zero')))} | "
                     f"{cell(records.get((design, 'direct', 'zero')))} |")
    moving = [d for d in DESIGNS if (d, "control", "random") in records or (d, "direct", "random") in records]
    for design in moving:
        lines.append(f"| `{design}`, random target velocity | {cell(records.get((design, 'control', 'random')))} | "
                     f"{cell(records.get((design, 'direct', 'random')))} |")

    def planner(name: str, approach: str, mode: str = "zero") -> str:
        record = records.get((name, approach, mode))
        if record is None:
            return "-"
        time, _, ratio = record["random-target time ms (x bound)"].partition(" ")
        return f"{first(record['success, common criterion (95% CI)'])} at {time} ms {ratio}".rstrip()

    lines.append(f"| no RL / best known planner / bang-bang follower (no training) | {planner('no RL', 'control')} / - / - | "
                 f"- / {planner('best known planner', 'direct')} / {planner('bang-bang', 'direct')}; "
                 f"{planner('bang-bang', 'direct', 'random')} with random target velocities |")
    return lines


def headline_rows(tables: Path, metrics: dict) -> list[str]:
    """The README's headline table: Tables 2-3, the random targets, and Table 4, for ``final``."""
    residual, time_to_go = _has_residual(tables), _has_time_to_go(tables)
    design, moving_design = _residual_design(metrics, "zero"), _residual_design(metrics, "random")
    lines = ["| | lower bound | no RL | `final`, with control | `final`, single component | "
             + ("`time_to_go`, with control | `time_to_go`, single component | " if time_to_go else "")
             + (f"{_designs(metrics)}, residual over the follower | " if residual else "")
             + "best known planner | "
             "bang-bang follower |", "|---|---|---|---|---|---|---|" + ("---|" * (residual + 2 * time_to_go))]

    def optional(text: str) -> str:
        """A residual cell where the study has the residual approach, else nothing."""
        return f"{text} | " if residual else ""

    def designed(cells: list[str]) -> str:
        """The two ``time_to_go`` cells where the study has them, else nothing."""
        return "".join(f"{text} | " for text in cells) if time_to_go else ""

    for name, label in (("table2", "diagonal, angle right from the start"), ("table3", "diagonal, opposite angle")):
        rows = read_csv(tables / f"{name}.csv")
        header, mean, every = rows[0], rows[-2], rows[-1]

        def cell(title: str) -> str:
            value = _all_seeds(every[header.index(title)])[0].replace(" (", ", ").replace("x)", "x")
            thesis = f"thesis {title.split(',')[0]}{' (ms)' if ',' in title else ''}"
            return value + (f"; thesis {mean[header.index(thesis)]}" if thesis in header else "")

        lines.append(f"| [{name.replace('table', 'Table ')}](results/tables/{name}.md), {label} | "
                     f"{metrics.get(f'{name}_bound_mean_ms')} | {cell('Without RL (ms)')} | "
                     f"{cell(_learned_title(header, 'With aid of control'))} | "
                     f"{cell(_learned_title(header, 'Without aid of control'))} | "
                     f"{designed([cell(t) if t else '-' for t in _time_to_go_titles(header).values()])}"
                     f"{optional(cell(_learned_title(header, RESIDUAL)) if residual else '')}"
                     f"{cell('Best known planner (ms)')} | "
                     f"{cell('Bang-bang (ms)')} |")

    def random(key: str) -> str:
        success, ratio = metrics.get(f"success_rate_{key}"), metrics.get(f"random_ratio_to_bound_{key}")
        if success is None:
            return "-"
        return f"{success:.2f}" + ("" if ratio is None else f", {ratio:.2f}x")

    lines.append("| [ablation](results/tables/ablation.md), random targets at rest: success, time x bound | - | "
                 f"{random('no_rl_control_zero')} | {random('final_control_zero')} | {random('final_direct_zero')} | "
                 f"{designed([random('time_to_go_control_zero'), random('time_to_go_direct_zero')])}"
                 f"{optional(random(f'{design}_residual_zero'))}"
                 f"{random('bestknown_direct_zero')} | {random('bangbang_direct_zero')} |")

    def moving(key: str) -> str:
        success = metrics.get(f"success_rate_{key}")
        return "-" if success is None else f"{success:.2f}"

    lines.append("| [ablation](results/tables/ablation.md), random moving targets: success | - | - | "
                 f"{moving('final_control_random')} | {moving('final_direct_random')} | "
                 f"{designed(['-', '-'])}{optional(moving(f'{moving_design}_residual_random'))}- | {moving('bangbang_direct_random')} |")
    table4 = tables / "table4.csv"
    rows = read_csv(table4) if table4.is_file() else []
    if len(rows) > 1:
        header, every = rows[0], rows[-1]

        def passes(prefix: str) -> str:
            title = next((t for t in header if t.startswith(prefix)), None)
            if title is None:
                return "-"
            complete, _, rest = every[header.index(title)].partition(", ")
            if "(" not in rest:  # no pass-like run complete: no mean
                return f"{complete}, -"
            return f"{complete}, {rest.split('(')[1].split(')')[0]}"

        lines.append("| [Table 4](results/tables/table4.md), pass-like runs: complete, mean x bang-bang plan | - | - | "
                     f"{passes('final control')} | {passes('final direct')} | {designed(['-', '-'])}{optional(passes(f'{moving_design} residual'))}"
                     f"- | {passes('bang-bang (ms')} |")
    if metrics.get("routes_compared"):
        def route(key: str) -> str:
            complete, ratio = metrics.get(f"routes_{key}_complete"), metrics.get(f"routes_{key}_mean_ratio_to_bound")
            if complete is None:
                return "-"
            return f"{complete:.2f}" + ("" if ratio is None else f", {ratio:.2f}x")

        lines.append(f"| [routes](results/tables/routes.md), {metrics['routes_compared']} held-out routes: complete, "
                     f"mean time x bound | - | {route('no_rl')} | {route('control')} | {route('direct')} | "
                     f"{designed([route(key) for key in TIME_TO_GO])}{optional(route('residual'))}{route('bestknown')} | {route('bangbang')} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"),
                        help="a study's results/ directory (tables/ and metrics.json)")
    args = parser.parse_args(argv)
    from study.tools import inputs

    def body() -> int:
        tables = args.results / "tables"
        metrics = inputs.json_mapping("--results", args.results / "metrics.json",
                                     "pass a study's results/ directory (study tables writes metrics.json)")
        for name in ("table1", "table2", "table3", "ablation"):
            inputs.input_file("--results", tables / f"{name}.csv", "pass a study's results/ directory")
        print("## Tables 1 to 3 (docs/results.md)\n")
        print("\n".join(diagonal_rows(tables, metrics)))
        print("\n## The ablation's success (docs/results.md)\n")
        print("\n".join(ablation_rows(tables)))
        print("\n## Headline results (README.md)\n")
        print("\n".join(headline_rows(tables, metrics)))
        return 0

    return inputs.run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
