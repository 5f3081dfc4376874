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
