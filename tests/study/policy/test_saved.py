"""study.policy.saved: a model.zip's actor read without torch equals the actor of the model SB3 loads, bit for bit."""

import dataclasses
import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from study.config import load
from study.learn.train import build_model
from study.policy.actor import NumpyActor
from study.policy.algorithms import ALGORITHMS, load_model
from study.policy.saved import UnreadableModel, read_actor, state_dict
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module", params=sorted(ALGORITHMS))
def saved(request, tmp_path_factory):
    config = load(ROOT / "params.yaml", "smoke")
    update = "sb3" if request.param == "sac" else config.train.gradient_update
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, algorithm=request.param,
                                                                   gradient_update=update))
    approach = "residual" if request.param == "ddpg" else "direct"  # an observation of another length too
    model = build_model(config, make_env(config, Stage("final", approach, "zero", 0)), seed=3)
    model.learn(300)
    path = tmp_path_factory.mktemp(request.param) / "model.zip"
    model.save(path)
    return request.param, path


def test_the_actor_read_without_torch_is_the_loaded_models_bit_for_bit(saved):
    name, path = saved
    read = read_actor(path)
    model = load_model(path)
    reference = NumpyActor.from_model(model)
    assert read.algorithm_name == name == model.algorithm_name
    assert read.observation_shape == model.observation_space.shape
    assert read.action_shape == model.action_space.shape
    assert len(read.actor.layers) == len(reference.layers) >= 2
    for (weight, bias), (weight_ref, bias_ref) in zip(read.actor.layers, reference.layers):
        assert weight.dtype == weight_ref.dtype == np.float32
        assert weight.tobytes() == weight_ref.tobytes() and bias.tobytes() == bias_ref.tobytes()
    assert read.actor.low.tobytes() == reference.low.tobytes()
    assert read.actor.high.tobytes() == reference.high.tobytes()
    batch = np.random.default_rng(0).uniform(-1, 1, (8, *read.observation_shape)).astype(np.float32)
    assert read.actor(batch).tobytes() == reference(batch).tobytes()


def test_reading_imports_neither_torch_nor_sb3(saved):
    _, path = saved
    code = ("import sys; from study.policy.saved import read_actor; read_actor(sys.argv[1]); "
            "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    assert out.stdout.strip() == "[]"


def rewritten(path: Path, tmp_path: Path, entry: str, change) -> Path:
    """A copy of the zip with one entry's bytes changed."""
    out = tmp_path / "changed.zip"
    with zipfile.ZipFile(path) as source, zipfile.ZipFile(out, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            target.writestr(item, change(data) if item.filename == entry else data)
    return out


def without_algorithm_name(data: bytes) -> bytes:
    record = json.loads(data)
    del record["algorithm_name"]
    return json.dumps(record).encode()


def with_double_storage(policy_pth: bytes) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(policy_pth)) as source, zipfile.ZipFile(buffer, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename.endswith("/data.pkl"):
                data = data.replace(b"FloatStorage", b"DoubleStorag")  # same length: the pickle stays well formed
            target.writestr(item, data)
    return buffer.getvalue()


@pytest.mark.parametrize("entry, change, reason", [
    ("data", without_algorithm_name, "algorithm_name"),
    ("policy.pth", with_double_storage, "DoubleStorag"),
    ("policy.pth", lambda data: b"not a zip", "zip"),
])
def test_what_it_does_not_know_it_refuses_for_sb3_to_load(saved, tmp_path, entry, change, reason):
    _, path = saved
    changed = rewritten(path, tmp_path, entry, change)
    with pytest.raises(UnreadableModel, match=reason):
        read_actor(changed)


def test_a_missing_or_damaged_file_is_unreadable_not_a_crash(tmp_path):
    with pytest.raises(UnreadableModel):
        read_actor(tmp_path / "absent.zip")
    (tmp_path / "junk.zip").write_bytes(b"PK\x03\x04 junk")
    with pytest.raises(UnreadableModel):
        read_actor(tmp_path / "junk.zip")


def test_the_state_dict_equals_torchs_load(saved):
    import torch

    _, path = saved
    with zipfile.ZipFile(path) as archive:
        raw = archive.read("policy.pth")
    ours = state_dict(raw)
    theirs = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    assert list(ours) == list(theirs)
    for key, tensor in theirs.items():
        assert ours[key].shape == tuple(tensor.shape)
        assert ours[key].tobytes() == tensor.numpy().tobytes()


def test_a_model_trained_with_td3_bc_s_loss_is_labelled_so_by_either_reader(tmp_path):
    from study.scoring.learned import model_policy

    config = load(ROOT / "params.yaml", "smoke")
    stage = Stage("final", "control", "zero", 0)
    labels = {}
    for bc_alpha in (None, 2.5):
        arm = dataclasses.replace(config, train=dataclasses.replace(config.train, bc_alpha=bc_alpha))
        model = build_model(arm, make_env(arm, stage), seed=3)
        model.learn(300)
        path = tmp_path / f"model-{bc_alpha}.zip"
        model.save(path)
        assert read_actor(path).bc_alpha == bc_alpha
        labels[bc_alpha] = model_policy(path)[1]
    assert labels == {None: "ddpg", 2.5: "ddpg+bc"}
    from study.report.tables import DISPLAY_NAMES

    assert DISPLAY_NAMES["ddpg+bc"] == "DDPG+BC"
