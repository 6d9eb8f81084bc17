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


def test_cpu_per_tick_from_samples() -> None:
    from biped_bringup.bench_graph import cpu_per_tick_ms

    # 1 s of wall time per 1000 ticks; node a burns 0.5 s CPU per s, b 0.25 s; samples every 0.5 s
    samples = [(t, {"a": 0.5 * t, "b": 0.25 * t}) for t in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5)]
    out = cpu_per_tick_ms(samples, 0.4, 2.1, 1700)  # 1700 ticks in 1.7 s; sampled span 0.5 .. 2.0 s
    assert out == {"a": 0.5, "b": 0.25, "total": 0.75}
    assert cpu_per_tick_ms(samples[:1], 0.0, 1.0, 1000) == {}


def test_process_group_cpu_of_this_process_grows() -> None:
    import os

    from biped_bringup.bench_graph import process_group_cpu_s

    pgid = os.getpgid(0)
    before = process_group_cpu_s(pgid)
    sum(i * i for i in range(2_000_000))  # burn some CPU
    assert process_group_cpu_s(pgid) > before
    assert process_group_cpu_s(2**30) == 0.0  # no such group


def test_process_group_cpu_split_counts_a_side_thread_outside_the_main_thread() -> None:
    import os
    import threading

    from biped_bringup.bench_graph import process_group_cpu_split_s

    pgid = os.getpgid(0)
    all0, main0 = process_group_cpu_split_s(pgid)
    t = threading.Thread(target=lambda: sum(i * i for i in range(3_000_000)))
    t.start()
    t.join()  # the main thread waits (no CPU) while the side thread burns ~0.1 s
    all1, main1 = process_group_cpu_split_s(pgid)
    assert all1 - all0 >= 0.05
    assert main1 - main0 < 0.5 * (all1 - all0)
    assert main1 <= all1


def _header_cdr(tick: int) -> bytes:
    """A CDR message that starts with a std_msgs/Header stamped at `tick` ms (what cdr_stamp_ns reads)."""
    import struct

    sec, ns = divmod(tick * 1_000_000, 1_000_000_000)
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, ns) + struct.pack("<I", 5) + b"odom\x00"


def test_bag_publish_times_first_per_tick_shifted_to_monotonic(tmp_path) -> None:
    from biped_bringup.bagmcap import McapWriter

    w = McapWriter(tmp_path / "bag_0.mcap")
    sid = w.add_schema("std_msgs/msg/Header", "ros2msg", b"")
    js, cmd, other = (w.add_channel(t, "cdr", sid) for t in ("/joint_states", "/joint_command", "/imu"))
    base = 1_700_000_000_000_000_000  # ns, a CLOCK_REALTIME source timestamp
    for k in range(5):
        w.write(js, k, base + k * 2_000_000, _header_cdr(k))  # published every 2 ms
        w.write(cmd, k, base + k * 2_000_000 + 300_000, _header_cdr(k))  # answered 0.3 ms later
        w.write(other, k, base, _header_cdr(k + 100))
    w.write(js, 9, base + 50_000_000, _header_cdr(0))  # tick 0 re-published later: the first one counts
    w.finish()
    state, command = bench_graph.bag_publish_times(tmp_path, clock_offset_ns=base)
    assert sorted(state) == sorted(command) == [0, 1, 2, 3, 4]
    assert state[0] == pytest.approx(0.0) and state[4] == pytest.approx(0.008)
    assert command[3] - state[3] == pytest.approx(0.0003)


def test_an_out_directory_of_an_earlier_run_is_refused_before_anything_starts(tmp_path, capsys) -> None:
    """A used --out would let a failed run report the earlier run's bag: refused, exit 2, no node started
    (the client is never touched: None would raise)."""
    (tmp_path / "bag").mkdir()
    code = bench_graph.main(["--out", str(tmp_path), "--seconds", "2", "--floor-ticks", "0"], None)  # type: ignore[arg-type]
    assert code == 2
    err = capsys.readouterr().err
    assert "already holds bag" in err and str(tmp_path) in err
