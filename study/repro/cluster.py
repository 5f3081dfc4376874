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

``ClusterRun`` does the I/O of one run (Ray, DVC, the workspace); what it decides from a stage's
upstream states and from a worker's result are plain functions on plain data, which
tests/study/repro/test_cluster_checks.py tests without Ray.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from study import atomic
from study.errors import StudyError
from study.repro import dvc_lock
from study.repro import plan as planning
from study.repro import resumes, worker
from study.repro.local import LOGS, stage_env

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


RAN, FRESH, FAILED, SKIPPED = "ran", "fresh", "failed", "skipped"
"""A stage's state in the summary: it ran and is recorded; it was up to date; it failed; a stage upstream failed."""
WAITING, SKIP, READY = "waiting", "skip", "ready"
"""``upstream_verdict``'s answers."""
STALE, RECHECK = "stale", "recheck"
"""``freshness``'s answers besides ``FRESH``."""
INPUTS_CHANGED = "its inputs changed while it ran (an edit in the workspace?); rerun study repro"


# The driver's decisions, kept apart from Ray, DVC and the filesystem: plain data in, plain data out
# (tests/study/repro/test_cluster_checks.py tests them without Ray). ClusterRun below does the I/O around them.

def upstream_verdict(upstream_states: Sequence[str | None]) -> str:
    """``WAITING`` while a stage upstream of it is unresolved (``None``); then ``SKIP`` when one of them failed or
    was skipped (its chain failed: the stage would read missing or stale outputs), else ``READY``."""
    if None in upstream_states:
        return WAITING
    if {FAILED, SKIPPED} & set(upstream_states):
        return SKIP
    return READY


def freshness(planned_stale: bool, upstream_states: Sequence[str | None]) -> str:
    """Whether a ready stage runs: ``STALE`` when DVC said so when the run began; ``FRESH`` when it did not and
    nothing upstream ran since; ``RECHECK`` (ask DVC again) when something upstream ran, since an upstream stage
    whose outputs came out byte-identical leaves it up to date."""
    if planned_stale:
        return STALE
    return RECHECK if RAN in upstream_states else FRESH


def exit_failure(returncode: int) -> str | None:
    """A stage's command exited non-zero (on a worker, or a driver stage)."""
    return f"exit {returncode}" if returncode != 0 else None


def task_failure(error_text: str) -> str:
    """What to report when the task itself raised (Ray's retries spent on dead workers, or the task broke)."""
    return f"the task failed: {error_text.splitlines()[0]}"


def environment_differences(node: dict[str, str], driver: dict[str, str]) -> dict[str, tuple[str, str | None]]:
    """Each package whose version on the node differs from the driver's: (node's, driver's)."""
    return {package: (version, driver.get(package)) for package, version in node.items()
            if driver.get(package) != version}


def worker_failure(result: dict, planned_digest: str, driver_environment: dict[str, str]) -> str | None:
    """Why a worker's ``result`` (``worker.run_stage``'s dict) cannot be recorded, or None: its command failed, it
    ran other package versions than the driver (they shape the bytes), or it did not run on the inputs the
    driver planned with and sent."""
    failure = exit_failure(result["returncode"])
    if failure:
        return failure
    if result["environment"] != driver_environment:
        differ = environment_differences(result["environment"], driver_environment)
        return (f"node {result['host']} ran other versions than the driver (node, driver): {differ}; install the "
                "same environment on every node")
    if result["inputs_digest"] != planned_digest:
        return INPUTS_CHANGED
    return None


def workspace_failure(planned_digest: str, workspace_digest: str) -> str | None:
    """The check after ``worker_failure`` passed: the workspace's inputs are still those the stage was sent with,
    or ``dvc commit`` would record deps that did not make its outputs. (Separate because the digest reads the
    workspace, and a failed result need not pay for it.)"""
    return INPUTS_CHANGED if workspace_digest != planned_digest else None


def log_header(stage_name: str, revision: str, result: dict) -> dict[str, object]:
    """The provenance a stage's log starts with: no DVC output carries it, so the outputs' bytes stay the inputs'."""
    return {"stage": stage_name, "backend": "ray", "driver revision": revision,
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(result["started"])),
            "node": result["node"], "host": result["host"],
            "exit": result["returncode"], "command_s": f"{result['command_s']:.1f}",
            "versions": json.dumps(result["environment"], sort_keys=True)}


def log_text(header: dict[str, object], body: str) -> str:
    return "\n".join(f"# {key}: {value}" for key, value in header.items()) + "\n" + body


def stage_timing(result: dict, turnaround_s: float) -> dict[str, object]:
    """A stage's entry in the summary's ``timings`` (``record_s`` is added once its outputs are recorded)."""
    return {"node": result["node"], "host": result["host"], "command_s": result["command_s"],
            "task_s": result["task_s"], "turnaround_s": turnaround_s}


def failure_line(stage_name: str, message: str, log: Path | None) -> str:
    return f"FAILED {stage_name}: {message}" + (f"; log: {log}" if log else "")


def stages_in(states: dict[str, str], state: str) -> list[str]:
    """The stages in ``state``, in the order they were resolved."""
    return [name for name, current in states.items() if current == state]


def progress(running: int, states: dict[str, str]) -> str:
    return f"running or queued {running}, failed {len(stages_in(states, FAILED))}"


def failure_report(states: dict[str, str]) -> str | None:
    """The closing message when a stage failed (the run then exits 1), or None."""
    failures = stages_in(states, FAILED)
    if not failures:
        return None
    return (f"study repro: {len(failures)} stages failed ({', '.join(failures)}); "
            f"{len(stages_in(states, SKIPPED))} downstream of them skipped; logs in {LOGS}")


def summary_text(states: dict[str, str], timings: dict[str, dict], wall_s: float,
                 resumed: dict[str, int] | None = None) -> str:
    """``repro-ray.json``'s text (``study.repro.timings`` reads it); ``resumed``: the stages that resumed from a
    checkpoint (a task retried on the node that kept its copy) and the step."""
    summary = {"wall_s": wall_s, "states": states, "timings": timings, "resumed": dict(resumed or {})}
    return json.dumps(summary, indent=1, sort_keys=True) + "\n"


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


def _driver_stage(root: Path, stage: planning.StagePlan) -> tuple[int, Path]:
    path = root / LOGS / f"{stage.log_name}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as log:
        code = subprocess.run([*dvc_lock.command(), "repro", "-s", stage.name], cwd=root, stdout=log,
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
    dvc_lock.install()  # the driver records each stage in-process (``dvc commit``): the same cheaper update
    return ClusterRun(root, stages, stale, ray, jobs, shut_down=not address).execute()


@dataclass
class _Sent:
    """A stage handed to Ray, with what its result is checked against."""

    plan: planning.StagePlan
    planned_digest: str
    sent: float


class ClusterRun:
    """One ``study repro --backend ray`` on a connected cluster: hand each ready stage to Ray (or run it here),
    check and record each result, write the summary. The decisions are the functions above; these methods do
    the I/O around them (Ray, DVC, the workspace, the progress bar)."""

    def __init__(self, root: Path, stages: dict[str, planning.StagePlan], stale: set[str], ray, jobs: int | None,
                 shut_down: bool) -> None:
        self.root, self.stale, self.ray, self.jobs = root, stale, ray, jobs
        self.shut_down = shut_down  # a one-machine cluster this run started; a cluster it joined stays up
        self.remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(worker.run_stage)
        self.driver_environment = worker.environment()
        self.revision = _revision(root)
        self.states: dict[str, str] = {}  # resolved stages in the order they were resolved: the summary's "states"
        self.timings: dict[str, dict] = {}
        self.resumed: dict[str, int] = {}  # the stages that resumed from a checkpoint: the step (study.repro.resumes)
        self.waiting = dict(stages)  # DAG order, so a pass over it meets a stage after its upstream stages
        self.running: dict[object, _Sent] = {}  # by Ray's object ref
        self.recording = _DeferredInterrupt()
        self.started = time.time()
        self.bar = tqdm(total=len(stages), desc="stages", unit="stage")

    def execute(self) -> int:
        """Every stage, then the summary: 0 when each is recorded or up to date, 1 when one failed, 130 on Ctrl-C."""
        stop = _InterruptFlag()
        previous_handler = signal.signal(signal.SIGINT, stop)
        try:
            while self.waiting or self.running:
                stop.check()
                self._dispatch()
                self._collect(stop)
        except KeyboardInterrupt:
            return self._abandon()
        finally:
            signal.signal(signal.SIGINT, previous_handler)
            self.bar.close()
            if self.shut_down:
                self.ray.shutdown()
        self._write_summary()
        line = resumes.report(self.resumed)
        if line:
            print(line, file=sys.stderr)
        report = failure_report(self.states)
        if report:
            print(report, file=sys.stderr)
            return 1
        return 0

    def _dispatch(self) -> None:
        """One pass over the waiting stages in DAG order: resolve or start each whose upstream stages are resolved,
        up to ``--jobs`` running."""
        for name, stage in list(self.waiting.items()):
            upstream = [self.states.get(up) for up in stage.upstream]
            verdict = upstream_verdict(upstream)
            if verdict == WAITING:
                continue
            if self.jobs and len(self.running) >= self.jobs and name not in DRIVER_STAGES:
                break
            del self.waiting[name]
            if verdict == SKIP:
                self._resolve(name, SKIPPED)
            elif self._is_fresh(name, upstream):
                self._resolve(name, FRESH)
            elif name not in DRIVER_STAGES:
                self._send(stage)
            elif self.running:  # a driver stage reads the workers' results: it waits for them, at the queue's head
                self.waiting = {name: stage, **self.waiting}
                break
            else:
                self._run_on_driver(stage)

    def _is_fresh(self, name: str, upstream: list[str | None]) -> bool:
        verdict = freshness(name in self.stale, upstream)
        return verdict == FRESH or (verdict == RECHECK and not planning.stale(self.root, [name]))

    def _send(self, stage: planning.StagePlan) -> None:
        """Pack the stage's inputs and queue it at Ray, which starts it when a CPU is free."""
        planned = worker.digest(self.root, stage.deps)
        inputs = worker.pack(self.root, stage.deps)
        ref = self.remote.options(name=stage.name).remote(stage.name, stage.cmd, list(stage.deps), list(stage.outs),
                                                          inputs, planned)
        self.running[ref] = _Sent(stage, planned, time.time())
        self.bar.set_postfix_str(progress(len(self.running), self.states))

    def _run_on_driver(self, stage: planning.StagePlan) -> None:
        code, log = _driver_stage(self.root, stage)
        failure = exit_failure(code)
        if failure:
            self._fail(stage, failure, log)
        else:
            self._resolve(stage.name, RAN)

    def _collect(self, stop: _InterruptFlag) -> None:
        """Take in the tasks that end within a second: short enough that Ctrl-C and newly ready stages wait no longer."""
        if not self.running:
            return
        done, _ = self.ray.wait(list(self.running), num_returns=1, timeout=1.0)
        for ref in done:
            stop.check()
            self._finish(ref)

    def _finish(self, ref) -> None:
        """Log a finished task's stage, check its result and record it, or fail it."""
        sent = self.running.pop(ref)
        stage = sent.plan
        try:
            result = self.ray.get(ref)
        except self.ray.exceptions.RayError as error:  # retries exhausted, or the task itself broke
            self._fail(stage, task_failure(str(error)), None)
            return
        log = self.root / LOGS / f"{stage.log_name}.log"
        atomic.write_text(log, log_text(log_header(stage.name, self.revision, result), result["log"]))
        timing = self.timings[stage.name] = stage_timing(result, time.time() - sent.sent)
        step = resumes.resumed_step(result["log"])
        if step is not None:
            self.resumed[stage.name] = step
        failure = worker_failure(result, sent.planned_digest, self.driver_environment)
        if failure is None:
            failure = workspace_failure(sent.planned_digest, worker.digest(self.root, stage.deps))
        if failure:
            self._fail(stage, failure, log)
            return
        recording = time.time()
        self._record(stage, result["outputs"])
        timing["record_s"] = time.time() - recording
        timing["turnaround_s"] = time.time() - sent.sent
        self._resolve(stage.name, RAN)

    def _record(self, stage: planning.StagePlan, outputs: bytes) -> None:
        """Place the outputs and ``dvc commit`` them with Ctrl-C held back, so dvc.lock names only whole outputs."""
        with self.recording.guard():
            _place(self.root, stage, outputs)
            _commit(self.root, stage.name)

    def _resolve(self, name: str, state: str) -> None:
        self.states[name] = state
        self.bar.update()
        self.bar.set_postfix_str(progress(len(self.running), self.states))

    def _fail(self, stage: planning.StagePlan, message: str, log: Path | None) -> None:
        self._resolve(stage.name, FAILED)
        tqdm.write(failure_line(stage.name, message, log))

    def _abandon(self) -> int:
        """Ctrl-C: cancel the running tasks, keep what was recorded, write the summary; exit code 130."""
        self.bar.close()
        print(f"study repro: interrupted; cancelling {len(self.running)} running stages", file=sys.stderr)
        _cancel(self.ray, list(self.running))
        self._write_summary()
        return 130

    def _write_summary(self) -> None:
        text = summary_text(self.states, self.timings, time.time() - self.started, self.resumed)
        atomic.write_text(self.root / SUMMARY, text)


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
