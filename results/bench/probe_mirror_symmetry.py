"""Which of the field's mirror symmetries an approach's environment keeps exactly (docs/defaults.md section 39).

    git apply results/bench/probe_mirror.patch   # adds study/learn/mirror.py, the sign tables
    .venv/bin/python results/bench/probe_mirror_symmetry.py control   # or direct, residual

For each mirror (rot: half a turn; y: across the long axis; x: across the short axis), three episodes of 15
random actions from random starts and targets, without vision noise, and the same from the mirrored start and
target with the mirrored actions: prints the largest difference, per observation value, between the first
episode's observations mirrored and the mirrored episode's, then the largest over the three.
"""
import study.tools
import math, sys, numpy as np, yaml
from pathlib import Path
from study.config import resolve
from study.stage import Stage, make_env
from sim.entities import Frame, Ball, Robot, Target
from study.learn import mirror
approach = sys.argv[1]
config = resolve(yaml.safe_load(Path("params.yaml").read_text()), "default").for_stage("zero", approach)
env = make_env(config, Stage("time_to_go" if approach=="residual" else "final", approach, "zero", 0))

u = env.unwrapped
try:
    u.perception = None
except Exception as e:
    print("perception", e)
rng = np.random.default_rng(0)
def mirror_pose(m, x, y, th):
    if m == "y": return x, -y, -th
    if m == "x": return -x, y, math.pi - th
    return -x, -y, th + math.pi
for m in ("rot", "y", "x"):
    so, sa = mirror.signs(m, approach, bool(u.options.relative_observation), u.options.plan_observation is not None)
    worst = 0
    for trial in range(3):
        sx, sy, sth = rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        tx, ty, tth = rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        acts = rng.uniform(-1, 1, size=(15, env.action_space.shape[0])).astype(np.float32)
        def run(sx, sy, sth, tx, ty, tth, acts):
            o, _ = env.reset(seed=1, options={"frame": Frame(0.0, Ball(0.0, 0.0), (Robot(0, False, sx, sy, sth, 0.0, 0.0),)),
                                              "target": Target(tx, ty, tth)})
            obs = [o]
            for a in acts:
                o, r, term, trunc, info = env.step(a); obs.append(o)
                if term or trunc: break
            return np.array(obs)
        A = run(sx, sy, sth, tx, ty, tth, acts)
        B = run(*mirror_pose(m, sx, sy, sth), *mirror_pose(m, tx, ty, tth), acts * sa)
        n = min(len(A), len(B))
        d = np.abs(A[:n] * so - B[:n]).max(axis=0)
        worst = max(worst, d.max())
        if trial == 0: print(m, "per index max err", np.round(d, 4))
    print(m, "worst", worst)
