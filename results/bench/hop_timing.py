"""When the planners of a study meet the heading and the position on the held-out hops with a half turn.

    .venv/bin/python results/bench/hop_timing.py [RUNS_DIR]   # default results/runs, a study's trained stages

Reads the runs.mcap of the no-RL stage and of every seed of `final` (control, direct) and `time_to_go` (control) at
rest: per planner, the mean completion time of the 4 held-out hops' runs, the first logged state with the heading
within the evaluation's tolerance (0.1309 rad) and the position within 0.10 m, and the largest logged |omega|.
The no-RL stage logs every 25 ms tick, a learned stage every decision (200 ms): its first times are up to 200 ms
late and its peak omega a sample.
"""
import study.tools
import math, sys, numpy as np
from study.scoring.logs import read_log, read_summary
def rows(path):
    s = read_summary(path)
    names = [n for n in s.runs if n.startswith("route/held_out/hop_half_turn")]
    log = read_log(path, names)
    out = []
    for n in names:
        t = log.traces[n]
        d = np.hypot(t.x - t.target[:,0], t.y - t.target[:,1])
        a = np.abs((t.theta - t.target[:,2] + math.pi) % (2*math.pi) - math.pi)
        first = lambda m: t.time_ms[np.argmax(m)] if m.any() else np.nan
        out.append((t.time_ms[-1], first(a < 0.1309), first(d < 0.10), np.abs(t.v_theta).max()))
    return np.array(out)
R = (sys.argv[1] if len(sys.argv) > 1 else "results/runs").rstrip("/") + "/"
for label, dirs in [("no RL", ["baseline"]), ("control final", [f"final-control-zero-{i}" for i in range(5)]),
                    ("direct final", [f"final-direct-zero-{i}" for i in range(5)]),
                    ("control time_to_go", [f"time_to_go-control-zero-{i}" for i in range(5)])]:
    a = np.concatenate([rows(R + d + "/runs.mcap") for d in dirs])
    print(f"{label:20s} runs {len(a):3d} done {np.mean(a[:,0]):6.0f} ms  heading in tol {np.nanmean(a[:,1]):6.0f} ms  position in tol {np.nanmean(a[:,2]):6.0f} ms  peak |omega| {np.mean(a[:,3]):5.2f} rad/s (logged states)")


def braking_offsets(path):
    """Per decision while the heading is still out of its tolerance: the control target's angle offset from the
    target, signed so that positive lies towards the robot's heading (it shrinks the angle error Algorithm 1 turns
    by, and raises the speed its speed law allows)."""
    s = read_summary(path)
    names = [n for n in s.runs if n.startswith("route/held_out/hop_half_turn")]
    log = read_log(path, names)
    values = []
    for n in names:
        t = log.traces[n]
        error = (t.theta - t.target[:, 2] + math.pi) % (2 * math.pi) - math.pi
        offset = (t.control_target[:, 2] - t.target[:, 2] + math.pi) % (2 * math.pi) - math.pi
        keep = (np.abs(error) > 0.1309) & np.isfinite(offset)
        values.extend((offset * np.sign(error))[keep].tolist())
    return np.array(values)


offsets = np.concatenate([braking_offsets(R + f"final-control-zero-{i}/runs.mcap") for i in range(5)])
print(f"control final: angle offset towards the heading, decisions out of heading tolerance {len(offsets)}: "
      f"mean {offsets.mean():+.3f} rad, {np.mean(offsets > 0):.0%} positive")
