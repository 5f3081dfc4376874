"""study.tools.checkpoint_passes: every checkpoint of a moving-target stage scored on three seeded sets of pass-like runs."""

import json
import shutil
from pathlib import Path

import pytest

from study.tools import checkpoint_passes
from study.cli import main as study_main

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A smoke-profile `final` direct stage with random target velocities (a checkpoint at 200 steps, model.zip)
    and a zero-velocity one."""
    work = tmp_path_factory.mktemp("checkpoints")
    shutil.copy(ROOT / "params.yaml", work / "params.yaml")
    params = ["--params", str(work / "params.yaml"), "--profile", "smoke", "--no-progress"]
    moving, zero = work / "final-direct-random-0", work / "final-direct-zero-0"
    stage = ["--variant", "final", "--approach", "direct", "--seed", "0"]
    assert study_main(["train", *stage, "--target-velocity", "random", *params, "--out", str(moving)]) == 0
    assert study_main(["train", *stage, *params, "--out", str(zero)]) == 0
    return work, moving, zero


def test_every_model_is_scored_on_the_three_sets_and_the_same_inputs_give_the_same_rows(trained, capsys):
    work, moving, _ = trained
    args = [str(moving), "--runs", "2", "--params", str(work / "params.yaml"), "--profile", "smoke"]
    assert checkpoint_passes.main([*args, "--out", str(work / "scores.json")]) == 0
    out = capsys.readouterr().out
    rows = json.loads((work / "scores.json").read_text())["rows"]
    assert [row["model"] for row in rows] == ["model_200_steps.zip", "model.zip"]
    assert [row["steps"] for row in rows] == [200, None]
    assert [row["average_of"] for row in rows] == [None, None]
    for row in rows:
        assert [row[name]["runs"] for name in checkpoint_passes.SETS] == [2, 2, 2]  # smoke: evaluate.pass_runs 2
        for name in checkpoint_passes.SETS:
            scores = row[name]
            assert 0 <= scores["within_1_15"] <= scores["complete"] <= scores["runs"]
            assert (scores["mean_x_plan"] is None) == (scores["complete"] == 0)
    assert "| final-direct-random-0 | model_200_steps.zip |" in out
    assert "| final-direct-random-0 | selection set's pick (model_200_steps.zip) |" in out
    assert checkpoint_passes.main([*args, "--out", str(work / "again.json")]) == 0
    assert json.loads((work / "again.json").read_text())["rows"] == rows


def test_an_average_of_one_checkpoint_scores_as_that_checkpoint_and_is_never_the_pick(trained, capsys):
    work, moving, _ = trained
    args = [str(moving), "--runs", "2", "--params", str(work / "params.yaml"), "--profile", "smoke"]
    assert checkpoint_passes.main([*args, "--average", "1", "5", "--out", str(work / "avg.json")]) == 0
    out = capsys.readouterr().out
    rows = json.loads((work / "avg.json").read_text())["rows"]
    checkpoint, average = rows[0], rows[2]
    assert average["model"] == "average of the last 1 checkpoints" and average["average_of"] == 1
    assert {name: average[name] for name in checkpoint_passes.SETS} == {name: checkpoint[name] for name in
                                                                       checkpoint_passes.SETS}
    assert len(rows) == 3  # no average of 5: the smoke run has one checkpoint
    assert "| final-direct-random-0 | selection set's pick (model_200_steps.zip) |" in out  # never the average


def test_exact_perception_turns_off_the_vision_noise_only():
    from study.config import load

    config = load(ROOT / "params.yaml").for_stage("random")
    exact = checkpoint_passes.without_noise(config)
    assert (exact.evaluate.position_noise_m, exact.evaluate.angle_noise_rad) == (0.0, 0.0)
    assert config.evaluate.position_noise_m > 0 and config.evaluate.angle_noise_rad > 0
    assert exact.evaluate.start_jitter_m == config.evaluate.start_jitter_m
    assert exact.train == config.train


def test_the_averaged_actor_averages_every_weight_and_rejects_other_layouts():
    import numpy as np

    from study.policy.actor import NumpyActor
    from study.errors import StudyError

    low, high = -np.ones(2), np.ones(2)
    a = NumpyActor([(np.zeros((3, 4)), np.zeros(3)), (np.ones((2, 3)), np.ones(2))], low, high)
    b = NumpyActor([(np.full((3, 4), 2.0), np.full(3, 4.0)), (np.zeros((2, 3)), np.zeros(2))], low, high)
    mean = checkpoint_passes.averaged_actor([a, b])
    assert [w.tolist() for w, _ in mean.layers] == [np.ones((3, 4)).tolist(), np.full((2, 3), 0.5).tolist()]
    assert [b_.tolist() for _, b_ in mean.layers] == [[2.0, 2.0, 2.0], [0.5, 0.5]]
    other = NumpyActor([(np.zeros((5, 4)), np.zeros(5)), (np.ones((2, 5)), np.ones(2))], low, high)
    with pytest.raises(StudyError, match="different layouts"):
        checkpoint_passes.averaged_actor([a, other])


def _row(steps, complete, mean):
    scores = {"runs": 4, "complete": complete, "mean_x_plan": mean, "worst_x_plan": mean, "within_1_15": 0}
    return {"run": "r", "model": "model.zip" if steps is None else f"model_{steps}_steps.zip", "steps": steps,
            "average_of": None, "selection": scores, "held_out": scores, "table4": scores}


def test_the_pick_is_the_most_complete_then_fastest_checkpoint_never_model_zip():
    rows = [_row(10, 3, 1.1), _row(20, 4, 2.0), _row(30, 4, 1.5), _row(40, 4, 1.5), _row(None, 4, 1.0)]
    assert checkpoint_passes.picked(rows)["steps"] == 30  # 4 complete, 1.5x; the earlier of the tie; not model.zip
    assert checkpoint_passes.picked([_row(10, 0, None), _row(None, 1, 3.0)])["steps"] == 10


def test_bad_inputs_are_named_and_nothing_is_written(trained, tmp_path, capsys):
    work, moving, zero = trained
    params = ["--params", str(work / "params.yaml"), "--profile", "smoke", "--out", str(tmp_path / "x.json")]
    assert checkpoint_passes.main([str(zero), *params]) == 2
    assert "trained with target velocity 'zero'" in capsys.readouterr().err
    assert checkpoint_passes.main([str(moving), str(tmp_path / "nowhere"), *params]) == 2
    assert "nowhere/config.yaml not found" in capsys.readouterr().err
    assert checkpoint_passes.main([str(moving), "--runs", "0", *params]) == 2
    assert "--runs must be an integer >= 1" in capsys.readouterr().err
    assert checkpoint_passes.main([str(moving), "--average", "0", *params]) == 2
    assert "--average takes checkpoint counts of at least 1" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
