"""The A/B probe tool (study.tools.probe): arms are validated params overrides (the algorithms: test_algorithms.py)."""

from pathlib import Path

import pytest
import yaml

from study.errors import StudyError
from study.tools.probe import arm_config, parse_arm

ROOT = Path(__file__).resolve().parents[3]
RAW = yaml.safe_load((ROOT / "params.yaml").read_text())


def test_an_arm_overrides_dotted_keys_and_names_its_algorithm():
    name, overrides = parse_arm("td3-r2:algorithm=td3;env.action_repeat=2;train.gamma=0.9")
    assert name == "td3-r2" and overrides == {"algorithm": "td3", "env.action_repeat": 2, "train.gamma": 0.9}
    config, algorithm = arm_config(RAW, overrides)
    assert algorithm == "td3" and config.env.action_repeat == 2 and config.train.gamma == 0.9
    assert RAW["env"]["action_repeat"] != 2  # the parsed params are not modified


@pytest.mark.parametrize("arm", ["x:train.gama=0.9", "x:algorithm=ppo", "x:gamma=0.9"])
def test_a_bad_arm_is_refused_before_anything_trains(arm):
    with pytest.raises(StudyError):
        arm_config(RAW, parse_arm(arm)[1])


def test_report_tabulates_the_kept_policy_and_each_arms_means(tmp_path):
    import json

    from study.tools.probe import report

    def scored(ms):
        return {"timestep": 90000, "eval_mean_ms": 2000.0, "random_success": 0.9, "random_own_success": 1.0,
                "random_mean_ms": 1800.0, "right_angle_complete": "10/10", "right_angle_mean_ms": ms,
                "opposite_angle_complete": "9/10", "opposite_angle_mean_ms": ms + 100}

    rows = [{"arm": "a", "overrides": {"train.gamma": 0.9}, "variant": "final", "approach": "direct", "seed": seed,
             "wall_s": 100.0, "best_eval_success": 1.0, "last3_eval_success": 0.95,
             "best": scored(9000.0), "fastest": scored(4000.0 + seed * 200), "last": scored(5000.0)}
            for seed in (0, 1)]
    path = tmp_path / "probe.json"
    path.write_text(json.dumps({"argv": [], "rows": rows}))
    text = report([path])
    # rows from before the tuning routes were scored show "-" there
    assert ("| a | train.gamma=0.9 | final direct 0 | 1.00 (0.95) | 90000 | 0.90 | 10/10 / 9/10 | 4000 / 4100 "
            "| - | -, - | 100 |") in text
    assert "| a | direct | 2 | 1.00 / 1.00 | 0.90 / 0.90 | 38/40 | 4100 (2) / - |" in text  # opposite: none all complete
    assert "| 9000 / 9100 |" in report([path], "best") and "| 9000 / 9100 |" not in text


def test_report_adds_the_held_out_pass_runs_of_moving_target_probes(tmp_path):
    import json

    from study.tools.probe import report

    def scored(mean, worst):
        return {"timestep": 150000, "eval_mean_ms": 2000.0, "random_success": 0.9, "random_own_success": 1.0,
                "random_mean_ms": 1800.0, "right_angle_complete": "10/10", "right_angle_mean_ms": 4000.0,
                "opposite_angle_complete": "10/10", "opposite_angle_mean_ms": 4100.0, "pass_complete": "19/20",
                "pass_mean_x_plan": mean, "pass_median_x_plan": 1.1, "pass_worst_x_plan": worst, "pass_within_1_15": 12}

    rows = [{"arm": "g", "overrides": {}, "variant": "final", "approach": "control", "seed": seed, "wall_s": 1.0,
             "best_eval_success": 0.95, "last3_eval_success": 0.9, "best": scored(9.0, 9.0),
             "fastest": scored(1.2 + seed, 3.0), "last": scored(9.0, None)} for seed in (0, 1)]
    path = tmp_path / "probe.json"
    path.write_text(json.dumps({"argv": [], "rows": rows}))
    assert "| g | control | 19/20 / 19/20 | 1.20 / 2.20 | 1.10 / 1.10 | 3.00 / 3.00 | 12 / 12 |" in report([path])
    assert "| - / - | 12 / 12 |" in report([path], "last")


def test_copy_plan_scores_the_follower_command_it_observes_on_the_held_out_runs():
    from study.config import load
    from study.tools.probe import PROBE_PASS_RUNS, copy_plan_row

    row = copy_plan_row(load(ROOT / "params.yaml"))
    complete, total = (int(v) for v in row["pass_complete"].split("/"))
    assert total == PROBE_PASS_RUNS and complete >= PROBE_PASS_RUNS - 1  # the follower's command arrives at speed
    assert 0.9 <= row["pass_median_x_plan"] < 1.3  # near the plan it reads from, held for 8 ticks
    assert row["random_success"] >= 0.9


def test_a_deeper_key_replaces_one_value_inside_a_mapping():
    config, _ = arm_config(RAW, parse_arm("kv:reward.weights.final.k_velocity=12.0")[1])
    assert config.reward.weights["final"] == {**RAW["reward"]["weights"]["final"], "k_velocity": 12.0}
    assert config.reward.weights["initial"] == RAW["reward"]["weights"]["initial"]
    assert RAW["reward"]["weights"]["final"]["k_velocity"] != 12.0  # the parsed params are not modified
    config, _ = arm_config(RAW, parse_arm("b:moving.train.batch_size=512")[1])
    assert config.for_stage("random").train.batch_size == 512 and config.train.batch_size == RAW["train"]["batch_size"]
    for arm, message in (("x:reward.weigths.final.k_velocity=1", "reward.weigths is not in params.yaml"),
                         ("x:train.gamma.value=1", "train.gamma holds a value, not keys"),
                         ("x:train..gamma=1", "use section.key")):
        with pytest.raises(StudyError, match=message):
            arm_config(RAW, parse_arm(arm)[1])


def test_report_shows_the_tuning_routes_and_random_targets_over_their_bounds(tmp_path):
    import json

    from study.tools.probe import report

    def scored(routes_x):
        return {"timestep": 90000, "eval_mean_ms": 2000.0, "random_success": 1.0, "random_own_success": 1.0,
                "random_mean_ms": 1800.0, "random_mean_x_bound": 1.3, "right_angle_complete": "10/10",
                "right_angle_mean_ms": 3800.0, "opposite_angle_complete": "10/10", "opposite_angle_mean_ms": 3900.0,
                "tuning_routes_complete": "40/40", "tuning_routes_mean_x_bound": routes_x}

    rows = [{"arm": "r", "overrides": {"residual.scale": 0.5}, "variant": "final", "approach": "residual",
             "seed": seed, "wall_s": 1.0, "best_eval_success": 1.0, "last3_eval_success": 1.0, "best": scored(1.5),
             "fastest": scored(1.25 + seed / 100), "last": scored(1.5)} for seed in (0, 1)]
    path = tmp_path / "probe.json"
    path.write_text(json.dumps({"argv": [], "rows": rows}))
    text = report([path])
    assert "| 1.300x | 40/40, 1.250x | 1 |" in text
    assert "| 1.300x / 1.300x | 1.250x (40/40) / 1.260x (40/40) |" in text
    assert "by kind" not in text  # rows written before the kinds were scored: no such table


def test_report_splits_the_tuning_routes_by_kind_where_the_rows_have_them(tmp_path):
    import json

    from study.tools.probe import _by_kind, report

    runs = [{"kind": "long", "completed": True, "time_ms": 1200.0, "bound_ms": 1000.0},
            {"kind": "near_wall", "completed": True, "time_ms": 1500.0, "bound_ms": 1000.0},
            {"kind": "long", "completed": True, "time_ms": 1400.0, "bound_ms": 1000.0}]
    assert _by_kind(runs) == {"long": 1.3, "near_wall": 1.5}

    def scored(seed):
        return {"timestep": 0, "eval_mean_ms": 2000.0, "random_success": 1.0, "random_own_success": 1.0,
                "random_mean_ms": 1800.0, "random_mean_x_bound": 1.3, "right_angle_complete": "10/10",
                "right_angle_mean_ms": 3800.0, "opposite_angle_complete": "10/10", "opposite_angle_mean_ms": 3900.0,
                "tuning_routes_complete": "3/3", "tuning_routes_mean_x_bound": 1.3,
                "tuning_routes_x_bound_by_kind": {"long": 1.3 + seed / 10, "near_wall": 1.5}}

    rows = [{"arm": "k", "overrides": {}, "variant": "time_to_go", "approach": "residual", "seed": seed,
             "wall_s": 1.0, "best_eval_success": 1.0, "last3_eval_success": 1.0, "best": scored(seed),
             "fastest": scored(seed), "last": scored(seed)} for seed in (0, 1)]
    path = tmp_path / "probe.json"
    path.write_text(json.dumps({"argv": [], "rows": rows}))
    text = report([path])
    assert "| arm | approach | long | near_wall |" in text
    assert "| k | residual | 1.300x / 1.400x | 1.500x / 1.500x |" in text


def test_the_follower_row_is_the_residual_approachs_action_0_on_every_tuning_route():
    from study.config import load
    from study.tools.probe import follower_row

    row = follower_row(load(ROOT / "params.yaml", "smoke"))
    assert row["tuning_routes_complete"] == "20/20"  # smoke: 1 run of each of the 20 tuning routes
    assert 1.0 <= row["tuning_routes_mean_x_bound"] < 1.5 and row["random_success"] == 1.0
    assert list(row["tuning_routes_x_bound_by_kind"]) == ["long", "hop_half_turn", "sideways", "near_wall", "u_turn"]
    assert row["right_angle_complete"] == "2/2" and row["right_angle_mean_ms"] < 4200  # the follower's ~3790 ms


def test_the_bestknown_row_is_the_searched_strategy_at_40_hz_on_every_tuning_route():
    from study.config import load
    from study.tools.probe import bestknown_row

    strategy, row = bestknown_row(load(ROOT / "params.yaml", "smoke"))
    assert strategy.startswith(("target", "travel_front", "travel_either"))  # study.scoring.bestknown.Strategy.name
    assert row["tuning_routes_complete"] == "20/20" and row["random_success"] == 1.0
    assert row["right_angle_complete"] == "2/2" and row["right_angle_mean_ms"] < 4000  # the planner's ~3700 ms
    assert set(row["tuning_routes_x_bound_by_kind"]) == {"long", "hop_half_turn", "sideways", "near_wall", "u_turn"}


def test_the_no_rl_row_is_the_thesis_s_control_handed_the_target_on_every_tuning_route():
    from study.config import load
    from study.tools.probe import no_rl_row

    row = no_rl_row(load(ROOT / "params.yaml", "smoke"))
    assert row["tuning_routes_complete"] == "20/20" and row["random_success"] == 1.0
    assert row["right_angle_complete"] == "2/2" and row["right_angle_mean_ms"] > 4300  # no RL's ~4500, not ~3790
    by_kind = row["tuning_routes_x_bound_by_kind"]
    assert by_kind["hop_half_turn"] < by_kind["sideways"]  # the control turns and drives at once: hops are its best


def test_a_probe_run_collects_its_episodes_in_the_env_study_train_collects_them_in(monkeypatch):
    import study.learn.train
    import study.tools.probe as probe

    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    seen = []

    class Collected(Exception):
        pass

    def spy(config, stage):
        seen.append(config.train.short_hop_fraction)
        raise Collected

    assert probe.episode_env is study.learn.train.episode_env  # the function study train builds its env with
    monkeypatch.setattr(probe, "episode_env", spy)
    with pytest.raises(Collected):
        probe.probe_run(("hops", raw, {"train.short_hop_fraction": 0.25}, "final", "control", "zero", 0))
    assert seen == [0.25]  # the arm's share reaches the env the episodes are drawn in


def test_a_probe_stopped_midway_keeps_the_rows_of_the_runs_it_finished(tmp_path, monkeypatch):
    """``--out`` is written after every run: a probe stopped (or failing) at its second run leaves the first's row."""
    import json

    from study.tools import probe

    class InProcess:  # the pool, run in this process so the patched probe_run is the one called
        def __init__(self, max_workers):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def map(self, fn, jobs):
            return (fn(job) for job in jobs)

    scored = {"timestep": 0, "random_success": 1.0, "random_own_success": 1.0, "right_angle_complete": "10/10",
              "right_angle_mean_ms": 4000.0, "opposite_angle_complete": "10/10", "opposite_angle_mean_ms": 4100.0}

    def run(job):
        arm, _, overrides, variant, approach, _, seed, *_ = job
        if seed == 1:
            raise KeyboardInterrupt  # the probe stopped during its second run
        return {"arm": arm, "overrides": overrides, "variant": variant, "approach": approach, "seed": seed,
                "wall_s": 1.0, "best_eval_success": 1.0, "first_eval_at_95": 0, "last3_eval_success": 1.0,
                "best": scored, "fastest": scored, "last": scored}

    monkeypatch.setattr(probe, "ProcessPoolExecutor", InProcess)
    monkeypatch.setattr(probe, "probe_run", run)
    out = tmp_path / "rows.json"
    argv = ["--params", str(ROOT / "params.yaml"), "--approach", "direct", "--seeds", "0", "1", "--arm", "a",
            "--out", str(out)]
    with pytest.raises(KeyboardInterrupt):
        probe.main(argv)
    record = json.loads(out.read_text())
    assert record["runs_planned"] == 2 and [row["seed"] for row in record["rows"]] == [0]
    assert record["argv"] == argv


def test_a_probe_run_also_scores_what_model_zips_rule_keeps_of_a_training_cut_at_each_budget():
    import yaml

    from study.tools import probe

    raw = yaml.safe_load((ROOT / "params.yaml").read_text())
    tiny = {"train.total_timesteps": 300, "train.learning_starts": 100, "train.batch_size": 32,
            "train.buffer_size": 1000, "train.net_arch": [16, 16], "train.eval_every": 100, "train.eval_targets": 2,
            "train.checkpoint_every": 1000, "evaluate.max_episode_steps": 400, "evaluate.diagonal_runs": 1,
            "evaluate.random_targets": 1, "evaluate.route_runs": 1, "env.max_episode_steps": 100}
    row = probe.probe_run(("tiny", raw, tiny, "final", "direct", "zero", 0, (150, 250)))
    assert [row[key]["timestep"] <= limit for key, limit in (("within_150", 150), ("within_250", 250))] == [True, True]
    assert row["within_150"]["timestep"] == 100  # the one evaluation up to 150 steps
    assert all(row[f"within_{n}"]["tuning_routes_complete"].endswith("/20") for n in (150, 250))
    if row["within_250"]["timestep"] == row["fastest"]["timestep"]:
        assert row["within_250"] == row["fastest"]  # the same policy, scored once
    assert "within_300" not in row


def test_report_refuses_a_rule_the_rows_do_not_hold(tmp_path, capsys):
    import json

    from study.tools.probe import main

    path = tmp_path / "rows.json"
    path.write_text(json.dumps({"rows": [{"arm": "a", "best": {}, "fastest": {}, "last": {}}]}))
    assert main(["--report", str(path), "--rule", "within_80000"]) == 2
    err = capsys.readouterr().err
    assert "--rule within_80000" in err and "has best, fastest, last" in err and "--budgets N" in err
