"""``study repro --backend ray``: the stale stages as Ray tasks; DVC state written by the driver alone.

The checkout that runs ``study repro`` is the driver:

1. DVC names the stages (``dvc.yaml`` through ``Repo.index.graph``, in DAG order) and which of
   them are stale (``Repo.status``, what ``dvc status`` prints).
2. A stage is sent once every stage upstream of it is recorded; a stage whose upstream stage
   ran is asked again whether it is stale (an evaluation whose model came out byte-identical
   is not rerun). Its inputs (its deps, params.yaml among them: source files, and a model for
   an evaluation) travel as a tar through Ray's object store to a task with one CPU that runs
   the command in a private copy on its node (``study/repro/worker.py``).
3. The task returns the exit code, the log and the outputs as a tar, again through the object
   store; no shared filesystem is needed. The driver checks that the worker ran on the inputs it
   planned with and with the same package versions, that the workspace's inputs have not changed
   since, places each output with a rename, and records the stage with DVC's ``commit -f``, so
   dvc.lock describes exactly what the workspace holds.
4. ``tables`` and ``plots`` read every evaluated run and take seconds: they run on the driver
   through ``dvc repro -s``.

A stage that fails stops only the stages downstream of it; the others finish, and the exit code
is 1. Ctrl-C cancels the running tasks (each takes its stage's process down with it), records
nothing half-written and exits 130. Each stage's log goes to ``results/logs/<stage>.log`` with a
provenance header (node, host, versions, times) that no DVC output carries, so the outputs' bytes
depend on the stage's inputs alone; ``results/logs/repro-ray.json`` keeps the per-stage timings.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from study import atomic
from study.errors import StudyError
from study.repro import plan as planning
from study.repro import worker
from study.repro.local import LOGS, dvc_command, stage_env

DRIVER_STAGES = frozenset({"tables", "plots"})
"""Stages that read every evaluated run: they run on the driver, where those runs are."""
INCOMING = Path(".study-incoming")
"""Where returned outputs are unpacked before their rename into place (same filesystem; git- and DVC-ignored)."""
MAX_RETRIES = 3
"""Ray reruns a task whose worker or node died this many times."""
LOCAL_OBJECT_STORE_BYTES = 512 * 1024**2
"""Object store of the one-machine cluster ``--backend ray`` starts without ``--address``; larger objects spill to disk."""
CANCEL_WAIT_S = worker.STOP_GRACE_S + 5.0
SUMMARY = LOGS / "repro-ray.json"


@dataclass
class _Running:
    plan: planning.StagePlan
    planned_digest: str
    sent: float


@dataclass
class _Book:
    """Each stage's state: ``ran``, ``fresh`` (up to date), ``failed`` or ``skipped`` (upstream failed)."""

    state: dict[str, str] = field(default_factory=dict)
    timings: dict[str, dict] = field(default_factory=dict)


class _InterruptFlag:
    """The driver's SIGINT handler: it only notes the signal, and the scheduling loop acts on it within
    a second, so Ctrl-C cannot be lost inside Ray's or DVC's own code."""

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, *_) -> None:
        self.requested = True

    def check(self) -> None:
        if self.requested:
            raise KeyboardInterrupt


class _DeferredInterrupt:
    """Holds Ctrl-C back while outputs are placed and recorded, then raises it."""

    def __init__(self) -> None:
        self.pending = False

    @contextmanager
    def guard(self):
        previous = signal.signal(signal.SIGINT, lambda *_: setattr(self, "pending", True))
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)
        if self.pending:
            self.pending = False
            raise KeyboardInterrupt


def _connect(address: str | None, cpus: int):
    """ray.init against ``address``, or a one-machine cluster with ``cpus`` CPUs; token authentication stays on."""
    if os.environ.get("RAY_AUTH_MODE", "token") != "token":
        raise StudyError(f"RAY_AUTH_MODE={os.environ['RAY_AUTH_MODE']}: study repro --backend ray keeps Ray's token "
                         "authentication on; unset RAY_AUTH_MODE (or set it to token) and share the cluster's token "
                         "(README, On a cluster)")
    os.environ["RAY_AUTH_MODE"] = "token"
    try:
        import ray
        from ray import cloudpickle
    except ImportError:
        raise StudyError("--backend ray needs Ray: pip install -e \".[ray]\"") from None
    cloudpickle.register_pickle_by_value(worker)  # nodes need the packages, not this checkout
    try:
        if address:
            ray.init(address=address, log_to_driver=False, logging_level="WARNING")
        else:
            ray.init(num_cpus=cpus, include_dashboard=False, object_store_memory=LOCAL_OBJECT_STORE_BYTES,
                     log_to_driver=False, logging_level="WARNING")
    except (ConnectionError, RuntimeError) as error:
        raise StudyError(f"cannot join the Ray cluster at {address}: {error}. Is it running, and is its token in "
                         "~/.ray/auth_token or RAY_AUTH_TOKEN (README, On a cluster)?") from None
    return ray


def _place(root: Path, stage: planning.StagePlan, outputs: bytes) -> None:
    """Unpack ``outputs`` beside the workspace, then rename each output into place."""
    incoming = root / INCOMING / f"{stage.log_name}-{os.getpid()}"
    shutil.rmtree(incoming, ignore_errors=True)
    incoming.mkdir(parents=True)
    try:
        worker.unpack(outputs, incoming)
        for out in stage.outs:
            target, new = root / out, incoming / out
            target.parent.mkdir(parents=True, exist_ok=True)
            if target.exists() or target.is_symlink():
                old = incoming / ".replaced" / out
                old.parent.mkdir(parents=True, exist_ok=True)
                os.replace(target, old)
            os.replace(new, target)
    finally:
        shutil.rmtree(incoming, ignore_errors=True)
        try:
            (root / INCOMING).rmdir()
        except OSError:
            pass


def _commit(root: Path, name: str) -> None:
    """``dvc commit -f NAME``: record the stage's deps and outputs as the workspace now holds them."""
    with planning.open_repo(root) as repo:
        repo.commit(name, force=True)


def _write_log(root: Path, stage: planning.StagePlan, header: dict, body: str) -> Path:
    path = root / LOGS / f"{stage.log_name}.log"
    lines = [f"# {key}: {value}" for key, value in header.items()]
    atomic.write_text(path, "\n".join(lines) + "\n" + body)
    return path


def _driver_stage(root: Path, stage: planning.StagePlan) -> tuple[int, Path]:
    path = root / LOGS / f"{stage.log_name}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as log:
        code = subprocess.run([*dvc_command(), "repro", "-s", stage.name], cwd=root, stdout=log,
                              stderr=subprocess.STDOUT, env=stage_env(), check=False).returncode
    return code, path


def run(targets: list[str], address: str | None, jobs: int | None, root: Path = Path(".")) -> int:
    """Reproduce ``targets`` (every stage when empty) on Ray; 0 when every stage is recorded."""
    stages = planning.closure(planning.load_stages(root), targets)
    stale = planning.stale(root, list(stages))
    if not stale:
        print("study repro: every stage is up to date")
        return 0
    ray = _connect(address, jobs or os.cpu_count() or 1)
    remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(worker.run_stage)
    driver_environment = worker.environment()
    revision = _revision(root)
    book, running = _Book(), {}
    interrupt = _DeferredInterrupt()
    started = time.time()
    bar = tqdm(total=len(stages), desc="stages", unit="stage")

    def failed() -> list[str]:
        return [name for name, state in book.state.items() if state == "failed"]

    def resolve(name: str, state: str) -> None:
        book.state[name] = state
        bar.update()
        bar.set_postfix_str(f"running or queued {len(running)}, failed {len(failed())}")

    def fail(stage: planning.StagePlan, message: str, log: Path | None) -> None:
        resolve(stage.name, "failed")
        tqdm.write(f"FAILED {stage.name}: {message}" + (f"; log: {log}" if log else ""))

    def finish(ref) -> None:
        job = running.pop(ref)
        stage = job.plan
        try:
            result = ray.get(ref)
        except ray.exceptions.RayError as error:  # retries exhausted, or the task itself broke
            fail(stage, f"the task failed: {str(error).splitlines()[0]}", None)
            return
        header = {"stage": stage.name, "backend": "ray", "driver revision": revision,
                  "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(result["started"])),
                  "node": result["node"], "host": result["host"],
                  "exit": result["returncode"], "command_s": f"{result['command_s']:.1f}",
                  "versions": json.dumps(result["environment"], sort_keys=True)}
        log = _write_log(root, stage, header, result["log"])
        timing = {"node": result["node"], "host": result["host"], "command_s": result["command_s"],
                  "task_s": result["task_s"], "turnaround_s": time.time() - job.sent}
        book.timings[stage.name] = timing
        if result["returncode"] != 0:
            fail(stage, f"exit {result['returncode']}", log)
            return
        if result["environment"] != driver_environment:
            differ = {k: (v, driver_environment.get(k)) for k, v in result["environment"].items()
                      if driver_environment.get(k) != v}
            fail(stage, f"node {result['host']} ran other versions than the driver (node, driver): {differ}; install "
                 "the same environment on every node", log)
            return
        if result["inputs_digest"] != job.planned_digest or worker.digest(root, stage.deps) != job.planned_digest:
            fail(stage, "its inputs changed while it ran (an edit in the workspace?); rerun study repro", log)
            return
        recording = time.time()
        with interrupt.guard():
            _place(root, stage, result["outputs"])
            _commit(root, stage.name)
        timing["record_s"] = time.time() - recording
        timing["turnaround_s"] = time.time() - job.sent
        resolve(stage.name, "ran")

    stop = _InterruptFlag()
    previous_handler = signal.signal(signal.SIGINT, stop)
    try:
        waiting = dict(stages)
        while waiting or running:
            stop.check()
            for name, stage in list(waiting.items()):
                upstream = [book.state.get(up) for up in stage.upstream]
                if None in upstream:
                    continue
                if jobs and len(running) >= jobs and name not in DRIVER_STAGES:
                    break
                del waiting[name]
                if {"failed", "skipped"} & set(upstream):
                    resolve(name, "skipped")
                    continue
                if name not in stale and ("ran" not in upstream or not planning.stale(root, [name])):
                    resolve(name, "fresh")
                    continue
                if name in DRIVER_STAGES:
                    if running:  # wait for the workers before a stage that reads their results
                        waiting = {name: stage, **waiting}
                        break
                    code, log = _driver_stage(root, stage)
                    if code:
                        fail(stage, f"exit {code}", log)
                    else:
                        resolve(name, "ran")
                    continue
                planned = worker.digest(root, stage.deps)
                inputs = worker.pack(root, stage.deps)
                ref = remote.options(name=name).remote(name, stage.cmd, list(stage.deps), list(stage.outs),
                                                       inputs, planned)
                running[ref] = _Running(stage, planned, time.time())
                bar.set_postfix_str(f"running or queued {len(running)}, failed {len(failed())}")
            if running:
                done, _ = ray.wait(list(running), num_returns=1, timeout=1.0)
                for ref in done:
                    stop.check()
                    finish(ref)
    except KeyboardInterrupt:
        bar.close()
        print(f"study repro: interrupted; cancelling {len(running)} running stages", file=sys.stderr)
        _cancel(ray, list(running))
        _summary(root, book, time.time() - started)
        return 130
    finally:
        signal.signal(signal.SIGINT, previous_handler)
        bar.close()
        if not address:
            ray.shutdown()
    _summary(root, book, time.time() - started)
    failures = failed()
    if failures:
        skipped = [name for name, state in book.state.items() if state == "skipped"]
        print(f"study repro: {len(failures)} stages failed ({', '.join(failures)}); "
              f"{len(skipped)} downstream of them skipped; logs in {LOGS}", file=sys.stderr)
        return 1
    return 0


def _revision(root: Path) -> str:
    """The driver checkout's git revision, for the logs only (``-`` outside git)."""
    try:
        found = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=False)
    except OSError:
        return "-"
    return found.stdout.strip() if found.returncode == 0 else "-"


def _cancel(ray, refs: list) -> None:
    """Cancel politely (the task stops its stage's process), then by force what is left."""
    for ref in refs:
        ray.cancel(ref)
    if refs:
        _, left = ray.wait(refs, num_returns=len(refs), timeout=CANCEL_WAIT_S)
        for ref in left:
            ray.cancel(ref, force=True)


def _summary(root: Path, book: _Book, wall_s: float) -> None:
    summary = {"wall_s": wall_s, "states": book.state, "timings": book.timings}
    atomic.write_text(root / SUMMARY, json.dumps(summary, indent=1, sort_keys=True) + "\n")
