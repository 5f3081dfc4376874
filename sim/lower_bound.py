"""A true lower bound on the time to reach a target state on this simulator.

Any policy, learned or not, drives a robot whose translational acceleration
never exceeds ``A`` (its norm, in any direction relative to any heading, at
any speed, with any rotation: ``sim.limits.measure_envelope``) and whose speed
never exceeds the command's cap ``V``. Project the motion onto the unit vector
``e`` from the start position towards the target: ``s = e . (p - p0)`` obeys
``|s''| <= A`` and ``|s'| <= V``. A run completes when the distance is within
the tolerance ``r`` (so ``s >= d - r``, ``d`` the start distance) and the speed
error within ``tol`` (so ``s'`` lies within ``tol`` of ``e . v_target``). The
least time in which the one-dimensional double integrator, starting at
``s' = e . v0``, can cover ``d - r`` and end with such an ``s'`` is therefore a
lower bound for every policy on this simulator, and so is the time to change
the velocity itself by ``|v0 - v_target| - tol`` at ``A``; the bound is the
larger of the two.

What it leaves out, each of which can only make real runs slower: the turn to
the target heading and the heading tolerance; that the acceleration is lower
in most directions than its largest value (2.27 to 3.46 m/s^2 on rSim's robot);
the sideways part of the motion; that completion is checked once per 25 ms
tick. The bang-bang trajectory of ``sim.bangbang`` is a plan a follower can
drive, not a bound: with the direction-dependent limits a planner may beat it
(by facing where it goes), but no planner can beat this.
"""

from __future__ import annotations

import math

from sim.entities import Robot, Target

BISECTION_STEPS = 80
"""Halvings of the time bracket: far below a microsecond."""


def _farthest_m(time_s: float, u: float, w: float, max_acceleration: float, max_speed: float) -> float:
    """The farthest a 1D double integrator gets in ``time_s`` from speed ``u`` to end speed ``w``.

    Full acceleration to a peak, then full deceleration to ``w``, cruising at
    ``max_speed`` if the peak would exceed it; requires |w - u| <= a t.
    """
    a = max_acceleration
    peak = 0.5 * (a * time_s + u + w)
    if peak <= max_speed:
        return (2.0 * peak * peak - u * u - w * w) / (2.0 * a)
    cruise_s = time_s - (2.0 * max_speed - u - w) / a
    return (2.0 * max_speed * max_speed - u * u - w * w) / (2.0 * a) + max_speed * cruise_s


def travel_bound_s(
    distance_m: float, start_speed_m_s: float, end_speed_range_m_s: tuple[float, float],
    max_acceleration_m_s2: float, max_speed_m_s: float,
) -> float:
    """Least time to cover ``distance_m`` along a line, ending with a speed inside the range.

    Speeds are along the line (negative: away from the target); the start speed
    and the range are clipped to the speed limit. ``inf`` if the range cannot be
    reached at all.
    """
    a, v = max_acceleration_m_s2, max_speed_m_s
    if not (a > 0.0 and v > 0.0 and math.isfinite(a) and math.isfinite(v)):
        raise ValueError(f"limits must be positive and finite, got a={a!r}, v={v!r}")
    u = max(-v, min(v, start_speed_m_s))
    low, high = max(-v, end_speed_range_m_s[0]), min(v, end_speed_range_m_s[1])
    if low > high:
        return math.inf
    if distance_m <= 0.0 and low <= u <= high:
        return 0.0

    def reach(time_s: float) -> float:
        # The farthest end position at this time; larger end speeds go farther, so take the largest reachable.
        w = min(high, u + a * time_s)
        if w < max(low, u - a * time_s):
            return -math.inf
        return _farthest_m(time_s, u, w, a, v)

    upper = 1.0
    while reach(upper) < distance_m:
        upper *= 2.0
        if upper > 1e6:  # pragma: no cover - a positive acceleration always gets there
            return math.inf
    lower = 0.0
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (lower + upper)
        if reach(middle) >= distance_m:
            upper = middle
        else:
            lower = middle
    return upper


def lower_bound_s(
    start: Robot, target: Target, distance_tolerance_m: float, speed_tolerance_m_s: float,
    max_acceleration_m_s2: float, max_speed_m_s: float,
) -> float:
    """No policy reaches ``target`` from ``start`` sooner than this, s (see the module docstring)."""
    dx, dy = target.x - start.x, target.y - start.y
    distance = math.hypot(dx, dy)
    velocity_change = math.hypot(target.v_x - start.v_x, target.v_y - start.v_y)
    velocity_bound = max(0.0, velocity_change - speed_tolerance_m_s) / max_acceleration_m_s2
    if distance <= distance_tolerance_m:
        return velocity_bound
    e_x, e_y = dx / distance, dy / distance
    along_target = e_x * target.v_x + e_y * target.v_y
    travel = travel_bound_s(
        distance - distance_tolerance_m,
        e_x * start.v_x + e_y * start.v_y,
        (along_target - speed_tolerance_m_s, along_target + speed_tolerance_m_s),
        max_acceleration_m_s2, max_speed_m_s,
    )
    return max(travel, velocity_bound)
