"""What a Ray worker runs: one DVC stage's command in a private working copy.

Standard library only, and sent to the workers by value (``cloudpickle.register_pickle_by_value``),
so a node needs the study's third-party packages but not this checkout: the stage's own
code arrives among its inputs, since dvc.yaml lists every project module a stage imports
(tests/study/test_dvc_deps.py keeps that true) and the copy is first on ``PYTHONPATH``.

The copy lives at ``$STUDY_RAY_WORKDIR/<node id>/<stage>-<input digest>`` (default
``<tmp>/study-ray``). A task that Ray retries on the same node after its worker died finds
the copy again, and a training stage resumes from the checkpoint it left there; on another
node it starts clean. Either way it ends with the same steps and the same bytes.

The CPU code path a stage's bytes depend on (``study.dispatch``) is pinned by the stage's own
``study`` command (``study.cli.main`` imposes it before torch or numpy loads), so this module,
sent without the study's packages, need not know it.
"""

from __future__ import annotations

import hashlib
import io
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import time
from importlib import metadata
from pathlib import Path

WORKDIR_ENV = "STUDY_RAY_WORKDIR"
STOP_GRACE_S = 10.0
"""How long a stage's process gets after SIGTERM (a cancelled task) before SIGKILL."""
PACKAGES = ("torch", "stable-baselines3", "gymnasium", "numpy", "pymunk", "foxglove-sdk", "mcap", "pyyaml")
"""Whose versions shape a stage's bytes; the driver refuses outputs made with other versions than its own."""
BYTECODE_DIR = "__pycache__"
"""Left out of a directory input's digest and tar: Python writes bytecode there whenever anything in the checkout
imports the sources (a driver stage, a test run), and bytecode is no input: counted, it would change the digest of
sources that did not change (and fail a stage as "its inputs changed while it ran"); a worker compiles its own."""
_SHELL_CHARACTERS = set("|&;<>()$`\\\"'*?[]#~{}")
_PYTHON_STUDY = "import sys; sys.argv[0] = 'study'; from study.cli import main; sys.exit(main())"


def digest(root: Path, paths) -> str:
    """SHA-256 over every file under ``paths`` (relative names and bytes; ``__pycache__`` aside): equal digests,
    equal inputs."""
    hasher = hashlib.sha256()
    for path in sorted(paths):
        for file in _files(Path(root) / path):
            hasher.update(file.relative_to(root).as_posix().encode() + b"\0")
            hasher.update(hashlib.sha256(file.read_bytes()).digest())
    return hasher.hexdigest()


def pack(root: Path, paths) -> bytes:
    """An uncompressed tar of every file under ``paths`` (``__pycache__`` aside), named relative to ``root``, in a
    fixed order."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as archive:
        for path in sorted(paths):
            for file in _files(Path(root) / path):
                archive.add(file, arcname=file.relative_to(root).as_posix(), recursive=False)
    return buffer.getvalue()


def unpack(data: bytes, into: Path) -> None:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as archive:
        if hasattr(tarfile, "data_filter"):  # refuses absolute names and ../ on every Python that has it
            archive.extractall(into, filter="data")
        else:  # pragma: no cover - Python before 3.11.4
            archive.extractall(into)


def environment() -> dict[str, str]:
    """The interpreter's and the packages' versions (missing packages as ``-``)."""
    found = {"python": ".".join(map(str, sys.version_info[:3]))}
    for package in PACKAGES:
        try:
            found[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            found[package] = "-"
    return found


def command(cmd: str) -> tuple[list[str] | str, bool]:
    """The argv to run (or the shell string, and True, when ``cmd`` needs a shell); ``study`` runs
    as this interpreter importing the copy's ``study`` package."""
    if set(cmd) & _SHELL_CHARACTERS:
        return cmd, True
    argv = shlex.split(cmd)
    if argv and argv[0] == "study":
        argv = [sys.executable, "-c", _PYTHON_STUDY, *argv[1:]]
    return argv, False


def _files(path: Path) -> list[Path]:
    if path.is_dir():
        return sorted(file for file in path.rglob("*")
                      if file.is_file() and BYTECODE_DIR not in file.relative_to(path).parts)
    return [path] if path.is_file() else []


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _die_with_parent():
    """Linux: a function for ``preexec_fn`` that makes the stage's process get SIGKILL when the worker that
    started it dies (a removed node, a force-cancelled task), so no stage outlives its task; None elsewhere.
    libc is looked up here, in the parent: between fork and exec the child only makes the one call."""
    try:
        import ctypes

        prctl = ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def set_death_signal() -> None:  # pragma: no cover - runs in the child
        prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the worker died before the call: do not run orphaned
            os._exit(1)

    return set_death_signal


def _stop(process: subprocess.Popen) -> None:
    """SIGTERM to the stage's process group, SIGKILL after the grace period."""
    for sig, wait_s in ((signal.SIGTERM, STOP_GRACE_S), (signal.SIGKILL, STOP_GRACE_S)):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            return
        try:
            process.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _node_id() -> str:
    try:
        import ray

        return ray.get_runtime_context().get_node_id()
    except Exception:  # noqa: BLE001 - outside Ray (tests call this directly)
        return "local"


def run_stage(name: str, cmd: str, deps: list[str], outs: list[str], inputs: bytes, inputs_digest: str) -> dict:
    """Unpack the inputs into the stage's copy, delete its declared outputs (as ``dvc repro`` does),
    run its command there and return its exit code, log and (on success) its outputs as a tar."""
    started = time.time()
    node = _node_id()
    root = Path(os.environ.get(WORKDIR_ENV) or Path(tempfile.gettempdir()) / "study-ray") / node
    copy = root / f"{name.replace('@', '_').replace('/', '_')}-{inputs_digest[:16]}"
    copy.mkdir(parents=True, exist_ok=True)
    unpack(inputs, copy)
    result = {"name": name, "node": node, "host": os.uname().nodename, "environment": environment(),
              "started": started, "inputs_digest": digest(copy, deps), "outputs": None}
    for out in outs:
        _remove(copy / out)
    argv, shell = command(cmd)
    scripts = str(Path(sys.executable).parent)
    env = {**os.environ, "PATH": scripts + os.pathsep + os.environ.get("PATH", ""),
           "PYTHONPATH": os.pathsep.join(filter(None, [str(copy), os.environ.get("PYTHONPATH")])),
           "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "DVC_NO_ANALYTICS": "1"}
    log_path = copy.parent / f"{copy.name}.log"
    command_started = time.time()
    with log_path.open("wb") as log:
        process = subprocess.Popen(argv, shell=shell, cwd=copy, env=env, stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, start_new_session=True,
                                   preexec_fn=_die_with_parent())  # noqa: PLW1509 (no locks taken)
        try:
            code = process.wait()
        except BaseException:  # a cancelled task (KeyboardInterrupt) or a dying worker: take the stage down too
            _stop(process)
            raise
    log_text = log_path.read_text(errors="replace")
    missing = [out for out in outs if not (copy / out).exists()]
    if code == 0 and missing:
        code = 1
        log_text += f"\nstudy repro: the stage exited 0 but did not write {', '.join(missing)}\n"
    if code == 0:
        result["outputs"] = pack(copy, outs)
    result.update(returncode=code, log=log_text, command_s=time.time() - command_started)
    result["task_s"] = time.time() - started
    shutil.rmtree(copy, ignore_errors=True)
    log_path.unlink(missing_ok=True)
    return result
