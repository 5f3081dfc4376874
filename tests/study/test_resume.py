"""A training stage killed with SIGKILL resumes from its last checkpoint and completes."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml
from stable_baselines3 import DDPG

from study.checkpoint import RESUME_DIR
from study.cli import main

ROOT = Path(__file__).resolve().parents[2]
STEPS = 2400


def _params(tmp_path: Path, **train) -> Path:
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["profiles"]["smoke"]["train"].update({"total_timesteps": STEPS, "checkpoint_every": 300,
                                              "eval_every": 600, **train})
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def _train_command(params: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "study", "train", "--variant", "initial", "--approach", "direct",
            "--seed", "0", "--params", str(params), "--profile", "smoke", "--out", str(out), "--no-progress"]


def _kill_after_first_checkpoint(params: Path, out: Path, cwd: Path) -> None:
    process = subprocess.Popen(_train_command(params, out), cwd=cwd, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    latest = out / RESUME_DIR / "latest"
    deadline = time.monotonic() + 120
    while not latest.is_file() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert process.poll() is None, "training finished before it could be killed; raise STEPS"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()


def test_sigkilled_stage_resumes_from_its_checkpoint_to_the_same_step_count(tmp_path):
    params, out = _params(tmp_path), tmp_path / "run"
    _kill_after_first_checkpoint(params, out, tmp_path)
    assert not (out / "model.zip").exists()  # nothing final was written, so nothing is half-written

    resumed = subprocess.run(_train_command(params, out), cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "resuming" in resumed.stderr
    model = DDPG.load(out / "model.zip", device="cpu")
    assert model.num_timesteps == STEPS
    curve = (out / "curve.csv").read_text().splitlines()
    assert curve[0] == "timestep,steps,total_reward,success" and len(curve) > 2
    timesteps = [int(line.split(",")[0]) for line in curve[1:]]
    assert timesteps == sorted(timesteps) and timesteps[-1] <= STEPS
    evals = [int(line.split(",")[0]) for line in (out / "evals.csv").read_text().splitlines()[1:]]
    assert evals == list(range(600, STEPS + 1, 600))
    assert not (out / RESUME_DIR).exists()


def test_a_checkpoint_of_another_config_is_ignored(tmp_path, capsys):
    params, out = _params(tmp_path), tmp_path / "run"
    _kill_after_first_checkpoint(params, out, tmp_path)
    (tmp_path / "other").mkdir()
    other = _params(tmp_path / "other", learning_rate=0.002)
    stage = ["--variant", "initial", "--approach", "direct", "--seed", "0"]
    assert main(["train", *stage, "--params", str(other), "--profile", "smoke", "--out", str(out), "--no-progress"]) == 0
    assert "another config" in capsys.readouterr().err
    assert DDPG.load(out / "model.zip", device="cpu").num_timesteps == STEPS


def test_an_incomplete_checkpoint_names_the_missing_file(tmp_path, capsys):
    params, out = _params(tmp_path), tmp_path / "run"
    step = out / RESUME_DIR / "step-000000000300"
    step.mkdir(parents=True)
    (out / RESUME_DIR / "latest").write_text(step.name + "\n")
    (step / "model.zip").write_bytes(b"")
    stage = ["--variant", "initial", "--approach", "direct", "--seed", "0"]
    assert main(["train", *stage, "--params", str(params), "--profile", "smoke", "--out", str(out), "--no-progress"]) == 2
    message = capsys.readouterr().err
    assert "replay_buffer.pkl" in message and "delete" in message
    shutil.rmtree(out)
