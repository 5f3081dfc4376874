"""Does numpy's kernel choice change its results? OpenBLAS's per ``OPENBLAS_CORETYPE``, numpy's own per dispatch level.

The evaluation stages act through ``study.policy.actor.NumpyActor`` (``x @ W.T + b``: OpenBLAS's SGEMV for one
observation, SGEMM for a batch). OpenBLAS picks its kernels by processor unless ``OPENBLAS_CORETYPE`` names one,
and reads the variable once, when numpy loads, so each setting runs in a fresh interpreter. Each computes the
actions of seeded random actors of the study's hidden sizes (64-64 default, 128-128 moving, 400-300 thesis) for
2,000 seeded observations, one at a time and as one batch, and prints the md5 of the action bytes and the core
OpenBLAS reports (``OPENBLAS_VERBOSE=2``); a core the host cannot run is refused by OpenBLAS, which then falls back
to the host's own (shown as the core it reports).

With ``--numpy``: numpy's own ufuncs (its SIMD kernels, picked per processor unless
``NPY_DISABLE_CPU_FEATURES`` rules levels out) on 200,003 seeded float32 and float64 values, one fresh
interpreter per level: the host's own (X86_V4 here), X86_V3 (AVX2, the pinned one) and the X86_V2 baseline;
each ufunc's md5 per level, and which ones differ from the pinned level's.

    python -m study.tools.blas_check                  # prints the table; --out FILE also writes it (atomically)
    python -m study.tools.blas_check --numpy          # numpy's ufuncs per dispatch level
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


NUMPY_LEVELS = {"(unset: the host picks)": None, "X86_V3 (pinned)": "X86_V4 AVX512_ICL AVX512_SPR",
                "X86_V2 (baseline)": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}
"""``NPY_DISABLE_CPU_FEATURES`` per level: the levels above the one named are disabled."""

_UFUNCS = """
import hashlib, json
import numpy as np
rng = np.random.default_rng(20261218)
found = {}
for dtype in (np.float32, np.float64):
    x = (rng.standard_normal(200_003) * 3).astype(dtype)
    p = np.abs(x) + dtype(0.1)
    m = (rng.standard_normal((512, 64)) * 3).astype(dtype)
    cases = {"tanh": np.tanh(x), "exp": np.exp(x), "log": np.log(p), "sqrt": np.sqrt(p), "sin": np.sin(x),
             "cos": np.cos(x), "arctan2": np.arctan2(x, p), "hypot": np.hypot(x, p), "power": np.power(p, dtype(0.7)),
             "maximum": np.maximum(x, 0), "clip": np.clip(x, -1, 1), "divide": x / p, "sum": np.array(x.sum()),
             "sum axis 0": m.sum(axis=0), "min axis 1": m.min(axis=1), "cumsum": np.cumsum(x)}
    for name, value in cases.items():
        found[f"{dtype.__name__} {name}"] = hashlib.md5(np.ascontiguousarray(value).tobytes()).hexdigest()[:12]
print(json.dumps(found))
"""


def ufunc_md5s(disabled: str | None) -> dict[str, str]:
    """Each ufunc case's md5 under ``NPY_DISABLE_CPU_FEATURES=disabled`` (None: unset)."""
    env = dict(os.environ)
    env.pop("NPY_DISABLE_CPU_FEATURES", None)
    if disabled:
        env["NPY_DISABLE_CPU_FEATURES"] = disabled
    done = subprocess.run([sys.executable, "-c", _UFUNCS], env=env, capture_output=True, text=True, check=True)
    import json

    return json.loads(done.stdout.strip().splitlines()[-1])


def numpy_rows() -> list[str]:
    """The ``--numpy`` table: a row per ufunc case, a column per level, and whether the host's level agrees."""
    found = {level: ufunc_md5s(disabled) for level, disabled in NUMPY_LEVELS.items()}
    pinned = found["X86_V3 (pinned)"]
    levels = list(NUMPY_LEVELS)
    rows = ["| ufunc | " + " | ".join(levels) + " | host = pinned |", "|---|" + "---|" * (len(levels) + 1)]
    for case in pinned:
        same = found[levels[0]][case] == pinned[case]
        rows.append(f"| {case} | " + " | ".join(f"`{found[level][case]}`" for level in levels)
                    + f" | {'yes' if same else '**no**'} |")
    return rows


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
    parser.add_argument("--numpy", action="store_true", help="numpy's own ufuncs per dispatch level instead")
    args = parser.parse_args(argv)
    from study import atomic
    from study.tools import inputs

    def body() -> int:
        if args.out is not None:
            inputs.output_file("--out", args.out)  # before a minute of subprocesses
        if args.numpy:
            rows = numpy_rows()
            print("\n".join(rows))
            if args.out is not None:
                atomic.write_text(args.out, "\n".join(rows) + "\n")
            return 0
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
