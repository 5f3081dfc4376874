"""study.tools.step_bench: this checkout's agent step against a baseline revision's, in one run."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import yaml

from study.tools import step_bench

REPO = Path(__file__).resolve().parents[3]


def _in_git_checkout() -> bool:
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True).returncode == 0


def test_compare_gives_medians_and_this_checkouts_wall_per_step_over_the_baselines():
    figures = step_bench.compare({"baseline": [100.0, 300.0, 200.0], "current": [400.0, 250.0, 500.0]})
    assert figures == {"baseline_agent_steps_per_s": 200.0, "current_agent_steps_per_s": 400.0,
                       "wall_per_step_vs_baseline": 0.5}


@pytest.mark.skipif(not _in_git_checkout(), reason="the bench checks the baseline out with git worktree")
def test_a_revision_that_names_no_commit_gets_a_clear_error_and_exit_2(capsys):
    assert step_bench.main(["--baseline", "no-such-revision-xyz", "--steps", "1", "--repeats", "1"]) == 2
    assert "--baseline 'no-such-revision-xyz' names no commit" in capsys.readouterr().err


@pytest.mark.skipif(not _in_git_checkout(), reason="the bench checks the baseline out with git worktree")
def test_both_trees_train_in_interleaved_rounds_and_the_worktree_is_removed(tmp_path, monkeypatch):
    raw = yaml.safe_load((REPO / "params.yaml").read_text())
    raw["profile"] = "smoke"
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(raw))
    out = tmp_path / "bench.json"
    monkeypatch.chdir(REPO)
    worktrees_before = subprocess.run(["git", "worktree", "list"], cwd=REPO, capture_output=True, text=True).stdout
    assert step_bench.main(["--baseline", "HEAD", "--stages", "zero", "residual", "--steps", "20", "--repeats", "2",
                            "--params", str(params), "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert list(report["stages"]) == ["zero", "residual"]
    for figures in report["stages"].values():
        assert [len(figures["rounds"][tree]) for tree in ("baseline", "current")] == [2, 2]
        assert all(rate > 0 for rates in figures["rounds"].values() for rate in rates)
        assert figures["wall_per_step_vs_baseline"] == pytest.approx(
            figures["baseline_agent_steps_per_s"] / figures["current_agent_steps_per_s"], abs=1e-3)
    assert report["baseline_commit"] == subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                                                       text=True).stdout.strip()
    assert subprocess.run(["git", "worktree", "list"], cwd=REPO, capture_output=True,
                          text=True).stdout == worktrees_before


def test_a_tree_with_the_pin_runs_pinned_and_one_before_it_on_the_hosts_default_path(tmp_path):
    from study import dispatch

    pinned, older = tmp_path / "pinned", tmp_path / "older"
    (pinned / "study").mkdir(parents=True)
    (pinned / "study" / "dispatch.py").write_text("")
    (older / "study").mkdir(parents=True)
    base = {"PATH": "/bin", **{key: "host" for key in dispatch.PINNED}}
    assert step_bench.pins_itself(pinned) and not step_bench.pins_itself(older)
    assert step_bench.child_environ(pinned, base) == {"PATH": "/bin", **dispatch.PINNED}
    assert step_bench.child_environ(older, base) == {"PATH": "/bin"}
