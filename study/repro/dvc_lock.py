"""``dvc.lock``'s update at a fraction of DVC's cost, to the same bytes: ``install()`` in the DVC process.

After every stage it runs, DVC records the stage in ``dvc.lock`` through
``dvc.utils.serialize.modify_yaml``: it parses the whole file with ruamel.yaml's
round-trip loader (pure Python; it keeps comments and styles, which a lock file
written by DVC does not have), updates the stage's entry and dumps the whole
file again with ruamel's pure-Python emitter. For the default study's lock
(about 1.4 MB) that is most of every ``dvc repro -s`` call: 15-16 s of CPU
for a stage whose command takes none, 12.6 s of it the record, two thirds of
that the round-trip parse (``python -m study.repro.overhead``); the study
makes 193 such calls.

``install()`` replaces ``modify_yaml`` in ``dvc.dvcfile`` (the lock file's
writer) with ``modify_lock``, which for a file named ``dvc.lock``

1. parses it with DVC's own safe parse (ruamel's C loader: plain dicts, lists and
   scalars, which DVC's emitter writes back to the same bytes: a lock file
   written by DVC is a fixed point of safe parse and dump, tested on the
   committed one);
2. after DVC has updated the parsed data, writes only what changed: each
   changed stage's entry, dumped alone by DVC's emitter at its own indentation,
   replaces the old entry's text, and each new stage's entry is appended
   (``spliced``); anything else (a removed stage, a changed top-level key, a
   file not in DVC's layout) falls back to DVC's whole dump;
3. parses the result again (C loader) and writes DVC's whole dump instead if
   it does not give the updated data, so a splice can never record other
   content than DVC would;
4. replaces the file atomically (a temporary file beside it, then a rename),
   where DVC truncates it and writes in place.

Every other file (``dvc.yaml``, ``params.yaml``, whose comments matter) goes
through DVC's own ``modify_yaml``. The local backend's and the Ray driver's DVC
processes call ``install()`` (``command()``, ``study.repro.processes``); a plain
``dvc repro`` runs DVC as it is, and writes the same file.
"""

from __future__ import annotations

import copy
import io
import os
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from study import atomic

LOCK_NAME = "dvc.lock"
STAGES_KEY = "stages"
ENTRY_INDENT = "  "
"""DVC's emitter indents a mapping's entries by two spaces: a stage's entry starts at the line ``  <name>:``."""

PRELUDE = "from study.repro import dvc_lock; dvc_lock.install()"
"""The line a ``python -c`` DVC process runs before ``dvc.cli.main``."""


def dump_text(data: Any) -> str:
    """``data`` as DVC writes a YAML file (its own emitter and settings)."""
    from dvc.utils.serialize._yaml import _dump

    stream = io.StringIO()
    _dump(data, stream)
    return stream.getvalue()


def entry_text(name: str, entry: Any) -> str:
    """One stage's entry as it stands in DVC's dump of the lock file: dumped under ``stages:`` (so at its own
    indentation, which decides where long values fold), without that first line."""
    text = dump_text({STAGES_KEY: {name: entry}})
    header = f"{STAGES_KEY}:\n"
    if not text.startswith(header):  # pragma: no cover - DVC's emitter writes the key first
        raise ValueError(f"unexpected dump of stage {name!r}: {text[:60]!r}")
    return text[len(header):]


def _find_entry(text: str, block: str) -> int | None:
    """Where ``block`` (a stage's whole entry) stands in ``text`` exactly once, starting a line and followed by
    the end of the file or a line at the entries' indentation or less; None otherwise."""
    found = None
    start = text.find(block)
    while start != -1:
        end = start + len(block)
        starts_line = start == 0 or text[start - 1] == "\n"
        ends_entry = not text.startswith(ENTRY_INDENT + " ", end)  # a deeper line would continue the entry
        if starts_line and ends_entry:
            if found is not None:
                return None
            found = start
        start = text.find(block, start + 1)
    return found


def spliced(text: str, before: Mapping[str, Any], after: Mapping[str, Any]) -> str | None:
    """``text`` (DVC's dump of ``before``) changed into DVC's dump of ``after`` by replacing the entries of the
    stages whose entries changed and appending the new stages' entries; None where ``after`` differs from
    ``before`` otherwise (a stage removed or moved, a top-level key other than ``stages`` changed, ``stages`` not
    the file's last key) or an entry's text is not found where DVC's emitter would have put it."""
    if not before or list(before) != list(after) or list(after)[-1] != STAGES_KEY or not text.endswith("\n"):
        return None
    if any(before[key] != after[key] for key in after if key != STAGES_KEY):
        return None
    old, new = before[STAGES_KEY], after[STAGES_KEY]
    if not isinstance(old, Mapping) or not isinstance(new, Mapping) or list(new)[:len(old)] != list(old):
        return None
    for name in old:
        if old[name] == new[name]:
            continue
        block = entry_text(name, old[name])
        start = _find_entry(text, block)
        if start is None:
            return None
        text = text[:start] + entry_text(name, new[name]) + text[start + len(block):]
    added = [name for name in new if name not in old]
    return text + "".join(entry_text(name, new[name]) for name in added)


def updated_text(text: str, before: Mapping[str, Any], after: Any) -> str:
    """The lock file's new text for ``after``: the splice where it gives exactly ``after`` back, else DVC's whole
    dump."""
    from dvc.utils.serialize._yaml import parse_yaml

    if isinstance(after, Mapping) and isinstance(before, Mapping):
        candidate = spliced(text, before, after)
        if candidate is not None and parse_yaml(candidate, LOCK_NAME) == after:
            return candidate
    return dump_text(after)


def _read(path: str, fs: Any) -> str | None:
    exists = fs.exists(path) if fs is not None else os.path.exists(path)
    if not exists:
        return None
    open_file = fs.open if fs is not None else open
    with open_file(path, encoding="utf-8") as handle:
        return handle.read()


def _is_local(fs: Any) -> bool:
    return fs is None or getattr(fs, "protocol", None) in ("local", "file", ("file", "local"))


@contextmanager
def modify_lock(path: Any, fs: Any = None) -> Iterator[Any]:
    """``dvc.utils.serialize.modify_yaml`` for ``dvc.lock`` (see the module's docstring); other files go to DVC's."""
    from dvc.utils.serialize import _yaml

    path = os.fspath(path)
    if Path(path).name != LOCK_NAME:
        with _yaml.modify_yaml(path, fs=fs) as data:
            yield data
        return
    text = _read(path, fs)
    data = _yaml.parse_yaml(text, path) if text is not None else {}
    before = copy.deepcopy(data)
    yield data
    new_text = updated_text(text, before, data) if text is not None else dump_text(data)
    if new_text == text:
        return
    if _is_local(fs):
        atomic.write_text(Path(path), new_text)
    else:  # a non-local filesystem: as DVC writes it
        with fs.open(path, "w+", encoding="utf-8") as handle:
            handle.write(new_text)


def install() -> None:
    """Make this process's DVC record stages through ``modify_lock`` (the lock file's writer in ``dvc.dvcfile``)."""
    import dvc.dvcfile

    dvc.dvcfile.modify_yaml = modify_lock


def command() -> list[str]:
    """DVC through this interpreter with ``install()`` applied, waiting for the repository lock instead of failing
    on it: the Ray driver's stage calls."""
    return [sys.executable, "-c", "\n".join([
        PRELUDE, "import sys", "from dvc.cli import main", "sys.exit(main(sys.argv[1:]))"]), "--wait-for-lock"]
