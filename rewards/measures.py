"""The three errors every reward design measures, and their progress terms."""

from __future__ import annotations

from typing import NamedTuple

from sim.arrival import arrival_errors
from sim.entities import Frame, Target


class Errors(NamedTuple):
    """How far the controlled robot is from the target state."""

    distance_m: float
    """Distance between robot and target positions."""
    angle_rad: float
    """Absolute smallest angle between robot and target headings, in [0, pi]."""
    velocity_m_s: float
    """Norm of the difference between robot and target velocity vectors."""


_recent: list[tuple[Frame, Target, Errors]] = []
"""The last two calls' frames, targets and errors (see ``errors``)."""


def errors(frame: Frame, target: Target) -> Errors:
    """The controlled robot's errors in ``frame``.

    The angle error is the *absolute* smallest angle difference: the thesis
    writes SMALLESTANGLEDIFF, which is signed, but only its magnitude makes
    "last error - error" a correction and "error <= tolerance" a test.

    Every design measures the previous frame and the current one each tick, and
    the previous frame is the one measured as current a tick before: the last
    two results are kept and returned for the same frame and target objects
    (identity: frames and targets are immutable, and the kept references keep
    them alive), so each frame is measured once. The same floats either way.
    """
    for kept_frame, kept_target, kept in _recent:
        if kept_frame is frame and kept_target is target:
            return kept
    result = measure(frame, target)
    _recent[:] = [*_recent[-1:], (frame, target, result)]
    return result


def measure(frame: Frame, target: Target) -> Errors:
    """The controlled robot's errors in ``frame``, measured now (``errors`` without its memory of the last two):
    for a caller that walks the frames itself and measures each once (``rewards.registry.Reward.over_ticks``)."""
    return Errors(*arrival_errors(frame.blue[0], target))
