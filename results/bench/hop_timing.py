"""When the planners of a study meet the heading and the position on the held-out hops with a half turn.

    .venv/bin/python results/bench/hop_timing.py [RUNS_DIR]   # default results/runs, a study's trained stages

Reads the runs.mcap of the no-RL stage and of every seed of `final` (control, direct) and `time_to_go` (control) at
rest: per planner, the mean completion time of the 4 held-out hops' runs, the first logged state with the heading
within the evaluation's tolerance (0.1309 rad) and the position within 0.10 m, and the largest logged |omega|.
The no-RL stage logs every 25 ms tick, a learned stage every decision (200 ms): its first times are up to 200 ms
late and its peak omega a sample. Then, for `final` with control, where its angle offsets lean while the heading is
still out of its tolerance (docs/defaults.md section 40).
"""

import math
import sys

import study.tools  # noqa: F401  first: pins the CPU code path as in every study process

import numpy as np

from study.scoring.logs import read_log, read_summary

HOPS = "route/held_out/hop_half_turn"
HEADING_TOLERANCE_RAD = 0.1309  # evaluate.angle_tolerance_rad
DISTANCE_TOLERANCE_M = 0.10  # evaluate.distance_tolerance_m
PLANNERS = [("no RL", ["baseline"]), ("control final", [f"final-control-zero-{i}" for i in range(5)]),
            ("direct final", [f"final-direct-zero-{i}" for i in range(5)]),
            ("control time_to_go", [f"time_to_go-control-zero-{i}" for i in range(5)])]


def wrapped(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def hop_traces(path):
    """The held-out hops' runs of one stage's runs.mcap, read as arrays."""
    names = [name for name in read_summary(path).runs if name.startswith(HOPS)]
    return read_log(path, names).traces.values()


def timings(path):
    """Per run: arrival, first logged state with the heading and with the position in tolerance, peak |omega|."""
    out = []
    for t in hop_traces(path):
        distance = np.hypot(t.x - t.target[:, 0], t.y - t.target[:, 1])
        heading_error = np.abs(wrapped(t.theta - t.target[:, 2]))

        def first(mask, t=t):
            return t.time_ms[np.argmax(mask)] if mask.any() else np.nan

        out.append((t.time_ms[-1], first(heading_error < HEADING_TOLERANCE_RAD),
                    first(distance < DISTANCE_TOLERANCE_M), np.abs(t.v_theta).max()))
    return np.array(out)


def offsets_towards_heading(path):
    """Per decision while the heading is still out of its tolerance: the control target's angle offset from the
    target, signed so that positive lies towards the robot's heading (it shrinks the angle error Algorithm 1 turns
    by, and raises the speed its speed law allows)."""
    values = []
    for t in hop_traces(path):
        error = wrapped(t.theta - t.target[:, 2])
        offset = wrapped(t.control_target[:, 2] - t.target[:, 2])
        keep = (np.abs(error) > HEADING_TOLERANCE_RAD) & np.isfinite(offset)
        values.extend((offset * np.sign(error))[keep].tolist())
    return np.array(values)


def main(argv):
    runs = (argv[0] if argv else "results/runs").rstrip("/") + "/"
    for label, stages in PLANNERS:
        a = np.concatenate([timings(runs + stage + "/runs.mcap") for stage in stages])
        print(f"{label:20s} runs {len(a):3d} done {np.mean(a[:, 0]):6.0f} ms  heading in tol {np.nanmean(a[:, 1]):6.0f} ms"
              f"  position in tol {np.nanmean(a[:, 2]):6.0f} ms  peak |omega| {np.mean(a[:, 3]):5.2f} rad/s (logged states)")
    offsets = np.concatenate([offsets_towards_heading(runs + f"final-control-zero-{i}/runs.mcap") for i in range(5)])
    print(f"control final: angle offset towards the heading, decisions out of heading tolerance {len(offsets)}: "
          f"mean {offsets.mean():+.3f} rad, {np.mean(offsets > 0):.0%} positive")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
