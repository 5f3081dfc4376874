"""study repro: the chains it builds and how it calls DVC."""

import subprocess

from study import repro


def test_chains_pair_each_training_stage_with_its_evaluation():
    names = ["train@a-control-0", "evaluate@a-control-0", "train_moving@b-direct-0", "tables", "baseline"]
    assert repro.chains(names) == [["train@a-control-0", "evaluate@a-control-0"], ["train_moving@b-direct-0"]]


def test_every_dvc_call_waits_for_the_repository_lock_and_a_chain_stops_at_its_first_failure(
    tmp_path, monkeypatch
):
    calls = []

    def fake_run(argv, **kwargs):
        calls.append(argv)
        return subprocess.CompletedProcess(argv, 1 if len(calls) == 1 else 0)

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(repro.subprocess, "run", fake_run)
    chain, code = repro.run_chain(["train@a-control-0", "evaluate@a-control-0"], {})
    assert (chain, code) == (["train@a-control-0", "evaluate@a-control-0"], 1)
    assert len(calls) == 1  # the evaluation does not run on a failed training
    argv = calls[0]
    assert argv.index("--wait-for-lock") < argv.index("repro") and argv[-2:] == ["-s", "train@a-control-0"]
    assert (tmp_path / "results" / "logs" / "train_a-control-0.log").exists()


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
