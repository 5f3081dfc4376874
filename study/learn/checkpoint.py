"""Model files with stable bytes, and the resume checkpoint of a training stage.

SB3's ``model.save`` stamps the zip with wall-clock dates, stores
``start_time``, the episode-info buffer (wall-clock seconds) and reprs with
memory addresses, and writes the host's kernel build and GPU flag into
``system_info.txt``; ``model_bytes`` leaves those out (``system_info.txt``
keeps its package versions, which ``config.yaml`` records too), so the same
params and seed give the same model.zip byte for byte on any host.

A training stage killed at any point (SIGKILL included) resumes from its last
checkpoint in ``<run dir>/resume/``: the model with its optimiser states, the
replay buffer, the step count, every random generator the run draws from, the
learning curve and the periodic evaluations so far. Each checkpoint is
written into its own directory, then published by atomically rewriting
``resume/latest``; a kill mid-write leaves the previous checkpoint intact.
The directory is removed when the stage finishes, and ignored (with a
message) if it was written under another config or stage. A resumed run
starts a fresh episode where the killed one was interrupted, so it reaches
the same number of steps with the same kind of result, but not the same bytes
as an uninterrupted run.
"""

from __future__ import annotations

import hashlib
import io
import json
import pickle
import random
import re
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from study import atomic
from study.errors import DamagedInputError

VOLATILE_MODEL_FIELDS = ["start_time", "ep_info_buffer", "ep_success_buffer"]
FIXED_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
HOST_INFO_LINES = (b"- OS:", b"- GPU Enabled:")
"""The lines of SB3's ``system_info.txt`` that describe the host (kernel build, a GPU), not the versions."""
RESUME_DIR = "resume"
CHECKPOINTS_DIR = "checkpoints"
"""The run's model every ``train.checkpoint_every`` steps: an output of the stage (dvc.yaml), unlike resume/."""


class CheckpointError(DamagedInputError):
    """A resume checkpoint is missing a file or cannot be read: the message names it (a ValueError too)."""


def _normalised_zip(raw: bytes) -> bytes:
    source = zipfile.ZipFile(io.BytesIO(raw))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as target:
        for entry in source.infolist():
            data = source.read(entry.filename)
            if entry.filename == "data":  # reprs such as "<function f at 0x7f...>" carry addresses
                data = re.sub(rb" at 0x[0-9a-f]+", b"", data)
            elif entry.filename == "system_info.txt":
                data = b"".join(line for line in data.splitlines(keepends=True) if not line.startswith(HOST_INFO_LINES))
            info = zipfile.ZipInfo(entry.filename, date_time=FIXED_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            target.writestr(info, data)
    return out.getvalue()


def model_bytes(model) -> bytes:
    """The model as SB3's zip, without wall-clock fields, dates or addresses."""
    buffer = io.BytesIO()
    model.save(buffer, exclude=VOLATILE_MODEL_FIELDS)
    return _normalised_zip(buffer.getvalue())


def save_model(model, path: Path) -> None:
    """Write ``model_bytes(model)`` to ``path`` atomically."""
    atomic.write_bytes(path, model_bytes(model))


def config_digest(resolved: dict[str, Any]) -> str:
    """A hash of the resolved config and stage: a checkpoint only resumes the run that wrote it."""
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=str).encode()).hexdigest()


@dataclass
class RunState:
    """Everything beyond the model and the replay buffer that a resumed stage needs."""

    digest: str
    timesteps: int
    curve_rows: list
    evaluation_records: list
    best_success: float
    best_timestep: int
    best_state: dict | None
    python_random: Any
    numpy_global: Any
    torch_rng: torch.Tensor
    env_rng: dict
    hindsight_rng: dict | None = None
    """The hindsight goal sampler's generator state (study/learn/hindsight.py); None without relabelling."""


def capture_rng(env_rng: np.random.Generator) -> dict[str, Any]:
    return {
        "python_random": random.getstate(),
        "numpy_global": np.random.get_state(),  # SB3's NormalActionNoise draws from it
        "torch_rng": torch.get_rng_state(),
        "env_rng": env_rng.bit_generator.state,
    }


def restore_rng(state: RunState, env_rng: np.random.Generator) -> None:
    random.setstate(state.python_random)
    np.random.set_state(state.numpy_global)
    torch.set_rng_state(state.torch_rng)
    env_rng.bit_generator.state = state.env_rng


def write_checkpoint(run_dir: Path, model, state: RunState) -> Path:
    """Write one checkpoint and publish it as the latest; older ones are removed afterwards."""
    root = run_dir / RESUME_DIR
    final = root / f"step-{state.timesteps:012d}"
    partial = root / f"step-{state.timesteps:012d}.partial"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    (partial / "model.zip").write_bytes(model_bytes(model))
    model.save_replay_buffer(partial / "replay_buffer.pkl")
    with (partial / "state.pkl").open("wb") as handle:
        pickle.dump(state, handle)
    shutil.rmtree(final, ignore_errors=True)
    partial.rename(final)
    atomic.write_text(root / "latest", final.name + "\n")
    for old in root.iterdir():
        if old.is_dir() and old != final:
            shutil.rmtree(old, ignore_errors=True)
    return final


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The published checkpoint directory, or None when the stage has none."""
    pointer = run_dir / RESUME_DIR / "latest"
    if not pointer.is_file():
        return None
    try:
        directory = run_dir / RESUME_DIR / pointer.read_text().strip()
    except (OSError, ValueError) as error:  # unreadable, not text, an embedded NUL
        raise CheckpointError(
            f"{pointer} cannot be read ({error}); delete {run_dir / RESUME_DIR} to train the stage from the start"
        ) from None
    for name in ("model.zip", "replay_buffer.pkl", "state.pkl"):
        if not (directory / name).is_file():
            raise CheckpointError(
                f"{directory / name} is missing; the checkpoint in {run_dir / RESUME_DIR} is incomplete: "
                f"delete that directory to train the stage from the start"
            )
    return directory


def read_state(directory: Path) -> RunState:
    path = directory / "state.pkl"
    try:
        with path.open("rb") as handle:
            state = pickle.load(handle)  # our own file, written by write_checkpoint
    except Exception as error:  # noqa: BLE001 - a damaged pickle raises many kinds
        raise CheckpointError(f"{path} cannot be read ({error}); delete {directory.parent} to start over") from None
    if not isinstance(state, RunState):
        raise CheckpointError(f"{path} is not a training checkpoint; delete {directory.parent} to start over")
    return state


def remove_checkpoints(run_dir: Path) -> None:
    shutil.rmtree(run_dir / RESUME_DIR, ignore_errors=True)
