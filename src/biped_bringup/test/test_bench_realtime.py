"""bench_realtime's guard against reporting an earlier run: functional only, no node is started."""

from biped_bringup import bench_realtime


def test_an_out_directory_of_an_earlier_run_is_refused_before_anything_starts(tmp_path, capsys) -> None:
    """A used --out would let a failed run report the earlier run's metrics.json: refused, exit 2, before
    the plain-loop reference or any node (the clients are never touched: None would raise)."""
    (tmp_path / "run").mkdir()
    code = bench_realtime.main(["--out", str(tmp_path), "--seconds", "1"], None)  # type: ignore[arg-type]
    assert code == 2
    err = capsys.readouterr().err
    assert "already holds run" in err and str(tmp_path) in err
