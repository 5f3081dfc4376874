"""The entities of thesis chapter 3.2 as plain typed data.

Everything is SI and radians: metres, metres per second, radians, radians per
second. Angles are wrapped to (-pi, pi]. There are no degrees anywhere inside.

They are ``NamedTuple``s rather than dataclasses because the environment builds
one Frame per step on its hot path, and a NamedTuple is immutable, typed and
several times cheaper to construct than a frozen dataclass.

Being immutable values, each is its own deep copy (``__deepcopy__`` returns
it, as ``copy`` does for numbers and strings). Stable-baselines3's
``DummyVecEnv`` deep-copies every step's ``info``, which holds the step's
frames; copying them field by field took a fifth of a training step
(``python -m study.tools.sim_bench`` prints the cost per step both ways).
"""

from __future__ import annotations

from typing import Any, NamedTuple


def _itself(value: Any, memo: dict[int, Any]) -> Any:
    """``__deepcopy__`` of an immutable value: the value itself."""
    return value


class Ball(NamedTuple):
    """The ball's state in the field frame."""

    x: float
    """Position along the field's length, m (0 at the centre)."""
    y: float
    """Position along the field's width, m."""
    v_x: float = 0.0
    """Velocity along x, m/s."""
    v_y: float = 0.0
    """Velocity along y, m/s."""

    __deepcopy__ = _itself


class Robot(NamedTuple):
    """One robot's identity and state in the field frame."""

    id: int
    """Number within its team."""
    yellow: bool
    """Team: False for blue (the controlled team), True for yellow."""
    x: float
    """Position, m."""
    y: float
    """Position, m."""
    theta: float
    """Orientation, rad in (-pi, pi], 0 along +x."""
    v_x: float = 0.0
    """Linear velocity in the field frame, m/s."""
    v_y: float = 0.0
    """Linear velocity in the field frame, m/s."""
    v_theta: float = 0.0
    """Angular velocity, rad/s, counter-clockwise positive."""

    __deepcopy__ = _itself


class Frame(NamedTuple):
    """A snapshot of every body at one instant."""

    time_s: float
    """Simulated time since the world was built, s."""
    ball: Ball
    blue: tuple[Robot, ...]
    """Blue robots; ``blue[0]`` is the controlled robot."""
    yellow: tuple[Robot, ...] = ()
    """Yellow robots."""

    __deepcopy__ = _itself

    @property
    def controlled(self) -> Robot:
        """The robot the agent drives (the first blue robot)."""
        return self.blue[0]


class Target(NamedTuple):
    """A target state <s_x, s_y, v_x, v_y, theta> for the controlled robot."""

    x: float
    """Position, m."""
    y: float
    """Position, m."""
    theta: float
    """Orientation, rad."""
    v_x: float = 0.0
    """Velocity at arrival, m/s, field frame."""
    v_y: float = 0.0
    """Velocity at arrival, m/s, field frame."""

    __deepcopy__ = _itself


class Command(NamedTuple):
    """A motion command <v_x, v_y, omega> in the robot's own frame.

    ``v_x`` points to the robot's front, ``v_y`` to its left.
    """

    v_x: float
    """Forward velocity, m/s."""
    v_y: float
    """Leftward velocity, m/s."""
    omega: float
    """Angular velocity, rad/s."""

    __deepcopy__ = _itself


STOP = Command(0.0, 0.0, 0.0)
