"""A demo episode: the off-field control drives across the field diagonal; a PNG of it.

``python -m study.tools.demo [--out results/demo/diagonal.png]``. Until the study
pipeline exists this is the project's main job; it needs no training.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from sim.arrival import arrival_errors, arrived
from sim.entities import Ball, Frame, Robot, Target
from sim.env import SSLPathPlanningEnv
from sim.reward import RewardResult
from study import atomic
from study.tools import inputs

PROG = "python -m study.tools.demo"


def arrival(previous: Frame, current: Frame, target: Target) -> RewardResult:
    """Done when the diagonal runs' tolerances all hold (``sim.arrival``, reference section 6)."""
    robot = current.blue[0]
    return RewardResult(0.0, arrived(robot, target), {"distance_m": arrival_errors(robot, target).distance_m})


def run_demo(out: Path, start_theta_rad: float = 0.0) -> float:
    """Drive the diagonal with Algorithm 1 alone; write the last frame with its route. Returns ms."""
    env = SSLPathPlanningEnv(approach="control", reward=arrival, ball_collides=False, render_mode="rgb_array")
    start = Frame(0.0, Ball(0.0, 1.5), (Robot(0, False, *env.field.diagonal_start_m, start_theta_rad),))
    target = Target(*env.field.diagonal_end_m, 0.0)
    env.reset(options={"frame": start, "target": target})
    field = env.field
    elapsed_ms = math.nan
    for _ in range(env.max_episode_steps):
        # The no-RL baseline: the action is the real target itself, in the env's scaling.
        action = np.array(
            [target.x / field.half_length_m, target.y / field.half_width_m, 0.0, 0.0, target.theta / math.pi],
            dtype=np.float32,
        )
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            elapsed_ms = info["elapsed_ms"] if terminated else math.nan
            break
    image = env.render()
    from PIL import Image

    with atomic.replacing(out) as temporary:  # no temporary file is left if the save fails
        Image.fromarray(image).save(temporary, format="PNG")
    return elapsed_ms


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/demo/diagonal.png"), help="PNG to write")
    args = parser.parse_args(argv)
    return inputs.run(PROG, lambda: _main(args.out))


def _main(out: Path) -> int:
    inputs.output_file("--out", out, ".png")
    outs = {"angle right from the start": (out, 0.0),
            "opposite angle": (out.with_name(out.stem + "_opposite.png"), math.pi)}
    for path, _ in outs.values():  # both outputs checked before the first episode runs
        inputs.output_file("--out", path, ".png")
    for label, (path, theta) in outs.items():
        elapsed = run_demo(path, theta)
        print(f"diagonal, {label}: {elapsed:.0f} ms simulated; wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
