"""Table 4's runs: moving targets that look like receiving a pass.

A receiver in SSL meets the ball at a point, moving, facing where the ball
comes from. Each run here (``evaluate.pass_runs`` of them, the same for every
planner) starts the robot at rest at a uniform point and heading, and asks it
to be at a reception point moving at 1.0-2.0 m/s, along the field (run 0, 2,
...: the velocity along +-x) or across it (run 1, 3, ...: along +-y), facing a
passer at a uniform point of the field. Everything is drawn from the run's own
seed (``evaluate.seed + PASS_SEED_OFFSET + i``); a draw that the feasibility
filter (``sim.reachable``, at the evaluation's time limit) rejects, or whose
reception point is nearer the start than ``PASS_MIN_DISTANCE_M``, is drawn
again from the same generator, so the set is fixed by the seed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.entities import Robot, Target
from sim.field import Field
from sim.reachable import ReachableTargets

PASS_SEED_OFFSET = 20_000
"""Pass run i uses seed ``evaluate.seed + PASS_SEED_OFFSET + i``, apart from the diagonal's and the random targets'."""
PASS_SPEED_M_S = (1.0, 2.0)
"""The reception speed is uniform in this range."""
PASS_INSET_M = 0.3
"""Start and reception points keep this far inside the field lines."""
PASS_MIN_DISTANCE_M = 1.0
"""The reception point is at least this far from the start: a run, not a shuffle."""
MAX_DRAWS = 1000


class PassRun(NamedTuple):
    """One pass-like run: where the robot starts and the state it must reach."""

    start: Robot
    target: Target
    direction: str
    """``along`` (velocity along x) or ``across`` (along y)."""
    plan_s: float
    """The time-optimal bang-bang trajectory's duration from ``start`` to ``target`` (the filter's arrival time)."""


def _point(rng: np.random.Generator, field: Field) -> tuple[float, float]:
    return (float(rng.uniform(-field.half_length_m + PASS_INSET_M, field.half_length_m - PASS_INSET_M)),
            float(rng.uniform(-field.half_width_m + PASS_INSET_M, field.half_width_m - PASS_INSET_M)))


def pass_run(seed: int, index: int, field: Field, reachable: ReachableTargets) -> PassRun:
    """Pass run ``index`` drawn from ``seed`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    direction = "along" if index % 2 == 0 else "across"
    for _ in range(MAX_DRAWS):
        sx, sy = _point(rng, field)
        start = Robot(0, False, sx, sy, float(rng.uniform(-math.pi, math.pi)))
        x, y = _point(rng, field)
        passer_x, passer_y = _point(rng, field)
        speed = float(rng.uniform(*PASS_SPEED_M_S))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        v_x, v_y = (sign * speed, 0.0) if direction == "along" else (0.0, sign * speed)
        target = Target(x, y, math.atan2(passer_y - y, passer_x - x), v_x, v_y)
        if math.hypot(x - sx, y - sy) < PASS_MIN_DISTANCE_M or math.hypot(passer_x - x, passer_y - y) <= 0.5:
            continue
        plan_s = reachable.arrival_s(start, target)
        if plan_s is not None:
            return PassRun(start, target, direction, plan_s)
    raise RuntimeError(f"no reachable pass run in {MAX_DRAWS} draws from seed {seed}")  # pragma: no cover
