"""What DVC says about the stages: their commands, inputs, outputs, order and staleness.

Only the driver (the checkout that runs ``study repro``) reads DVC; workers see plain
files. Everything here goes through DVC's own Python API (``dvc.repo.Repo``): the DAG is
``Repo.index.graph`` and a stage is stale when ``Repo.status`` reports any change for it,
exactly what ``dvc status`` prints.
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from study.errors import StudyError


@dataclass(frozen=True)
class StagePlan:
    """One DVC stage as the backends need it."""

    name: str
    """DVC's address, e.g. ``train@final-direct-0``."""
    cmd: str
    """The stage's command, as dvc.yaml resolves it."""
    deps: tuple[str, ...]
    """Input paths relative to the repository root (files or directories), params files included."""
    outs: tuple[str, ...]
    """Output paths relative to the repository root."""
    upstream: tuple[str, ...]
    """Names of the stages whose outputs this stage reads."""

    @property
    def log_name(self) -> str:
        """``results/logs/<log_name>.log``: the stage name with ``@`` made file-safe."""
        return self.name.replace("@", "_")


@contextmanager
def open_repo(root: Path):
    """DVC's ``Repo`` at ``root``, opened from there: DVC names stages and resolves targets relative to the
    working directory."""
    os.environ.setdefault("DVC_NO_ANALYTICS", "1")
    logging.getLogger("dvc").setLevel(logging.WARNING)  # "Updating lock file" per stage would break the progress bar
    from dvc.repo import Repo

    previous = Path.cwd()
    os.chdir(root)
    try:
        try:
            repo = Repo(".")
        except Exception as error:  # noqa: BLE001 - DVC's NotDvcRepoError and friends
            raise StudyError(f"{Path(root).resolve()} is not a DVC repository ({error}); run study repro from the "
                             "project root") from None
        with repo:
            yield repo
    finally:
        os.chdir(previous)


def load_stages(root: Path = Path(".")) -> dict[str, StagePlan]:
    """Every stage of dvc.yaml in dvc.yaml's order, except that each stage follows its upstream stages."""
    with open_repo(root) as repo:
        graph = repo.index.graph  # an edge runs from a stage to a stage it depends on
        plans: dict[str, StagePlan] = {}

        def visit(stage) -> None:
            if stage.addressing in plans or not getattr(stage, "cmd", None):  # .dvc files: nothing to run
                return
            upstream = [up for up in graph.successors(stage) if getattr(up, "cmd", None)]
            for up in upstream:
                visit(up)
            plans[stage.addressing] = StagePlan(
                name=stage.addressing,
                cmd=stage.cmd if isinstance(stage.cmd, str) else " && ".join(stage.cmd),
                deps=tuple(sorted({str(dep.def_path) for dep in stage.deps})),
                outs=tuple(str(out.def_path) for out in stage.outs),
                upstream=tuple(sorted(up.addressing for up in upstream)),
            )

        for stage in repo.index.stages:
            visit(stage)
    return plans


def closure(plans: dict[str, StagePlan], targets: list[str]) -> dict[str, StagePlan]:
    """The targets and every stage upstream of them (all stages when no target is named), in DAG order."""
    if not targets:
        return dict(plans)
    unknown = [name for name in targets if name not in plans]
    if unknown:
        raise StudyError(f"no stage named {', '.join(unknown)} in dvc.yaml; `dvc stage list` lists them")
    wanted: set[str] = set()
    stack = list(targets)
    while stack:
        name = stack.pop()
        if name not in wanted:
            wanted.add(name)
            stack.extend(plans[name].upstream)
    return {name: plan for name, plan in plans.items() if name in wanted}


def stale(root: Path, names: list[str]) -> set[str]:
    """The stages among ``names`` that ``dvc status`` reports changed (deps, outs, params or command)."""
    if not names:
        return set()
    with open_repo(root) as repo:
        status = repo.status(targets=list(names))
    return {name for name, changes in status.items() if changes and name in names}
