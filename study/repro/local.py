"""``study repro --backend local`` (the default): ``dvc repro`` with independent chains on N cores.

DVC runs the stages of one ``dvc repro`` one after another. This runs each
training stage and then its evaluation as one chain, and each stage that needs
no other (the baselines) as a chain of its own, N chains at a time, longest
first (``CHAIN_ORDER``), each stage through ``dvc --wait-for-lock repro -s
STAGE``, then a final plain ``dvc repro`` for the tables, plots and anything left. DVC
releases its repository lock while a stage's command runs, so single-stage
runs can overlap, but it takes the lock to check a stage and to record its
outputs in dvc.lock; without ``--wait-for-lock`` a stage that starts while the
other chain holds the lock fails at once (a default study run lost two
evaluations so). Torch uses
``train.torch_threads`` per stage, so N chains do not oversubscribe N cores.
Each stage's output goes to ``results/logs/<stage>.log``; ``results/logs/repro-local.json`` keeps each stage's
wall seconds, the chains in the order they were queued, and the run's wall time, which
``python -m study.repro.timings results/logs/repro-local.json --jobs 2 4 8`` reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from study import atomic
from study.repro.plan import StagePlan

LOGS = Path("results/logs")
SUMMARY = LOGS / "repro-local.json"
FINAL_REPRO = "dvc repro (what is left)"
"""The summary's name for the closing ``dvc repro``: the tables, the plots and any stage no chain ran."""
CHAINS = {"train": "evaluate", "train_moving": "evaluate_moving"}


def dvc_command() -> list[str]:
    """DVC through this interpreter, waiting for the repository lock instead of failing on it."""
    return [sys.executable, "-m", "dvc", "--wait-for-lock"]


CHAIN_ORDER = ("train_moving", "train")
"""Chains start longest first: a moving-target training takes 3-4 times a zero-velocity one (more steps, a larger
network, relabelling), and started last, as dvc.yaml's order would have it, they left one core idle for the study's
last 9 minutes (fresh-clone study at cbd2116). Stand-alone stages (no upstream stage: the baselines) come after."""


def chains(plans: dict[str, StagePlan]) -> list[list[str]]:
    """The jobs for ``plans`` (name: stage, DAG order): [train@X, evaluate@X] for every matrix item, each stand-alone
    stage (no upstream stage, not a training) alone; moving-target chains first, then the others, then the
    stand-alone stages. What is left (tables, plots) runs after them."""
    names = list(plans)
    trained = []
    for name in names:
        group, _, item = name.partition("@")
        if group in CHAINS:
            follower = f"{CHAINS[group]}@{item}"
            trained.append([name, follower] if follower in plans else [name])
    followers = {name for chain in trained for name in chain}
    alone = [[name] for name in names if name not in followers and not plans[name].upstream]
    rank = {group: index for index, group in enumerate(CHAIN_ORDER)}
    trained.sort(key=lambda chain: rank[chain[0].partition("@")[0]])  # stable: dvc.yaml's order within a group
    return trained + alone


def run_chain(chain: list[str], env: dict[str, str],
              seconds: dict[str, float] | None = None) -> tuple[list[str], int]:
    """Run ``chain``'s stages in order, each through ``dvc repro -s`` into its log, up to the first failure;
    each stage's wall seconds go into ``seconds`` (when given)."""
    LOGS.mkdir(parents=True, exist_ok=True)
    for stage in chain:
        started = time.monotonic()
        with (LOGS / f"{stage.replace('@', '_')}.log").open("w") as log:
            code = subprocess.run([*dvc_command(), "repro", "-s", stage], stdout=log, stderr=subprocess.STDOUT, env=env,
                                  check=False).returncode
        if seconds is not None:
            seconds[stage] = time.monotonic() - started
        if code != 0:
            return chain, code
    return chain, 0


def stage_env() -> dict[str, str]:
    """The environment of a stage's ``dvc`` call: no analytics, and ``study`` found beside this interpreter
    even in a virtual environment that is not activated."""
    scripts = str(Path(sys.executable).parent)
    return {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": scripts + os.pathsep + os.environ.get("PATH", "")}


def write_summary(path: Path, *, jobs: int, work: list[list[str]], seconds: dict[str, float],
                  failed: list[str], wall_s: float) -> None:
    """``repro-local.json``: the wall time, each stage's command seconds (``timings``, as the Ray backend's summary
    names them), the chains in queue order and the failed chains' first stages; written whole or not at all."""
    summary = {"backend": "local", "jobs": jobs, "wall_s": wall_s, "chains": work, "failed": failed,
               "timings": {stage: {"command_s": s} for stage, s in seconds.items()}}
    atomic.write_text(path, json.dumps(summary, indent=1, sort_keys=True) + "\n")


def run(targets: list[str], jobs: int) -> int:
    """The chains among ``targets`` and their upstream stages (every stage when empty), ``jobs`` at a time,
    then ``dvc repro`` of the targets for what is left; the timings go to ``SUMMARY``."""
    from study.repro import plan

    env = stage_env()
    work = chains(plan.closure(plan.load_stages(), targets))
    started = time.monotonic()
    seconds: dict[str, float] = {}  # each thread writes its own stages' keys
    failed = []
    try:
        with (ThreadPoolExecutor(max_workers=jobs) as pool,
              tqdm(total=len(work), desc="stage chains", unit="chain") as bar):
            futures = [pool.submit(run_chain, chain, env, seconds) for chain in work]
            for future in as_completed(futures):
                chain, code = future.result()
                if code != 0:
                    failed.append(chain[0])
                    tqdm.write(f"FAILED {chain[0]} (exit {code}); see {LOGS}")
                bar.update()
        if failed:
            print(f"study repro: {len(failed)} chains failed: {', '.join(failed)}", file=sys.stderr)
            return 1
        final_started = time.monotonic()
        code = subprocess.run([*dvc_command(), "repro", *targets], env=env, check=False).returncode
        seconds[FINAL_REPRO] = time.monotonic() - final_started
        return code
    finally:
        write_summary(SUMMARY, jobs=jobs, work=work, seconds=seconds, failed=failed,
                      wall_s=time.monotonic() - started)
