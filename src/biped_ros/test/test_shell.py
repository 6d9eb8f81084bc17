"""biped_ros: stamps of ticks (also from serialized bytes) and the diagnostics helper, without DDS traffic."""

from __future__ import annotations

import pytest
from biped_ros.diagnostics import diagnostic_array
from biped_ros.stamps import raw_header_tick, stamp_to_tick, tick_to_stamp
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.serialization import serialize_message

from biped_msgs.msg import BipedState

TICKS = [0, 1, 999, 1000, 1001, 30_030, 123_456_789]


@pytest.mark.parametrize("tick", TICKS)
def test_stamp_of_a_tick(tick: int) -> None:
    stamp = tick_to_stamp(tick)
    assert (stamp.sec, stamp.nanosec) == (tick // 1000, (tick % 1000) * 1_000_000)
    assert stamp_to_tick(stamp) == tick
    into = Time()
    assert tick_to_stamp(tick, into) is into and stamp_to_tick(into) == tick


@pytest.mark.parametrize("tick", TICKS)
def test_raw_header_tick_reads_the_serialized_stamp(tick: int) -> None:
    msg = BipedState()
    tick_to_stamp(tick, msg.header.stamp)
    msg.tick = tick + 7  # the header is read, not the tick field
    assert raw_header_tick(serialize_message(msg)) == tick


def test_raw_header_tick_big_endian() -> None:
    data = bytes([0, 0, 0, 0]) + (12).to_bytes(4, "big") + (345_000_000).to_bytes(4, "big")
    assert raw_header_tick(data) == 12_345
    little = bytes([0, 1, 0, 0]) + (12).to_bytes(4, "little") + (345_000_000).to_bytes(4, "little")
    assert raw_header_tick(little) == 12_345


def test_diagnostic_array() -> None:
    values = {"tick": 2345, "fell": True, "ok": False, "sync": "lockstep"}
    arr = diagnostic_array("sim_node: simulator", 2_345, False, "fell", values, hardware_id="mujoco")
    assert (arr.header.stamp.sec, arr.header.stamp.nanosec) == (2, 345_000_000)
    (st,) = arr.status
    assert (st.name, st.hardware_id, st.message) == ("sim_node: simulator", "mujoco", "fell")
    assert st.level == DiagnosticStatus.WARN
    assert [(kv.key, kv.value) for kv in st.values] == [("tick", "2345"), ("fell", "true"), ("ok", "false"),
                                                        ("sync", "lockstep")]
    ok = diagnostic_array("mpc_node", 0, True, "ok", {})
    assert ok.status[0].level == DiagnosticStatus.OK and ok.status[0].hardware_id == "biped"


class _Sink:
    def __init__(self) -> None:
        self.sent: list = []

    def publish(self, msg) -> None:
        self.sent.append(msg)


def test_diagnostics_publisher_rate_in_sim_time_and_levels(monkeypatch) -> None:
    from biped_ros import diagnostics as d

    state = {"fell": False, "refused": 0}

    def status():
        level, message = d.level_of({"fell": state["fell"], "inputs refused": state["refused"] >= 100},
                                    {"inputs refused": state["refused"] > 0})
        return level, message, {"refused": state["refused"]}

    sink = _Sink()
    pub = d.DiagnosticsPublisher(sink, "x", status, period_ticks=100)
    for k in range(0, 1000):  # 1 s of sim time, every tick: 10 messages, stamped 0, 100, ..., 900
        state["refused"] = 1 if k >= 300 else 0
        state["fell"] = k >= 700
        pub.on_tick(k)
    stamps = [m.header.stamp.nanosec // 1_000_000 for m in sink.sent]
    assert stamps == list(range(0, 1000, 100))
    levels = [m.status[0].level for m in sink.sent]
    assert levels == [d.OK] * 3 + [d.WARN] * 4 + [d.ERROR] * 3
    assert [m.status[0].message for m in sink.sent][-1] == "fell"
    pub.heartbeat()  # a message went out just now: no heartbeat
    assert len(sink.sent) == 10
    monkeypatch.setattr(d.time, "monotonic", lambda: 1e12)  # long after: the heartbeat, at the last tick
    pub.heartbeat()
    assert len(sink.sent) == 11 and sink.sent[-1].status[0].message == "fell" + d.HEARTBEAT_NOTE
    assert sink.sent[-1].header.stamp.nanosec // 1_000_000 == 999
