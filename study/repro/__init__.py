"""``study repro``: ``dvc repro`` of the whole study (or of named stages) on this machine or on a Ray cluster.

``--backend local`` (the default, ``study/repro/local.py``) runs the train-and-evaluate chains
``--jobs`` at a time through ``dvc repro -s``. ``--backend ray`` (``study/repro/cluster.py``)
sends each stale stage to a Ray task and records it from the driver; ``study/repro/plan.py``
is DVC's view of the stages for both, ``study/repro/worker.py`` what a Ray worker runs.
No stage imports this package, so its flags can change without rerunning anything.
"""

from __future__ import annotations

import argparse
import os
import sys

from study.errors import StudyError

BACKENDS = ("local", "ray")


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """``study repro``'s flags (study/cli.py hands every argument after ``repro`` to ``main``)."""
    parser = argparse.ArgumentParser(
        prog="study repro",
        description="dvc repro of the study: with --backend local, each train-and-evaluate chain as one job, --jobs "
                    "chains at a time, then the remaining stages; with --backend ray, every stale stage as a Ray task, "
                    "recorded in dvc.lock by this checkout")
    parser.add_argument("stages", nargs="*", metavar="STAGE",
                        help="reproduce these stages and what they need (default: all; `dvc stage list` names them)")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local: this machine (default); ray: a Ray cluster (pip install -e \".[ray]\")")
    parser.add_argument("--address", default=None,
                        help="ray: the cluster to join (`auto`, or HEAD:6379); default: start one on this machine")
    parser.add_argument("--jobs", type=_jobs, default=None,
                        help="local: parallel chains (default: cores); ray: most stages running at once "
                             "(default: as many as the cluster has CPUs)")
    parser.add_argument("--no-resume", action="store_true",
                        help="local: train a stage a kill interrupted from its first step, not from its resume "
                             "checkpoint (a resumed stage is not byte-identical to an uninterrupted run)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.address and args.backend != "ray":
        parser.error("--address needs --backend ray")
    if args.no_resume and args.backend != "local":
        parser.error("--no-resume is the local backend's (a Ray task resumes in its worker's copy of the stage)")
    try:
        if args.backend == "ray":
            from study.repro import cluster

            return cluster.run(args.stages, args.address, args.jobs)
        from study.repro import local

        return local.run(args.stages, args.jobs or os.cpu_count() or 1, resume=not args.no_resume)
    except StudyError as error:
        print(f"study repro: {error}", file=sys.stderr)
        return 2
