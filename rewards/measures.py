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


def errors(frame: Frame, target: Target) -> Errors:
    """The controlled robot's errors in ``frame``.

    The angle error is the *absolute* smallest angle difference: the thesis
    writes SMALLESTANGLEDIFF, which is signed, but only its magnitude makes
    "last error - error" a correction and "error <= tolerance" a test.
    """
    return Errors(*arrival_errors(frame.blue[0], target))
