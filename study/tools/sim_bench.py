"""Throughput of the one-robot environment and the robot's dynamics: ``python -m study.tools.sim_bench``.

Random actions (drawn up front from a seeded generator, so sampling is not
timed), resets included, one process on one core. For reference it also times
the bare physics (``World.step``) in the same run, so the environment's own
overhead shows as a ratio. Prints the median of several repeats.

First it prints the robot's measured dynamics from rest (peak acceleration,
time to 90 % of 2.5 m/s by direction, angular tracking) beside rSim's figures.
Last, the cost of one bang-bang plan (``sim.bangbang.plan``): a follower
replans every 25 ms step, so the plan must stay far below that; and on random
moving queries against the search that built both axis profiles at every step
(the moving stages plan 9 times per agent step for their plan features); and
hindsight relabelling's retargeting, a whole episode at once against row by
row (8 of those 9 plans per agent step). It is
printed here, not asserted in a test, because wall-clock limits fail at random
on shared, noisy machines.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import sim
from sim.bangbang import ALPHA_SEARCH_STEPS, SYNC_TOLERANCE_S, BangBangLimits, Profile1D, Trajectory2D, plan
from sim.entities import Ball, Command, Frame, Robot
from study.tools import inputs

PROG = "python -m study.tools.sim_bench"

TARGET_STEPS_PER_S = 15_000  # issue 2: rSoccer's one-robot environment does about 4,300 here
PLANS_PER_REPEAT = 1_000  # enough plans that the timer's resolution does not show in a per-plan figure
PLAN_LIMITS = BangBangLimits(max_acceleration_m_s2=2.0, max_velocity_m_s=2.5)  # tests/sim/test_bangbang.py's
REPLAN_PERIOD_S = 0.025  # a follower replans once per control step


def env_steps_per_s(approach: str, steps: int, seed: int) -> float:
    env = gym.make(sim.ENV_ID, approach=approach)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(steps, env.action_space.shape[0])).astype(np.float32)
    env.reset(seed=seed)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def world_steps_per_s(steps: int, seed: int) -> float:
    world = sim.World(sim.get_field("hardware"))
    rng = np.random.default_rng(seed)
    commands = [Command(*row) for row in rng.uniform([-2.5, -2.5, -10], [2.5, 2.5, 10], (steps, 3))]
    start_frame = Frame(0.0, Ball(1.0, 1.0), (Robot(0, False, 0.0, 0.0, 0.0),))
    world.reset(start_frame)
    start = time.perf_counter()
    for index, command in enumerate(commands):
        world.step((command,))
        if index % 1200 == 1199:
            world.reset(start_frame)
    return steps / (time.perf_counter() - start)


def bangbang_plan_s() -> float:
    """Seconds per ``plan`` call on a 2D query with moving start and end, so both axes and the search run."""
    start = time.perf_counter()
    for _ in range(PLANS_PER_REPEAT):
        plan((0.0, 0.0), (0.3, -1.0), (2.1, 1.3), (0.5, 0.2), PLAN_LIMITS)
    return (time.perf_counter() - start) / PLANS_PER_REPEAT


def plan_building_every_profile(start, start_v, end, end_v, limits: BangBangLimits) -> Trajectory2D:
    """``plan``'s search as it was before it bisected on axis times alone: both profiles built at every step."""
    v_max, a_max = limits.max_velocity_m_s, limits.max_acceleration_m_s2

    def axes(alpha: float) -> tuple[Profile1D, Profile1D]:
        c, s = math.cos(alpha), math.sin(alpha)
        return (Profile1D.solve(start[0], start_v[0], end[0], end_v[0], v_max * c, a_max * c),
                Profile1D.solve(start[1], start_v[1], end[1], end_v[1], v_max * s, a_max * s))

    x, y = axes(0.0)
    if y.total_time_s == 0.0:
        return Trajectory2D(x, y, 0.0)
    x, y = axes(0.5 * math.pi)
    if x.total_time_s == 0.0:
        return Trajectory2D(x, y, 0.5 * math.pi)
    low, high, alpha = 0.0, 0.5 * math.pi, 0.25 * math.pi
    x, y = axes(alpha)
    for _ in range(ALPHA_SEARCH_STEPS):
        if abs(x.total_time_s - y.total_time_s) < SYNC_TOLERANCE_S:
            break
        if x.total_time_s > y.total_time_s:
            high = alpha
        else:
            low = alpha
        alpha = 0.5 * (low + high)
        x, y = axes(alpha)
    return Trajectory2D(x, y, alpha)


def plan_search_us(repeats: int, queries: int = 1000) -> tuple[float, float]:
    """Microseconds per plan on random relabelling-like queries (moving start and end, seeded): ``plan`` against
    the search that builds both profiles at every step, interleaved; a ``ValueError`` if they ever differ."""
    rng = np.random.default_rng(0)
    cases = [(tuple(rng.uniform(-2.8, 2.8, 2)), tuple(rng.uniform(-2.0, 2.0, 2)), tuple(rng.uniform(-2.8, 2.8, 2)),
              tuple(rng.uniform(-1.7, 1.7, 2))) for _ in range(queries)]
    for case in cases:
        if plan(*case, PLAN_LIMITS) != plan_building_every_profile(*case, PLAN_LIMITS):
            raise ValueError(f"plan differs from the search it replaced on {case}")
    times: tuple[list[float], list[float]] = ([], [])
    for _ in range(repeats):
        for planner, out in ((plan, times[0]), (plan_building_every_profile, times[1])):
            start = time.perf_counter()
            for case in cases:
                planner(*case, PLAN_LIMITS)
            out.append((time.perf_counter() - start) / queries * 1e6)
    return statistics.median(times[0]), statistics.median(times[1])


def retarget_us(repeats: int, steps: int, episodes: int = 10, goals: int = 4) -> tuple[float, float, int]:
    """Microseconds per retargeted observation, as hindsight relabelling retargets a finished episode (``goals``
    copies of each observation and next observation, random moving goals, seeded; episodes of ``steps`` steps at
    most): ``retarget_many`` on the whole episode against ``retarget`` row by row, interleaved; a ``ValueError`` if
    they ever differ. Also the rows per episode (median), the batch size ``retarget_many`` sees."""
    from sim.entities import Target
    from sim.env import SSLPathPlanningEnv

    env = SSLPathPlanningEnv("direct", target_velocity="random", relative_observation=True,
                             plan_observation=BangBangLimits(2.353, 2.5), action_repeat=8)
    rng = np.random.default_rng(0)
    batches = []
    for episode in range(episodes):
        observation, _ = env.reset(seed=episode)
        rows = []
        for _ in range(steps):
            next_observation, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 3).astype(np.float32))
            rows += [observation, next_observation] * goals
            observation = next_observation
            if terminated or truncated:
                break
        targets = [Target(*(float(v) for v in (*rng.uniform(-2.8, 2.8, 2), rng.uniform(-3.1, 3.1),
                                               *rng.uniform(-1.7, 1.7, 2)))) for _ in rows]
        batches.append((rows, targets))
    for rows, targets in batches:
        if env.retarget_many(rows, targets).tobytes() != np.stack([env.retarget(*pair) for pair in zip(rows, targets)]).tobytes():
            raise ValueError("retarget_many differs from retarget row by row")
    total = sum(len(rows) for rows, _ in batches)
    batched, one_by_one = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        for rows, targets in batches:
            env.retarget_many(rows, targets)
        batched.append((time.perf_counter() - start) / total * 1e6)
        start = time.perf_counter()
        for rows, targets in batches:
            for pair in zip(rows, targets):
                env.retarget(*pair)
        one_by_one.append((time.perf_counter() - start) / total * 1e6)
    return statistics.median(batched), statistics.median(one_by_one), int(statistics.median(len(r) for r, _ in batches))


def info_deepcopy_us(repeats: int, calls: int = 2000) -> tuple[float, float]:
    """Microseconds per ``copy.deepcopy`` of one 8-tick step's ``info``, as SB3's DummyVecEnv copies it every
    step: with the entities' ``__deepcopy__`` (each is its own copy) and without it (field by field), interleaved."""
    import copy

    from sim import entities

    env = gym.make("SSLPathPlanning-v0", approach="control", action_repeat=8).unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    classes = (entities.Ball, entities.Robot, entities.Frame, entities.Target, entities.Command)
    own, fieldwise = [], []
    for _ in range(repeats):
        for removed, times in ((False, own), (True, fieldwise)):
            if removed:
                for cls in classes:
                    del cls.__deepcopy__
            try:
                start = time.perf_counter()
                for _ in range(calls):
                    copy.deepcopy([info])
                times.append((time.perf_counter() - start) / calls * 1e6)
            finally:
                if removed:
                    for cls in classes:
                        cls.__deepcopy__ = entities._itself
    return statistics.median(own), statistics.median(fieldwise)


def dynamics_report() -> list[str]:
    """The robot's dynamics from rest on an empty Division A field, beside rSim's."""
    world = sim.World(sim.get_field("div_a"))
    lines = []
    for label, angle_deg, rsim_s in (("ahead", 0.0, 0.70), ("sideways", 90.0, 0.95), ("at 40 deg", 40.0, 1.0)):
        world.reset(Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, -5.0, -3.5, 0.0),)))
        angle = np.radians(angle_deg)
        command = Command(2.5 * float(np.cos(angle)), 2.5 * float(np.sin(angle)), 0.0)
        previous_speed, peak, reached = 0.0, 0.0, float("nan")
        for _ in range(80):
            frame = world.step((command,))
            speed = float(np.hypot(frame.blue[0].v_x, frame.blue[0].v_y))
            peak = max(peak, (speed - previous_speed) / world.step_s)
            previous_speed = speed
            if speed >= 0.9 * 2.5 and math.isnan(reached):
                reached = frame.time_s
        lines.append(
            f"{label:<10} peak acceleration {peak:5.2f} m/s^2, 90 % of 2.5 m/s after {reached:.3f} s "
            f"(rSim: {rsim_s:.2f} s; forward peak 3.45 m/s^2)"
        )
    world.reset(Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, -5.5, 0.0, 0.0),)))
    for _ in range(80):  # 2 s flat out: the wheels' speed limit caps the speed
        frame = world.step((Command(10.0, 0.0, 0.0),))
    lines.append(
        f"top speed  straight ahead {frame.blue[0].v_x:.3f} m/s "
        f"(wheels at {world.robot_spec.motor_max_speed_rad_s} rad/s; the task caps commands at 2.5 m/s)"
    )
    world.reset(Frame(0.0, Ball(0.0, 4.0), (Robot(0, False, 0.0, 0.0, 0.0),)))
    for _ in range(20):
        frame = world.step((Command(0.0, 0.0, 10.0),))
    lines.append(f"rotation   commanded 10 rad/s, measured {frame.blue[0].v_theta:.3f} rad/s after 0.5 s")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="steps per repeat (default 30000)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats; the median is reported (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    args = parser.parse_args(argv)
    return inputs.run(PROG, lambda: _main(args))


def _main(args: argparse.Namespace) -> int:
    inputs.integer("--steps", args.steps, 1)
    inputs.integer("--repeats", args.repeats, 1)
    inputs.integer("--seed", args.seed, 0)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the target says
    for line in dynamics_report():
        print(line)
    world = statistics.median(world_steps_per_s(args.steps, args.seed + r) for r in range(args.repeats))
    print(f"physics only (World.step, 1 robot):        {world:10,.0f} steps/s")
    for approach in ("control", "direct"):
        rates = [env_steps_per_s(approach, args.steps, args.seed + r) for r in range(args.repeats)]
        median = statistics.median(rates)
        verdict = "meets" if median >= TARGET_STEPS_PER_S else "MISSES"
        print(
            f"gym.make SSLPathPlanning-v0 approach={approach:<8} {median:10,.0f} steps/s "
            f"(min {min(rates):,.0f}, max {max(rates):,.0f}; {median / world:.2f} of physics only; "
            f"{verdict} the {TARGET_STEPS_PER_S:,} target)"
        )
    own, fieldwise = info_deepcopy_us(args.repeats)
    print(f"deepcopy of one 8-tick step's info (SB3's DummyVecEnv copies it every step): {own:.1f} us, "
          f"against {fieldwise:.1f} us copying the frames field by field ({fieldwise / own:.0f}x)")
    plans = [bangbang_plan_s() for _ in range(args.repeats)]
    median = statistics.median(plans)
    print(
        f"bang-bang plan (sim.bangbang.plan, 2D, moving start and end): {median * 1e6:.1f} us per plan, "
        f"median of {args.repeats} x {PLANS_PER_REPEAT:,} "
        f"(min {min(plans) * 1e6:.1f}, max {max(plans) * 1e6:.1f}; "
        f"{median / REPLAN_PERIOD_S:.2%} of a {REPLAN_PERIOD_S * 1e3:.0f} ms step)"
    )
    searched, rebuilt = plan_search_us(args.repeats)
    print(f"bang-bang plan on 1,000 random moving queries (a plan feature's, a relabelled goal's): {searched:.1f} us, "
          f"against {rebuilt:.1f} us building both profiles at every search step ({rebuilt / searched:.2f}x; same plans)")
    for steps in (15, 50):  # a trained planner's episode (12-15 steps), an untrained one's (the 50-step limit)
        batched, one_by_one, rows = retarget_us(args.repeats, steps)
        print(f"hindsight retargeting with plan features, {steps}-step episodes ({rows} rows at once, random moving "
              f"goals): {batched:.1f} us per row with retarget_many, against {one_by_one:.1f} us row by row "
              f"({one_by_one / batched:.2f}x; same bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
