"""The benchmarks run and report what they promise (their figures are measured, not tested: see the README)."""

import json
from pathlib import Path

import pytest

from study.tools.bench import main

ROOT = Path(__file__).resolve().parents[3]


def test_the_algorithms_benchmark_reports_every_algorithm_against_ddpg(tmp_path, capsys):
    out = tmp_path / "algorithms.json"
    assert main(["algorithms", "--params", str(ROOT / "params.yaml"), "--steps", "40", "--repeats", "1",
                 "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert set(report["algorithms"]) == {"ddpg", "td3", "sac"}
    assert report["algorithms"]["ddpg"]["ratio_to_ddpg"] == 1.0
    assert report["steps"] == 40 and report["repeats"] == 1
    for name, figures in report["algorithms"].items():
        # the ratio is the algorithm's steps per second over DDPG's, both as reported
        assert figures["ratio_to_ddpg"] == pytest.approx(
            figures["agent_steps_per_s"] / report["algorithms"]["ddpg"]["agent_steps_per_s"], abs=0.006), name
        shares = [v for k, v in figures.items() if k.endswith("_share")]
        assert len(shares) == 4 and all(-0.01 <= v <= 1.01 for v in shares)
        assert abs(sum(shares) - 1.0) < 0.01
    assert "ratio_to_ddpg" in capsys.readouterr().out


def test_the_relabelling_benchmark_compares_both_ways_on_the_same_bytes(capsys):
    assert main(["relabel", "--params", str(ROOT / "params.yaml"), "--approach", "control", "--episodes", "2",
                 "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "with retarget_many" in out and "same bytes" in out and "2 episodes" in out


def test_the_updates_benchmark_times_both_gradient_updates_on_a_zero_velocity_stage(tmp_path, capsys):
    out = tmp_path / "updates.json"
    assert main(["updates", "--params", str(ROOT / "params.yaml"), "--stages", "zero", "--steps", "40",
                 "--repeats", "1", "--out", str(out)]) == 0
    report = json.loads(out.read_text())["stages"]["zero"]
    assert report["stage"] == "final-direct-zero-0" and report["sb3"]["wall_per_step_vs_sb3"] == 1.0
    assert report["numpy"]["wall_per_step_vs_sb3"] == pytest.approx(
        report["sb3"]["agent_steps_per_s"] / report["numpy"]["agent_steps_per_s"], abs=0.002)
    assert "wall_per_step_vs_sb3" in capsys.readouterr().out


def test_the_drift_benchmark_starts_both_pairs_together(tmp_path):
    out = tmp_path / "drift.json"
    assert main(["drift", "--params", str(ROOT / "params.yaml"), "--warmup", "2100", "--checkpoints", "1", "3",
                 "--out", str(out)]) == 0
    pairs = json.loads(out.read_text())["pairs"]
    assert len(pairs) == 2
    for rows in pairs.values():
        assert [row["updates"] for row in rows] == [1, 3]
        assert 0 < rows[0]["max_parameter_difference"] < 1e-5  # apart by rounding, not by another algorithm


def test_the_profile_finds_each_part_of_a_moving_stage_step(tmp_path, capsys):
    out = tmp_path / "profile.json"
    assert main(["profile", "--params", str(ROOT / "params.yaml"), "--stage", "moving", "--steps", "60",
                 "--top", "5", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["stage"] == "final-direct-random-0" and report["steps"] == 60
    parts = report["parts"]
    assert set(parts) == {"gradient_updates", "environment_step", "predict", "relabelling"}
    for name, figures in parts.items():
        # every part was found in the profile (a key that missed would read 0) and lies within the profiled wall
        assert 0 < figures["cumulative_s"] <= report["profiled_wall_s"], name
    # the parts do not nest, so together they fit in the wall time too
    assert sum(figures["cumulative_s"] for figures in parts.values()) <= report["profiled_wall_s"]
    printed = capsys.readouterr().out
    assert "under cProfile" in printed and "cumulative" in printed


def test_the_profile_refuses_a_bad_top(capsys):
    assert main(["profile", "--params", str(ROOT / "params.yaml"), "--top", "0"]) == 2
    assert "--top" in capsys.readouterr().err
