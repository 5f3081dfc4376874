"""Each thesis finding's verdict follows its interval: reproduced, not reproduced, inconclusive, or not measured."""

import pytest

from study.report.findings import (FINDINGS, INCONCLUSIVE, NOT_REPRODUCED, REPRODUCED, faster, findings_rows,
                                   interval_verdict, mean_ratio_interval)


def record(variant, approach, mode="zero", best=(1.0, 1.0), steps=(20000, 30000), success=1.0):
    return {"variant": variant, "approach": approach, "target_velocity": mode, "best_evaluation_success": sum(best) / 2,
            "best_evaluation_per_seed": list(best), "steps_to_converge": list(steps), "success_rate": success}


def spread(mean_ms, runs=10, seeds=2, step=10.0):
    """Ten diagonal runs of two seeds around ``mean_ms`` (a small, seed-dependent spread)."""
    return [[mean_ms + step * ((k + s) % 3 - 1) for s in range(seeds)] for k in range(runs)]


def study(angle_none_steps=(None, None), full_path_ms=4000.0, moving_best=(0.5, 0.5)):
    records = [record("initial", a) for a in ("control", "direct")]
    records += [record("angle_none", "control", steps=angle_none_steps), record("angle_none", "direct")]
    records += [record(v, a) for v in ("angle_adjust_radius", "angle_full_path", "final") for a in ("control", "direct")]
    records += [record("final", a, mode="random", best=moving_best, steps=(None, None)) for a in ("control", "direct")]
    times = {("angle_adjust_radius", "right_angle"): 4400.0, ("angle_none", "right_angle"): 4500.0,
             ("angle_full_path", "right_angle"): full_path_ms}
    by_column = {("angle_full_path", "direct", "right_angle"): 3900.0, ("angle_full_path", "control", "right_angle"): 4200.0,
                 ("final", "direct", "right_angle"): 4100.0, ("final", "control", "right_angle"): 4500.0,
                 ("final", "direct", "opposite_angle"): 4400.0, ("final", "control", "opposite_angle"): 4600.0,
                 ("final", "no_rl", "right_angle"): 4450.0, ("final", "no_rl", "opposite_angle"): 4550.0}

    def diagonal(variant, column, situation):
        if (variant, column, situation) in by_column and not (variant == "angle_full_path" and full_path_ms != 4000.0):
            mean = by_column[(variant, column, situation)]
        elif (variant, situation) in times:
            mean = times[(variant, situation)]
        else:
            return None
        return spread(mean, seeds=1 if column == "no_rl" else 2)

    return records, diagonal


def verdicts(records, diagonal):
    return [row[2] for row in findings_rows(records, diagonal)]


def test_the_thesis_as_it_reported_is_reproduced():
    result = verdicts(*study())
    assert result == [REPRODUCED] * 6


def test_each_finding_can_be_refuted():
    records, diagonal = study(angle_none_steps=(50000, 45000), full_path_ms=6000.0, moving_best=(0.95, 0.95))

    def slower_direct(variant, column, situation):
        if variant == "final" and column == "direct":
            return spread(4700.0)
        return diagonal(variant, column, situation)

    result = verdicts(records, slower_direct)
    assert result[1] == NOT_REPRODUCED  # angle_none with control converged on both seeds
    assert result[2] == NOT_REPRODUCED  # angle_full_path is slower than the other angle designs
    assert result[3] == NOT_REPRODUCED  # every moving seed converged
    assert result[5] == NOT_REPRODUCED  # single component slower than no RL


def test_seeds_that_disagree_and_intervals_that_straddle_are_inconclusive():
    records, diagonal = study(angle_none_steps=(50000, None), moving_best=(0.95, 0.5))
    result = verdicts(records, diagonal)
    assert result[1] == f"{INCONCLUSIVE} (seeds disagree)"  # one seed of angle_none control converged
    assert result[3] == f"{INCONCLUSIVE} (seeds disagree)"

    def tied(variant, column, situation):  # direct and control interleaved on Table 2: no side wins
        if variant == "final" and situation == "right_angle" and column in ("direct", "control"):
            return [[4300.0, 4500.0] if column == "direct" else [4400.0, 4400.0] for _ in range(10)]
        return diagonal(variant, column, situation)

    assert verdicts(records, tied)[4] == f"{INCONCLUSIVE} (Table 2)"
    records, diagonal = study(moving_best=(0.5, 0.5))
    records[-1]["best_evaluation_per_seed"] = [0.95, 0.95]  # direct converges with random velocities, control not
    assert verdicts(records, diagonal)[3] == "partly reproduced (control)"
    records[-3]["best_evaluation_per_seed"] = [0.5, 0.5]  # final direct with zero velocity no longer converges
    assert verdicts(records, diagonal)[3] == f"{INCONCLUSIVE} (target velocity zero converges on some seeds only)"


def test_a_finding_without_its_stages_is_not_measured():
    rows = findings_rows([], lambda *_: None)
    assert len(rows) == len(FINDINGS)
    assert {row[2] for row in rows} == {"not measured"}


def test_the_interval_rule_and_its_estimators():
    assert interval_verdict(0.6, 0.9) == REPRODUCED and interval_verdict(0.1, 0.4) == NOT_REPRODUCED
    assert interval_verdict(0.4, 0.6) == INCONCLUSIVE
    assert faster([[1.0, 2.0]], [[3.0, 4.0]]) == (1.0, 1.0, 1.0)  # times: A's every run beats B's
    assert faster([[None, None]], [[9000.0, 9000.0]]) == (0.0, 0.0, 0.0)  # a timeout loses to any time
    assert faster([[5.0, 5.0]], [[5.0, 5.0]])[0] == 0.5
    ratio, low, high = mean_ratio_interval([[101.0, 101.0]] * 3, [[100.0]] * 3)
    assert ratio == pytest.approx(0.01) and low == pytest.approx(0.01) and high == pytest.approx(0.01)
    assert mean_ratio_interval([[None, 100.0]], [[100.0]])[2] == float("inf")


def test_the_planner_verdict_compares_each_learned_approach_with_the_faster_hand_made_planner():
    from study.report.findings import HAND_MADE_FINDING, hand_made_row

    follower = [[4000.0], [4100.0], [4200.0], [4300.0]]
    searched = [[3900.0], [4000.0], [4100.0], [4200.0]]  # faster than the follower: the one compared with
    fast = [[3000.0, 3100.0], [3000.0, 3200.0], [3100.0, 3000.0], [3050.0, 3150.0]]
    slow = [[5000.0, None], [5000.0, 5100.0], [5200.0, 5300.0], [5050.0, 5150.0]]
    times = {"diagonal right_angle": {"bangbang": follower, "bestknown": searched, "residual": fast, "direct": slow},
             "routes": {"bangbang": follower, "bestknown": searched, "residual": fast, "direct": slow}}
    finding, ours, verdict = hand_made_row(times)
    assert finding == HAND_MADE_FINDING
    assert "diagonal right_angle, over bestknown: direct 0.00 (0.00 to 0.00), residual 1.00 (1.00 to 1.00)" in ours
    assert verdict == "reproduced (residual)"
    times["routes"]["residual"] = slow  # slower off the diagonal: no approach is faster everywhere
    assert hand_made_row(times)[2] == "not reproduced"
    times["routes"]["residual"] = searched  # level with the best known planner: P = 0.5, its interval straddles it
    assert hand_made_row(times)[2] == "inconclusive"
    assert hand_made_row({"routes": {"bangbang": follower}})[2] == "not measured"
