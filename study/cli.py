"""The ``study`` command: one subcommand per DVC stage verb. Thin: it parses and delegates.

Every subcommand reads ``params.yaml`` from the working directory (as DVC
stages do) unless ``--params`` says otherwise, and checks it before anything
else runs. Bad input (an unknown variant, a misspelt parameter, a missing or
damaged file: a ``study.errors.StudyError``) prints ``study <command>:
<message>`` and exits with 2; any other exception is a bug and propagates with
its traceback.

Only ``study.errors``, ``study.paths`` and ``study.dispatch`` are imported here;
each handler imports what it needs, so ``study tables`` loads neither the
simulator nor torch. Before any handler runs, ``study.dispatch.impose()`` pins
torch's, MKL's and OpenBLAS's CPU code path in this process and in every stage
it starts, so a stage trains and scores the same bytes on any AVX2 host.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from study import dispatch, paths
from study.errors import StudyError

EXIT_BAD_INPUT = 2


def _config(args: argparse.Namespace):
    """The validated params, before any heavy import: bad params fail in a second."""
    from study.config import load

    return load(args.params, args.profile)


def _stage(args: argparse.Namespace):
    from study.config import check_approach, check_target_velocity, check_variant

    check_variant(args.variant)  # before torch loads
    check_approach(args.approach)
    check_target_velocity(args.target_velocity)
    from study.stage import Stage

    return Stage(args.variant, args.approach, args.target_velocity, args.seed)


def _train(args: argparse.Namespace) -> int:
    config = _config(args)
    from study.learn.train import train

    stage = _stage(args)
    out = args.out if args.out is not None else paths.RUNS / stage.name
    blocking = next((path for path in (out, *out.parents) if path.exists()), None)
    if blocking is not None and not blocking.is_dir():  # found now, not at the first checkpoint minutes in
        raise StudyError(f"--out {out}: {blocking} is a file, not a directory; pass a run directory")
    summary = train(config, stage, out, progress_bar=not args.no_progress)
    mean = summary["best_mean_time_ms"]
    print(
        f"{summary['stage']} ({summary['algorithm']}): {summary['timesteps']} steps, {summary['episodes']} episodes; "
        f"kept the evaluation at step {summary['best_timestep']}: success {summary['best_success_rate']:.2f}"
        + ("" if mean is None else f", mean time {mean:.0f} ms")
        + f" (last 3 evaluations {summary['last3_success_rate']:.2f}); "
        f"{summary['targets_rejected']} of {summary['targets_drawn']} drawn training targets rejected as unreachable"
        + (f", {summary['hindsight_transitions']} relabelled transitions" if summary["hindsight_transitions"] else "")
        + f"; wrote {out}"
    )
    return 0


def _print_summary(name: str, summary: dict) -> None:
    for situation, runs in summary["diagonal"].items():
        done = [r["time_ms"] for r in runs if r["completed"]]
        mean = f"{sum(done) / len(done):.1f} ms" if done else "no run complete"
        print(f"{name} diagonal {situation}: {len(done)}/{len(runs)} complete, mean {mean}")
    random = summary["random_targets"]
    if random["n"]:
        print(f"{name} random targets: success {random['success_rate']:.2f} (common criterion), "
              f"{random['own_success_rate']:.2f} (own) over {random['n']}; "
              f"{random['targets_rejected']} of {random['targets_drawn']} drawn targets rejected as unreachable")
    passes = summary.get("passes")
    if passes is not None and passes["n"]:
        print(f"{name} pass-like runs (Table 4): {round(passes['success_rate'] * passes['n'])}/{passes['n']} complete")
    on_routes = summary.get("routes")
    if on_routes is not None and on_routes["n"]:
        done = round(on_routes["success_rate"] * on_routes["n"])
        mean = "no run complete" if on_routes["mean_time_ms"] is None else f"mean {on_routes['mean_time_ms']:.1f} ms"
        print(f"{name} held-out routes (routes.md): {done}/{on_routes['n']} complete, {mean}")


def _evaluate(args: argparse.Namespace) -> int:
    config = _config(args)
    from study.scoring.learned import evaluate_stage

    stage = _stage(args)
    run_dir = args.run_dir if args.run_dir is not None else paths.RUNS / stage.name
    _print_summary(stage.name, evaluate_stage(config, stage, run_dir))
    return 0


def _baseline(args: argparse.Namespace) -> int:
    config = _config(args)
    from study.scoring.evaluate import evaluate_baseline

    _print_summary("baseline (no RL)", evaluate_baseline(config, args.out))
    return 0


def _bangbang(args: argparse.Namespace) -> int:
    config = _config(args)
    from study.scoring.evaluate import evaluate_bangbang

    out = args.out if args.out is not None else paths.BANGBANG[args.target_velocity]
    _print_summary(f"bang-bang ({args.target_velocity} target velocity)",
                   evaluate_bangbang(config, out, args.target_velocity))
    return 0


def _bestknown(args: argparse.Namespace) -> int:
    config = _config(args)
    from study.scoring.bestknown import evaluate_bestknown

    summary = evaluate_bestknown(config, args.out)
    print(f"best known planner: {summary['stage']['strategy']} (of {len(summary['search']['strategies'])} searched)")
    _print_summary("best known planner", summary)
    return 0


def _tables(args: argparse.Namespace) -> int:
    from study.report.tables import write_tables

    metrics = write_tables(args.runs, args.out, args.metrics, args.bench)
    print(f"wrote tables to {args.out} and {len(metrics)} metrics to {args.metrics}")
    return 0


def _plots(args: argparse.Namespace) -> int:
    from study.report.plots import write_plots

    written = write_plots(args.runs, args.out)
    print(f"wrote {len(written)} figures to {args.out}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from study.tools.replay import replay

    for line in replay(args.file, args.run, args.png, args.gif):
        print(line)
    return 0


def _repro(args: argparse.Namespace) -> int:
    # study/repro/ parses its own flags, so they can grow without editing this file, which every
    # stage's command runs (a change here reruns the whole study).
    from study.repro import main as repro

    return repro(args.repro_args)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", type=Path, default=Path("params.yaml"), help="params file (default params.yaml)")
    parser.add_argument("--profile", default=None, help="override the params file's profile (default, thesis, smoke)")


def _int_at_least(low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"  # argparse names the type in its messages
    return parse


def _stage_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--variant", required=True, help="reward variant, e.g. final")
    parser.add_argument("--approach", required=True, help="control, direct or residual")
    parser.add_argument("--target-velocity", default="zero", help="zero (default) or random")
    parser.add_argument("--seed", type=_int_at_least(0), default=0, help="stage seed (default 0)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="study", description="The reward-ablation study of the thesis.")
    commands = parser.add_subparsers(dest="command", required=True)

    train = commands.add_parser("train", help="train one stage (train.algorithm: ddpg, td3, sac)")
    _stage_flags(train)
    _common(train)
    train.add_argument("--out", type=Path, default=None, help="run directory (default results/runs/<stage>)")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(handler=_train)

    evaluate = commands.add_parser("evaluate", help="evaluate one trained stage on the diagonal and random targets")
    _stage_flags(evaluate)
    _common(evaluate)
    evaluate.add_argument("--run-dir", type=Path, default=None, help="run directory (default results/runs/<stage>)")
    evaluate.set_defaults(handler=_evaluate)

    baseline = commands.add_parser("baseline", help="the off-field control alone on the same runs (no RL)")
    _common(baseline)
    baseline.add_argument("--out", type=Path, default=paths.BASELINE, help=f"output directory (default {paths.BASELINE})")
    baseline.set_defaults(handler=_baseline)

    bangbang = commands.add_parser(
        "bangbang", help="the time-optimal bang-bang follower on the same runs (direct approach, no RL)"
    )
    _common(bangbang)
    bangbang.add_argument("--target-velocity", choices=("zero", "random"), default="zero",
                          help="random targets' velocity: zero (default) or random")
    bangbang.add_argument("--out", type=Path, default=None,
                          help="output directory (default results/runs/bangbang-<target velocity>)")
    bangbang.set_defaults(handler=_bangbang)

    bestknown = commands.add_parser(
        "bestknown", help="search follower strategies on tuning routes; evaluate the best on the same runs (no RL)"
    )
    _common(bestknown)
    bestknown.add_argument("--out", type=Path, default=paths.BESTKNOWN, help=f"output directory (default {paths.BESTKNOWN})")
    bestknown.set_defaults(handler=_bestknown)

    tables = commands.add_parser("tables", help="Tables 1-3, the ablation table and metrics.json")
    tables.add_argument("--runs", type=Path, default=paths.RUNS, help=f"run directories (default {paths.RUNS})")
    tables.add_argument("--out", type=Path, default=paths.TABLES, help=f"tables directory (default {paths.TABLES})")
    tables.add_argument("--metrics", type=Path, default=paths.METRICS, help=f"metrics file (default {paths.METRICS})")
    tables.add_argument("--bench", type=Path, default=paths.BENCH,
                        help=f"training bench report whose time-to-solve figures go into the metrics, if it exists "
                             f"(default {paths.BENCH})")
    tables.set_defaults(handler=_tables)

    plots = commands.add_parser("plots", help="learning curves, routes and heading figures as PNG")
    plots.add_argument("--runs", type=Path, default=paths.RUNS, help=f"run directories (default {paths.RUNS})")
    plots.add_argument("--out", type=Path, default=paths.PLOTS, help=f"figures directory (default {paths.PLOTS})")
    plots.set_defaults(handler=_plots)

    replay = commands.add_parser("replay", help="summarise a trajectory log (runs.mcap); draw one run to PNG or GIF")
    replay.add_argument("file", type=Path, help="a runs.mcap, e.g. results/runs/baseline/runs.mcap")
    replay.add_argument("--run", default=None, help="run to draw, e.g. diagonal/right_angle/0 (default: the first)")
    replay.add_argument("--png", type=Path, default=None, help="draw the run's path and last step to this PNG")
    replay.add_argument("--gif", type=Path, default=None, help="animate the run into this GIF")
    replay.set_defaults(handler=_replay)

    repro = commands.add_parser("repro", help="dvc repro with independent stages in parallel (study repro --help)",
                                add_help=False)
    repro.set_defaults(handler=_repro)  # main() hands it every argument after "repro"
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command == "repro":
        args.repro_args = rest
    elif rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        dispatch.impose()  # before a handler imports torch or numpy: they read the pin once, at load
        return args.handler(args)
    except StudyError as error:  # bad input: a params key, a missing or damaged file; the message says the fix
        print(f"study {args.command}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    raise SystemExit(main())
