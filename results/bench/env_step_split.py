"""Where a training env step's time goes, without a profiler: ``python results/bench/env_step_split.py [--steps N]
[--rounds R] [--out F]`` from the repository root.

The default profile's `final` stage at target velocity zero, each approach in turn (rounds interleaved, so a noisy
neighbour hits both alike), random actions (Gaussian, sigma 0.5, clipped; seeded) for N agent steps per round. Each
part is wrapped in ``time.perf_counter`` (about 0.1 us a call): the physics (``World.step``, one per tick, with its
frame read-out), the reward (one call per tick), the action's command (one per tick), the perception and the
observation; "env own" is the rest of ``SSLPathPlanningEnv.step`` (its tick loop, the info dict, the term sums).
Prints the median over rounds of each part in us per agent step (8 ticks) and its share; ``--out`` writes them as
JSON, with the cost per substep of the Chipmunk calls ``World.step`` makes (``chipmunk_calls``). Diagnosis for
docs/performance.md ("Where an env step's time goes"); no stage reads it.
"""
import study.tools  # noqa: F401  pins the CPU code path before numpy
import argparse
import dataclasses
import json
import statistics
import time
from pathlib import Path

import numpy as np

from study import atomic
from study.config import load
from study.stage import Stage, make_env

PARTS = ("world.step", "reward", "command", "perceive", "observe")


def one_round(approach: str, steps: int, seed: int) -> dict[str, float]:
    env = make_env(load("params.yaml"), Stage("final", approach, "zero", 0))
    inner = env.unwrapped
    totals = dict.fromkeys(PARTS, 0.0)

    def timed(function, key):
        def wrapper(*args, **kwargs):
            started = time.perf_counter()
            result = function(*args, **kwargs)
            totals[key] += time.perf_counter() - started
            return result
        return wrapper

    inner.world.step = timed(inner.world.step, "world.step")
    inner.action_type.command = timed(inner.action_type.command, "command")
    inner._perceive = timed(inner._perceive, "perceive")
    inner._observe = timed(inner._observe, "observe")
    inner.options = dataclasses.replace(inner.options, reward=timed(inner.options.reward, "reward"))
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    env_step = 0.0
    for _ in range(steps):
        action = np.clip(rng.normal(0.0, 0.5, env.action_space.shape), -1.0, 1.0).astype(np.float32)
        started = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        env_step += time.perf_counter() - started
        if terminated or truncated:
            env.reset()
    per_step = {key: value / steps * 1e6 for key, value in totals.items()}
    per_step["env own"] = env_step / steps * 1e6 - sum(per_step.values())
    per_step["env.step"] = env_step / steps * 1e6
    return per_step


def chipmunk_calls(calls: int) -> dict[str, float]:
    """us per substep of the Chipmunk calls ``World.step`` makes for one robot, through pymunk's cffi binding as
    sim/world.py calls them: the three state reads, the force and torque writes, and ``cpSpaceStep`` (a space of a
    free robot, a sensor ball and four walls, as the study's, though not its ten segments)."""
    import pymunk
    from pymunk._chipmunk_cffi import lib as chipmunk

    space = pymunk.Space()
    for a, b in (((-3.3, -2.3), (3.3, -2.3)), ((3.3, -2.3), (3.3, 2.3)), ((3.3, 2.3), (-3.3, 2.3)),
                 ((-3.3, 2.3), (-3.3, -2.3))):
        space.add(pymunk.Segment(space.static_body, a, b, 0.005))
    robot = pymunk.Body(2.2, 0.01)
    ball = pymunk.Body(0.043, 1e-5)
    ball_shape = pymunk.Circle(ball, 0.0215)
    ball_shape.sensor = True
    space.add(robot, pymunk.Circle(robot, 0.09), ball, ball_shape)
    robot.velocity = (0.5, 0.2)
    body, space = robot._body, space._space
    get_velocity, get_angle = chipmunk.cpBodyGetVelocity, chipmunk.cpBodyGetAngle
    get_angular_velocity = chipmunk.cpBodyGetAngularVelocity
    set_force, set_torque, space_step = chipmunk.cpBodySetForce, chipmunk.cpBodySetTorque, chipmunk.cpSpaceStep
    started = time.perf_counter()
    for _ in range(calls):
        velocity = get_velocity(body)
        velocity.x, velocity.y, get_angle(body), get_angular_velocity(body)
    reads = time.perf_counter() - started
    started = time.perf_counter()
    for _ in range(calls):
        set_force(body, (0.0, 0.0))
        set_torque(body, 0.0)
    writes = time.perf_counter() - started
    started = time.perf_counter()
    for _ in range(calls):
        space_step(space, 0.005)
    steps = time.perf_counter() - started
    return {"state reads": reads / calls * 1e6, "force writes": writes / calls * 1e6, "cpSpaceStep": steps / calls * 1e6}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out")
    args = parser.parse_args()
    rounds: dict[str, list[dict[str, float]]] = {"direct": [], "control": []}
    for index in range(args.rounds):
        for approach in rounds:
            rounds[approach].append(one_round(approach, args.steps, seed=index))
    summary = {}
    chipmunk = [chipmunk_calls(100_000) for _ in range(args.rounds)]
    summary["chipmunk_us_per_substep"] = {key: round(statistics.median(c[key] for c in chipmunk), 2) for key in chipmunk[0]}
    print("Chipmunk calls per substep (median of rounds): "
          + ", ".join(f"{key} {value:.2f} us" for key, value in summary["chipmunk_us_per_substep"].items()))
    for approach, results in rounds.items():
        medians = {key: statistics.median(r[key] for r in results) for key in results[0]}
        summary[approach] = {key: round(value, 1) for key, value in medians.items()}
        total = medians["env.step"]
        print(f"{approach}: {total:.1f} us per agent step (median of {args.rounds} x {args.steps})")
        for key in (*PARTS, "env own"):
            print(f"  {key:11s} {medians[key]:7.1f} us  {medians[key] / total * 100:5.1f} %")
    if args.out:
        atomic.write_text(Path(args.out), json.dumps({"steps": args.steps, "rounds": args.rounds, "us_per_agent_step": summary},
                                               indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
