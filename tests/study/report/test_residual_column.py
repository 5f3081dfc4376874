"""The residual approach's column: its runs whatever design trained them (matrix.residual_stages' entries), one design per target velocity."""

import pytest

from study.errors import DamagedInputError
from study.report import tables


def run(variant, approach, seed, target_velocity="zero", policy="learned"):
    return {"stage": {"policy": policy, "variant": variant, "approach": approach, "target_velocity": target_velocity,
                      "seed": seed, "algorithm": "ddpg"}, "dir": f"runs/{variant}-{approach}-{target_velocity}-{seed}"}


def test_the_residual_column_takes_its_runs_whatever_their_design_and_names_it():
    runs = [run("final", "direct", 0), run("time_to_go", "residual", 1), run("time_to_go", "residual", 0),
            run("time_to_go", "residual", 0, "random")]
    chosen = tables.column_runs(runs, "final", "residual")
    assert [(r["stage"]["variant"], r["stage"]["seed"]) for r in chosen] == [("time_to_go", 0), ("time_to_go", 1)]
    assert tables.column_runs(runs, "final", "direct") == [runs[0]]  # the thesis's approaches keep their design
    assert tables.learned_runs(runs, "time_to_go", "direct") == []
    assert tables._column_title("residual", chosen) == "Residual over the follower (time_to_go), DDPG (ms)"
    assert tables._column_title("direct", [runs[0]]) == "Without aid of control, DDPG (ms)"
    assert [c[1] for c in tables.route_columns(runs)][-1] == "Residual over the follower (time_to_go)"


def test_residual_runs_of_two_designs_are_an_error_that_names_them():
    runs = [run("final", "residual", 0), run("time_to_go", "residual", 0)]
    with pytest.raises(DamagedInputError, match=r"2 designs \(final, time_to_go; .*final-residual-zero-0.*remove"):
        tables.column_runs(runs, "final", "residual")
    assert tables.residual_design([run("final", "direct", 0)]) is None


def test_an_absent_residual_column_names_its_stages_by_their_own_design():
    assert tables.filling_stages("final", "residual") == "evaluate_residual@<variant>-zero-<seed>"
    assert tables.filling_stages("final", "direct") == "evaluate@final-direct-<seed>"
