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

Before that, DVC reads the whole lock with its safe parse (ruamel's C loader,
whose constructor is still Python: about 1.5 s for that file) and checks it
against its schema, to find one stage's entry. ``install()`` patches both in
the DVC process, for a local ``dvc.lock`` in DVC's own layout (``LockEntries``:
``schema: '2.0'``, ``stages:``, then one block per stage starting at a line
``  <name>:``):

1. reading (``load_lock``, in place of ``Lockfile._load_yaml``): the text is
   indexed by those lines, and a stage's entry is parsed and checked against
   DVC's schema for one entry when DVC first reads it (``LazyStages``); an
   entry that fails either makes DVC's own whole load raise DVC's own error.
   An entry DVC never reads is never checked, where DVC's own load would reject
   a damaged one of any stage;
2. recording (``modify_lock``, in place of ``modify_yaml``): DVC updates the
   same kind of lazy data, and only what changed is written (``spliced``): each
   changed stage's block is replaced by DVC's emitter's dump of its new entry
   at its own indentation, each new stage's block appended. DVC's whole dump of
   that data would give the same bytes: a lock file written by DVC is a fixed
   point of its safe parse and dump (tested on the committed one), and a splice
   is refused, and DVC's whole dump written instead, where a changed entry's old
   block is not DVC's dump of it, a new block does not parse back to its entry,
   a stage was removed or a top-level key changed;
3. the file is replaced atomically (a temporary file beside it, then a
   rename), where DVC truncates it and writes in place.

A lock in any other layout, and every other file (``dvc.yaml``, ``params.yaml``,
whose comments matter), goes through DVC's own code. The local backend's and
the Ray driver's DVC processes call ``install()`` (``command()``,
``study.repro.processes``); a plain ``dvc repro`` runs DVC as it is, and writes
the same file.
"""

from __future__ import annotations

import io
import os
import re
import sys
from collections.abc import Callable, Iterator, MutableMapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from study import atomic

LOCK_NAME = "dvc.lock"
STAGES_KEY = "stages"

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


class LockEntries:
    """A ``dvc.lock`` text in DVC's layout and where each stage's entry stands in it; ``index`` returns None for
    any other text.

    DVC's layout: the line ``schema: '2.0'``, the line ``stages:``, then each stage's entry, which starts at a
    line ``  <name>:`` (two spaces) and runs to the next such line or the end; every other line is deeper (a
    mapping's values, a folded command's continuation, a list). A name must be a plain YAML scalar that reads as
    that string.
    """

    def __init__(self, text: str, spans: dict[str, tuple[int, int]]) -> None:
        self.text = text
        self.spans = spans

    @classmethod
    def index(cls, text: str) -> LockEntries | None:
        if not text.startswith(LAYOUT_HEADER) or not text.endswith("\n"):
            return None
        if _SHALLOW_LINE.search(text, len(LAYOUT_HEADER) - 1) is not None:
            return None  # a line at less than the entries' indentation: another key, a comment, a blank line
        starts = [match.start() for match in _ENTRY_LINE.finditer(text, len(LAYOUT_HEADER))]
        if not starts or starts[0] != len(LAYOUT_HEADER):  # no stage, or a deeper line before the first
            return None
        spans: dict[str, tuple[int, int]] = {}
        for start, end in zip(starts, [*starts[1:], len(text)]):
            match = _ENTRY_NAME.match(text, start)
            if match is None or match.group(1).lower() in _NOT_STRINGS or match.group(1) in spans:
                return None
            spans[match.group(1)] = (start, end)
        return cls(text, spans)

    def block(self, name: str) -> str:
        start, end = self.spans[name]
        return self.text[start:end]

    def parse(self, name: str) -> Any:
        """The stage's entry as DVC's safe parse of the whole file gives it (its block parsed under ``stages:``)."""
        return parse_entry(name, self.block(name))


LAYOUT_HEADER = "schema: '2.0'\nstages:\n"
"""DVC's lock file starts so; its emitter then indents each stage's entry by two spaces (``  <name>:``)."""
_SHALLOW_LINE = re.compile(r"\n(?!  |\Z)")
_ENTRY_LINE = re.compile(r"^  (?! )", re.MULTILINE)
_ENTRY_NAME = re.compile(r"  ([A-Za-z_][A-Za-z0-9_@.\-]*):\n")
_NOT_STRINGS = {"true", "false", "null", "yes", "no", "on", "off", "y", "n"}
"""Plain scalars that some YAML resolver reads as a boolean or null: such a name DVC would have quoted."""


class EntryError(ValueError):
    """A stage's entry in dvc.lock does not parse to one entry of that name."""


def parse_entry(name: str, block: str) -> Any:
    from dvc.utils.serialize._yaml import parse_yaml

    parsed = parse_yaml(f"{STAGES_KEY}:\n{block}", LOCK_NAME)
    stages = parsed.get(STAGES_KEY) if isinstance(parsed, dict) else None
    if not isinstance(stages, dict) or list(stages) != [name]:
        raise EntryError(f"the entry of {name!r} in {LOCK_NAME} does not parse to one entry of that name")
    return stages[name]


class LazyStages(MutableMapping):
    """The ``stages`` mapping of a lock file in DVC's layout, each entry parsed (and checked by ``check``) when
    first read; assignments and new stages are kept apart from the text."""

    def __init__(self, entries: LockEntries, check: Callable[[str, Any], None] | None = None) -> None:
        self.entries = entries
        self.check = check
        self.names = list(entries.spans)
        self.read: dict[str, Any] = {}
        """The entries read so far, as handed out (a caller may have changed them in place)."""
        self.assigned: dict[str, Any] = {}
        self.gone: set[str] = set()
        """The names deleted: a change ``spliced`` leaves to DVC's whole dump."""

    def __getitem__(self, name: str) -> Any:
        if name in self.assigned:
            return self.assigned[name]
        if name not in self.read:
            if name not in self.entries.spans:
                raise KeyError(name)
            entry = self.entries.parse(name)
            if self.check is not None:
                self.check(name, entry)
            self.read[name] = entry
        return self.read[name]

    def __setitem__(self, name: str, entry: Any) -> None:
        if name not in self:
            self.names.append(name)
        self.assigned[name] = entry

    def __delitem__(self, name: str) -> None:
        self[name]  # a KeyError for a name not there
        self.names.remove(name)
        self.assigned.pop(name, None)
        self.read.pop(name, None)
        self.gone.add(name)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self.names))

    def __len__(self) -> int:
        return len(self.names)

    def __contains__(self, name: object) -> bool:
        return name in self.assigned or (name in self.entries.spans and name not in self.gone)

    def touched(self) -> list[str]:
        """The names whose entries may differ from the text: read (and so perhaps changed in place) or assigned."""
        return [name for name in self.names if name in self.read or name in self.assigned]


def lazy_lock(entries: LockEntries, check: Callable[[str, Any], None] | None = None) -> dict[str, Any]:
    """The lock file's data as DVC's safe parse gives it, with ``stages`` a ``LazyStages``."""
    return {"schema": "2.0", STAGES_KEY: LazyStages(entries, check)}


def materialised(data: Any) -> Any:
    """``data`` with every ``LazyStages`` read into a plain dict (every entry parsed)."""
    if isinstance(data, dict):
        return {key: ({name: value[name] for name in value} if isinstance(value, LazyStages) else value)
                for key, value in data.items()}
    return data


def spliced(entries: LockEntries, data: Any) -> str | None:
    """The lock file's text for ``data`` (``lazy_lock(entries)`` as its caller left it): the text with each changed
    stage's entry replaced by DVC's dump of it and each new stage's entry appended, which is DVC's whole dump of
    ``data`` wherever the text is (a lock file written by DVC is a fixed point of its safe parse and dump); None
    where ``data`` changed otherwise (a stage removed, a top-level key added or changed), or where a changed entry's
    old text is not DVC's dump of it, or its new text does not parse back to it."""
    stages = data.get(STAGES_KEY) if isinstance(data, dict) else None
    if not isinstance(stages, LazyStages) or stages.entries is not entries or stages.gone:
        return None
    if list(data) != ["schema", STAGES_KEY] or data["schema"] != "2.0":
        return None
    replacements: list[tuple[int, int, str]] = []
    for name in stages.touched():
        if name not in entries.spans:
            continue
        entry, old = stages[name], entries.parse(name)
        if entry == old:
            continue
        if entries.block(name) != entry_text(name, old):
            return None
        block = entry_text(name, entry)
        if parse_entry(name, block) != entry:
            return None
        replacements.append((*entries.spans[name], block))
    text = entries.text
    for start, end, block in sorted(replacements, reverse=True):
        text = text[:start] + block + text[end:]
    for name in stages.names:
        if name not in entries.spans:
            block = entry_text(name, stages[name])
            if parse_entry(name, block) != stages[name]:
                return None
            text += block
    return text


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
    """``dvc.utils.serialize.modify_yaml`` for ``dvc.lock`` in DVC's layout (see the module's docstring); any other
    file, or a lock file in another layout, goes to DVC's."""
    from dvc.utils.serialize import _yaml

    path = os.fspath(path)
    text = _read(path, fs) if Path(path).name == LOCK_NAME else None
    entries = LockEntries.index(text) if text is not None else None
    if entries is None:
        if Path(path).name == LOCK_NAME and text is None:  # a new lock: DVC's dump of what DVC puts in
            data: dict[str, Any] = {}
            yield data
            _write(path, fs, dump_text(data))
            return
        with _yaml.modify_yaml(path, fs=fs) as data:
            yield data
        return
    data = lazy_lock(entries)
    yield data
    new_text = spliced(entries, data)
    if new_text is None:
        new_text = dump_text(materialised(data))
    if new_text != text:
        _write(path, fs, new_text)


def _write(path: str, fs: Any, text: str) -> None:
    if _is_local(fs):
        atomic.write_text(Path(path), text)
    else:  # a non-local filesystem: as DVC writes it
        with fs.open(path, "w+", encoding="utf-8") as handle:
            handle.write(text)


def load_lock(lockfile: Any, original: Callable[..., tuple[Any, str]], **kwargs: Any) -> tuple[Any, str]:
    """``dvc.dvcfile.Lockfile._load_yaml`` for a local ``dvc.lock`` in DVC's layout: the data with its stages'
    entries parsed and checked against DVC's schema for a lock entry when first read; DVC's own (a whole parse and
    check) for anything else. Where an entry is broken, DVC's own load of the file raises DVC's own error."""
    path = os.fspath(lockfile.path)
    fs = lockfile.repo.fs
    if kwargs.get("round_trip") or Path(path).name != LOCK_NAME or not _is_local(fs):
        return original(lockfile, **kwargs)
    text = _read(path, fs)
    entries = LockEntries.index(text) if text is not None else None
    if entries is None:
        return original(lockfile, **kwargs)

    def check(name: str, entry: Any) -> None:
        from dvc.schema import COMPILED_LOCK_FILE_STAGE_SCHEMA
        from voluptuous import Invalid

        try:
            COMPILED_LOCK_FILE_STAGE_SCHEMA(entry)
        except Invalid:
            original(lockfile, **kwargs)  # DVC's own error, naming the line
            raise EntryError(f"the entry of {name!r} in {path} is not a lock entry; run `dvc repro` again") from None

    return lazy_lock(entries, check), text


def install() -> None:
    """Make this process's DVC record stages through ``modify_lock`` (the lock file's writer in ``dvc.dvcfile``)
    and read ``dvc.lock`` through ``load_lock``."""
    import dvc.dvcfile

    dvc.dvcfile.modify_yaml = modify_lock
    lockfile = dvc.dvcfile.Lockfile
    if not getattr(lockfile._load_yaml, "study_lazy", False):
        original = lockfile._load_yaml

        def _load_yaml(self, **kwargs):
            return load_lock(self, original, **kwargs)

        _load_yaml.study_lazy = True
        lockfile._load_yaml = _load_yaml


def command() -> list[str]:
    """DVC through this interpreter with ``install()`` applied, waiting for the repository lock instead of failing
    on it: the Ray driver's stage calls."""
    return [sys.executable, "-c", "\n".join([
        PRELUDE, "import sys", "from dvc.cli import main", "sys.exit(main(sys.argv[1:]))"]), "--wait-for-lock"]
