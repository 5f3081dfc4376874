import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rewards
from rewards.params import RewardParams, RewardParamsError
from sim.entities import Ball, Frame, Robot, Target
from sim import reward as sim_reward
from sim.env import SSLPathPlanningEnv
from sim.reward import RewardResult

THESIS_NAMES = [
    "initial",
    "angle_adjust_radius",
    "angle_none",
    "angle_full_path",
    "velocity_tolerance",
    "velocity_reward",
    "velocity_terminal",
    "final",
]


def test_registry_lists_the_eight_thesis_variants_in_order_then_ours():
    assert list(rewards.THESIS_VARIANTS) == THESIS_NAMES
    assert rewards.names() == [*THESIS_NAMES, "time_to_go"]


def test_unknown_variant_lists_the_valid_names():
    with pytest.raises(rewards.UnknownVariantError, match="valid variants: initial, angle_adjust_radius"):
        rewards.get("finale")


def test_misspelt_parameter_is_an_error_with_a_suggestion():
    with pytest.raises(RewardParamsError, match="did you mean 'k_angle'"):
        rewards.get("final", {"k_angel": 2.0})


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"distance_tolerance_m": 0.0}, "must be > 0"),
        ({"velocity_tolerance_m_s": -0.1}, "must be > 0"),
        ({"k_velocity": -1.0}, "must be >= 0"),
        ({"k_distance": "1"}, "must be a number"),
        ({"k_distance": True}, "must be a number"),
        ({"max_position_m": math.nan}, "must be finite"),
        ({"angle_tolerance_rad": 4.0}, "below pi"),
    ],
)
def test_bad_parameter_values_are_rejected(overrides, message):
    with pytest.raises(RewardParamsError, match=message):
        RewardParams.from_mapping(overrides)


def test_get_accepts_params_object_mapping_or_defaults():
    assert rewards.get("final").params == RewardParams()
    assert rewards.get("final", {"k_angle": 0.5}).params.k_angle == 0.5
    params = RewardParams(distance_tolerance_m=0.2)
    assert rewards.get("initial", params).params is params


finite = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def frames(draw):
    robot = Robot(0, False, draw(finite), draw(finite), draw(st.floats(-math.pi, math.pi)), draw(finite), draw(finite))
    return Frame(0.0, Ball(0.0, 0.0), (robot,))


@settings(max_examples=200, deadline=None)
@given(previous=frames(), current=frames(), name=st.sampled_from(THESIS_NAMES))
def test_every_variant_is_pure_and_its_terms_sum_to_the_total(previous, current, name):
    target = Target(0.5, -0.5, 1.0, 0.3, 0.0)
    reward = rewards.get(name)
    first = reward(previous, current, target)
    reward(current, previous, target)  # a call in between must not change anything
    second = reward(previous, current, target)
    assert first == second
    assert set(first.terms) == {"distance", "angle", "velocity", "terminal"}
    assert math.isfinite(first.reward)
    assert sum(first.terms.values()) == pytest.approx(first.reward, abs=1e-12)


@pytest.mark.parametrize("name", THESIS_NAMES)
@pytest.mark.parametrize("approach", ["control", "direct"])
def test_each_variant_plugs_into_the_environment(name, approach):
    env = SSLPathPlanningEnv(approach=approach, reward=rewards.get(name))
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(env.action_space.sample())
    assert not terminated
    assert reward == pytest.approx(sum(info[f"reward_{t}"] for t in ("distance", "angle", "velocity", "terminal")))
    # Started in the target state at rest, any design ends on the first step.
    at_target = Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, 0.5, 0.5, 0.2),))
    env.reset(options={"frame": at_target, "target": Target(0.5, 0.5, 0.2)})
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    if approach == "control":  # the control's own target: stay put, keep the heading
        zero = np.array([0.5 / 3.0, 0.5 / 2.0, 0.0, 0.0, 0.2 / math.pi], dtype=np.float32)
    _, _, terminated, _, info = env.step(zero)
    assert terminated and info["is_success"]


def test_success_bonus_is_added_to_the_terminal_term_of_the_ending_step_only():
    target = Target(1.0, 0.0, 0.0)
    far = Frame(0.0, Ball(0.0, 1.0), (Robot(0, False, 0.0, 0.0, 0.0),))
    near = Frame(0.025, Ball(0.0, 1.0), (Robot(0, False, 0.5, 0.0, 0.0),))
    there = Frame(0.05, Ball(0.0, 1.0), (Robot(0, False, 0.95, 0.0, 0.0),))
    plain, bonus = rewards.get("initial"), rewards.get("initial", {"success_bonus": 5.0})
    assert bonus(far, near, target) == plain(far, near, target)
    ended = bonus(near, there, target)
    assert ended.terminated and ended.reward == pytest.approx(plain(near, there, target).reward + 5.0)
    assert ended.terms["terminal"] == pytest.approx(5.0)
    assert sum(ended.terms.values()) == pytest.approx(ended.reward)


def test_success_bonus_must_not_be_negative():
    with pytest.raises(RewardParamsError, match="success_bonus"):
        rewards.get("final", {"success_bonus": -1.0})


@st.composite
def tick_sequences(draw):
    """A start frame and up to 8 ticks, some drawn near the target so that designs terminate mid-way."""
    target = Target(0.5, -0.5, 1.0, draw(st.floats(-0.5, 0.5)), 0.0)
    near = st.floats(-0.08, 0.08)

    def frame(close):
        if close:
            x, y, theta = 0.5 + draw(near), -0.5 + draw(near), 1.0 + draw(st.floats(-0.1, 0.1))
            v_x, v_y = target.v_x + draw(st.floats(-0.25, 0.25)), draw(st.floats(-0.25, 0.25))
        else:
            x, y, theta, v_x, v_y = draw(finite), draw(finite), draw(st.floats(-math.pi, math.pi)), draw(finite), 0.0
        return Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, x, y, theta, v_x, v_y),))

    closeness = draw(st.lists(st.booleans(), min_size=1, max_size=9))
    return [frame(close) for close in closeness], target


def _tick_by_tick_sum(reward, frames, target):
    total = 0.0
    for previous, current in zip(frames[:-1], frames[1:]):
        result = reward(previous, current, target)
        total += result.reward
        if result.terminated:
            return total, True
    return total, False


@settings(max_examples=300, deadline=None)
@given(sequence=tick_sequences(), name=st.sampled_from(THESIS_NAMES), bonus=st.sampled_from([0.0, 5.0]))
def test_over_ticks_gives_the_floats_of_the_tick_by_tick_sum(sequence, name, bonus):
    frames, target = sequence
    reward = rewards.get(name, {"success_bonus": bonus})
    assert reward.over_ticks(frames, target) == _tick_by_tick_sum(reward, frames, target)
    assert sim_reward.summed_over_ticks(reward, frames, target) == _tick_by_tick_sum(reward, frames, target)


def test_over_ticks_stops_at_the_first_terminating_tick_and_says_so():
    target = Target(1.0, 0.0, 0.0)
    far, near, there = (Frame(0.0, Ball(0.0, 1.0), (Robot(0, False, x, 0.0, 0.0),)) for x in (0.0, 0.5, 0.95))
    reward = rewards.get("initial")
    total, terminated = reward.over_ticks([far, near, there, far], target)
    assert terminated and total == reward(far, near, target).reward + reward(near, there, target).reward
    assert reward.over_ticks([far, near], target) == (reward(far, near, target).reward, False)
    assert reward.over_ticks([far], target) == (0.0, False)


def test_a_design_written_on_frames_is_summed_through_its_frame_level_calls():
    calls = []

    def on_frames(previous, current, target, params):
        calls.append(current)
        return RewardResult(1.5, current is frames[-1], {"terminal": 1.5})

    frames = [Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, x, 0.0, 0.0),)) for x in (0.0, 0.1, 0.2)]
    reward = rewards.Reward("custom", RewardParams(), on_frames)
    assert reward.over_ticks(frames, Target(1.0, 0.0, 0.0)) == (3.0, True) and calls == frames[1:]
    # A reward of the simulator's interface with no over_ticks is summed tick by tick too.
    reach = sim_reward.ReachPosition(tolerance_m=0.15)
    assert sim_reward.summed_over_ticks(reach, frames, Target(0.3, 0.0, 0.0)) == (1.0, True)


def test_every_thesis_design_keeps_its_errors_rule_and_its_name_and_spec():
    for name in THESIS_NAMES:
        design = rewards.registry.VARIANTS[name]
        assert design.__name__ == name and design.by_errors.__name__ == name
        assert design.__doc__ and design.__doc__ == design.by_errors.__doc__
