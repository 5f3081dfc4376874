"""The local backend's stage processes, and the signals that stop them: SIGINT or SIGTERM to the driver.

Started in the driver's process group, a stage's ``dvc repro -s`` was killed with the driver by a terminal's
Ctrl-C, wherever it was (the driver then went on to the next chains), and a signal to the driver alone left it
running for minutes. Here each stage runs in a session of its own, so the driver alone signals it: the driver
notes SIGINT and SIGTERM (``StopSignals``), and ``StageProcesses.stop`` refuses to start any further stage and
stops the running ones, SIGTERM to each one's process group, SIGKILL after ``STOP_GRACE_S``.

DVC rewrites ``dvc.lock`` in place (opened with ``w+``, then dumped; 660 kB for the full study), so a DVC killed
while recording would leave the file truncated: every stage's record lost, not only its own. DVC therefore runs
as ``stoppable_dvc_command``, which survives SIGTERM: the SIGTERM to the group stops the stage's command, DVC sees
the command fail and exits without recording it, and a DVC that was recording a stage whose command had already
ended finishes that record and exits 0. Either way ``dvc.lock`` holds whole stages only.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

from study.repro import dvc_lock

STOP_GRACE_S = 30.0
"""How long stopped stages get before SIGKILL. It is the time DVC may need to finish recording a stage whose command
ended just before the signal (hashing the outputs, parsing and rewriting dvc.lock: seconds on the study's 2-core
machine); Ray's worker gives a bare command 10 s (``worker.STOP_GRACE_S``), but a DVC killed while writing dvc.lock
loses every stage's record."""
STOP_RESEND_S = 0.5
"""SIGTERM goes to a stage's group again at this interval while it lives: a DVC that was still checking its stage
or waiting for the repository lock when the first one came starts the command after it, and the next one stops
that command at once instead of after the grace period."""
STOP_POLL_S = 0.05
DVC_SURVIVING_SIGTERM = "\n".join([
    "import signal, sys",
    "signal.signal(signal.SIGTERM, lambda *_: None)",
    dvc_lock.PRELUDE,
    "from dvc.cli import main",
    "code = main(sys.argv[1:])",
    "signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})",
    "sys.exit(code)",
])
"""``python -m dvc`` with ``dvc.lock``'s cheaper update (``study.repro.dvc_lock``) and SIGTERM caught and dropped,
so that only the stage's command dies of it (see the module's docstring). A Python handler, not ``SIG_IGN``: ignored
signals stay ignored across ``exec``, so the command would ignore SIGTERM too, while a handled one is reset to the
default there. Once DVC is done, SIGTERM is blocked:
Python's shutdown puts the default action back, and a SIGTERM then (``StageProcesses.stop`` sends it again while
the process lives) would turn a stage recorded and exiting 0 into one killed; a blocked signal is dropped at exit."""


def stoppable_dvc_command() -> list[str]:
    """DVC for a stage the local backend may have to stop: through this interpreter, surviving SIGTERM, waiting for
    the repository lock instead of failing on it."""
    return [sys.executable, "-c", DVC_SURVIVING_SIGTERM, "--wait-for-lock"]


class StopSignals:
    """SIGINT and SIGTERM to the driver, noted instead of raised: the driver looks at ``received`` between short
    waits and stops the run itself, so no KeyboardInterrupt lands inside the thread pool, the progress bar or the
    summary. Only the first signal counts; later ones (a second Ctrl-C) change nothing, since the stop under way is
    bounded by ``STOP_GRACE_S``."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.received: str | None = None
        """The first signal's name (``SIGINT``, ``SIGTERM``), or None."""

    def note(self, signum: int, _frame=None) -> None:
        if self.received is None:
            self.received = signal.Signals(signum).name

    @contextmanager
    def noted(self) -> Iterator[StopSignals]:
        """The handlers installed for the block, the previous ones restored after it. Python runs signal handlers
        in the main thread only, and only the main thread may install them: elsewhere the block runs without."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {sig: signal.signal(sig, self.note) for sig in self.SIGNALS}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


class StageProcesses:
    """The stage processes of one run, each in its own session; safe to use from the thread pool's threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()  # guards what follows, so a stage starts either before stop() or not at all
        self._running: dict[str, subprocess.Popen] = {}
        self._stopping = False
        self.started: list[str] = []
        """Every stage started, in order."""
        self.stopped: list[str] = []
        """The stages ``stop`` ended: running when it was called, and not exiting 0 (one that did finished)."""

    @property
    def stopping(self) -> bool:
        return self._stopping

    def run(self, name: str, argv: list[str], env: dict[str, str], log: Path | None) -> int | None:
        """Run ``argv`` as stage ``name`` in a session of its own, its output into ``log`` (this process's own
        output when None), and return its exit code; None when ``stop`` ended it, and None, starting nothing and
        leaving ``log`` as it was, once ``stop`` was called."""
        with ExitStack() as files:
            with self._lock:
                if self._stopping:
                    return None
                output = files.enter_context(log.open("w")) if log else None
                process = subprocess.Popen(argv, env=env, stdout=output, stderr=subprocess.STDOUT if output else None,
                                           stdin=subprocess.DEVNULL, start_new_session=True)
                self._running[name] = process
                self.started.append(name)
            code = process.wait()
        with self._lock:
            del self._running[name]
            signalled = self._stopping  # still registered when stop() began: stop() signalled it
        return None if signalled and code != 0 else code

    def stop(self) -> None:
        """Start no further stage; SIGTERM to each running stage's process group (again every ``STOP_RESEND_S``),
        SIGKILL to what is left after ``STOP_GRACE_S``; return once they have all exited."""
        with self._lock:
            self._stopping = True
            running = dict(self._running)
        deadline = time.monotonic() + STOP_GRACE_S
        last_sent = None
        while alive := [process for process in running.values() if process.poll() is None]:
            now = time.monotonic()
            if now >= deadline:
                for process in alive:
                    _signal_group(process, signal.SIGKILL)
                break
            if last_sent is None or now - last_sent >= STOP_RESEND_S:
                for process in alive:
                    _signal_group(process, signal.SIGTERM)
                last_sent = now
            time.sleep(STOP_POLL_S)
        for process in running.values():
            process.wait()
        self.stopped = [name for name, process in running.items() if process.returncode != 0]


def _signal_group(process: subprocess.Popen, sig: signal.Signals) -> None:
    """``sig`` to the process group ``process`` leads (its session's, started with ``start_new_session``)."""
    try:
        os.killpg(process.pid, sig)
    except ProcessLookupError:  # it exited (and was reaped) since it was last seen alive
        pass
