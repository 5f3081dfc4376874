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
wall seconds, the chains in the order they were queued, the run's wall time, which
``python -m study.repro.timings results/logs/repro-local.json --jobs 2 4 8`` reads, and the training stages
that resumed from a checkpoint (``study.repro.resumes``), which the run's last line names.
SIGINT or SIGTERM to the driver (a terminal's Ctrl-C among them) stops the running stages, starts no queued chain,
leaves dvc.lock holding whole stages only (``study/repro/processes.py`` says how), writes the summary with what was
interrupted, prints one line naming it and exits 130.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from pathlib import Path

from tqdm import tqdm

from study import atomic, dispatch
from study.repro import resumes
from study.repro.plan import StagePlan
from study.repro.processes import StageProcesses, StopSignals, stoppable_dvc_command

LOGS = Path("results/logs")
SUMMARY = LOGS / "repro-local.json"
FINAL_REPRO = "dvc repro (what is left)"
"""The summary's name for the closing ``dvc repro``: the tables, the plots and any stage no chain ran."""
RESUME_DIR = "resume"
"""``study.learn.checkpoint.RESUME_DIR``: a run directory's resume checkpoint (repro imports no ``learn`` module;
tests/study/repro/test_repro.py checks the two agree)."""
CHAINS = {"train": "evaluate", "train_moving": "evaluate_moving", "train_residual": "evaluate_residual"}
INTERRUPTED_EXIT = 130
"""128 + SIGINT: what a shell reports for a command Ctrl-C stopped; the Ray backend exits so too."""
SIGNAL_POLL_S = 0.2
"""How often the driver looks for a stop signal while it waits on the stages."""


CHAIN_ORDER = ("train_moving", "train_residual", "train")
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


def run_chain(chain: list[str], env: dict[str, str], seconds: dict[str, float] | None = None,
              processes: StageProcesses | None = None,
              resumed: dict[str, int] | None = None) -> tuple[list[str], int | None]:
    """Run ``chain``'s stages in order, each through ``dvc repro -s`` into its log, up to the first failure;
    each stage's wall seconds go into ``seconds`` and each stage that resumed from a checkpoint, with the step,
    into ``resumed`` (when given). The code is None when ``processes`` was stopped: the stage it was running was
    stopped (and has no seconds), or the next one was not started."""
    processes = processes if processes is not None else StageProcesses()
    LOGS.mkdir(parents=True, exist_ok=True)
    for stage in chain:
        started = time.monotonic()
        log = LOGS / f"{stage.replace('@', '_')}.log"
        code = processes.run(stage, [*stoppable_dvc_command(), "repro", "-s", stage], env, log)
        if code is None:
            return chain, None
        if seconds is not None:
            seconds[stage] = time.monotonic() - started
        if resumed is not None and log.exists():
            step = resumes.resumed_step(log.read_text(errors="replace"))
            if step is not None:
                resumed[stage] = step
        if code != 0:
            return chain, code
    return chain, 0


def stage_env() -> dict[str, str]:
    """The environment of a stage's ``dvc`` call: the pinned CPU code path (``study.dispatch``), no analytics,
    ``study`` found beside this interpreter even in a virtual environment that is not activated, and bash as the
    shell DVC runs the command with (``SHELL``, when bash is installed).

    DVC runs a stage's command as ``$SHELL -c cmd``, ``/bin/sh`` when ``SHELL`` is unset (as under CI and
    schedulers). bash runs a one-command ``-c`` by exec'ing it; Debian's ``/bin/sh`` (dash) forks it and waits,
    so a stop signal to the stage's group (``study.repro.processes``) killed the shell even when the command
    itself finished on it, and DVC then failed a stage whose outputs were whole."""
    scripts = str(Path(sys.executable).parent)
    env = dispatch.environ({**os.environ, "DVC_NO_ANALYTICS": "1",
                            "PATH": scripts + os.pathsep + os.environ.get("PATH", "")})
    bash = shutil.which("bash", path=env["PATH"])
    if bash is not None:
        env["SHELL"] = bash
    return env


def write_summary(path: Path, *, jobs: int, work: list[list[str]], seconds: dict[str, float],
                  failed: list[str], wall_s: float, interrupted: dict | None = None,
                  resumed: dict[str, int] | None = None) -> None:
    """``repro-local.json``: the wall time, each stage's command seconds (``timings``, as the Ray backend's summary
    names them), the chains in queue order, the failed chains' first stages, the stages that resumed from a
    checkpoint and the step (``resumed``) and, for a run a signal stopped, ``interrupted`` (``interruption``'s
    dict; null otherwise); written whole or not at all."""
    summary = {"backend": "local", "jobs": jobs, "wall_s": wall_s, "chains": work, "failed": failed,
               "timings": {stage: {"command_s": s} for stage, s in seconds.items()}, "interrupted": interrupted,
               "resumed": dict(resumed or {})}
    atomic.write_text(path, json.dumps(summary, indent=1, sort_keys=True) + "\n")


def interruption(signal_name: str, work: list[list[str]], processes: StageProcesses) -> dict:
    """What a stop signal interrupted: the signal, the stages it stopped mid-run (``FINAL_REPRO`` among them when
    that was running), and the chains of which no stage started. A stage in none of these and not in ``timings``
    was next in a chain whose earlier stages ran."""
    started = set(processes.started)
    return {"signal": signal_name, "stopped": list(processes.stopped),
            "not_started": [chain for chain in work if not started & set(chain)]}


def interruption_line(interrupted: dict) -> str:
    """The one line a stopped run prints."""
    stopped = interrupted["stopped"]
    what = f"stopped {', '.join(stopped)}" if stopped else "no stage was running"
    return (f"study repro: interrupted ({interrupted['signal']}): {what}; "
            f"{len(interrupted['not_started'])} queued chains not started")


def finished(futures: Iterable[Future], signals: StopSignals) -> Iterator[Future]:
    """``futures`` as they finish, until all have or a stop signal came: the wait is short, so the signal (which
    only Python's main thread sees, between its waits) is acted on within ``SIGNAL_POLL_S``."""
    pending = set(futures)
    while pending and not signals.received:
        done, pending = wait(pending, timeout=SIGNAL_POLL_S, return_when=FIRST_COMPLETED)
        yield from done


def run(targets: list[str], jobs: int, resume: bool = True) -> int:
    """The chains among ``targets`` and their upstream stages (every stage when empty), ``jobs`` at a time,
    then ``dvc repro`` of the targets for what is left; the timings go to ``SUMMARY``. 0 when all ran, 1 when a
    chain failed, ``INTERRUPTED_EXIT`` when SIGINT or SIGTERM stopped the run. ``resume`` False first removes the
    resume checkpoints a killed training left (``discard_resume_checkpoints``), so every stage that runs trains
    from its first step and gives an uninterrupted run's bytes."""
    from study.repro import plan

    with StopSignals().noted() as signals:
        env = stage_env()
        plans = plan.closure(plan.load_stages(), targets)
        if not resume:
            removed = discard_resume_checkpoints(plans.values())
            if removed:
                print(f"study repro: --no-resume: removed {len(removed)} resume checkpoint"
                      f"{'s' if len(removed) > 1 else ''} ({', '.join(map(str, removed))}); those stages train "
                      f"from their first step", file=sys.stderr)
        work = chains(plans)
        started = time.monotonic()
        seconds: dict[str, float] = {}  # each thread writes its own stages' keys
        resumed: dict[str, int] = {}  # the same
        failed = []
        processes = StageProcesses()
        interrupted = None
        try:
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                if signals.received:  # it came while DVC listed the stages: let no chain start a stage
                    processes.stop()
                futures = [pool.submit(run_chain, chain, env, seconds, processes, resumed) for chain in work]
                with tqdm(total=len(work), desc="stage chains", unit="chain") as bar:
                    for future in finished(futures, signals):
                        chain, code = future.result()
                        if code != 0:
                            failed.append(chain[0])
                            tqdm.write(f"FAILED {chain[0]} (exit {code}); see {LOGS}")
                        bar.update()
                code = None
                if not failed and not signals.received:
                    final = pool.submit(_final_repro, targets, env, seconds, processes)
                    for future in finished([final], signals):
                        code = future.result()
                if signals.received:  # before the pool's exit, which waits for every chain it started
                    processes.stop()  # from now on a chain taken from the queue starts no stage
                    for future in futures:
                        future.cancel()  # and what is still queued is dropped
            if signals.received:
                interrupted = interruption(signals.received, work, processes)
                print(interruption_line(interrupted), file=sys.stderr)
                return INTERRUPTED_EXIT
            if failed:
                print(f"study repro: {len(failed)} chains failed: {', '.join(failed)}", file=sys.stderr)
                return 1
            return code
        finally:
            write_summary(SUMMARY, jobs=jobs, work=work, seconds=seconds, failed=failed,
                          wall_s=time.monotonic() - started, interrupted=interrupted, resumed=resumed)
            line = resumes.report(resumed)
            if line:
                print(line, file=sys.stderr)


def discard_resume_checkpoints(plans: Iterable[StagePlan]) -> list[Path]:
    """Remove the resume checkpoint (``<run dir>/resume``, not a DVC output) of every training among ``plans``; the
    directories removed. Only a training killed part-way leaves one: a finished one removes its own."""
    removed = []
    for stage in plans:
        for out in stage.outs:
            if Path(out).name == "model.zip" and (directory := Path(out).parent / RESUME_DIR).is_dir():
                shutil.rmtree(directory)
                removed.append(directory)
    return removed


def _final_repro(targets: list[str], env: dict[str, str], seconds: dict[str, float],
                 processes: StageProcesses) -> int | None:
    """The closing ``dvc repro`` (the tables, the plots, any stage no chain ran), its output on this terminal; None
    when it was stopped."""
    final_started = time.monotonic()
    code = processes.run(FINAL_REPRO, [*stoppable_dvc_command(), "repro", *targets], env, None)
    if code is not None:
        seconds[FINAL_REPRO] = time.monotonic() - final_started
    return code
