"""study repro: the chains it builds and how it calls DVC."""

import itertools
import os
import subprocess
import sys

from study import repro
from study.repro import local


def _plans(upstream: dict[str, tuple[str, ...]]) -> dict:
    from study.repro.plan import StagePlan

    return {name: StagePlan(name, f"study {name}", (), (), ups) for name, ups in upstream.items()}


def test_chains_pair_each_training_with_its_evaluation_moving_ones_first_then_the_stand_alone_stages():
    plans = _plans({"train@a-control-0": (), "evaluate@a-control-0": ("train@a-control-0",),
                    "baseline": (), "train@a-direct-0": (), "evaluate@a-direct-0": ("train@a-direct-0",),
                    "train_moving@b-direct-0": (), "evaluate_moving@b-direct-0": ("train_moving@b-direct-0",),
                    "train_moving@c-control-0": (), "bestknown": (),
                    "tables": ("baseline", "bestknown", "evaluate@a-control-0", "evaluate@a-direct-0")})
    assert local.chains(plans) == [
        ["train_moving@b-direct-0", "evaluate_moving@b-direct-0"], ["train_moving@c-control-0"],
        ["train@a-control-0", "evaluate@a-control-0"], ["train@a-direct-0", "evaluate@a-direct-0"],
        ["baseline"], ["bestknown"],
    ]  # tables needs the others: the final plain dvc repro runs it


def test_the_chains_of_the_real_study_cover_every_stage_but_the_tables_and_plots_once():
    from study.repro import plan

    plans = plan.load_stages()
    work = local.chains(plans)
    covered = [name for chain in work for name in chain]
    assert len(covered) == len(set(covered))
    assert set(plans) - set(covered) == {"tables", "plots"}
    groups = [chain[0].partition("@")[0] for chain in work]
    assert groups == sorted(groups, key=["train_moving", "train_residual", "train", "baseline", "bangbang", "bestknown"].index)


class _EndedStage:
    """What subprocess.Popen returns for a fake stage call: a process that has already exited with ``returncode``."""

    def __init__(self, argv, returncode):
        self.args, self.pid, self.returncode = argv, -1, returncode

    def wait(self, timeout=None):
        return self.returncode

    def poll(self):
        return self.returncode


def test_every_dvc_call_waits_for_the_repository_lock_and_a_chain_stops_at_its_first_failure(
    tmp_path, monkeypatch
):
    calls = []

    def fake_popen(argv, **kwargs):
        calls.append(argv)
        return _EndedStage(argv, 1 if len(calls) == 1 else 0)

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(subprocess, "Popen", fake_popen)
    chain, code = local.run_chain(["train@a-control-0", "evaluate@a-control-0"], {})
    assert (chain, code) == (["train@a-control-0", "evaluate@a-control-0"], 1)
    assert len(calls) == 1  # the evaluation does not run on a failed training
    argv = calls[0]
    assert argv.index("--wait-for-lock") < argv.index("repro") and argv[-2:] == ["-s", "train@a-control-0"]
    assert (tmp_path / "results" / "logs" / "train_a-control-0.log").exists()


def _fake_study(monkeypatch, tmp_path, failing=()):
    """study repro's local backend on a fake DVC: two chains and a stand-alone stage, each call taking 'seconds' of a
    fake clock; a stage in ``failing`` exits 1."""
    from study.repro import plan

    work = {"train@a-control-0": (), "evaluate@a-control-0": ("train@a-control-0",), "baseline": (),
            "train_moving@b-direct-0": (), "evaluate_moving@b-direct-0": ("train_moving@b-direct-0",),
            "tables": ("baseline", "evaluate@a-control-0", "evaluate_moving@b-direct-0")}
    clock = itertools.count(0, 5)  # next() on it is one C call: safe from the pool's threads
    monkeypatch.setattr(local.time, "monotonic", lambda: float(next(clock)))
    monkeypatch.setattr(plan, "load_stages", lambda: _plans(work))
    monkeypatch.setattr(plan, "closure", lambda plans, targets: plans)
    monkeypatch.setattr(subprocess, "Popen", lambda argv, **kwargs: _EndedStage(argv, 1 if argv[-1] in failing else 0))
    monkeypatch.chdir(tmp_path)


def test_a_local_run_records_every_stage_s_seconds_and_the_chains_in_queue_order(tmp_path, monkeypatch):
    import json

    _fake_study(monkeypatch, tmp_path)
    assert local.run([], jobs=1) == 0
    summary = json.loads((tmp_path / local.SUMMARY).read_text())
    assert summary["backend"] == "local" and summary["jobs"] == 1 and summary["failed"] == []
    assert summary["chains"] == [["train_moving@b-direct-0", "evaluate_moving@b-direct-0"],
                                 ["train@a-control-0", "evaluate@a-control-0"], ["baseline"]]
    assert set(summary["timings"]) == {"train_moving@b-direct-0", "evaluate_moving@b-direct-0", "train@a-control-0",
                                       "evaluate@a-control-0", "baseline", local.FINAL_REPRO}
    assert all(t["command_s"] == 5.0 for t in summary["timings"].values())  # one tick of the fake clock each
    # one job: the stages ran one after another, so the run's wall time covers every stage's (the final repro aside)
    assert summary["wall_s"] >= sum(t["command_s"] for s, t in summary["timings"].items() if s != local.FINAL_REPRO)
    assert summary["wall_s"] % 5.0 == 0.0
    assert [p.name for p in (tmp_path / local.LOGS).iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_a_failed_chain_is_recorded_and_the_summary_still_written(tmp_path, monkeypatch):
    import json

    _fake_study(monkeypatch, tmp_path, failing={"train@a-control-0"})
    assert local.run([], jobs=2) == 1
    summary = json.loads((tmp_path / local.SUMMARY).read_text())
    assert summary["failed"] == ["train@a-control-0"]
    assert "evaluate@a-control-0" not in summary["timings"] and local.FINAL_REPRO not in summary["timings"]


def test_a_local_run_names_the_stages_that_resumed_from_a_checkpoint(tmp_path, monkeypatch, capsys):
    import json

    _fake_study(monkeypatch, tmp_path)

    def stage_that_resumes(argv, **kwargs):  # the training of chain a prints what study train prints on a resume
        if argv[-1] == "train@a-control-0":
            kwargs["stdout"].write("Running stage 'train@a-control-0':\n"
                                   "resuming results/runs/a-control-zero-0 from step 60000\n 100% 30,000/30,000\n")
        return _EndedStage(argv, 0)

    monkeypatch.setattr(subprocess, "Popen", stage_that_resumes)
    assert local.run([], jobs=2) == 0
    summary = json.loads((tmp_path / local.SUMMARY).read_text())
    assert summary["resumed"] == {"train@a-control-0": 60000}
    err = capsys.readouterr().err
    assert "1 training stage resumed from a checkpoint: train@a-control-0 (at step 60000)" in err
    assert "not byte-identical" in err and "dvc repro -f -s train@a-control-0" in err


def test_no_resume_removes_the_resume_checkpoints_of_the_trainings_it_runs_and_nothing_else(tmp_path, monkeypatch,
                                                                                          capsys):
    from study.repro import plan
    from study.repro.plan import StagePlan

    run_dir, kept = tmp_path / "results/runs/a-control-zero-0", tmp_path / "results/runs/b-direct-zero-0"
    for directory in (run_dir, kept):
        (directory / "resume" / "0000010000").mkdir(parents=True)
        (directory / "resume" / "latest").write_text("0000010000\n")
    plans = {"train@a-control-0": StagePlan("train@a-control-0", "study train", (),
                                            ("results/runs/a-control-zero-0/model.zip",
                                             "results/runs/a-control-zero-0/evals.csv"), ()),
             "baseline": StagePlan("baseline", "study baseline", (), ("results/runs/baseline/eval.json",), ())}
    monkeypatch.setattr(plan, "load_stages", lambda: plans)
    monkeypatch.setattr(plan, "closure", lambda plans, targets: plans)
    monkeypatch.setattr(subprocess, "Popen", lambda argv, **kwargs: _EndedStage(argv, 0))
    monkeypatch.chdir(tmp_path)
    assert local.run([], jobs=1) == 0
    assert (run_dir / "resume").is_dir()  # by default a killed training resumes
    assert local.run([], jobs=1, resume=False) == 0
    assert not (run_dir / "resume").exists() and (kept / "resume" / "latest").exists()  # only the planned stage's
    assert "--no-resume: removed 1 resume checkpoint (results/runs/a-control-zero-0/resume)" in capsys.readouterr().err


def test_no_resume_removes_the_directory_study_train_resumes_from():
    from study.learn import checkpoint

    assert local.RESUME_DIR == checkpoint.RESUME_DIR


def test_no_resume_is_the_local_backend_s(capsys):
    import pytest

    with pytest.raises(SystemExit) as stopped:
        repro.main(["--backend", "ray", "--no-resume"])
    assert stopped.value.code == 2
    assert "--no-resume is the local backend's" in capsys.readouterr().err


def test_a_run_that_resumed_nothing_says_nothing_of_it(tmp_path, monkeypatch, capsys):
    import json

    _fake_study(monkeypatch, tmp_path)
    assert local.run([], jobs=1) == 0
    assert json.loads((tmp_path / local.SUMMARY).read_text())["resumed"] == {}
    assert "resumed" not in capsys.readouterr().err


def test_the_projection_queues_the_chains_in_order_on_the_first_free_core(tmp_path, capsys):
    import json

    import pytest

    from study.repro import timings

    seconds = {"m@1": 50.0, "e@1": 10.0, "m@2": 40.0, "t@3": 30.0, "t@4": 20.0, "b": 5.0, "dvc repro (what is left)": 3.0}
    summary = {"backend": "local", "jobs": 2, "wall_s": 96.0, "failed": [],
               "chains": [["m@1", "e@1"], ["m@2"], ["t@3"], ["t@4"], ["b"]],
               "timings": {stage: {"command_s": s} for stage, s in seconds.items()}}
    # 1 core: every chain in turn; 2 cores: 60 | 40 + 30 = 70 | then 20 on the first (80), 5 on the second (75)
    assert timings.projected_wall_s(summary, 1) == 158.0
    assert timings.projected_wall_s(summary, 2) == 83.0
    assert timings.projected_wall_s(summary, 8) == 63.0  # the longest chain, then what is left
    (tmp_path / "repro-local.json").write_text(json.dumps(summary))
    assert timings.main([str(tmp_path / "repro-local.json"), "--jobs", "2", "8"]) == 0
    out = capsys.readouterr().out
    assert "7 stages locally, 2 at a time" in out
    assert "2 cores: 83 s (1.4 min) projected from this run's stage times; it ran on 2 in 96 s" in out
    assert "8 cores: 63 s" in out
    with pytest.raises(SystemExit) as exit_info:
        timings.main([str(tmp_path / "repro-local.json"), "--jobs", "0"])
    assert exit_info.value.code == 2 and "--jobs must be at least 1" in capsys.readouterr().err
    del summary["timings"]["t@4"]
    (tmp_path / "unfinished.json").write_text(json.dumps(summary))
    with pytest.raises(SystemExit):
        timings.main([str(tmp_path / "unfinished.json"), "--jobs", "2"])
    assert "no time for 1 stages (t@4...)" in capsys.readouterr().err
    ray_summary = {"wall_s": 1.0, "states": {}, "timings": {"train@a": {"command_s": 1.0, "task_s": 1.1}}}
    (tmp_path / "repro-ray.json").write_text(json.dumps(ray_summary))
    with pytest.raises(SystemExit):
        timings.main([str(tmp_path / "repro-ray.json"), "--jobs", "2"])
    assert "--jobs needs a local run's summary" in capsys.readouterr().err


def test_study_repro_hands_its_arguments_to_study_repro_which_parses_them(monkeypatch):
    from study import cli

    seen = []
    monkeypatch.setattr(repro, "main", lambda argv: seen.append(argv) or 0)
    assert cli.main(["repro", "--jobs", "3"]) == 0
    assert seen == [["--jobs", "3"]]


def test_study_repro_rejects_a_bad_jobs_count_by_name(capsys):
    import pytest

    with pytest.raises(SystemExit) as exit_info:
        repro.build_parser().parse_args(["--jobs", "0"])
    assert exit_info.value.code == 2 and "--jobs" in capsys.readouterr().err


def test_address_needs_the_ray_backend(capsys):
    import pytest

    with pytest.raises(SystemExit) as exit_info:
        repro.main(["--address", "auto"])
    assert exit_info.value.code == 2 and "--address needs --backend ray" in capsys.readouterr().err


def test_an_unknown_stage_is_named_with_the_fix():
    import pytest

    from study.errors import StudyError
    from study.repro import plan

    stages = {"a": plan.StagePlan("a", "true", (), ("a.txt",), ())}
    with pytest.raises(StudyError, match="no stage named b in dvc.yaml; `dvc stage list`"):
        plan.closure(stages, ["b"])


def test_closure_follows_the_dag():
    from study.repro import plan

    def stage(name, *upstream):
        return plan.StagePlan(name, "true", (), (), upstream)

    stages = {s.name: s for s in [stage("t1"), stage("t2"), stage("e1", "t1"), stage("e2", "t2"),
                                   stage("tables", "e1", "e2")]}
    assert list(plan.closure(stages, ["e1"])) == ["t1", "e1"]
    assert list(plan.closure(stages, [])) == list(stages)


def test_a_stage_command_runs_as_argv_and_study_runs_this_interpreter_on_the_copy():
    import sys

    from study.repro import worker

    argv, shell = worker.command("study train --seed 0 --out results/runs/x")
    assert not shell and argv[0] == sys.executable and argv[1] == "-c" and argv[3:] == ["train", "--seed", "0",
                                                                                           "--out", "results/runs/x"]
    assert worker.command("echo a > b.txt") == ("echo a > b.txt", True)


def test_packed_inputs_unpack_to_the_same_digest_and_changed_bytes_change_it(tmp_path):
    from study.repro import worker

    source = tmp_path / "source"
    (source / "pkg").mkdir(parents=True)
    (source / "pkg" / "a.py").write_text("A = 1\n")
    (source / "params.yaml").write_text("x: 1\n")
    paths = ["pkg", "params.yaml"]
    copy = tmp_path / "copy"
    copy.mkdir()
    worker.unpack(worker.pack(source, paths), copy)
    assert worker.digest(copy, paths) == worker.digest(source, paths)
    assert worker.pack(source, paths) == worker.pack(source, paths)  # a fixed order, no timestamps drift
    (copy / "params.yaml").write_text("x: 2\n")
    assert worker.digest(copy, paths) != worker.digest(source, paths)


def test_bytecode_in_pycache_changes_neither_the_digest_nor_the_tar(tmp_path):
    from study.repro import worker

    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "sub" / "a.py").write_text("A = 1\n")
    paths = ["pkg"]
    before, packed = worker.digest(tmp_path, paths), worker.pack(tmp_path, paths)
    for cache in (tmp_path / "pkg" / "__pycache__", tmp_path / "pkg" / "sub" / "__pycache__"):
        cache.mkdir()
        (cache / "a.cpython-311.pyc").write_bytes(b"bytecode")
    assert worker.digest(tmp_path, paths) == before
    assert worker.pack(tmp_path, paths) == packed
    (tmp_path / "pkg" / "sub" / "a.py").write_text("A = 2\n")  # a source still counts
    assert worker.digest(tmp_path, paths) != before


def test_a_stage_runs_in_its_own_copy_and_returns_its_outputs_and_log(tmp_path, monkeypatch):
    from study.repro import worker

    source = tmp_path / "source"
    source.mkdir()
    (source / "make.py").write_text("import pathlib, sys\nprint('making')\npathlib.Path('out').mkdir()\n"
                                    "pathlib.Path('out/x.txt').write_text(sys.argv[1])\n")
    monkeypatch.setenv(worker.WORKDIR_ENV, str(tmp_path / "work"))
    deps = ["make.py"]
    result = worker.run_stage("make@a", "python make.py hello", deps, ["out"], worker.pack(source, deps),
                              worker.digest(source, deps))
    assert result["returncode"] == 0 and "making" in result["log"]
    assert result["inputs_digest"] == worker.digest(source, deps)
    back = tmp_path / "back"
    back.mkdir()
    worker.unpack(result["outputs"], back)
    assert (back / "out" / "x.txt").read_text() == "hello"
    assert not any((tmp_path / "work").rglob("make.py"))  # the copy is gone once the stage is done
    missing = worker.run_stage("make@b", "python make.py hello", deps, ["elsewhere.txt"], worker.pack(source, deps),
                               worker.digest(source, deps))
    assert missing["returncode"] == 1 and "did not write elsewhere.txt" in missing["log"] and not missing["outputs"]


def test_returned_outputs_replace_the_old_ones_whole(tmp_path):
    from study.repro import cluster, plan, worker

    (tmp_path / "run" / "checkpoints").mkdir(parents=True)
    (tmp_path / "run" / "checkpoints" / "old.zip").write_text("old")
    (tmp_path / "run" / "model.zip").write_text("old")
    fresh = tmp_path / "fresh"
    (fresh / "run" / "checkpoints").mkdir(parents=True)
    (fresh / "run" / "checkpoints" / "new.zip").write_text("new")
    (fresh / "run" / "model.zip").write_text("new")
    stage = plan.StagePlan("train@x", "true", (), ("run/model.zip", "run/checkpoints"), ())
    cluster._place(tmp_path, stage, worker.pack(fresh, stage.outs))
    assert (tmp_path / "run" / "model.zip").read_text() == "new"
    assert sorted(p.name for p in (tmp_path / "run" / "checkpoints").iterdir()) == ["new.zip"]
    assert not (tmp_path / cluster.INCOMING).exists()


def test_ctrl_c_while_outputs_are_recorded_waits_for_the_record():
    import os
    import signal

    import pytest

    from study.repro import cluster

    interrupt, steps = cluster._DeferredInterrupt(), []
    with pytest.raises(KeyboardInterrupt), interrupt.guard():
        os.kill(os.getpid(), signal.SIGINT)
        steps.append("placed")
        steps.append("committed")
    assert steps == ["placed", "committed"]


def test_the_timings_report_reads_a_ray_summary_and_compares_two_locks(tmp_path, capsys):
    import json

    import yaml

    from study.repro import timings

    summary = {"wall_s": 100.0, "states": {}, "timings": {
        "train@a": {"command_s": 50.0, "task_s": 50.5, "record_s": 8.0},
        "evaluate@a": {"command_s": 9.0, "task_s": 9.1, "record_s": 7.0}}}
    (tmp_path / "repro-ray.json").write_text(json.dumps(summary))
    lock = {"stages": {"train@a": {"outs": [{"path": "m.zip", "md5": "1"}]}}}
    (tmp_path / "a.lock").write_text(yaml.safe_dump(lock))
    lock["stages"]["train@a"]["outs"][0]["md5"] = "2"
    (tmp_path / "b.lock").write_text(yaml.safe_dump(lock))
    assert timings.main([str(tmp_path / "repro-ray.json"), "--locks", str(tmp_path / "a.lock"),
                         str(tmp_path / "b.lock")]) == 0
    out = capsys.readouterr().out
    assert "wall 100.0 s, 2 stages" in out and "median 0.300 s" in out and "median 7.50 s" in out
    assert "outputs identical in 0; differ: train@a" in out


def test_dvc_reads_its_lock_file_with_ruamels_c_loader():
    """pyproject.toml installs ruamel.yaml.clib: without it every stage call parses dvc.lock in pure Python."""
    from study.repro.overhead import has_c_loader

    assert has_c_loader(), "ruamel.yaml.clib is missing: pip install -e . installs it"


class _InProcessRay:
    """Just enough of Ray for ClusterRun: each task runs at once, in this process, when it is sent;
    ``tamper`` may change a result before the driver sees it."""

    class exceptions:  # noqa: N801 - mirrors ray.exceptions
        class RayError(Exception):
            pass

    def __init__(self, tamper=lambda name, result: result):
        self.results, self.tamper, self.shut_down = {}, tamper, False

    def remote(self, **_options):
        fake = self

        class Task:
            def __init__(self, function):
                self.function = function

            def options(self, **_):
                return self

            def remote(self, name, *args):
                ref = object()
                fake.results[ref] = fake.tamper(name, self.function(name, *args))
                return ref

        return Task

    def wait(self, refs, num_returns, timeout):
        return refs[:num_returns], refs[num_returns:]

    def get(self, ref):
        return self.results.pop(ref)

    def shutdown(self):
        self.shut_down = True


def _failing_chain_repo(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "make.py").write_text(
        "import pathlib, sys\n"
        "if sys.argv[1] == 'fail':\n    print('boom'); sys.exit(3)\n"
        "pathlib.Path(sys.argv[2]).write_text(sys.argv[1])\n")
    stages = {
        "broken": {"cmd": "python make.py fail broken.txt", "deps": ["make.py"], "outs": ["broken.txt"]},
        "after_broken": {"cmd": "python make.py after after_broken.txt", "deps": ["make.py", "broken.txt"],
                         "outs": ["after_broken.txt"]},
        "fine": {"cmd": "python make.py fine fine.txt", "deps": ["make.py"], "outs": ["fine.txt"]},
        "after_fine": {"cmd": "python make.py after after_fine.txt", "deps": ["make.py", "fine.txt"],
                       "outs": ["after_fine.txt"]},
    }
    import yaml

    (repo / "dvc.yaml").write_text(yaml.safe_dump({"stages": stages}))
    env = {**os.environ, "DVC_NO_ANALYTICS": "1"}
    subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=repo, check=True, env=env)
    return repo


def test_the_ray_driver_records_the_chain_that_passed_and_skips_below_the_one_that_failed(tmp_path, monkeypatch):
    import json

    import yaml

    from study.repro import cluster, plan, worker

    monkeypatch.setenv(worker.WORKDIR_ENV, str(tmp_path / "work"))
    repo = _failing_chain_repo(tmp_path)
    stages = plan.load_stages(repo)
    fake = _InProcessRay()
    run = cluster.ClusterRun(repo, stages, plan.stale(repo, list(stages)), fake, jobs=2, shut_down=True)
    assert run.execute() == 1 and fake.shut_down
    summary = json.loads((repo / cluster.SUMMARY).read_text())
    assert summary["states"] == {"broken": "failed", "after_broken": "skipped", "fine": "ran", "after_fine": "ran"}
    assert set(summary["timings"]) == {"broken", "fine", "after_fine"} and summary["wall_s"] > 0
    assert "record_s" in summary["timings"]["fine"] and "record_s" not in summary["timings"]["broken"]
    assert set(yaml.safe_load((repo / "dvc.lock").read_text())["stages"]) == {"fine", "after_fine"}
    assert (repo / "after_fine.txt").read_text() == "after" and not (repo / "after_broken.txt").exists()
    log = (repo / "results" / "logs" / "broken.log").read_text()
    assert "# backend: ray" in log and "# exit: 3" in log and "boom" in log


def test_the_ray_driver_refuses_outputs_made_with_other_versions(tmp_path, monkeypatch, capsys):
    import json

    from study.repro import cluster, plan, worker

    monkeypatch.setenv(worker.WORKDIR_ENV, str(tmp_path / "work"))
    repo = _failing_chain_repo(tmp_path)
    stages = {name: stage for name, stage in plan.load_stages(repo).items() if name == "fine"}

    def older_numpy(name, result):
        return {**result, "environment": {**result["environment"], "numpy": "0.1"}}

    run = cluster.ClusterRun(repo, stages, {"fine"}, _InProcessRay(older_numpy), jobs=None, shut_down=False)
    assert run.execute() == 1
    assert json.loads((repo / cluster.SUMMARY).read_text())["states"] == {"fine": "failed"}
    assert not (repo / "fine.txt").exists() and not (repo / "dvc.lock").exists()
    printed = capsys.readouterr()
    assert "FAILED fine: node " in printed.out and "'numpy': ('0.1', " in printed.out  # tqdm.write: stdout
    assert "1 stages failed (fine)" in printed.err
