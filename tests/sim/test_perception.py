"""The vision noise model (sim.perception) and the environment's perception hook."""

import math

import numpy as np
import pytest

from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.perception import VisionNoise

FRAME = Frame(0.0, Ball(0.5, 0.5), (Robot(0, False, 1.0, -1.0, 0.5, 1.0, 0.5, 2.0),))


def test_noise_has_the_documented_spread_and_the_velocity_error_follows_the_position_error():
    noise = VisionNoise(np.random.default_rng(0), 0.002, 0.005, 0.05)
    seen = [noise(FRAME).blue[0] for _ in range(20_000)]
    dx = np.array([r.x - 1.0 for r in seen])
    dvx = np.array([r.v_x - 1.0 for r in seen])
    dtheta = np.array([r.theta - 0.5 for r in seen])
    dw = np.array([r.v_theta - 2.0 for r in seen])
    assert dx.std() == pytest.approx(0.002, rel=0.03)
    assert dtheta.std() == pytest.approx(0.005, rel=0.03)
    assert dvx.std() == pytest.approx(math.sqrt(2) * 0.002 / 0.05, rel=0.03) == pytest.approx(noise.velocity_sigma_m_s)
    assert dw.std() == pytest.approx(noise.angular_velocity_sigma_rad_s, rel=0.03)
    # a finite difference of noisy fixes: its error shares this fix's error, cov = sigma_p^2 / window
    assert np.cov(dx, dvx)[0, 1] == pytest.approx(0.002**2 / 0.05, rel=0.1)


def test_same_generator_seed_same_noise():
    first = VisionNoise(np.random.default_rng(4), 0.002, 0.005, 0.05)
    second = VisionNoise(np.random.default_rng(4), 0.002, 0.005, 0.05)
    assert [first(FRAME) for _ in range(5)] == [second(FRAME) for _ in range(5)]


def test_bad_noise_figures_are_refused():
    with pytest.raises(ValueError, match="velocity_window_s"):
        VisionNoise(np.random.default_rng(0), 0.002, 0.005, 0.0)
    with pytest.raises(ValueError, match="position_m"):
        VisionNoise(np.random.default_rng(0), -1.0, 0.005, 0.05)


def shifted(frame: Frame) -> Frame:
    """A fake perception: everything seen 1 m further along x."""
    return frame._replace(blue=tuple(r._replace(x=r.x + 1.0) for r in frame.blue))


def test_the_observation_comes_from_the_perceived_frame_and_the_reward_from_the_true_one():
    env = SSLPathPlanningEnv(approach="direct", perception=shifted)
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, -1.0, 0.0, 0.0),))
    observation, _ = env.reset(options={"frame": start, "target": Target(0.0, 0.0, 0.0)})
    assert observation[10] * env.field.max_position_m == pytest.approx(0.0, abs=1e-6)  # seen at x = 0
    assert env.frame.blue[0].x == -1.0 and env.perceived_frame.blue[0].x == 0.0
    _, reward, terminated, _, _ = env.step(np.zeros(3, dtype=np.float32))
    assert not terminated  # the default reward judges the true robot, 1 m from the target
