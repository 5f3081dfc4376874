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
