"""Where results live by default. dvc.yaml passes every path explicitly; these are for manual runs."""

from pathlib import Path

RESULTS = Path("results")
RUNS = RESULTS / "runs"
TABLES = RESULTS / "tables"
PLOTS = RESULTS / "plots"
METRICS = RESULTS / "metrics.json"
BASELINE = RUNS / "baseline"
