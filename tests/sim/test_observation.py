"""The observation's encodings on their own, and as the environment composes them."""

import math

import numpy as np
import pytest

from sim.bangbang import BangBangLimits
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.follow import STEP_S, FollowGains
from sim.observation import (
    OBSERVATION_CLIP,
    PLAN_SIZE,
    RELATIVE_SIZE,
    Observation,
    PlanObservation,
    RelativeObservation,
    ThesisObservation,
    observation_factory,
    plan_features,
    relative_features,
)
from sim.options import EnvOptions

LIMITS = BangBangLimits(2.353, 2.5)
# Scales chosen so every value below is a short fraction: 4 m, 2 m/s, 8 rad/s; the ball's 6.5 m/s is fixed.
THESIS = ThesisObservation(max_position_m=4.0, max_velocity_m_s=2.0, max_angular_velocity_rad_s=8.0, n_robots=2)
FRAME = Frame(
    0.0,
    Ball(1.0, -2.0, 3.25, -6.5),
    (Robot(0, False, -2.0, 1.0, math.pi / 2, 1.0, -0.5, 4.0),),
    (Robot(0, True, 3.0, 0.5, math.pi, 0.0, 0.0, -2.0),),
)
TARGET = Target(2.0, -1.0, 0.0, 0.5, 0.0)
EXPECTED = [
    0.5, -0.25, 0.25, 0.0, 1.0, 0.0,  # target: position / 4, velocity / 2, cos, sin
    0.25, -0.5, 0.5, -1.0,  # ball: position / 4, velocity / 6.5
    -0.5, 0.25, 0.5, -0.25, 0.5, math.cos(math.pi / 2), 1.0,  # blue 0: position, velocity, omega / 8, cos, sin
    0.75, 0.125, 0.0, 0.0, -0.25, -1.0, math.sin(math.pi),  # yellow 0
]


def test_thesis_observation_has_17_values_and_7_per_other_robot():
    assert ThesisObservation(3.8, 2.5, 10.0, n_robots=1).size == 17
    assert THESIS.size == 24
    space = THESIS.space
    assert space.shape == (24,) and space.dtype == np.float32
    assert np.all(space.low == np.float32(-OBSERVATION_CLIP)) and np.all(space.high == np.float32(OBSERVATION_CLIP))


def test_thesis_observation_encodes_a_simple_state_exactly():
    observation = THESIS.observe(FRAME, TARGET)
    assert observation.dtype == np.float32
    np.testing.assert_array_equal(observation, np.array(EXPECTED, dtype=np.float32))


def test_thesis_observation_clips_at_1_2():
    far = Target(100.0, -100.0, 0.0, 0.0, 0.0)
    observation = THESIS.observe(FRAME, far)
    assert observation[0] == np.float32(1.2) and observation[1] == np.float32(-1.2)


def test_retarget_replaces_the_six_target_values_and_keeps_the_rest():
    observation = THESIS.observe(FRAME, TARGET)
    other = Target(-1.0, 1.0, math.pi / 2, 0.0, -1.0)
    retargeted = THESIS.retarget(observation, other)
    np.testing.assert_array_equal(retargeted, THESIS.observe(FRAME, other))
    np.testing.assert_array_equal(retargeted[6:], observation[6:])
    assert retargeted is not observation and observation[0] == np.float32(0.5)  # a new array; the old one stays


def test_relative_observation_is_the_target_seen_from_the_robot():
    thesis = THESIS.observe(FRAME, TARGET)
    relative = RelativeObservation()
    assert relative.size == RELATIVE_SIZE == 7 and relative.space.shape == (7,)
    dx, dy = 0.5 * (0.5 - -0.5), 0.5 * (-0.25 - 0.25)  # halved differences of the scaled positions
    expected = [dx, dy, math.hypot(dx, dy), 0.5 * (0.25 - 0.5), 0.5 * (0.0 - -0.25),
                math.cos(0.0 - math.pi / 2), math.sin(0.0 - math.pi / 2)]  # target angle minus heading
    np.testing.assert_allclose(relative.observe(thesis), np.array(expected, dtype=np.float32), atol=1e-7)
    np.testing.assert_array_equal(relative.observe(thesis), relative_features(thesis))


def test_plan_observation_is_the_followers_command_with_one_action_of_lookahead():
    plan = PlanObservation(LIMITS, 4.0, 2.0, 8.0, action_repeat=3)
    assert plan.size == PLAN_SIZE == 3 and plan.space.shape == (3,)
    assert plan.gains == FollowGains(lookahead_s=3 * STEP_S, max_angular_velocity_rad_s=8.0)
    thesis = THESIS.observe(FRAME, TARGET)
    values = plan.observe(thesis)
    np.testing.assert_array_equal(values, plan_features(thesis, 4.0, 2.0, 8.0, LIMITS, plan.gains))
    assert math.hypot(values[0], values[1]) <= 1.0 + 1e-6  # capped at the direct approach's speed
    np.testing.assert_array_equal(plan.observe_many(np.stack([thesis, thesis])), np.stack([values, values]))


def test_observation_appends_the_features_in_order_and_retargets_them():
    relative, plan = RelativeObservation(), PlanObservation(LIMITS, 4.0, 2.0, 8.0, action_repeat=1)
    observation = Observation(THESIS, [relative, plan])
    assert observation.size == 24 + 7 + 3 and observation.space.shape == (34,)
    assert observation.feature(PlanObservation) is plan and Observation(THESIS).feature(PlanObservation) is None
    values = observation.observe(FRAME, TARGET)
    thesis = THESIS.observe(FRAME, TARGET)
    np.testing.assert_array_equal(values, np.concatenate([thesis, relative.observe(thesis), plan.observe(thesis)]))
    other = Target(-1.0, 1.0, math.pi / 2, 0.0, -1.0)
    np.testing.assert_array_equal(observation.retarget(values, other), observation.observe(FRAME, other))
    many = observation.retarget_many([values, values], [other, TARGET])
    np.testing.assert_array_equal(many, np.stack([observation.observe(FRAME, other), values]))
    assert observation.retarget_many([], []).shape == (0, 34)
    with pytest.raises(ValueError, match="as many observations as targets"):
        observation.retarget_many([values], [])


def test_without_features_the_thesis_values_are_returned_as_they_are():
    observation = Observation(THESIS)
    assert observation.size == THESIS.size
    np.testing.assert_array_equal(observation.observe(FRAME, TARGET), np.array(EXPECTED, dtype=np.float32))


@pytest.mark.parametrize(("relative", "plan", "kinds"), [
    (False, None, ()),
    (True, None, (RelativeObservation,)),
    (False, LIMITS, (PlanObservation,)),
    (True, LIMITS, (RelativeObservation, PlanObservation)),
])
def test_factory_composes_what_the_options_ask_for(relative, plan, kinds):
    options = EnvOptions(n_yellow=1, relative_observation=relative, plan_observation=plan, action_repeat=2)
    observation = observation_factory(options)
    assert tuple(type(feature) for feature in observation.features) == kinds
    assert observation.thesis.size == 24
    assert observation.size == 24 + sum(feature.size for feature in observation.features)
    if plan is not None:
        assert observation.feature(PlanObservation).gains.lookahead_s == 2 * STEP_S


def test_the_environment_observes_through_its_observation_type():
    env = SSLPathPlanningEnv(approach="direct", n_yellow=1, relative_observation=True, plan_observation=LIMITS)
    assert isinstance(env.observation_type, Observation)
    assert env.observation_space == env.observation_type.space
    observation, _ = env.reset(seed=3)
    np.testing.assert_array_equal(observation, env.observation_type.observe(env.perceived_frame, env.target))


def test_relative_features_many_is_relative_features_row_by_row_to_the_bit():
    from sim.observation import relative_features_many

    rng = np.random.default_rng(3)
    rows = rng.uniform(-1.2, 1.2, (300, THESIS.size)).astype(np.float32)
    expected = np.stack([relative_features(row) for row in rows])
    assert relative_features_many(rows).tobytes() == expected.tobytes()
    assert RelativeObservation().observe_many(rows).tobytes() == expected.tobytes()
