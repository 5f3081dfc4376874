"""study.tools.strategy_oracle: the per-situation choice of a follower strategy, made on one perception seed and
timed on the other, against the follower and the best single strategy."""

import json
from pathlib import Path

import pytest

from study.tools import strategy_oracle as oracle

ROOT = Path(__file__).resolve().parents[3]


def _situations(*groups):
    return [oracle.Situation(f"{group}/{i}", group, i) for i, group in enumerate(groups)]


def test_the_choice_made_on_a_is_timed_on_b_against_the_follower_and_the_best_single_strategy():
    found = _situations("routes", "routes", "random")
    ratios = {
        "a": {"follower": [1.30, 1.20, 1.25], "s1": [1.20, 1.25, 1.28], "s2": [1.28, 1.21, 1.22]},
        "b": {"follower": [1.31, 1.19, 1.26], "s1": [1.21, 1.26, 1.27], "s2": [1.27, 1.22, 1.20]},
    }
    result = oracle.summary(found, ratios)
    # on a: s1 averages 1.2433, s2 1.2367: s2 is the best single; per situation s1, follower, s2
    assert result["best_single"] == "s2"
    assert result["chosen_on_a"] == {"routes/0": "s1", "routes/1": "follower", "random/2": "s2"}
    routes, random = result["groups"]["routes"], result["groups"]["random"]
    assert routes["follower"] == pytest.approx((1.31 + 1.19) / 2)
    assert routes["best_single"] == pytest.approx((1.27 + 1.22) / 2)
    assert routes["chosen_on_a"] == pytest.approx((1.21 + 1.19) / 2)
    assert routes["best_on_b"] == pytest.approx((1.21 + 1.19) / 2)
    # routes/0: s1's 1.21 beats the follower's 1.31 and s2's 1.27; routes/1: the follower is the choice, not faster
    # than itself
    assert routes["choice_beats_both"] == 1
    assert random["chosen_on_a"] == pytest.approx(1.20) and random["choice_beats_both"] == 0  # s2 is the best single


def test_a_strategy_that_misses_a_run_is_not_the_best_single_and_a_missed_group_has_no_mean():
    found = _situations("routes", "routes")
    ratios = {"a": {"follower": [1.3, 1.3], "fast": [1.0, None], "steady": [1.2, 1.2]},
              "b": {"follower": [1.3, None], "fast": [1.0, None], "steady": [1.2, 1.2]}}
    result = oracle.summary(found, ratios)
    assert result["best_single"] == "steady"
    assert result["chosen_on_a"] == {"routes/0": "fast", "routes/1": "steady"}
    assert result["groups"]["routes"]["follower"] is None
    assert result["groups"]["routes"]["chosen_on_a"] == pytest.approx(1.1)


@pytest.mark.parametrize("argv, message", [
    (["--random-targets", "-1"], "--random-targets must be an integer >= 0"),
    (["--strategies", "0"], "--strategies must be an integer >= 1"),
    (["--params", "no-such-params.yaml"], "no-such-params.yaml not found"),
    (["--out", "."], "--out . is a directory"),
])
def test_bad_input_is_exit_2_with_the_fix(argv, message, capsys):
    assert oracle.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_small_measurement_reads_the_tuning_routes_only_and_writes_every_run(tmp_path):
    out = tmp_path / "oracle.json"
    assert oracle.main(["--params", str(ROOT / "params.yaml"), "--strategies", "1", "--random-targets", "1",
                        "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["policies"][0] == "follower" and len(result["policies"]) == 2
    assert result["situations"][:2] == ["diagonal/right_angle", "diagonal/opposite_angle"]
    assert all(not name.startswith("held_out") for name in result["situations"])
    assert sum(name.startswith("tuning/") for name in result["situations"]) == 20
    for copy in oracle.COPIES:
        for label in result["policies"]:
            assert len(result["ratios"][copy][label]) == len(result["situations"])
            assert all(value is None or value >= 1.0 for value in result["ratios"][copy][label])  # the lower bound
    groups = result["summary"]["groups"]
    assert set(groups) == {"diagonal", "routes", "random"}
    for row in groups.values():
        if row["best_on_b"] is not None and row["chosen_on_a"] is not None:
            assert row["best_on_b"] <= row["chosen_on_a"] + 1e-12
