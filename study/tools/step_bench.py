"""A stage's agent step, this checkout against another revision: ``python -m study.tools.step_bench --baseline REV``.

The [stats] issue asks for a stage's agent step at a fraction of today's wall
time, measured on the same machine in one run. This bench checks the baseline
revision out into a temporary git worktree and times the same training in both
trees, in interleaved rounds (the order alternating each round, so a noisy
neighbour or a warming cache hits both alike), each round a fresh process with
one thread and the CPU code path its revision's study runs on: pinned
(``study.dispatch.environ``) where the tree has ``study/dispatch.py``, the host's
default before the pin (2026-12-17), as that revision ran:

* ``zero``: ``final`` with the direct approach, target velocity zero, seed 0
  (the 64-64 network, batch 256, 8 ticks per action);
* ``moving``: the same with random target velocities (``moving.train``'s
  overrides, hindsight relabelling), as the moving stages train;
* ``residual``: ``time_to_go`` with the residual approach, target velocity
  zero, seed 0 (``residual.train`` and ``residual.train_at_rest``'s overrides,
  4 ticks per correction, the follower and the reward planning every tick), as
  the residual stages at rest train (a revision with that design).

Each run trains ``train.learning_starts`` untimed steps (the replay buffer's
warm-up), then ``--steps`` timed agent steps of SB3's ``learn`` (collection,
environment, gradient updates, relabelling; no periodic evaluation). Each tree
reads its own ``params.yaml`` (the stage as that revision trains it) unless
``--params`` names one file for both. The report gives each tree's median agent
steps per second and ``wall_per_step_vs_baseline``: this checkout's median wall
time per agent step over the baseline's. This checkout is the working tree as it
is, uncommitted changes included.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Mapping

from study import atomic, dispatch
from study.errors import StudyError
from study.tools import inputs

PROG = "python -m study.tools.step_bench"
STAGE_KINDS = ("zero", "moving", "residual")

CHILD = """
import dataclasses, json, sys, time
from pathlib import Path
import study
# By the tree's files, not by ImportError: the venv's editable install would find a newer tree's subpackages.
if (Path(study.__file__).parent / "learn" / "train.py").is_file():  # the layout since the [house] move
    from study.config import load
    from study.learn.train import build_model, hindsight_goals, seed_everything
    from study.stage import Stage, make_env
else:  # the flat layout before it (everything in study.train)
    from study.config import load
    from study.train import Stage, build_model, hindsight_goals, make_env, seed_everything

kind, steps, params = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
if kind == "residual":
    stage = Stage("time_to_go", "residual", "zero", 0)
    config = load(params, None).for_stage("zero", "residual")
else:
    stage = Stage("final", "direct", "zero" if kind == "zero" else "random", 0)
    config = load(params, None).for_stage(stage.target_velocity)
config = dataclasses.replace(config, train=dataclasses.replace(
    config.train, total_timesteps=config.train.learning_starts + steps, torch_threads=1))
seed_everything(stage.seed, config.train.torch_threads)
env = make_env(config, stage)
model = build_model(config, env, stage.seed)
callback = hindsight_goals(config, stage, env)
model.learn(total_timesteps=config.train.learning_starts, callback=callback)
began = time.perf_counter()
model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback)
wall_s = time.perf_counter() - began
print(json.dumps({"agent_steps_per_s": steps / wall_s, "code": str(Path(study.__file__).resolve().parent.parent)}))
"""
"""One timed training in the tree it runs in, through public names that revisions since 2026-12-16 have (the
flat layout before the [house] move included)."""


def _git(*args: str, cwd: Path) -> str:
    try:
        done = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise StudyError("git is not installed: the bench checks the baseline out with `git worktree`") from None
    if done.returncode != 0:
        raise StudyError(f"git {' '.join(args)} failed: {done.stderr.strip()}")
    return done.stdout.strip()


def checkout_root(start: Path) -> Path:
    """The git checkout holding ``start``, or a StudyError saying the bench needs one."""
    try:
        return Path(_git("rev-parse", "--show-toplevel", cwd=start))
    except StudyError:
        raise StudyError(f"{start} is not in a git checkout: run the bench from a clone of the study") from None


def resolve(root: Path, revision: str) -> str:
    """The commit ``revision`` names, or a StudyError naming it and how to list commits."""
    try:
        return _git("rev-parse", "--verify", "--quiet", f"{revision}^{{commit}}", cwd=root)
    except StudyError:
        raise StudyError(f"--baseline {revision!r} names no commit of {root}; `git log --oneline` lists them, "
                         f"e.g. --baseline main") from None


def pins_itself(tree: Path) -> bool:
    """Whether ``tree``'s study pins the CPU code path (it has ``study/dispatch.py``): a revision before the pin ran
    on the host's default path, and is timed as it ran."""
    return (tree / "study" / "dispatch.py").is_file()


def child_environ(tree: Path, base: Mapping[str, str]) -> dict[str, str]:
    """The timed process's environment: ``base`` pinned where ``tree`` pins itself, else without the pinned
    variables (this process runs pinned, as study.tools imposes it, and they must not reach an older tree)."""
    if pins_itself(tree):
        return dispatch.environ(base)
    return {key: value for key, value in base.items() if key not in dispatch.PINNED}


def timed_run(tree: Path, kind: str, steps: int, params: Path) -> dict[str, Any]:
    """One fresh process in ``tree``: agent steps per second of ``kind``'s training, and which code it ran."""
    env = child_environ(tree, os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    done = subprocess.run([sys.executable, "-c", CHILD, kind, str(steps), str(params)], cwd=tree, env=env,
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise StudyError(f"the timed run in {tree} failed (exit {done.returncode}):\n{done.stderr.strip()[-2000:]}")
    figures = json.loads(done.stdout.strip().splitlines()[-1])
    if Path(figures["code"]) != tree.resolve():
        raise StudyError(f"the timed run in {tree} imported the study from {figures['code']}: "
                         f"run the bench from the venv the checkout is installed in")
    return figures


def compare(rounds: dict[str, list[float]]) -> dict[str, float]:
    """Medians of each tree's agent steps per second and this checkout's wall time per step over the baseline's."""
    baseline = statistics.median(rounds["baseline"])
    current = statistics.median(rounds["current"])
    return {"baseline_agent_steps_per_s": round(baseline, 1), "current_agent_steps_per_s": round(current, 1),
            "wall_per_step_vs_baseline": round(baseline / current, 3)}


def bench(root: Path, baseline: str, kinds: list[str], steps: int, repeats: int,
          params: Path | None) -> dict[str, Any]:
    commit = resolve(root, baseline)
    report: dict[str, Any] = {"baseline": baseline, "baseline_commit": commit,
                              "current_commit": _git("rev-parse", "HEAD", cwd=root),
                              "current_dirty": bool(_git("status", "--porcelain", "--untracked-files=no", cwd=root)),
                              "steps": steps, "repeats": repeats, "stages": {}}
    with tempfile.TemporaryDirectory(prefix="step-bench-") as scratch:
        worktree = Path(scratch) / "baseline"
        _git("worktree", "add", "--detach", str(worktree), commit, cwd=root)
        try:
            trees = {"baseline": worktree, "current": root}
            report["pinned"] = {name: pins_itself(tree) for name, tree in trees.items()}
            for kind in kinds:
                rounds: dict[str, list[float]] = {"baseline": [], "current": []}
                for index in range(repeats):
                    order = ["baseline", "current"] if index % 2 == 0 else ["current", "baseline"]
                    for name in order:
                        own = params if params is not None else trees[name] / "params.yaml"
                        rate = timed_run(trees[name], kind, steps, own)["agent_steps_per_s"]
                        rounds[name].append(rate)
                        print(f"{kind} round {index + 1}/{repeats} {name}: {rate:.0f} steps/s",
                              file=sys.stderr, flush=True)
                report["stages"][kind] = compare(rounds) | {"rounds": {k: [round(v, 1) for v in r]
                                                                       for k, r in rounds.items()}}
        finally:
            _git("worktree", "remove", "--force", str(worktree), cwd=root)
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", required=True, help="the revision to time against (a commit, branch or tag)")
    parser.add_argument("--stages", nargs="+", choices=STAGE_KINDS, default=list(STAGE_KINDS))
    parser.add_argument("--steps", type=int, default=3000, help="timed agent steps per run (default 3000)")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--params", type=Path, default=None, help="one params file for both trees (default: each "
                                                                  "tree's own params.yaml)")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    args = parser.parse_args(argv)

    def body() -> int:
        inputs.integer("--steps", args.steps, 1)
        inputs.integer("--repeats", args.repeats, 1)
        params = None
        if args.params is not None:
            inputs.params(args.params)  # a clear error for a missing or invalid file, before any checkout
            params = args.params.resolve()
        if args.out is not None:
            inputs.output_file("--out", args.out, ".json")
        report = bench(checkout_root(Path.cwd()), args.baseline, args.stages, args.steps, args.repeats, params)
        print(f"{args.steps} agent steps after the warm-up, median of {args.repeats} interleaved rounds, one thread:")
        for kind, figures in report["stages"].items():
            print(f"  {kind}: {json.dumps({k: v for k, v in figures.items() if k != 'rounds'})}")
        if args.out is not None:
            atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
            print(f"wrote {args.out}", file=sys.stderr)
        return 0

    return inputs.run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
