import numpy as np
import pytest

from sim.env import RELATIVE_SIZE, SSLPathPlanningEnv, relative_features
from study.evaluate import ObservationNoise


def noisy_observation(relative: bool, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    env = SSLPathPlanningEnv(approach="direct", relative_observation=relative)
    observation, _ = env.reset(seed=seed)
    noise = ObservationNoise(0.002, 0.005, env.field.max_position_m, np.random.default_rng(seed), relative)
    return observation, noise(observation)


def test_noise_moves_robot_position_and_heading_by_millimetres_and_milliradians():
    clean, noisy = noisy_observation(relative=False)
    moved = np.abs(noisy - clean) * 3.8  # positions back in metres
    assert 0.0 < moved[10] < 0.01 and 0.0 < moved[11] < 0.01
    assert noisy[:6] == pytest.approx(clean[:6], abs=0.0)  # the target is known exactly
    heading_error = np.arctan2(noisy[16], noisy[15]) - np.arctan2(clean[16], clean[15])
    assert 0.0 < abs(heading_error) < 0.03


def test_noise_carries_over_into_the_relative_values():
    clean, noisy = noisy_observation(relative=True)
    assert noisy.shape == (17 + RELATIVE_SIZE,)
    assert noisy[17:] == pytest.approx(relative_features(noisy), abs=1e-7)
    assert not np.array_equal(noisy[17:], clean[17:])
