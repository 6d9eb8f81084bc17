"""The benchmark's command line and the graph benchmark's statistics. The MPC replay on QPs recorded from a
real walk is tested with the recording, in biped_bringup/test/test_qp_recording.py (it runs the plain loop).

Functional only: no wall-time assertion (timings depend on the machine and its load).
"""

import pytest

pytest.importorskip("qpsolvers")

from biped_mpc import bench  # noqa: E402


def test_cli_rejects_unknown_benchmark():
    assert bench.main(["bench", "nope"]) == 2
    assert bench.main(["graph"]) == 2  # biped_bringup.bench_graph runs it (it starts the node graph)


def test_bench_mpc_without_a_recorder_only_replays(capsys):
    """biped_mpc cannot record (the plain loop is in biped_bringup): without --load it refuses."""
    with pytest.raises(SystemExit) as e:
        bench.main(["bench", "mpc", "--n", "5"])
    assert e.value.code == 2
    assert "--load" in capsys.readouterr().err
