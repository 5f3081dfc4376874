"""Trace the trained final control/direct seed 0 planners and no RL on the tuning half's routes of one kind.

``python results/bench/trace_hops.py [KIND] [RUNS_DIR] [-v]`` from the repository root (KIND hop_half_turn,
RUNS_DIR results/runs; add --no-radius for runs trained before env.action_radius_m, as section 20's were): each
route's time, bound and path, and with -v every decision's distance, heading error,
speed and turn rate. The trace behind docs/defaults.md section 20 (diagnosis only; no stage reads it).
"""
import study.tools  # noqa: F401  pins the CPU code path before numpy
import math, sys
from sim.entities import Ball, Frame
from study import config as cfgmod
from study.stage import Stage, reachable_targets
from study.policy.saved import read_actor
from study.scoring.evaluate import evaluation_env, perception, run_episode, no_rl_policy, planner_stage, run_bound_ms
from study.scoring.routes import routes

config = cfgmod.load("params.yaml")
if "--no-radius" in sys.argv:  # the planners trained without the radius are evaluated without it
    import dataclasses
    config = dataclasses.replace(config, env=dataclasses.replace(
        config.env, action_radius_m={"control": None, "direct": None}))
args = [a for a in sys.argv[1:] if not a.startswith("-")]
kind = args[0] if args else "hop_half_turn"
runs = args[1] if len(args) > 1 else "results/runs"
verbose = "-v" in sys.argv
planners = []
for approach in ("control", "direct"):
    saved = read_actor(f"{runs}/final-{approach}-zero-0/model.zip")
    stage = Stage("final", approach, "zero", 0)
    planners.append((approach, evaluation_env(config, stage, "final", "zero", None), lambda o, e, a=saved.actor: a(o)))
planners.append(("no_rl", evaluation_env(config, planner_stage("control"), None, "zero", 1, "field"), no_rl_policy))
reach = reachable_targets(config, config.evaluate.max_episode_steps)
for r in routes("tuning", planners[0][1].field, reach):
    if r.kind != kind:
        continue
    s, t = r.start, r.target
    print(f"{r.name}: start ({s.x:.2f},{s.y:.2f},{math.degrees(s.theta):.0f}) target ({t.x:.2f},{t.y:.2f},{math.degrees(t.theta):.0f}) d={math.hypot(t.x-s.x,t.y-s.y):.2f}")
    for name, env, policy in planners:
        env.perception = perception(config, 123)
        frame = Frame(0.0, Ball(0.0, 0.0), (s,))
        rec, ep = run_episode(env, policy, {"seed": 123, "options": {"frame": frame, "target": t}})
        bound = run_bound_ms(config, env, s, t)
        print(f"  {name:8s} {rec['time_ms']} ms bound {bound:.0f} x{(rec['time_ms'] or 0)/bound:.2f} path {rec['path_length_m']} steps {rec['steps']}")
        if verbose:
            for robot in ep.robots[:40]:
                d = math.hypot(t.x-robot.x, t.y-robot.y)
                da = math.degrees(math.atan2(math.sin(t.theta-robot.theta), math.cos(t.theta-robot.theta)))
                print(f"     d {d:5.2f} dth {da:6.0f} v {math.hypot(robot.v_x, robot.v_y):4.2f} w {robot.v_theta:5.1f}")
