"""The benchmark's command line and the graph benchmark's statistics. The MPC replay on QPs recorded from a
real walk is tested with the recording, in biped_bringup/test/test_qp_recording.py (it runs the plain loop).

Functional only: no wall-time assertion (timings depend on the machine and its load).
"""

import pytest

pytest.importorskip("qpsolvers")

from biped_mpc import bench  # noqa: E402


def test_graph_stats_from_probe_maps():
    # 1 kHz states received every 2 ms of wall time (RTF 0.5), each answered 0.3 ms later; MPC ticks 2.3 ms
    state = {str(k): 10.0 + 0.002 * k for k in range(0, 3000)}
    command = {str(k): v + (0.0023 if k % 30 == 0 else 0.0003) for k, v in
               ((int(k), v) for k, v in state.items())}
    out = bench.graph_stats(state, command, warmup_s=1.0)
    assert out["rtf"] == pytest.approx(0.5)
    assert out["hop_latency_other_ticks"]["p50_ms"] == pytest.approx(0.3)
    assert out["hop_latency_mpc_ticks"]["p50_ms"] == pytest.approx(2.3)
    assert out["ticks_measured"] == 2000


def test_cli_rejects_unknown_benchmark():
    assert bench.main(["bench", "nope"]) == 2


def test_bench_mpc_without_a_recorder_only_replays(capsys):
    """biped_mpc cannot record (the plain loop is in biped_bringup): without --load it refuses."""
    with pytest.raises(SystemExit) as e:
        bench.main(["bench", "mpc", "--n", "5"])
    assert e.value.code == 2
    assert "--load" in capsys.readouterr().err
