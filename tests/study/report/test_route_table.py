"""study.report.route_table: routes.md from hand-made eval.json records, every figure computed by hand."""

from __future__ import annotations

import math

import pytest

from study.report import route_table


def _runs(per_route: dict[str, list[float | None]], kinds: dict[str, str]) -> dict:
    """An eval.json holding route runs whose bound is 1000 ms: a time of 1000 r ms is r times the bound."""
    runs = [{"route": name, "kind": kinds[name], "run": index, "time_ms": None if r is None else 1000.0 * r,
             "completed": r is not None, "bound_ms": 1000.0}
            for name, ratios in per_route.items() for index, r in enumerate(ratios)]
    return {"routes": {"runs": runs}}


KINDS = {"held_out/long/0": "long", "held_out/long/1": "long", "held_out/u_turn/0": "u_turn"}


def _columns():
    no_rl = _runs({"held_out/long/0": [1.5, 1.7], "held_out/long/1": [1.4, 1.4], "held_out/u_turn/0": [2.0, 2.0]},
                  KINDS)
    follower = _runs({"held_out/long/0": [1.2, 1.2], "held_out/long/1": [1.3, 1.3], "held_out/u_turn/0": [1.4, 1.6]},
                     KINDS)
    learned_seed0 = _runs({"held_out/long/0": [1.1, 1.1], "held_out/long/1": [1.5, None],
                           "held_out/u_turn/0": [1.3, 1.3]}, KINDS)
    learned_seed1 = _runs({"held_out/long/0": [1.3, 1.3], "held_out/long/1": [1.3, 1.3],
                           "held_out/u_turn/0": [1.7, 1.7]}, KINDS)
    return [("no_rl", "Without RL", [no_rl]), ("bangbang", "Bang-bang", [follower]),
            ("direct", "Without aid of control", [learned_seed0, learned_seed1])]


def test_cells_summaries_and_counts_are_the_hand_computed_ones():
    header, rows, metrics = route_table.route_table(_columns())
    assert header == ["route", "Without RL", "Bang-bang", "Without aid of control"]
    by_name = {row[0]: row[1:] for row in rows}
    assert by_name["held_out/long/0"] == ["2/2, 1.60x", "2/2, 1.20x", "4/4, 1.20x"]
    assert by_name["held_out/long/1"] == ["2/2, 1.40x", "2/2, 1.30x", "3/4, 1.37x"]  # (1.5 + 1.3 + 1.3) / 3
    assert by_name["complete"] == ["6/6", "6/6", "11/12"]
    # mean over routes: no RL (1.6 + 1.4 + 2.0) / 3; learned (1.2 + 4.1 / 3 + 1.5) / 3
    assert by_name["mean over routes"][0] == "1.67x"
    assert metrics["routes_direct_mean_ratio_to_bound"] == pytest.approx((1.2 + 4.1 / 3 + 1.5) / 3, abs=1e-4)
    assert by_name["mean, long"] == ["1.50x", "1.25x", f"{(1.2 + 4.1 / 3) / 2:.2f}x"]
    # faster than no RL: learned's long/1 has a timeout (infinitely slow), long/0 1.2 < 1.6, u_turn 1.5 < 2.0
    assert by_name["routes faster than no RL"] == ["", "3/3", "2/3"]
    # faster than the follower: long/0 1.2 is not below 1.2, long/1 timed out, u_turn 1.5 is the follower's 1.5;
    # no RL is slower on every route
    assert by_name["routes faster than the faster hand-made planner"] == ["0/3", "", "0/3"]
    assert metrics["routes_direct_faster_than_hand_made"] == 0 and metrics["routes_no_rl_faster_than_hand_made"] == 0
    assert metrics["routes_direct_complete"] == pytest.approx(11 / 12, abs=1e-4)
    assert metrics["routes_compared"] == 3


def test_the_iqm_counts_a_timeout_as_slower_than_any_run():
    _, rows, metrics = route_table.route_table(_columns())
    ratios = sorted([1.1, 1.1, 1.5, math.inf, 1.3, 1.3, 1.3, 1.3, 1.3, 1.3, 1.7, 1.7])
    assert metrics["routes_direct_ratio_iqm"] == pytest.approx(sum(ratios[3:9]) / 6, abs=1e-4)
    iqm_cell = {row[0]: row[1:] for row in rows}["IQM (95% CI)"][2]
    assert iqm_cell.startswith(f"{sum(ratios[3:9]) / 6:.2f}x (")


def test_columns_without_route_runs_are_left_out_and_none_at_all_gives_none():
    columns = _columns() + [("bestknown", "Best known planner", [{"diagonal": {}}])]
    header, _, _ = route_table.route_table(columns)
    assert "Best known planner" not in header
    assert route_table.route_table([("no_rl", "Without RL", [{"diagonal": {}}])]) is None


def test_runs_timed_on_other_routes_are_refused_by_name():
    columns = _columns()
    columns[1] = ("bangbang", "Bang-bang", [_runs({"held_out/long/0": [1.2]}, KINDS)])
    with pytest.raises(ValueError, match="bangbang runs were timed on other routes"):
        route_table.route_table(columns)
