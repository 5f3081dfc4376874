"""study.tools.blas_check: the actions under a named OpenBLAS core, and its --out checked before any work."""

from study.tools import blas_check


def test_zen_runs_haswells_kernels_and_gives_the_pinned_actions():
    core, md5 = blas_check.actions_md5("Haswell")
    assert core == "Haswell" and len(md5) == 32
    assert blas_check.actions_md5("Zen") == (core, md5)  # OpenBLAS maps Zen to Haswell's kernels


def test_an_out_path_that_is_a_directory_is_refused_before_any_subprocess(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(blas_check, "actions_md5", lambda coretype: (_ for _ in ()).throw(AssertionError("ran")))
    assert blas_check.main(["--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err
