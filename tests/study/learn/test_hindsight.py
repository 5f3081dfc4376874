"""Hindsight relabelling (study/learn/hindsight.py): relabelled transitions are the design's own, goals are reached."""

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

import rewards
from sim.env import SSLPathPlanningEnv
from study.config import load
from study.learn.hindsight import HindsightGoals, Transition, achieved_target
from study.learn.train import hindsight_goals
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


def episode(env, seed, steps=12):
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        next_observation, _, terminated, truncated, info = env.step(action)
        out.append(Transition(observation, next_observation, action, info["frames"], info["control_target"]))
        observation = next_observation
        if terminated or truncated:
            break
    return out


def small_env():
    return SSLPathPlanningEnv("direct", target_velocity="random", reward=rewards.get("final", {"k_distance": 20.0}),
                              action_repeat=4, relative_observation=True, ball_collides=False)


def test_relabelled_transitions_carry_the_goal_the_designs_reward_and_the_same_action():
    env = small_env()
    transitions = episode(env, 3)
    relabelled = HindsightGoals(env, 3, np.random.default_rng(0)).relabelled(transitions)
    assert len(relabelled) == 3 * len(transitions)
    for index, (observation, next_observation, action, reward, done) in enumerate(relabelled):
        original_observation, original_next, original_action, frames, _ = transitions[index // 3]
        np.testing.assert_array_equal(action, original_action)
        np.testing.assert_array_equal(observation[6:17], original_observation[6:17])  # ball and robot untouched
        np.testing.assert_array_equal(next_observation[6:17], original_next[6:17])
        # The goal the observation names, read back: its reward over the ticks is the design's own.
        goal_values = observation[:6]
        assert np.array_equal(goal_values, next_observation[:6])
        expected, terminated = 0.0, False
        goals = [achieved_target(f) for t in transitions for f in t.frames[1:]]
        goal = next(g for g in goals if np.allclose(env.retarget(original_observation, g)[:6], goal_values))
        for previous, current in itertools.pairwise(frames):
            result = env.reward_function(previous, current, goal)
            expected += result.reward
            if result.terminated:
                terminated = True
                break
        assert reward == expected and done == terminated


def test_relabelling_a_whole_episode_at_once_stores_what_retargeting_row_by_row_would():
    from sim.bangbang import BangBangLimits

    env = SSLPathPlanningEnv("direct", target_velocity="random", reward=rewards.get("final", {"k_distance": 20.0}),
                             action_repeat=8, relative_observation=True, ball_collides=False,
                             plan_observation=BangBangLimits(2.353, 2.5))
    transitions = episode(env, 4, steps=20)
    batched = HindsightGoals(env, 4, np.random.default_rng(1)).relabelled(transitions)
    row_by_row = SSLPathPlanningEnv("direct", target_velocity="random",
                                    reward=rewards.get("final", {"k_distance": 20.0}), action_repeat=8,
                                    relative_observation=True, ball_collides=False,
                                    plan_observation=BangBangLimits(2.353, 2.5))
    row_by_row.retarget_many = lambda observations, targets: np.stack(  # the one-row path, for every row
        [row_by_row.retarget(observation, target) for observation, target in zip(observations, targets)])
    expected = HindsightGoals(row_by_row, 4, np.random.default_rng(1)).relabelled(transitions)
    assert len(batched) == len(expected) == 4 * len(transitions)
    for got, want in zip(batched, expected):
        assert got[0].tobytes() == want[0].tobytes() and got[1].tobytes() == want[1].tobytes()
        assert got[2].tobytes() == want[2].tobytes() and got[3:] == want[3:]


def test_a_goal_from_the_transitions_own_ticks_is_reached_there():
    env = small_env()
    transitions = episode(env, 5, steps=1)  # one transition: every goal lies within its own ticks
    relabelled = HindsightGoals(env, 8, np.random.default_rng(1)).relabelled(transitions)
    assert all(done for *_, done in relabelled)
    bonus = env.reward_function.params.success_bonus
    assert all(reward >= bonus - 5.0 for _, _, _, reward, _ in relabelled)


def test_a_control_action_relative_to_the_target_is_re_expressed_so_it_drives_the_same():
    env = SSLPathPlanningEnv("control", target_velocity="random", reward=rewards.get("final", {"k_distance": 20.0}),
                             action_repeat=4, relative_observation=True, ball_collides=False,
                             control_action_origin="target")
    transitions = episode(env, 2, steps=6)
    goals = HindsightGoals(env, 4, np.random.default_rng(3))
    relabelled = goals.relabelled(transitions)
    assert len(relabelled) + goals.skipped == 4 * len(transitions) and relabelled
    replayed = 0
    for observation, _, action, _, done in relabelled:
        # Which transition and goal: the goal is in the observation, the robot part names the transition.
        transition = next(t for t in transitions if np.array_equal(t.observation[6:17], observation[6:17]))
        goal = next(achieved_target(f) for t in transitions for f in t.frames[1:]
                    if np.allclose(env.retarget(observation, achieved_target(f))[:6], observation[:6]))
        env.reset(options={"frame": transition.frames[0], "target": goal})
        _, _, _, _, info = env.step(action)
        control = info["control_target"]
        assert np.allclose(control[:2], transition.control_target[:2], atol=1e-5)
        assert np.allclose(control[3:], transition.control_target[3:], atol=1e-5)
        assert abs(math.remainder(control.theta - transition.control_target.theta, 2 * math.pi)) < 1e-5
        ticks = len(info["frames"])  # fewer when the goal is reached part-way: the episode ends there
        assert ticks == len(transition.frames) or (ticks < len(transition.frames) and done)
        assert np.allclose([f.blue[0].x for f in info["frames"]], [f.blue[0].x for f in transition.frames[:ticks]],
                           atol=1e-4)
        replayed += 1
    assert replayed == len(relabelled)


def test_the_goal_sampler_is_seeded():
    env = small_env()
    transitions = episode(env, 7)
    first = HindsightGoals(env, 2, np.random.default_rng(4)).relabelled(transitions)
    second = HindsightGoals(env, 2, np.random.default_rng(4)).relabelled(transitions)
    assert all(np.array_equal(a[0], b[0]) and a[3] == b[3] for a, b in zip(first, second, strict=True))


def test_only_stages_with_random_target_velocities_relabel():
    config = load(ROOT / "params.yaml", "smoke")
    config = dataclasses.replace(config, moving=dataclasses.replace(config.moving, hindsight_goals=2))
    moving, still = Stage("final", "direct", "random", 0), Stage("final", "direct", "zero", 0)
    assert hindsight_goals(config, moving, make_env(config, moving)).goals_per_transition == 2
    assert hindsight_goals(config, still, make_env(config, still)) is None
    none = dataclasses.replace(config, moving=dataclasses.replace(config.moving, hindsight_goals=0))
    assert hindsight_goals(none, moving, make_env(none, moving)) is None


def test_a_smoke_stage_with_relabelling_trains_reproducibly(tmp_path):
    config = load(ROOT / "params.yaml", "smoke")
    config = dataclasses.replace(config, moving=dataclasses.replace(config.moving, hindsight_goals=2))
    stage = Stage("final", "direct", "random", 0)
    from study.learn.train import train

    first = train(config, stage, tmp_path / "a", progress_bar=False)
    second = train(config, stage, tmp_path / "b", progress_bar=False)
    assert first["hindsight_transitions"] >= 2 * 250  # every finished episode's steps, twice
    assert first["hindsight_transitions"] == second["hindsight_transitions"]
    assert (tmp_path / "a" / "model.zip").read_bytes() == (tmp_path / "b" / "model.zip").read_bytes()
    assert first["targets_drawn"] == first["targets_rejected"] + first["episodes"] + 1  # the episode in progress


def test_relabelling_refuses_the_residual_approach():
    from sim.env import SSLPathPlanningEnv
    from sim.limits import measure_limits

    env = SSLPathPlanningEnv(approach="residual", residual_limits=measure_limits(0.6, 2.5).bangbang())
    with pytest.raises(ValueError, match="cannot re-express a residual correction.*moving.hindsight_goals: 0"):
        HindsightGoals(env, 4, np.random.default_rng(0))


@pytest.mark.parametrize("start", [0, 5])
def test_rows_stored_at_once_are_the_bytes_of_one_add_per_row_wrapping_at_the_end(start):
    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    from study.learn.hindsight import add_rows

    observation_space = spaces.Box(-1.2, 1.2, (4,), dtype=np.float32)
    action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    rng = np.random.default_rng(2)
    rows = [(rng.uniform(-1, 1, 4).astype(np.float32), rng.uniform(-1, 1, 4).astype(np.float32),
             rng.uniform(-1, 1, 2).astype(np.float32), float(rng.normal()), bool(rng.random() < 0.3))
            for _ in range(11)]
    buffers = [ReplayBuffer(8, observation_space, action_space, device="cpu") for _ in range(2)]
    for buffer in buffers:
        buffer.pos = start
    for observation, next_observation, action, reward, done in rows:
        buffers[0].add(observation[None], next_observation[None], action[None], np.array([reward], dtype=np.float32),
                       np.array([done]), [{}])
    add_rows(buffers[1], rows)
    one_by_one, at_once = buffers
    assert (at_once.pos, at_once.full) == (one_by_one.pos, one_by_one.full) == ((start + 11) % 8, True)
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        assert getattr(at_once, name).tobytes() == getattr(one_by_one, name).tobytes(), name
