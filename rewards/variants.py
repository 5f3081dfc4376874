"""The eight reward designs of the thesis (chapter 4.2.2, Algorithms 2 and 3).

Each is a pure function of (previous frame, current frame, target, params):
no hidden state, no globals, no randomness. Each is written on the frames'
errors (``rewards.measures.errors``) and wrapped by ``on_errors``, which
measures the two frames and keeps the rule as ``.by_errors`` for sums over
many ticks (``rewards.registry.Reward.over_ticks``). Each returns the total, whether the
episode terminates, and its terms ``distance``, ``angle``, ``velocity`` and
``terminal`` (zero where a design has no such term), which sum to the total.

Progress terms, as in Algorithm 3:

* distance: K_DISTANCE * (last distance - distance) / (2 MAX_POSITION)
* angle:    K_ANGLE * (last angle error - angle error) / pi
* velocity: K_VELOCITY * (last velocity error - velocity error) / MAX_VELOCITY

with the current error times ``params.progress_discount`` (1, the thesis's, by
default; below 1 each term is a discounted potential difference, see
``RewardParams.progress_discount``).

Choices where the thesis is silent, shared by all designs: the angle error is
the absolute smallest angle difference (see ``rewards.measures.errors``); and,
except ``initial`` (Algorithm 2 returns 0 there), the terminal step is paid the
same shaped reward as any other step, as Algorithm 3 pays its angle reward on
the step that ends the episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from rewards.measures import Errors, errors
from rewards.params import RewardParams
from sim.entities import Frame, Target
from sim.reward import RewardResult


def _result(
    terminated: bool,
    distance: float = 0.0,
    angle: float = 0.0,
    velocity: float = 0.0,
    terminal: float = 0.0,
) -> RewardResult:
    terms = {"distance": distance, "angle": angle, "velocity": velocity, "terminal": terminal}
    return RewardResult(distance + angle + velocity + terminal, terminated, terms)


ErrorsRule = Callable[[Errors, Errors, RewardParams], RewardResult]
"""A design on the last and current errors: what ``on_errors`` turns into a design on frames."""


def on_errors(rule: ErrorsRule) -> Callable[[Frame, Frame, Target, RewardParams], RewardResult]:
    """The design ``rule`` as a function of (previous frame, current frame, target, params), the rule kept as
    ``.by_errors``.

    The frame form measures both frames (``errors``) and applies the rule; the
    environment calls it once per tick. ``Reward.over_ticks`` sums a design over
    a stored episode's ticks (hindsight relabelling, one sum per relabelled goal)
    through ``by_errors``, measuring each frame once without the frame-level calls:
    the same floats, in about 0.7x the time (docs/performance.md).
    """
    def design(previous: Frame, current: Frame, target: Target, params: RewardParams) -> RewardResult:
        return rule(errors(previous, target), errors(current, target), params)

    design.__name__, design.__qualname__, design.__doc__ = rule.__name__, rule.__qualname__, rule.__doc__
    design.by_errors = rule  # type: ignore[attr-defined]
    return design


def _distance_progress(last: Errors, now: Errors, params: RewardParams) -> float:
    return params.k_distance * (last.distance_m - params.progress_discount * now.distance_m) / (2.0 * params.max_position_m)


def _angle_progress(last: Errors, now: Errors, params: RewardParams) -> float:
    return params.k_angle * (last.angle_rad - params.progress_discount * now.angle_rad) / math.pi


def _velocity_progress(last: Errors, now: Errors, params: RewardParams) -> float:
    return params.k_velocity * (last.velocity_m_s - params.progress_discount * now.velocity_m_s) / params.max_velocity_m_s


@on_errors
def initial(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Algorithm 2: distance progress; terminal within the distance tolerance, paid 0 there."""
    if now.distance_m <= params.distance_tolerance_m:
        return _result(True)
    return _result(False, distance=_distance_progress(last, now, params))


def _at_pose(now: Errors, params: RewardParams) -> bool:
    return now.distance_m <= params.distance_tolerance_m and now.angle_rad <= params.angle_tolerance_rad


@on_errors
def angle_adjust_radius(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.2, first approach: angle correction only inside the control's a_ar.

    Terminal when distance and angle are within their tolerances. The angle
    correction is paid on steps that *end* inside a_ar (the current distance),
    the radius inside which Algorithm 1 only turns the robot.
    """
    angle = _angle_progress(last, now, params) if now.distance_m <= params.angle_adjust_radius_m else 0.0
    return _result(_at_pose(now, params), distance=_distance_progress(last, now, params), angle=angle)


@on_errors
def angle_none(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.2, second approach: no angle reward; the angle only gates the end."""
    return _result(_at_pose(now, params), distance=_distance_progress(last, now, params))


@on_errors
def angle_full_path(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.2, third approach: angle correction along the whole path."""
    return _result(
        _at_pose(now, params),
        distance=_distance_progress(last, now, params),
        angle=_angle_progress(last, now, params),
    )


def _at_position_and_velocity(now: Errors, params: RewardParams) -> bool:
    return now.distance_m <= params.distance_tolerance_m and now.velocity_m_s <= params.velocity_tolerance_m_s


@on_errors
def velocity_tolerance(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.3, first: no velocity reward; the velocity tolerance only gates the end.

    Independent of the angle, as the thesis's position-velocity compositions are.
    """
    return _result(_at_position_and_velocity(now, params), distance=_distance_progress(last, now, params))


@on_errors
def velocity_reward(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.3, second: velocity-error progress inside the distance tolerance.

    Branches as Algorithm 3 with the angle taken out: outside the distance
    tolerance the distance progress is paid; inside it the velocity progress
    is paid instead, until the velocity tolerance also holds and the episode ends.
    """
    terminated = _at_position_and_velocity(now, params)
    if now.distance_m <= params.distance_tolerance_m:
        return _result(terminated, velocity=_velocity_progress(last, now, params))
    return _result(terminated, distance=_distance_progress(last, now, params))


@on_errors
def velocity_terminal(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Thesis 4.2.2.3, third: a velocity-error penalty on the terminal step only.

    Terminal within the distance tolerance, whatever the velocity; that step
    is paid its distance progress minus ``terminal_velocity_penalty`` times the
    velocity error (m/s), so arriving fast costs in proportion.
    """
    distance = _distance_progress(last, now, params)
    if now.distance_m <= params.distance_tolerance_m:
        return _result(True, distance=distance, terminal=-params.terminal_velocity_penalty * now.velocity_m_s)
    return _result(False, distance=distance)


@on_errors
def final(last: Errors, now: Errors, params: RewardParams) -> RewardResult:
    """Algorithm 3, all three branches.

    * outside the distance tolerance: distance + angle progress, not terminal;
    * inside it, velocity error above its tolerance: angle + velocity progress, not terminal;
    * inside both: angle progress, terminal when the angle error is within its tolerance.
    """
    angle = _angle_progress(last, now, params)
    if now.distance_m <= params.distance_tolerance_m:
        if now.velocity_m_s <= params.velocity_tolerance_m_s:
            return _result(now.angle_rad <= params.angle_tolerance_rad, angle=angle)
        return _result(False, angle=angle, velocity=_velocity_progress(last, now, params))
    return _result(False, distance=_distance_progress(last, now, params), angle=angle)
