"""dvc.yaml's source ``deps`` match what each stage's ``study <verb>`` command imports.

Pure static analysis (``ast`` and ``yaml.safe_load``; no project module is imported,
DVC is not run). For each stage whose ``cmd`` is ``study <verb> ...``:

1. ``study/cli.py``'s ``build_parser()`` maps the verb to its handler
   (``<var> = commands.add_parser("<verb>", ...)`` then ``<var>.set_defaults(handler=_fn)``).
2. The command's entry points are ``study.cli`` itself (the ``study`` console script is
   ``study.cli:main``, so ``study/__init__.py`` and ``study/cli.py`` run; cli.py's defaults and
   handler code shape the stage's outputs), cli.py's module-level imports, and the imports in
   the handler's body and in the bodies of the cli.py functions it calls (e.g. ``_stage``).
3. The closure over the project packages (``sim``, ``rewards``, ``study``) counts every import
   statement anywhere in an imported module (module level and inside functions and classes),
   except inside ``if TYPE_CHECKING:`` blocks, which never run. ``from X import Y`` also counts
   ``X.Y`` when that is a module; importing ``a.b.c`` also counts ``a/__init__.py`` and
   ``a/b/__init__.py``. Third-party and stdlib imports are ignored. Not seen: imports by string
   (``importlib``, gymnasium's ``entry_point="sim.env:..."``); those modules must be imported
   by a statement somewhere too, or listed by hand.
4. The stage's source deps are its ``deps`` entries under a project package: a ``.py`` file, or
   a directory, which stands for every ``.py`` file under it. Other deps (results/, .json, ...)
   are not compared.

A stage fails on: a *missing* file (imported, not covered by its deps), an *extra* one
(declared, not imported; a directory whose files are none of them imported), or a directory
dep of which some ``.py`` files are not imported (it should then be listed file by file).
"""

from __future__ import annotations

import ast
import functools
import shlex
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("sim", "rewards", "study")
CLI_MODULE = "study.cli"


# --------------------------------------------------------------------------- the analyzer


def _is_type_checking(test: ast.expr) -> bool:
    """``TYPE_CHECKING`` or ``typing.TYPE_CHECKING`` (also ``t.TYPE_CHECKING``)."""
    if isinstance(test, ast.Name):
        return test.id == "TYPE_CHECKING"
    return isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"


def _import_nodes(nodes, *, into_functions: bool = True):
    """Every Import/ImportFrom under ``nodes``, skipping ``if TYPE_CHECKING:`` bodies and,
    unless ``into_functions``, the bodies of functions and lambdas (code that runs only when called)."""
    stack = list(nodes)[::-1]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(reversed(node.orelse))
            continue
        if not into_functions and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            # decorators and defaults run at definition time; the body does not
            stack.extend(reversed([*getattr(node, "decorator_list", []), *node.args.defaults,
                                   *[d for d in node.args.kw_defaults if d is not None]]))
            continue
        stack.extend(reversed(list(ast.iter_child_nodes(node))))


@dataclass
class ImportGraph:
    """The project's modules under ``root`` (top-level ``packages`` only) and their imports."""

    root: Path
    packages: tuple[str, ...] = PACKAGES
    _trees: dict[Path, ast.Module] = field(default_factory=dict)

    def tree(self, path: Path) -> ast.Module:
        if path not in self._trees:
            self._trees[path] = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        return self._trees[path]

    def module_file(self, name: str) -> Path | None:
        """The file of project module ``name`` (``a/b.py`` or ``a/b/__init__.py``), if any."""
        parts = name.split(".")
        if not name or parts[0] not in self.packages:
            return None
        base = self.root.joinpath(*parts)
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
        return None

    def modules_run_by_import(self, name: str) -> list[str]:
        """``import a.b.c`` runs ``a``, ``a.b`` and ``a.b.c``: those that are project modules."""
        parts = name.split(".")
        prefixes = [".".join(parts[: i + 1]) for i in range(len(parts))]
        return [p for p in prefixes if self.module_file(p) is not None]

    def _resolve_from(self, node: ast.ImportFrom, module: str, is_package: bool) -> str:
        if node.level == 0:
            return node.module or ""
        package = module.split(".") if is_package else module.split(".")[:-1]
        if node.level > 1:
            package = package[: len(package) - (node.level - 1)]
        return ".".join([*package, *([node.module] if node.module else [])])

    def imported_names(self, nodes, module: str, is_package: bool, *, into_functions: bool = True) -> set[str]:
        """Project module names that the import statements in ``nodes`` (of ``module``) import."""
        names: set[str] = set()
        for node in _import_nodes(nodes, into_functions=into_functions):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                base = self._resolve_from(node, module, is_package)
                # ``from X import Y``: Y is a submodule when X.Y is a module; else an attribute of X
                targets = [base, *(f"{base}.{a.name}" for a in node.names
                                   if a.name != "*" and self.module_file(f"{base}.{a.name}") is not None)]
            for target in targets:
                names.update(self.modules_run_by_import(target))
        return names

    def closure(self, modules, *, opaque=()) -> dict[str, Path]:
        """Every project module run by importing ``modules``: name -> file. The ``opaque``
        modules are counted but their imports are not followed."""
        seen: dict[str, Path] = {}
        todo = [m for name in modules for m in self.modules_run_by_import(name)]
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            path = self.module_file(name)
            seen[name] = path
            if name not in opaque:
                todo.extend(self.imported_names(self.tree(path).body, name, path.name == "__init__.py"))
        return seen

    def relative(self, path: Path) -> str:
        return path.relative_to(self.root).as_posix()

    def closure_files(self, modules, *, opaque=()) -> set[str]:
        return {self.relative(p) for p in self.closure(modules, opaque=opaque).values()}


def _functions(tree: ast.Module) -> dict[str, ast.FunctionDef | ast.AsyncFunctionDef]:
    return {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}


def cli_handlers(tree: ast.Module, builder: str = "build_parser") -> dict[str, str]:
    """verb -> handler function name, from ``<var> = <x>.add_parser("<verb>", ...)`` and
    ``<var>.set_defaults(handler=<fn>)`` (or the chained ``<x>.add_parser("<verb>").set_defaults(...)``)."""
    function = _functions(tree).get(builder)
    assert function is not None, f"study/cli.py has no {builder}()"

    def verb_of(call: ast.expr) -> str | None:
        if (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute) and call.func.attr == "add_parser"
                and call.args and isinstance(call.args[0], ast.Constant) and isinstance(call.args[0].value, str)):
            return call.args[0].value
        return None

    parsers: dict[str, str] = {}
    for node in ast.walk(function):
        if isinstance(node, ast.Assign) and (verb := verb_of(node.value)) is not None:
            for target in node.targets:
                if isinstance(target, ast.Name):
                    parsers[target.id] = verb
    handlers: dict[str, str] = {}
    for node in ast.walk(function):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr == "set_defaults"):
            continue
        owner = node.func.value
        verb = parsers.get(owner.id) if isinstance(owner, ast.Name) else verb_of(owner)
        for keyword in node.keywords:
            if verb is not None and keyword.arg == "handler" and isinstance(keyword.value, ast.Name):
                handlers[verb] = keyword.value.id
    return handlers


def handler_functions(tree: ast.Module, handler: str) -> list[str]:
    """The handler and the module-level functions of the same file it calls, transitively."""
    functions = _functions(tree)
    order, todo = [], [handler]
    while todo:
        name = todo.pop()
        if name in order or name not in functions:
            continue
        order.append(name)
        todo.extend(n.func.id for n in ast.walk(functions[name])
                    if isinstance(n, ast.Call) and isinstance(n.func, ast.Name))
    return order


def command_files(graph: ImportGraph, handler: str, cli_module: str = CLI_MODULE) -> set[str]:
    """The project files that running the CLI handler ``handler`` of ``cli_module`` imports."""
    cli_path = graph.module_file(cli_module)
    tree = graph.tree(cli_path)
    is_package = cli_path.name == "__init__.py"
    roots = set(graph.modules_run_by_import(cli_module))
    roots |= graph.imported_names(tree.body, cli_module, is_package, into_functions=False)
    functions = _functions(tree)
    assert handler in functions, f"{graph.relative(cli_path)} has no function {handler}"
    for name in handler_functions(tree, handler):
        roots |= graph.imported_names(functions[name].body, cli_module, is_package)
    # cli.py's imports were read above (module level and this handler only): an import of
    # study.cli met further on must not pull in every other handler's imports
    return graph.closure_files(roots, opaque={cli_module})


@dataclass
class DepsReport:
    missing: list[str]  # imported, not covered by the deps
    extra: list[str]  # declared (a file, or a directory none of whose files is imported), not imported
    partial_dirs: dict[str, list[str]]  # directory dep -> its .py files that are not imported

    @property
    def ok(self) -> bool:
        return not (self.missing or self.extra or self.partial_dirs)


def source_deps(deps, root: Path, packages=PACKAGES) -> tuple[set[str], set[str]]:
    """(files, directories) among ``deps`` that are project source paths."""
    files, dirs = set(), set()
    for dep in deps or []:
        if isinstance(dep, dict):  # ``- path: {options}``
            dep = next(iter(dep))
        dep = str(dep)
        if "${" in dep:
            continue
        path = PurePosixPath(dep)
        if not path.parts or path.parts[0] not in packages:
            continue
        if path.suffix == ".py":
            files.add(path.as_posix())
        elif (root / path).is_dir():
            dirs.add(path.as_posix())
    return files, dirs


def compare(imported: set[str], deps, root: Path, packages=PACKAGES) -> DepsReport:
    files, dirs = source_deps(deps, root, packages)
    dir_files = {d: {p.relative_to(root).as_posix() for p in (root / d).rglob("*.py")} for d in dirs}
    covered = files.union(*dir_files.values())
    missing = sorted(imported - covered)
    extra = sorted(files - imported) + sorted(d + "/" for d, fs in dir_files.items() if not fs & imported)
    partial = {d: sorted(fs - imported) for d, fs in sorted(dir_files.items()) if fs & imported and fs - imported}
    return DepsReport(missing, extra, partial)


def format_report(stage: str, verb: str, handler: str, imported: set[str], report: DepsReport) -> str:
    lines = [f"stage {stage!r} (study {verb} -> {CLI_MODULE}:{handler}): its source deps do not match its imports"]
    if report.missing:
        lines.append("  missing (imported, not covered by deps):")
        lines += [f"    {p}" for p in report.missing]
    if report.extra:
        lines.append("  extra (in deps, not imported):")
        lines += [f"    {p}" for p in report.extra]
    if report.partial_dirs:
        lines.append("  directory deps with files that are not imported (list the imported ones file by file):")
        lines += [f"    {d}: not imported: {', '.join(fs)}" for d, fs in report.partial_dirs.items()]
    lines.append(f"  the command imports ({len(imported)} files): {', '.join(sorted(imported))}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- dvc.yaml


def _study_verb(cmd) -> str | None:
    commands = cmd if isinstance(cmd, list) else [cmd]
    for command in commands:
        words = shlex.split(str(command))[:2]
        if len(words) == 2 and words[0] == "study":
            return words[1]
    return None


def _stages() -> dict[str, dict]:
    """dvc.yaml's stages; a ``foreach`` stage's body is its ``do``."""
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text(encoding="utf-8"))["stages"]
    return {name: stage.get("do", stage) for name, stage in stages.items()}


@functools.lru_cache(maxsize=None)
def _project() -> tuple[ImportGraph, dict[str, str]]:
    """The project's import graph (files parsed once for all stages) and cli.py's verb -> handler."""
    graph = ImportGraph(ROOT)
    return graph, cli_handlers(graph.tree(graph.module_file(CLI_MODULE)))


STAGES = {name: stage for name, stage in _stages().items() if _study_verb(stage.get("cmd", "")) is not None}


def test_dvc_yaml_has_study_stages():
    verbs = {_study_verb(stage["cmd"]) for stage in STAGES.values()}
    assert verbs == {"train", "evaluate", "baseline", "bangbang", "bestknown", "tables", "plots"}, verbs


@pytest.mark.parametrize("stage_name", sorted(STAGES))
def test_stage_deps_match_what_its_command_imports(stage_name):
    stage = STAGES[stage_name]
    verb = _study_verb(stage["cmd"])
    graph, handlers = _project()
    assert verb in handlers, f"stage {stage_name!r}: study/cli.py has no subcommand {verb!r} (has {sorted(handlers)})"
    imported = command_files(graph, handlers[verb])
    report = compare(imported, stage.get("deps"), ROOT)
    assert report.ok, format_report(stage_name, verb, handlers[verb], imported, report)


# --------------------------------------------------------------------------- the analyzer's own test


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text, encoding="utf-8")


def test_analyzer_on_a_synthetic_package(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/cli.py": (
            "import os\n"
            "from pkg import base\n"
            "def _helper():\n    from pkg.helped import h\n"
            "def _run(args):\n    from pkg.lazy import thing\n    return _helper()\n"
            "def _other(args):\n    from pkg import unused\n"
            "def build_parser():\n"
            "    commands = object()\n"
            "    run = commands.add_parser('run', help='x')\n"
            "    run.set_defaults(handler=_run)\n"
            "    commands.add_parser('other').set_defaults(handler=_other)\n"
        ),
        "pkg/base.py": "import json\n",
        "pkg/helped.py": "h = 1\n",
        "pkg/lazy.py": "thing = 1\ndef f():\n    from pkg import sub_a, attr_mod\n",  # function-level import
        "pkg/sub_a.py": "from pkg.attr_mod import value\nimport pkg.deep.leaf\n",
        "pkg/attr_mod.py": (
            "from typing import TYPE_CHECKING\nvalue = 1\n"
            "if TYPE_CHECKING:\n    from pkg import typing_only\nelse:\n    from . import relative\n"
        ),
        "pkg/relative.py": "",
        "pkg/typing_only.py": "",
        "pkg/unused.py": "",
        "pkg/deep/__init__.py": "",
        "pkg/deep/leaf.py": "",
        "pkg/deep/orphan.py": "",
    })
    graph = ImportGraph(tmp_path, packages=("pkg",))
    tree = graph.tree(graph.module_file("pkg.cli"))
    assert cli_handlers(tree) == {"run": "_run", "other": "_other"}

    imported = command_files(graph, "_run", cli_module="pkg.cli")
    assert imported == {
        "pkg/__init__.py", "pkg/cli.py", "pkg/base.py",
        "pkg/helped.py",  # in a cli function the handler calls
        "pkg/lazy.py",  # lazy import in the handler
        "pkg/sub_a.py", "pkg/attr_mod.py",  # `from pkg import submodule`, inside a function
        "pkg/relative.py",  # `from . import x`, in the else of `if TYPE_CHECKING`
        "pkg/deep/__init__.py", "pkg/deep/leaf.py",  # `import a.b.c` runs a/b/__init__.py
    }  # not typing_only.py (TYPE_CHECKING), unused.py (another handler), deep/orphan.py

    deps = ["results/x.json", "pkg/cli.py", "pkg/unused.py", "pkg/deep", "pkg/base.py", "${item.x}/model.zip"]
    report = compare(imported, deps, tmp_path, packages=("pkg",))
    assert report.missing == sorted(imported - {"pkg/cli.py", "pkg/base.py", "pkg/deep/__init__.py",
                                                "pkg/deep/leaf.py"})
    assert report.extra == ["pkg/unused.py"]
    assert report.partial_dirs == {"pkg/deep": ["pkg/deep/orphan.py"]}
    assert compare({"pkg/cli.py"}, ["pkg/deep"], tmp_path, ("pkg",)).extra == ["pkg/deep/"]
    assert compare(imported, sorted(imported), tmp_path, ("pkg",)).ok
