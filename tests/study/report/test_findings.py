"""Each thesis finding's verdict follows the figures: reproduced, not reproduced, partly, or not measured."""

from study.report.findings import FINDINGS, findings_rows


def record(variant, approach, mode="zero", best=1.0, steps=(20000, 30000), diagonal=4500.0, success=1.0):
    return {"variant": variant, "approach": approach, "target_velocity": mode, "best_evaluation_success": best,
            "steps_to_converge": list(steps), "diagonal_mean_ms": diagonal, "success_rate": success}


def study(angle_none_steps=(None, None), full_path_ms=4000.0, moving_best=0.5):
    records = [record("initial", a) for a in ("control", "direct")]
    records += [record("angle_none", "control", steps=angle_none_steps, best=0.6 if None in angle_none_steps else 1.0),
                record("angle_none", "direct")]
    records += [record("angle_adjust_radius", a, diagonal=4400.0) for a in ("control", "direct")]
    records += [record("angle_full_path", a, diagonal=full_path_ms) for a in ("control", "direct")]
    records += [record("final", a) for a in ("control", "direct")]
    records += [record("final", a, mode="random", best=moving_best, steps=(None,)) for a in ("control", "direct")]
    metrics = {"table1_direct_mean_ms": 3900.0, "table1_control_mean_ms": 4200.0,
               "table2_direct_mean_ms": 4100.0, "table2_control_mean_ms": 4500.0, "table2_no_rl_mean_ms": 4450.0,
               "table3_direct_mean_ms": 4400.0, "table3_control_mean_ms": 4600.0, "table3_no_rl_mean_ms": 4550.0}
    return records, metrics


def verdicts(records, metrics):
    return [row[2] for row in findings_rows(records, metrics)]


def test_the_thesis_as_it_reported_is_reproduced():
    records, metrics = study()
    result = verdicts(records, metrics)
    assert result[0] == "reproduced" and result[1] == "reproduced" and result[2] == "reproduced"
    assert result[3] == "reproduced"  # final converges at zero velocity, not with random velocities
    assert result[4] == "reproduced" and result[5] == "reproduced"


def test_each_finding_can_be_refuted():
    records, metrics = study(angle_none_steps=(50000, 45000), full_path_ms=6000.0, moving_best=0.95)
    metrics |= {"table2_direct_mean_ms": 4600.0, "table3_direct_mean_ms": 4700.0}
    result = verdicts(records, metrics)
    assert result[1] == "not reproduced"  # angle_none with control converged
    assert result[2] == "not reproduced"  # angle_full_path is not the fastest angle design
    assert result[3] == "not reproduced"  # a moving stage converged
    assert result[4] == "partly reproduced (Table 1)"
    assert result[5] == "not reproduced"  # single component slower than no RL
    records, metrics = study(angle_none_steps=(50000, 45000), moving_best=0.5)
    assert verdicts(records, metrics)[3] == "reproduced"
    records[-1]["best_evaluation_success"] = 0.95  # one approach converges with random velocities
    assert verdicts(records, metrics)[3] == "partly reproduced"
    records[-3]["best_evaluation_success"] = 0.5  # final with zero velocity no longer converges
    assert verdicts(records, metrics)[3].startswith("not reproduced (target velocity zero")


def test_a_finding_without_its_stages_is_not_measured():
    rows = findings_rows([], {})
    assert len(rows) == len(FINDINGS)
    assert {row[2] for row in rows} == {"not measured"}
