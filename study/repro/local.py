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
Each stage's output goes to ``results/logs/<stage>.log``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from study.repro.plan import StagePlan

LOGS = Path("results/logs")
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


def run_chain(chain: list[str], env: dict[str, str]) -> tuple[list[str], int]:
    LOGS.mkdir(parents=True, exist_ok=True)
    for stage in chain:
        with (LOGS / f"{stage.replace('@', '_')}.log").open("w") as log:
            code = subprocess.run([*dvc_command(), "repro", "-s", stage], stdout=log, stderr=subprocess.STDOUT, env=env,
                                  check=False).returncode
        if code != 0:
            return chain, code
    return chain, 0


def stage_env() -> dict[str, str]:
    """The environment of a stage's ``dvc`` call: no analytics, and ``study`` found beside this interpreter
    even in a virtual environment that is not activated."""
    scripts = str(Path(sys.executable).parent)
    return {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": scripts + os.pathsep + os.environ.get("PATH", "")}


def run(targets: list[str], jobs: int) -> int:
    """The chains among ``targets`` and their upstream stages (every stage when empty), ``jobs`` at a time,
    then ``dvc repro`` of the targets for what is left."""
    from study.repro import plan

    env = stage_env()
    work = chains(plan.closure(plan.load_stages(), targets))
    failed = []
    with ThreadPoolExecutor(max_workers=jobs) as pool, tqdm(total=len(work), desc="stage chains", unit="chain") as bar:
        futures = [pool.submit(run_chain, chain, env) for chain in work]
        for future in as_completed(futures):
            chain, code = future.result()
            if code != 0:
                failed.append(chain[0])
                tqdm.write(f"FAILED {chain[0]} (exit {code}); see {LOGS}")
            bar.update()
    if failed:
        print(f"study repro: {len(failed)} chains failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return subprocess.run([*dvc_command(), "repro", *targets], env=env, check=False).returncode
