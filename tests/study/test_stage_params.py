"""dvc.yaml's params lists are STAGE_PARAMS, and StudyConfig.stage_params gives each stage exactly those values."""

import copy
from pathlib import Path

import pytest
import yaml

from study.config import STAGE_PARAMS, load, resolve

ROOT = Path(__file__).resolve().parents[2]
DVC = yaml.safe_load((ROOT / "dvc.yaml").read_text())
DVC["stages"] = {name: stage.get("do", stage) for name, stage in DVC["stages"].items()}  # foreach: its body
RAW = yaml.safe_load((ROOT / "params.yaml").read_text())
CONFIG = load(ROOT / "params.yaml")
STAGE_KINDS = {"train": "train", "train_moving": "train_moving", "evaluate": "evaluate", "evaluate_moving": "evaluate_moving",
               "train_residual": "train_residual", "evaluate_residual": "evaluate_residual", "baseline": "baseline", "bangbang": "bangbang", "bestknown": "bestknown", "tables": "tables",
               "plots": "plots"}
DVC_PLACEHOLDER = "${item.variant}"


def _variants(kind: str) -> list[str | None]:
    if any("{variant}" in key for key in STAGE_PARAMS[kind]):
        return list(dict.fromkeys([*CONFIG.matrix.variants, *CONFIG.matrix.moving_variants]))
    return [None]


def _leaves(tree: dict, prefix: str = "") -> list[str]:
    paths = []
    for key, value in tree.items():
        path = f"{prefix}{key}"
        paths.extend(_leaves(value, f"{path}.") if isinstance(value, dict) and value else [path])
    return paths


def _get(tree: dict, dotted: str):
    for part in dotted.split("."):
        tree = tree[part]
    return tree


def test_every_dvc_stage_has_a_kind_and_every_kind_but_bestknown_a_stage():
    assert set(DVC["stages"]) <= set(STAGE_KINDS), set(DVC["stages"]) - set(STAGE_KINDS)
    assert set(STAGE_KINDS.values()) == set(STAGE_PARAMS)
    assert set(STAGE_KINDS) - set(DVC["stages"]) <= {"bestknown"}  # added later by its own change


@pytest.mark.parametrize("stage", sorted(DVC["stages"]))
def test_the_dvc_params_list_is_profile_profiles_and_the_kinds_keys(stage):
    kind = STAGE_KINDS[stage]
    listed = DVC["stages"][stage].get("params")
    expected = [key.replace("{variant}", DVC_PLACEHOLDER) for key in STAGE_PARAMS[kind]]
    if not expected:  # reads no params (tables, plots): needs no list
        assert not listed
        return
    assert listed == ["profile", "profiles", *expected]


@pytest.mark.parametrize("kind", sorted(STAGE_PARAMS))
def test_every_key_a_kind_reads_is_written_in_params_yaml(kind):
    for variant in _variants(kind):
        for key in STAGE_PARAMS[kind]:
            _get(RAW, key.format(variant=variant))  # DVC fails a stage whose listed param is absent


@pytest.mark.parametrize("kind", sorted(STAGE_PARAMS))
def test_stage_params_returns_exactly_the_kinds_keys_with_their_resolved_values(kind):
    resolved = CONFIG.to_dict()
    for variant in _variants(kind):
        keys = [key.format(variant=variant) for key in STAGE_PARAMS[kind]]
        view = CONFIG.stage_params(kind, variant)
        assert view["profile"] == "default"
        for key in keys:
            assert _get(view, key) == _get(resolved, key), key
        for leaf in _leaves(view):
            assert leaf == "profile" or any(leaf == key or leaf.startswith(f"{key}.") for key in keys), (
                f"stage_params({kind!r}) holds {leaf}, which dvc.yaml does not list for it")


def test_a_stage_view_changes_with_its_own_params_only():
    raw = copy.deepcopy(RAW)
    raw["reward"]["weights"]["initial"]["k_distance"] = 3.0
    raw["env"]["max_episode_steps"] = 123
    raw["reward"]["distance_tolerance_m"] = 0.2
    changed = resolve(raw)
    assert changed.stage_params("train", "final") != CONFIG.stage_params("train", "final")  # env, reward tolerance
    assert changed.stage_params("train", "initial") != CONFIG.stage_params("train", "initial")
    assert changed.stage_params("evaluate", "final") == CONFIG.stage_params("evaluate", "final")
    assert changed.stage_params("evaluate", "initial") != CONFIG.stage_params("evaluate", "initial")
    assert changed.stage_params("baseline") == CONFIG.stage_params("baseline")
    raw["evaluate"]["seed"] = 7
    assert resolve(raw).stage_params("baseline") != CONFIG.stage_params("baseline")
    assert resolve(raw).stage_params("train", "final") == changed.stage_params("train", "final")
    assert load(ROOT / "params.yaml", "smoke").stage_params("tables") == {"profile": "smoke"}


def test_stage_params_needs_a_known_kind_and_a_variant_where_it_reads_one():
    with pytest.raises(ValueError, match="unknown stage kind 'trian'"):
        CONFIG.stage_params("trian")
    with pytest.raises(ValueError, match="pass variant"):
        CONFIG.stage_params("evaluate")
    with pytest.raises(ValueError, match="valid: initial"):
        CONFIG.stage_params("train", "finale")
