"""The evaluation's criterion, perception and generators (study.scoring.evaluate)."""

import math
from pathlib import Path

import numpy as np
import pytest

import rewards
from sim.arrival import THESIS_TOLERANCES
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from study.config import load
from study.scoring.evaluate import Scored, perception, run_episode
from sim.bangbang import BangBangLimits
from sim.follow import follow_bangbang

ROOT = Path(__file__).resolve().parents[3]
TARGET = Target(1.0, 0.5, 0.0)


def frame_with(**robot) -> Frame:
    values = {"x": TARGET.x, "y": TARGET.y, "theta": 0.0} | robot
    return Frame(0.25, Ball(0.0, 1.5), (Robot(0, False, **values),))


@pytest.mark.parametrize(
    ("robot", "complete"),
    [
        ({}, True),
        ({"x": TARGET.x + 0.099}, True),
        ({"x": TARGET.x + 0.101}, False),  # distance just outside
        ({"theta": math.radians(7.4)}, True),
        ({"theta": math.radians(7.6)}, False),  # heading just outside, position and speed fine
        ({"v_x": 0.19}, True),
        ({"v_x": 0.21}, False),  # speed just outside, position and heading fine
    ],
)
def test_a_run_is_complete_only_when_all_three_tolerances_hold(robot, complete):
    scored = Scored(THESIS_TOLERANCES)
    frame = frame_with(**robot)
    assert scored(frame, frame, TARGET).terminated is complete


def test_the_design_s_own_criterion_is_noted_beside_the_common_one():
    scored = Scored(THESIS_TOLERANCES, rewards.get("initial"))
    wrong_heading = frame_with(theta=1.0)
    result = scored(wrong_heading, wrong_heading, TARGET)
    assert not result.terminated  # the common criterion also wants the heading
    assert scored.own_time_ms == 250.0  # initial's own termination (distance only) held at 0.25 s
    scored.start_episode()
    assert scored.own_time_ms is None


def test_an_episode_that_arrives_with_the_wrong_heading_is_own_complete_but_not_common_complete():
    """A follower that holds heading 0 where the target wants a quarter turn: initial's criterion holds, the common not."""
    scored = Scored(THESIS_TOLERANCES, rewards.get("initial"))
    env = SSLPathPlanningEnv(approach="direct", reward=scored, ball_collides=False, max_episode_steps=240)

    def policy(observation, env):
        motion = follow_bangbang(env.frame.blue[0], env.target._replace(theta=0.0), BangBangLimits(2.3, 2.5))
        return np.array([motion.v_x / 2.5, motion.v_y / 2.5, motion.omega / 10.0], dtype=np.float32)

    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -1.0, 0.5, 0.0),))
    target = Target(1.0, 0.5, math.pi / 2)  # 2 m straight ahead, ending at a quarter turn it never makes
    record, _ = run_episode(env, policy, {"options": {"frame": start, "target": target}})
    assert record["own_completed"] and record["own_time_ms"] < 3000.0
    assert record["timeout"] and not record["completed"] and record["time_ms"] is None
    assert record["steps"] == 240


def test_the_perception_stream_is_not_the_environment_s():
    """Starts and targets come from np_random(seed); the noise from a generator of its own."""
    config = load(ROOT / "params.yaml", "smoke")
    env = SSLPathPlanningEnv(approach="direct")
    env.reset(seed=1_010_000)
    environment_draws = env.np_random.normal(size=8)
    noise_draws = perception(config, 1_010_000).rng.normal(size=8)
    assert not np.allclose(environment_draws, noise_draws)
    assert not np.allclose(np.random.default_rng(1_010_000).normal(size=8), noise_draws)
    again = perception(config, 1_010_000).rng.normal(size=8)
    assert np.array_equal(noise_draws, again)  # and it is seeded


def test_every_planner_reads_the_perceived_state():
    """The control approach's Algorithm 1 inside the environment reads the noisy robot too."""
    config = load(ROOT / "params.yaml", "smoke")
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -1.0, 0.0, 0.3),))
    action = np.array([0.3, 0.2, 0.0, 0.0, 0.0], dtype=np.float32)
    commands = []
    for noise in (None, perception(config, 5)):
        env = SSLPathPlanningEnv(approach="control", perception=noise)
        env.reset(options={"frame": start, "target": TARGET})
        commands.append(env.step(action)[4]["command"])
        assert env.frame.blue[0] != env.perceived_frame.blue[0] or noise is None
    assert commands[0] != commands[1]


def test_the_evaluation_s_tolerances_are_the_thesis_s():
    tolerances = load(ROOT / "params.yaml").evaluation_tolerances()
    assert tolerances == pytest.approx(THESIS_TOLERANCES, abs=1e-4)


def test_every_held_out_route_is_timed_with_its_own_seed_and_bound_and_the_follower_completes_them():
    from study.scoring.bound import bangbang_policy
    from study.scoring.evaluate import ROUTE_HALF, evaluation_env, planner_stage, route_runs
    from study.scoring.routes import routes
    from study.stage import reachable_targets

    config = load(ROOT / "params.yaml")  # the default profile's time limit: 30 s
    env = evaluation_env(config, planner_stage("direct"), None, "zero", 1)
    result = route_runs(config, env, bangbang_policy)
    expected = routes(ROUTE_HALF, env.field, reachable_targets(config, config.evaluate.max_episode_steps))
    assert result["half"] == "held_out" and result["n"] == len(expected) * config.evaluate.route_runs
    assert [r["route"] for r in result["runs"][::config.evaluate.route_runs]] == [route.name for route in expected]
    assert len({r["seed"] for r in result["runs"]}) == result["n"]  # each run its own perception
    assert all(r["bound_ms"] > 0 for r in result["runs"])
    assert result["success_rate"] == 1.0  # the time-optimal follower arrives on every route
    assert all(r["time_ms"] >= r["bound_ms"] for r in result["runs"])  # no run beats its lower bound
    again = route_runs(config, evaluation_env(config, planner_stage("direct"), None, "zero", 1), bangbang_policy)
    assert again == result
