"""bench_graph's figures from the probe's maps, and the probe's tick from a serialized message's stamp.

Functional only: no wall-time assertion.
"""

import pytest

from biped_bringup import bench_graph


def test_graph_stats_from_probe_maps():
    # 1 kHz states received every 2 ms of wall time (RTF 0.5), each answered 0.3 ms later; MPC ticks 2.3 ms
    state = {str(k): 10.0 + 0.002 * k for k in range(0, 3000)}
    command = {str(k): v + (0.0023 if k % 30 == 0 else 0.0003) for k, v in
               ((int(k), v) for k, v in state.items())}
    out = bench_graph.graph_stats(state, command, warmup_s=1.0)
    assert out["rtf"] == pytest.approx(0.5)
    assert out["hop_latency_other_ticks"]["p50_ms"] == pytest.approx(0.3)
    assert out["hop_latency_mpc_ticks"]["p50_ms"] == pytest.approx(2.3)
    assert out["ticks_measured"] == 2000
