"""How many of tests/sim/test_free_flight.py's runs fly, and how many part from Chipmunk's frames without the
broad phase's replay: ``python results/bench/free_flight_runs.py`` from the repository root.

Runs the test file's own runs (40 random runs of 300 steps and 150 drives at corners and goals, each with a
colliding and a ghost ball), with and without ``World._catch_up``'s replay of the last reinsertion, and prints
per kind how many runs differ from a world stepped by Chipmunk alone and how many steps were flown. Figures for
docs/performance.md ("Free flight"); no stage reads it.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "sim"))

import test_free_flight as runs  # noqa: E402  the test file's runs, not a copy

from sim.world import World  # noqa: E402


def count(kind: str, seeds: int, steps: int, ball_collides: bool) -> tuple[int, int]:
    differ = flown = 0
    for seed in range(seeds):
        flying, stepping = runs.twin_worlds(ball_collides)
        make = runs.corner_run if kind == "corner" else runs.random_run
        differ += runs.first_difference(flying, stepping, *make(seed, ball_collides)) is not None
        flown += flying.free_flight_steps
    return differ, flown


def main() -> int:
    replaying = World._catch_up
    for replay in (True, False):
        World._catch_up = replaying if replay else runs._catch_up_without_replay
        for kind, seeds, steps in (("random", 40, 300), ("corner", 150, runs.CornerDriver.steps)):
            for ball_collides in (True, False):
                differ, flown = count(kind, seeds, steps, ball_collides)
                print(f"{'with' if replay else 'without'} the replay, {kind} runs, "
                      f"{'colliding' if ball_collides else 'ghost'} ball: {differ} of {seeds} differ; "
                      f"{flown} of {seeds * steps} steps flown")
    World._catch_up = replaying
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
