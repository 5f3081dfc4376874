"""study.tools.near_misses: close approaches read from a trajectory log, the errors split and the missed tolerances named."""

import math
from pathlib import Path

import numpy as np
import pytest

from sim.arrival import Tolerances
from sim.entities import Ball, Frame, Robot, Target
from study.scoring import logs
from study.tools import near_misses
from study.config import load
from study.errors import StudyError
from study.scoring.evaluate import log_identity, run_episode
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]
TOLERANCES = Tolerances(0.10, math.radians(7.5), 0.20)


def trace(points, target, headings=None, completed=True):
    """A RunTrace of robot states (x, y, v_x, v_y) at 200 ms steps, the target the same at every step."""
    n = len(points)
    x, y, v_x, v_y = (np.array([p[i] for p in points], dtype=float) for i in range(4))
    theta = np.zeros(n) if headings is None else np.array(headings, dtype=float)
    return logs.RunTrace(name="pass/0", metadata={"completed": "true" if completed else "false"},
                         time_ms=200.0 * np.arange(n), x=x, y=y, theta=theta, v_x=v_x, v_y=v_y, v_theta=np.zeros(n),
                         command=np.full((n, 3), math.nan), control_target=np.full((n, 5), math.nan),
                         target=np.tile(np.array(target, dtype=float), (n, 1)), reward={})


def test_a_pass_beside_the_target_is_one_close_approach_missing_distance_alone():
    # The target moves along +x at 1 m/s; the robot rides 0.15 m to its right at the same velocity, then closes in.
    run = trace([(-1.0, 0.0, 1.0, 0.0), (-0.02, -0.15, 1.0, 0.0), (0.3, -0.3, 1.0, 0.0), (0.0, -0.05, 1.0, 0.0)],
                (0.0, 0.0, 0.0, 1.0, 0.0))
    (approach,) = near_misses.close_approaches(run)
    assert approach.step == 1 and approach.time_ms == 200.0
    assert approach.distance_m == pytest.approx(math.hypot(0.02, 0.15))
    assert approach.ahead_m == pytest.approx(-0.02) and approach.side_m == pytest.approx(-0.15)  # behind, to the right
    assert approach.speed_error_m_s == pytest.approx(0.0) and approach.heading_error_rad == pytest.approx(0.0)
    assert approach.missed(TOLERANCES) == ("distance",)


def test_ahead_and_side_follow_the_target_velocity_or_its_heading_when_it_stands():
    moving = trace([(0.0, -1.0, 0, 0), (0.05, 0.1, 0.0, 2.0), (0.0, 1.0, 0, 0)], (0.0, 0.0, 0.0, 0.0, 2.0))
    (approach,) = near_misses.close_approaches(moving)
    assert approach.ahead_m == pytest.approx(0.1) and approach.side_m == pytest.approx(-0.05)  # +y is ahead, +x right
    assert approach.missed(TOLERANCES) == ("distance",)  # 0.112 m at the right velocity
    standing = trace([(1.0, 0.0, 0, 0), (-0.1, 0.05, 0.5, 0.0), (1.0, 0.0, 0, 0)], (0.0, 0.0, math.pi, 0.0, 0.0),
                     headings=[0.0, math.pi / 2, 0.0])
    (approach,) = near_misses.close_approaches(standing)
    assert approach.ahead_m == pytest.approx(0.1) and approach.side_m == pytest.approx(-0.05)  # facing -x
    assert approach.heading_error_rad == pytest.approx(math.pi / 2)
    assert approach.missed(TOLERANCES) == ("distance", "heading", "speed")


def test_the_last_step_far_passes_and_plateaus_are_not_listed():
    target = (0.0, 0.0, 0.0, 0.0, 0.0)
    assert near_misses.close_approaches(trace([(1.0, 0, 0, 0), (0.5, 0, 0, 0), (0.05, 0, 0, 0)], target)) == []
    assert near_misses.close_approaches(trace([(1.0, 0, 0, 0), (0.5, 0, 0, 0), (1.0, 0, 0, 0)], target)) == []
    assert len(near_misses.close_approaches(trace([(1.0, 0, 0, 0), (0.5, 0, 0, 0), (1.0, 0, 0, 0)], target),
                                            within_m=0.6)) == 1
    with pytest.raises(StudyError, match="--within must be a positive distance"):
        near_misses.close_approaches(trace([(1.0, 0, 0, 0)], target), within_m=0.0)


def test_the_command_reads_a_written_log(tmp_path, capsys):
    config = load(ROOT / "params.yaml", "smoke")
    env = make_env(config, Stage("final", "control", "random", 0), 80)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -1.0, 0.0, 0.0),))
    record, episode = run_episode(env, lambda observation, env: np.zeros(5, dtype=np.float32),
                                  {"seed": 3, "options": {"frame": start, "target": Target(0.5, 0.0, 0.0, 1.0, 0.0)}})
    label = {"variant": "final", "approach": "control", "target_velocity": "random", "seed": 0,
             "name": "final-control-random-0", "policy": "learned", "algorithm": "ddpg"}
    path = tmp_path / "runs.mcap"
    with logs.LogWriter(path, log_identity(config, label, "evaluate"), env.field) as log:
        log.add_run("pass/0", episode, {"run": 0, **record})
    assert near_misses.main([str(path), "--params", str(ROOT / "params.yaml"), "--profile", "smoke"]) == 0
    out = capsys.readouterr().out
    assert "stage final-control-random-0; tolerances 0.1 m, 7.5 degrees, 0.2 m/s" in out
    assert out.count("pass/0: ") == 1
    expected = near_misses.close_approaches(logs.read_log(path).traces["pass/0"])
    assert f"{len(expected)} close approach" in out
    assert ("1 of 1 runs came close" in out) == bool(expected)
    assert near_misses.main([str(path), "--run", "pass/9", "--params", str(ROOT / "params.yaml")]) == 2
    assert "has no run 'pass/9'" in capsys.readouterr().err
    assert near_misses.main([str(tmp_path / "nowhere.mcap"), "--params", str(ROOT / "params.yaml")]) == 2
    assert "nowhere.mcap not found" in capsys.readouterr().err


def test_the_report_counts_crossings_near_arrivals_and_each_missed_tolerance():
    target = (0.0, 0.0, 0.0, 1.0, 0.0)
    beside = trace([(-1.0, 0.0, 1.0, 0.0), (-0.02, -0.15, 1.0, 0.0), (0.3, -0.3, 1.0, 0.0), (0.0, 0.0, 1.0, 0.0)],
                   target)
    # Head-on through the reception point (a speed error of 2 m/s), then round again from behind.
    crossing = trace([(1.0, 0.0, -1.0, 0.0), (0.02, 0.0, -1.0, 0.0), (-0.5, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)],
                     target)
    log = logs.Log(Path("runs.mcap"), {"stage": "final-direct-random-0"}, {},
                   {"pass/0": beside, "pass/1": crossing, "pass/2": trace([(1.0, 0, 0, 0), (0.0, 0, 1, 0)], target)})
    lines = near_misses.report_lines(log, TOLERANCES)
    assert lines[0].startswith("runs.mcap: stage final-direct-random-0; tolerances 0.1 m, 7.5 degrees, 0.2 m/s")
    assert "pass/1: complete at 600 ms, 1 close approach before" in lines
    assert any("speed error 2.00 m/s" in line and line.endswith("missed: speed") for line in lines)
    assert lines[-2] == ("2 of 3 runs came close before their end: 2 close approaches, 1 of them crossings "
                         "(speed error above 1 m/s), 1 near arrivals")
    assert lines[-1] == ("2 close approaches; missed distance 1, heading 0, speed 1; "
                         "missed only distance 1, heading 0, speed 1")
