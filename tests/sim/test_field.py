import pytest

from sim.field import FIELDS, Field, get_field


def test_hardware_field_is_the_thesis_one():
    field = get_field("hardware")
    assert (field.length_m, field.width_m) == (6.0, 4.0)
    assert field.max_position_m == pytest.approx(3.8)  # max(W/2, L/2 + penalty depth)
    assert field.wall_half_length_m == pytest.approx(3.3)
    assert field.wall_half_width_m == pytest.approx(2.3)


@pytest.mark.parametrize(("name", "size"), [("div_b", (9.0, 6.0)), ("div_a", (12.0, 9.0))])
def test_division_fields(name, size):
    field = FIELDS[name]
    assert (field.length_m, field.width_m) == size
    assert field.goal_depth_m == pytest.approx(0.18)
    assert field.margin_m == pytest.approx(0.3)


def test_unknown_field_lists_the_valid_names():
    with pytest.raises(ValueError, match="div_a, div_b, hardware"):
        get_field("div_c")


def test_impossible_field_is_rejected():
    with pytest.raises(ValueError, match="length_m must be positive"):
        Field("broken", -1.0, 4.0, 2.0, 0.8, 0.7)
    with pytest.raises(ValueError, match="fit in the width"):
        Field("narrow", 6.0, 1.0, 2.0, 0.8, 0.7)
