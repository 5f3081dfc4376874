"""How long an evaluate stage takes to get its actor: ``python -m study.tools.load_bench MODEL.zip [--repeats N]``.

Each round starts two fresh processes (the order alternating), as an evaluate
stage starts: one imports torch and SB3 and loads the model (``load_model``,
then ``NumpyActor.from_model``: the way before study/policy/saved.py), the
other reads the actor from the zip (``read_actor``). Each reports its own wall
time from before its first import of the study to the actor in hand. Prints
the medians, their ratio and whether both actors are the same bytes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

PROG = "python -m study.tools.load_bench"

CHILD = """
import hashlib, json, sys, time
start = time.perf_counter()
path, way = sys.argv[1], sys.argv[2]
if way == "sb3":
    from study.policy.actor import NumpyActor
    from study.policy.algorithms import load_model
    actor = NumpyActor.from_model(load_model(path))
else:
    from study.policy.saved import read_actor
    actor = read_actor(path).actor
seconds = time.perf_counter() - start
digest = hashlib.sha256(b"".join(w.tobytes() + b.tobytes() for w, b in actor.layers)
                        + actor.low.tobytes() + actor.high.tobytes()).hexdigest()
print(json.dumps({"seconds": seconds, "digest": digest}))
"""

WAYS = ("sb3", "zip")


def child(path: Path, way: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), way], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="a model.zip, e.g. results/runs/final-direct-zero-0/model.zip")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved rounds (default 5)")
    args = parser.parse_args(argv)
    if not args.model.is_file():
        print(f"{PROG}: {args.model} not found; name a trained model.zip", file=sys.stderr)
        return 2
    if args.repeats < 1:
        print(f"{PROG}: --repeats must be at least 1", file=sys.stderr)
        return 2
    seconds: dict[str, list[float]] = {way: [] for way in WAYS}
    digests: dict[str, set[str]] = {way: set() for way in WAYS}
    for round_index in range(args.repeats):
        for way in (WAYS if round_index % 2 == 0 else WAYS[::-1]):
            result = child(args.model, way)
            seconds[way].append(result["seconds"])
            digests[way].add(result["digest"])
    medians = {way: statistics.median(values) for way, values in seconds.items()}
    report = {"model": str(args.model), "repeats": args.repeats,
              "median_s": {way: round(value, 3) for way, value in medians.items()},
              "rounds_s": {way: [round(v, 3) for v in values] for way, values in seconds.items()},
              "zip_vs_sb3": round(medians["zip"] / medians["sb3"], 3),
              "same_actor": len(digests["sb3"] | digests["zip"]) == 1}
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
