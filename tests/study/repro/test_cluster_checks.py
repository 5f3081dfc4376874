"""The Ray driver's decisions (``study/repro/cluster.py``), on plain data: no Ray, no DVC, no cluster.

These must pass without the ``ray`` extra: nothing here imports Ray, and importing the driver's module
must not import it either (its Ray code runs only once ``study repro --backend ray`` connects).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from study.repro import cluster
from study.repro.cluster import (FAILED, FRESH, INPUTS_CHANGED, RAN, READY, RECHECK, SKIP, SKIPPED, STALE, WAITING,
                                 environment_differences, exit_failure, failure_line, failure_report, freshness,
                                 log_header, log_text, progress, stage_timing, stages_in, summary_text, task_failure,
                                 upstream_verdict, worker_failure, workspace_failure)

ENVIRONMENT = {"python": "3.11.7", "torch": "2.13.0", "numpy": "2.1.0"}
DIGEST = "a" * 64


def result(**changes) -> dict:
    """A worker's result as ``worker.run_stage`` returns it for a stage that succeeded."""
    found = {"name": "train@a", "node": "node-1", "host": "worker-1", "environment": dict(ENVIRONMENT),
             "started": 0.0, "inputs_digest": DIGEST, "outputs": b"tar", "returncode": 0, "log": "trained\n",
             "command_s": 12.34, "task_s": 12.5}
    found.update(changes)
    return found


def test_importing_the_driver_does_not_import_ray():
    # A fresh interpreter: in a full test session another module may have imported Ray already.
    code = "import sys, study.repro.cluster; sys.exit('ray' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


@pytest.mark.parametrize(("upstream", "verdict"), [
    ([], READY),
    ([RAN, FRESH], READY),
    ([RAN, None], WAITING),
    ([FAILED, None], WAITING),  # the stage waits for every upstream stage before it is resolved
    ([RAN, FAILED], SKIP),
    ([FRESH, SKIPPED], SKIP),  # two stages below a failure: skipped too
])
def test_a_stage_waits_for_its_upstream_stages_and_is_skipped_below_a_failure(upstream, verdict):
    assert upstream_verdict(upstream) == verdict


def test_a_stage_dvc_found_up_to_date_is_asked_again_only_when_something_upstream_ran():
    assert freshness(True, [FRESH]) == STALE
    assert freshness(True, [RAN]) == STALE
    assert freshness(False, []) == FRESH
    assert freshness(False, [FRESH, FRESH]) == FRESH
    assert freshness(False, [FRESH, RAN]) == RECHECK


def test_a_result_that_passes_every_check_is_recorded():
    assert worker_failure(result(), DIGEST, ENVIRONMENT) is None
    assert workspace_failure(DIGEST, DIGEST) is None


def test_a_failed_command_is_reported_by_its_exit_code_before_any_other_check():
    failing = result(returncode=3, outputs=None, environment={}, inputs_digest="b" * 64)
    assert worker_failure(failing, DIGEST, ENVIRONMENT) == "exit 3"
    assert exit_failure(0) is None and exit_failure(2) == "exit 2"


def test_other_package_versions_on_a_node_are_refused_naming_each_package():
    node = {**ENVIRONMENT, "torch": "2.12.0"}
    message = worker_failure(result(environment=node), DIGEST, ENVIRONMENT)
    assert message.startswith("node worker-1 ran other versions than the driver (node, driver): ")
    assert "{'torch': ('2.12.0', '2.13.0')}" in message and "install the same environment on every node" in message
    assert environment_differences({**node, "mcap": "1.0"}, ENVIRONMENT) == {"torch": ("2.12.0", "2.13.0"),
                                                                             "mcap": ("1.0", None)}


def test_a_package_missing_only_on_the_node_still_fails_the_stage():
    node = {key: value for key, value in ENVIRONMENT.items() if key != "numpy"}
    assert worker_failure(result(environment=node), DIGEST, ENVIRONMENT).startswith("node worker-1 ran other")


def test_inputs_other_than_those_sent_fail_the_stage_on_either_side():
    assert worker_failure(result(inputs_digest="b" * 64), DIGEST, ENVIRONMENT) == INPUTS_CHANGED  # the worker's copy
    assert workspace_failure(DIGEST, "c" * 64) == INPUTS_CHANGED  # the driver's workspace, edited meanwhile
    assert "rerun study repro" in INPUTS_CHANGED


def test_a_task_that_raised_is_reported_by_the_error_s_first_line():
    error = "The worker died unexpectedly while executing this task.\n  traceback ...\n"
    assert task_failure(error) == "the task failed: The worker died unexpectedly while executing this task."


def test_the_log_starts_with_the_provenance_header():
    header = log_header("train@a", "abc123", result(started=86400.0, returncode=3))
    assert header == {"stage": "train@a", "backend": "ray", "driver revision": "abc123",
                      "started": "1970-01-02T00:00:00Z", "node": "node-1", "host": "worker-1", "exit": 3,
                      "command_s": "12.3", "versions": json.dumps(ENVIRONMENT, sort_keys=True)}
    text = log_text({"stage": "train@a", "exit": 3}, "boom\n")
    assert text == "# stage: train@a\n# exit: 3\nboom\n"


def test_a_stage_s_timing_comes_from_its_result():
    assert stage_timing(result(), turnaround_s=20.0) == {"node": "node-1", "host": "worker-1", "command_s": 12.34,
                                                        "task_s": 12.5, "turnaround_s": 20.0}


def test_the_failure_line_names_the_log_when_there_is_one():
    log = Path("results/logs/broken.log")
    assert failure_line("broken", "exit 3", log) == "FAILED broken: exit 3; log: results/logs/broken.log"
    assert failure_line("broken", "the task failed: x", None) == "FAILED broken: the task failed: x"


STATES = {"fine": RAN, "broken": FAILED, "after_broken": SKIPPED, "after_fine": RAN, "old": FRESH,
          "also_broken": FAILED}


def test_the_report_names_the_failed_stages_in_order_and_counts_the_skipped_ones():
    assert stages_in(STATES, FAILED) == ["broken", "also_broken"]
    assert progress(2, STATES) == "running or queued 2, failed 2"
    assert failure_report(STATES) == ("study repro: 2 stages failed (broken, also_broken); 1 downstream of them "
                                      "skipped; logs in results/logs")
    assert failure_report({"fine": RAN, "old": FRESH}) is None
    assert failure_report({}) is None


def test_the_summary_keeps_its_format():
    timings = {"fine": {"command_s": 1.5, "task_s": 1.6, "record_s": 0.5}}
    text = summary_text({"fine": RAN, "broken": FAILED}, timings, wall_s=9.0)
    assert text.endswith("}\n")
    assert json.loads(text) == {"wall_s": 9.0, "states": {"fine": RAN, "broken": FAILED}, "timings": timings,
                                "resumed": {}}
    assert text == json.dumps({"wall_s": 9.0, "states": {"fine": "ran", "broken": "failed"}, "timings": timings,
                               "resumed": {}}, indent=1, sort_keys=True) + "\n"
    resumed = json.loads(summary_text({"fine": RAN}, timings, wall_s=9.0, resumed={"fine": 60000}))["resumed"]
    assert resumed == {"fine": 60000}
    assert cluster.SUMMARY == Path("results/logs/repro-ray.json")
