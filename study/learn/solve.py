"""Periodic evaluation during training: the success curve, the best model, time to solve.

Every ``train.eval_every`` environment steps the deterministic policy drives
``train.eval_targets`` fixed random targets (seeds ``EVAL_SEED_BASE + i``, the
same for every stage and every evaluation, no observation noise) with the
evaluation time limit. The success rate there is the convergence measure: the
training episodes' own success includes exploration noise, and a policy's
success swings between evaluations as the actor moves, so the stage keeps
the best evaluated model (as SB3's ``EvalCallback`` does): the highest
success, then the lowest mean time to the targets (``selection_key``). It may
stop once that policy is good enough and no longer improving
(``train.stop_at_success``, ``train.patience``).

Everything recorded is a function of the seed (steps, success), except the
wall-clock seconds, which are kept apart (``wall_s``) and never written to a
file that must rerun byte for byte.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from study.policy.actor import NumpyActor

EVAL_SEED_BASE = 500_000  # apart from training seeds (0, 1, ...) and evaluate.seed (1,000,000)


def success_on_targets(
    act: Callable[[np.ndarray], np.ndarray], env: gym.Env, n_targets: int
) -> tuple[float, float | None]:
    """Success rate and mean completion time (ms) of ``act`` on the fixed random targets."""
    successes = 0
    times: list[float] = []
    for index in range(n_targets):
        observation, _ = env.reset(seed=EVAL_SEED_BASE + index)
        while True:
            observation, _, terminated, truncated, info = env.step(act(observation))
            if terminated or truncated:
                break
        if terminated:
            successes += 1
            times.append(info["elapsed_ms"])
    return successes / n_targets, (float(np.mean(times)) if times else None)


@dataclass
class EvaluationRecord:
    timestep: int
    success_rate: float
    mean_time_ms: float | None
    wall_s: float  # training wall time so far, evaluation time excluded; not written to evals.csv


def selection_key(record: EvaluationRecord) -> tuple[float, float]:
    """Larger is better: success first, then the sooner mean arrival on the fixed targets."""
    mean = record.mean_time_ms
    return record.success_rate, -(mean if mean is not None else float("inf"))


class PeriodicEvaluation(BaseCallback):
    """Evaluates every ``every`` steps; keeps the policy that arrives most often, then soonest.

    The kept policy is the evaluation with the highest success rate and, among
    those, the lowest mean time to the fixed targets (the earliest among exact
    ties): arriving at all is learned long before arriving fast, and keeping
    the first policy that arrives keeps a slow one. With ``stop_at_success``
    set, training stops once the kept policy's success is at least that and
    ``patience`` evaluations in a row have not improved on it. With ``at_start``
    the untrained policy is evaluated too, before the first step, and is a
    candidate like the others: a residual policy that learns nothing better
    than its base keeps the base.
    """

    def __init__(self, env: gym.Env, every: int, n_targets: int, stop_at_success: float | None = None,
                 patience: int = 1, at_start: bool = False) -> None:
        super().__init__()
        self.at_start = at_start
        self.env = env
        self.every = every
        self.n_targets = n_targets
        self.stop_at_success = stop_at_success
        self.patience = patience
        self.records: list[EvaluationRecord] = []
        self.best_success = -1.0
        self.best_state: dict | None = None
        self.best_timestep = 0
        self._evaluation_s = 0.0
        self._start = time.perf_counter()

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self._evaluation_s = 0.0
        if self.at_start and not self.records:  # the untrained policy (a resumed run has its records)
            self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every:
            return True
        return self.evaluate()

    @property
    def best(self) -> EvaluationRecord | None:
        """The record of the kept policy."""
        return next((r for r in self.records if r.timestep == self.best_timestep), None)

    def evaluate(self) -> bool:
        """Run one evaluation now; False when the stage is solved and should stop."""
        began = time.perf_counter()
        wall_s = began - self._start - self._evaluation_s

        # The deployed actor (study/policy/actor.py): predict's per-call overhead was most of an evaluation's time.
        success, mean_ms = success_on_targets(NumpyActor.from_model(self.model), self.env, self.n_targets)
        record = EvaluationRecord(self.num_timesteps, success, mean_ms, wall_s)
        best = self.best
        self.records.append(record)
        if best is None or selection_key(record) > selection_key(best):
            self.best_success = success
            self.best_timestep = self.num_timesteps
            self.best_state = {k: v.detach().clone() for k, v in self.model.policy.state_dict().items()}
        self._evaluation_s += time.perf_counter() - began
        return not self.should_stop()

    def should_stop(self) -> bool:
        """The kept policy reached ``stop_at_success`` and the last ``patience`` evaluations did not beat it."""
        if self.stop_at_success is None or self.best_success < self.stop_at_success:
            return False
        since = sum(1 for r in self.records if r.timestep > self.best_timestep)
        return since >= self.patience

    def last_mean_success(self, n: int = 3) -> float | None:
        """Mean success of the last ``n`` evaluations: beside the best, it shows whether the best was a lucky peak."""
        tail = self.records[-n:]
        return float(np.mean([r.success_rate for r in tail])) if tail else None

    def solved_at(self, threshold: float) -> EvaluationRecord | None:
        """The first evaluation whose success reached ``threshold``."""
        return next((r for r in self.records if r.success_rate >= threshold), None)

    def csv_text(self) -> str:
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(["timestep", "success_rate", "mean_time_ms"])
        for record in self.records:
            mean = "" if record.mean_time_ms is None else f"{record.mean_time_ms:.3f}"
            writer.writerow([record.timestep, f"{record.success_rate:.6f}", mean])
        return buffer.getvalue()
