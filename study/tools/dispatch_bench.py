"""Which CPU dispatch variables change a training stage's bytes, and what pinning them costs in agent steps/s.

Each setting trains one short stage (``study.learn.train.train``: the project's own
code path, the smoke profile's environment with enough steps past
``learning_starts`` for gradient updates to run) in a fresh subprocess, because
ATen and MKL read their variables once, when torch loads. Per setting it prints
the md5 of the final policy's parameters (state_dict bytes, from the last
checkpoint), of model.zip's kept policy, of curve.csv and evals.csv, and the
agent steps per second of SB3's ``learn`` loop (rollouts, gradient steps and
the periodic evaluations, not the one-off imports of the model's setup).
Settings alternate within each repeat (SPEED's settings run ``--repeats`` times, the others once, for their
bytes); the speed figures are medians over the repeats, and ratios against the
host default of the same repeat.

    python study/tools/dispatch_bench.py          # every setting once, the SPEED ones 3 times
    python study/tools/dispatch_bench.py --repeats 1 --only host-default,pinned

Writes results/bench/dispatch.json (atomically) and results/bench/dispatch.log.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import io
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # run as a file: python study/tools/dispatch_bench.py
    sys.path.insert(0, str(ROOT))

from study import dispatch  # noqa: E402 - imports nothing heavy (no torch)

DISPATCH_VARIABLES = (
    "ATEN_CPU_CAPABILITY", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "MKL_DEBUG_CPU_TYPE",
    "DNNL_MAX_CPU_ISA", "ONEDNN_MAX_CPU_ISA", "MKL_VERBOSE", "DNNL_VERBOSE", "ONEDNN_VERBOSE",
)
"""Cleared from the outer environment first, so "host default" is what the processor picks."""

SETTINGS: list[tuple[str, dict[str, str], bool]] = [
    # (name, outer variables, pinned: study.dispatch.environ() imposed over them)
    ("host-default", {}, False),
    ("aten=default", {"ATEN_CPU_CAPABILITY": "default"}, False),
    ("aten=avx2", {"ATEN_CPU_CAPABILITY": "avx2"}, False),
    ("aten=avx512", {"ATEN_CPU_CAPABILITY": "avx512"}, False),
    ("cbwr=COMPATIBLE", {"MKL_CBWR": "COMPATIBLE"}, False),
    ("cbwr=AUTO", {"MKL_CBWR": "AUTO"}, False),
    ("cbwr=AVX2", {"MKL_CBWR": "AVX2"}, False),
    ("mkl=AVX2", {"MKL_ENABLE_INSTRUCTIONS": "AVX2"}, False),
    ("mkl=SSE4_2", {"MKL_ENABLE_INSTRUCTIONS": "SSE4_2"}, False),
    ("dnnl=AVX2", {"DNNL_MAX_CPU_ISA": "AVX2"}, False),
    # an AVX2-only Intel host, as far as the variables can make one
    ("avx2-host", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"}, False),
    # the Intel-only reproducible MKL path (MKL documents CNR branches other than AUTO and COMPATIBLE for Intel
    # processors only): cheaper than COMPATIBLE, but another vendor's processor falls back to AUTO
    ("aten=avx2+cbwr=AVX2", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"}, False),
    # the pinned set by hand with oneDNN capped as well (the pinned set alone is `pinned` below)
    ("aten=avx2+cbwr=COMPATIBLE+dnnl=AVX2",
     {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "COMPATIBLE", "DNNL_MAX_CPU_ISA": "AVX2"}, False),
    # study.dispatch.PINNED imposed over outer settings that, unpinned, pick other paths
    ("pinned", {}, True),
    ("pinned/outer mkl=AVX2", {"MKL_ENABLE_INSTRUCTIONS": "AVX2"}, True),
    ("pinned/outer mkl=AVX512", {"MKL_ENABLE_INSTRUCTIONS": "AVX512"}, True),
    ("pinned/outer cbwr=AVX2", {"MKL_CBWR": "AVX2"}, True),
    ("pinned/outer aten=default", {"ATEN_CPU_CAPABILITY": "default"}, True),
    ("pinned/outer aten=avx512", {"ATEN_CPU_CAPABILITY": "avx512"}, True),
    ("pinned/outer avx2-host", {"ATEN_CPU_CAPABILITY": "avx2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"}, True),
]

PROG = "python -m study.tools.dispatch_bench"
BENCH_TRAIN = {  # over profiles.smoke: the default study's network and batch, 187 gradient steps
    "total_timesteps": 1000,
    "learning_starts": 250,
    "batch_size": 256,
    "buffer_size": 1000,
    "net_arch": [64, 64],
    "checkpoint_every": 1000,
    "eval_every": 500,
    "eval_targets": 2,
}
SPEED = ("host-default", "pinned", "aten=default", "aten=avx2", "cbwr=COMPATIBLE", "mkl=AVX2")
BYTE_KEYS = ("policy_md5", "kept_policy_md5", "curve_md5", "evals_md5")


def state_dict_md5(model_zip: Path) -> str:
    """md5 over the policy's state_dict inside an SB3 zip: each key, then its tensor's bytes, in order."""
    import torch

    with zipfile.ZipFile(model_zip) as archive:
        state = torch.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True)
    digest = hashlib.md5()
    for key, tensor in state.items():
        digest.update(key.encode())
        digest.update(tensor.detach().contiguous().numpy().tobytes())
    return digest.hexdigest()


def md5_file(path: Path) -> str:
    return hashlib.md5(path.read_bytes()).hexdigest()


def bench_config(params: Path, train_overrides: dict):
    """profiles.smoke of ``params`` with ``train_overrides``: what each worker trains, checked in the parent first."""
    from study.config import ConfigError, resolve
    from study.tools import inputs

    raw, _ = inputs.params(params)
    smoke = (raw.get("profiles") or {}).get("smoke")
    if not isinstance(smoke, dict):
        raise ConfigError(f"--params {params} has no profiles.smoke mapping; pass the study's params.yaml")
    profile = copy.deepcopy(smoke)
    profile["train"] = {**(profile.get("train") or {}), **train_overrides}
    raw = {**raw, "profiles": {**raw["profiles"], "dispatch_bench": profile}}
    try:
        return resolve(raw, "dispatch_bench")
    except ConfigError as error:
        raise ConfigError(f"--params {params} with --steps: {error}") from None


def worker(params: Path, train_overrides: dict, out: Path) -> dict:
    """One short stage in this (fresh) process; its environment was set before anything imported torch."""
    config = bench_config(params, train_overrides)

    import torch
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from study.learn.train import train
    from study.stage import Stage

    # study train refuses another code path than the pinned one; measuring the others is this bench's purpose
    dispatch.check_torch = lambda: None

    learn = OffPolicyAlgorithm.learn
    learn_seconds = []

    def timed_learn(self, *args, **kwargs):  # the steps/s of SB3's loop, without the one-off imports of setup
        start = time.perf_counter()
        try:
            return learn(self, *args, **kwargs)
        finally:
            learn_seconds.append(time.perf_counter() - start)

    OffPolicyAlgorithm.learn = timed_learn
    stage = Stage("final", "direct", "zero", 0)
    start = time.perf_counter()
    summary = train(config, stage, out, progress_bar=False)
    seconds = time.perf_counter() - start
    OffPolicyAlgorithm.learn = learn
    steps = summary["timesteps"]
    final = out / "checkpoints" / f"model_{steps}_steps.zip"
    train_config = config.train
    return {
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "timesteps": steps,
        "gradient_steps": max(0, steps - train_config.learning_starts) // train_config.train_freq
        * train_config.gradient_steps,
        "train_seconds": round(seconds, 3),
        "learn_seconds": round(sum(learn_seconds), 3),
        "agent_steps_per_s": round(steps / sum(learn_seconds), 2),
        "policy_md5": state_dict_md5(final),
        "kept_policy_md5": state_dict_md5(out / "model.zip"),
        "curve_md5": md5_file(out / "curve.csv"),
        "evals_md5": md5_file(out / "evals.csv"),
        "model_zip_md5": md5_file(out / "model.zip"),
    }


def setting_env(outer: dict[str, str], pinned: bool) -> dict[str, str]:
    base = {name: value for name, value in os.environ.items() if name not in DISPATCH_VARIABLES}
    env = base | outer
    env = dispatch.environ(env) if pinned else env
    env["PYTHONHASHSEED"] = "0"
    return env


def run_setting(outer: dict[str, str], pinned: bool, params: Path, train_overrides: dict,
                timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="dispatch_bench_") as directory:
        spec = json.dumps({"params": str(params), "train": train_overrides, "out": str(Path(directory) / "run")})
        completed = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--worker", spec],
            env=setting_env(outer, pinned), capture_output=True, text=True, timeout=timeout, cwd=ROOT,
        )
    if completed.returncode != 0:
        raise RuntimeError(f"worker failed ({completed.returncode}):\n{completed.stderr[-3000:]}")
    return json.loads(completed.stdout.strip().splitlines()[-1])


def bytes_of(record: dict) -> tuple[str, ...]:
    return tuple(record[key] for key in BYTE_KEYS)


def summarise(runs: dict[str, list[dict]], default: str) -> dict:
    by_name = {}
    reference = bytes_of(runs[default][0])
    groups: dict[tuple[str, ...], list[str]] = {}
    for name, records in runs.items():
        speeds = [r["agent_steps_per_s"] for r in records]
        ratios = [r["agent_steps_per_s"] / d["agent_steps_per_s"] for r, d in zip(records, runs[default])]
        first = bytes_of(records[0])
        groups.setdefault(first, []).append(name)
        by_name[name] = {
            **{key: records[0][key] for key in (*BYTE_KEYS, "cpu_capability", "gradient_steps")},
            "repeatable": all(bytes_of(r) == first for r in records),
            "same_bytes_as_host_default": first == reference,
            "agent_steps_per_s": speeds,
            "median_agent_steps_per_s": round(statistics.median(speeds), 2),
            "median_ratio_to_host_default": round(statistics.median(ratios), 3),
        }
    return {"settings": by_name, "byte_groups": [names for names in groups.values()]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--params", type=Path, default=ROOT / "params.yaml")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each --speed setting")
    parser.add_argument("--speed", default=",".join(SPEED),
                        help="comma-separated settings run --repeats times for their speed (the others run "
                             "once, for their bytes); 'all' for every setting")
    parser.add_argument("--steps", type=int, default=BENCH_TRAIN["total_timesteps"],
                        help="agent steps per run (learning starts at a quarter of them)")
    parser.add_argument("--only", help="comma-separated setting names (host-default is always run)")
    parser.add_argument("--batch", type=int, default=BENCH_TRAIN["batch_size"],
                        help="gradient batch (the moving stages train with 512)")
    parser.add_argument("--net", default=",".join(map(str, BENCH_TRAIN["net_arch"])),
                        help="hidden sizes, comma-separated (the moving stages' are 128,128)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "dispatch.json")
    parser.add_argument("--log", type=Path, default=None, help="default: --out with .log")
    parser.add_argument("--timeout", type=float, default=600)
    args = parser.parse_args(argv)
    if args.worker is not None:
        spec = json.loads(args.worker)
        print(json.dumps(worker(Path(spec["params"]), spec["train"], Path(spec["out"]))))
        return 0

    from study.tools import inputs

    return inputs.run(PROG, lambda: _main(args, argv))


def _main(args: argparse.Namespace, argv: list[str] | None) -> int:
    from study import atomic
    from study.errors import StudyError
    from study.tools import inputs

    inputs.integer("--repeats", args.repeats, 1)
    inputs.integer("--batch", args.batch, 1)
    inputs.integer("--steps", args.steps, args.batch)  # the replay buffer holds them all
    try:
        net_arch = [int(size) for size in args.net.split(",")]
    except ValueError:
        raise StudyError(f"--net {args.net!r} is not a comma-separated list of sizes; pass e.g. --net 128,128") from None
    for size in net_arch:
        inputs.integer("--net", size, 1)
    inputs.positive("--timeout", args.timeout)
    known = [name for name, _, _ in SETTINGS]
    for flag, value in (("--only", args.only), ("--speed", None if args.speed == "all" else args.speed)):
        if value is not None:
            inputs.choices(flag, value.split(","), known)
    log = args.log or args.out.with_suffix(".log")
    inputs.output_file("--out", args.out, ".json")
    inputs.output_file("--log", log, ".log")
    if log.resolve() == args.out.resolve():
        raise StudyError(f"--log {log} is --out; name another file for the log")
    overrides = dict(BENCH_TRAIN, batch_size=args.batch, net_arch=net_arch, total_timesteps=args.steps,
                     learning_starts=max(args.steps // 4, args.batch),
                     buffer_size=args.steps, checkpoint_every=args.steps, eval_every=max(1, args.steps // 2))
    bench_config(args.params, overrides)  # what every worker trains: a bad params file fails here, not in them
    settings = SETTINGS
    if args.only:
        wanted = {"host-default", *args.only.split(",")}
        settings = [s for s in SETTINGS if s[0] in wanted]
    log_lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        log_lines.append(line)

    say(f"dispatch bench: {len(settings)} settings, the speed ones x {args.repeats} repeats, {args.steps} agent "
        f"steps each, batch {args.batch}, net {net_arch}; "
        f"pinned = {dispatch.PINNED}")
    speed = {name for name, _, _ in settings} if args.speed == "all" else {"host-default", *args.speed.split(",")}
    runs: dict[str, list[dict]] = {name: [] for name, _, _ in settings}
    for repeat in range(args.repeats):
        for name, outer, pinned in settings:
            if repeat > 0 and name not in speed:
                continue
            record = run_setting(outer, pinned, args.params, overrides, args.timeout)
            runs[name].append(record)
            say(f"[{repeat + 1}/{args.repeats}] {name:40s} {record['cpu_capability']:7s} "
                f"policy {record['policy_md5'][:10]} kept {record['kept_policy_md5'][:10]} "
                f"curve {record['curve_md5'][:10]} evals {record['evals_md5'][:10]} "
                f"{record['agent_steps_per_s']:8.1f} steps/s")
    report = summarise(runs, "host-default")
    say("")
    say(f"{'setting':40s} {'policy':10s} {'curve':10s} {'=default':8s} {'repeat':6s} {'steps/s':>8s} {'ratio':>6s}")
    for name, figures in report["settings"].items():
        say(f"{name:40s} {figures['policy_md5'][:10]} {figures['curve_md5'][:10]} "
            f"{str(figures['same_bytes_as_host_default']):8s} {str(figures['repeatable']):6s} "
            f"{figures['median_agent_steps_per_s']:8.1f} {figures['median_ratio_to_host_default']:6.3f}")
    say("byte groups (settings that trained the same bytes):")
    for names in report["byte_groups"]:
        say(f"  {names}")
    pinned_names = [name for name, _, pinned in settings if pinned]
    if pinned_names:
        one = len({bytes_of(runs[name][0]) for name in pinned_names}) == 1
        report["pinned_same_bytes_under_every_outer_setting"] = one
        say(f"pinned settings give one set of bytes: {one}")
    report.update({
        "pinned": dispatch.PINNED,
        "repeats": args.repeats,
        "speed_settings": sorted(speed),
        "command": "python study/tools/dispatch_bench.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "train_overrides_over_smoke": overrides,
        "stage": "final-direct-zero-0",
        "host_cpu": _cpu_model(),
        "runs": runs,
    })
    atomic.write_text(args.out, json.dumps(report, indent=2) + "\n")
    atomic.write_text(log, "\n".join(log_lines) + "\n")
    print(f"wrote {args.out} and {log}")
    return 0


def _cpu_model() -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


if __name__ == "__main__":
    sys.exit(main())
