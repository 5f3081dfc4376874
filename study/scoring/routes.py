"""The route benchmark: fixed, seeded routes off the diagonal, in a tuning half and a held-out half.

The diagonal is one route, and the study's random targets are uniform; a planner tuned on them may
still be slow where SSL robots spend their time. These routes cover five kinds, each drawn from its
own seed, to a target at rest:

* ``long``: across most of the field, at least ``LONG_MIN_M``, any start and target heading;
* ``hop_half_turn``: a short hop (``HOP_M``) whose target heading is turned by 150-180 degrees;
* ``sideways``: travel at 75-105 degrees to the robot's heading, which the target keeps;
* ``near_wall``: along a field line, start and target ``NEAR_WALL_M`` inside it;
* ``u_turn``: the target behind the robot (travel at 150-180 degrees to its heading), facing back.

Two halves with disjoint seeds: the **tuning** routes, which an A/B or a planner search may read,
and the **held-out** routes, which no training, model selection or A/B choice ever reads; the
evaluation times every planner on the held-out half. ``routes(half, field, reachable)`` is fixed by
its arguments: a draw outside the field (``INSET_M``) or, with a filter, unreachable in its time
limit, is drawn again from the same generator, as ``study.scoring.passes`` does.

Every evaluate stage times its planner on the held-out half (``study.scoring.evaluate.route_runs``,
``results/tables/routes.md``); the A/B probes (``study.tools.probe``) and ``study.tools.strategy_oracle``
read the tuning half.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.entities import Robot, Target
from sim.field import Field
from sim.reachable import ReachableTargets

KINDS = ("long", "hop_half_turn", "sideways", "near_wall", "u_turn")
HALVES = {"tuning": 30_000, "held_out": 40_000}
"""Each half's seed word: route i of kind k in half h is drawn from ``default_rng([HALVES[h], k, i])``."""
ROUTES_PER_KIND = 4
INSET_M = 0.25
"""Start and target keep this far inside the field lines."""
LONG_MIN_M = 4.5
HOP_M = (0.5, 1.2)
SIDEWAYS_M = (1.5, 3.0)
NEAR_WALL_M = 0.3
NEAR_WALL_LENGTH_M = (1.5, 3.5)
U_TURN_M = (1.5, 3.0)
MAX_DRAWS = 1000


class Route(NamedTuple):
    name: str
    """``<half>/<kind>/<i>``."""
    kind: str
    half: str
    start: Robot
    target: Target


def _wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


def _uniform_point(rng: np.random.Generator, field: Field) -> tuple[float, float]:
    return (float(rng.uniform(-field.half_length_m + INSET_M, field.half_length_m - INSET_M)),
            float(rng.uniform(-field.half_width_m + INSET_M, field.half_width_m - INSET_M)))


def _offset(rng: np.random.Generator, field: Field, distance: tuple[float, float], direction: float
            ) -> tuple[float, float, float, float]:
    """A start uniform on the field and the point ``distance`` away along ``direction``: (sx, sy, x, y)."""
    sx, sy = _uniform_point(rng, field)
    length = float(rng.uniform(*distance))
    return sx, sy, sx + length * math.cos(direction), sy + length * math.sin(direction)


def _draw(kind: str, rng: np.random.Generator, field: Field) -> tuple[Robot, Target]:
    heading = float(rng.uniform(-math.pi, math.pi))
    if kind == "long":
        sx, sy = _uniform_point(rng, field)
        x, y = _uniform_point(rng, field)
        theta = float(rng.uniform(-math.pi, math.pi))
    elif kind == "hop_half_turn":
        sx, sy, x, y = _offset(rng, field, HOP_M, float(rng.uniform(-math.pi, math.pi)))
        theta = _wrap(heading + float(rng.choice([-1.0, 1.0])) * math.radians(float(rng.uniform(150.0, 180.0))))
    elif kind == "sideways":
        side = float(rng.choice([-1.0, 1.0])) * math.radians(float(rng.uniform(75.0, 105.0)))
        sx, sy, x, y = _offset(rng, field, SIDEWAYS_M, heading + side)
        theta = heading
    elif kind == "near_wall":
        along_x = bool(rng.integers(2))
        sign = float(rng.choice([-1.0, 1.0]))
        length = float(rng.uniform(*NEAR_WALL_LENGTH_M)) * float(rng.choice([-1.0, 1.0]))
        if along_x:
            sy = y = sign * (field.half_width_m - NEAR_WALL_M)
            sx = float(rng.uniform(-field.half_length_m + INSET_M, field.half_length_m - INSET_M))
            x = sx + length
        else:
            sx = x = sign * (field.half_length_m - NEAR_WALL_M)
            sy = float(rng.uniform(-field.half_width_m + INSET_M, field.half_width_m - INSET_M))
            y = sy + length
        theta = float(rng.uniform(-math.pi, math.pi))
    elif kind == "u_turn":
        behind = float(rng.choice([-1.0, 1.0])) * math.radians(float(rng.uniform(150.0, 180.0)))
        sx, sy, x, y = _offset(rng, field, U_TURN_M, heading + behind)
        theta = _wrap(heading + math.pi)
    else:  # pragma: no cover - route() checks the kind
        raise ValueError(f"unknown route kind {kind!r}; valid: {', '.join(KINDS)}")
    return Robot(0, False, sx, sy, heading), Target(x, y, theta)


def _accepted(start: Robot, target: Target, field: Field, kind: str, reachable: ReachableTargets | None) -> bool:
    if not (field.contains(start.x, start.y, INSET_M) and field.contains(target.x, target.y, INSET_M)):
        return False
    if kind == "long" and math.hypot(target.x - start.x, target.y - start.y) < LONG_MIN_M:
        return False
    return reachable is None or reachable.arrival_s(start, target) is not None


def route(half: str, kind: str, index: int, field: Field, reachable: ReachableTargets | None = None) -> Route:
    """Route ``index`` of ``kind`` in ``half``, fixed by its seed (see the module docstring)."""
    if half not in HALVES:
        raise ValueError(f"unknown half {half!r}; valid: {', '.join(HALVES)}")
    if kind not in KINDS:
        raise ValueError(f"unknown route kind {kind!r}; valid: {', '.join(KINDS)}")
    rng = np.random.default_rng([HALVES[half], KINDS.index(kind), index])
    for _ in range(MAX_DRAWS):
        start, target = _draw(kind, rng, field)
        if _accepted(start, target, field, kind, reachable):
            return Route(f"{half}/{kind}/{index}", kind, half, start, target)
    raise RuntimeError(f"no {kind} route in {MAX_DRAWS} draws on this field; is the field smaller than the route?")


def routes(half: str, field: Field, reachable: ReachableTargets | None = None,
           per_kind: int = ROUTES_PER_KIND) -> list[Route]:
    """Every route of ``half``: ``per_kind`` of each kind, in ``KINDS`` order."""
    return [route(half, kind, index, field, reachable) for kind in KINDS for index in range(per_kind)]
