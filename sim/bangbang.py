"""Time-optimal bang-bang trajectories: the physical limit any planner is measured against.

Reference section 4. Per axis the robot is a double integrator with
``|a| <= a_max`` and ``|v| <= v_max``; its time-optimal motion from
(s0, v0) to (s1, v1) is *bang-bang*: full acceleration one way, an optional
cruise at the speed limit, full acceleration the other way. The two field axes
are tied together as TIGERs Mannheim do (Sumatra's ``BangBangTrajectory2D``):
an angle alpha in [0, pi/2] gives x ``cos(alpha)`` of both limits and y
``sin(alpha)``, so the planned velocity and acceleration never exceed the
limits as vectors; a binary search on alpha balances the two axes until they
arrive within ``SYNC_TOLERANCE_S`` of each other, and the total time is the
slower axis's.

Pure math on floats (numpy only in ``sample``): a plan costs tens of
microseconds, so a follower can replan from the robot's state every 25 ms step.

Conventions of the 1D solution (``Profile1D.solve``):

* a start speed above the axis's limit is first braked to the limit at full
  acceleration (the robot cannot hold it, and every profile must brake anyway);
* a start velocity pointing away from the target is part of the same
  closed form: the first phase simply accelerates through zero;
* an end velocity above the axis's share of the speed limit raises that
  axis's limit to the end velocity: the axis could not end there otherwise.
  This keeps each axis's time continuous and increasing in its share, so the
  search always balances the axes (an infeasible axis would leave one axis
  arriving early and, with a non-zero end velocity, drifting past its target
  while it waits). The price: in the last phase the planned speed can exceed
  ``max_velocity_m_s`` by at most that excess, which makes the time a little
  optimistic, never pessimistic, as a bound should be. A 2D end speed above
  ``max_velocity_m_s`` is refused with a ``ValueError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

SYNC_TOLERANCE_S = 1e-3
"""Both axes arrive within this of each other (Sumatra's 1 ms)."""
ALPHA_SEARCH_STEPS = 60
"""Bisection steps on alpha at most; 60 halvings of pi/2 reach float resolution."""
LIMIT_SLACK = 1e-9
"""Relative slack on the velocity limit, so an end speed exactly at the limit counts as feasible."""
SCALAR_SEARCH_ROWS = 16
"""``plan_many`` and ``states_at_many`` finish the search one row at a time once this few rows are still searching.

About a fifth of random moving queries never bring their axes within ``SYNC_TOLERANCE_S`` (an axis's time
jumps where the position slack starts to apply) and take all 60 steps; an element-wise step costs tens of
microseconds whatever the rows, a scalar one a few per row."""
SCALAR_QUERIES = 24
"""``states_at_many`` on fewer queries plans them one by one: below this the element-wise calls cost more."""


@dataclass(frozen=True)
class BangBangLimits:
    """The robot's translational limits as the planner sees them (both vectors' norms)."""

    max_acceleration_m_s2: float
    """Magnitude of the acceleration, used for speeding up and braking alike."""
    max_velocity_m_s: float
    """Magnitude of the velocity."""

    def __post_init__(self) -> None:
        for label in ("max_acceleration_m_s2", "max_velocity_m_s"):
            value = getattr(self, label)
            if not (isinstance(value, (int, float)) and value > 0.0 and math.isfinite(value)):
                raise ValueError(f"BangBangLimits.{label} must be positive and finite, got {value!r}")


class Segment(NamedTuple):
    """One phase of constant acceleration."""

    duration_s: float
    acceleration_m_s2: float


def _ramp_distance(v_from: float, v_to: float, acceleration: float) -> float:
    """Distance covered changing velocity from ``v_from`` to ``v_to`` at full ``acceleration``."""
    return 0.5 * (v_from + v_to) * abs(v_to - v_from) / acceleration


def _phases(
    s0: float, v0: float, s1: float, v1: float, max_velocity: float, max_acceleration: float, position_slack_m: float
) -> tuple[list[tuple[float, float]], float]:
    """``Profile1D.solve``'s (duration, acceleration) phases as plain tuples, and their total time (inf: it cannot arrive).

    Plain tuples because the plan's search on alpha solves each axis about 15
    times and needs only the durations (``_axis_time_s``); the profile is
    built once, for the alpha found.
    """
    if max_acceleration <= 0.0 or max_velocity <= 0.0:  # an axis the split gave nothing
        return [], 0.0 if s0 == s1 and v0 == 0.0 and v1 == 0.0 else math.inf
    max_velocity = max(max_velocity, abs(v1))  # the axis must be able to end at v1
    a = max_acceleration
    phases: list[tuple[float, float]] = []
    s, v = s0, v0
    if abs(v) > max_velocity:  # brake to the limit first
        limit = math.copysign(max_velocity, v)
        phases.append(((abs(v) - max_velocity) / a, -math.copysign(a, v)))
        s += _ramp_distance(v, limit, a)
        v = limit
    distance = s1 - s
    ramp = _ramp_distance(v, v1, a)
    if position_slack_m > 0.0 and abs(distance - ramp) <= position_slack_m:
        if v1 != v:
            phases.append((abs(v1 - v) / a, math.copysign(a, v1 - v)))
        return phases, _total(phases)
    # Accelerate towards +x first when the target lies beyond where a single ramp to v1 ends.
    direction = 1.0 if distance >= ramp else -1.0
    d, u, w = direction * distance, direction * v, direction * v1  # mirrored: +a first
    peak = math.sqrt(max(0.0, a * d + 0.5 * (u * u + w * w)))
    peak = max(peak, u, w)  # rounding only: the closed form already gives peak >= max(u, w)
    if peak <= max_velocity:
        mirrored = [((peak - u) / a, a), ((peak - w) / a, -a)]
    else:
        cruise = (d - _ramp_distance(u, max_velocity, a) - _ramp_distance(max_velocity, w, a)) / max_velocity
        mirrored = [((max_velocity - u) / a, a), (max(0.0, cruise), 0.0), ((max_velocity - w) / a, -a)]
    phases += [(t, direction * acc) for t, acc in mirrored if t > 0.0]
    return phases, _total(phases)


def _total(phases: list[tuple[float, float]]) -> float:
    """The durations added one by one in order from int 0, as ``_axis_time_s`` and ``_axis_times_s`` add them
    (``sum`` on Python 3.12+ compensates its rounding, which they do not)."""
    total = 0
    for duration, _ in phases:
        total = total + duration
    return total


def _axis_time_s(
    s0: float, v0: float, s1: float, v1: float, max_velocity: float, max_acceleration: float, position_slack_m: float
) -> float:
    """``Profile1D.solve(...).total_time_s`` without building the profile: ``_phases``' branches and arithmetic,
    operation for operation, summing the durations as they come (the same float; tests/sim/test_bangbang.py).

    The plan's search on alpha calls it about 28 times per plan, and the residual approach plans every tick:
    without the lists, tuples and calls of ``_phases`` it takes about half the time.
    """
    if max_acceleration <= 0.0 or max_velocity <= 0.0:
        return 0.0 if s0 == s1 and v0 == 0.0 and v1 == 0.0 else math.inf
    if abs(v1) > max_velocity:  # max(max_velocity, abs(v1))
        max_velocity = abs(v1)
    a = max_acceleration
    total = 0  # sum()'s start: an axis with no phase takes int 0, as sum([]) gives
    s, v = s0, v0
    if abs(v) > max_velocity:
        limit = math.copysign(max_velocity, v)
        total = total + (abs(v) - max_velocity) / a
        s += 0.5 * (v + limit) * abs(limit - v) / a
        v = limit
    distance = s1 - s
    ramp = 0.5 * (v + v1) * abs(v1 - v) / a
    if position_slack_m > 0.0 and abs(distance - ramp) <= position_slack_m:
        if v1 != v:
            total = total + abs(v1 - v) / a
        return total
    direction = 1.0 if distance >= ramp else -1.0
    d, u, w = direction * distance, direction * v, direction * v1
    square = a * d + 0.5 * (u * u + w * w)
    peak = math.sqrt(square if square > 0.0 else 0.0)  # max(0.0, square)
    if u > peak:  # max(peak, u, w)
        peak = u
    if w > peak:
        peak = w
    if peak <= max_velocity:
        first, second = (peak - u) / a, (peak - w) / a
        if first > 0.0:
            total = total + first
        if second > 0.0:
            total = total + second
        return total
    cruise = (d - 0.5 * (u + max_velocity) * abs(max_velocity - u) / a
              - 0.5 * (max_velocity + w) * abs(w - max_velocity) / a) / max_velocity
    first, third = (max_velocity - u) / a, (max_velocity - w) / a
    if first > 0.0:
        total = total + first
    if cruise > 0.0:  # max(0.0, cruise), kept when above 0
        total = total + cruise
    if third > 0.0:
        total = total + third
    return total


@dataclass(frozen=True)
class Profile1D:
    """A bang-bang profile of one axis: a start state and constant-acceleration segments."""

    s0_m: float
    v0_m_s: float
    s1_m: float
    v1_m_s: float
    segments: tuple[Segment, ...]
    """Empty for the trivial profile (already there) and for an infeasible one."""
    total_time_s: float
    """``inf`` when the limits cannot reach the end state (see the module docstring)."""

    @staticmethod
    def solve(
        s0: float, v0: float, s1: float, v1: float, max_velocity: float, max_acceleration: float,
        position_slack_m: float = 0.0,
    ) -> Profile1D:
        """The time-optimal profile from (s0, v0) to (s1, v1) under the given limits.

        ``position_slack_m`` > 0 accepts ending up to that far from s1: when one
        ramp straight to v1 ends within it, that ramp is the profile. A follower
        wants this (see ``sim.follow``); the bound uses 0, the exact problem.
        """
        phases, total_s = _phases(s0, v0, s1, v1, max_velocity, max_acceleration, position_slack_m)
        return Profile1D(s0, v0, s1, v1, tuple(Segment(t, acc) for t, acc in phases), total_s)

    def state_at(self, t_s: float) -> tuple[float, float]:
        """Position and velocity at time ``t_s``; after the end the axis moves on at v1."""
        if not self.segments:
            return self.s1_m + self.v1_m_s * t_s, self.v1_m_s
        s, v, elapsed = self.s0_m, self.v0_m_s, 0.0
        for duration, acceleration in self.segments:
            if t_s <= elapsed + duration:
                tau = max(0.0, t_s - elapsed)
                return s + v * tau + 0.5 * acceleration * tau * tau, v + acceleration * tau
            s += v * duration + 0.5 * acceleration * duration * duration
            v += acceleration * duration
            elapsed += duration
        tau = t_s - elapsed
        return s + v * tau, v

    def sample(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at each of ``times_s``."""
        times = np.asarray(times_s, dtype=float)
        if not self.segments:
            return self.s1_m + self.v1_m_s * times, np.full_like(times, self.v1_m_s)
        positions = np.empty_like(times)
        velocities = np.empty_like(times)
        done = np.zeros(times.shape, dtype=bool)
        s, v, elapsed = self.s0_m, self.v0_m_s, 0.0
        for duration, acceleration in self.segments:
            inside = ~done & (times <= elapsed + duration)
            tau = np.maximum(0.0, times[inside] - elapsed)
            positions[inside] = s + v * tau + 0.5 * acceleration * tau * tau
            velocities[inside] = v + acceleration * tau
            done |= inside
            s += v * duration + 0.5 * acceleration * duration * duration
            v += acceleration * duration
            elapsed += duration
        tau = times[~done] - elapsed
        positions[~done] = s + v * tau
        velocities[~done] = v
        return positions, velocities


@dataclass(frozen=True)
class Trajectory2D:
    """Two synchronised axis profiles; ``alpha_rad`` is the split of the limits."""

    x: Profile1D
    y: Profile1D
    alpha_rad: float

    @property
    def total_time_s(self) -> float:
        """The slower axis's time: when the robot has arrived."""
        return max(self.x.total_time_s, self.y.total_time_s)

    def state_at(self, t_s: float) -> tuple[float, float, float, float]:
        """(x, y, v_x, v_y) at time ``t_s``."""
        x, v_x = self.x.state_at(t_s)
        y, v_y = self.y.state_at(t_s)
        return x, y, v_x, v_y

    def sample(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times 0, dt, 2 dt, ... and the arrival time itself; positions and velocities, shape (n, 2)."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        total = self.total_time_s
        times = np.arange(0.0, total, dt_s)
        if times.size == 0 or total - times[-1] > 1e-12:
            times = np.append(times, total)
        x, v_x = self.x.sample(times)
        y, v_y = self.y.sample(times)
        return times, np.stack([x, y], axis=1), np.stack([v_x, v_y], axis=1)


def _check_finite(label: str, values: tuple[float, ...]) -> None:
    for value in values:
        if not math.isfinite(value):
            raise ValueError(f"{label} must be finite, got {values}")


def _check_query(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
) -> None:
    _check_finite("start position", tuple(start_xy_m))
    _check_finite("start velocity", tuple(start_v_m_s))
    _check_finite("target position", tuple(target_xy_m))
    _check_finite("target velocity", tuple(target_v_m_s))
    target_speed = math.hypot(*target_v_m_s)
    if target_speed > limits.max_velocity_m_s * (1.0 + LIMIT_SLACK):
        raise ValueError(f"target speed {target_speed:.4f} m/s exceeds max_velocity_m_s {limits.max_velocity_m_s}")


def _check_slack(position_slack_m: float) -> None:
    if not (position_slack_m >= 0.0 and math.isfinite(position_slack_m)):
        raise ValueError(f"position_slack_m must be non-negative and finite, got {position_slack_m!r}")


def _trajectory(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
    position_slack_m: float,
    alpha: float,
) -> Trajectory2D:
    """Both axes' profiles for the split ``alpha``."""
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2
    c, s = math.cos(alpha), math.sin(alpha)
    return Trajectory2D(
        Profile1D.solve(start_xy_m[0], start_v_m_s[0], target_xy_m[0], target_v_m_s[0], v_max * c, a_max * c,
                        position_slack_m),
        Profile1D.solve(start_xy_m[1], start_v_m_s[1], target_xy_m[1], target_v_m_s[1], v_max * s, a_max * s,
                        position_slack_m),
        alpha)


def plan(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
    position_slack_m: float = 0.0,
) -> Trajectory2D:
    """The time-optimal synchronised bang-bang trajectory between two states (field frame).

    ``position_slack_m``: per axis, see ``Profile1D.solve``; 0 (the default) plans to the exact state.
    """
    alpha, _, _ = _split(start_xy_m, start_v_m_s, target_xy_m, target_v_m_s, limits, position_slack_m)
    return _trajectory(start_xy_m, start_v_m_s, target_xy_m, target_v_m_s, limits, position_slack_m, alpha)


def plan_time_s(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
    position_slack_m: float = 0.0,
) -> float:
    """``plan(...).total_time_s``, the same float, without building the trajectory's profiles.

    The slower axis's ``_axis_time_s`` at the split ``plan`` finds: each equals its ``Profile1D.solve`` total
    (tests/sim/test_bangbang.py). The ``time_to_go`` reward needs the time alone, every tick.
    """
    alpha, x_time, y_time = _split(start_xy_m, start_v_m_s, target_xy_m, target_v_m_s, limits, position_slack_m)
    return max(x_time(alpha), y_time(alpha))


def _split(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
    position_slack_m: float,
) -> tuple[float, Callable[[float], float], Callable[[float], float]]:
    """The query checked, ``plan``'s split alpha of the limits, and each axis's time as a function of alpha."""
    _check_slack(position_slack_m)
    _check_query(start_xy_m, start_v_m_s, target_xy_m, target_v_m_s, limits)
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2
    (x0, y0), (vx0, vy0) = start_xy_m, start_v_m_s
    (x1, y1), (vx1, vy1) = target_xy_m, target_v_m_s

    def x_time(alpha: float) -> float:
        c = math.cos(alpha)
        return _axis_time_s(x0, vx0, x1, vx1, v_max * c, a_max * c, position_slack_m)

    def y_time(alpha: float) -> float:
        s = math.sin(alpha)
        return _axis_time_s(y0, vy0, y1, vy1, v_max * s, a_max * s, position_slack_m)

    # An axis that needs nothing (a straight line along x or y) takes the whole budget.
    if y_time(0.0) == 0.0:
        return 0.0, x_time, y_time
    if x_time(0.5 * math.pi) == 0.0:
        return 0.5 * math.pi, x_time, y_time
    alpha = 0.25 * math.pi
    return (_finish_search((x0, vx0, x1, vx1), (y0, vy0, y1, vy1), limits, position_slack_m, 0.0, 0.5 * math.pi,
                           alpha, x_time(alpha), y_time(alpha), ALPHA_SEARCH_STEPS), x_time, y_time)


def _finish_search(
    x_axis: tuple[float, float, float, float], y_axis: tuple[float, float, float, float], limits: BangBangLimits,
    position_slack_m: float, low: float, high: float, alpha: float, x_s: float, y_s: float, steps: int,
) -> float:
    """The search on alpha from its state (bracket, alpha and both axes' times there), at most ``steps`` more steps.

    ``plan`` runs it from the start; ``_search_alphas`` hands it the last few rows still searching.
    """
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2
    for _ in range(steps):
        if abs(x_s - y_s) < SYNC_TOLERANCE_S:
            break
        if x_s > y_s:  # x is slower: give it a larger share
            high = alpha
        else:
            low = alpha
        alpha = 0.5 * (low + high)
        if alpha == low or alpha == high:  # settled (``_settled``): no later step would move it
            break
        c, s = math.cos(alpha), math.sin(alpha)
        x_s = _axis_time_s(*x_axis, v_max * c, a_max * c, position_slack_m)
        y_s = _axis_time_s(*y_axis, v_max * s, a_max * s, position_slack_m)
    return alpha


def _settled(alpha, low, high):
    """Whether a bisection on alpha can move no more: the midpoint rounded to an end of its bracket.

    From there every later step gives the same alpha whatever the axes' times say: the end the midpoint fell on
    moves to it (no change) or the other end does (the bracket is one float, whose midpoint is itself). So the
    search may stop with the alpha its remaining steps would end on. Works on floats and element-wise on arrays.
    """
    return (alpha == low) | (alpha == high)


def _ramp_distances(v_from: np.ndarray, v_to: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
    """``_ramp_distance`` element-wise (the same operations in the same order)."""
    return 0.5 * (v_from + v_to) * np.abs(v_to - v_from) / acceleration


def _axis_slots(
    s0: np.ndarray, v0: np.ndarray, s1: np.ndarray, v1: np.ndarray, max_velocity: np.ndarray,
    max_acceleration: np.ndarray, position_slack_m: float,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``_phases`` element-wise, bit for bit: each row's profile as four slots (duration, acceleration, present).

    The slots are the brake to the limit, then the single ramp within the
    slack or the mirrored phases (up to three); a slot is present where the
    row's own profile has that phase (``_phases`` drops phases of zero
    duration). Every branch is computed and each row keeps its own. Also the
    rows given no share of the limits (``_phases``' first case). The search needs
    the durations alone: ``_axis_times_s``.
    """
    with np.errstate(all="ignore"):  # rows whose branch divides by zero are not the rows that keep it
        given_nothing = (max_acceleration <= 0.0) | (max_velocity <= 0.0)
        limit_v = np.maximum(max_velocity, np.abs(v1))
        a = max_acceleration
        brake = np.abs(v0) > limit_v
        limit = np.copysign(limit_v, v0)
        s = np.where(brake, s0 + _ramp_distances(v0, limit, a), s0)
        v = np.where(brake, limit, v0)
        distance = s1 - s
        ramp = _ramp_distances(v, v1, a)
        within_slack = (np.abs(distance - ramp) <= position_slack_m if position_slack_m > 0.0
                        else np.zeros(s0.shape, dtype=bool))
        direction = np.where(distance >= ramp, 1.0, -1.0)
        d, u, w = direction * distance, direction * v, direction * v1
        peak = np.sqrt(np.maximum(0.0, a * d + 0.5 * (u * u + w * w)))
        peak = np.maximum(np.maximum(peak, u), w)
        below_limit = peak <= limit_v
        cruise = (d - _ramp_distances(u, limit_v, a) - _ramp_distances(limit_v, w, a)) / limit_v
        first = np.where(within_slack, np.abs(v1 - v) / a, np.where(below_limit, (peak - u) / a, (limit_v - u) / a))
        second = np.where(below_limit, (peak - w) / a, np.maximum(0.0, cruise))
        third = np.where(below_limit, 0.0, (limit_v - w) / a)
        kept = ~given_nothing
        presence = [brake & kept, kept & np.where(within_slack, v1 != v, first > 0.0),
                    kept & ~within_slack & (second > 0.0), kept & ~within_slack & (third > 0.0)]
        first_acceleration = np.where(within_slack, np.copysign(a, v1 - v), direction * a)
        second_acceleration = np.where(below_limit, direction * -a, direction * 0.0)
        return [((np.abs(v0) - limit_v) / a, -np.copysign(a, v0), presence[0]),
                (first, first_acceleration, presence[1]), (second, second_acceleration, presence[2]),
                (third, direction * -a, presence[3])]


def _axis_times_s(
    s0: np.ndarray, v0: np.ndarray, s1: np.ndarray, v1: np.ndarray, max_velocity: np.ndarray,
    max_acceleration: np.ndarray, position_slack_m: float,
) -> np.ndarray:
    """``_axis_time_s`` element-wise, bit for bit: the durations alone, summed as they come.

    The search on alpha calls it once per step on every row still searching, so it computes only what a time
    needs (``_axis_slots`` also builds each phase's acceleration and presence for the states). Each row adds its
    present phases in ``_axis_time_s``'s order (brake, then first, cruise, last) from 0.0, an absent phase as
    0.0: no phase is negative, so no sum is -0.0 and adding 0.0 changes no float. Every branch is computed and
    each row keeps its own, as in ``_axis_slots``.
    """
    with np.errstate(all="ignore"):  # rows whose branch divides by zero are not the rows that keep it
        a = max_acceleration
        limit_v = np.maximum(max_velocity, np.abs(v1))
        speed = np.abs(v0)
        brake = speed > limit_v
        braked = np.where(brake, (speed - limit_v) / a, 0.0)
        limit = np.copysign(limit_v, v0)
        s = np.where(brake, s0 + _ramp_distances(v0, limit, a), s0)
        v = np.where(brake, limit, v0)
        distance = s1 - s
        ramp = _ramp_distances(v, v1, a)
        direction = np.where(distance >= ramp, 1.0, -1.0)
        d, u, w = direction * distance, direction * v, direction * v1
        peak = np.sqrt(np.maximum(0.0, a * d + 0.5 * (u * u + w * w)))
        peak = np.maximum(np.maximum(peak, u), w)
        below_limit = peak <= limit_v
        top = np.where(below_limit, peak, limit_v)  # the speed the first phase reaches
        first, last = (top - u) / a, (top - w) / a
        cruise = (d - _ramp_distances(u, limit_v, a) - _ramp_distances(limit_v, w, a)) / limit_v
        total = braked + np.where(first > 0.0, first, 0.0)
        total = total + np.where(~below_limit & (cruise > 0.0), cruise, 0.0)
        total = total + np.where(last > 0.0, last, 0.0)
        if position_slack_m > 0.0:  # a single ramp to v1 ends within the slack: that ramp alone
            within_slack = np.abs(distance - ramp) <= position_slack_m
            single = braked + np.where(v1 != v, np.abs(v1 - v) / a, 0.0)
            total = np.where(within_slack, single, total)
        given_nothing = (max_acceleration <= 0.0) | (max_velocity <= 0.0)
        at_rest_there = (s0 == s1) & (v0 == 0.0) & (v1 == 0.0)
        return np.where(given_nothing, np.where(at_rest_there, 0.0, math.inf), total)


def _cosines(alphas: np.ndarray) -> np.ndarray:
    # math.cos per value: numpy's vector cos need not round as libm's does, and the plans must be plan()'s
    return np.array([math.cos(alpha) for alpha in alphas.tolist()], dtype=float)


def _sines(alphas: np.ndarray) -> np.ndarray:
    return np.array([math.sin(alpha) for alpha in alphas.tolist()], dtype=float)


def _checked_rows(
    starts_xy_m: np.ndarray, starts_v_m_s: np.ndarray, targets_xy_m: np.ndarray, targets_v_m_s: np.ndarray,
    limits: BangBangLimits, position_slack_m: float,
) -> list[np.ndarray]:
    """The four (n, 2) query arrays as float arrays, each row checked as ``plan`` checks it."""
    _check_slack(position_slack_m)
    arrays = [np.asarray(values, dtype=float) for values in (starts_xy_m, starts_v_m_s, targets_xy_m, targets_v_m_s)]
    n = arrays[0].shape[0] if arrays[0].ndim == 2 else -1
    if any(values.shape != (n, 2) for values in arrays):
        raise ValueError(f"the start and target arrays must all have shape (n, 2), got {[v.shape for v in arrays]}")
    if not _plainly_valid(arrays, limits):  # row by row: the first bad row gets plan()'s own message
        for start_xy, start_v, target_xy, target_v in zip(*(values.tolist() for values in arrays), strict=True):
            _check_query(start_xy, start_v, target_xy, target_v, limits)
    return arrays


VALID_SPEED_MARGIN = 1e-12
"""Relative margin below the speed check's threshold within which ``_plainly_valid`` leaves a row to ``_check_query``:
numpy's hypot may round otherwise than ``math.hypot`` by an ulp or so, never by this much."""


def _plainly_valid(arrays: list[np.ndarray], limits: BangBangLimits) -> bool:
    """Whether every row passes ``_check_query`` for certain, by element-wise tests: everything finite and every
    target speed below the check's threshold by more than rounding could hide. False sends the rows through
    ``_check_query`` one by one (which raises for a bad row, or passes one that was only near the threshold)."""
    if not all(bool(np.isfinite(values).all()) for values in arrays):
        return False
    speeds = np.hypot(arrays[3][:, 0], arrays[3][:, 1])
    threshold = limits.max_velocity_m_s * (1.0 + LIMIT_SLACK) * (1.0 - VALID_SPEED_MARGIN)
    return bool(np.all(speeds <= threshold))


def _search_alphas(
    starts_xy: np.ndarray, starts_v: np.ndarray, targets_xy: np.ndarray, targets_v: np.ndarray,
    limits: BangBangLimits, position_slack_m: float,
) -> np.ndarray:
    """The split alpha ``plan`` settles on for each row: its search, element-wise, on the rows still searching."""
    n = starts_xy.shape[0]
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2
    # Each row's x axis and y axis side by side, so one element-wise call solves both: axes[:, i] is row i's
    # x axis, axes[:, n + i] its y axis (the calls cost more than the arithmetic on a few hundred rows).
    axes = np.stack([np.concatenate([starts_xy[:, k], starts_v[:, k], targets_xy[:, k], targets_v[:, k]])
                     for k in (0, 1)]).reshape(2, 4, n).transpose(1, 0, 2).reshape(4, 2 * n)

    def times(rows: np.ndarray, cosines: np.ndarray, sines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        both = np.concatenate([rows, rows + n])
        shares = np.concatenate([cosines, sines])
        total = _axis_times_s(*axes[:, both], v_max * shares, a_max * shares, position_slack_m)
        return total[:rows.size], total[rows.size:]

    everything = np.arange(n)
    alpha = np.full(n, 0.25 * math.pi)
    along_x = times(everything, np.full(n, math.cos(0.0)), np.full(n, math.sin(0.0)))[1] == 0.0
    alpha[along_x] = 0.0
    along_y = ~along_x & (times(everything, np.full(n, math.cos(0.5 * math.pi)),
                                np.full(n, math.sin(0.5 * math.pi)))[0] == 0.0)
    alpha[along_y] = 0.5 * math.pi
    low, high = np.zeros(n), np.full(n, 0.5 * math.pi)
    active = np.flatnonzero(~(along_x | along_y))
    x_s, y_s = times(active, _cosines(alpha[active]), _sines(alpha[active]))
    for step in range(ALPHA_SEARCH_STEPS):
        unsynced = ~(np.abs(x_s - y_s) < SYNC_TOLERANCE_S)
        active, x_s, y_s = active[unsynced], x_s[unsynced], y_s[unsynced]
        if active.size <= SCALAR_SEARCH_ROWS:  # a few rows left: a call costs more than their arithmetic
            for row, row_x_s, row_y_s in zip(active.tolist(), x_s.tolist(), y_s.tolist()):
                alpha[row] = _finish_search(
                    (float(starts_xy[row, 0]), float(starts_v[row, 0]), float(targets_xy[row, 0]),
                     float(targets_v[row, 0])),
                    (float(starts_xy[row, 1]), float(starts_v[row, 1]), float(targets_xy[row, 1]),
                     float(targets_v[row, 1])),
                    limits, position_slack_m, float(low[row]), float(high[row]), float(alpha[row]), row_x_s, row_y_s,
                    ALPHA_SEARCH_STEPS - step)
            break
        x_slower = x_s > y_s  # x is slower: give it a larger share
        row_alpha = alpha[active]
        row_high = np.where(x_slower, row_alpha, high[active])
        row_low = np.where(x_slower, low[active], row_alpha)
        high[active], low[active] = row_high, row_low
        row_alpha = 0.5 * (row_low + row_high)
        alpha[active] = row_alpha
        moving = ~_settled(row_alpha, row_low, row_high)  # the settled rows keep this alpha to the end
        active, row_alpha = active[moving], row_alpha[moving]
        x_s, y_s = times(active, _cosines(row_alpha), _sines(row_alpha))
    return alpha


def plan_many(
    starts_xy_m: np.ndarray,
    starts_v_m_s: np.ndarray,
    targets_xy_m: np.ndarray,
    targets_v_m_s: np.ndarray,
    limits: BangBangLimits,
    position_slack_m: float = 0.0,
) -> list[Trajectory2D]:
    """``plan`` for each row of the (n, 2) arrays, the search on alpha run on all rows at once.

    Returns exactly the trajectories ``plan`` returns row by row (the same
    floats: the search repeats plan()'s operations element-wise), several times
    faster for many queries.
    """
    arrays = _checked_rows(starts_xy_m, starts_v_m_s, targets_xy_m, targets_v_m_s, limits, position_slack_m)
    alphas = _search_alphas(*arrays, limits, position_slack_m)
    rows = [values.tolist() for values in arrays]
    return [_trajectory(tuple(start_xy), tuple(start_v), tuple(target_xy), tuple(target_v), limits, position_slack_m,
                        alpha)
            for start_xy, start_v, target_xy, target_v, alpha in zip(*rows, alphas.tolist(), strict=True)]


def states_at_many(
    starts_xy_m: np.ndarray,
    starts_v_m_s: np.ndarray,
    targets_xy_m: np.ndarray,
    targets_v_m_s: np.ndarray,
    limits: BangBangLimits,
    t_s: float,
    position_slack_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities, each (n, 2), of every row's plan at time ``t_s``, without building the plans.

    Bit for bit ``plan(...).state_at(t_s)`` row by row: the search and both
    axes' profiles repeat plan()'s and ``Profile1D``'s operations element-wise.
    Hindsight relabelling reads a few hundred plans one action ahead per
    episode (``sim.observation.plan_features_many``); this is what makes that cheap.
    """
    arrays = _checked_rows(starts_xy_m, starts_v_m_s, targets_xy_m, targets_v_m_s, limits, position_slack_m)
    if arrays[0].shape[0] < SCALAR_QUERIES:
        states = [plan(tuple(start_xy), tuple(start_v), tuple(target_xy), tuple(target_v), limits,
                       position_slack_m).state_at(t_s)
                  for start_xy, start_v, target_xy, target_v in zip(*(values.tolist() for values in arrays))]
        table = np.array(states, dtype=float).reshape(-1, 4)
        return table[:, :2].copy(), table[:, 2:].copy()
    alphas = _search_alphas(*arrays, limits, position_slack_m)
    starts_xy, starts_v, targets_xy, targets_v = arrays
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2
    cosines, sines = _cosines(alphas), _sines(alphas)
    x, v_x = _axis_states_at(starts_xy[:, 0], starts_v[:, 0], targets_xy[:, 0], targets_v[:, 0], v_max * cosines,
                             a_max * cosines, position_slack_m, t_s)
    y, v_y = _axis_states_at(starts_xy[:, 1], starts_v[:, 1], targets_xy[:, 1], targets_v[:, 1], v_max * sines,
                             a_max * sines, position_slack_m, t_s)
    return np.stack([x, y], axis=1), np.stack([v_x, v_y], axis=1)


def _axis_states_at(
    s0: np.ndarray, v0: np.ndarray, s1: np.ndarray, v1: np.ndarray, max_velocity: np.ndarray,
    max_acceleration: np.ndarray, position_slack_m: float, t_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``Profile1D.solve(...).state_at(t_s)`` element-wise, bit for bit: ``state_at``'s walk over the present slots."""
    slots = _axis_slots(s0, v0, s1, v1, max_velocity, max_acceleration, position_slack_m)
    n = s0.shape[0]
    position, velocity, elapsed = s0.copy(), v0.copy(), np.zeros(n)
    out_s, out_v = np.empty(n), np.empty(n)
    done = np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):  # the slots a row lacks may hold inf or nan; masks keep them out
        for duration, acceleration, present in slots:
            here = present & ~done & (t_s <= elapsed + duration)
            tau = np.maximum(0.0, t_s - elapsed)
            out_s[here] = (position + velocity * tau + 0.5 * acceleration * tau * tau)[here]
            out_v[here] = (velocity + acceleration * tau)[here]
            done |= here
            moving_on = present & ~done
            position = np.where(moving_on, position + (velocity * duration + 0.5 * acceleration * duration * duration),
                                position)
            velocity = np.where(moving_on, velocity + acceleration * duration, velocity)
            elapsed = np.where(moving_on, elapsed + duration, elapsed)
    no_segments = ~(slots[0][2] | slots[1][2] | slots[2][2] | slots[3][2])
    rest = ~done & ~no_segments
    out_s[rest] = (position + velocity * (t_s - elapsed))[rest]
    out_v[rest] = velocity[rest]
    out_s[no_segments] = (s1 + v1 * t_s)[no_segments]
    out_v[no_segments] = v1[no_segments]
    return out_s, out_v


def minimum_time_s(
    start_xy_m: tuple[float, float],
    start_v_m_s: tuple[float, float],
    target_xy_m: tuple[float, float],
    target_v_m_s: tuple[float, float],
    limits: BangBangLimits,
) -> float:
    """The bang-bang minimum time between two states, s (``plan(...).total_time_s``)."""
    return plan_time_s(start_xy_m, start_v_m_s, target_xy_m, target_v_m_s, limits)
