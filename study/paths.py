"""Where results live by default. dvc.yaml passes every path explicitly; these are for manual runs."""

from pathlib import Path

RESULTS = Path("results")
RUNS = RESULTS / "runs"
TABLES = RESULTS / "tables"
PLOTS = RESULTS / "plots"
METRICS = RESULTS / "metrics.json"
BASELINE = RUNS / "baseline"
BESTKNOWN = RUNS / "bestknown"
BANGBANG = {mode: RUNS / f"bangbang-{mode}" for mode in ("zero", "random")}
"""The bang-bang follower's run directories, by random-target velocity mode."""
BENCH = RESULTS / "bench" / "train.json"  # python -m study.tools.bench train --out
