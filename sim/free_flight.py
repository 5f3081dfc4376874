"""Free flight: the test and bookkeeping that let ``sim.world`` step a lone robot in Python.

While a robot can touch nothing, Chipmunk's ``cpSpaceStep`` does two things to
it: ``cpBodyUpdatePosition`` (``p += (v + v_bias) dt``, ``a += (w + w_bias) dt``,
both biases zero without contacts) and ``cpBodyUpdateVelocity``
(``v = v damping + (gravity + f / m) dt``, ``w = w damping + t / I dt``, with
damping ``1.0 ** dt`` and gravity zero here). ``World`` repeats those
operations on the same doubles in Python, which gives the same bits and skips
the calls into Chipmunk (about 2-3 us a substep on these machines,
docs/performance.md). Two things make that exact rather than close:

* **No contact may happen in the step**: ``Clearance`` is a lower bound of the
  gap between the robot and every wall, and the robot can move at most
  ``n |v| dt + A dt^2 n (n - 1) / 2`` in ``n`` substeps, with ``A`` the drive's
  largest linear acceleration (``max_linear_acceleration_m_s2``). A contact
  that ended just before would still hold cached impulses in Chipmunk for
  ``collision_persistence`` steps, so ``World`` also waits that many quiet
  substeps after any possible contact.
* **The broad phase must end as Chipmunk's would**: Chipmunk keeps each moving
  shape in a box tree under a box enlarged by a tenth (the C float ``0.1f``) of
  its size and of its velocity, and reinserts it when its box leaves that one.
  When it is reinserted decides in which order two contacts at once are
  solved. ``LeafBox`` follows that box, and ``World`` replays the last
  reinsertion of a flight before Chipmunk steps again.

Pure functions and small classes over floats; nothing here calls pymunk.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sim.field import Field

FAT_BOX_FRACTION = float(np.float32(0.1))
"""Chipmunk's cpBBTree ``GetBB``: ``0.1f``, a C float widened to a double (0.10000000149...)."""
ACCELERATION_SLACK = 1.01
"""Margin on the drive's largest acceleration: rounding in the force and its rotation."""
CLEARANCE_SLACK_M = 1e-6
"""Margin on the gap a flight needs, for rounding in the positions."""
FAR_AWAY_M = 1.0e4
"""Where ``World`` parks a robot's shape to make Chipmunk reinsert it on the next reindex."""

Segment = tuple[tuple[float, float], tuple[float, float], float]
"""A wall: its two end points and its radius (half its thickness), in m."""


def max_linear_acceleration_m_s2(torque_rows: Sequence[Sequence[float]], torque_limit_n_m: float) -> float:
    """The largest |<a_x, a_y>| the drive can deliver, with ``ACCELERATION_SLACK``; inf if it has no bound.

    The drive scales every request until no wheel's torque ``row . <a_x, a_y, alpha>``
    exceeds the limit, so what it delivers lies in the polytope ``|R a| <= limit``.
    The farthest point of a bounded polytope is a vertex: three rows at their
    limit, of either sign. Rows of less than full rank leave the polytope
    unbounded, and the answer is inf (no flight: the bound means nothing).
    """
    rows = np.asarray(torque_rows, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 3 or np.linalg.matrix_rank(rows) < 3:
        return math.inf
    largest = 0.0
    count = len(rows)
    for i in range(count):
        for j in range(i + 1, count):
            for k in range(j + 1, count):
                subset = rows[[i, j, k]]
                if abs(np.linalg.det(subset)) < 1e-12:
                    continue
                for signs in np.ndindex(2, 2, 2):
                    limits = torque_limit_n_m * (2.0 * np.asarray(signs) - 1.0)
                    vertex = np.linalg.solve(subset, limits)
                    if np.all(np.abs(rows @ vertex) <= torque_limit_n_m * (1.0 + 1e-9)):
                        largest = max(largest, math.hypot(vertex[0], vertex[1]))
    return largest * ACCELERATION_SLACK


def reach_m(speed_m_s: float, acceleration_m_s2: float, substep_s: float, substeps: int) -> float:
    """How far a body at ``speed_m_s`` can get in ``substeps`` position updates (``p += v dt`` then ``v += a dt``)."""
    return substeps * speed_m_s * substep_s + acceleration_m_s2 * substep_s**2 * substeps * (substeps - 1) / 2


def _distance_to_segment_m(x: float, y: float, segment: Segment) -> float:
    (ax, ay), (bx, by), _ = segment
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((x - ax) * dx + (y - ay) * dy) / length2))
    return math.hypot(x - (ax + t * dx), y - (ay + t * dy))


class Clearance:
    """The gap, in m, between a point and the nearest wall surface (its distance minus the wall's radius).

    ``walls`` are the field's segments as ``sim.world`` builds them. A point
    with ``|x|`` at most the goal line's has its nearest goal walls at a goal
    post or the goal's back, which makes the common case a few comparisons
    (``tests/sim/test_free_flight.py`` checks it against measuring every
    segment, which the rest of the field does).
    """

    def __init__(self, field: Field, walls: Sequence[Segment]) -> None:
        self.walls = tuple(walls)
        self._outer_x = field.wall_half_length_m
        self._outer_y = field.wall_half_width_m
        self._goal_line_x = field.half_length_m
        self._goal_back_x = field.half_length_m + field.goal_depth_m
        self._post_y = field.goal_width_m / 2
        self._radius = self.walls[0][2]
        if any(radius != self._radius for _, _, radius in self.walls):
            raise ValueError("Clearance needs walls of one thickness")

    def gap_m(self, x: float, y: float) -> float:
        ax, ay = abs(x), abs(y)
        if ax > self._goal_line_x:
            return self.exact_gap_m(x, y)
        gap = self._outer_x - ax
        side = self._outer_y - ay
        if side < gap:
            gap = side
        beside = ay - self._post_y
        post = math.hypot(self._goal_line_x - ax, beside)
        if post < gap:
            gap = post
        back = math.hypot(self._goal_back_x - ax, beside if beside > 0.0 else 0.0)
        if back < gap:
            gap = back
        return gap - self._radius

    def exact_gap_m(self, x: float, y: float) -> float:
        """``gap_m`` by measuring every wall."""
        return min(_distance_to_segment_m(x, y, wall) for wall in self.walls) - self._radius


class LeafBox:
    """The box Chipmunk's dynamic tree holds for one circle, updated as ``cpBBTree``'s ``LeafUpdate`` does.

    ``update`` takes the circle's centre after a position update and the
    velocity it moved with (Chipmunk's velocity update comes later in the
    step): if the circle's box has left the held one, the held box becomes the
    circle's box enlarged by ``FAT_BOX_FRACTION`` of its size and velocity,
    and ``update`` returns True (Chipmunk reinserted the shape).
    """

    __slots__ = ("bottom", "left", "radius_m", "right", "top")

    def __init__(self, radius_m: float, x: float = 0.0, y: float = 0.0, v_x: float = 0.0, v_y: float = 0.0) -> None:
        self.radius_m = radius_m
        self.refit(x, y, v_x, v_y)

    def refit(self, x: float, y: float, v_x: float, v_y: float) -> None:
        """The box of a fresh insertion (``GetBB``): as when a shape is added to a space."""
        r = self.radius_m
        left, bottom, right, top = x - r, y - r, x + r, y + r
        grow_x = (right - left) * FAT_BOX_FRACTION
        grow_y = (top - bottom) * FAT_BOX_FRACTION
        push_x, push_y = v_x * FAT_BOX_FRACTION, v_y * FAT_BOX_FRACTION
        # cpfmin(a, b) is (a < b) ? a : b, cpfmax(a, b) is (a > b) ? a : b
        self.left = left + (-grow_x if -grow_x < push_x else push_x)
        self.bottom = bottom + (-grow_y if -grow_y < push_y else push_y)
        self.right = right + (grow_x if grow_x > push_x else push_x)
        self.top = top + (grow_y if grow_y > push_y else push_y)

    def contains(self, x: float, y: float) -> bool:
        """Whether the circle at ``x, y`` still lies in the held box (``cpBBContainsBB``)."""
        r = self.radius_m
        return self.left <= x - r and self.right >= x + r and self.bottom <= y - r and self.top >= y + r

    def update(self, x: float, y: float, v_x: float, v_y: float) -> bool:
        if self.contains(x, y):
            return False
        self.refit(x, y, v_x, v_y)
        return True
