"""sim's physics knows nothing of gymnasium, the study's rewards or training."""

import ast
from pathlib import Path

import pytest

SIM = Path(__file__).resolve().parents[2] / "sim"
PHYSICS = ["entities", "field", "geometry", "robot", "world", "free_flight", "control", "reward"]
FORBIDDEN = {"gymnasium", "gym", "rewards", "study", "stable_baselines3", "torch"}


def imported_roots(path: Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize("module", PHYSICS)
def test_physics_module_imports_nothing_above_it(module):
    assert not imported_roots(SIM / f"{module}.py") & FORBIDDEN


def test_no_sim_module_imports_rewards_or_training():
    for path in SIM.glob("*.py"):
        assert not imported_roots(path) & {"rewards", "study", "stable_baselines3", "torch"}, path


def test_the_environments_options_are_plain_values():
    # sim.observation and sim.action build gymnasium spaces; the options they are built from need none.
    assert not imported_roots(SIM / "options.py") & FORBIDDEN
