"""study.repro.resumes: a resumed training is found in its log and named with the fix."""

from study.repro import resumes


def test_the_resume_line_is_found_among_dvc_s_lines_and_a_clean_log_has_none():
    log = ("WARNING: Process '-c --wait-for-lock repro -s train@x' (Pid 1) had been killed.\n"
           "Running stage 'train@x':\n> study train --out results/runs/my runs/x\n"
           "resuming results/runs/my runs/x from step 60000\r\n 100% 30,000/30,000\n")
    assert resumes.resumed_step(log) == 60000
    assert resumes.resumed_step("Running stage 'train@x':\n> study train\nwrote results/runs/x\n") is None
    assert resumes.resumed_step("Stage 'train@x' didn't change, skipping\n") is None
    assert resumes.resumed_step("not resuming results/runs/x from step 5\n") is None  # a line of its own only


def test_the_report_names_each_stage_and_step_and_the_command_that_retrains_one():
    assert resumes.report({}) is None
    line = resumes.report({"train@a-direct-4": 60000, "train_moving@b-control-0": 75000})
    assert "2 training stages resumed from a checkpoint" in line
    assert "train@a-direct-4 (at step 60000), train_moving@b-control-0 (at step 75000)" in line
    assert "not byte-identical" in line and "dvc repro -f -s train@a-direct-4" in line
    assert "study repro --no-resume" in line
