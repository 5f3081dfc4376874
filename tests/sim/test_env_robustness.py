"""Random and extreme action sequences never break the environment's invariants."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import rewards
from sim.env import SSLPathPlanningEnv

extreme = st.sampled_from([-1e6, -1.0, -0.5, 0.0, 0.5, 1.0, 1e6])


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    approach=st.sampled_from(["control", "direct"]),
    n_yellow=st.integers(0, 3),
    values=st.lists(extreme, min_size=5, max_size=5),
    action_repeat=st.sampled_from([1, 4]),
)
def test_random_and_extreme_actions_keep_every_body_inside_and_values_finite(
    seed, approach, n_yellow, values, action_repeat
):
    env = SSLPathPlanningEnv(approach=approach, n_yellow=n_yellow, target_velocity="random",
                             reward=rewards.get("final"), action_repeat=action_repeat)
    observation, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    size = env.action_space.shape[0]
    stuck = np.array(values[:size], dtype=np.float64)
    half_x, half_y = env.field.wall_half_length_m, env.field.wall_half_width_m
    last_ms = 0.0
    for step in range(300):
        action = stuck if step % 50 < 25 else rng.uniform(-1.5, 1.5, size)
        observation, reward, terminated, truncated, info = env.step(action)
        assert np.isfinite(observation).all() and np.abs(observation).max() <= 1.2
        assert math.isfinite(reward)
        assert info["elapsed_ms"] > last_ms
        last_ms = info["elapsed_ms"]
        frame = env.frame
        for body in (*frame.blue, *frame.yellow, frame.ball):
            assert abs(body.x) < half_x and abs(body.y) < half_y, body
        if terminated or truncated:
            env.reset()
            last_ms = 0.0
