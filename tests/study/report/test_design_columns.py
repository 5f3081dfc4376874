"""The thesis's approaches with ``time_to_go`` beside ``final``'s in Tables 2-3 and routes.md (tables.DESIGN_COLUMNS)."""

from study.report import plots, tables
from study.tools import results_summary


def run(variant, approach, seed, target_velocity="zero"):
    return {"stage": {"policy": "learned", "variant": variant, "approach": approach, "target_velocity": target_velocity,
                      "seed": seed, "algorithm": "ddpg"}, "dir": f"runs/{variant}-{approach}-{target_velocity}-{seed}"}


def test_a_design_column_takes_its_own_designs_runs_not_the_tables():
    runs = [run("final", "control", 0), run("time_to_go", "control", 1), run("time_to_go", "control", 0),
            run("time_to_go", "direct", 0), run("time_to_go", "residual", 0)]
    chosen = tables.column_runs(runs, "final", "control_time_to_go")
    assert [(r["stage"]["variant"], r["stage"]["seed"]) for r in chosen] == [("time_to_go", 0), ("time_to_go", 1)]
    assert tables.column_runs(runs, "final", "control") == [runs[0]]  # final's column keeps final's runs
    assert tables.column_runs(runs, "final", "direct_time_to_go") == [runs[3]]
    assert tables._column_title("control_time_to_go", chosen) == "With aid of control (time_to_go), DDPG (ms)"


def test_tables_2_and_3_and_the_routes_carry_the_design_columns_and_name_their_stages_when_absent():
    for name in ("table2", "table3"):
        columns = tables.TABLES[name][3]
        assert columns.index("direct") < columns.index("control_time_to_go") < columns.index("residual")
    assert "direct_time_to_go" in tables.ROUTE_COLUMNS
    assert tables.filling_stages("final", "control_time_to_go") == "evaluate@time_to_go-control-<seed>"
    note = tables.absent_note([run("final", "control", 0)], "final", ["control", "direct_time_to_go"])
    assert note == ("Absent (no evaluated run): Without aid of control (time_to_go): run "
                    "`study repro evaluate@time_to_go-direct-<seed>`.")
    titles = [title for _, title, _ in tables.route_columns([run("time_to_go", "direct", 0)])]
    assert "Without aid of control (time_to_go)" in titles
    assert all(key in plots.COLORS and key in plots.LABELS for key in tables.DESIGN_COLUMNS)


def test_the_summary_finds_the_design_columns_by_their_titles():
    header = ["run", "With aid of control, DDPG (ms)", "With aid of control (time_to_go), DDPG (ms)"]
    assert results_summary._time_to_go_titles(header) == {
        "control_time_to_go": "With aid of control (time_to_go), DDPG (ms)", "direct_time_to_go": None}
    assert results_summary._learned_title(header, "With aid of control") == "With aid of control, DDPG (ms)"
    assert set(results_summary.TIME_TO_GO) == set(tables.DESIGN_COLUMNS)


def test_every_design_column_has_a_colour_of_its_own_and_its_approachs_label_with_the_design():
    for column, (approach, design) in tables.DESIGN_COLUMNS.items():
        assert plots.LABELS[column] == f"{plots.LABELS[approach]}, {design}"
        assert plots.COLORS[column] not in {plots.COLORS[other] for other in plots.COLORS if other != column}
