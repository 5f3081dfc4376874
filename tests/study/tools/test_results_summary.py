"""study.tools.results_summary: the README's and docs/results.md's summary tables are the committed results'."""

from pathlib import Path

from study.tools import results_summary

ROOT = Path(__file__).resolve().parents[3]


def _sections(capsys) -> dict[str, list[str]]:
    assert results_summary.main(["--results", str(ROOT / "results")]) == 0
    out = capsys.readouterr().out
    sections = {}
    for block in out.split("## ")[1:]:
        title, _, body = block.partition("\n")
        sections[title.strip()] = [line for line in body.splitlines() if line.startswith("|")]
    return sections


def test_the_pages_quote_the_committed_tables_row_for_row(capsys):
    """A new study's tables and metrics change these rows: paste the tool's output into the pages with them."""
    sections = _sections(capsys)
    readme = (ROOT / "README.md").read_text().splitlines()
    results = (ROOT / "docs" / "results.md").read_text().splitlines()
    for line in sections["Headline results (README.md)"]:
        assert line in readme, f"README.md lacks the committed results' row: {line}"
    for title in ("Tables 1 to 3 (docs/results.md)", "The ablation's success (docs/results.md)"):
        for line in sections[title]:
            assert line in results, f"docs/results.md lacks the committed results' row: {line}"
    import json

    routes = bool(json.loads((ROOT / "results" / "metrics.json").read_text()).get("routes_compared"))
    # header, rule, 5 rows (Table 4 included), and the routes row once a study has timed them
    assert len(sections["Headline results (README.md)"]) == 2 + 5 + routes


def test_a_directory_without_a_study_is_refused(tmp_path, capsys):
    assert results_summary.main(["--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "metrics.json not found" in err and "pass a study's results/ directory" in err


def test_the_residual_column_names_both_designs_where_rest_and_moving_differ():
    metrics = {"success_rate_time_to_go_residual_zero": 1.0, "success_rate_final_residual_random": 1.0}
    assert results_summary._designs(metrics) == "`time_to_go` (moving targets: `final`)"
    assert results_summary._designs({"success_rate_final_residual_zero": 1.0,
                                     "success_rate_final_residual_random": 1.0}) == "`final`"
    assert results_summary._designs({"success_rate_time_to_go_residual_zero": 1.0}) == "`time_to_go`"  # none moving
    assert results_summary._residual_design(metrics, "zero") == "time_to_go"
    assert results_summary._residual_design(metrics, "random") == "final"
