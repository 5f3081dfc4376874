"""A training stage killed with SIGKILL resumes from its last checkpoint and completes.

Reaching the same step count proves little on its own: a stage that silently
restarted from step 0 gets there too. So the first test reads the checkpoint
the killed run left, resumes in this process with a spy on ``_resume``, and
checks that what the checkpoint held (replay buffer, learning-curve rows,
periodic evaluations) is what the resumed run starts from and still holds at
the end.
"""

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml
from stable_baselines3 import DDPG
from stable_baselines3.common.save_util import load_from_pkl

import study.learn.train
from study.learn import checkpoint
from study.learn.checkpoint import RESUME_DIR
from study.cli import main
from study.learn.solve import PeriodicEvaluation
from study.repro import resumes

ROOT = Path(__file__).resolve().parents[3]
STEPS = 2400
CHECKPOINT_EVERY = 300  # environment steps
EVAL_EVERY = 600  # environment steps; the kill waits for a checkpoint after the first evaluation
BUFFER_SIZE = 2 * STEPS  # transitions; larger than the run, so nothing from before the kill is overwritten
STAGE = ["--variant", "initial", "--approach", "direct", "--seed", "0"]
BUFFER_FIELDS = ("observations", "actions", "rewards", "next_observations", "dones")


def _params(tmp_path: Path, **train) -> Path:
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["profiles"]["smoke"]["train"].update({"total_timesteps": STEPS, "checkpoint_every": CHECKPOINT_EVERY,
                                              "eval_every": EVAL_EVERY, **train})
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


KILLED_AFTER_CHECKPOINT = """
import os, signal, sys
from study import dispatch
dispatch.impose()  # before checkpoint imports torch, as study.cli.main would
from study.learn import checkpoint
at_least_step = int(sys.argv[1])
publish = checkpoint.write_checkpoint

def write_then_die(run_dir, model, state):
    path = publish(run_dir, model, state)
    if state.timesteps >= at_least_step:  # the checkpoint is published: die as a kill -9 would, mid-training
        os.kill(os.getpid(), signal.SIGKILL)
    return path

checkpoint.write_checkpoint = write_then_die
from study.cli import main
sys.exit(main(sys.argv[2:]))
"""
"""A stage that SIGKILLs itself right after publishing its first checkpoint at or past a step: the kill lands at
a point the code emits (a published checkpoint), not wherever a polling loop happens to see it."""


def _train_argv(params: Path, out: Path) -> list[str]:
    return ["train", *STAGE, "--params", str(params), "--profile", "smoke", "--out", str(out), "--no-progress"]


def _kill_after_checkpoint(params: Path, out: Path, cwd: Path, at_least_step: int = 1) -> None:
    """Run the stage until it has published a checkpoint of ``at_least_step`` steps or more, then SIGKILL it."""
    completed = subprocess.run([sys.executable, "-c", KILLED_AFTER_CHECKPOINT, str(at_least_step),
                                *_train_argv(params, out)], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert completed.returncode == -signal.SIGKILL, (
        f"the stage was to die of SIGKILL after a checkpoint; exit {completed.returncode}: {completed.stderr[-2000:]}")
    assert checkpoint.latest_checkpoint(out) is not None


def _curve_csv_rows(rows: list) -> list[str]:
    """``rows`` as ``LearningCurve.csv_text`` writes them, header left off."""
    curve = study.learn.train.LearningCurve()
    curve.rows = list(rows)
    return curve.csv_text().splitlines()[1:]


def _evals_csv_rows(records: list) -> list[str]:
    """``records`` as ``PeriodicEvaluation.csv_text`` writes them (it reads only ``records``), no header."""
    return PeriodicEvaluation.csv_text(SimpleNamespace(records=list(records))).splitlines()[1:]


def _first_transitions(buffer, count: int) -> dict[str, np.ndarray]:
    """Copies of the first ``count`` transitions of a replay buffer, field by field."""
    return {field: getattr(buffer, field)[:count].copy() for field in BUFFER_FIELDS}


def _assert_same_transitions(ours: dict[str, np.ndarray], theirs: dict[str, np.ndarray]) -> None:
    for field in BUFFER_FIELDS:
        assert np.array_equal(ours[field], theirs[field]), field


def test_sigkilled_stage_resumes_from_its_checkpoint_to_the_same_step_count(tmp_path, monkeypatch, capsys):
    params, out = _params(tmp_path, buffer_size=BUFFER_SIZE), tmp_path / "run"
    _kill_after_checkpoint(params, out, tmp_path, at_least_step=EVAL_EVERY)
    assert not (out / "model.zip").exists()  # nothing final was written, so nothing is half-written

    # What the killed run left; the resumed run deletes resume/ when it finishes, so read it now.
    saved_dir = checkpoint.latest_checkpoint(out)
    saved = checkpoint.read_state(saved_dir)
    saved_buffer = load_from_pkl(saved_dir / "replay_buffer.pkl")
    assert saved.timesteps >= EVAL_EVERY and saved.timesteps % CHECKPOINT_EVERY == 0
    # Not vacuous: there is something to lose. SB3 runs the callbacks before it stores a step's transition,
    # so a checkpoint written at step N holds N - 1 transitions (the one of step N is not kept).
    assert saved.timesteps - 1 <= saved_buffer.pos <= saved.timesteps and not saved_buffer.full
    assert saved.curve_rows and [r.timestep for r in saved.evaluation_records][:1] == [EVAL_EVERY]

    # Spy on _resume: the model it hands to learn(), as it was then, and the objects it restored into.
    seen = {}
    original_resume = study.learn.train._resume

    def spy(out_dir, digest, env, curve, evaluations, algorithm, hindsight=None):
        model = original_resume(out_dir, digest, env, curve, evaluations, algorithm, hindsight)
        seen.update(model=model, curve=curve, evaluations=evaluations)
        if model is not None:
            buffer = model.replay_buffer
            seen.update(num_timesteps=model.num_timesteps, pos=buffer.pos,
                        transitions=_first_transitions(buffer, buffer.pos))
        return model

    monkeypatch.setattr(study.learn.train, "_resume", spy)
    assert main(["train", *STAGE, "--params", str(params), "--profile", "smoke", "--out", str(out),
                 "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert f"resuming {out} from step {saved.timesteps}" in err
    assert resumes.resumed_step(err) == saved.timesteps  # study repro finds this line in the stage's log

    # The resumed model starts at the checkpoint's step with its transitions, not with an empty buffer.
    model = seen["model"]
    assert model is not None, "the stage started over instead of resuming"
    assert seen["num_timesteps"] == saved.timesteps
    assert seen["pos"] == saved_buffer.pos
    before_kill = _first_transitions(saved_buffer, saved_buffer.pos)
    _assert_same_transitions(seen["transitions"], before_kill)
    # ...and at the end it has appended one transition per remaining step after them, overwriting none
    # (BUFFER_SIZE > STEPS: no wrap-around).
    assert model.num_timesteps == STEPS
    buffer = model.replay_buffer
    assert buffer.pos == saved_buffer.pos + STEPS - saved.timesteps and not buffer.full
    _assert_same_transitions(_first_transitions(buffer, saved_buffer.pos), before_kill)

    # The curve rows and the evaluations from before the kill come through unchanged. The records carry
    # wall-clock seconds (wall_s), which no rerun reproduces: equal records were restored, not recomputed.
    curve_rows, records = seen["curve"].rows, seen["evaluations"].records
    assert curve_rows[: len(saved.curve_rows)] == saved.curve_rows
    assert records[: len(saved.evaluation_records)] == saved.evaluation_records
    assert all(row[0] > saved.timesteps for row in curve_rows[len(saved.curve_rows):])

    # The files say the same.
    curve = (out / "curve.csv").read_text().splitlines()
    assert curve[0] == "timestep,steps,total_reward,success" and len(curve) > len(saved.curve_rows) + 1
    assert curve[1: len(saved.curve_rows) + 1] == _curve_csv_rows(saved.curve_rows)
    timesteps = [int(line.split(",")[0]) for line in curve[1:]]
    assert timesteps == sorted(timesteps) and timesteps[-1] <= STEPS
    evals_csv = (out / "evals.csv").read_text().splitlines()
    assert evals_csv[1: len(saved.evaluation_records) + 1] == _evals_csv_rows(saved.evaluation_records)
    evals = [int(line.split(",")[0]) for line in evals_csv[1:]]
    assert evals == list(range(EVAL_EVERY, STEPS + 1, EVAL_EVERY))
    assert DDPG.load(out / "model.zip", device="cpu").num_timesteps == STEPS
    assert not (out / RESUME_DIR).exists()


def test_a_checkpoint_of_another_config_is_ignored(tmp_path, capsys):
    params, out = _params(tmp_path), tmp_path / "run"
    _kill_after_checkpoint(params, out, tmp_path)
    (tmp_path / "other").mkdir()
    other = _params(tmp_path / "other", learning_rate=0.002)
    assert main(["train", *STAGE, "--params", str(other), "--profile", "smoke", "--out", str(out),
                 "--no-progress"]) == 0
    assert "another config" in capsys.readouterr().err
    assert DDPG.load(out / "model.zip", device="cpu").num_timesteps == STEPS


def test_an_incomplete_checkpoint_names_the_missing_file(tmp_path, capsys):
    params, out = _params(tmp_path), tmp_path / "run"
    step = out / RESUME_DIR / "step-000000000300"
    step.mkdir(parents=True)
    (out / RESUME_DIR / "latest").write_text(step.name + "\n")
    (step / "model.zip").write_bytes(b"")
    assert main(["train", *STAGE, "--params", str(params), "--profile", "smoke", "--out", str(out),
                 "--no-progress"]) == 2
    message = capsys.readouterr().err
    assert "replay_buffer.pkl" in message and "delete" in message
    shutil.rmtree(out)
