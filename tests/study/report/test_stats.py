import pytest

from study.report.stats import mean_and_interval, steps_to_converge


def test_steps_to_converge_finds_the_first_full_window():
    timesteps = list(range(100, 3100, 100))  # 30 episodes
    successes = [0] * 10 + [1] * 20
    # The window of 20 is at 90 % once 18 of its episodes succeed: episode index 27.
    assert steps_to_converge(timesteps, successes, window=20, threshold=0.9) == timesteps[27]
    assert steps_to_converge(timesteps, [0] * 30) is None
    assert steps_to_converge(timesteps[:5], [1] * 5) is None  # too few episodes to judge


def test_bootstrap_interval_brackets_the_mean_and_degenerates_honestly():
    mean, low, high = mean_and_interval([1.0, 2.0, 3.0, 4.0], seed=0)
    assert mean == 2.5 and low < 2.5 < high
    assert mean_and_interval([5.0]) == (5.0, None, None)
    assert mean_and_interval([]) == (None, None, None)
    assert mean_and_interval([1.0, None, 3.0])[0] == pytest.approx(2.0)
    assert mean_and_interval([1.0, 2.0, 3.0], seed=7) == mean_and_interval([1.0, 2.0, 3.0], seed=7)


def test_the_interquartile_mean_of_known_sets():
    from study.report.stats import iqm

    assert iqm([1, 2, 3, 4, 5, 6, 7, 8]) == 4.5  # 2 cut from each end: mean of 3, 4, 5, 6
    assert iqm([0.0, 1.0, 2.0, 3.0, 100.0]) == 2.0  # int(1.25) = 1 cut from each end: the outlier goes
    assert iqm([[1.0, 9.0], [2.0, 3.0]]) == 2.5  # any shape, flattened: 1 cut each end of 1, 2, 3, 9
    assert iqm([7.0]) == 7.0
    with pytest.raises(ValueError):
        iqm([])


def test_a_stratified_interval_is_seeded_degenerates_on_constant_scores_and_resamples_within_strata():
    from study.report.stats import stratified_interval

    assert stratified_interval([[1.0, 1.0], [1.0, 1.0]]) == (1.0, 1.0, 1.0)
    first = stratified_interval([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0, 1.0]], seed=3, resamples=2000)
    assert first == stratified_interval([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0, 1.0]], seed=3, resamples=2000)
    # within strata: a stratum of identical scores never changes, so a mean of two such strata is fixed
    mean = lambda rows: rows.mean(axis=1)  # noqa: E731
    assert stratified_interval([[2.0, 2.0], [4.0, 4.0, 4.0]], mean) == (3.2, 3.2, 3.2)
    point, low, high = stratified_interval([[0.0, 10.0], [5.0, 5.0]], mean, resamples=4000)
    assert point == 5.0 and low == 2.5 and high == 7.5  # the first stratum's mean is 0, 5 or 10


def test_the_bootstrap_interval_covers_a_known_mean_at_about_its_nominal_rate():
    import numpy as np

    from study.report.stats import stratified_interval

    rng = np.random.default_rng(20261217)
    mean = lambda rows: rows.mean(axis=1)  # noqa: E731
    trials = 400
    covered = 0
    for trial in range(trials):
        sample = rng.normal(3.0, 1.0, size=(2, 20))  # two strata of 20 runs, true mean 3
        _, low, high = stratified_interval(list(sample), mean, resamples=1000, seed=trial)
        covered += low <= 3.0 <= high
    # a percentile bootstrap of a mean of 40 normal scores covers close to 95 % (slightly under: it is narrow)
    assert 0.90 <= covered / trials <= 0.98, covered / trials


def test_the_probability_of_improvement_of_hand_computed_sets():
    from study.report.stats import probability_of_improvement

    assert probability_of_improvement([[1.0, 2.0, 3.0]], [[1.0, 2.0, 3.0]], resamples=500)[0] == 0.5
    point, low, high = probability_of_improvement([[1.0, 2.0, 3.0], [4.0, 5.0]], [[1.0, 2.0, 3.0], [4.0, 5.0]])
    assert point == 0.5 and low < 0.5 < high  # identical sets: inconclusive by the interval
    assert probability_of_improvement([[5.0, 6.0]], [[1.0, 2.0]]) == (1.0, 1.0, 1.0)
    # 3 > 1, 3 > 2, 3 = 3 (a half), 4 above all three: 5.5 of 6 pairs
    assert probability_of_improvement([[3.0, 4.0]], [[1.0, 2.0, 3.0]])[0] == pytest.approx(5.5 / 6)
    # averaged over strata: 1.0 in the first, 0.0 in the second
    assert probability_of_improvement([[2.0], [0.0]], [[1.0], [1.0]])[0] == 0.5
    with pytest.raises(ValueError, match="pair them by task"):
        probability_of_improvement([[1.0]], [[1.0], [2.0]])


def test_a_performance_profile_counts_the_runs_at_most_each_tau_and_a_timeout_above_all():
    from study.report.stats import performance_profile

    assert performance_profile([1.1, 1.2, None, 1.5], [1.0, 1.2, 2.0, 100.0]).tolist() == [0.0, 0.5, 0.75, 0.75]
    with pytest.raises(ValueError):
        performance_profile([], [1.0])
