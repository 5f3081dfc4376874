"""What DVC costs per stage call: ``python -m study.repro.overhead [--stage NAME] [--repeats N]``.

Every stage of ``study repro --backend local`` is one ``dvc repro -s STAGE``
call, and DVC reads ``dvc.lock`` (about 1.4 MB for the default study) in each
with ruamel.yaml's ``safe`` loader and records the stage in it. That loader is ruamel's
pure-Python parser unless its C extension, ``ruamel.yaml.clib``, is installed
(ruamel.yaml 0.19 no longer requires it; this project does). Printed, each as
the median of ``--repeats`` rounds, interleaved:

* the parse of this repository's ``dvc.lock`` with the pure-Python loader and
  with the C loader, in this process, and their ratio;
* the wall time of ``dvc status STAGE`` as a subprocess (the index, the lock
  and the stage's hashes: the work around every stage's command) with the
  loader this environment has;
* the CPU time of recording STAGE in a copy of ``dvc.lock`` (its entry changed,
  as after a rerun) the way DVC does it after every stage it runs
  (``modify_yaml``: round-trip parse, whole dump) and the way the study's DVC
  processes do it (``study.repro.dvc_lock``), and whether both wrote the same
  bytes;
* the CPU time of DVC's read of the lock and of STAGE's entry (``Lockfile``'s
  load: the whole parse and schema check) and the study's (``dvc_lock.load_lock``:
  that entry alone), and whether both read the same entry.

Run it from the repository root; it reads and writes nothing of the study's.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _parse_s(text: str, pure: bool) -> float:
    from ruamel.yaml import YAML

    began = time.perf_counter()
    YAML(typ="safe", pure=pure).load(text)
    return time.perf_counter() - began


def _status_s(stage: str) -> float:
    began = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dvc", "status", "-q", stage], check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - began


def _changed_entry(entry: dict) -> dict:
    """``entry`` as after a rerun that changed its first output's hash (the work DVC's record does is the same)."""
    changed = copy.deepcopy(entry)
    for out in changed.get("outs", []):
        for key in ("md5", "hash"):
            if key in out:
                out[key] = ("0" * 32) if out[key] != "0" * 32 else ("1" * 32)
                return changed
    changed["cmd"] = f"{changed.get('cmd', '')} "
    return changed


def _record_s(text: str, stage: str, entry: dict, modify) -> tuple[float, str]:
    """CPU seconds to record ``entry`` for ``stage`` in a copy of the lock through ``modify``, and the file written."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "dvc.lock"
        path.write_text(text)
        began = time.process_time()
        with modify(path) as data:  # as DVC's Lockfile.dump_stages: the old entry read, then the new one set
            data["stages"].get(stage, {})
            data["stages"].update({stage: entry})
        seconds = time.process_time() - began
        return seconds, path.read_text()


def _load_s(text: str, stage: str, lazy: bool) -> tuple[float, object]:
    """CPU seconds for DVC's read of a copy of the lock and of ``stage``'s entry (``Lockfile._load_yaml``: the
    whole parse and schema check, or ``study.repro.dvc_lock.load_lock``), and that entry."""
    from types import SimpleNamespace

    from dvc.schema import COMPILED_LOCKFILE_SCHEMA
    from dvc.utils import strictyaml

    from study.repro.dvc_lock import load_lock

    def dvcs_own(lockfile, **kwargs):
        return strictyaml.load(lockfile.path, COMPILED_LOCKFILE_SCHEMA, None, **kwargs)

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "dvc.lock"
        path.write_text(text)
        lockfile = SimpleNamespace(path=str(path), repo=SimpleNamespace(fs=None))
        began = time.process_time()
        data, _ = load_lock(lockfile, dvcs_own) if lazy else dvcs_own(lockfile)
        entry = data["stages"].get(stage)
        return time.process_time() - began, entry


def _bad(message: str) -> int:
    print(f"{PROG}: {message}", file=sys.stderr)
    return 2


def has_c_loader() -> bool:
    """Whether ruamel.yaml's C extension is importable here."""
    try:
        import _ruamel_yaml  # noqa: F401 - the extension module ruamel.yaml.clib installs
    except ImportError:
        return False
    return True


PROG = "python -m study.repro.overhead"


def lock_stages(text: str) -> list[str]:
    """The stage names a dvc.lock records (its ``stages`` keys, two spaces in), without parsing the whole file."""
    return [line[2:-1] for line in text.splitlines() if line.startswith("  ") and not line.startswith("   ")
            and line.endswith(":")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("--stage", default="train@final-control-0", help="the stage `dvc status` is asked about")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    lock = Path("dvc.lock")
    if not lock.is_file():
        return _bad("dvc.lock not found (or not a file); run this from the repository root")
    if args.repeats < 1:
        return _bad(f"--repeats must be an integer >= 1, got {args.repeats}; pass --repeats 1 or more")
    text = lock.read_text()
    stages = lock_stages(text)
    if args.stage not in stages:  # dvc status would fail at once and time nothing
        return _bad(f"--stage {args.stage!r} is not a stage dvc.lock records; name one, e.g. "
                    f"{', '.join(stages[:3])}")
    from dvc.utils.serialize._yaml import modify_yaml, parse_yaml

    from study.repro.dvc_lock import modify_lock

    c_loader = has_c_loader()
    entry = _changed_entry(parse_yaml(text, "dvc.lock")["stages"][args.stage])
    pure, fast, status, by_dvc, by_study, same = [], [], [], [], [], []
    load_dvc, load_study, same_entry = [], [], []
    for _ in range(args.repeats):
        pure.append(_parse_s(text, pure=True))
        if c_loader:
            fast.append(_parse_s(text, pure=False))
        status.append(_status_s(args.stage))
        dvc_s, dvc_text = _record_s(text, args.stage, entry, modify_yaml)
        study_s, study_text = _record_s(text, args.stage, entry, modify_lock)
        by_dvc.append(dvc_s)
        by_study.append(study_s)
        same.append(dvc_text == study_text)
        dvc_s, dvc_entry = _load_s(text, args.stage, lazy=False)
        study_s, study_entry = _load_s(text, args.stage, lazy=True)
        load_dvc.append(dvc_s)
        load_study.append(study_s)
        same_entry.append(dvc_entry == study_entry)
    print(f"dvc.lock: {len(text) / 1000:.0f} kB, {text.count(chr(10))} lines; medians of {args.repeats} rounds")
    print(f"parse, pure-Python loader: {statistics.median(pure):.3f} s")
    if c_loader:
        print(f"parse, C loader (ruamel.yaml.clib): {statistics.median(fast):.3f} s "
              f"({statistics.median(pure) / statistics.median(fast):.1f}x faster)")
    else:
        print("parse, C loader: ruamel.yaml.clib is not installed here")
    print(f"`dvc status {args.stage}` ({'C' if c_loader else 'pure-Python'} loader): {statistics.median(status):.2f} s")
    print(f"recording {args.stage} in dvc.lock, CPU: DVC's modify_yaml {statistics.median(by_dvc):.2f} s, "
          f"study.repro.dvc_lock {statistics.median(by_study):.2f} s "
          f"({statistics.median(by_dvc) / statistics.median(by_study):.1f}x less); "
          f"the same bytes written: {'yes' if all(same) else 'NO'} in {sum(same)} of {len(same)} rounds")
    print(f"reading dvc.lock and {args.stage}'s entry, CPU: DVC's Lockfile load {statistics.median(load_dvc):.2f} s, "
          f"study.repro.dvc_lock {statistics.median(load_study):.3f} s; the same entry: "
          f"{'yes' if all(same_entry) else 'NO'} in {sum(same_entry)} of {len(same_entry)} rounds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
