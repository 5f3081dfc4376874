"""One CPU code path for torch's, MKL's, OpenBLAS's and numpy's kernels, whatever processor runs the study.

torch 2.13's CPU build picks its ATen kernels by the processor's instruction set
(AVX-512, AVX2 or the plain "default" build) and calls MKL's SGEMM for every
``nn.Linear``; MKL in turn picks its own code path (AVX-512, AVX2, ...). Each
path rounds differently, so the same seed trained different bytes on an
AVX2-only host than on an AVX-512 one. Measured on an AVX-512 Xeon, a
1000-step stage with 187 gradient steps (``python study/tools/dispatch_bench.py``;
results/bench/dispatch.json):

* ``ATEN_CPU_CAPABILITY=default`` trains other bytes than the host's AVX512;
  ``avx2`` and ``avx512`` trained the same bytes here (pinned anyway: the host
  would otherwise pick AVX512 or AVX2 by itself, and the two need only differ
  in one kernel for that to show);
* MKL's code path changes the bytes: ``MKL_ENABLE_INSTRUCTIONS=AVX2`` (which an
  AVX2-only Intel host picks by itself, and ``MKL_CBWR=AVX2`` too),
  ``MKL_ENABLE_INSTRUCTIONS=SSE4_2`` and ``MKL_CBWR=COMPATIBLE`` each trained
  other bytes than the AVX-512 default (``MKL_CBWR=AUTO``: the default's);
* ``DNNL_MAX_CPU_ISA`` does not: no oneDNN primitive runs for these MLPs
  (``nn.Linear`` is MKL's SGEMM on this build), so it is not pinned;
* numpy's OpenBLAS (the evaluation's numpy actor, ``study.policy.actor``) picks
  its kernels by processor too: under ``OPENBLAS_CORETYPE`` SkylakeX (this AVX-512
  host's own choice) and Haswell (an AVX2 host's; Zen runs Haswell's kernels)
  the actor's actions had other bytes, and each pre-AVX2 core others again
  (``python -m study.tools.blas_check``; results/bench/openblas_coretype.md).
  Pinned to Haswell, the AVX2 kernels every host of the project has;
* numpy's own ufuncs pick their kernels by processor as well: on this host its
  X86_V4 (AVX-512) kernels of float64 ``exp``, ``log``, ``arctan2`` and ``power``
  round otherwise than its X86_V3 (AVX2) ones (``tanh``, ``sqrt``, sums and
  the arithmetic agree). Nothing the study trains calls those today, but the
  pin keeps numpy on X86_V3 so that nothing can.

The variables are read once, when torch (ATen), MKL and OpenBLAS initialise, so
they must be in the environment before ``import torch`` (and ``import numpy``): :func:`environ` builds a
subprocess's environment (the local backend, a Ray worker), :func:`impose` sets
them in this process and refuses when torch is already loaded without them.

This module imports nothing heavy: importing it must not load torch.

Imposed by every ``study`` verb (``study.cli.main``), passed to each stage by the
local backend (``study.repro.local.stage_env``) and the Ray worker, and checked
by ``study.learn.train.train`` before it trains.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Mapping
from importlib import metadata

from study.errors import StudyError

PINNED: dict[str, str] = {
    # ATen's kernels (Adam's update, activations, reductions) for AVX2, the widest set every host of
    # the project has (AMD EPYC included). "default" (no vector kernels) trains other bytes than
    # avx2; avx2 and avx512 agreed on this host, and a host picks either by itself.
    "ATEN_CPU_CAPABILITY": "avx2",
    # MKL's SGEMM (every nn.Linear) along its conditional-numerical-reproducibility path that MKL
    # documents for Intel and non-Intel processors alike (its AVX2 and wider branches are
    # Intel-only; MKL_ENABLE_INSTRUCTIONS=AVX2 / SSE4_2 each trained other bytes than AVX-512).
    # COMPATIBLE overrides MKL_ENABLE_INSTRUCTIONS: outer values of that variable trained the
    # pinned bytes (so it is not pinned).
    "MKL_CBWR": "COMPATIBLE",
    # numpy's OpenBLAS kernels (the evaluation's actor): Haswell's (AVX2), which Zen hosts run too; AVX-512 hosts
    # pick SkylakeX's, whose actions had other bytes (results/bench/openblas_coretype.md). Read when numpy loads.
    "OPENBLAS_CORETYPE": "Haswell",
    # numpy's own vector kernels (its ufuncs), AVX2's (X86_V3) on every host: an AVX-512 host otherwise runs its
    # X86_V4 ones, whose float64 exp, log, arctan2 and power (and float32 arctan2 and power) round differently
    # (python -m study.tools.blas_check --numpy). Disabling a level the host lacks is a no-op. Read when numpy loads.
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}
"""The environment that fixes the CPU code path; only variables measured to change the bytes."""

CAPABILITY = PINNED["ATEN_CPU_CAPABILITY"].upper()
"""What ``torch.backends.cpu.get_cpu_capability()`` reports under the pin."""


class DispatchError(StudyError, RuntimeError):
    """torch was loaded on another code path than the pinned one (or the host cannot run the pinned one)."""


def environ(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default ``os.environ``) with the pinned values imposed over any outer ones."""
    env = dict(os.environ if base is None else base)
    env.update(PINNED)
    return env


def check_torch() -> None:
    """Raise :class:`DispatchError` unless the loaded torch runs the pinned ATen capability.

    ATen falls back to a lower capability when the processor lacks the pinned
    one (a host without AVX2), so the environment alone does not prove the path.
    """
    torch = sys.modules.get("torch")
    if torch is None:
        return
    capability = torch.backends.cpu.get_cpu_capability()
    if capability != CAPABILITY:
        raise DispatchError(
            f"torch runs its {capability} CPU kernels, not the pinned {CAPABILITY} "
            f"(ATEN_CPU_CAPABILITY={os.environ.get('ATEN_CPU_CAPABILITY')!r}): "
            + ("this processor lacks AVX2; run the study on one that has it"
               if os.environ.get("ATEN_CPU_CAPABILITY") == PINNED["ATEN_CPU_CAPABILITY"]
               else "call study.dispatch.impose() before anything imports torch, or start the process "
                    "with study.dispatch.environ()")
        )


def _openblas():
    """numpy's bundled OpenBLAS (scipy-openblas, 64-bit interface) as a ctypes library, or None where this process
    has not loaded it (numpy not imported) or numpy uses another BLAS."""
    import ctypes

    if "numpy" not in sys.modules:
        return None
    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower() and ".so" in line})
    except OSError:  # not Linux
        return None
    for path in paths:
        library = ctypes.CDLL(path)
        if hasattr(library, "scipy_openblas_get_corename64_"):
            library.scipy_openblas_get_corename64_.restype = ctypes.c_char_p
            return library
    return None


def openblas_core() -> str | None:
    """The kernels numpy's OpenBLAS runs in this process ("Haswell" under the pin), or None (not loaded)."""
    library = _openblas()
    return None if library is None else library.scipy_openblas_get_corename64_().decode()


def check_numpy() -> None:
    """Raise :class:`DispatchError` unless numpy's OpenBLAS (if loaded) runs the pinned kernels."""
    core = openblas_core()
    if core is not None and core.lower() != PINNED["OPENBLAS_CORETYPE"].lower():
        raise DispatchError(
            f"numpy's OpenBLAS runs its {core} kernels, not the pinned {PINNED['OPENBLAS_CORETYPE']} "
            f"(OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE')!r}): call study.dispatch.impose() before "
            f"anything imports numpy, or start the process with study.dispatch.environ()"
        )


def set_openblas_threads(threads: int) -> None:
    """numpy's OpenBLAS threads in this process (study/learn/numpy_update.py's products), as ``torch.set_num_threads``
    sets torch's: by default OpenBLAS starts one per core, and two stages side by side then fight for them. The
    bytes do not depend on it (OpenBLAS splits a product's rows and columns among threads, never a sum)."""
    library = _openblas()
    if library is not None:
        library.scipy_openblas_set_num_threads64_(threads)


READ_BY: dict[str, str] = {"ATEN_CPU_CAPABILITY": "torch", "MKL_CBWR": "torch", "OPENBLAS_CORETYPE": "numpy",
                           "NPY_DISABLE_CPU_FEATURES": "numpy"}
"""The module whose loading reads each pinned variable: once it is imported, setting the variable changes nothing."""


def impose() -> None:
    """Set the pinned values in ``os.environ`` of this process, before torch and numpy load.

    Raises :class:`DispatchError` when a pinned variable was not already in force
    and the library that reads it is already imported (torch and MKL, OpenBLAS
    read them once, at load), or when torch runs another capability than the
    pinned one.
    """
    stale = {name: os.environ.get(name) for name, value in PINNED.items()
             if os.environ.get(name) != value and READ_BY[name] in sys.modules}
    if stale:
        found = ", ".join(f"{name}={value!r}" for name, value in stale.items())
        loaded = sorted({READ_BY[name] for name in stale})
        raise DispatchError(
            f"{' and '.join(loaded)} was imported before the CPU code path was pinned ({found}; pinned: "
            + ", ".join(f"{name}={value}" for name, value in PINNED.items())
            + "): call study.dispatch.impose() before anything imports torch or numpy, or start the process "
              "with study.dispatch.environ()"
        )
    os.environ.update(PINNED)
    check_torch()


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def versions() -> dict[str, object]:
    """The exact versions that made a result, for config.yaml: the packages, the pin and the capability in use.

    ``cpu_capability`` is the loaded torch's (None while torch is not imported:
    this function never imports it); ``dispatch`` is the pinned values this
    process's environment holds (None for those it lacks).
    """
    torch = sys.modules.get("torch")
    return {
        "python": platform.python_version(),
        "torch": _version("torch"),
        "numpy": _version("numpy"),
        "stable-baselines3": _version("stable-baselines3"),
        "gymnasium": _version("gymnasium"),
        "pymunk": _version("pymunk"),
        "dispatch": {name: os.environ.get(name) for name in PINNED},
        "cpu_capability": torch.backends.cpu.get_cpu_capability() if torch is not None else None,
    }
