"""A saved ``model.zip``'s deterministic actor read without torch or stable-baselines3.

``study evaluate`` needs of a trained model only its actor's weights, its action
box and its observation and action shapes. Loading the model through SB3 first
imports torch and SB3 and then rebuilds the whole algorithm (critics, targets,
optimisers): 4.3 s against 0.15 s for this reader (medians of 3 fresh processes each,
``python -m study.tools.load_bench MODEL.zip``), in an evaluate stage of about 9 s,
94 of them a study. This module reads the two entries it needs from SB3's zip:

* ``data``: SB3's JSON, whose spaces are pickled gymnasium ``Box`` es
  (unpickling them imports gymnasium and numpy, nothing else) and whose
  ``algorithm_name`` the study records (study.policy.algorithms);
* ``policy.pth``: the policy's ``state_dict`` in torch's zip serialisation
  (``data.pkl`` naming each tensor's storage, dtype, offset, shape and stride;
  ``data/<key>`` the storage's raw little-endian bytes).

The unpickler knows exactly the names a float32 CPU state dict uses
(``collections.OrderedDict``, ``torch._utils._rebuild_tensor_v2``,
``torch.FloatStorage``) and refuses every other: anything else (another dtype, a
non-contiguous tensor, a zip without ``algorithm_name``, a future format)
returns None and the caller loads the model through SB3 as before. The arrays
are the saved float32 values bit for bit, so the actor is the one
``NumpyActor.from_model`` builds from the loaded model
(tests/study/policy/test_saved.py).
"""

from __future__ import annotations

import base64
import collections
import io
import json
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from study.policy.actor import NumpyActor

ACTOR_KEYS = {"ddpg": ("actor.mu.",), "td3": ("actor.mu.",), "sac": ("actor.latent_pi.", "actor.mu.")}
"""Per algorithm, the state dict's prefixes of the deterministic actor's layers, in order (``NumpyActor.from_model``'s
layout: DDPG and TD3 ``actor.mu`` = Linear, ReLU, ..., Linear, Tanh; SAC the latent layers, then the mean head)."""


class UnreadableModel(Exception):
    """The zip is not in the layout this reader knows: load it through SB3 instead."""


@dataclass(frozen=True)
class SavedActor:
    actor: NumpyActor
    algorithm_name: str
    observation_shape: tuple[int, ...]
    action_shape: tuple[int, ...]
    bc_alpha: float | None = None
    """The TD3+BC weight it trained with (``train.bc_alpha``, recorded in the zip only where set); None: none."""


class _Storage:
    """A float32 storage's place in the archive (pickle's persistent id), read when a tensor is rebuilt from it."""

    def __init__(self, values: np.ndarray) -> None:
        self.values = values


class _FloatStorageType:
    """Stands for ``torch.FloatStorage`` in the persistent id."""


def _rebuild_tensor(storage: _Storage, offset: int, size: tuple[int, ...], stride: tuple[int, ...],
                    requires_grad: bool = False, backward_hooks: Any = None, metadata: Any = None) -> np.ndarray:
    expected = []
    step = 1
    for extent in reversed(size):
        expected.append(step)
        step *= extent
    if tuple(stride) != tuple(reversed(expected)) and int(np.prod(size)) > 1:
        raise UnreadableModel("a non-contiguous tensor")
    count = int(np.prod(size))
    if offset < 0 or offset + count > storage.values.size:
        raise UnreadableModel("a tensor past its storage")
    return storage.values[offset:offset + count].reshape(size).copy()


class _StateDictUnpickler(pickle.Unpickler):
    """Unpickles a float32 CPU state dict and nothing else."""

    ALLOWED = {("collections", "OrderedDict"): collections.OrderedDict,
               ("torch._utils", "_rebuild_tensor_v2"): _rebuild_tensor,
               ("torch", "FloatStorage"): _FloatStorageType}

    def __init__(self, data: bytes, archive: zipfile.ZipFile, prefix: str) -> None:
        super().__init__(io.BytesIO(data))
        self.archive = archive
        self.prefix = prefix

    def find_class(self, module: str, name: str) -> Any:
        try:
            return self.ALLOWED[(module, name)]
        except KeyError:
            raise UnreadableModel(f"{module}.{name} in the state dict") from None

    def persistent_load(self, pid: Any) -> _Storage:
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage" and pid[1] is _FloatStorageType
                and pid[3] == "cpu"):
            raise UnreadableModel(f"storage {pid!r}")
        raw = self.archive.read(f"{self.prefix}data/{pid[2]}")
        values = np.frombuffer(raw, dtype="<f4")
        if values.size != pid[4]:
            raise UnreadableModel("a storage of another size than its record")
        return _Storage(values)


def state_dict(policy_pth: bytes) -> dict[str, np.ndarray]:
    """A float32 CPU state dict saved by ``torch.save`` (its zip serialisation), as numpy arrays."""
    try:
        archive = zipfile.ZipFile(io.BytesIO(policy_pth))
    except zipfile.BadZipFile as error:
        raise UnreadableModel(f"policy.pth is not torch's zip serialisation: {error}") from None
    with archive:
        pickles = [name for name in archive.namelist() if name.endswith("/data.pkl") and name.count("/") == 1]
        if len(pickles) != 1:
            raise UnreadableModel("not torch's zip serialisation")
        prefix = pickles[0][: -len("data.pkl")]
        names = set(archive.namelist())
        if f"{prefix}byteorder" in names and archive.read(f"{prefix}byteorder") != b"little":
            raise UnreadableModel("a big-endian archive")
        loaded = _StateDictUnpickler(archive.read(pickles[0]), archive, prefix).load()
    if not isinstance(loaded, dict) or not all(isinstance(v, np.ndarray) for v in loaded.values()):
        raise UnreadableModel("not a state dict of tensors")
    return dict(loaded)


def _space(entry: Any) -> Any:
    from gymnasium import spaces

    try:
        space = pickle.loads(base64.b64decode(entry[":serialized:"].encode()))
    except Exception as error:  # noqa: BLE001 - any failure: the caller's SB3 load reports it
        raise UnreadableModel(f"a space that does not unpickle: {error}") from None
    if not isinstance(space, spaces.Box):
        raise UnreadableModel("a space that is not a Box")
    return space


def _layers(weights: dict[str, np.ndarray], prefixes: tuple[str, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
    layers = []
    for prefix in prefixes:
        indices = {key[len(prefix):-len(".weight")] for key in weights
                   if key.startswith(prefix) and key.endswith(".weight")}
        if not all(index.isdigit() for index in indices):
            raise UnreadableModel(f"layers under {prefix} that are not a Sequential's")
        for index in sorted(indices, key=int):
            name = f"{prefix}{index}."
            try:
                layers.append((weights[f"{name}weight"], weights[f"{name}bias"]))
            except KeyError:
                raise UnreadableModel(f"{name}bias missing") from None
    return layers


def read_actor(path: Path | str) -> SavedActor:
    """The deterministic actor of a DDPG, TD3 or SAC ``model.zip`` the study saved (``UnreadableModel`` otherwise)."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
            policy_pth = archive.read("policy.pth")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as error:
        raise UnreadableModel(str(error)) from None
    name = data.get("algorithm_name") if isinstance(data, dict) else None
    if name not in ACTOR_KEYS:
        raise UnreadableModel("no algorithm_name the study knows")
    observation_space = _space(data.get("observation_space") or {})
    action_space = _space(data.get("action_space") or {})
    prefixes = ACTOR_KEYS[name]
    if name == "sac":  # SAC's mean head is one Linear (actor.mu.weight), not a Sequential
        weights = state_dict(policy_pth)
        layers = _layers(weights, prefixes[:1])
        if "actor.mu.weight" not in weights or "actor.mu.bias" not in weights:
            raise UnreadableModel("SAC's mean head missing")
        layers.append((weights["actor.mu.weight"], weights["actor.mu.bias"]))
    else:
        layers = _layers(state_dict(policy_pth), prefixes)
    if not layers:
        raise UnreadableModel("no actor layers")
    bc_alpha = data.get("bc_alpha")
    return SavedActor(NumpyActor(layers, action_space.low, action_space.high), name,
                      tuple(observation_space.shape), tuple(action_space.shape),
                      float(bc_alpha) if isinstance(bc_alpha, (int, float)) else None)
