"""The study's yardsticks: the lower bound of a run, the followers, the best-known-planner search."""

import math
from pathlib import Path

import numpy as np
import pytest

from sim.bangbang import minimum_time_s
from sim.entities import Robot, Target
from sim.env import SSLPathPlanningEnv
from study.scoring.bestknown import Strategy, search, strategies, tuning_runs
from study.scoring.bound import bangbang_policy, bound_ms, diagonal_direction_rad, diagonal_limits, envelope
from study.config import load

ROOT = Path(__file__).resolve().parents[3]
DIAGONAL_START, DIAGONAL_TARGET = Robot(0, False, -2.9, -1.9, 0.0), Target(2.9, 1.9, 0.0)


@pytest.fixture(scope="module")
def env():
    environment = SSLPathPlanningEnv(approach="direct", ball_collides=False)
    environment.reset(seed=3)
    return environment


@pytest.fixture(scope="module")
def config():
    return load(ROOT / "params.yaml", "smoke")


def test_diagonal_limits_are_measured_along_the_diagonal(env):
    limits = diagonal_limits(env)
    assert diagonal_direction_rad(env.field) == pytest.approx(math.radians(33.23), abs=1e-3)
    assert limits.max_velocity_m_s == env.max_velocity_m_s  # the robot reaches the cap there
    assert 2.0 < limits.max_acceleration_m_s2 < 3.45  # below the forward peak: the wheels sit at an angle


def test_the_bound_is_below_the_old_heading_0_bang_bang_time_on_the_diagonal(env):
    """The old yardstick (bang-bang time at the diagonal's heading-0 limits, 3836.8 ms) was not a bound."""
    old_ms = 1000.0 * minimum_time_s((-2.9, -1.9), (0.0, 0.0), (2.9, 1.9), (0.0, 0.0), diagonal_limits(env))
    new_ms = bound_ms(DIAGONAL_START, DIAGONAL_TARGET, 0.10, 0.20, envelope(env))
    assert new_ms == pytest.approx(3400.3, abs=0.5)
    assert new_ms < old_ms - 400.0
    for heading in (0.0, math.pi):  # translational: the heading does not enter
        assert bound_ms(DIAGONAL_START._replace(theta=heading), DIAGONAL_TARGET, 0.10, 0.20, envelope(env)) == new_ms


# The heading trick of the [rigor] issue (face the diagonal, turn back near the end) and its neighbours,
# holding the target angle, and the two travel headings at several accelerations and turn distances.
SEARCHED = [
    Strategy("target", 2.35), Strategy("target", 3.45),
    Strategy("travel_front", 3.0, 0.15), Strategy("travel_front", 3.2, 0.15), Strategy("travel_front", 3.45, 0.15),
    Strategy("travel_either", 2.7, 0.15), Strategy("travel_either", 3.0, 0.3), Strategy("travel_front", 2.7, 0.8),
]


def test_no_searched_strategy_beats_the_bound_on_the_diagonal_or_random_starts(config):
    """Every run of every strategy, on both diagonal situations and random starts, takes at least its bound."""
    beaten_old_bound = False
    for strategy in SEARCHED:
        runs = tuning_runs(config, strategy, n_random=4)
        assert sum(r["completed"] for r in runs) >= len(runs) - 1, strategy
        for run in runs:
            if run["completed"]:
                assert run["time_ms"] >= run["bound_ms"], (strategy, run)
        beaten_old_bound |= runs[0]["completed"] and runs[0]["time_ms"] < 3836.8
    assert beaten_old_bound, "the heading trick no longer beats the old yardstick: the test lost its point"


def test_search_picks_the_fastest_strategy_that_completes_every_route(config):
    best, table = search(config, [Strategy("target", 2.35), Strategy("travel_front", 3.0, 0.15)], n_random=2)
    complete = [row for row in table if row["completed"] == row["routes"]]
    assert Strategy(**min(complete, key=lambda r: r["mean_ratio_to_bound"])["strategy"]) == best
    assert all(row["mean_ratio_to_bound"] > 1.0 for row in table)
    assert len(strategies()) == 55 and len(set(strategies())) == 55


def test_policy_action_is_the_direct_approach_scaled_action(env):
    observation, _ = env.reset(seed=4)
    action = bangbang_policy(observation, env)
    assert action.shape == (3,) and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0 + 1e-6)


def test_policy_refuses_the_control_approach():
    environment = SSLPathPlanningEnv(approach="control")
    observation, _ = environment.reset(seed=0)
    with pytest.raises(ValueError, match="direct approach"):
        bangbang_policy(observation, environment)


@pytest.mark.parametrize("target_velocity", ["zero", "random"])
def test_the_residual_approachs_action_0_drives_the_bangbang_stages_follower_tick_for_tick(config, target_velocity):
    """#30: action 0 of the residual approach is the hand-made planner, as ``study bangbang`` runs it (a direct
    policy at the control's 40 Hz), under the evaluation's noisy perception too."""
    from study.scoring.evaluate import perception
    from study.stage import Stage, make_env

    follower = make_env(config, Stage("final", "direct", target_velocity, 0), action_repeat=1)
    residual = make_env(config, Stage("final", "residual", target_velocity, 0), action_repeat=8)
    follower.perception = perception(config, 11)
    follower.reset(seed=5)
    frame, target = follower.frame, follower.target
    follower.perception = perception(config, 11)  # the same noise from the first tick on, for both
    residual.perception = perception(config, 11)
    follower.reset(seed=5, options={"frame": frame, "target": target})
    residual.reset(seed=5, options={"frame": frame, "target": target})
    ticks_follower, ticks_residual = [], []
    done = False
    while not done:
        _, _, terminated, truncated, info = follower.step(bangbang_policy(None, follower))
        ticks_follower.append(info["frames"][-1])
        done = terminated or truncated
    done = False
    while not done:
        _, _, terminated, truncated, info = residual.step(np.zeros(3, dtype=np.float32))
        ticks_residual.extend(info["frames"][1:])
        done = terminated or truncated
    assert len(ticks_follower) > 40 and ticks_residual == ticks_follower  # the same frames, bit for bit
