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


def _changed(entry: dict) -> dict:
    return _rerun(entry) if "outs" in entry else {"cmd": "x"}


def test_the_index_finds_every_entry_of_the_committed_lock_as_the_whole_parse_reads_it(committed):
    text, data = committed
    entries = dvc_lock.LockEntries.index(text)
    assert entries is not None
    assert list(entries.spans) == list(data["stages"])
    assert "".join(entries.block(name) for name in entries.spans) == text[len(dvc_lock.LAYOUT_HEADER):]
    for name, entry in data["stages"].items():
        assert entries.parse(name) == entry, name


def _written_by_both(folder: Path, text: str, update) -> dict[str, str]:
    """The lock file ``text`` after ``update(data)`` through DVC's ``modify_yaml`` and through ``modify_lock``."""
    written = {}
    for label, modify in (("dvc", modify_yaml), ("study", dvc_lock.modify_lock)):
        path = folder / label / "dvc.lock"
        path.parent.mkdir()
        path.write_text(text)
        with modify(path) as lock:
            update(lock)
        written[label] = path.read_text()
    return written


def test_a_changed_stage_is_spliced_to_the_bytes_of_dvcs_whole_dump(small):
    text, before = small
    entries = dvc_lock.LockEntries.index(text)
    for name in before["stages"]:
        after = copy.deepcopy(before)
        after["stages"][name] = _changed(after["stages"][name])
        lazy = dvc_lock.lazy_lock(entries)
        lazy["stages"].update({name: _changed(lazy["stages"].get(name, {}))})  # as DVC's dump_stages does
        assert dvc_lock.spliced(entries, lazy) == dvc_lock.dump_text(after), name


def test_an_entry_changed_in_place_is_spliced_too(small):
    text, before = small
    entries = dvc_lock.LockEntries.index(text)
    name = next(iter(before["stages"]))
    lazy = dvc_lock.lazy_lock(entries)
    lazy["stages"][name]["outs"][0]["md5"] = "0" * 32
    after = copy.deepcopy(before)
    after["stages"][name]["outs"][0]["md5"] = "0" * 32
    assert dvc_lock.spliced(entries, lazy) == dvc_lock.dump_text(after)


def test_an_unchanged_lock_is_its_own_text(small):
    text, before = small
    entries = dvc_lock.LockEntries.index(text)
    lazy = dvc_lock.lazy_lock(entries)
    for name in before["stages"]:
        lazy["stages"][name] = copy.deepcopy(before["stages"][name])
    assert dvc_lock.spliced(entries, lazy) == text


def test_new_stages_are_appended_and_several_changes_spliced(small, committed):
    text, before = small
    _, data = committed
    entries = dvc_lock.LockEntries.index(text)
    after = copy.deepcopy(before)
    lazy = dvc_lock.lazy_lock(entries)
    first, *_, last = list(after["stages"])
    extra = [name for name in data["stages"] if name not in after["stages"]][:2]
    for name in (first, last):
        after["stages"][name] = lazy["stages"][name] = _rerun(after["stages"][name])
    for name in extra:
        after["stages"][name] = lazy["stages"][name] = data["stages"][name]
    assert list(lazy["stages"]) == list(after["stages"])
    assert dvc_lock.spliced(entries, lazy) == dvc_lock.dump_text(after)


def test_other_changes_fall_back_to_dvcs_whole_dump(small):
    text, before = small
    entries = dvc_lock.LockEntries.index(text)
    first = next(iter(before["stages"]))
    removed, schema, added_key = (dvc_lock.lazy_lock(entries) for _ in range(3))
    del removed["stages"][first]
    schema["schema"] = "3.0"
    added_key["datasets"] = []
    for lazy in (removed, schema, added_key):
        assert dvc_lock.spliced(entries, lazy) is None
    expected = copy.deepcopy(before)
    del expected["stages"][first]
    assert dvc_lock.materialised(removed) == expected
    assert first not in removed["stages"] and len(removed["stages"]) == len(before["stages"]) - 1


@pytest.mark.parametrize("change", [
    lambda text, name: text.replace(f"  {name}:\n", f"  {name}:   \n", 1),  # the same data, another layout
    lambda text, name: text.replace(f"  {name}:\n", f"  '{name}':\n", 1),  # a quoted name
    lambda text, name: text.replace("stages:\n", "stages:\n# a comment\n", 1),
    lambda text, name: text + "datasets: []\n",  # another top-level key after the stages
    lambda text, name: text.replace("schema: '2.0'\n", "", 1) + "schema: '2.0'\n",
    lambda text, name: text.replace(f"  {name}:\n", "  true:\n", 1),  # a name that is not a string
])
def test_a_file_not_in_dvcs_layout_is_not_indexed_and_goes_to_dvc(tmp_path, small, change):
    text, before = small
    name = next(iter(before["stages"]))
    foreign = change(text, name)
    assert dvc_lock.LockEntries.index(foreign) is None

    def update(lock):
        stage = next(iter(lock["stages"]))
        lock["stages"][stage] = _changed(lock["stages"][stage])

    written = _written_by_both(tmp_path, foreign, update)
    assert written["study"] == written["dvc"]


def test_a_changed_entry_whose_old_text_is_not_dvcs_dump_is_not_spliced(small):
    text, before = small
    name = next(iter(before["stages"]))
    cmd = before["stages"][name]["cmd"]
    entries = dvc_lock.LockEntries.index(text.replace(f"    cmd: {cmd.split()[0]}", f"    cmd:   {cmd.split()[0]}", 1))
    assert entries is not None and entries.parse(name) == before["stages"][name]  # the same data, spaced otherwise
    lazy = dvc_lock.lazy_lock(entries)
    lazy["stages"][name] = _changed(before["stages"][name])
    assert dvc_lock.spliced(entries, lazy) is None


def test_modify_lock_writes_what_dvcs_modify_yaml_writes(tmp_path, small, committed):
    text, before = small
    _, data = committed
    new_name = next(name for name in data["stages"] if name not in before["stages"])
    changed_name = next(iter(before["stages"]))

    def update(lock):
        lock["stages"][changed_name] = _rerun(lock["stages"][changed_name])
        lock["stages"][new_name] = data["stages"][new_name]

    written = _written_by_both(tmp_path, text, update)
    for label in written:
        assert [p.name for p in (tmp_path / label).iterdir()] == ["dvc.lock"]  # no temporary file left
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


def test_a_broken_entry_read_by_the_studys_dvc_fails_with_dvcs_own_error(tmp_path):
    repo = _dvc_repo(tmp_path / "repo")
    subprocess.run([sys.executable, "-m", "dvc", "repro", "-q", "-s", "first"], cwd=repo, check=True)
    lock = repo / "dvc.lock"
    lock.write_text(lock.read_text().replace("    outs:\n", "    outs: 5\n    unknown:\n", 1))
    assert dvc_lock.LockEntries.index(lock.read_text()) is not None
    errors = {}
    for label, command in (("dvc", [sys.executable, "-m", "dvc"]), ("study", stoppable_dvc_command())):
        run = subprocess.run([*command, "status", "first"], check=False, cwd=repo, capture_output=True, text=True)
        assert run.returncode != 0, label
        errors[label] = run.stderr
    assert "dvc.lock" in errors["study"]
    assert errors["study"].splitlines()[0] == errors["dvc"].splitlines()[0]


def test_the_prelude_is_in_the_commands_the_study_runs_dvc_with():
    assert dvc_lock.PRELUDE in stoppable_dvc_command()[2]
    assert dvc_lock.PRELUDE in dvc_lock.command()[2]
    assert dvc_lock.command()[-1] == "--wait-for-lock"
