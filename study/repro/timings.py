"""Figures of a ``study repro`` run: ``python -m study.repro.timings [SUMMARY] [--jobs N ...] [--locks A B]``.

Reads the driver's ``results/logs/repro-ray.json`` or ``results/logs/repro-local.json`` and prints the
wall time, the commands' time, each kind of stage's median and, for Ray, the per-stage overheads
(worker side: unpacking and packing; driver side: placing and recording).
With ``--jobs``, a local run's chains are scheduled again on that many cores, as the local backend
queues them (in its order, each to the first free core), from the stage times this run measured:
what the same study would take on a machine with more cores of the same speed. It is an estimate:
stages that share a machine's memory and caches may run slower there.
With ``--locks``, also compares the outputs two ``dvc.lock`` files record, stage by stage (a run
with ``--backend local`` against one with ``--backend ray``). The README's "On a cluster" figures
come from it.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import yaml

from study.errors import DamagedInputError, StudyError


def summary_lines(summary: dict) -> list[str]:
    timings = summary["timings"]
    commands = [t["command_s"] for t in timings.values()]
    worker = [t["task_s"] - t["command_s"] for t in timings.values() if "task_s" in t]
    record = [t["record_s"] for t in timings.values() if "record_s" in t]
    where = f"locally, {summary['jobs']} at a time" if summary.get("backend") == "local" else "on Ray"
    lines = [f"wall {summary['wall_s']:.1f} s, {len(timings)} stages {where}, commands {sum(commands):.1f} s in all"]
    if worker:
        lines.append(f"worker unpack + pack per stage: median {statistics.median(worker):.3f} s, max {max(worker):.3f} s")
    if record:
        lines.append(f"driver place + dvc commit per stage: median {statistics.median(record):.2f} s, "
                     f"max {max(record):.2f} s")
    for kind in sorted({name.partition("@")[0] for name in timings}):
        times = [t["command_s"] for name, t in timings.items() if name.partition("@")[0] == kind]
        lines.append(f"{kind}: command median {statistics.median(times):.1f} s ({min(times):.1f}-{max(times):.1f}), "
                     f"{len(times)} stages")
    return lines


def projected_wall_s(summary: dict, jobs: int) -> float:
    """A local run's chains, in its queue order, each to the core that frees first, then what ran after them."""
    if "chains" not in summary:
        raise ValueError("--jobs needs a local run's summary (results/logs/repro-local.json): it lists the chains")
    timings = summary["timings"]
    missing = [stage for chain in summary["chains"] for stage in chain if stage not in timings]
    if missing:
        raise ValueError(f"the summary has no time for {len(missing)} stages ({', '.join(missing[:3])}...): the run "
                         "did not finish; project from a finished run")
    free_at = [0.0] * jobs
    for chain in summary["chains"]:
        core = free_at.index(min(free_at))
        free_at[core] += sum(timings[stage]["command_s"] for stage in chain)
    queued = {stage for chain in summary["chains"] for stage in chain}
    return max(free_at) + sum(t["command_s"] for stage, t in timings.items() if stage not in queued)


def projection_lines(summary: dict, jobs: list[int]) -> list[str]:
    lines = []
    for count in jobs:
        wall = projected_wall_s(summary, count)
        ran = f"; it ran on {count} in {summary['wall_s']:.0f} s" if count == summary.get("jobs") else ""
        lines.append(f"{count} cores: {wall:.0f} s ({wall / 60:.1f} min) projected from this run's stage times{ran}")
    return lines


def compare_locks(first: Path, second: Path) -> list[str]:
    return compare_stages(yaml.safe_load(first.read_text())["stages"], yaml.safe_load(second.read_text())["stages"])


def compare_stages(a: dict, b: dict) -> list[str]:
    """Two dvc.lock files' ``stages``: how many stages record the same outputs."""
    differ = sorted(name for name in set(a) | set(b) if a.get(name, {}).get("outs") != b.get(name, {}).get("outs"))
    return [f"{len(set(a) | set(b))} stages, outputs identical in {len(set(a) | set(b)) - len(differ)}"
            + (f"; differ: {', '.join(differ)}" if differ else "")]


PROG = "python -m study.repro.timings"
SUMMARY_FIX = "name a study repro summary, e.g. results/logs/repro-local.json or repro-ray.json (run study repro first)"
LOCK_FIX = "name two dvc.lock files"


def _lock_stages(path: Path) -> dict:
    from study.tools import inputs

    stages = inputs.yaml_mapping("--locks", path, LOCK_FIX).get("stages")
    if not isinstance(stages, dict):
        raise DamagedInputError(f"--locks {path} has no 'stages' mapping; {LOCK_FIX}")
    return stages


def _lines(args: argparse.Namespace) -> list[str]:
    """Every line to print, every input read and checked before the first is printed."""
    from study.tools import inputs

    summary = inputs.json_mapping("summary", args.summary, SUMMARY_FIX, keys=("wall_s", "timings"))
    for count in args.jobs or []:
        if count < 1:
            raise StudyError(f"--jobs must be at least 1, got {count}; pass a core count of 1 or more")
    locks = [_lock_stages(path) for path in args.locks or []]
    try:
        lines = summary_lines(summary)
    except (KeyError, TypeError, ValueError, AttributeError, statistics.StatisticsError) as error:
        raise DamagedInputError(f"summary {args.summary} is damaged ({type(error).__name__}: {error}); "
                                f"{SUMMARY_FIX}") from None
    if args.jobs:
        try:
            lines += projection_lines(summary, args.jobs)
        except ValueError as error:
            raise DamagedInputError(f"summary {args.summary}: {error}") from None
    if locks:
        lines += compare_stages(*locks)
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("summary", nargs="?", type=Path, default=Path("results/logs/repro-local.json"),
                        help="a run's summary (default results/logs/repro-local.json; Ray's: repro-ray.json)")
    parser.add_argument("--jobs", nargs="+", type=int, metavar="N",
                        help="project a local run's wall time on N cores (each N at least 1)")
    parser.add_argument("--locks", nargs=2, type=Path, metavar=("A", "B"), help="two dvc.lock files to compare")
    args = parser.parse_args(argv)
    try:
        lines = _lines(args)
    except StudyError as error:  # exits 2 as argparse's errors do
        parser.exit(2, f"{PROG}: {error}\n")
    for line in lines:
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
