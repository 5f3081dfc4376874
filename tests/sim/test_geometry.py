import math

import pytest

from sim.geometry import field_to_robot, robot_to_field, smallest_angle_diff, wrap_angle


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi / 2, -math.pi / 2), (7.0, 7.0 - 2 * math.pi)],
)
def test_wrap_angle_lands_in_half_open_interval(angle, wrapped):
    assert wrap_angle(angle) == pytest.approx(wrapped)
    assert -math.pi < wrap_angle(angle) <= math.pi


def test_smallest_angle_diff_crosses_pi_the_short_way():
    # From just below +pi to just above -pi is a small positive turn, not almost a full one.
    assert smallest_angle_diff(math.pi - 0.1, -math.pi + 0.1) == pytest.approx(0.2)
    assert smallest_angle_diff(-math.pi + 0.1, math.pi - 0.1) == pytest.approx(-0.2)
    assert smallest_angle_diff(0.0, math.pi / 2) == pytest.approx(math.pi / 2)


def test_frame_rotations_are_inverse_and_correct():
    # A robot facing +y sees a field +x vector on its right (-y in its frame).
    assert field_to_robot(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, -1.0))
    x, y = robot_to_field(*field_to_robot(0.3, -1.7, 2.1), 2.1)
    assert (x, y) == pytest.approx((0.3, -1.7))


def test_smallest_angle_diffs_is_smallest_angle_diff_to_the_bit():
    import numpy as np

    from sim.geometry import smallest_angle_diffs

    rng = np.random.default_rng(7)
    edges = [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, math.nextafter(math.pi, 0.0), 1e-300, 40.0]
    starts = np.concatenate([rng.uniform(-4 * math.pi, 4 * math.pi, 500), np.repeat(edges, len(edges))])
    ends = np.concatenate([rng.uniform(-4 * math.pi, 4 * math.pi, 500), np.tile(edges, len(edges))])
    expected = np.array([smallest_angle_diff(a, b) for a, b in zip(starts.tolist(), ends.tolist())])
    assert smallest_angle_diffs(starts, ends).tobytes() == expected.tobytes()
