"""Where a logged run came close to its target before it arrived, and which tolerance it missed there.

``python -m study.tools.near_misses results/runs/final-direct-random-0/runs.mcap [--run pass/5 ...] [--within 0.4]``

A slow moving-target run has mostly been near its target already: it passed
the reception point once, or rode beside it, missing one of the evaluation's
three tolerances (distance, heading, speed error; ``evaluate.*_tolerance_*``),
and then looped back. This prints, for each run asked for (default: every
run in the file), each close approach: a step where the distance to the target is a local minimum below
``--within`` metres, with the position error split along the target's velocity
(``ahead``, positive in front of the target; along its heading when it stands)
and across it (``side``), the speed error, the heading error, and the
tolerances it misses. The last step (where a complete run arrived) is not a
miss and is not listed.

It reads the log alone (``study.scoring.logs``) and ``--params``'s tolerances: no
model, no simulator. The log holds the state at each decision (every
``env.action_repeat`` ticks) and the completion tick; the criterion is checked
every tick, so a run may come closer between two logged steps than it shows.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from sim.arrival import Tolerances, arrival_errors
from sim.entities import Robot, Target
from study.scoring import logs
from study.errors import StudyError

DEFAULT_WITHIN_M = 0.4
"""Four times the thesis's distance tolerance: near enough that the run was arriving, not passing by."""

CRITERIA = ("distance", "heading", "speed")

CROSSING_SPEED_ERROR_M_S = 1.0
"""A close approach at a speed error above this (five times the thesis's 0.20 m/s) is a crossing: the robot runs
through the target's path against or across its motion, and must come round again; below it, a near arrival."""


@dataclass(frozen=True)
class CloseApproach:
    """One local minimum of the distance to the target, with the errors at that step."""

    step: int
    time_ms: float
    distance_m: float
    ahead_m: float
    """Position error along the target's velocity (its heading when it stands): positive ahead of the target."""
    side_m: float
    """Position error across it, positive to the left."""
    speed_error_m_s: float
    heading_error_rad: float

    def missed(self, tolerances: Tolerances) -> tuple[str, ...]:
        """The criteria (``CRITERIA``) this step does not meet."""
        errors = (self.distance_m, self.heading_error_rad, self.speed_error_m_s)
        return tuple(name for name, error, tolerance in zip(CRITERIA, errors, tolerances, strict=True)
                     if error > tolerance)


def _state(trace: logs.RunTrace, step: int) -> tuple[Robot, Target]:
    robot = Robot(0, False, float(trace.x[step]), float(trace.y[step]), float(trace.theta[step]),
                  float(trace.v_x[step]), float(trace.v_y[step]))
    x, y, theta, v_x, v_y = (float(value) for value in trace.target[step])
    return robot, Target(x, y, theta, v_x, v_y)


def close_approaches(trace: logs.RunTrace, within_m: float = DEFAULT_WITHIN_M) -> list[CloseApproach]:
    """The run's close approaches before its last step, in time order."""
    if not (within_m > 0.0 and math.isfinite(within_m)):
        raise StudyError(f"--within must be a positive distance in metres, got {within_m!r}")
    steps = len(trace.x)
    states = [_state(trace, step) for step in range(steps)]
    all_errors = [arrival_errors(robot, target) for robot, target in states]
    distances = [errors.distance_m for errors in all_errors]
    found = []
    for step in range(1, steps - 1):
        d = distances[step]
        if d >= within_m or d > distances[step - 1] or d > distances[step + 1]:
            continue
        robot, target = states[step]
        errors = all_errors[step]
        speed = math.hypot(target.v_x, target.v_y)
        u_x, u_y = (target.v_x / speed, target.v_y / speed) if speed > 0.0 else (math.cos(target.theta),
                                                                                   math.sin(target.theta))
        e_x, e_y = robot.x - target.x, robot.y - target.y
        found.append(CloseApproach(step, float(trace.time_ms[step]), d, e_x * u_x + e_y * u_y, -e_x * u_y + e_y * u_x,
                                   errors.speed_m_s, errors.angle_rad))
    return found


def report_lines(log: logs.Log, tolerances: Tolerances, within_m: float = DEFAULT_WITHIN_M) -> list[str]:
    """Print-ready lines: per run its outcome and close approaches, then how often each criterion was missed."""
    header = (f"{log.path}: stage {log.study.get('stage', '?')}; tolerances {tolerances.distance_m:g} m, "
              f"{math.degrees(tolerances.angle_rad):.1f} degrees, {tolerances.speed_m_s:g} m/s; "
              f"close approaches within {within_m:g} m, at the logged decision steps")
    lines = [header]
    counts: Counter[str] = Counter()
    alone: Counter[str] = Counter()  # approaches that missed this criterion and no other
    approaches_in_all = crossings = runs_with = 0
    for name, trace in log.traces.items():
        outcome = f"complete at {float(trace.time_ms[-1]):.0f} ms" if trace.completed else "timeout"
        found = close_approaches(trace, within_m)
        lines.append(f"{name}: {outcome}, {len(found)} close approach{'es' if len(found) != 1 else ''} before")
        runs_with += bool(found)
        for approach in found:
            missed = approach.missed(tolerances)
            counts.update(missed)
            if len(missed) == 1:
                alone.update(missed)
            approaches_in_all += 1
            crossings += approach.speed_error_m_s > CROSSING_SPEED_ERROR_M_S
            lines.append(f"  {approach.time_ms:7.0f} ms  distance {approach.distance_m:.3f} m (ahead "
                         f"{approach.ahead_m:+.3f}, side {approach.side_m:+.3f})  speed error "
                         f"{approach.speed_error_m_s:.2f} m/s  heading error "
                         f"{math.degrees(approach.heading_error_rad):5.1f} deg  missed: "
                         f"{', '.join(missed) or 'none at this step'}")
    if approaches_in_all:
        lines.append(f"{runs_with} of {len(log.traces)} runs came close before their end: {approaches_in_all} close "
                     f"approaches, {crossings} of them crossings (speed error above "
                     f"{CROSSING_SPEED_ERROR_M_S:g} m/s), {approaches_in_all - crossings} near arrivals")
        lines.append(f"{approaches_in_all} close approaches; missed " + ", ".join(
            f"{name} {counts[name]}" for name in CRITERIA) + "; missed only " + ", ".join(
            f"{name} {alone[name]}" for name in CRITERIA))
    return lines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m study.tools.near_misses", description=__doc__.split("\n\n")[0])
    parser.add_argument("file", type=Path, help="a runs.mcap, e.g. results/runs/final-direct-random-0/runs.mcap")
    parser.add_argument("--run", action="append", default=None,
                        help="a run to read, e.g. pass/5 (repeatable; default: every run)")
    parser.add_argument("--within", type=float, default=DEFAULT_WITHIN_M,
                        help=f"a close approach is a local minimum of the distance below this (m; {DEFAULT_WITHIN_M})")
    parser.add_argument("--params", type=Path, default=Path("params.yaml"),
                        help="params.yaml whose evaluate.*_tolerance_* are the criterion")
    parser.add_argument("--profile", default=None, help="the params profile (default: params.yaml's own)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from study.config import load

    try:
        if not (args.within > 0.0 and math.isfinite(args.within)):  # before the log is read
            raise StudyError(f"--within must be a positive distance in metres, got {args.within!r}; "
                             f"pass e.g. --within {DEFAULT_WITHIN_M}")
        if args.file.is_dir():
            raise StudyError(f"{args.file} is a directory; name a trajectory log in it, e.g. {args.file / 'runs.mcap'}")
        tolerances = load(args.params, args.profile).evaluation_tolerances()
        log = logs.read_log(args.file, args.run)
        lines = report_lines(log, tolerances, args.within)
    except StudyError as error:
        print(f"python -m study.tools.near_misses: {error}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
