"""Does numpy's OpenBLAS kernel choice change the evaluation's actions? One subprocess per ``OPENBLAS_CORETYPE``.

The evaluation stages act through ``study.policy.actor.NumpyActor`` (``x @ W.T + b``: OpenBLAS's SGEMV for one
observation, SGEMM for a batch). OpenBLAS picks its kernels by processor unless ``OPENBLAS_CORETYPE`` names one,
and reads the variable once, when numpy loads, so each setting runs in a fresh interpreter. Each computes the
actions of seeded random actors of the study's hidden sizes (64-64 default, 128-128 moving, 400-300 thesis) for
2,000 seeded observations, one at a time and as one batch, and prints the md5 of the action bytes and the core
OpenBLAS reports (``OPENBLAS_VERBOSE=2``); a core the host cannot run is refused by OpenBLAS, which then falls back
to the host's own (shown as the core it reports).

    python -m study.tools.blas_check                  # prints the table; --out FILE also writes it (atomically)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

CORETYPES = ["", "Haswell", "SkylakeX", "Zen", "Sandybridge", "Nehalem", "Prescott"]
"""The host's own choice (empty), the AVX2 and AVX-512 cores, and pre-AVX2 ones for contrast."""

_ACTIONS = """
import hashlib, sys
import numpy as np
from study.policy.actor import NumpyActor
rng = np.random.default_rng(20261217)
digest = hashlib.md5()
for hidden in ([64, 64], [128, 128], [400, 300]):
    sizes = [24, *hidden, 3]
    layers = [(rng.standard_normal((n_out, n_in)).astype(np.float32) / np.sqrt(n_in),
               rng.standard_normal(n_out).astype(np.float32) * 0.1) for n_in, n_out in zip(sizes, sizes[1:])]
    actor = NumpyActor(layers, -np.ones(3, np.float32), np.ones(3, np.float32))
    observations = rng.standard_normal((2000, 24)).astype(np.float32)
    for observation in observations:
        digest.update(actor(observation).tobytes())
    digest.update(actor(observations).tobytes())
print(digest.hexdigest())
"""


def actions_md5(coretype: str) -> tuple[str, str]:
    """(the core OpenBLAS reports, the md5 of the actions) under ``OPENBLAS_CORETYPE=coretype``."""
    env = {**os.environ, "OPENBLAS_VERBOSE": "2"}
    env.pop("OPENBLAS_CORETYPE", None)
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [root, env.get("PYTHONPATH")]))
    done = subprocess.run([sys.executable, "-c", _ACTIONS], env=env, capture_output=True, text=True, check=True)
    lines = (done.stdout + done.stderr).splitlines()
    core = next((line.split("Core:", 1)[1].strip() for line in lines if "Core:" in line), "?")
    return core, done.stdout.strip().splitlines()[-1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m study.tools.blas_check", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)
    from study import atomic
    from study.tools import inputs

    def body() -> int:
        if args.out is not None:
            inputs.output_file("--out", args.out)  # before a minute of subprocesses
        rows = ["| OPENBLAS_CORETYPE | core OpenBLAS ran | md5 of the actions |", "|---|---|---|"]
        for coretype in CORETYPES:
            core, md5 = actions_md5(coretype)
            rows.append(f"| {coretype or '(unset: the host picks)'} | {core} | `{md5}` |")
            print(rows[-1], flush=True)
        if args.out is not None:
            atomic.write_text(args.out, "\n".join(rows) + "\n")
        return 0

    return inputs.run("python -m study.tools.blas_check", body)

if __name__ == "__main__":
    raise SystemExit(main())
