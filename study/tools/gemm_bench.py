"""What one SGEMM of a moving stage's update costs on each CPU code path: torch (MKL) against numpy (OpenBLAS).

A moving stage's gradient update (batch 512, 128-128 networks) is about two thirds matrix products
under the pinned code path (torch's profiler on SB3's DDPG ``train``), and MKL's COMPATIBLE branch,
the one MKL path that Intel and AMD processors share, is the slow part (study.dispatch). This times
``(512 x 128) @ (128 x 128)`` in float32, one thread, in a fresh process per setting (the variables
are read at load): torch's ``mm`` (MKL SGEMM) and numpy's ``@`` (OpenBLAS SGEMM). Settings alternate
within each round; the figures are medians over the rounds, in microseconds.

    python -m study.tools.gemm_bench                 # 3 rounds; --out FILE also writes the JSON (atomically)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

PROG = "python -m study.tools.gemm_bench"
SETTINGS = {
    "host-default": {},
    "pinned": None,  # study.dispatch.PINNED
    "mkl=COMPATIBLE only": {"MKL_CBWR": "COMPATIBLE"},
}
_TIMED = """
import json, time
import numpy as np, torch
torch.set_num_threads(1)
rng = np.random.default_rng(0)
a = rng.standard_normal((512, 128)).astype(np.float32)
b = rng.standard_normal((128, 128)).astype(np.float32)
ta, tb = torch.from_numpy(a), torch.from_numpy(b)
def per_call_us(f, n=1000):
    for _ in range(50):
        f()
    start = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - start) / n * 1e6
print(json.dumps({"torch_mm_us": per_call_us(lambda: ta @ tb), "numpy_matmul_us": per_call_us(lambda: a @ b),
                  "capability": torch.backends.cpu.get_cpu_capability()}))
"""


def run_setting(outer: dict[str, str] | None) -> dict:
    from study import dispatch

    env = {name: value for name, value in os.environ.items() if name not in (*dispatch.PINNED, "MKL_ENABLE_INSTRUCTIONS")}
    env = dispatch.environ(env) if outer is None else {**env, **outer}
    env |= {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    done = subprocess.run([sys.executable, "-c", _TIMED], env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    from study import atomic
    from study.tools import inputs

    def body() -> int:
        inputs.integer("--rounds", args.rounds, 1)
        if args.out is not None:
            inputs.output_file("--out", args.out, ".json")
        runs: dict[str, list[dict]] = {name: [] for name in SETTINGS}
        for _ in range(args.rounds):
            for name, outer in SETTINGS.items():
                runs[name].append(run_setting(outer))
        report = {"rounds": args.rounds, "settings": {
            name: {"capability": records[0]["capability"],
                   "torch_mm_us": round(statistics.median(r["torch_mm_us"] for r in records), 1),
                   "numpy_matmul_us": round(statistics.median(r["numpy_matmul_us"] for r in records), 1)}
            for name, records in runs.items()}}
        for name, figures in report["settings"].items():
            print(f"{name:22s} {figures['capability']:7s} torch mm {figures['torch_mm_us']:8.1f} us   "
                  f"numpy @ {figures['numpy_matmul_us']:8.1f} us")
        if args.out is not None:
            atomic.write_text(args.out, json.dumps(report, indent=1) + "\n")
        return 0

    return inputs.run(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
