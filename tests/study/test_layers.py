"""The rooms' layering, read from the source: which room may import which, and no private names across modules.

Static (``ast``), every import statement counted, function-level ones included (a lazy import is still a
dependency). The rooms, lowest first:

* ``sim`` imports neither ``rewards`` nor ``study``; ``rewards`` no ``study``;
* ``study``'s core (its top-level modules but ``cli``) imports only the core;
* ``policy`` the core; ``learn`` the core and ``policy``; ``scoring`` the core and ``policy``, never
  ``learn``; ``report`` the core and ``scoring``'s outputs (its log reader), never ``learn`` or ``policy``;
* ``tools`` and ``cli`` anything; ``repro`` the core, itself and ``tools``' input checks.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROJECT = ("sim", "rewards", "study")
ALLOWED = {
    "sim": {"sim"},
    "rewards": {"sim", "rewards"},
    "study.core": {"sim", "rewards", "study.core"},
    "study.policy": {"sim", "rewards", "study.core", "study.policy"},
    "study.learn": {"sim", "rewards", "study.core", "study.policy", "study.learn"},
    "study.scoring": {"sim", "rewards", "study.core", "study.policy", "study.scoring"},
    "study.report": {"sim", "study.core", "study.scoring", "study.report"},
    "study.repro": {"study.core", "study.repro", "study.tools"},
}
UNRESTRICTED = {"study.tools", "study.cli"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def room(module: str) -> str:
    parts = module.split(".")
    if parts[0] != "study":
        return parts[0]
    if module in ("study.cli", "study.__main__"):  # the entry points import every handler
        return "study.cli"
    if len(parts) > 1 and (ROOT / "study" / parts[1]).is_dir():
        return f"study.{parts[1]}"
    return "study.core"


def _imports(path: Path, module: str):
    """(imported project module, names taken from it, line) for every import statement in the file."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            yield base, [alias.name for alias in node.names], node.lineno


SOURCES = sorted(p for package in PROJECT for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_a_module_imports_only_the_rooms_below_it_and_no_private_name(path):
    module = _module_name(path)
    own = room(module)
    problems = []
    for imported, names, line in _imports(path, module):
        if imported.split(".")[0] not in PROJECT:
            continue
        targets = [imported] + [f"{imported}.{n}" for n in names if (ROOT / Path(*f"{imported}.{n}".split("."))).is_dir()
                                or (ROOT / Path(*f"{imported}.{n}".split("."))).with_suffix(".py").is_file()]
        target_room = room(targets[-1] if len(targets) > 1 else targets[0])
        if own not in UNRESTRICTED and target_room not in ALLOWED[own] and target_room != own:
            problems.append(f"line {line}: {own} imports {targets[-1]} ({target_room})")
        private = [n for n in names if n.startswith("_") and not n.startswith("__")]
        if private and imported != module:
            problems.append(f"line {line}: imports private {', '.join(private)} of {imported}")
    assert not problems, f"{path.relative_to(ROOT)}:\n  " + "\n  ".join(problems)


def test_the_rule_sees_a_lazy_import_and_a_private_name(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from study.learn.train import _resume\n")
    found = list(_imports(source, "study.scoring.m"))
    assert found == [("study.learn.train", ["_resume"], 2)]
    assert room("study.learn.train") == "study.learn" and room("study.stage") == "study.core"
    assert "study.learn" not in ALLOWED["study.scoring"]
