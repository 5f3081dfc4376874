"""study.atomic: single files replaced atomically, and a stage's outputs as one unit that readers check."""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from study import atomic
from study.errors import StudyError

ROOT = Path(__file__).resolve().parents[2]


def _write_set(directory: Path, model: bytes, curve: bytes) -> None:
    with atomic.output_set(directory, "train") as outputs:
        outputs.path("model.zip").write_bytes(model)
        outputs.path("curve.csv").write_bytes(curve)


def test_a_committed_set_is_recorded_and_verifies(tmp_path):
    _write_set(tmp_path, b"model 1", b"curve 1")
    record = json.loads((tmp_path / "train.complete.json").read_text())
    assert record == {"kind": "train", "files": {"curve.csv": atomic.file_md5(tmp_path / "curve.csv"),
                                                 "model.zip": atomic.file_md5(tmp_path / "model.zip")}}
    atomic.verify(tmp_path, "train", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve.csv", "model.zip", "train.complete.json"]


def test_folders_written_in_place_are_part_of_the_set(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "model_1_steps.zip").write_bytes(b"c")
    with atomic.output_set(tmp_path, "train", also=["checkpoints"]) as outputs:
        outputs.path("model.zip").write_bytes(b"m")
    assert "checkpoints/model_1_steps.zip" in json.loads((tmp_path / "train.complete.json").read_text())["files"]
    (tmp_path / "checkpoints" / "model_1_steps.zip").write_bytes(b"another run's")
    with pytest.raises(atomic.IncompleteOutputsError, match="checkpoints/model_1_steps.zip is not the set"):
        atomic.verify(tmp_path, "train", "x")


def test_a_failed_block_leaves_the_previous_set_whole(tmp_path):
    _write_set(tmp_path, b"model 1", b"curve 1")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic.output_set(tmp_path, "train") as outputs:
            outputs.path("model.zip").write_bytes(b"model 2")
            raise RuntimeError("boom")
    assert (tmp_path / "model.zip").read_bytes() == b"model 1"
    atomic.verify(tmp_path, "train", "x")
    assert not any(p.name.startswith(atomic.STAGING_PREFIX) for p in tmp_path.iterdir())


def test_outputs_without_a_record_are_refused_with_the_command_to_rerun(tmp_path):
    (tmp_path / "model.zip").write_bytes(b"m")
    with pytest.raises(atomic.IncompleteOutputsError, match=r"no train.complete.json.*rerun `study train`"):
        atomic.verify(tmp_path, "train", "`study train`")
    assert issubclass(atomic.IncompleteOutputsError, StudyError)  # the CLI's exit 2


def test_only_checks_the_files_a_reader_uses(tmp_path):
    _write_set(tmp_path, b"model 1", b"curve 1")
    (tmp_path / "model.zip").unlink()
    atomic.verify(tmp_path, "train", "x", only=["curve.csv"])
    with pytest.raises(atomic.IncompleteOutputsError, match="model.zip is not the set"):
        atomic.verify(tmp_path, "train", "x")
    with pytest.raises(atomic.IncompleteOutputsError, match="evals.csv is not the set"):
        atomic.verify(tmp_path, "train", "x", only=["evals.csv"])  # not in the record


KILLED_WRITER = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from study import atomic

    directory, where = Path(sys.argv[1]), sys.argv[2]
    real_replace, calls = os.replace, []

    def replace_then_die(source, target):
        real_replace(source, target)
        calls.append(target)
        if where == "between-renames" and len(calls) == 1:
            os.kill(os.getpid(), signal.SIGKILL)

    os.replace = replace_then_die
    with atomic.output_set(directory, "train") as outputs:
        outputs.path("model.zip").write_bytes(b"model 2")
        if where == "between-writes":
            os.kill(os.getpid(), signal.SIGKILL)
        outputs.path("curve.csv").write_bytes(b"curve 2")
""")


@pytest.mark.parametrize("where", ["between-writes", "between-renames"])
def test_a_stage_killed_between_two_outputs_never_passes_as_a_set(tmp_path, where):
    _write_set(tmp_path, b"model 1", b"curve 1")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    done = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(tmp_path), where], env=env, timeout=60,
                          capture_output=True, check=False)
    assert done.returncode == -signal.SIGKILL, done.stderr
    if where == "between-writes":  # nothing of the new set is in place: the previous one is whole
        assert (tmp_path / "model.zip").read_bytes() == b"model 1"
        atomic.verify(tmp_path, "train", "x")
    else:  # the new model beside the old curve: refused, naming the stale record
        assert (tmp_path / "model.zip").read_bytes() == b"model 2"
        assert (tmp_path / "curve.csv").read_bytes() == b"curve 1"
        with pytest.raises(atomic.IncompleteOutputsError, match="model.zip is not the set train.complete.json"):
            atomic.verify(tmp_path, "train", "x")
    _write_set(tmp_path, b"model 3", b"curve 3")  # the next run starts clean over the leftovers
    atomic.verify(tmp_path, "train", "x")
    assert not any(p.name.startswith(atomic.STAGING_PREFIX) for p in tmp_path.iterdir())
