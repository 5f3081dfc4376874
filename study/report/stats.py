"""The few statistics the tables need: bootstrap intervals and steps to converge."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

CONVERGENCE_WINDOW_EPISODES = 20
"""Success over this many most recent training episodes decides convergence."""
CONVERGENCE_SUCCESS = 0.9
"""Converged once the recent success rate reaches this."""
BOOTSTRAP_RESAMPLES = 2000


def mean_and_interval(
    values: Sequence[float], seed: int = 0, level: float = 0.95
) -> tuple[float | None, float | None, float | None]:
    """Mean and percentile-bootstrap interval of the mean; None where there are too few values."""
    data = np.asarray([v for v in values if v is not None], dtype=float)
    if data.size == 0:
        return None, None, None
    mean = float(data.mean())
    if data.size < 2:
        return mean, None, None
    rng = np.random.default_rng(seed)
    means = rng.choice(data, size=(BOOTSTRAP_RESAMPLES, data.size), replace=True).mean(axis=1)
    tail = (1.0 - level) / 2 * 100
    low, high = np.percentile(means, [tail, 100 - tail])
    return mean, float(low), float(high)


def steps_to_converge(
    timesteps: Sequence[int],
    successes: Sequence[int],
    window: int = CONVERGENCE_WINDOW_EPISODES,
    threshold: float = CONVERGENCE_SUCCESS,
) -> int | None:
    """First timestep at which success over the last ``window`` episodes reaches ``threshold``."""
    successes = np.asarray(successes, dtype=float)
    if successes.size < window:
        return None
    rolling = np.convolve(successes, np.ones(window) / window, mode="valid")
    reached = np.nonzero(rolling >= threshold - 1e-12)[0]
    if reached.size == 0:
        return None
    return int(timesteps[reached[0] + window - 1])
