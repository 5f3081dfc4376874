"""study.tools.gemm_bench: each setting runs in its own process on the code path it names."""

from study import dispatch
from study.tools import gemm_bench


def test_the_pinned_setting_runs_the_pinned_capability_and_times_both_libraries():
    figures = gemm_bench.run_setting(None)
    assert figures["capability"] == dispatch.CAPABILITY
    assert set(figures) == {"torch_mm_us", "numpy_matmul_us", "capability"}


def test_bad_rounds_are_refused_before_any_process(capsys, monkeypatch):
    monkeypatch.setattr(gemm_bench, "run_setting", lambda outer: (_ for _ in ()).throw(AssertionError("ran")))
    assert gemm_bench.main(["--rounds", "0"]) == 2
    assert "--rounds" in capsys.readouterr().err
