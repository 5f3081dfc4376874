"""The study end to end on the smoke profile: train, evaluate (eval.json, runs.mcap), baseline, tables, plots."""

import csv
import json
import math
import shutil
from pathlib import Path

import pytest
import yaml

from study.cli import main

ROOT = Path(__file__).resolve().parents[2]
ACTION_REPEAT = yaml.safe_load((ROOT / "params.yaml").read_text())["env"]["action_repeat"]  # the smoke profile's too
RESIDUAL_VARIANT = next(iter(yaml.safe_load((ROOT / "params.yaml").read_text())["matrix"]["residual_stages"].values()))[
    "variant"]  # the design of the study's first residual stage
TABLE_STAGES = [("angle_full_path", "control"), ("angle_full_path", "direct"), ("final", "control"), ("final", "direct")]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    work = tmp_path_factory.mktemp("study")
    shutil.copy(ROOT / "params.yaml", work / "params.yaml")
    params = ["--params", str(work / "params.yaml"), "--profile", "smoke"]
    runs = work / "runs"
    for variant, approach in TABLE_STAGES:
        stage = ["--variant", variant, "--approach", approach, "--seed", "0"]
        run_dir = runs / f"{variant}-{approach}-zero-0"
        assert main(["train", *stage, *params, "--out", str(run_dir), "--no-progress"]) == 0
        assert main(["evaluate", *stage, *params, "--run-dir", str(run_dir)]) == 0
    moving = ["--variant", "final", "--approach", "direct", "--seed", "0", "--target-velocity", "random"]
    run_dir = runs / "final-direct-random-0"
    assert main(["train", *moving, *params, "--out", str(run_dir), "--no-progress"]) == 0
    assert main(["evaluate", *moving, *params, "--run-dir", str(run_dir)]) == 0
    residual = ["--variant", RESIDUAL_VARIANT, "--approach", "residual", "--seed", "0"]
    run_dir = runs / f"{RESIDUAL_VARIANT}-residual-zero-0"
    assert main(["train", *residual, *params, "--out", str(run_dir), "--no-progress"]) == 0
    assert main(["evaluate", *residual, *params, "--run-dir", str(run_dir)]) == 0
    assert main(["baseline", *params, "--out", str(runs / "baseline")]) == 0
    for mode in ("zero", "random"):
        assert main(["bangbang", *params, "--target-velocity", mode, "--out", str(runs / f"bangbang-{mode}")]) == 0
    assert main(["bestknown", *params, "--out", str(runs / "bestknown")]) == 0
    assert main(["tables", "--runs", str(runs), "--out", str(work / "tables"), "--metrics", str(work / "metrics.json")]) == 0
    assert main(["plots", "--runs", str(runs), "--out", str(work / "plots")]) == 0
    return work


def test_train_writes_model_resolved_config_curve_and_checkpoints(workdir):
    run = workdir / "runs" / "final-direct-zero-0"
    from study.policy.algorithms import load_model
    model = load_model(run / "model.zip")
    from stable_baselines3 import DDPG
    assert isinstance(model, DDPG) and model.observation_space.shape == (24,) and model.action_space.shape == (3,)
    smoke = yaml.safe_load((workdir / "params.yaml").read_text())["profiles"]["smoke"]["train"]
    assert [m.out_features for m in model.policy.actor.mu if hasattr(m, "out_features")] == [*smoke["net_arch"], 3]
    every = smoke["checkpoint_every"]
    assert sorted(p.name for p in (run / "checkpoints").glob("model_*_steps.zip")) == [
        f"model_{step}_steps.zip" for step in range(every, smoke["total_timesteps"] + 1, every)]
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["stage"] == {"variant": "final", "approach": "direct", "target_velocity": "zero", "seed": 0,
                              "name": "final-direct-zero-0"}
    assert saved["config"]["profile"] == "smoke"
    assert saved["config"]["train"]["total_timesteps"] == 300
    # beside the params as read (a sigma per approach), the one this stage trained with
    assert saved["config"]["train"]["action_noise_sigma"] == {"control": 0.05, "direct": 0.2, "residual": 0.05}
    assert saved["trained_with"]["train"]["action_noise_sigma"] == 0.2
    assert saved["trained_with"]["env"]["plan_observation"] == {"control": True, "direct": False}
    with (run / "curve.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows and list(rows[0]) == ["timestep", "steps", "total_reward", "success"]
    assert int(rows[-1]["timestep"]) <= 300
    with (run / "evals.csv").open() as handle:
        evals = list(csv.DictReader(handle))
    assert [int(r["timestep"]) for r in evals] == [100, 200, 300]
    eval_targets = yaml.safe_load((workdir / "params.yaml").read_text())["profiles"]["smoke"]["train"]["eval_targets"]
    for row in evals:  # a fraction of the fixed evaluation targets
        assert float(row["success_rate"]) * eval_targets in range(eval_targets + 1)


def test_same_seed_trains_the_same_bytes_and_another_seed_does_not(workdir, tmp_path):
    params = ["--params", str(workdir / "params.yaml"), "--profile", "smoke"]
    stage = ["--variant", "final", "--approach", "direct"]
    assert main(["train", *stage, "--seed", "0", *params, "--out", str(tmp_path / "again"), "--no-progress"]) == 0
    assert main(["train", *stage, "--seed", "1", *params, "--out", str(tmp_path / "other"), "--no-progress"]) == 0
    original = workdir / "runs" / "final-direct-zero-0"
    for name in ("model.zip", "curve.csv", "evals.csv", "checkpoints/model_200_steps.zip"):
        assert (tmp_path / "again" / name).read_bytes() == (original / name).read_bytes(), name
    assert (tmp_path / "other" / "model.zip").read_bytes() != (original / "model.zip").read_bytes()
    assert (tmp_path / "other" / "curve.csv").read_bytes() != (original / "curve.csv").read_bytes()


def test_baseline_reproduces_the_thesis_no_rl_times(workdir):
    """The no-RL control is deterministic on the diagonal: each run ends on the same 50 ms decision, within 1.1 % and
    2.1 % of the thesis's means."""
    summary = json.loads((workdir / "runs" / "baseline" / "eval.json").read_text())
    for situation, ours_ms, thesis_ms in (("right_angle", 4500.0, 4454.6), ("opposite_angle", 4650.0, 4553.7)):
        runs = summary["diagonal"][situation]
        assert [r["time_ms"] for r in runs] == [ours_ms, ours_ms] and all(r["completed"] for r in runs)
        assert abs(ours_ms - thesis_ms) / thesis_ms < 0.022
        assert all(6.93 < r["path_length_m"] < 7.9 for r in runs)  # the diagonal is 6.93 m; the control curves


def test_evaluation_reports_timeouts_instead_of_dropping_runs(workdir):
    """A 300-step smoke policy does not cross the diagonal: its runs are reported as timeouts, all of them."""
    summary = json.loads((workdir / "runs" / "final-direct-zero-0" / "eval.json").read_text())
    for situation in ("right_angle", "opposite_angle"):
        runs = summary["diagonal"][situation]
        assert len(runs) == 2  # the smoke profile's diagonal_runs
        for run in runs:
            assert run["timeout"] and not run["completed"] and run["time_ms"] is None
            # it ran to the evaluation's time limit (400 ticks in the smoke profile), one step per action
            assert run["steps"] == math.ceil(400 / ACTION_REPEAT)
    random = summary["random_targets"]
    assert random["n"] == 3 and len(random["runs"]) == 3
    assert random["success_rate"] == sum(r["completed"] for r in random["runs"]) / 3
    assert random["own_success_rate"] == sum(r["own_completed"] for r in random["runs"]) / 3
    baseline = json.loads((workdir / "runs" / "baseline" / "eval.json").read_text())
    assert all(r["completed"] and not r["timeout"] and r["time_ms"] > 0 for r in baseline["diagonal"]["right_angle"])


def test_tables_have_the_thesis_layout(workdir):
    table2 = (workdir / "tables" / "table2.md").read_text().splitlines()
    assert table2[0].startswith("# Table 2")
    assert "Without RL (ms)" in table2[2] and "thesis With aid of control (ms)" in table2[2]
    body = [line for line in table2 if line.startswith("| ")][1:]
    assert [row.split(" | ")[0] for row in body] == ["| 1", "| 2", "| mean", "| mean, all seeds"]
    assert "4454.6" in body[2]  # the thesis's mean beside ours
    for name in ("table1", "table2", "table3", "ablation", "findings"):
        assert (workdir / "tables" / f"{name}.csv").is_file()
    ablation = (workdir / "tables" / "ablation.md").read_text()
    assert "| final | direct | zero | DDPG | 1 |" in ablation  # the ablation names the algorithm
    assert "Without aid of control, DDPG (ms)" in table2[2]  # and so do Tables 1-3
    metrics = json.loads((workdir / "metrics.json").read_text())
    assert metrics["table2_no_rl_mean_ms"] > 4000


def test_every_run_carries_its_bound_and_the_tables_show_ratios_to_it(workdir):
    summary = json.loads((workdir / "runs" / "baseline" / "eval.json").read_text())
    for run in [*summary["diagonal"]["right_angle"], *summary["random_targets"]["runs"]]:
        assert 0.0 < run["bound_ms"] < run["time_ms"]  # a lower bound: below the no-RL control's every time
    follower = json.loads((workdir / "runs" / "bangbang-zero" / "eval.json").read_text())
    for situation, runs in summary["diagonal"].items():  # the same starts and targets for every planner: one bound
        assert [r["bound_ms"] for r in follower["diagonal"][situation]] == [r["bound_ms"] for r in runs]
        assert all(f["bound_ms"] < f["time_ms"] for f in follower["diagonal"][situation])
    table2 = (workdir / "tables" / "table2.md").read_text().splitlines()
    header = next(line for line in table2 if line.startswith("| run"))
    assert "| lower bound (ms) |" in header and header.rstrip().endswith("| Best known planner (ms) | Bang-bang (ms) |")
    body = [line for line in table2 if line.startswith("| ")][1:]
    cells = body[0].split(" | ")
    assert cells[2].endswith("x)") and "(1." in cells[2]  # the no-RL time and its ratio, e.g. "4525 (1.18x)"
    assert "x)" in cells[-1]  # the bang-bang time and its ratio
    ablation = (workdir / "tables" / "ablation.md").read_text()
    assert "diagonal time / bound" in ablation
    assert "| bang-bang | direct | zero |" in ablation and "| bang-bang | direct | random |" in ablation
    assert "| no RL | control | zero |" in ablation and "| best known planner | direct | zero |" in ablation
    assert "success, common criterion" in ablation and "success, own criterion" in ablation
    metrics = json.loads((workdir / "metrics.json").read_text())
    assert metrics["table2_bound_mean_ms"] < metrics["table2_no_rl_mean_ms"]
    assert metrics["table2_bangbang_mean_ms"] < metrics["table2_no_rl_mean_ms"]
    assert metrics["table2_bestknown_mean_ms"] <= metrics["table2_bangbang_mean_ms"] * 1.05
    # a true lower bound: every planner's ratio is above 1
    assert 1.0 < metrics["table2_bestknown_mean_ratio_to_bound"] < metrics["table2_no_rl_mean_ratio_to_bound"]
    assert 1.0 < metrics["table2_bangbang_mean_ratio_to_bound"] < metrics["table2_no_rl_mean_ratio_to_bound"]
    for key in ("success_rate", "own_success_rate"):
        assert metrics[f"{key}_final_direct_zero"] is not None and metrics[f"{key}_no_rl_control_zero"] == 1.0
    assert metrics["success_rate_bangbang_direct_random"] is not None


def test_bangbang_reaches_non_zero_target_velocities(workdir):
    summary = json.loads((workdir / "runs" / "bangbang-random" / "eval.json").read_text())
    assert summary["stage"]["policy"] == "bangbang" and summary["stage"]["target_velocity"] == "random"
    assert summary["random_targets"]["success_rate"] > 0.5


def test_plots_are_png_files(workdir):
    names = sorted(p.name for p in (workdir / "plots").glob("*.png"))
    learning = sorted({"learning_angle_full_path.png", "learning_final.png", f"learning_{RESIDUAL_VARIANT}.png"})
    assert names == ["heading_near_target.png", *learning, "pass_run.png",
                     "profile_ablation.png", "profile_table1.png", "profile_table2.png", "profile_table3.png",
                     "routes_table1.png", "routes_table2.png", "routes_table3.png"]
    for name in names:
        assert (workdir / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_each_figure_draws_the_runs_it_was_given(workdir, tmp_path, monkeypatch):
    """The figures' content, read off the matplotlib figures before they are saved: one line per planner with runs."""
    from study.report import plots

    drawn = {}

    def keep(figure, path):
        drawn[path.name] = [[line.get_label() for line in axis.get_lines() if not line.get_label().startswith("_")]
                            for axis in figure.axes]
        plots.plt.close(figure)

    monkeypatch.setattr(plots, "_save", keep)
    plots.write_plots(workdir / "runs", tmp_path)
    planners = [plots.LABELS[c] for c in ("no_rl", "control", "direct", "bestknown", "bangbang")]
    with_residual = [plots.LABELS[c] for c in ("no_rl", "control", "direct", "residual", "bestknown", "bangbang")]
    assert drawn["routes_table1.png"] == [planners]  # angle_full_path: no residual stage
    for name in ("routes_table2.png", "routes_table3.png"):
        assert drawn[name] == [with_residual]
    residual_curve = ["residual (1 seeds)"]  # in its own design's figure
    final_curves = ["control (1 seeds)", "direct (1 seeds)", *(residual_curve if RESIDUAL_VARIANT == "final" else [])]
    assert drawn["learning_final.png"] == [final_curves] * 2
    if RESIDUAL_VARIANT != "final":
        assert drawn[f"learning_{RESIDUAL_VARIANT}.png"] == [residual_curve] * 2
    assert drawn["heading_near_target.png"] == [["angle_full_path, control", "angle_full_path, direct", "final, control",
                                                 "final, direct"]]
    assert drawn["profile_table1.png"] == [[f"{label} (2 runs)" for label in planners]]  # smoke: 2 diagonal runs
    for name in ("profile_table2.png", "profile_table3.png"):  # every run of every planner
        assert drawn[name] == [[f"{label} (2 runs)" for label in with_residual]]
    assert drawn["profile_ablation.png"] == [
        ["angle_full_path (3 runs)", "final (3 runs)", f"{plots.LABELS['residual']} (3 runs)",
         f"{plots.LABELS['no_rl']} (3 runs)",
         f"{plots.LABELS['bestknown']} (3 runs)", f"{plots.LABELS['bangbang']} (3 runs)"]] * 2
    pass_labels = drawn["pass_run.png"][0]
    assert pass_labels[0] == "the target's line of motion" and len(pass_labels) == 4  # line, follower, learned, start
    assert pass_labels[1].startswith("bang-bang follower (") and pass_labels[2].startswith(
        "single component, final (")


def test_evaluation_writes_a_trajectory_log_per_stage(workdir):
    for run in [*(f"{v}-{a}-zero-0" for v, a in TABLE_STAGES), "baseline"]:
        run_dir = workdir / "runs" / run
        assert (run_dir / "runs.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"
        assert not (run_dir / "routes.npz").exists()


def test_plots_need_only_the_evaluation_files(workdir, tmp_path):
    """No model, no checkpoint, no rerun: eval.json, runs.mcap and curve.csv are enough."""
    for run_dir in (workdir / "runs").iterdir():
        for name in ("eval.json", "runs.mcap", "curve.csv", "evaluate.complete.json", "train.complete.json"):
            if (run_dir / name).is_file():
                (tmp_path / "runs" / run_dir.name).mkdir(parents=True, exist_ok=True)
                shutil.copy(run_dir / name, tmp_path / "runs" / run_dir.name / name)
    assert main(["plots", "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "plots")]) == 0
    for name in ("routes_table2.png", "heading_near_target.png"):
        assert (tmp_path / "plots" / name).read_bytes() == (workdir / "plots" / name).read_bytes()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--variant", "finale", "--approach", "direct", "--profile", "smoke"], "valid: initial"),
        (["train", "--variant", "final", "--approach", "hierarchical", "--profile", "smoke"], "valid: control, direct"),
        (["train", "--variant", "final", "--approach", "direct", "--profile", "quick"], "unknown profile 'quick'"),
        (["evaluate", "--variant", "final", "--approach", "direct", "--run-dir", "nowhere"], "nowhere/model.zip not found"),
        (["tables", "--runs", "nowhere"], "nowhere not found"),
    ],
)
def test_bad_input_exits_2_with_one_clear_message(argv, message, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ("train:\n  total_timestep: 10\n", "did you mean 'total_timesteps'"),  # unknown key
        ("train:\n  batch_size: many\n", "train.batch_size must be an integer"),  # wrong type
        ("train:\n  total_timesteps: 0\n", "train.total_timesteps must be > 0"),  # out of range
        ("reward:\n  angle_tolerance_rad: -1\n", "reward.angle_tolerance_rad must be > 0"),
        ("env:\n  min_separation_m: 9.0\n", "does not fit on field 'hardware'"),  # impossible on the field
        ("matrix:\n  approaches: [hierarchical]\n", "unknown approach 'hierarchical'"),
    ],
)
def test_bad_params_file_exits_2_before_anything_runs(params, message, tmp_path, capsys):
    full = yaml.safe_load((ROOT / "params.yaml").read_text())
    for section, values in yaml.safe_load(params).items():  # the bad value on top of a complete file
        full[section] = {**full[section], **values}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(full))
    out = tmp_path / "run"
    argv = ["train", "--variant", "final", "--approach", "direct", "--params", str(tmp_path / "params.yaml"),
            "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_corrupt_model_is_named(tmp_path, capsys):
    from study import atomic

    with atomic.output_set(tmp_path, "train") as outputs:  # a complete set whose model is damaged
        outputs.path("model.zip").write_bytes(b"not a zip")
    argv = ["evaluate", "--variant", "final", "--approach", "direct", "--profile", "smoke",
            "--params", str(ROOT / "params.yaml"), "--run-dir", str(tmp_path)]
    assert main(argv) == 2
    assert "model.zip is not a loadable stable-baselines3 model" in capsys.readouterr().err


def test_moving_stages_get_table4s_pass_runs_with_their_bounds_and_the_figure(workdir):
    for stage in ("final-direct-random-0", "bangbang-random"):
        passes = json.loads((workdir / "runs" / stage / "eval.json").read_text())["passes"]
        assert passes["n"] == 2 and [r["direction"] for r in passes["runs"]] == ["along", "across"]
        for run in passes["runs"]:
            assert 1.0 <= run["target_speed_m_s"] <= 2.0
            assert 0 < run["bound_ms"] <= run["plan_ms"]  # the bang-bang plan is never below the lower bound
    zero = json.loads((workdir / "runs" / "final-direct-zero-0" / "eval.json").read_text())
    assert "passes" not in zero
    follower = json.loads((workdir / "runs" / "bangbang-random" / "eval.json").read_text())["passes"]
    assert follower["success_rate"] == 1.0  # every pass run is one the follower reaches
    table = (workdir / "tables" / "table4.md").read_text()
    assert "bang-bang (ms, x plan)" in table and "final direct, DDPG (ms, x plan)" in table
    rows = list(csv.reader((workdir / "tables" / "table4.csv").open()))
    assert [r[0] for r in rows[1:3]] == ["1", "2"] and rows[3][0] == "complete"
    metrics = json.loads((workdir / "metrics.json").read_text())
    assert metrics["table4_bangbang_complete"] == 1.0 and "table4_final_direct_complete" in metrics
    assert (workdir / "plots" / "pass_run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_residual_stage_trains_at_its_own_ticks_and_fills_its_columns_and_the_route_table(workdir):
    run = workdir / "runs" / f"{RESIDUAL_VARIANT}-residual-zero-0"
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["stage"]["approach"] == "residual" and saved["config"]["residual"]["action_repeat"] == 4
    from study.policy.algorithms import load_model
    model = load_model(run / "model.zip")
    assert model.action_space.shape == (3,) and model.observation_space.shape == (27,)  # the follower's command too
    evaluated = json.loads((run / "eval.json").read_text())
    assert evaluated["stage"]["approach"] == "residual" and evaluated["routes"]["n"] == 20
    for name in ("table2", "table3"):
        header = next(csv.reader((workdir / "tables" / f"{name}.csv").open()))
        assert f"Residual over the follower ({RESIDUAL_VARIANT}), DDPG+BC (ms)" in header  # TD3+BC's actor loss, named
    routes = list(csv.reader((workdir / "tables" / "routes.csv").open()))
    assert routes[0] == ["route", "Without RL", "Bang-bang", "Best known planner", "With aid of control",
                         "Without aid of control", f"Residual over the follower ({RESIDUAL_VARIANT})"]
    assert routes[1][0] == "held_out/long/0" and [r[0] for r in routes].count("complete") == 1
    metrics = json.loads((workdir / "metrics.json").read_text())
    assert metrics["routes_compared"] == 20 and metrics["routes_bangbang_complete"] == 1.0
    assert "routes_residual_faster_than_hand_made" in metrics
    findings = (workdir / "tables" / "findings.md").read_text()
    assert "a learned planner is faster than the best hand-made planner" in findings
    assert "routes, over" in findings and "residual" in findings
    assert (workdir / "plots" / "learning_final.png").is_file()


def test_the_pages_summary_gains_the_residual_column_and_the_routes_row_where_the_study_has_them(workdir, capsys):
    from study.tools import results_summary

    assert results_summary.main(["--results", str(workdir)]) == 0
    out = capsys.readouterr().out
    assert "| single component (ms), ours / thesis | residual over the follower (ms) | best known planner" in out
    assert f"`{RESIDUAL_VARIANT}`, residual over the follower |" in out
    assert "| [routes](results/tables/routes.md), 20 held-out routes: complete, mean time x bound | - |" in out
    assert "`time_to_go`, with control" not in out  # Tables 2-3 mark its columns absent: no stage trained it


@pytest.mark.parametrize(
    ("run", "flags", "message"),
    [
        ("final-control-zero-0", ["--approach", "direct"],
         "trained with approach 'control' and target velocity 'zero': its observation has 27 values and its action 5, "
         "the environment of --approach direct --target-velocity zero 24 and 3; pass --approach control --target-velocity zero"),
        ("final-direct-random-0", ["--approach", "direct"],
         "trained with approach 'direct' and target velocity 'random': its observation has 27 values and its action 3, "
         "the environment of --approach direct --target-velocity zero 24 and 3; pass --approach direct --target-velocity random"),
    ],
)
def test_a_model_of_another_approach_is_refused_before_any_run(workdir, tmp_path, capsys, run, flags, message):
    copy = tmp_path / run
    shutil.copytree(workdir / "runs" / run, copy)
    argv = ["evaluate", "--variant", "final", *flags, "--seed", "0", "--profile", "smoke",
            "--params", str(workdir / "params.yaml"), "--run-dir", str(copy)]
    before = {p.name: p.read_bytes() for p in copy.iterdir() if p.is_file()}
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in copy.iterdir() if p.is_file()} == before  # nothing written


def test_tables_refuse_an_evaluation_whose_log_is_from_another_run(workdir, tmp_path, capsys):
    runs = tmp_path / "runs"
    shutil.copytree(workdir / "runs", runs, ignore=shutil.ignore_patterns("checkpoints", "model.zip"))
    # what a kill between runs.mcap and eval.json leaves: the new log beside the old summary
    shutil.copy(runs / "final-direct-zero-0" / "runs.mcap", runs / "final-control-zero-0" / "runs.mcap")
    argv = ["tables", "--runs", str(runs), "--out", str(tmp_path / "tables"), "--metrics", str(tmp_path / "m.json")]
    assert main(argv) == 2
    assert "final-control-zero-0: runs.mcap is not the set evaluate.complete.json records" in capsys.readouterr().err
    assert not (tmp_path / "tables").exists()


def test_evaluate_refuses_a_model_that_is_not_its_sets(workdir, tmp_path, capsys):
    copy = tmp_path / "final-direct-zero-0"
    shutil.copytree(workdir / "runs" / "final-direct-zero-0", copy)
    # what a kill between two of training's moves leaves: another run's model beside this record
    shutil.copy(workdir / "runs" / "final-control-zero-0" / "model.zip", copy / "model.zip")
    argv = ["evaluate", "--variant", "final", "--approach", "direct", "--seed", "0", "--profile", "smoke",
            "--params", str(workdir / "params.yaml"), "--run-dir", str(copy)]
    assert main(argv) == 2
    assert "model.zip is not the set train.complete.json records" in capsys.readouterr().err


def test_config_yaml_records_the_versions_and_the_pin_and_model_zip_no_host_details(workdir):
    import platform
    import zipfile
    from importlib import metadata

    from study import dispatch

    run = workdir / "runs" / "final-direct-zero-0"
    versions = yaml.safe_load((run / "config.yaml").read_text())["versions"]
    assert versions == {"python": platform.python_version(), "torch": metadata.version("torch"),
                        "numpy": metadata.version("numpy"), "stable-baselines3": metadata.version("stable-baselines3"),
                        "gymnasium": metadata.version("gymnasium"), "pymunk": metadata.version("pymunk"),
                        "dispatch": dispatch.PINNED, "cpu_capability": dispatch.CAPABILITY}
    for model in (run / "model.zip", run / "checkpoints" / "model_200_steps.zip"):
        info = zipfile.ZipFile(model).read("system_info.txt").decode()
        assert "- PyTorch: " in info and "- Stable-Baselines3: " in info  # the versions stay
        assert "OS:" not in info and "GPU" not in info and platform.release() not in info, info


def test_training_leaves_no_folder_in_the_temporary_directory(workdir, tmp_path):
    import tempfile

    before = set(Path(tempfile.gettempdir()).glob("SB3-*"))
    params = ["--params", str(workdir / "params.yaml"), "--profile", "smoke"]
    stage = ["--variant", "final", "--approach", "control", "--seed", "3"]
    assert main(["train", *stage, *params, "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    assert set(Path(tempfile.gettempdir()).glob("SB3-*")) == before  # SB3's default logger would add one per learn


def test_train_refuses_an_out_path_under_a_file_before_any_step(workdir, tmp_path, capsys):
    (tmp_path / "taken").write_text("a file")
    params = ["--params", str(workdir / "params.yaml"), "--profile", "smoke"]
    stage = ["--variant", "final", "--approach", "control", "--seed", "0"]
    for out in (tmp_path / "taken", tmp_path / "taken" / "run"):
        assert main(["train", *stage, *params, "--out", str(out), "--no-progress"]) == 2
        assert f"{tmp_path / 'taken'} is a file, not a directory" in capsys.readouterr().err
    assert (tmp_path / "taken").read_text() == "a file"


def _copy_runs(workdir, into: Path, keep) -> Path:
    for run_dir in (workdir / "runs").iterdir():
        if keep(run_dir.name):
            shutil.copytree(run_dir, into / run_dir.name)
    return into


def test_a_reduced_matrix_writes_every_table_and_figure_it_allows_marking_what_is_absent(workdir, tmp_path, capsys):
    # only final, control: no angle_full_path design, no direct approach, no best known planner, no moving stage
    runs = _copy_runs(workdir, tmp_path / "runs", lambda name: name in ("final-control-zero-0", "baseline",
                                                                        "bangbang-zero"))
    out = tmp_path / "tables"
    assert main(["tables", "--runs", str(runs), "--out", str(out), "--metrics", str(tmp_path / "metrics.json")]) == 0
    err = capsys.readouterr().err
    table1 = (out / "table1.md").read_text()
    body = [line.split(" | ") for line in table1.splitlines() if line.startswith("| ")]
    header = body[0]
    for row in body[2:]:  # no angle_full_path run: its learned columns are absent in every row, the planners are not
        assert row[header.index("With aid of control (ms)")] == "absent"
        assert row[header.index("Without aid of control (ms)")] == "absent"
        assert row[header.index("Best known planner (ms)")] == "absent"
        assert "absent" not in row[header.index("Without RL (ms)")]
    assert ("Absent (no evaluated run): With aid of control: run `study repro evaluate@angle_full_path-control-<seed>`; "
            "Without aid of control: run `study repro evaluate@angle_full_path-direct-<seed>`; Best known planner: "
            "run `study repro bestknown`.") in table1
    table2 = (out / "table2.md").read_text()
    assert "study repro evaluate@final-direct-<seed>" in table2 and "evaluate@final-control" not in table2
    assert "absent" not in [line for line in table2.splitlines() if line.startswith("| 1 ")][0].split(" | ")[3]
    assert "run `study repro bangbang@random evaluate_moving@final-control-<seed>" in (out / "table4.md").read_text()
    assert "table1: Absent" in err and "table4: Absent" in err
    for name in ("table3", "ablation", "findings"):
        assert (out / f"{name}.md").is_file() and (out / f"{name}.csv").is_file()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["table2_direct_mean_ms"] is None and metrics["table2_no_rl_mean_ms"] is not None
    plots = tmp_path / "plots"
    assert main(["plots", "--runs", str(runs), "--out", str(plots)]) == 0
    assert sorted(p.name for p in plots.iterdir()) == [
        "heading_near_target.png", "learning_final.png", "profile_ablation.png", "profile_table1.png",
        "profile_table2.png", "profile_table3.png", "routes_table1.png", "routes_table2.png", "routes_table3.png"]
    # the figure of a reduced matrix is another figure than the full one's (fewer routes, the note under it)
    assert (plots / "routes_table2.png").read_bytes() != (workdir / "plots" / "routes_table2.png").read_bytes()


@pytest.mark.parametrize("verb", ["tables", "plots"])
def test_no_evaluated_run_is_refused_and_overwrites_nothing(workdir, tmp_path, capsys, verb):
    runs = _copy_runs(workdir, tmp_path / "runs", lambda name: False)
    (runs / "final-direct-zero-0").mkdir(parents=True)  # a trained but unevaluated stage has no eval.json
    out = tmp_path / "out"
    out.mkdir()
    (out / "routes_table2.png").write_bytes(b"the committed figure")
    argv = [verb, "--runs", str(runs), "--out", str(out)]
    if verb == "tables":
        argv += ["--metrics", str(tmp_path / "metrics.json")]
    assert main(argv) == 2
    assert f"{runs} holds no evaluated run (no */eval.json); run the study first" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["routes_table2.png"]
    assert (out / "routes_table2.png").read_bytes() == b"the committed figure"
    assert not (tmp_path / "metrics.json").exists()
