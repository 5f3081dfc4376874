"""The three SSL field geometries and where their walls stand.

Dimensions follow the simulator the thesis used (rSoccer/rSim, see
``shared/reference.md`` section 2). The field frame has its origin at the centre
spot, x along the length towards the yellow goal, y along the width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


DIAGONAL_INSET_M = 0.1
"""Reference section 6: the thesis's diagonal runs from 0.1 m inside one corner to 0.1 m inside the other
((-2.9, -1.9) to (2.9, 1.9) on the 6 x 4 m field)."""


@dataclass(frozen=True)
class Field:
    """Geometry of one SSL field (the thesis's Field entity)."""

    name: str
    """Lookup name: ``hardware``, ``div_b`` or ``div_a``."""
    length_m: float
    """Touch-line length, goal line to goal line."""
    width_m: float
    """Goal-line length, touch line to touch line."""
    penalty_width_m: float
    """Penalty area extent along the goal line."""
    penalty_depth_m: float
    """Penalty area extent into the field."""
    goal_width_m: float
    """Inner width of each goal."""
    goal_depth_m: float = 0.18
    """Depth of each goal behind the goal line."""
    margin_m: float = 0.3
    """Run-off area between the field lines and the boundary walls."""

    def __post_init__(self) -> None:
        for label, value in (
            ("length_m", self.length_m),
            ("width_m", self.width_m),
            ("penalty_width_m", self.penalty_width_m),
            ("penalty_depth_m", self.penalty_depth_m),
            ("goal_width_m", self.goal_width_m),
            ("goal_depth_m", self.goal_depth_m),
            ("margin_m", self.margin_m),
        ):
            if not value > 0.0:
                raise ValueError(f"Field {self.name!r}: {label} must be positive, got {value}")
        if self.penalty_width_m > self.width_m or self.goal_width_m > self.width_m:
            raise ValueError(f"Field {self.name!r}: penalty area and goal must fit in the width")
        if self.penalty_depth_m >= self.length_m / 2:
            raise ValueError(f"Field {self.name!r}: penalty depth must be under half the length")
        if self.goal_depth_m > self.margin_m:
            raise ValueError(f"Field {self.name!r}: the goal must fit inside the margin")

    @property
    def half_length_m(self) -> float:
        return self.length_m / 2

    @property
    def half_width_m(self) -> float:
        return self.width_m / 2

    @property
    def wall_half_length_m(self) -> float:
        """Distance from the centre to the end walls (x)."""
        return self.length_m / 2 + self.margin_m

    @property
    def wall_half_width_m(self) -> float:
        """Distance from the centre to the side walls (y)."""
        return self.width_m / 2 + self.margin_m

    @property
    def max_position_m(self) -> float:
        """Normalisation bound for positions: max(W/2, L/2 + penalty depth), as rSoccer's."""
        return max(self.width_m / 2, self.length_m / 2 + self.penalty_depth_m)

    @property
    def diagonal_start_m(self) -> tuple[float, float]:
        """Where the diagonal runs start: ``DIAGONAL_INSET_M`` inside the (-x, -y) corner."""
        return (-self.half_length_m + DIAGONAL_INSET_M, -self.half_width_m + DIAGONAL_INSET_M)

    @property
    def diagonal_end_m(self) -> tuple[float, float]:
        """Where the diagonal runs end: ``DIAGONAL_INSET_M`` inside the (+x, +y) corner."""
        return (self.half_length_m - DIAGONAL_INSET_M, self.half_width_m - DIAGONAL_INSET_M)

    @property
    def diagonal_direction_rad(self) -> float:
        """The diagonal's direction in the field frame: about 33.2 degrees on the 6 x 4 m field."""
        (x0, y0), (x1, y1) = self.diagonal_start_m, self.diagonal_end_m
        return math.atan2(y1 - y0, x1 - x0)

    def contains(self, x_m: float, y_m: float, inset_m: float = 0.0) -> bool:
        """Whether a point lies inside the field lines, ``inset_m`` away from them."""
        return (
            abs(x_m) <= self.half_length_m - inset_m and abs(y_m) <= self.half_width_m - inset_m
        )


FIELDS: dict[str, Field] = {
    "hardware": Field("hardware", 6.0, 4.0, 2.0, 0.8, 0.7),
    "div_b": Field("div_b", 9.0, 6.0, 2.0, 1.0, 1.0),
    "div_a": Field("div_a", 12.0, 9.0, 3.6, 1.8, 1.8),
}
"""The fields by name; ``hardware`` (6 x 4 m) is the one the thesis's environment used."""


def get_field(name: str) -> Field:
    """Look a field up by name, failing with the list of valid names."""
    try:
        return FIELDS[name]
    except KeyError:
        valid = ", ".join(sorted(FIELDS))
        raise ValueError(f"unknown field {name!r}; valid fields: {valid}") from None
