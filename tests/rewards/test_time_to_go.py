"""The design that charges time (rewards/time_to_go.py): its ticks, its end, and that its shaping telescopes."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rewards
from rewards.time_to_go import TICK_S, planned_time_s
from sim.bangbang import BangBangLimits, plan
from sim.entities import Ball, Frame, Robot, Target
from sim.reward import tick_by_tick

AT_ORIGIN = Target(0.0, 0.0, 0.0)
LIMITS = BangBangLimits(2.353, 2.5)  # RewardParams' defaults


def frame(x, theta=0.0, v_x=0.0, v_y=0.0, y=0.0):
    return Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, x, y, theta, v_x, v_y),))


def design(**params):
    return rewards.get("time_to_go", params)


def test_registered_after_the_thesis_designs():
    assert rewards.names()[-1] == "time_to_go" and rewards.names()[:8] == list(rewards.THESIS_VARIANTS)


def test_standing_still_far_away_is_charged_the_tick():
    result = design(k_time=10.0)(frame(2.0), frame(2.0), AT_ORIGIN)
    assert result.reward == pytest.approx(-10.0 * TICK_S, abs=1e-12)
    assert result.terminated is False and result.terms == {"time": result.reward}


def test_the_time_to_go_is_the_bang_bang_plan_or_the_turn_left():
    params = rewards.get("time_to_go").params
    assert planned_time_s(frame(1.5, v_x=-0.7, v_y=0.3), AT_ORIGIN, params) == plan(
        (1.5, 0.0), (-0.7, 0.3), (0.0, 0.0), (0.0, 0.0), LIMITS).total_time_s
    # The same frame planned for other params is planned again, not remembered.
    passing, moving = frame(-0.005, v_x=-0.7), Target(0.0, 0.0, 0.0, -0.7, 0.0)  # 5 mm past a target that moves on
    exact = planned_time_s(passing, moving, params)
    slack = rewards.get("time_to_go", {"time_position_slack_m": 0.02}).params
    slacked = planned_time_s(passing, moving, slack)
    assert exact == plan((-0.005, 0.0), (-0.7, 0.0), (0.0, 0.0), (-0.7, 0.0), LIMITS).total_time_s
    assert slacked == plan((-0.005, 0.0), (-0.7, 0.0), (0.0, 0.0), (-0.7, 0.0), LIMITS,
                           position_slack_m=0.02).total_time_s
    assert exact > slacked + 0.1  # the exact plan goes past and comes back
    # At the target position, turned 2 rad: the turn beyond the 7.5 degree tolerance at 10 rad/s.
    assert planned_time_s(frame(0.0, theta=2.0), AT_ORIGIN, params) == pytest.approx((2.0 - math.radians(7.5)) / 10.0)


def test_a_tick_pays_the_plan_time_it_saves_less_its_duration():
    previous, current = frame(1.0, v_x=-1.0), frame(0.975, v_x=-1.05)
    params = rewards.get("time_to_go").params
    saved = planned_time_s(previous, AT_ORIGIN, params) - planned_time_s(current, AT_ORIGIN, params)
    assert design(k_time=4.0)(previous, current, AT_ORIGIN).reward == pytest.approx(4.0 * (saved - TICK_S), abs=1e-12)
    shaped = design(k_time=4.0, progress_discount=0.9)(previous, current, AT_ORIGIN).reward
    assert shaped == pytest.approx(4.0 * (planned_time_s(previous, AT_ORIGIN, params)
                                          - 0.9 * planned_time_s(current, AT_ORIGIN, params) - TICK_S), abs=1e-12)


def test_terminal_inside_every_tolerance_with_nothing_left_to_go():
    previous, current = frame(0.15, v_x=-0.3), frame(0.09, theta=0.1, v_x=-0.15)
    params = rewards.get("time_to_go").params
    result = design(k_time=10.0)(previous, current, AT_ORIGIN)
    assert result.terminated is True
    assert result.reward == pytest.approx(10.0 * (planned_time_s(previous, AT_ORIGIN, params) - TICK_S), abs=1e-12)
    # Any one error outside its tolerance keeps the episode going.
    for outside in (frame(0.11, v_x=-0.15), frame(0.09, theta=0.2), frame(0.09, v_x=-0.25)):
        assert design()(previous, outside, AT_ORIGIN).terminated is False


def test_the_success_bonus_is_paid_on_the_terminal_step():
    previous, current = frame(0.15, v_x=-0.3), frame(0.09, v_x=-0.15)
    plain = design(k_time=10.0)(previous, current, AT_ORIGIN).reward
    assert design(k_time=10.0, success_bonus=10.0)(previous, current, AT_ORIGIN).reward == pytest.approx(plain + 10.0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-2.0, 2.0), st.floats(-1.5, 1.5), st.floats(-2.0, 2.0), st.floats(-1.5, 1.5),
                          st.floats(-3.0, 3.0)), min_size=2, max_size=12))
def test_undiscounted_the_episode_sum_is_the_first_plan_time_less_the_time_taken(states):
    """The shaping telescopes: whatever the path, the sum is K (T(first) - T(last) - ticks), T(last) 0 at the end."""
    frames = [Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, x, y, theta, v_x, v_y),))
              for x, v_x, y, v_y, theta in states]
    reward = design(k_time=3.0)
    total, terminated = tick_by_tick(reward, frames, AT_ORIGIN)
    ticks = next((i for i in range(1, len(frames)) if reward(frames[i - 1], frames[i], AT_ORIGIN).terminated),
                 len(frames) - 1)
    last = 0.0 if terminated else planned_time_s(frames[ticks], AT_ORIGIN, reward.params)
    expected = 3.0 * (planned_time_s(frames[0], AT_ORIGIN, reward.params) - last - ticks * TICK_S)
    assert total == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_its_parameters_are_checked():
    with pytest.raises(rewards.RewardParamsError, match="time_plan_acceleration_m_s2"):
        design(time_plan_acceleration_m_s2=0.0)
    with pytest.raises(rewards.RewardParamsError, match="k_time"):
        design(k_time=-1.0)
    with pytest.raises(rewards.RewardParamsError, match="time_position_slack_m"):
        design(time_position_slack_m=-0.01)
    assert design(time_position_slack_m=0.0).params.time_position_slack_m == 0.0


def test_each_frame_of_an_episode_is_planned_once(monkeypatch):
    # A tick's previous frame is the last tick's current one: looked up, not planned again.
    import rewards.time_to_go as module

    calls = []
    original = module.plan_time_s
    monkeypatch.setattr(module, "plan_time_s", lambda *args, **kwargs: calls.append(args) or original(*args, **kwargs))
    reward = design()
    frames = [frame(2.0 - 0.05 * i, v_x=-1.0) for i in range(11)]
    for previous, current in zip(frames, frames[1:]):
        reward(previous, current, AT_ORIGIN)
    assert len(calls) == len(frames)
