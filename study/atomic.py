"""Atomic writes: a temporary file beside the target, then a rename; and a stage's outputs as one unit.

An interrupted run leaves the old file or the new one, never half of one, and
no temporary file behind. ``output_set`` extends that to the several files of
one stage (a model and its curves; a log and its summary): they are staged,
moved in, then recorded in ``<kind>.complete.json``, and ``verify`` refuses a
set that does not match its record.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from study.errors import StudyError


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yield a temporary path (same folder, same suffix) that replaces ``path`` on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(descriptor)
    temporary = Path(name)
    try:
        yield temporary
        os.chmod(temporary, 0o644)  # mkstemp's 0600 is for secrets; these are results
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_bytes(path: Path, data: bytes) -> None:
    with replacing(path) as temporary:
        temporary.write_bytes(data)


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode())


# ------------------------------------------------------------------ a stage's outputs as one unit
COMPLETE_SUFFIX = ".complete.json"
"""``<kind>.complete.json``: the record of one set of outputs, written after every file of the set is in place."""
STAGING_PREFIX = ".staging-"


class IncompleteOutputsError(StudyError):
    """A stage's outputs are not the set its completion record names: a killed or foreign write."""


def file_md5(path: Path) -> str:
    digest = hashlib.md5()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _listing(directory: Path, names: Iterable[str]) -> dict[str, str]:
    """name -> md5 of each file named (a folder stands for every file under it, by relative path)."""
    listing: dict[str, str] = {}
    for name in names:
        path = directory / name
        if path.is_dir():
            for file in sorted(p for p in path.rglob("*") if p.is_file()):
                listing[file.relative_to(directory).as_posix()] = file_md5(file)
        elif path.is_file():
            listing[name] = file_md5(path)
    return listing


class OutputSet:
    """A stage's outputs written as one unit: each file staged beside the run, then moved in, then recorded.

    ``path(name)`` is where to write output ``name``: a staging folder inside the run directory, on the
    same file system. ``commit()`` moves every staged file into place and then writes
    ``<kind>.complete.json``, the md5 of every file of the set (``also`` names files or folders written in
    place before, such as training's checkpoints). A reader calls ``verify``: a kill between two
    outputs leaves files that do not match the record (or no record), and the reader refuses them
    instead of pairing a new model with an old curve.
    """

    def __init__(self, directory: Path, kind: str, also: Iterable[str] = ()) -> None:
        self.directory = directory
        self.kind = kind
        self.also = tuple(also)
        self.staging = directory / f"{STAGING_PREFIX}{kind}"
        shutil.rmtree(self.staging, ignore_errors=True)  # a killed run's leftovers: never part of a set
        self.staging.mkdir(parents=True)
        self._names: list[str] = []

    def path(self, name: str) -> Path:
        if name not in self._names:
            self._names.append(name)
        return self.staging / name

    def commit(self) -> dict[str, str]:
        missing = [name for name in self._names if not (self.staging / name).is_file()]
        if missing:
            raise RuntimeError(f"{self.kind} outputs {missing} were never written into {self.staging}")
        for name in self._names:
            os.chmod(self.staging / name, 0o644)
            os.replace(self.staging / name, self.directory / name)
        self.staging.rmdir()
        listing = _listing(self.directory, [*self._names, *self.also])
        record = {"kind": self.kind, "files": listing}
        write_text(self.directory / f"{self.kind}{COMPLETE_SUFFIX}", json.dumps(record, indent=1, sort_keys=True) + "\n")
        return listing

    def discard(self) -> None:
        shutil.rmtree(self.staging, ignore_errors=True)


@contextmanager
def output_set(directory: Path, kind: str, also: Iterable[str] = ()) -> Iterator[OutputSet]:
    """An ``OutputSet`` committed when the block ends normally; staged files discarded if it raises."""
    outputs = OutputSet(directory, kind, also)
    try:
        yield outputs
    except BaseException:
        outputs.discard()
        raise
    outputs.commit()


def verify(directory: Path, kind: str, rerun: str, only: Iterable[str] | None = None) -> None:
    """Refuse ``directory``'s ``kind`` outputs unless they are the set its completion record names.

    ``only`` limits the check to the files a reader uses (each must be in the record and match it);
    ``rerun`` is the command that writes the set again, for the message.
    """
    record_path = directory / f"{kind}{COMPLETE_SUFFIX}"
    if not record_path.is_file():
        raise IncompleteOutputsError(
            f"{directory} has no {record_path.name}: its {kind} outputs were never completed (a killed run?); "
            f"rerun {rerun}")
    try:
        files = json.loads(record_path.read_text())["files"]
        files = {str(name): str(md5) for name, md5 in files.items()}
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError) as error:
        raise IncompleteOutputsError(f"{record_path} is damaged ({error}); rerun {rerun}") from None
    names = sorted(files) if only is None else sorted(only)
    changed = [name for name in names
               if name not in files or not (directory / name).is_file() or file_md5(directory / name) != files[name]]
    if changed:
        raise IncompleteOutputsError(
            f"{directory}: {', '.join(changed[:4])}{' ...' if len(changed) > 4 else ''} "
            f"{'is' if len(changed) == 1 else 'are'} not the set {record_path.name} records "
            f"(a {kind} run killed between two outputs, or a file changed by hand); rerun {rerun}")
