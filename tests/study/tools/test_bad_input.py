"""Every developer tool turns bad input into exit 2 and one line naming the input and the fix, before any work starts,
and leaves no temporary file (study.tools.inputs; the ``study`` verbs do the same: tests/study/test_cli.py).

Each case runs the tool's ``main(argv)`` as a user runs it; the tools whose ``main`` imports torch at load time
are imported once per module by pytest anyway. No case trains or times anything: every refusal comes first.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


def _listing(directory: Path) -> list[str]:
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


def refused(capsys, main, argv, directory: Path, *needles: str) -> str:
    """``main(argv)`` returns 2 with one stderr line holding every needle, and ``directory`` is unchanged."""
    before = _listing(directory)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert _listing(directory) == before
    return err


@pytest.fixture()
def files(tmp_path):
    (tmp_path / "list.yaml").write_text("- a\n")
    (tmp_path / "bad.json").write_text("not json\n")
    (tmp_path / "empty.json").write_text("{}\n")
    (tmp_path / "a_dir").mkdir()
    (tmp_path / "a_file").write_text("x\n")
    return tmp_path


# ------------------------------------------------------------------ probe: every argument before any training
@pytest.mark.parametrize("argv, needles", [
    (["--params", "{t}/missing.yaml", "--arm", "a"], ["--params", "missing.yaml not found", "pass the study's params"]),
    (["--params", "{t}/a_dir", "--arm", "a"], ["--params", "is a directory", "pass the study's params"]),
    (["--params", "{t}/list.yaml", "--arm", "a"], ["list.yaml holds a YAML list, not a mapping", "--params"]),
    (["--arm", "a:gamma"], ["--arm 'a:gamma'", "is not key=value", "e.g. train.gamma=0.9"]),
    (["--arm", "a:train.gamma=[1"], ["--arm 'a:train.gamma=[1'", "not a YAML value"]),
    (["--arm", "a:train.gama=0.9"], ["--arm 'a:train.gama=0.9'", "unknown key train.gama", "did you mean 'gamma'"]),
    (["--arm", "a:algorithm=ppo"], ["--arm 'a:algorithm=ppo'", "unknown algorithm 'ppo'", "ddpg, td3, sac"]),
    (["--arm", "a", "--arm", "a"], ["--arm 'a'", "given twice", "its own name"]),
    (["--arm", "a", "--variant", "final", "finale"], ["--variant finale", "unknown reward variant", "valid: "]),
    (["--arm", "a", "--approach", "contrl"], ["--approach contrl", "valid: control, direct"]),
    (["--arm", "a", "--jobs", "0"], ["--jobs must be an integer >= 1, got 0", "pass --jobs 1 or more"]),
    (["--arm", "a", "--seeds", "-1"], ["--seeds must be an integer >= 0"]),
    (["--arm", "a", "--out", "{t}/a_dir"], ["--out", "a_dir is a directory", "name the file to write"]),
    (["--arm", "a", "--out", "{t}/a_file/x.json"], ["--out", "a_file is a file, not a directory", "choose another"]),
    (["--report", "{t}/missing.json"], ["--report", "missing.json not found", "probe --out wrote"]),
    (["--report", "{t}/bad.json"], ["--report", "bad.json is not JSON", "probe --out wrote"]),
    (["--report", "{t}/empty.json"], ["--report", "empty.json has no 'rows'", "probe --out wrote"]),
    (["--report", "{t}/a_dir"], ["--report", "is a directory", "probe --out wrote"]),
])
def test_probe_refuses_bad_input_before_anything_trains(files, capsys, monkeypatch, argv, needles):
    from study.tools import probe

    def no_training(*args, **kwargs):
        raise AssertionError("a worker started")

    monkeypatch.setattr(probe, "ProcessPoolExecutor", no_training)
    monkeypatch.chdir(ROOT)
    refused(capsys, probe.main, [a.format(t=files) for a in argv], files, *needles)


def test_probe_refuses_a_report_row_without_the_tables_keys(files, capsys):
    from study.tools import probe

    (files / "short.json").write_text(json.dumps({"rows": [{"arm": "a"}]}))
    refused(capsys, probe.main, ["--report", str(files / "short.json")], files, "short.json has a row without",
            "probe --out wrote")


# ------------------------------------------------------------------ demo: its PNGs, and no tmp*.png on failure
@pytest.mark.parametrize("out, needles", [
    ("a_dir", ["--out", "a_dir is a directory", "e.g.", "out.png"]),
    ("a_file/demo.png", ["--out", "a_file is a file, not a directory", "choose another path"]),
    ("clash.png", ["--out", "clash_opposite.png is a directory"]),
])
def test_demo_refuses_an_output_it_cannot_write_and_leaves_no_temporary_file(files, capsys, out, needles):
    from study.tools import demo

    (files / "clash_opposite.png").mkdir()
    refused(capsys, demo.main, ["--out", str(files / out)], files, *needles)


def test_demo_as_a_user_runs_it(files):
    before = _listing(files)
    done = subprocess.run([sys.executable, "-m", "study.tools.demo", "--out", str(files / "a_dir")], cwd=ROOT,
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.startswith("python -m study.tools.demo: --out ") and done.stderr.count("\n") == 1
    assert _listing(files) == before  # no tmp*.png


# ------------------------------------------------------------------ the other tools
def _near_misses():
    from study.tools.near_misses import main
    return main


def _checkpoint_passes():
    from study.tools.checkpoint_passes import main
    return main


def _bench():
    from study.tools.bench import main
    return main


def _sim_bench():
    from study.tools.sim_bench import main
    return main


def _dispatch_bench():
    from study.tools.dispatch_bench import main
    return main


def _step_bench():
    from study.tools.step_bench import main
    return main


def _shorter_budget():
    from study.tools.shorter_budget import main
    return main


@pytest.mark.parametrize("tool, argv, needles", [
    (_near_misses, ["{t}/a_dir"], ["a_dir is a directory", "runs.mcap"]),
    (_near_misses, ["{t}/missing.mcap"], ["missing.mcap not found", "run the evaluation stage"]),
    (_near_misses, ["{t}/a_file", "--within", "nan"], ["--within must be a positive distance", "--within 0.4"]),
    (_near_misses, ["{t}/a_file", "--within", "0"], ["--within must be a positive distance"]),
    (_checkpoint_passes, ["{t}/missing"], ["config.yaml not found", "not a trained stage's directory"]),
    (_checkpoint_passes, ["{t}/run_list"], ["config.yaml has no readable stage", "retrain the stage"]),
    (_checkpoint_passes, ["{t}/run_junk"], ["model.zip is not a zip file", "retrain the stage"]),
    (_checkpoint_passes, ["{t}/run_junk", "--runs", "0"], ["--runs must be an integer >= 1, got 0"]),
    (_checkpoint_passes, ["{t}/run_junk", "--out", "{t}/a_dir"], ["--out", "a_dir is a directory"]),
    (_bench, ["train", "--params", "{t}/missing.yaml"], ["--params", "missing.yaml not found"]),
    (_bench, ["algorithms", "--params", "{t}/list.yaml"], ["--params", "holds a YAML list, not a mapping"]),
    (_bench, ["algorithms", "--steps", "0"], ["--steps must be an integer >= 1, got 0"]),
    (_bench, ["updates", "--repeats", "0"], ["--repeats must be an integer >= 1, got 0"]),
    (_bench, ["drift", "--checkpoints", "10", "5"], ["--checkpoints must increase, got 10 5"]),
    (_bench, ["train", "--budget-s", "nan"], ["--budget-s must be a finite number above 0, got nan"]),
    (_bench, ["train", "--solve-at", "-1"], ["--solve-at must be in (0, 1]"]),
    (_bench, ["train", "--out", "{t}/a_dir"], ["--out", "a_dir is a directory"]),
    (_bench, ["inference", "--model", "{t}/missing.zip"], ["--model", "missing.zip not found", "model.zip"]),
    (_bench, ["inference", "--model", "{t}/a_file"], ["--model", "a_file is not a zip file"]),
    (_bench, ["inference", "--calls", "0"], ["--calls must be an integer >= 1"]),
    (_bench, ["relabel", "--model", "{t}/a_dir"], ["--model", "a_dir is a directory, not a file"]),
    (_bench, ["relabel", "--episodes", "-3"], ["--episodes must be an integer >= 1, got -3"]),
    (_sim_bench, ["--steps", "0"], ["--steps must be an integer >= 1, got 0"]),
    (_sim_bench, ["--repeats", "0"], ["--repeats must be an integer >= 1, got 0"]),
    (_sim_bench, ["--seed", "-1"], ["--seed must be an integer >= 0"]),
    (_dispatch_bench, ["--params", "{t}/missing.yaml", "--out", "{t}/d.json"], ["--params", "missing.yaml not found"]),
    (_dispatch_bench, ["--only", "bogus", "--out", "{t}/d.json"], ["--only: unknown 'bogus'", "valid: host-default"]),
    (_dispatch_bench, ["--speed", "bogus", "--out", "{t}/d.json"], ["--speed: unknown 'bogus'"]),
    (_dispatch_bench, ["--repeats", "0", "--out", "{t}/d.json"], ["--repeats must be an integer >= 1"]),
    (_dispatch_bench, ["--steps", "100", "--out", "{t}/d.json"], ["--steps must be an integer >= 256"]),
    (_dispatch_bench, ["--timeout", "nan", "--out", "{t}/d.json"], ["--timeout must be a finite number above 0"]),
    (_dispatch_bench, ["--out", "{t}/a_dir"], ["--out", "a_dir is a directory"]),
    (_dispatch_bench, ["--out", "{t}/a_file/d.json"], ["--out", "a_file is a file, not a directory"]),
    (_step_bench, ["--baseline", "HEAD", "--steps", "0"], ["--steps must be an integer >= 1, got 0"]),
    (_step_bench, ["--baseline", "HEAD", "--repeats", "0"], ["--repeats must be an integer >= 1, got 0"]),
    (_step_bench, ["--baseline", "HEAD", "--params", "{t}/missing.yaml"], ["--params", "missing.yaml not found"]),
    (_step_bench, ["--baseline", "HEAD", "--out", "{t}/a_dir"], ["--out", "a_dir is a directory"]),
    (_step_bench, ["--baseline", "no-such-revision-xyz"], ["names no commit", "git log --oneline"]),
    (_shorter_budget, ["--runs", "{t}/missing"], ["--runs", "missing not found", "results/runs/"]),
    (_shorter_budget, ["--runs", "{t}/a_file"], ["--runs", "a_file is a file, not a directory"]),
    (_shorter_budget, ["--runs", "{t}/a_dir"], ["holds no evals.csv of a 'zero' stage"]),
])
def test_each_tool_refuses_bad_input_by_name_before_any_work(files, capsys, monkeypatch, tool, argv, needles):
    for name, config in (("run_list", "- x\n"), ("run_junk", "stage: {variant: final, approach: direct, "
                                                               "target_velocity: random, seed: 0}\n")):
        (files / name).mkdir()
        (files / name / "config.yaml").write_text(config)
    (files / "run_junk" / "model.zip").write_text("junk\n")
    monkeypatch.chdir(ROOT)
    refused(capsys, tool(), [a.format(t=files) for a in argv], files, *needles)


# ------------------------------------------------------------------ study.repro.timings and overhead
@pytest.mark.parametrize("argv, needles", [
    (["{t}/missing.json"], ["summary", "missing.json not found", "run study repro first"]),
    (["{t}/a_dir"], ["summary", "a_dir is a directory, not a file"]),
    (["{t}/bad.json"], ["summary", "bad.json is not JSON"]),
    (["{t}/empty.json"], ["summary", "empty.json has no 'wall_s', 'timings'", "repro-local.json"]),
    (["{t}/damaged.json"], ["summary", "damaged.json is damaged", "repro-local.json"]),
    (["{t}/fine.json", "--locks", "{t}/missing.lock", "{t}/a_file"], ["--locks", "missing.lock not found"]),
    (["{t}/fine.json", "--locks", "{t}/list.yaml", "{t}/a_file"], ["--locks", "holds a YAML list"]),
])
def test_timings_refuses_a_missing_or_damaged_summary_or_lock(files, capsys, argv, needles):
    from study.repro import timings

    (files / "damaged.json").write_text(json.dumps({"wall_s": 1.0, "timings": {"a": 3}}))
    (files / "fine.json").write_text(json.dumps({"wall_s": 1.0, "timings": {}}))
    before = _listing(files)
    with pytest.raises(SystemExit) as exit_info:  # argparse's exit: timings' own tests expect SystemExit(2)
        timings.main([a.format(t=files) for a in argv])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and capsys.readouterr().out == ""
    for needle in needles:
        assert needle in err, (needle, err)
    assert _listing(files) == before


@pytest.mark.parametrize("argv, needles", [
    (["--repeats", "0"], ["--repeats must be an integer >= 1, got 0"]),
    (["--stage", "train@final-control-zero-0"], ["--stage 'train@final-control-zero-0' is not a stage dvc.lock",
                                                 "e.g. train@"]),
])
def test_overhead_refuses_a_bad_count_or_an_unknown_stage_before_timing(capsys, monkeypatch, argv, needles):
    from study.repro import overhead

    monkeypatch.setattr(overhead, "_status_s", lambda stage: pytest.fail("dvc status ran"))
    monkeypatch.chdir(ROOT)
    refused(capsys, overhead.main, argv, ROOT / "results", *needles)


def test_overhead_needs_the_repository_root(tmp_path, capsys, monkeypatch):
    from study.repro import overhead

    monkeypatch.chdir(tmp_path)
    refused(capsys, overhead.main, [], tmp_path, "dvc.lock not found", "run this from the repository root")
