"""``study repro --backend ray`` on local Ray clusters: same bytes as local, faults, Ctrl-C, tokens, a DVC remote.

Marked ``ray`` (``pytest -m ray`` selects them, ``-m "not ray"`` leaves them out); CI installs
the ``ray`` extra and runs them. Each test builds a small study repository in a temporary
directory (the smoke profile, a reduced matrix, ``dvc init --no-scm``) and runs ``study repro``
in it as a separate process, the way a user does.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from study.repro import plan

TOKEN = secrets.token_hex(32)
# Ray reads its authentication settings when it is imported: the clusters this module starts in-process
# (ray.cluster_utils) must see them first. Every process these tests start gets the same two variables.
os.environ["RAY_AUTH_MODE"] = "token"
os.environ["RAY_AUTH_TOKEN"] = TOKEN
ray = pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e \".[ray]\")")
pytestmark = pytest.mark.ray

ROOT = Path(__file__).resolve().parents[3]
TARGETS = ["evaluate@final-control-0", "evaluate_moving@final-direct-0", "bangbang@random"]
"""Two train-and-evaluate chains (zero and random target velocity) and a baseline stage."""
MATRIX = {"variants": ["final"], "approaches": ["control", "direct"], "seeds": [0],
          "moving_stages": {"final-direct-0": {"variant": "final", "approach": "direct", "seed": 0}},
          "residual_stages": {}}
OBJECT_STORE_BYTES = 100 * 1024**2


def study_repo(path: Path, train_steps: int | None = None) -> Path:
    """A copy of the study at ``path``: smoke profile, reduced matrix, its own DVC (no git)."""
    path.mkdir(parents=True)
    for package in ("sim", "rewards", "study"):
        shutil.copytree(ROOT / package, path / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "dvc.yaml", path / "dvc.yaml")
    shutil.copytree(ROOT / "results" / "bench", path / "results" / "bench")  # the tables stage's dep
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["profile"] = "smoke"
    params["matrix"] = MATRIX
    if train_steps:
        params["profiles"]["smoke"]["train"]["total_timesteps"] = train_steps
        params["profiles"]["smoke"]["moving"]["train"]["total_timesteps"] = train_steps
    (path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=path, check=True, env=_env())
    return path


def _env(**extra: str) -> dict[str, str]:
    path = str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")  # `study` for dvc repro
    return {**os.environ, "DVC_NO_ANALYTICS": "1", "PATH": path, **extra}


def study_repro(repo: Path, *args: str, env: dict | None = None, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "study", "repro", *args], cwd=repo, env=env or _env(), **popen)


def locked(repo: Path) -> dict:
    lock = repo / "dvc.lock"
    return yaml.safe_load(lock.read_text())["stages"] if lock.exists() else {}


def stage_processes(under: Path) -> list[int]:
    """Processes whose working directory lies under ``under`` (a stage's copy, a study driver)."""
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if Path(os.readlink(proc / "cwd")).is_relative_to(under):
                    found.append(int(proc.name))
            except OSError:
                continue
    return found


def wait_for(condition, timeout_s: float, what: str) -> None:
    deadline = time.time() + timeout_s
    while not condition():
        if time.time() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.2)


def copies(workdir: Path, node: str = "*") -> list[Path]:
    return [path for path in workdir.glob(f"{node}/*") if path.is_dir()]


@pytest.fixture(scope="module")
def both_backends(tmp_path_factory):
    """The same targets reproduced once with each backend, one after the other."""
    base = tmp_path_factory.mktemp("backends")
    repos = {}
    for backend in ("local", "ray"):
        repo = study_repo(base / backend)
        driver = study_repro(repo, "--backend", backend, "--jobs", "2", *TARGETS,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        output, _ = driver.communicate(timeout=600)
        assert driver.returncode == 0, output
        repos[backend] = repo
    return repos


def test_ray_records_the_hashes_local_records_and_leaves_dvc_status_clean(both_backends):
    local, on_ray = (locked(both_backends[name]) for name in ("local", "ray"))
    expected = set(plan.closure(plan.load_stages(both_backends["ray"]), TARGETS))
    assert set(on_ray) == expected == set(local)
    for name in expected:
        assert on_ray[name]["outs"] == local[name]["outs"], name
        assert on_ray[name]["deps"] == local[name]["deps"], name
        assert on_ray[name].get("params") == local[name].get("params"), name
    assert plan.stale(both_backends["ray"], sorted(expected)) == set()
    log = (both_backends["ray"] / "results" / "logs" / "train_final-control-0.log").read_text()
    assert "# backend: ray" in log and "# node: " in log and "# versions: " in log


def test_a_second_ray_run_finds_everything_up_to_date(both_backends):
    again = study_repro(both_backends["ray"], "--backend", "ray", *TARGETS, stdout=subprocess.PIPE, text=True)
    output, _ = again.communicate(timeout=120)
    assert again.returncode == 0 and "up to date" in output


def test_a_team_shares_the_results_through_a_dvc_remote(both_backends, tmp_path):
    producer = both_backends["ray"]
    remote = tmp_path / "team-remote"
    dvc = [sys.executable, "-m", "dvc"]
    subprocess.run([*dvc, "remote", "add", "-d", "team", str(remote)], cwd=producer, check=True, env=_env())
    subprocess.run([*dvc, "push", "-q"], cwd=producer, check=True, env=_env())
    consumer = study_repo(tmp_path / "consumer")
    shutil.copy(producer / "dvc.lock", consumer / "dvc.lock")
    shutil.copy(producer / ".dvc" / "config", consumer / ".dvc" / "config")
    subprocess.run([*dvc, "pull", "-q", "--with-deps", *TARGETS], cwd=consumer, check=True, env=_env())
    model = "results/runs/final-control-zero-0/model.zip"
    assert (consumer / model).read_bytes() == (producer / model).read_bytes()
    assert plan.stale(consumer, sorted(locked(producer))) == set()


def test_a_failing_stage_stops_its_chain_with_its_log_and_the_other_chain_finishes(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "make.py").write_text(
        "import pathlib, sys\n"
        "if sys.argv[1] == 'fail':\n    print('boom: this stage fails on purpose'); sys.exit(3)\n"
        "pathlib.Path(sys.argv[2]).write_text(sys.argv[1])\n")
    stages = {
        "broken": {"cmd": "python make.py fail broken.txt", "deps": ["make.py"], "outs": ["broken.txt"]},
        "after_broken": {"cmd": "python make.py after after_broken.txt", "deps": ["make.py", "broken.txt"],
                         "outs": ["after_broken.txt"]},
        "fine": {"cmd": "python make.py fine fine.txt", "deps": ["make.py"], "outs": ["fine.txt"]},
        "after_fine": {"cmd": "python make.py after after_fine.txt", "deps": ["make.py", "fine.txt"],
                       "outs": ["after_fine.txt"]},
    }
    (repo / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=repo, check=True, env=_env())
    driver = study_repro(repo, "--backend", "ray", "--jobs", "2", stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True)
    output, _ = driver.communicate(timeout=300)
    assert driver.returncode == 1, output
    assert "FAILED broken" in output and "results/logs/broken.log" in output
    log = (repo / "results" / "logs" / "broken.log").read_text()
    assert "boom: this stage fails on purpose" in log and "# exit: 3" in log
    assert set(locked(repo)) == {"fine", "after_fine"}
    assert (repo / "after_fine.txt").read_text() == "after" and not (repo / "after_broken.txt").exists()
    assert plan.stale(repo, ["fine", "after_fine"]) == set()


def test_ctrl_c_cancels_running_stages_leaves_no_process_and_records_only_finished_ones(tmp_path):
    repo = study_repo(tmp_path / "repo", train_steps=100000)  # minutes: the signal lands mid-training
    workdir = tmp_path / "work"
    driver = study_repro(repo, "--backend", "ray", "--jobs", "2", *TARGETS, env=_env(STUDY_RAY_WORKDIR=str(workdir)),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wait_for(lambda: len(copies(workdir)) >= 2, 120, "two stages' copies")
    # both stages' commands started (a process at work in each copy): the signal lands mid-training
    wait_for(lambda: sum(1 for copy in copies(workdir) if stage_processes(copy)) >= 2, 120, "two stages running")
    driver.send_signal(signal.SIGINT)
    output, _ = driver.communicate(timeout=120)
    assert driver.returncode == 130, output
    assert "interrupted" in output
    wait_for(lambda: not stage_processes(workdir) and not stage_processes(repo), 30, "the stages' processes to end")
    recorded = locked(repo)
    assert "train@final-control-0" not in recorded and "train_moving@final-direct-0" not in recorded
    assert plan.stale(repo, sorted(recorded)) == set()  # whatever finished is recorded whole


def test_a_node_removed_mid_stage_is_retried_and_the_study_completes_with_a_true_lock(tmp_path, monkeypatch):
    from ray.cluster_utils import Cluster

    workdir = tmp_path / "work"
    monkeypatch.setenv("STUDY_RAY_WORKDIR", str(workdir))  # the nodes and their workers inherit it
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "object_store_memory": OBJECT_STORE_BYTES})
    try:
        doomed = cluster.add_node(num_cpus=1, object_store_memory=OBJECT_STORE_BYTES)
        repo = study_repo(tmp_path / "repo", train_steps=3000)
        targets = ["evaluate@final-control-0", "evaluate@final-direct-0"]
        driver = study_repro(repo, "--backend", "ray", "--address", cluster.address, *targets, env=dict(os.environ),
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wait_for(lambda: copies(workdir, doomed.node_id), 120, "a stage on the second node")
        cluster.remove_node(doomed, allow_graceful=False)
        victim = copies(workdir, doomed.node_id)[0].name.rsplit("-", 1)[0]  # e.g. train_final-direct-0
        output, _ = driver.communicate(timeout=600)
        assert driver.returncode == 0, output
        expected = set(plan.closure(plan.load_stages(repo), targets))
        assert set(locked(repo)) == expected
        assert plan.stale(repo, sorted(expected)) == set()
        assert not stage_processes(workdir)
        retried = (repo / "results" / "logs" / f"{victim}.log").read_text()
        assert f"# node: {cluster.head_node.node_id}" in retried  # it ran again, on the node that was left
        stage = victim.replace("_", "@", 1) if victim.startswith("train_") else victim
        before = locked(repo)[stage]["outs"]
        subprocess.run([sys.executable, "-m", "dvc", "repro", "-q", "-f", "-s", "--no-run-cache", stage], cwd=repo,
                       check=True, env=_env())
        assert locked(repo)[stage]["outs"] == before  # the retried stage's bytes are those of a local run
    finally:
        cluster.shutdown()


def test_a_client_without_the_clusters_token_is_refused(tmp_path):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "object_store_memory": OBJECT_STORE_BYTES})
    try:
        home = tmp_path / "home"  # no ~/.ray/auth_token there
        home.mkdir()
        quick = {"RAY_gcs_server_port_wait_time_s": "2"}  # give up after 2 tries instead of 20
        # A client with authentication off sends no token at all: the cluster, not the client, must refuse it.
        no_token = {key: value for key, value in os.environ.items() if key not in ("RAY_AUTH_TOKEN", "RAY_AUTH_MODE")}
        connect = f"import ray; ray.init(address={cluster.address!r}); print('connected')"
        refused = subprocess.run([sys.executable, "-c", connect], check=False, env={**no_token, **quick, "HOME": str(home)},
                                 capture_output=True, text=True, timeout=120)
        assert refused.returncode != 0 and "connected" not in refused.stdout
        assert "Authentication token is missing or incorrect" in refused.stderr
        admitted = subprocess.run([sys.executable, "-c", connect], check=False, env=dict(os.environ),
                                  capture_output=True, text=True, timeout=120)
        assert admitted.returncode == 0 and "connected" in admitted.stdout, admitted.stderr
        repo = tmp_path / "repo"
        repo.mkdir()
        (repo / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"one": {"cmd": "python -c pass", "outs": []}}}))
        wrong = {**os.environ, **quick, "RAY_AUTH_TOKEN": secrets.token_hex(32)}
        subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=repo, check=True, env=wrong)
        driver = study_repro(repo, "--backend", "ray", "--address", cluster.address, env=wrong,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        output, _ = driver.communicate(timeout=120)
        assert driver.returncode == 2 and "token" in output, output
    finally:
        cluster.shutdown()


def test_the_driver_refuses_to_switch_token_authentication_off(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"one": {"cmd": "python -c pass", "outs": []}}}))
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=repo, check=True, env=_env())
    driver = study_repro(repo, "--backend", "ray", env=_env(RAY_AUTH_MODE="disabled"), stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    output, _ = driver.communicate(timeout=120)
    assert driver.returncode == 2 and "RAY_AUTH_MODE=disabled" in output and not (repo / "dvc.lock").exists()
