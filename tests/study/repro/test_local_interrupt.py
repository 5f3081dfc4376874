"""Stopping ``study repro --backend local``: SIGINT or SIGTERM to the driver, or Ctrl-C to its process group.

The driver runs as a separate process in a small DVC project whose stages are tiny scripts. Each test waits for a
marker file that a stage writes once its command runs (no sleep guesses when the signal lands), then signals.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from study.repro import local, plan, processes

STAGE_SCRIPT = """\
import os, pathlib, signal, sys, time

name, out, mode = sys.argv[1:]
told_to_stop = []
if mode == "finish-on-term":  # a command that ends just as the stop comes: DVC must still record it whole
    signal.signal(signal.SIGTERM, lambda *_: told_to_stop.append(True))
elif mode == "ignore-term":
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
marker = pathlib.Path("started") / name
marker.parent.mkdir(exist_ok=True)
pathlib.Path(f"{marker}.tmp").write_text(str(os.getpid()))
os.replace(f"{marker}.tmp", marker)  # whole or absent: the test reads the pid
while mode != "quick" and not told_to_stop:
    time.sleep(0.05)
pathlib.Path(out).parent.mkdir(exist_ok=True)
pathlib.Path(out).write_text(name)
"""
MARKER_TIMEOUT_S = 180.0
"""Bounds each wait for a marker: DVC takes seconds per stage call, more on a busy machine."""


def interrupt_project(path: Path, evaluate_modes: dict[str, str]) -> Path:
    """Two train-and-evaluate chains (a quick training, then an evaluation per ``evaluate_modes``) and three
    stand-alone stages that would block: with ``--jobs 2`` the chains run and the stand-alone stages wait."""
    path.mkdir()
    (path / "stage.py").write_text(STAGE_SCRIPT)
    stages = {
        "train": {"foreach": list(evaluate_modes), "do": {
            "cmd": "python stage.py train@${item} out/train-${item}.txt quick", "deps": ["stage.py"],
            "outs": ["out/train-${item}.txt"]}},
        "evaluate": {"foreach": evaluate_modes, "do": {  # over a dict: ${key} names the item, ${item} its mode
            "cmd": "python stage.py evaluate@${key} out/evaluate-${key}.txt ${item}",
            "deps": ["stage.py", "out/train-${key}.txt"], "outs": ["out/evaluate-${key}.txt"]}},
        "baseline": {"foreach": ["x", "y", "z"], "do": {
            "cmd": "python stage.py baseline@${item} out/baseline-${item}.txt block", "deps": ["stage.py"],
            "outs": ["out/baseline-${item}.txt"]}},
    }
    (path / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}, sort_keys=False))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=path, check=True, env=_env())
    return path


def _env() -> dict[str, str]:
    """No ``SHELL``, as under CI and schedulers: DVC would run the commands with /bin/sh but for the driver's
    ``stage_env`` (dash's forked command ended as the stop came, dash died of it, and DVC failed the stage)."""
    env = {**os.environ, "DVC_NO_ANALYTICS": "1",
           "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")}
    env.pop("SHELL", None)
    return env


def wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.1)


def alive(pid: int) -> bool:
    """The process exists and is no zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def locked(repo: Path) -> dict:
    lock = repo / "dvc.lock"
    return yaml.safe_load(lock.read_text())["stages"] if lock.exists() else {}


@pytest.mark.parametrize("signal_name, to_group", [("SIGINT", False), ("SIGTERM", False), ("SIGINT", True)],
                         ids=["SIGINT to the driver", "SIGTERM to the driver", "Ctrl-C to the process group"])
def test_a_stop_signal_stops_the_running_stages_starts_no_queued_chain_and_records_whole_stages_only(
    tmp_path, signal_name, to_group
):
    repo = interrupt_project(tmp_path / "repo", {"a": "block", "b": "finish-on-term"})
    # a session of its own, as a terminal gives a command: Ctrl-C goes to its whole process group, not to pytest's
    driver = subprocess.Popen([sys.executable, "-m", "study", "repro", "--jobs", "2"], cwd=repo, env=_env(),
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        markers = [repo / "started" / "evaluate@a", repo / "started" / "evaluate@b"]
        wait_for(lambda: all(marker.exists() for marker in markers) or driver.poll() is not None, MARKER_TIMEOUT_S,
                 "both evaluations running")
        assert driver.poll() is None, driver.communicate()[0]
        sig = signal.Signals[signal_name]
        if to_group:
            os.killpg(driver.pid, sig)
        else:
            driver.send_signal(sig)
        output, _ = driver.communicate(timeout=processes.STOP_GRACE_S + 60)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
    assert driver.returncode == local.INTERRUPTED_EXIT, output
    assert "Traceback" not in output and "KeyboardInterrupt" not in output, output
    lines = [line for line in output.splitlines() if "interrupted" in line]
    assert lines == [f"study repro: interrupted ({signal_name}): stopped evaluate@a; 3 queued chains not started"], output
    for marker in markers:
        pid = int(marker.read_text())
        wait_for(lambda: not alive(pid), 10, f"{marker.name}'s process to end")
    assert not (repo / "started" / "baseline@x").exists()  # no queued chain started after the signal
    # the stopped evaluation is not recorded; the one whose command ended as the stop came is, whole
    assert set(locked(repo)) == {"train@a", "train@b", "evaluate@b"}
    assert plan.stale(repo, ["train@a", "train@b", "evaluate@b"]) == set()
    summary = json.loads((repo / local.SUMMARY).read_text())
    assert summary["interrupted"] == {"signal": signal_name, "stopped": ["evaluate@a"],
                                      "not_started": [["baseline@x"], ["baseline@y"], ["baseline@z"]]}
    assert set(summary["timings"]) == {"train@a", "train@b", "evaluate@b"}
    assert summary["failed"] == [] and summary["jobs"] == 2
    assert [p.name for p in (repo / local.LOGS).iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_a_stage_that_ignores_sigterm_gets_sigkill_after_the_grace_period(tmp_path, monkeypatch):
    import threading

    monkeypatch.setattr(processes, "STOP_GRACE_S", 1.0)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "stage.py").write_text(STAGE_SCRIPT)
    stages = processes.StageProcesses()
    codes = []
    argv = [sys.executable, "stage.py", "stubborn", "out.txt", "ignore-term"]
    runner = threading.Thread(target=lambda: codes.append(stages.run("stubborn", argv, _env(), tmp_path / "log")))
    runner.start()
    marker = tmp_path / "started" / "stubborn"
    wait_for(marker.exists, MARKER_TIMEOUT_S, "the stage running")
    stages.stop()
    runner.join(timeout=30)
    assert codes == [None] and stages.stopped == ["stubborn"] and stages.started == ["stubborn"]
    assert not alive(int(marker.read_text())) and not (tmp_path / "out.txt").exists()


def test_once_stopped_no_stage_starts_and_its_old_log_stays(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    log = tmp_path / "train_a.log"
    log.write_text("the last run's log\n")
    stages = processes.StageProcesses()
    stages.stop()  # nothing running: it returns at once
    assert stages.run("train@a", [sys.executable, "-c", "open('ran', 'w')"], _env(), log) is None
    assert log.read_text() == "the last run's log\n" and not (tmp_path / "ran").exists()
    assert stages.started == [] and stages.stopped == []


def test_the_interruption_line_names_what_stopped_and_counts_the_chains_not_started():
    interrupted = {"signal": "SIGTERM", "stopped": ["train_moving@x", "train_moving@y"],
                   "not_started": [["train@a", "evaluate@a"]] * 12}
    assert local.interruption_line(interrupted) == ("study repro: interrupted (SIGTERM): stopped train_moving@x, "
                                                    "train_moving@y; 12 queued chains not started")
    assert local.interruption_line({"signal": "SIGINT", "stopped": [], "not_started": []}) == (
        "study repro: interrupted (SIGINT): no stage was running; 0 queued chains not started")


def test_a_stage_runs_on_the_pinned_cpu_path_with_bash_as_dvcs_shell(monkeypatch):
    import shutil

    from study import dispatch

    monkeypatch.delenv("SHELL", raising=False)
    monkeypatch.setenv("MKL_CBWR", "AUTO")  # an outer setting the pin overrides
    env = local.stage_env()
    assert {name: env[name] for name in dispatch.PINNED} == dispatch.PINNED
    assert env["SHELL"] == shutil.which("bash") and env["DVC_NO_ANALYTICS"] == "1"
