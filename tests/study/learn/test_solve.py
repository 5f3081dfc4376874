"""Model selection during training: the kept policy succeeds most, then arrives soonest; stopping waits for patience."""

from types import SimpleNamespace

import pytest
import torch

from study.learn import solve
from study.learn.solve import EvaluationRecord, PeriodicEvaluation, selection_key


class ScriptedModel:
    """Stands in for an SB3 model: its policy's state is the number of the evaluation about to run."""

    def __init__(self) -> None:
        self.step = 0
        self.policy = SimpleNamespace(state_dict=lambda: {"evaluation": torch.tensor(self.step)})


def run_curve(monkeypatch, curve, stop_at_success=None, patience=1):
    """Feeds ``curve`` [(success, mean ms)] to a PeriodicEvaluation; returns it and how many evaluations ran."""
    results = iter(curve)
    monkeypatch.setattr(solve, "success_on_targets", lambda act, env, n: next(results))
    monkeypatch.setattr(solve.NumpyActor, "from_model", classmethod(lambda cls, model: None))
    evaluation = PeriodicEvaluation(env=None, every=1000, n_targets=20, stop_at_success=stop_at_success,
                                    patience=patience)
    model = ScriptedModel()
    evaluation.model = model  # BaseCallback.init_callback would set it
    ran = 0
    for index in range(len(curve)):
        model.step = index
        evaluation.num_timesteps = 1000 * (index + 1)
        ran += 1
        if not evaluation.evaluate():
            break
    return evaluation, ran


def test_the_best_success_evaluation_that_is_not_the_fastest_loses_to_a_faster_one(monkeypatch):
    # Success reaches 1.00 at the second evaluation (3000 ms) and again, faster, at the fourth.
    curve = [(0.6, 2500.0), (1.0, 3000.0), (0.95, 2000.0), (1.0, 2400.0), (1.0, 2600.0)]
    evaluation, _ = run_curve(monkeypatch, curve)
    assert evaluation.best_timestep == 4000
    assert evaluation.best_success == 1.0
    assert int(evaluation.best_state["evaluation"]) == 3
    assert evaluation.best.mean_time_ms == 2400.0


def test_success_comes_before_speed_and_the_earliest_exact_tie_is_kept(monkeypatch):
    curve = [(0.9, 1500.0), (0.95, 2900.0), (0.95, 2900.0), (0.0, None)]
    evaluation, _ = run_curve(monkeypatch, curve)
    assert evaluation.best_timestep == 2000
    assert evaluation.best.success_rate == 0.95


def test_a_policy_that_never_arrives_is_still_kept_as_the_first():
    records = [EvaluationRecord(1000, 0.0, None, 0.0), EvaluationRecord(2000, 0.05, 9000.0, 0.0)]
    assert selection_key(records[1]) > selection_key(records[0])
    assert selection_key(EvaluationRecord(1, 0.0, None, 0.0)) == (0.0, -float("inf"))


def test_stopping_waits_for_patience_after_the_threshold(monkeypatch):
    # 0.95 first at evaluation 2; evaluation 4 beats it on time; then two evaluations without a better one.
    curve = [(0.5, 3000.0), (0.95, 3000.0), (0.9, 2000.0), (0.95, 2500.0), (0.95, 2600.0), (0.9, 2000.0),
             (1.0, 1000.0)]
    evaluation, ran = run_curve(monkeypatch, curve, stop_at_success=0.95, patience=2)
    assert ran == 6
    assert evaluation.best_timestep == 4000


def test_no_threshold_never_stops(monkeypatch):
    curve = [(1.0, 2000.0)] * 6
    _, ran = run_curve(monkeypatch, curve, stop_at_success=None, patience=1)
    assert ran == 6


@pytest.mark.parametrize(("successes", "expected"), [([0.2, 1.0, 0.5, 0.6], 0.7), ([1.0], 1.0)])
def test_the_last_three_evaluations_mean(monkeypatch, successes, expected):
    evaluation, _ = run_curve(monkeypatch, [(s, 2000.0) for s in successes])
    assert evaluation.last_mean_success(3) == pytest.approx(expected)


def test_with_at_start_the_untrained_policy_is_evaluated_first_and_kept_unless_beaten(monkeypatch):
    results = iter([(1.0, 2100.0), (0.95, 1900.0), (1.0, 2150.0)])
    monkeypatch.setattr(solve, "success_on_targets", lambda act, env, n: next(results))
    monkeypatch.setattr(solve.NumpyActor, "from_model", classmethod(lambda cls, model: None))
    evaluation = PeriodicEvaluation(env=None, every=1000, n_targets=20, at_start=True)
    model = ScriptedModel()
    evaluation.model = model
    evaluation.num_timesteps = 0
    evaluation._on_training_start()  # the untrained policy, before the first step
    for index in (1, 2):
        model.step = index
        evaluation.num_timesteps = 1000 * index
        evaluation.evaluate()
    assert [r.timestep for r in evaluation.records] == [0, 1000, 2000]
    assert evaluation.best_timestep == 0 and int(evaluation.best_state["evaluation"]) == 0
    evaluation._on_training_start()  # a second learn() call (a resumed run has its records): no new evaluation
    assert len(evaluation.records) == 3


def test_without_at_start_training_begins_without_an_evaluation(monkeypatch):
    monkeypatch.setattr(solve, "success_on_targets", lambda act, env, n: pytest.fail("evaluated"))
    evaluation = PeriodicEvaluation(env=None, every=1000, n_targets=20)
    evaluation._on_training_start()
    assert evaluation.records == []
