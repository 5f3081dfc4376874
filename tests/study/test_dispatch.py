"""study.dispatch pins torch's and MKL's CPU code path: the same bytes whatever the outer environment picks."""

import json
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from study import dispatch

ROOT = Path(__file__).resolve().parents[2]

OUTER = {
    # unpinned, these pick other kernels than the host would (ATen without vector kernels, MKL's SSE4.2
    # branch), and each trained other bytes than the host default (results/bench/dispatch.json)
    "host": {},
    "narrow": {"ATEN_CPU_CAPABILITY": "default", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2", "MKL_CBWR": "AUTO",
               "OPENBLAS_CORETYPE": "Prescott", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
}

# A short DDPG on the study's environment (the smoke profile's): 100 gradient steps of a 64-64 network.
TRAIN = """
import hashlib, json, sys
from study import dispatch
import torch
if sys.argv[1] == "pinned":
    dispatch.check_torch()
    dispatch.check_numpy()
from stable_baselines3 import DDPG
from study.config import load
from study.learn.numpy_update import with_numpy_update
from study.learn.train import quiet_logger, seed_everything
from study.stage import Stage, make_env
config = load(sys.argv[2], "smoke")
found = {"capability": torch.backends.cpu.get_cpu_capability(), "openblas": dispatch.openblas_core()}
for update, cls in (("sb3", DDPG), ("numpy", with_numpy_update(DDPG))):
    seed_everything(0, 1)
    env = make_env(config, Stage("final", "direct", "zero", 0))
    model = cls("MlpPolicy", env, learning_starts=50, batch_size=64, buffer_size=1000, train_freq=(1, "step"),
                policy_kwargs={"net_arch": [64, 64]}, seed=0, device="cpu", verbose=0)
    model.set_logger(quiet_logger())  # SB3's default logger leaves an empty SB3-<date> folder in /tmp
    model.learn(total_timesteps=150)
    digest = hashlib.md5()
    for key, tensor in model.policy.state_dict().items():
        digest.update(key.encode())
        digest.update(tensor.contiguous().numpy().tobytes())
    found[update] = {"md5": digest.hexdigest(), "updates": model._n_updates}
print(json.dumps(found))
"""


def _clean(env):
    return {name: value for name, value in env.items()
            if name not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "DNNL_MAX_CPU_ISA",
                            "OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")}


def _train(outer, pinned):
    env = _clean(os.environ) | outer
    if pinned:
        env = dispatch.environ(env)
    completed = subprocess.run([sys.executable, "-c", TRAIN, "pinned" if pinned else "free", str(ROOT / "params.yaml")],
                               env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr[-3000:]
    return json.loads(completed.stdout.strip().splitlines()[-1])


def test_the_environment_helper_imposes_the_pinned_values_over_conflicting_outer_ones():
    outer = {"ATEN_CPU_CAPABILITY": "avx512", "MKL_CBWR": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2",
             "OPENBLAS_CORETYPE": "SkylakeX", "HOME": "/x"}
    env = dispatch.environ(outer)
    assert env == outer | dispatch.PINNED
    assert outer["ATEN_CPU_CAPABILITY"] == "avx512"  # a copy: the outer mapping is left alone
    assert dispatch.PINNED == {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "COMPATIBLE", "OPENBLAS_CORETYPE": "Haswell",
                               "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
    assert set(dispatch.READ_BY) == set(dispatch.PINNED)
    assert dispatch.environ()["MKL_CBWR"] == "COMPATIBLE"


def _fake_torch(capability):
    return types.SimpleNamespace(backends=types.SimpleNamespace(cpu=types.SimpleNamespace(
        get_cpu_capability=lambda: capability)))


def test_impose_sets_the_environment_before_torch_and_numpy_load(monkeypatch):
    monkeypatch.delitem(sys.modules, "torch", raising=False)
    monkeypatch.delitem(sys.modules, "numpy", raising=False)  # restored after the test
    for name in dispatch.PINNED:
        monkeypatch.setenv(name, "default")
    dispatch.impose()
    assert {name: os.environ[name] for name in dispatch.PINNED} == dispatch.PINNED


def test_impose_refuses_once_numpy_has_loaded_without_the_openblas_pin(monkeypatch):
    monkeypatch.delitem(sys.modules, "torch", raising=False)
    monkeypatch.setitem(sys.modules, "numpy", sys.modules.get("numpy") or types.ModuleType("numpy"))
    monkeypatch.setenv("OPENBLAS_CORETYPE", "SkylakeX")
    with pytest.raises(dispatch.DispatchError, match="numpy was imported before.*OPENBLAS_CORETYPE='SkylakeX'"):
        dispatch.impose()
    assert os.environ["OPENBLAS_CORETYPE"] == "SkylakeX"  # nothing half-imposed


def test_impose_refuses_once_torch_has_loaded_without_the_pin(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", _fake_torch("AVX512"))
    monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    with pytest.raises(dispatch.DispatchError, match="torch was imported before the CPU code path was pinned.*ATEN_CPU"):
        dispatch.impose()
    assert "ATEN_CPU_CAPABILITY" not in os.environ  # nothing half-imposed


def test_impose_refuses_a_loaded_torch_on_another_capability_and_accepts_the_pinned_one(monkeypatch):
    for name, value in dispatch.PINNED.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setitem(sys.modules, "torch", _fake_torch("DEFAULT"))  # a host without AVX2 falls back
    with pytest.raises(dispatch.DispatchError, match="DEFAULT CPU kernels, not the pinned AVX2.*lacks AVX2"):
        dispatch.impose()
    monkeypatch.setitem(sys.modules, "torch", _fake_torch("AVX2"))
    dispatch.impose()


def test_versions_name_the_packages_the_pin_and_the_capability(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", _fake_torch("AVX2"))
    for name, value in dispatch.PINNED.items():
        monkeypatch.setenv(name, value)
    found = dispatch.versions()
    assert set(found) == {"python", "torch", "numpy", "stable-baselines3", "gymnasium", "pymunk", "dispatch",
                          "cpu_capability"}
    assert found["torch"].startswith("2.") and found["stable-baselines3"] and found["pymunk"]
    assert found["dispatch"] == dispatch.PINNED and found["cpu_capability"] == "AVX2"
    monkeypatch.delitem(sys.modules, "torch")
    assert dispatch.versions()["cpu_capability"] is None


def test_pinned_training_gives_the_same_bytes_under_outer_settings_that_unpinned_train_others():
    pinned = {name: _train(outer, pinned=True) for name, outer in OUTER.items()}
    for run in pinned.values():
        assert run["capability"] == dispatch.CAPABILITY and run["openblas"] == "Haswell"
        assert run["sb3"]["updates"] >= 90 and run["numpy"]["updates"] == run["sb3"]["updates"]
    for update in ("sb3", "numpy"):  # SB3's torch update and study/learn/numpy_update.py's
        assert pinned["host"][update]["md5"] == pinned["narrow"][update]["md5"], update
    assert pinned["host"]["sb3"]["md5"] != pinned["host"]["numpy"]["md5"]  # equal to float32 rounding, not bytes
    free = {name: _train(outer, pinned=False) for name, outer in OUTER.items()}
    assert free["narrow"]["capability"] == "DEFAULT" and free["narrow"]["openblas"] != "Haswell"
    for update in ("sb3", "numpy"):
        assert free["host"][update]["md5"] != free["narrow"][update]["md5"], (
            f"unpinned, the outer settings should pick other kernels ({update})")


def test_check_numpy_refuses_openblas_on_other_kernels(monkeypatch):
    monkeypatch.setattr(dispatch, "openblas_core", lambda: "SkylakeX")
    with pytest.raises(dispatch.DispatchError, match="OpenBLAS runs its SkylakeX kernels, not the pinned Haswell"):
        dispatch.check_numpy()
    monkeypatch.setattr(dispatch, "openblas_core", lambda: "Haswell")
    dispatch.check_numpy()


def test_this_process_runs_the_pinned_openblas_and_its_thread_count_can_be_set():
    import numpy  # noqa: F401 - loads OpenBLAS

    assert dispatch.openblas_core() == "Haswell"  # tests/conftest.py imposes the pin
    library = dispatch._openblas()
    before = library.scipy_openblas_get_num_threads64_()
    try:
        dispatch.set_openblas_threads(1)
        assert library.scipy_openblas_get_num_threads64_() == 1
    finally:
        dispatch.set_openblas_threads(before)
