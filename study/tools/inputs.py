"""Checks of a developer tool's arguments, made before any work starts: bad input is one line and exit 2.

The tools follow the ``study`` command (study/cli.py): a problem the user can
fix raises a ``study.errors.StudyError`` whose message names the input (the
flag and its value) and the fix; ``run`` prints ``<prog>: <message>`` on
stderr and returns 2. Anything else is a bug and keeps its traceback.
Imports nothing heavy (no torch, no simulator), so a bad argument fails in a
second.
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from study.cli import EXIT_BAD_INPUT  # the study verbs' exit code for bad input, one home
from study.errors import DamagedInputError, MissingInputError, StudyError


def run(prog: str, body: Callable[[], int]) -> int:
    """``body()``, or ``prog: message`` on stderr and 2 when it raises a ``StudyError``."""
    try:
        return body()
    except StudyError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


def input_file(flag: str, path: Path, fix: str) -> Path:
    """``path`` if it is a file; else a ``StudyError`` naming ``flag`` and ``fix``."""
    if path.is_dir():
        raise StudyError(f"{flag} {path} is a directory, not a file; {fix}")
    if not path.is_file():
        raise MissingInputError(f"{flag} {path} not found; {fix}")
    return path


def input_dir(flag: str, path: Path, fix: str) -> Path:
    if path.is_file():
        raise StudyError(f"{flag} {path} is a file, not a directory; {fix}")
    if not path.is_dir():
        raise MissingInputError(f"{flag} {path} not found; {fix}")
    return path


def read_text(flag: str, path: Path, fix: str) -> str:
    input_file(flag, path, fix)
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise DamagedInputError(f"{flag} {path} cannot be read ({type(error).__name__}); {fix}") from None


def json_mapping(flag: str, path: Path, fix: str, keys: tuple[str, ...] = ()) -> dict[str, Any]:
    """The JSON object in ``path``, holding every one of ``keys``."""
    text = read_text(flag, path, fix)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise DamagedInputError(f"{flag} {path} is not JSON ({error}); {fix}") from None
    if not isinstance(data, dict):
        raise DamagedInputError(f"{flag} {path} holds a JSON {type(data).__name__}, not an object; {fix}")
    missing = [key for key in keys if key not in data]
    if missing:
        raise DamagedInputError(f"{flag} {path} has no {', '.join(repr(k) for k in missing)}; {fix}")
    return data


def yaml_mapping(flag: str, path: Path, fix: str) -> dict[str, Any]:
    """The YAML mapping in ``path`` (an empty file is an empty mapping)."""
    import yaml

    from study.config import ConfigError, parse_yaml

    text = read_text(flag, path, fix)
    try:
        data = parse_yaml(text)
    except ConfigError as error:
        raise ConfigError(f"{flag} {path}: {error}") from None
    except yaml.YAMLError as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise DamagedInputError(f"{flag} {path} is not valid YAML ({first}); {fix}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise DamagedInputError(f"{flag} {path} holds a YAML {type(data).__name__}, not a mapping; {fix}")
    return data


PARAMS_FIX = "pass the study's params.yaml (a mapping of sections) with --params, or run from the repository root"


def params(path: Path, profile: str | None = None):
    """``--params``: the raw mapping and its validated, resolved config (``study.config.resolve``)."""
    from study.config import ConfigError, resolve

    raw = yaml_mapping("--params", path, PARAMS_FIX)
    try:
        return raw, resolve(raw, profile)
    except ConfigError as error:
        raise ConfigError(f"--params {path}: {error}") from None


def model_zip(flag: str, path: Path,
              fix: str = "pass a trained stage's model.zip, e.g. results/runs/final-direct-zero-0/model.zip") -> Path:
    """A saved SB3 model: an existing zip file (SB3 itself would add ``.zip`` to a missing name)."""
    input_file(flag, path, fix)
    if not zipfile.is_zipfile(path):
        raise DamagedInputError(f"{flag} {path} is not a zip file (a damaged or foreign file); {fix}")
    return path


def output_file(flag: str, path: Path, suffix: str = "") -> Path:
    """A path a tool may write a file to: not a directory, and no file where a directory of it must be."""
    if path.is_dir() or not path.name:
        raise StudyError(f"{flag} {path} is a directory; name the file to write, e.g. {path / 'out'}{suffix}")
    blocking = next((parent for parent in path.parents if parent.exists()), None)
    if blocking is not None and not blocking.is_dir():
        raise StudyError(f"{flag} {path}: {blocking} is a file, not a directory; choose another path")
    return path


def integer(flag: str, value: int, low: int = 1) -> int:
    if value < low:
        raise StudyError(f"{flag} must be an integer >= {low}, got {value}; pass {flag} {low} or more")
    return value


def positive(flag: str, value: float, high: float | None = None) -> float:
    """A finite number above 0 (and at most ``high``)."""
    if not (math.isfinite(value) and value > 0.0 and (high is None or value <= high)):
        bound = f"in (0, {high:g}]" if high is not None else "a finite number above 0"
        raise StudyError(f"{flag} must be {bound}, got {value!r}; pass e.g. {flag} {high if high else 1:g}")
    return value


def choices(flag: str, values: list[str], valid: list[str]) -> list[str]:
    unknown = [value for value in values if value not in valid]
    if unknown:
        raise StudyError(f"{flag}: unknown {', '.join(repr(v) for v in unknown)}; valid: {', '.join(valid)}")
    return values
