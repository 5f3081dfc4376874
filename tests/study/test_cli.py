"""The CLI turns StudyError, and only it, into one message and exit 2; `study tables` stays light."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from study import cli
from study.config import ConfigError
from study.errors import DamagedInputError, MissingInputError, StudyError
from study.report.tables import MissingResultsError

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("sim", "torch", "stable_baselines3", "gymnasium", "pymunk", "study.config")


def _raising(error: BaseException):
    def handler(args):
        raise error

    return handler


def test_error_types_keep_their_builtin_bases():
    assert issubclass(MissingInputError, FileNotFoundError) and issubclass(MissingInputError, StudyError)
    assert issubclass(DamagedInputError, ValueError) and issubclass(DamagedInputError, StudyError)
    assert str(MissingInputError("x.zip not found; run y")) == "x.zip not found; run y"


@pytest.mark.parametrize("error", [StudyError("runs/x is bad; fix it"), MissingInputError("runs/x is bad; fix it"),
                                   DamagedInputError("runs/x is bad; fix it"), ConfigError("runs/x is bad; fix it")])
def test_a_study_error_is_exit_2_with_its_message(error, monkeypatch, capsys):
    monkeypatch.setattr(cli, "_tables", _raising(error))
    assert cli.main(["tables"]) == cli.EXIT_BAD_INPUT == 2
    assert capsys.readouterr().err == "study tables: runs/x is bad; fix it\n"


@pytest.mark.parametrize("error", [ValueError("a bug"), FileNotFoundError("a bug"), KeyError("a bug")])
def test_any_other_error_propagates_with_its_traceback(error, monkeypatch, capsys):
    monkeypatch.setattr(cli, "_plots", _raising(error))
    with pytest.raises(type(error), match="a bug"):
        cli.main(["plots"])
    assert "study plots:" not in capsys.readouterr().err


def test_bad_params_are_exit_2_before_the_command_runs(tmp_path, capsys):
    assert cli.main(["baseline", "--params", str(tmp_path / "nowhere.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert "nowhere.yaml not found" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_negative_seed_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as caught:
        cli.main(["train", "--variant", "final", "--approach", "direct", "--seed", "-1"])
    assert caught.value.code == 2
    assert "--seed: must be an integer >= 0" in capsys.readouterr().err


PROBE = textwrap.dedent("""
    import json, sys
    import study.cli
    after_import = sorted(m for m in {heavy!r} if m in sys.modules)
    try:
        result = study.cli.main(["tables", "--runs", "nowhere", "--out", "tables", "--metrics", "metrics.json",
                                 "--bench", "bench.json"])
        raised = None
    except Exception as error:
        result, raised = None, type(error).__name__
    after_tables = sorted(m for m in {heavy!r} if m in sys.modules)
    print(json.dumps({{"after_import": after_import, "after_tables": after_tables, "result": result,
                      "raised": raised}}))
""").format(heavy=HEAVY)


@pytest.fixture(scope="module")
def tables_probe(tmp_path_factory):
    """`study tables` with a runs directory that does not exist, in a fresh interpreter."""
    work = tmp_path_factory.mktemp("tables")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=work, env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return {**json.loads(done.stdout.splitlines()[-1]), "stderr": done.stderr, "work": work}


def test_importing_the_cli_loads_neither_the_config_nor_the_simulator_nor_torch(tables_probe):
    assert tables_probe["after_import"] == []


def test_study_tables_loads_neither_the_simulator_nor_torch(tables_probe):
    assert tables_probe["after_tables"] == []
    assert not any(tables_probe["work"].iterdir())  # wrote nothing


@pytest.mark.xfail(
    not issubclass(MissingResultsError, StudyError), strict=True,
    reason="study.report.tables.MissingResultsError is a plain FileNotFoundError, not yet a study.errors.StudyError "
           "(study/report/tables.py is converted separately)",
)
def test_study_tables_without_runs_is_a_clean_exit_2(tables_probe):
    assert tables_probe["raised"] is None
    assert tables_probe["result"] == 2
    assert "study tables: nowhere not found" in tables_probe["stderr"]


LEARNING = ("torch", "stable_baselines3", "study.learn", "study.policy")
NO_RL_PROBE = textwrap.dedent("""
    import json, sys
    import study.cli
    result = study.cli.main([{verb!r}, *{flags!r}, "--params", {params!r}, "--profile", "smoke", "--out", "out"])
    print(json.dumps({{"result": result, "loaded": sorted(m for m in {learning!r} if m in sys.modules)}}))
""")


@pytest.mark.parametrize(("verb", "flags"), [("baseline", []), ("bangbang", ["--target-velocity", "random"])])
def test_the_no_rl_stages_load_no_learning_code_nor_torch(verb, flags, tmp_path):
    probe = NO_RL_PROBE.format(verb=verb, flags=flags, params=str(ROOT / "params.yaml"), learning=LEARNING)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    done = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.splitlines()[-1])
    assert report == {"result": 0, "loaded": []}
    assert (tmp_path / "out" / "eval.json").is_file() and (tmp_path / "out" / "evaluate.complete.json").is_file()
