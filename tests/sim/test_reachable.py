"""The feasibility filter of random targets: sim.reachable and the environment's target_filter."""

import math

import numpy as np
import pytest

from sim.bangbang import BangBangLimits
from sim.entities import Robot, Target
from sim.env import MAX_TARGET_DRAWS, SSLPathPlanningEnv
from sim.field import get_field
from sim.reachable import ReachableTargets

FIELD = get_field("hardware")
LIMITS = BangBangLimits(2.35, 2.5)
REACHABLE = ReachableTargets(FIELD, LIMITS, 10.0)


def at_rest(x, y):
    return Robot(0, False, x, y, 0.0)


def test_a_target_that_needs_a_run_up_beyond_the_field_line_is_rejected():
    # From rest at x = 2.0 to x = 2.7 moving at -2.5 m/s: the robot must brake from -2.5 over
    # 2.5^2 / (2 * 2.35) = 1.33 m beyond the target first, past the line at x = 3.0.
    start, target = at_rest(2.0, 0.0), Target(2.7, 0.0, 0.0, -2.5, 0.0)
    assert REACHABLE.arrival_s(start, target) is None
    assert not REACHABLE(start, target)
    # The same state approached from the other end of the field has room for the run-up.
    assert REACHABLE(at_rest(-2.0, 0.0), Target(-1.0, 0.0, 0.0, -2.5, 0.0))


def test_a_target_at_rest_inside_the_field_is_reachable_in_the_plans_time():
    start, target = at_rest(-2.9, -1.9), Target(2.9, 1.9, 0.0)
    arrival = REACHABLE.arrival_s(start, target)
    # the straight line's bang-bang time at 2.35 m/s^2 and 2.5 m/s: up to speed, cruise, brake to rest
    distance_m, ramp_s = math.hypot(5.8, 3.8), 2.5 / 2.35
    closed_form_s = 2 * ramp_s + (distance_m - 2.35 * ramp_s**2) / 2.5  # 3.837 s
    # the plan synchronises its two axes (study's bang-bang): under a millisecond slower than the straight line
    assert arrival == pytest.approx(closed_form_s, abs=1e-3) and arrival >= closed_form_s


def test_the_time_limit_and_the_speed_limit_reject():
    start, target = at_rest(-2.9, -1.9), Target(2.9, 1.9, 0.0)
    assert not ReachableTargets(FIELD, LIMITS, 1.0)(start, target)
    assert not REACHABLE(at_rest(0.0, 0.0), Target(1.0, 0.0, 0.0, 2.6, 0.0))


def test_the_inset_rejects_routes_that_only_touch_the_line_region():
    start, target = at_rest(-2.9, 0.0), Target(2.9, 0.0, 0.0)
    assert REACHABLE(start, target)
    assert not ReachableTargets(FIELD, LIMITS, 10.0, inset_m=0.2)(start, target)


@pytest.mark.parametrize("label, kwargs", [("time_limit_s", {"time_limit_s": 0.0}),
                                           ("inset_m", {"inset_m": -0.1}),
                                           ("sample_s", {"sample_s": math.nan})])
def test_bad_arguments_name_themselves(label, kwargs):
    values = {"field": FIELD, "limits": LIMITS, "time_limit_s": 10.0} | kwargs
    with pytest.raises(ValueError, match=label):
        ReachableTargets(**values)


def draws(env, seeds):
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append((env.frame.blue[0], env.target))
    return out


def test_the_environment_never_samples_a_target_the_filter_rejects():
    unfiltered = draws(SSLPathPlanningEnv("direct", target_velocity="random"), range(300))
    rejected_unfiltered = sum(not REACHABLE(robot, target) for robot, target in unfiltered)
    assert rejected_unfiltered > 5  # the test can fail: without the filter such targets come up
    env = SSLPathPlanningEnv("direct", target_velocity="random", target_filter=REACHABLE)
    filtered = draws(env, range(300))
    assert all(REACHABLE(robot, target) for robot, target in filtered)
    assert env.targets_rejected >= rejected_unfiltered  # a redraw can be rejected too
    assert env.targets_drawn == 300 + env.targets_rejected
    # Accepted draws are the unfiltered ones wherever the first draw passed.
    same = [f == u for f, u, in zip(filtered, unfiltered, strict=True) if REACHABLE(*u)]
    assert all(same) and len(same) == 300 - rejected_unfiltered


def test_the_filtered_targets_are_a_function_of_the_seed():
    first = draws(SSLPathPlanningEnv("control", target_velocity="random", target_filter=REACHABLE), [3, 7, 3])
    second = draws(SSLPathPlanningEnv("control", target_velocity="random", target_filter=REACHABLE), [3, 7, 3])
    assert first == second and first[0] == first[2]


def test_a_filter_that_rejects_everything_is_an_error_that_names_it():
    env = SSLPathPlanningEnv("direct", target_velocity="random", target_filter=lambda robot, target: False)
    with pytest.raises(RuntimeError, match=f"rejected {MAX_TARGET_DRAWS} targets"):
        env.reset(seed=0)


def test_an_explicit_target_is_not_filtered():
    env = SSLPathPlanningEnv("direct", target_velocity="random", target_filter=lambda robot, target: False)
    target = Target(2.7, 0.0, 0.0, 2.5, 0.0)
    env.reset(seed=0, options={"target": target})
    assert env.target == target and env.targets_drawn == 0


def test_retarget_rebuilds_the_target_values_and_the_relative_features():
    env = SSLPathPlanningEnv("direct", target_velocity="random", relative_observation=True)
    observation, _ = env.reset(seed=4)
    other = Target(1.0, -0.5, 2.0, 0.7, -1.1)
    retargeted = env.retarget(observation, other)
    env.reset(seed=4, options={"frame": env.frame, "target": other})
    np.testing.assert_allclose(retargeted, env._observe(env.frame), atol=1e-6)
    np.testing.assert_array_equal(env.retarget(retargeted, env.target), retargeted)
    assert not np.allclose(retargeted[:6], observation[:6])


def test_info_frames_hold_the_start_and_each_tick():
    env = SSLPathPlanningEnv("direct", action_repeat=3, max_episode_steps=100)
    env.reset(seed=1)
    before = env.frame
    _, _, _, _, info = env.step(np.zeros(3, dtype=np.float32))
    frames = info["frames"]
    assert len(frames) == 4 and frames[0] == before and frames[-1] == env.frame
    assert [round(f.time_s, 6) for f in frames] == [0.0, 0.025, 0.05, 0.075]
