import dataclasses
import math
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim
from sim.arrival import THESIS_TOLERANCES, arrived
from sim.bangbang import BangBangLimits, plan
from sim.entities import Ball, Frame, Robot, Target
from sim.env import PLAN_SIZE, RELATIVE_SIZE, START_INSET_M, SSLPathPlanningEnv, plan_features, relative_features
from sim.follow import FollowGains, follow_bangbang
from sim.options import EnvOptions
from sim.reward import RewardResult


@pytest.mark.parametrize("approach", ["control", "direct"])
def test_gymnasium_check_env_passes(approach):
    env = gym.make(sim.ENV_ID, approach=approach)
    check_env(env.unwrapped, skip_render_check=True)


def test_gym_make_builds_the_requested_field_and_spaces():
    env = gym.make(sim.ENV_ID, approach="direct", field="div_b", n_yellow=2)
    assert env.unwrapped.field.name == "div_b"
    assert env.action_space.shape == (3,)
    assert env.observation_space.shape == (17 + 2 * 7,)
    assert gym.make(sim.ENV_ID).action_space.shape == (5,)


def rollout(seed, approach="control", steps=200):
    env = SSLPathPlanningEnv(approach=approach, target_velocity="random", n_yellow=1)
    observation, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations = [observation]
    rewards = []
    for _ in range(steps):
        observation, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        observations.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            observations.append(env.reset()[0])
    return np.array(observations), rewards


@pytest.mark.parametrize("approach", ["control", "direct"])
def test_same_seed_same_rollout_different_seed_differs(approach):
    first, rewards_first = rollout(3, approach)
    second, rewards_second = rollout(3, approach)
    assert first.tobytes() == second.tobytes()
    assert rewards_first == rewards_second
    other, _ = rollout(4, approach)
    assert first.tobytes() != other.tobytes()


def test_observation_layout_and_normalisation_on_a_constructed_frame():
    env = SSLPathPlanningEnv(approach="direct")
    frame = Frame(
        0.0,
        Ball(0.38, -0.76, 3.25, 0.0),
        (Robot(0, False, -3.04, 0.76, math.pi / 2, 2.5, -1.25, 5.0),),
    )
    target = Target(1.9, -0.95, math.pi, 1.25, 0.0)
    observation, info = env.reset(options={"frame": frame, "target": target})
    expected = [
        0.5, -0.25, 0.5, 0.0, -1.0, 0.0,  # target: position / 3.8, velocity / 2.5, cos, sin
        0.1, -0.2, 0.5, 0.0,  # ball: position / 3.8, velocity / 6.5
        -0.8, 0.2, 1.0, -0.5, 0.5, 0.0, 1.0,  # robot: position, velocity, omega / 10, cos, sin
    ]
    assert observation.dtype == np.float32
    assert observation == pytest.approx(np.array(expected, dtype=np.float32), abs=1e-6)
    assert info == {"elapsed_ms": 0.0}


def test_relative_observation_appends_the_target_seen_from_the_robot():
    frame = Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, -3.04, 0.76, math.pi / 2, 2.5, -1.25, 5.0),))
    target = Target(1.9, -0.95, math.pi, 1.25, 0.0)
    plain = SSLPathPlanningEnv(approach="direct")
    relative = SSLPathPlanningEnv(approach="direct", relative_observation=True)
    base, _ = plain.reset(options={"frame": frame, "target": target})
    observation, _ = relative.reset(options={"frame": frame, "target": target})
    assert relative.observation_space.shape == (17 + RELATIVE_SIZE,)
    assert relative.observation_space.contains(observation)
    assert observation[:17] == pytest.approx(base, abs=0.0)
    dx, dy = (1.9 + 3.04) / 7.6, (-0.95 - 0.76) / 7.6  # halved, over 3.8 m
    expected = [dx, dy, math.hypot(dx, dy), (1.25 - 2.5) / 5.0, (0.0 + 1.25) / 5.0,
                math.cos(math.pi / 2), math.sin(math.pi / 2)]  # target angle minus heading: pi/2
    assert observation[17:] == pytest.approx(np.array(expected, dtype=np.float32), abs=1e-6)
    assert relative_features(base) == pytest.approx(observation[17:], abs=0.0)


def test_relative_values_stay_within_one_over_the_whole_field():
    env = SSLPathPlanningEnv(approach="direct", relative_observation=True, target_velocity="random")
    for seed in range(200):
        observation, _ = env.reset(seed=seed)
        assert np.all(np.abs(observation[17:]) <= 1.0 + 1e-6)


def test_observation_clips_at_1_2_but_ten_rad_per_s_does_not_saturate():
    env = SSLPathPlanningEnv(approach="direct")
    spinning = Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0),))
    observation, _ = env.reset(options={"frame": spinning, "target": Target(1.0, 0.0, 0.0)})
    assert observation[14] == pytest.approx(1.0)
    too_fast = spinning._replace(blue=(spinning.blue[0]._replace(v_theta=30.0),))
    observation, _ = env.reset(options={"frame": too_fast, "target": Target(1.0, 0.0, 0.0)})
    assert observation[14] == pytest.approx(1.2)


def test_direct_action_is_field_frame_rotated_into_the_robot():
    env = SSLPathPlanningEnv(approach="direct")
    facing_up = Frame(0.0, Ball(1.0, 1.5), (Robot(0, False, 0.0, 0.0, math.pi / 2),))
    env.reset(options={"frame": facing_up, "target": Target(2.0, 0.0, 0.0)})
    for _ in range(40):
        _, _, _, _, info = env.step(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    robot = env.frame.blue[0]
    assert robot.v_x == pytest.approx(2.5, abs=0.01)  # moves along the field's +x
    assert abs(robot.v_y) < 0.01
    assert info["command"].v_y == pytest.approx(-2.5, abs=0.01)  # which is the robot's right


def test_direct_linear_speed_is_capped_at_max_velocity():
    env = SSLPathPlanningEnv(approach="direct")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1.0, 1.0, 0.0], dtype=np.float32))
    assert math.hypot(info["command"].v_x, info["command"].v_y) == pytest.approx(2.5)


def test_control_approach_drives_to_its_action_target():
    env = SSLPathPlanningEnv(approach="control")
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -2.0, 0.0, 0.0),))
    env.reset(options={"frame": start, "target": Target(2.0, 0.0, 0.0)})
    action = np.array([2.0 / 3.0, 0.0, 0.0, 0.0, 0.0], dtype=np.float32)  # x = 2 m of half length 3
    for _ in range(200):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    assert terminated and info["is_success"]
    assert info["control_target"] == pytest.approx(Target(2.0, 0.0, 0.0))
    assert info["reward_reached"] == 1.0


def test_control_action_origin_target_reads_the_action_as_offsets_from_the_target():
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -2.0, 0.5, 0.3),))
    target = Target(1.5, -0.5, 1.0, 0.4, -0.2)
    field_env = SSLPathPlanningEnv(approach="control")
    target_env = SSLPathPlanningEnv(approach="control", control_action_origin="target")
    offset = np.array([0.1, -0.25, 0.2, 0.0, -0.1], dtype=np.float32)
    target_env.reset(options={"frame": start, "target": target})
    info = target_env.step(offset)[4]
    assert info["control_target"] == pytest.approx(
        Target(1.5 + 0.1 * 3.0, -0.5 - 0.25 * 2.0, 1.0 - 0.1 * math.pi, 0.4 + 0.2 * 2.5, -0.2))
    # Action 0 is the no-RL baseline: the control handed the target itself drives the same ticks.
    field_env.reset(options={"frame": start, "target": target})
    target_env.reset(options={"frame": start, "target": target})
    absolute = np.array([target.x / 3.0, target.y / 2.0, target.v_x / 2.5, target.v_y / 2.5, target.theta / math.pi],
                        dtype=np.float32)
    for _ in range(40):
        a = field_env.step(absolute)[0]
        b = target_env.step(np.zeros(5, dtype=np.float32))[0]
        np.testing.assert_allclose(a, b, atol=1e-5)


def test_unknown_control_action_origin_is_refused():
    with pytest.raises(ValueError, match="control_action_origin"):
        SSLPathPlanningEnv(approach="control", control_action_origin="robot")


def test_out_of_range_actions_are_clipped():
    env = SSLPathPlanningEnv(approach="direct")
    env.reset(seed=1)
    _, _, _, _, huge = env.step(np.array([0.0, 0.0, 50.0], dtype=np.float32))
    env.reset(seed=1)
    _, _, _, _, one = env.step(np.array([0.0, 0.0, 1.0], dtype=np.float32))
    assert huge["command"] == one["command"]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf_action_raises_naming_the_action(bad):
    env = SSLPathPlanningEnv(approach="direct")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action contains NaN or inf"):
        env.step(np.array([0.0, bad, 0.0]))


def test_wrong_action_shape_raises():
    env = SSLPathPlanningEnv(approach="control")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        env.step(np.zeros(3))


def test_unknown_approach_and_field_list_the_valid_ones():
    with pytest.raises(ValueError, match="control, direct"):
        SSLPathPlanningEnv(approach="hierarchical")
    with pytest.raises(ValueError, match="div_a, div_b, hardware"):
        gym.make(sim.ENV_ID, field="full")
    with pytest.raises(ValueError, match="zero, random"):
        SSLPathPlanningEnv(target_velocity="fast")


def test_unknown_reset_option_is_rejected():
    env = SSLPathPlanningEnv()
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"targte": Target(0, 0, 0)})


def test_random_starts_respect_separation_and_target_velocity_mode():
    env = SSLPathPlanningEnv(target_velocity="zero", min_separation_m=1.0)
    moving = SSLPathPlanningEnv(target_velocity="random")
    for seed in range(30):
        env.reset(seed=seed)
        robot, target = env.frame.blue[0], env.target
        assert math.hypot(robot.x - target.x, robot.y - target.y) >= 1.0
        assert (target.v_x, target.v_y) == (0.0, 0.0)
        assert env.field.contains(target.x, target.y)
        moving.reset(seed=seed)
        assert math.hypot(moving.target.v_x, moving.target.v_y) <= 2.5
    speeds = []
    for seed in range(30):
        moving.reset(seed=seed)
        speeds.append(math.hypot(moving.target.v_x, moving.target.v_y))
    assert max(speeds) > 0.5


def test_short_hops_off_draw_the_uniform_targets_exactly_and_on_draw_hops_in_range():
    uniform, off = SSLPathPlanningEnv(), SSLPathPlanningEnv(short_hop_fraction=0.0, short_hop_max_m=0.9)
    for seed in range(20):  # 0 draws no coin: the same targets and the generator left in the same state
        uniform.reset(seed=seed)
        off.reset(seed=seed)
        assert uniform.target == off.target
        assert uniform.np_random.bit_generator.state == off.np_random.bit_generator.state
    hops = SSLPathPlanningEnv(short_hop_fraction=1.0, short_hop_max_m=0.9)
    mixed = SSLPathPlanningEnv(short_hop_fraction=0.5)
    distances, mixed_distances = [], []
    for seed in range(200):
        hops.reset(seed=seed)
        robot, target = hops.frame.blue[0], hops.target
        distances.append(math.hypot(target.x - robot.x, target.y - robot.y))
        assert hops.field.contains(target.x, target.y, START_INSET_M - 1e-9)
        mixed.reset(seed=seed)
        robot, target = mixed.frame.blue[0], mixed.target
        mixed_distances.append(math.hypot(target.x - robot.x, target.y - robot.y))
    assert 0.5 <= min(distances) and max(distances) <= 0.9 and max(distances) > 0.85 and min(distances) < 0.55
    short = sum(d <= 1.2 for d in mixed_distances) / len(mixed_distances)
    assert 0.5 < short < 0.75  # half drawn as hops, and a few uniform draws fall that close too


def test_truncates_after_max_episode_steps_and_reports_time():
    env = SSLPathPlanningEnv(approach="direct", max_episode_steps=1200)
    start = Frame(0.0, Ball(1.0, 1.5), (Robot(0, False, -2.0, 0.0, 0.0),))
    env.reset(options={"frame": start, "target": Target(2.0, 0.0, 0.0)})
    still = np.zeros(3, dtype=np.float32)
    for step in range(1, 1201):
        _, _, terminated, truncated, info = env.step(still)
        assert not terminated
        assert truncated == (step == 1200)
    assert info["elapsed_ms"] == pytest.approx(30_000.0)


def test_reward_object_is_called_with_previous_and_current_frame():
    calls = []

    def reward(previous, current, target):
        calls.append((previous.time_s, current.time_s, target))
        return RewardResult(-1.0, False, {"constant": -1.0})

    env = SSLPathPlanningEnv(reward=reward)
    env.reset(seed=0)
    _, value, _, _, info = env.step(env.action_space.sample())
    assert value == -1.0
    assert info["reward_constant"] == -1.0
    assert calls == [(0.0, pytest.approx(0.025), env.target)]


def test_render_rgb_array_draws_the_field():
    env = gym.make(sim.ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    image = env.render()
    assert image.shape == (460, 660, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 4  # more than the bare grass


def test_action_repeat_holds_the_action_and_keeps_time_exact():
    start = Frame(0.0, Ball(1.0, 1.5), (Robot(0, False, -2.0, 0.0, 0.0),))
    target = Target(2.0, 0.0, 0.0)
    single = SSLPathPlanningEnv(approach="direct", max_episode_steps=40)
    repeated = SSLPathPlanningEnv(approach="direct", max_episode_steps=40, action_repeat=4)
    action = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    single.reset(options={"frame": start, "target": target})
    repeated.reset(options={"frame": start, "target": target})
    total = 0.0
    for _ in range(4):
        _, reward, *_ = single.step(action)
        total += reward
    _, reward, _, _, info = repeated.step(action)
    assert info["elapsed_ms"] == pytest.approx(100.0)
    assert repeated.frame == single.frame
    assert reward == pytest.approx(total)
    steps = 1
    while True:  # the time limit counts 25 ms ticks, so 40 ticks are 10 actions of 4
        *_, terminated, truncated, info = repeated.step(np.zeros(3, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and steps == 10 and info["elapsed_ms"] == pytest.approx(1000.0)


def test_action_repeat_stops_at_the_tick_that_terminates():
    start = Frame(0.0, Ball(1.0, 1.5), (Robot(0, False, 0.0, 0.0, 0.0),))
    finish_ms = {}
    for repeat in (1, 8):
        env = SSLPathPlanningEnv(approach="direct", action_repeat=repeat)
        env.reset(options={"frame": start, "target": Target(0.55, 0.0, 0.0)})
        while True:
            _, _, terminated, truncated, info = env.step(np.array([0.5, 0.0, 0.0], dtype=np.float32))
            if terminated or truncated:
                break
        assert terminated
        finish_ms[repeat] = info["elapsed_ms"]
    assert finish_ms[8] == finish_ms[1]
    assert finish_ms[1] % 200.0 != 0.0  # so the check above could have failed


@pytest.mark.parametrize("repeat", [0, -1, 1.5, True])
def test_action_repeat_must_be_a_positive_integer(repeat):
    with pytest.raises(ValueError, match="action_repeat"):
        SSLPathPlanningEnv(action_repeat=repeat)


def test_a_steps_info_deep_copies_as_cheaply_as_a_number():
    """SB3's DummyVecEnv deep-copies every step's info: the immutable entities are their own copies."""
    import copy

    from sim.entities import Command, Frame, Target

    env = SSLPathPlanningEnv(action_repeat=4)
    env.reset(seed=3)
    _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
    copied = copy.deepcopy(info)
    assert copied == info and copied is not info
    assert all(a is b for a, b in zip(copied["frames"], info["frames"], strict=True))
    assert all(isinstance(f, Frame) for f in info["frames"]) and len(info["frames"]) == 5
    assert copy.deepcopy(info["command"]) is info["command"] and isinstance(info["command"], Command)
    assert copy.deepcopy(info["control_target"]) is info["control_target"]
    assert isinstance(info["control_target"], Target)


PLAN_LIMITS = BangBangLimits(max_acceleration_m_s2=2.35, max_velocity_m_s=2.5)


def reach_state(previous, current, target):
    """Terminates at the thesis's tolerances of position, heading and velocity."""
    done = arrived(current.blue[0], target, THESIS_TOLERANCES)
    return RewardResult(float(done), done, {})


def test_plan_observation_appends_the_followers_command_from_the_observed_state():
    frame = Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, -2.0, 0.5, 0.3, 0.4, -0.2, 1.0),))
    target = Target(1.5, -1.0, 2.0, 1.2, 0.6)
    plain = SSLPathPlanningEnv(approach="direct", relative_observation=True)
    planned = SSLPathPlanningEnv(approach="direct", relative_observation=True, plan_observation=PLAN_LIMITS,
                                 action_repeat=8)
    base, _ = plain.reset(options={"frame": frame, "target": target})
    observation, _ = planned.reset(options={"frame": frame, "target": target})
    assert planned.observation_space.shape == (17 + RELATIVE_SIZE + PLAN_SIZE,)
    assert planned.observation_space.contains(observation)
    assert observation[:-PLAN_SIZE] == pytest.approx(base, abs=0.0)  # the thesis's and relative values stay
    motion = follow_bangbang(frame.blue[0], target, PLAN_LIMITS, FollowGains(lookahead_s=8 * 0.025))
    expected = [motion.v_x / 2.5, motion.v_y / 2.5, motion.omega / 10.0]
    assert math.hypot(motion.v_x, motion.v_y) < 2.5  # not scaled back here
    assert observation[-PLAN_SIZE:] == pytest.approx(np.array(expected, dtype=np.float32), abs=1e-4)
    # the features are the observation's own: recomputed from the thesis's 17 values
    assert plan_features(base[:17], 3.8, 2.5, 10.0, PLAN_LIMITS, FollowGains(lookahead_s=0.2)) == pytest.approx(
        observation[-PLAN_SIZE:], abs=0.0)


def test_plan_features_scale_a_command_above_the_speed_limit_back_to_it():
    # faster than the limit, so the plan brakes: 0.2 s later it still asks for 3.0 - 0.47 m/s
    fast = Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, -2.5, 0.0, 0.0, 3.0, 0.0),))
    env = SSLPathPlanningEnv(approach="direct", plan_observation=PLAN_LIMITS, action_repeat=8)
    observation, _ = env.reset(options={"frame": fast, "target": Target(2.5, 0.0, 0.0)})
    assert follow_bangbang(fast.blue[0], env.target, PLAN_LIMITS, FollowGains(lookahead_s=0.2)).v_x > 2.5
    assert math.hypot(*observation[-3:-1]) == pytest.approx(1.0, abs=1e-5)


def test_retarget_recomputes_the_plan_features_for_the_new_goal():
    env = SSLPathPlanningEnv(approach="direct", target_velocity="random", relative_observation=True,
                             plan_observation=PLAN_LIMITS, action_repeat=8)
    observation, _ = env.reset(seed=5)
    for _ in range(6):
        observation, *_ = env.step(env.action_space.sample())
    other = Target(-1.0, 1.0, 0.5, -1.5, 0.5)
    retargeted = env.retarget(observation, other)
    env._target = other
    np.testing.assert_allclose(retargeted, env._observe(env.perceived_frame), atol=1e-6)
    assert not np.allclose(retargeted[-PLAN_SIZE:], observation[-PLAN_SIZE:])


def test_retarget_many_gives_retargets_values_to_the_bit():
    # hindsight relabelling retargets a whole episode at once; what it stores must be what retarget gives
    from sim.env import plan_features_many

    env = SSLPathPlanningEnv(approach="direct", target_velocity="random", relative_observation=True,
                             plan_observation=PLAN_LIMITS, action_repeat=8)
    rng = np.random.default_rng(6)
    observations = []
    for episode in range(4):
        observation, _ = env.reset(seed=episode)
        for _ in range(25):
            observation, _, terminated, truncated, _ = env.step(env.action_space.sample())
            observations.append(observation)
            if terminated or truncated:
                break
    targets = [Target(*(float(value) for value in (*rng.uniform(-2.5, 2.5, 2), rng.uniform(-3.0, 3.0),
                                                   *rng.uniform(-1.7, 1.7, 2))))
               for _ in observations]
    expected = np.stack([env.retarget(observation, target) for observation, target in zip(observations, targets)])
    assert env.retarget_many(observations, targets).tobytes() == expected.tobytes()
    thesis = np.stack(observations)[:, :17]
    expected = np.stack([plan_features(row, 3.8, 2.5, 10.0, PLAN_LIMITS, FollowGains()) for row in thesis])
    assert plan_features_many(thesis, 3.8, 2.5, 10.0, PLAN_LIMITS, FollowGains()).tobytes() == expected.tobytes()
    assert env.retarget_many([], []).shape == (0, env.observation_space.shape[0])
    with pytest.raises(ValueError, match="as many observations as targets"):
        env.retarget_many(observations[:2], targets[:1])


def test_copying_the_plan_features_meets_a_moving_target():
    # A direct planner that returns the plan features sends the follower's command, held for the action's ticks.
    env = SSLPathPlanningEnv(approach="direct", reward=reach_state, plan_observation=PLAN_LIMITS, action_repeat=8)
    start = Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, -2.0, -1.0, 0.0),))
    target = Target(1.0, 0.5, 1.0, 1.5, 0.0)
    observation, _ = env.reset(options={"frame": start, "target": target})
    for _ in range(100):
        observation, _, terminated, truncated, info = env.step(observation[-PLAN_SIZE:])
        if terminated or truncated:
            break
    assert terminated, f"not there after {info['elapsed_ms']} ms: {env.frame.blue[0]}"
    plan_ms = plan((-2.0, -1.0), (0.0, 0.0), (1.0, 0.5), (1.5, 0.0), PLAN_LIMITS).total_time_s * 1000.0
    assert info["elapsed_ms"] <= 1.3 * plan_ms
    thesis_only = SSLPathPlanningEnv(approach="direct")
    assert thesis_only.observation_space.shape == (17,)  # off unless asked for


def test_the_benchs_retargeting_figures_come_from_identical_outputs():
    from study.tools.sim_bench import retarget_us

    batched, one_by_one, rows = retarget_us(1, steps=4, episodes=2)  # raises if retarget_many ever differed
    assert batched > 0.0 and one_by_one > 0.0 and rows == 4 * 2 * 4


# ------------------------------------------------------------------ options
def test_the_keyword_arguments_become_one_frozen_options_object():
    limits = BangBangLimits(2.353, 2.5)
    env = SSLPathPlanningEnv(approach="direct", field="div_b", target_velocity="random", max_velocity_m_s=2,
                             action_repeat=2, relative_observation=1, control_action_origin="target",
                             plan_observation=limits)
    options = env.options
    assert isinstance(options, EnvOptions)
    assert options == EnvOptions(approach="direct", field="div_b", target_velocity="random", max_velocity_m_s=2,
                                 action_repeat=2, relative_observation=True, control_action_origin="target",
                                 plan_observation=limits)
    assert options.field is sim.get_field("div_b") and env.field is options.field  # a name is stored as its Field
    assert type(options.max_velocity_m_s) is float and options.relative_observation is True
    assert env.reward_function == sim.ReachPosition() and env.control_params == sim.ControlParams()  # the defaults
    assert (env.approach, env.target_velocity, env.action_repeat, env.plan_observation) == ("direct", "random", 2, limits)
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.approach = "control"
    with pytest.raises(AttributeError):
        env.approach = "control"  # fixed at construction, like the spaces built from it


def test_perception_stays_assignable_and_the_options_follow():
    env = SSLPathPlanningEnv()
    noise = lambda frame: frame
    env.perception = noise
    assert env.perception is noise and env.options.perception is noise
    assert env.options == EnvOptions(perception=noise)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"approach": "drive"}, "unknown approach 'drive'; valid approaches: control, direct"),
    ({"target_velocity": "fast"}, "unknown target_velocity 'fast'; valid modes: zero, random"),
    ({"control_action_origin": "robot"}, "unknown control_action_origin 'robot'; valid control action origins: field, target"),
    ({"render_mode": "human"}, "unknown render_mode 'human'; valid: None, 'rgb_array'"),
    ({"field": "div_c"}, "unknown field 'div_c'; valid fields: div_a, div_b, hardware"),
    ({"max_velocity_m_s": 0.0}, "max_velocity_m_s must be positive and finite, got 0.0"),
    ({"max_angular_velocity_rad_s": math.inf}, "max_angular_velocity_rad_s must be positive and finite"),
    ({"min_separation_m": "far"}, "min_separation_m must be a positive finite number, got 'far'"),
    ({"max_episode_steps": 0}, "max_episode_steps must be an integer >= 1, got 0"),
    ({"action_repeat": 1.5}, "action_repeat must be an integer >= 1, got 1.5"),
    ({"action_repeat": True}, "action_repeat must be an integer >= 1, got True"),
    ({"n_blue": 0}, "n_blue must be an integer >= 1, got 0"),
    ({"n_yellow": -1}, "n_yellow must be an integer >= 0, got -1"),
    ({"plan_observation": True}, "plan_observation must be None or a sim.bangbang.BangBangLimits, got bool"),
    ({"target_filter": 3}, "target_filter must be None or a predicate"),
    ({"control_params": {"angle_kp": 5.0}}, "control_params must be None or a sim.control.ControlParams"),
    ({"min_separation_m": 3.6}, "min_separation_m 3.6 does not fit on field 'hardware'"),
    ({"short_hop_fraction": 1.5}, "short_hop_fraction must be a number in [0, 1], got 1.5"),
    ({"short_hop_fraction": 0.5, "short_hop_max_m": 0.4}, "short_hop_max_m must be a number above min_separation_m"),
    ({"short_hop_fraction": 0.5, "short_hop_max_m": math.nan}, "short_hop_max_m must be a number above"),
])
def test_an_invalid_option_is_refused_naming_it_and_what_is_valid(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        EnvOptions(**kwargs)
    with pytest.raises(ValueError, match=re.escape(message)):
        SSLPathPlanningEnv(**kwargs)


def test_replacing_an_option_validates_it_again():
    options = EnvOptions()
    assert options.replace(approach="direct").approach == "direct"
    with pytest.raises(ValueError, match="unknown approach 'drive'"):
        options.replace(approach="drive")


def test_numpy_integers_are_accepted_as_counts():
    options = EnvOptions(max_episode_steps=np.int64(300), n_yellow=np.int32(1))
    assert type(options.max_episode_steps) is int and options.max_episode_steps == 300 and options.n_yellow == 1


def test_the_names_other_modules_import_from_sim_env_stay_there():
    import sim.env
    import sim.observation
    import sim.options

    for name in ("APPROACHES", "CONTROL_ACTION_ORIGINS", "START_INSET_M", "TARGET_VELOCITY_MODES", "EnvOptions"):
        assert getattr(sim.env, name) is getattr(sim.options, name)
    for name in ("PLAN_SIZE", "RELATIVE_SIZE", "OBSERVATION_CLIP", "relative_features", "plan_features",
                 "plan_features_many"):
        assert getattr(sim.env, name) is getattr(sim.observation, name)
