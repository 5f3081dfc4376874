"""The statistics the tables need: bootstrap intervals, steps to converge, and the estimators of Agarwal et al.

Agarwal, Schwarzer, Castro, Courville and Bellemare, "Deep Reinforcement Learning at the Edge of the
Statistical Precipice" (NeurIPS 2021; their library is ``rliable``, which needs pandas, so the few
estimators are written here in numpy, with the paper's defaults):

* :func:`iqm`: the interquartile mean, the mean of the middle 50 % of the scores (25 % cut from each
  end, as ``scipy.stats.trim_mean(x, 0.25)``): robust to a few outlying runs, less noisy than the median;
* :func:`stratified_interval`: a percentile interval of any statistic by stratified bootstrap: the
  scores of each stratum (a task; here an evaluation target or route, whose runs are the seeds) are
  resampled with replacement within the stratum, 10,000 times by default;
* :func:`probability_of_improvement`: P(X > Y), the chance that a run of A scores above a run of B
  (ties count a half: the Mann-Whitney U statistic over the pairs), averaged over the strata, with its
  stratified bootstrap interval (A's and B's runs resampled independently);
* :func:`performance_profile`: the fraction of runs whose score is at most each threshold tau
  (here time over the bound; a timeout is above every tau).

Every resampling draws from ``np.random.default_rng(seed)``: the same inputs and seed, the same interval.
"""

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


STRATIFIED_RESAMPLES = 10_000
"""The paper's default number of bootstrap resamples for its intervals."""
INTERVAL_LEVEL = 0.95


def iqm(scores: Sequence[float] | np.ndarray) -> float:
    """The interquartile mean of all scores (any shape, flattened): ``int(0.25 n)`` cut from each end, the rest
    averaged, as ``scipy.stats.trim_mean(scores, 0.25, axis=None)``."""
    data = np.sort(np.asarray(scores, dtype=float).ravel())
    if data.size == 0:
        raise ValueError("the interquartile mean of no scores")
    cut = int(0.25 * data.size)
    return float(data[cut:data.size - cut].mean())


def _strata(strata: Sequence[Sequence[float]]) -> list[np.ndarray]:
    arrays = [np.asarray(stratum, dtype=float).ravel() for stratum in strata]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("every stratum needs at least one score")
    return arrays


def resample_strata(rng: np.random.Generator, strata: list[np.ndarray], resamples: int) -> np.ndarray:
    """``resamples`` rows, each the strata's scores drawn with replacement within their stratum, side by side."""
    return np.concatenate([stratum[rng.integers(0, stratum.size, size=(resamples, stratum.size))]
                           for stratum in strata], axis=1)


def _percentiles(values: np.ndarray, level: float) -> tuple[float, float]:
    """The interval's ends; where both neighbours of an end are infinite (a statistic that is infinite on many
    resamples, as an IQM of times with many timeouts), the nearest resample's value instead of inf - inf."""
    tail = (1.0 - level) / 2 * 100
    with np.errstate(invalid="ignore"):
        ends = np.percentile(values, [tail, 100 - tail])
    if np.isnan(ends).any():
        ends = np.where(np.isnan(ends), np.percentile(values, [tail, 100 - tail], method="nearest"), ends)
    return float(ends[0]), float(ends[1])


def stratified_interval(
    strata: Sequence[Sequence[float]], statistic=None, *, resamples: int = STRATIFIED_RESAMPLES,
    level: float = INTERVAL_LEVEL, seed: int = 0,
) -> tuple[float, float, float]:
    """(the statistic of all scores, low, high): a percentile interval by stratified bootstrap.

    ``strata`` holds each stratum's scores (one per run); ``statistic`` maps a 2-D array of resampled scores
    (one row per resample) to one value per row; default the interquartile mean of each row.
    """
    arrays = _strata(strata)
    if statistic is None:
        def statistic(rows: np.ndarray) -> np.ndarray:
            ordered = np.sort(rows, axis=1)
            cut = int(0.25 * ordered.shape[1])
            return ordered[:, cut:ordered.shape[1] - cut].mean(axis=1)
    point = float(statistic(np.concatenate(arrays)[None, :])[0])
    rng = np.random.default_rng(seed)
    low, high = _percentiles(statistic(resample_strata(rng, arrays, resamples)), level)
    return point, low, high


def _improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 of the scores along the last axis; x (..., n) and y (..., m) broadcast."""
    greater = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    equal = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return greater + 0.5 * equal


def probability_of_improvement(
    a: Sequence[Sequence[float]], b: Sequence[Sequence[float]], *, resamples: int = STRATIFIED_RESAMPLES,
    level: float = INTERVAL_LEVEL, seed: int = 0,
) -> tuple[float, float, float]:
    """(P(A > B), low, high): the chance a run of A scores above a run of B, averaged over the strata (``a[k]``
    and ``b[k]`` are stratum k's runs of each; higher is better: pass negated times), and its stratified
    bootstrap interval. Identical sets give 0.5; A above B in every pair, 1.0."""
    strata_a, strata_b = _strata(a), _strata(b)
    if len(strata_a) != len(strata_b):
        raise ValueError(f"A has {len(strata_a)} strata and B {len(strata_b)}; pair them by task")
    point = float(np.mean([_improvement(x, y) for x, y in zip(strata_a, strata_b, strict=True)]))
    rng = np.random.default_rng(seed)
    per_stratum = []
    for x, y in zip(strata_a, strata_b, strict=True):
        xs = x[rng.integers(0, x.size, size=(resamples, x.size))]
        ys = y[rng.integers(0, y.size, size=(resamples, y.size))]
        per_stratum.append(_improvement(xs, ys))
    low, high = _percentiles(np.mean(per_stratum, axis=0), level)
    return point, low, high


def performance_profile(scores: Sequence[float | None], taus: Sequence[float]) -> np.ndarray:
    """The fraction of ``scores`` at most each tau (lower is better: time over the bound); None (a run that did not
    complete) counts as above every tau."""
    data = np.asarray([np.inf if s is None else s for s in scores], dtype=float)
    if data.size == 0:
        raise ValueError("the performance profile of no runs")
    return (data[None, :] <= np.asarray(taus, dtype=float)[:, None]).mean(axis=1)
