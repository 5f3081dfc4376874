"""``study repro --jobs N``: ``dvc repro`` with independent stages on N cores.

DVC runs the stages of one ``dvc repro`` one after another. This runs each
training stage and then its evaluation as one chain, N chains at a time, each
through ``dvc --wait-for-lock repro -s STAGE``, then a final plain
``dvc repro`` for the baseline, tables and plots and anything left. DVC
releases its repository lock while a stage's command runs, so single-stage
runs can overlap, but it takes the lock to check a stage and to record its
outputs in dvc.lock; without ``--wait-for-lock`` a stage that starts while the
other chain holds the lock fails at once (a default study run lost two
evaluations so). Torch uses
``train.torch_threads`` per stage, so N chains do not oversubscribe N cores.
Each stage's output goes to ``results/logs/<stage>.log``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

LOGS = Path("results/logs")
CHAINS = {"train": "evaluate", "train_moving": "evaluate_moving"}


def _dvc() -> list[str]:
    """DVC through this interpreter, waiting for the repository lock instead of failing on it."""
    return [sys.executable, "-m", "dvc", "--wait-for-lock"]


def stage_names() -> list[str]:
    listed = subprocess.run([*_dvc(), "stage", "list", "--name-only"], capture_output=True, text=True, check=False)
    if listed.returncode != 0:
        raise RuntimeError(f"dvc stage list failed; is this the repository root?\n{listed.stderr}")
    return listed.stdout.split()


def chains(names: list[str]) -> list[list[str]]:
    """[train@X, evaluate@X] pairs for every matrix item."""
    result = []
    for name in names:
        group, _, item = name.partition("@")
        if group in CHAINS:
            follower = f"{CHAINS[group]}@{item}"
            result.append([name, follower] if follower in names else [name])
    return result


def run_chain(chain: list[str], env: dict[str, str]) -> tuple[list[str], int]:
    LOGS.mkdir(parents=True, exist_ok=True)
    for stage in chain:
        with (LOGS / f"{stage.replace('@', '_')}.log").open("w") as log:
            code = subprocess.run([*_dvc(), "repro", "-s", stage], stdout=log, stderr=subprocess.STDOUT, env=env).returncode
        if code != 0:
            return chain, code
    return chain, 0


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """``study repro``'s flags (study/cli.py hands every argument after ``repro`` to ``main``)."""
    parser = argparse.ArgumentParser(prog="study repro", description="dvc repro with each train-and-evaluate chain as one job, "
                                     "--jobs chains at a time, then the remaining stages")
    parser.add_argument("--jobs", type=_jobs, default=os.cpu_count() or 1,
                        help="parallel stage chains (default: cores)")
    return parser


def main(argv: list[str] | None = None) -> int:
    jobs = build_parser().parse_args(argv).jobs
    # The stages call `study`: find it beside this interpreter even in a venv that is not activated.
    scripts = str(Path(sys.executable).parent)
    env = {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": scripts + os.pathsep + os.environ.get("PATH", "")}
    work = chains(stage_names())
    failed = []
    with ThreadPoolExecutor(max_workers=jobs) as pool, tqdm(total=len(work), desc="train+evaluate stages", unit="stage") as bar:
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
    return subprocess.run([*_dvc(), "repro"], env=env).returncode
