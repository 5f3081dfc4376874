"""train.short_hop_fraction: the training episodes draw that share of their targets as short hops; the periodic
evaluation, which picks model.zip, keeps the uniform targets."""

import dataclasses
from pathlib import Path

import yaml

import study.learn.train
from study.cli import main
from study.config import load
from study.stage import Stage, make_env

ROOT = Path(__file__).resolve().parents[3]


def test_make_env_passes_the_share_and_the_longest_hop_and_defaults_to_none():
    config = load(ROOT / "params.yaml", "smoke")
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, short_hop_max_m=0.9))
    stage = Stage("final", "control", "zero", 0)
    assert make_env(config, stage).short_hop_fraction == 0.0
    env = make_env(config, stage, short_hop_fraction=0.4)
    assert (env.short_hop_fraction, env.short_hop_max_m) == (0.4, 0.9)


def test_only_the_training_env_draws_hops(tmp_path, monkeypatch):
    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    raw["profiles"]["smoke"]["train"].update({"total_timesteps": 300, "eval_every": 300, "short_hop_fraction": 0.3})
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(raw))
    built = []
    original = study.learn.train.make_env

    def spy(*args, **kwargs):
        env = original(*args, **kwargs)
        built.append(env.short_hop_fraction)
        return env

    monkeypatch.setattr(study.learn.train, "make_env", spy)  # training_env builds through it too
    assert main(["train", "--variant", "final", "--approach", "control", "--seed", "0", "--params", str(params),
                 "--profile", "smoke", "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    assert built == [0.3, 0.0]  # the training env, then the periodic evaluation's
    saved = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())
    assert saved["config"]["train"]["short_hop_fraction"] == 0.3  # the resolved config beside the model says so
