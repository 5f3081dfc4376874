"""The route benchmark: fixed by its seeds, each kind what it says, two disjoint halves, reachable."""

import math

import pytest

from sim.bangbang import BangBangLimits
from sim.field import get_field
from sim.reachable import ReachableTargets
from study.scoring import routes as benchmark

FIELD = get_field("hardware")
REACHABLE = ReachableTargets(FIELD, BangBangLimits(2.35, 2.5), 10.0)


def _angle(a, b):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


@pytest.fixture(scope="module")
def halves():
    return {half: benchmark.routes(half, FIELD, REACHABLE) for half in benchmark.HALVES}


def test_the_routes_are_fixed_by_their_seeds_and_the_halves_are_disjoint(halves):
    assert benchmark.routes("tuning", FIELD, REACHABLE) == halves["tuning"]
    names = [r.name for rs in halves.values() for r in rs]
    assert len(names) == len(set(names)) == 2 * len(benchmark.KINDS) * benchmark.ROUTES_PER_KIND
    starts = {half: {(r.start.x, r.start.y) for r in rs} for half, rs in halves.items()}
    assert not starts["tuning"] & starts["held_out"]


def test_every_route_is_inside_the_field_reachable_and_at_rest(halves):
    for route in (r for rs in halves.values() for r in rs):
        assert FIELD.contains(route.start.x, route.start.y, benchmark.INSET_M - 1e-9), route.name
        assert FIELD.contains(route.target.x, route.target.y, benchmark.INSET_M - 1e-9), route.name
        assert REACHABLE.arrival_s(route.start, route.target) is not None, route.name
        assert (route.target.v_x, route.target.v_y) == (0.0, 0.0)


def test_each_kind_has_its_geometry(halves):
    for route in (r for rs in halves.values() for r in rs):
        start, target = route.start, route.target
        distance = math.hypot(target.x - start.x, target.y - start.y)
        travel = math.atan2(target.y - start.y, target.x - start.x)
        if route.kind == "long":
            assert distance >= benchmark.LONG_MIN_M
        elif route.kind == "hop_half_turn":
            assert benchmark.HOP_M[0] <= distance <= benchmark.HOP_M[1]
            assert _angle(target.theta, start.theta) >= math.radians(150) - 1e-9
        elif route.kind == "sideways":
            assert math.radians(75) - 1e-9 <= _angle(travel, start.theta) <= math.radians(105) + 1e-9
            assert target.theta == start.theta
        elif route.kind == "near_wall":
            along_x = start.y == target.y
            line = FIELD.half_width_m if along_x else FIELD.half_length_m
            assert abs(abs(start.y if along_x else start.x) - (line - benchmark.NEAR_WALL_M)) < 1e-9
            assert benchmark.NEAR_WALL_LENGTH_M[0] - 1e-9 <= distance <= benchmark.NEAR_WALL_LENGTH_M[1] + 1e-9
        else:
            assert route.kind == "u_turn"
            assert _angle(travel, start.theta) >= math.radians(150) - 1e-9
            assert _angle(target.theta, start.theta) == pytest.approx(math.pi)


def test_an_unknown_half_or_kind_is_named():
    with pytest.raises(ValueError, match="unknown half 'validation'; valid: tuning, held_out"):
        benchmark.route("validation", "long", 0, FIELD)
    with pytest.raises(ValueError, match="unknown route kind 'zigzag'"):
        benchmark.route("tuning", "zigzag", 0, FIELD)
