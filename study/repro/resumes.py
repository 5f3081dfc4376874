"""Training stages that resumed from a checkpoint, found in their logs and named at the end of a study run.

A training killed part-way (SIGKILL, a lost machine, the end of a session) resumes
from its last checkpoint when it runs again (``study.learn.checkpoint``): it reaches
the same step count, but it is not byte-identical to an uninterrupted run
(docs/reproducibility.md), so a study that resumed one does not hold a clean
rerun's bytes. Both backends look for the line ``study.learn.train`` prints when it
resumes, record each such stage in their summary (``resumed``: stage -> the step it
resumed at) and name them in one line at the end of the run, with the command that
trains one again from the start.
"""

from __future__ import annotations

import re

RESUMED_LINE = re.compile(r"^resuming .+ from step (\d+)\s*$", re.MULTILINE)
"""The line ``study.learn.train`` prints when it resumes a stage (tests/study/learn/test_resume.py reads a real one)."""


def resumed_step(log_text: str) -> int | None:
    """The step a stage's log says it resumed at; None for a stage that trained from the start (or did not train)."""
    found = RESUMED_LINE.search(log_text)
    return None if found is None else int(found.group(1))


def report(resumed: dict[str, int]) -> str | None:
    """The line a run that resumed stages ends with (None when it resumed none): which, at which step, and the fix."""
    if not resumed:
        return None
    stages = ", ".join(f"{stage} (at step {step})" for stage, step in resumed.items())
    first = next(iter(resumed))
    return (f"study repro: {len(resumed)} training stage{'s' if len(resumed) > 1 else ''} resumed from a checkpoint: "
            f"{stages}. A resumed stage is not byte-identical to an uninterrupted run; to train one again from the "
            f"start, `dvc repro -f -s {first}`, then `study repro` for what depends on it (`study repro --no-resume` "
            f"trains an interrupted stage from its first step instead)")
