"""Which of the field's mirror symmetries an approach's environment keeps exactly (docs/defaults.md section 39).

    git apply results/bench/probe_mirror.patch   # adds study/learn/mirror.py, the sign tables
    .venv/bin/python results/bench/probe_mirror_symmetry.py control   # or direct, residual

For each mirror (rot: half a turn; y: across the long axis; x: across the short axis), three episodes of 15
random actions from random starts and targets, without vision noise, and the same from the mirrored start and
target with the mirrored actions: prints the largest difference, per observation value, between the first
episode's observations mirrored and the mirrored episode's, then the largest over the three.
"""

import math
import sys
from pathlib import Path

import study.tools  # noqa: F401  first: pins the CPU code path as in every study process

import numpy as np
import yaml

from sim.entities import Ball, Frame, Robot, Target
from study.config import resolve
from study.learn import mirror  # the probe patch's sign tables
from study.stage import Stage, make_env

MIRRORED_POSE = {"y": lambda x, y, theta: (x, -y, -theta), "x": lambda x, y, theta: (-x, y, math.pi - theta),
                 "rot": lambda x, y, theta: (-x, -y, theta + math.pi)}
DECISIONS = 15


def episode(env, start, target, actions):
    """The observations of one episode from ``start`` to ``target`` (poses) under ``actions``."""
    observation, _ = env.reset(seed=1, options={"frame": Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, *start, 0.0, 0.0),)),
                                                "target": Target(*target)})
    observations = [observation]
    for action in actions:
        observation, _, terminated, truncated, _ = env.step(action)
        observations.append(observation)
        if terminated or truncated:
            break
    return np.array(observations)


def main(argv):
    approach = argv[0]
    config = resolve(yaml.safe_load(Path("params.yaml").read_text()), "default").for_stage("zero", approach)
    env = make_env(config, Stage("time_to_go" if approach == "residual" else "final", approach, "zero", 0))
    env.perception = None  # exact frames: a mirrored episode must be the mirror of the episode
    options = env.options
    rng = np.random.default_rng(0)
    for name, pose in MIRRORED_POSE.items():
        observation_signs, action_signs = mirror.signs(name, approach, bool(options.relative_observation),
                                                       options.plan_observation is not None)
        worst = 0.0
        for trial in range(3):
            start = (rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
            target = (rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
            actions = rng.uniform(-1, 1, size=(DECISIONS, env.action_space.shape[0])).astype(np.float32)
            plain = episode(env, start, target, actions)
            mirrored = episode(env, pose(*start), pose(*target), actions * action_signs)
            n = min(len(plain), len(mirrored))
            error = np.abs(plain[:n] * observation_signs - mirrored[:n]).max(axis=0)
            worst = max(worst, float(error.max()))
            if trial == 0:
                print(name, "per index max err", np.round(error, 4))
        print(name, "worst", worst)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
