"""python -m study.tools.shorter_budget: the policy a shorter training would keep, read from evals.csv."""

import dataclasses
from pathlib import Path

from study.config import load
from study.stage import Stage
from study.tools.shorter_budget import Evaluation, kept, main, read_evaluations, stage_kind, summary

ROOT = Path(__file__).resolve().parents[3]


def _write(path: Path, rows: list[tuple[int, float, str]]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("timestep,success_rate,mean_time_ms\n" + "".join(f"{t},{s},{m}\n" for t, s, m in rows))
    return path


def test_kept_is_the_best_evaluation_within_the_budget_success_first_then_the_sooner_earliest_among_ties():
    rows = [Evaluation(5000, 0.5, 3000.0), Evaluation(10000, 1.0, 2500.0), Evaluation(15000, 1.0, 2500.0),
            Evaluation(20000, 1.0, 2400.0), Evaluation(25000, 0.9, 2000.0)]
    assert kept(rows) == rows[3]
    assert kept(rows, 15000) == rows[1]  # the earlier of two equal evaluations
    assert kept(rows, 5000) == rows[0] and kept(rows, 4000) is None
    assert kept([Evaluation(5000, 0.0, None), Evaluation(10000, 0.0, None)]) == Evaluation(5000, 0.0, None)


def test_stage_kinds_come_from_the_run_directory_names():
    assert stage_kind("final-direct-zero-3") == "zero" and stage_kind("final-control-random-0") == "random"
    assert stage_kind("time_to_go-residual-zero-1") == "residual"
    assert stage_kind("baseline") is None and stage_kind("bangbang-zero") is None


def test_the_summary_counts_the_same_policies_and_the_time_ratio(tmp_path, capsys):
    _write(tmp_path / "final-direct-zero-0" / "evals.csv", [(5000, 1.0, "3000"), (10000, 1.0, "2000")])
    _write(tmp_path / "final-direct-zero-1" / "evals.csv", [(5000, 1.0, "2500"), (10000, 0.5, "1000")])
    _write(tmp_path / "final-direct-random-0" / "evals.csv", [(5000, 0.0, ""), (10000, 0.5, "9000")])
    curves = {p.parent.name: read_evaluations(p) for p in tmp_path.glob("*-zero-*/evals.csv")}
    five, ten = summary(curves, [5000, 10000])
    assert (five["stages"], five["same_policy"], five["median_time_ratio"]) == (2, 1, (1.5 + 1.0) / 2)
    assert (ten["same_policy"], ten["mean_success"], ten["median_time_ratio"]) == (2, 1.0, 1.0)
    assert main(["--runs", str(tmp_path), "--budgets", "5000", "10000"]) == 0
    out = capsys.readouterr().out
    assert "| 5,000 | 2 | 1 | 1.000 | 1.250x | 5,000 |" in out and "| 10,000 | 2 | 2 |" in out


def test_bad_input_is_named_with_exit_2(tmp_path, capsys):
    assert main(["--runs", str(tmp_path / "nowhere")]) == 2
    assert "--runs" in capsys.readouterr().err
    assert main(["--runs", str(tmp_path)]) == 2  # no stage's curve
    assert "holds no evals.csv of a 'zero' stage" in capsys.readouterr().err
    _write(tmp_path / "final-direct-zero-0" / "evals.csv", [(5000, 1.0, "3000")])
    assert main(["--runs", str(tmp_path), "--budgets", "0"]) == 2
    assert "positive number of agent steps" in capsys.readouterr().err
    (tmp_path / "final-direct-zero-0" / "evals.csv").write_text("step,success\n1,0.5\n")
    assert main(["--runs", str(tmp_path)]) == 2
    assert "is not a stage's evals.csv" in capsys.readouterr().err


def test_a_shorter_training_is_the_longer_ones_first_steps(tmp_path):
    # What the tool rests on: the evaluations of a run cut at N steps are the full run's up to N.
    from study.learn.train import train

    config = load(ROOT / "params.yaml", "smoke")
    stage = Stage("final", "direct", "zero", 0)
    train(config, stage, tmp_path / "full", progress_bar=False)
    short = dataclasses.replace(config, train=dataclasses.replace(config.train, total_timesteps=200))
    train(short, stage, tmp_path / "short", progress_bar=False)
    full_rows = read_evaluations(tmp_path / "full" / "evals.csv")
    short_rows = read_evaluations(tmp_path / "short" / "evals.csv")
    assert len(short_rows) == 2 and short_rows == [row for row in full_rows if row.timestep <= 200]
