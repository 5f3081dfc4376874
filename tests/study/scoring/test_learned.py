"""study.scoring.learned: the README's snippet drives a trained stage's policy in the environment it trained in."""

import re
from pathlib import Path

import pytest

from study.config import load
from study.learn.train import build_model
from study.scoring.learned import ModelMismatchError, model_policy
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


def readme_snippet() -> str:
    """The README's Python block that loads a trained stage (the one calling ``model_policy``)."""
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.DOTALL)
    found = [block for block in blocks if "model_policy(" in block]
    assert len(found) == 1, "README.md should have one snippet that drives a trained stage"
    return found[0]


def test_the_readme_snippet_drives_a_trained_residual_stage_to_its_target(tmp_path, monkeypatch, capsys):
    stage = Stage("time_to_go", "residual", "zero", 0)
    config = load(ROOT / "params.yaml").for_stage(stage.target_velocity, stage.approach)
    model = build_model(config, make_env(config, stage), seed=0)
    model.learn(200)  # before learning_starts: the zero-started actor, i.e. the follower, which arrives
    (tmp_path / stage.name).mkdir()
    model.save(tmp_path / stage.name / "model.zip")
    snippet = readme_snippet()
    assert 'Path("results/runs")' in snippet
    monkeypatch.chdir(ROOT)  # the snippet reads params.yaml from the checkout's root
    namespace: dict = {}
    exec(compile(snippet.replace('Path("results/runs")', f"Path({str(tmp_path)!r})"), "README.md", "exec"), namespace)
    assert namespace["info"]["is_success"] is True
    assert 0 < namespace["info"]["elapsed_ms"] < 30_000
    assert capsys.readouterr().out.split()[0] == namespace["algorithm"] == "ddpg+bc"


def test_a_model_of_another_stage_is_refused_before_any_run(tmp_path):
    config = load(ROOT / "params.yaml")
    residual = config.for_stage("zero", "residual")
    model = build_model(residual, make_env(residual, Stage("time_to_go", "residual", "zero", 0)), seed=0)
    model.save(tmp_path / "model.zip")
    direct_env = make_env(config, Stage("final", "direct", "zero", 0))
    with pytest.raises(ModelMismatchError):
        model_policy(tmp_path / "model.zip", fits=direct_env)
