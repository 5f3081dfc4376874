"""What observing the follower's plan at rest costs a thesis approach's env step (docs/defaults.md section 26).

``python results/bench/plan_at_rest_step_cost.py`` from the repository root: the `final` stage at rest of
each approach, with and without ``plan_observation``, stepped with seeded random actions in alternating
blocks (so both arms see the same machine), and the median microseconds per env step of each. No stage
reads it.
"""
import statistics
import sys
import time

from study import dispatch

dispatch.impose()

import numpy as np  # noqa: E402

from study.config import load  # noqa: E402
from study.stage import Stage, make_env  # noqa: E402

STEPS, BLOCKS = 1500, 7


def block_us(env, rng) -> float:
    env.reset(seed=int(rng.integers(1 << 30)))
    began = time.perf_counter()
    for _ in range(STEPS):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        if terminated or truncated:
            env.reset(seed=int(rng.integers(1 << 30)))
    return (time.perf_counter() - began) / STEPS * 1e6


def main() -> int:
    config = load("params.yaml")
    for approach in ("control", "direct"):
        stage = Stage("final", approach, "zero", 0)
        stage_config = config.for_stage("zero", approach)
        envs = {arm: make_env(stage_config, stage, plan_observation=arm) for arm in (False, True)}
        times = {False: [], True: []}
        rng = np.random.default_rng(0)
        for _ in range(BLOCKS):
            for arm, env in envs.items():
                times[arm].append(block_us(env, rng))
        plain, plan = statistics.median(times[False]), statistics.median(times[True])
        print(f"{approach}: {plain:.0f} us per env step without the plan, {plan:.0f} with it ({plan / plain:.3f}x; "
              f"medians of {BLOCKS} blocks of {STEPS} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
