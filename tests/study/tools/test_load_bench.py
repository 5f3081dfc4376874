"""python -m study.tools.load_bench: bad input exits 2 with the fix named; a model's two reads give one actor."""

import json
from pathlib import Path

from study.config import load
from study.learn.train import build_model
from study.stage import Stage, make_env
from study.tools import load_bench

ROOT = Path(__file__).resolve().parents[3]


def test_a_missing_model_or_no_rounds_exits_2_naming_the_fix(tmp_path, capsys):
    assert load_bench.main([str(tmp_path / "absent.zip")]) == 2
    assert "not found; name a trained model.zip" in capsys.readouterr().err
    (tmp_path / "model.zip").write_bytes(b"")
    assert load_bench.main([str(tmp_path / "model.zip"), "--repeats", "0"]) == 2
    assert "--repeats must be at least 1" in capsys.readouterr().err


def test_both_ways_give_the_same_actor(tmp_path, capsys, monkeypatch):
    config = load(ROOT / "params.yaml", "smoke")
    model = build_model(config, make_env(config, Stage("final", "direct", "zero", 0)), seed=1)
    model.learn(100)
    model.save(tmp_path / "model.zip")
    monkeypatch.chdir(ROOT)  # the children import the checkout's study
    assert load_bench.main([str(tmp_path / "model.zip"), "--repeats", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["same_actor"] is True and set(report["median_s"]) == {"sb3", "zip"}
