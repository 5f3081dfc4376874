"""Figures of a ``study repro --backend ray`` run: ``python -m study.repro.timings [SUMMARY] [--locks A B]``.

Reads the driver's ``results/logs/repro-ray.json`` and prints the wall time, the commands' time and
the per-stage overheads (worker side: unpacking and packing; driver side: placing and recording).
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


def summary_lines(summary: dict) -> list[str]:
    timings = summary["timings"]
    commands = [t["command_s"] for t in timings.values()]
    worker = [t["task_s"] - t["command_s"] for t in timings.values()]
    record = [t["record_s"] for t in timings.values() if "record_s" in t]
    lines = [f"wall {summary['wall_s']:.1f} s, {len(timings)} stages on Ray, commands {sum(commands):.1f} s in all"]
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


def compare_locks(first: Path, second: Path) -> list[str]:
    a = yaml.safe_load(first.read_text())["stages"]
    b = yaml.safe_load(second.read_text())["stages"]
    differ = sorted(name for name in set(a) | set(b) if a.get(name, {}).get("outs") != b.get(name, {}).get("outs"))
    return [f"{len(set(a) | set(b))} stages, outputs identical in {len(set(a) | set(b)) - len(differ)}"
            + (f"; differ: {', '.join(differ)}" if differ else "")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study.repro.timings", description=__doc__.splitlines()[0])
    parser.add_argument("summary", nargs="?", type=Path, default=Path("results/logs/repro-ray.json"))
    parser.add_argument("--locks", nargs=2, type=Path, metavar=("A", "B"), help="two dvc.lock files to compare")
    args = parser.parse_args(argv)
    if not args.summary.exists():
        parser.error(f"{args.summary} not found: run study repro --backend ray first, or name the file")
    for line in summary_lines(json.loads(args.summary.read_text())):
        print(line)
    if args.locks:
        for line in compare_locks(*args.locks):
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
