"""study.repro.dvc_lock: dvc.lock recorded to DVC's own bytes, cheaper."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
from dvc.utils.serialize._yaml import modify_yaml, parse_yaml

from study.repro import dvc_lock
from study.repro.processes import stoppable_dvc_command

ROOT = Path(__file__).resolve().parents[3]
COMMITTED_LOCK = ROOT / "dvc.lock"


@pytest.fixture(scope="module")
def committed() -> tuple[str, dict]:
    text = COMMITTED_LOCK.read_text()
    return text, parse_yaml(text, "dvc.lock")


@pytest.fixture(scope="module")
def small(committed) -> tuple[str, dict]:
    """A lock of six of the committed stages (training, evaluation, tables), as DVC writes it."""
    _, data = committed
    names = [name for name in data["stages"] if name.startswith(("train@", "evaluate@", "tables"))]
    picked = names[:2] + [n for n in names if n.startswith("evaluate@")][:2] + [n for n in names if n == "tables"]
    picked += [n for n in data["stages"] if n.startswith("train_moving@")][:1]
    lock = {"schema": data["schema"], "stages": {name: data["stages"][name] for name in picked}}
    return dvc_lock.dump_text(lock), lock


def test_the_committed_lock_is_a_fixed_point_of_the_safe_parse_and_dvcs_dump(committed):
    text, data = committed
    assert dvc_lock.dump_text(data) == text


def _rerun(entry: dict) -> dict:
    changed = copy.deepcopy(entry)
    changed["outs"][0]["md5"] = "0" * 32
    changed["outs"][0]["size"] = 12345
    return changed


def test_a_changed_stage_is_spliced_to_the_bytes_of_dvcs_whole_dump(small):
    text, before = small
    for name in before["stages"]:
        after = copy.deepcopy(before)
        after["stages"][name] = _rerun(after["stages"][name]) if "outs" in after["stages"][name] else {"cmd": "x"}
        assert dvc_lock.spliced(text, before, after) == dvc_lock.dump_text(after), name


def test_new_stages_are_appended_and_several_changes_spliced(small, committed):
    text, before = small
    _, data = committed
    after = copy.deepcopy(before)
    first, *_, last = list(after["stages"])
    after["stages"][first] = _rerun(after["stages"][first])
    after["stages"][last] = _rerun(after["stages"][last])
    extra = [name for name in data["stages"] if name not in after["stages"]][:2]
    for name in extra:
        after["stages"][name] = data["stages"][name]
    assert dvc_lock.spliced(text, before, after) == dvc_lock.dump_text(after)


def test_other_changes_fall_back_to_dvcs_whole_dump(small):
    text, before = small
    removed = copy.deepcopy(before)
    removed["stages"].pop(next(iter(removed["stages"])))
    schema = copy.deepcopy(before)
    schema["schema"] = "3.0"
    for after in (removed, schema):
        assert dvc_lock.spliced(text, before, after) is None
        assert dvc_lock.updated_text(text, before, after) == dvc_lock.dump_text(after)


def test_a_file_not_in_dvcs_layout_is_rewritten_whole(small):
    text, before = small
    name = next(iter(before["stages"]))
    foreign = text.replace(f"  {name}:\n", f"  {name}:   \n", 1)  # the same data, another layout
    assert parse_yaml(foreign, "dvc.lock") == before
    after = copy.deepcopy(before)
    after["stages"][name] = _rerun(after["stages"][name])
    assert dvc_lock.spliced(foreign, before, after) is None
    assert dvc_lock.updated_text(foreign, before, after) == dvc_lock.dump_text(after)


def test_modify_lock_writes_what_dvcs_modify_yaml_writes(tmp_path, small, committed):
    text, before = small
    _, data = committed
    new_name = next(name for name in data["stages"] if name not in before["stages"])
    changed_name = next(iter(before["stages"]))
    written = {}
    for label, modify in (("dvc", modify_yaml), ("study", dvc_lock.modify_lock)):
        path = tmp_path / label / "dvc.lock"
        path.parent.mkdir()
        path.write_text(text)
        with modify(path) as lock:
            lock["stages"][changed_name] = _rerun(lock["stages"][changed_name])
            lock["stages"][new_name] = data["stages"][new_name]
        written[label] = path.read_text()
        assert [p.name for p in path.parent.iterdir()] == ["dvc.lock"]  # no temporary file left
    assert written["study"] == written["dvc"]


def test_modify_lock_creates_a_missing_lock_and_leaves_other_files_to_dvc(tmp_path):
    lock = tmp_path / "dvc.lock"
    with dvc_lock.modify_lock(lock) as data:
        data.update({"schema": "2.0", "stages": {"a": {"cmd": "echo a"}}})
    assert lock.read_text() == dvc_lock.dump_text({"schema": "2.0", "stages": {"a": {"cmd": "echo a"}}})
    params = tmp_path / "dvc.yaml"
    params.write_text("stages:  # a comment DVC's round-trip keeps\n  a:\n    cmd: echo a\n")
    with dvc_lock.modify_lock(params) as data:
        data["stages"]["a"]["cmd"] = "echo b"
    assert "# a comment DVC's round-trip keeps" in params.read_text()
    assert "echo b" in params.read_text()


def _dvc_repo(folder: Path) -> Path:
    folder.mkdir()
    subprocess.run(["git", "init", "-q"], cwd=folder, check=True)
    subprocess.run([sys.executable, "-m", "dvc", "init", "-q"], cwd=folder, check=True)
    (folder / "dvc.yaml").write_text(
        "stages:\n"
        "  first:\n    cmd: echo one > one.txt\n    outs: [one.txt]\n"
        "  second:\n    cmd: cat one.txt one.txt > two.txt\n    deps: [one.txt]\n    outs: [two.txt]\n")
    return folder


def test_the_studys_dvc_process_records_stages_as_plain_dvc_does(tmp_path):
    """Two stages recorded by ``dvc repro -s`` through the local backend's command and through plain DVC."""
    plain, study = _dvc_repo(tmp_path / "plain"), _dvc_repo(tmp_path / "study")
    for stage in ("first", "second", "first"):
        subprocess.run([sys.executable, "-m", "dvc", "repro", "-q", "-f", "-s", stage], cwd=plain, check=True)
        subprocess.run([*stoppable_dvc_command(), "repro", "-q", "-f", "-s", stage], cwd=study, check=True)
        assert (study / "dvc.lock").read_text() == (plain / "dvc.lock").read_text()
    assert set(parse_yaml((study / "dvc.lock").read_text(), "dvc.lock")["stages"]) == {"first", "second"}


def test_the_prelude_is_in_the_commands_the_study_runs_dvc_with():
    assert dvc_lock.PRELUDE in stoppable_dvc_command()[2]
    assert dvc_lock.PRELUDE in dvc_lock.command()[2]
    assert dvc_lock.command()[-1] == "--wait-for-lock"
