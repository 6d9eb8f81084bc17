"""bagio: segmented MCAP rosbag2 round trip, custom types, an unclosed segment, a writer SIGKILLed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from biped_bringup.bagio import (
    BagError,
    SegmentedBagWriter,
    StampedRecorder,
    bag_info,
    cdr_stamp_ns,
    make_typestore,
    read_bag,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.rosbag2 import Reader

TS = make_typestore()


def stamp(ns: int):
    return TS.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def clock(ns: int) -> bytes:
    return TS.serialize_cdr(TS.types["rosgraph_msgs/msg/Clock"](clock=stamp(ns)), "rosgraph_msgs/msg/Clock")


def state(ns: int, tick: int) -> bytes:
    T = TS.types
    msg = T["biped_msgs/msg/BipedState"](
        header=T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="world"), tick=tick, source="kf",
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=0.001 * tick, y=0.0, z=0.6),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
        linear_velocity=T["geometry_msgs/msg/Vector3"](x=0.5, y=0.0, z=0.0),
        angular_velocity=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
        name=["j"] * 10, position=np.zeros(10), velocity=np.zeros(10),
        foot_contact=np.array([True, False]), auth="")
    return TS.serialize_cdr(msg, "biped_msgs/msg/BipedState")


def write_run(path: Path, seconds: float, segment_seconds: float = 1.0) -> SegmentedBagWriter:
    w = SegmentedBagWriter(path, segment_seconds=segment_seconds, typestore=TS).open()
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    w.add_topic("/state_estimate", "biped_msgs/BipedState")
    for k in range(int(round(seconds * 1000))):
        ns = k * 1_000_000
        w.write("/clock", ns, clock(ns))
        if k % 10 == 0:
            w.write("/state_estimate", ns, state(ns, k))
    return w


def test_round_trip_segments_and_custom_types(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    w = write_run(bag, 3.5)
    w.set_custom_data("biped.scenario", "name: x")
    w.close()
    files = sorted(p.name for p in bag.glob("*.mcap"))
    assert files == ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap", "bag_3.mcap"]
    assert not (bag / ".open").exists()
    d = read_bag(bag)
    assert len(d["/clock"]) == 3500 and len(d["/state_estimate"]) == 350
    ts = np.array([t for t, _ in d["/clock"]])
    assert np.allclose(np.diff(ts), 0.001)  # every message once, in order, across segment boundaries
    t, msg = d["/state_estimate"][123]
    assert msg.tick == 1230 and t == pytest.approx(1.23) and msg.pose.position.x == pytest.approx(1.23)
    assert list(msg.foot_contact) == [True, False]
    info = bag_info(bag)
    assert info.counts == {"/clock": 3500, "/state_estimate": 350}
    assert info.custom_data["biped.scenario"] == "name: x"
    assert info.types["/state_estimate"] == "biped_msgs/msg/BipedState"
    # the plain rosbags rosbag2 Reader sees one multi-file bag
    with Reader(bag) as r:
        assert r.message_count == 3850 and len(r.storage.files) == 4
        assert sum(1 for _ in r.messages()) == 3850


def test_topic_filter_and_raw(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_run(bag, 1.2).close()
    d = read_bag(bag, topics=["/clock"], raw=True)
    assert list(d) == ["/clock"] and isinstance(d["/clock"][0][1], (bytes, memoryview))


def test_unclosed_segment_is_skipped_with_a_warning(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    w = write_run(bag, 2.5)  # 2 closed segments of 1 s, the third left open (never closed)
    assert w.closed_segments == 2
    with pytest.warns(UserWarning, match="unclosed segment"):
        d = read_bag(bag)
    assert len(d["/clock"]) == 2000
    assert d["/clock"][-1][0] == pytest.approx(1.999)


def test_no_closed_segment_yet(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_run(bag, 0.5)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        assert read_bag(bag) == {}
    assert any("no closed segment" in str(r.message) for r in rec)
    with pytest.raises(BagError, match="metadata.yaml"):
        read_bag(tmp_path / "nothing")


def test_empty_bag_is_valid(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with SegmentedBagWriter(bag, typestore=TS) as w:
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    assert read_bag(bag) == {"/clock": []}


def test_refuses_bad_use(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="segment_seconds"):
        SegmentedBagWriter(tmp_path / "b", segment_seconds=0.0, typestore=TS)
    w = SegmentedBagWriter(tmp_path / "b", typestore=TS).open()
    with pytest.raises(BagError, match="not in the typestore"):
        w.add_topic("/x", "nope_msgs/msg/Nope")
    with pytest.raises(BagError, match="add_topic"):
        w.write("/clock", 0, b"")
    w.close()
    with pytest.raises(BagError, match="not empty"):
        SegmentedBagWriter(tmp_path / "b", typestore=TS)


WRITER_SCRIPT = """
import time
from biped_bringup.bagio import SegmentedBagWriter, make_typestore
TS = make_typestore()
Clock, Time = TS.types["rosgraph_msgs/msg/Clock"], TS.types["builtin_interfaces/msg/Time"]
w = SegmentedBagWriter({bag!r}, segment_seconds=0.5, typestore=TS).open()
w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
k = 0
while True:
    ns = k * 1_000_000
    w.write("/clock", ns, TS.serialize_cdr(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)),
                                           "rosgraph_msgs/msg/Clock"))
    k += 1
    if k % 100 == 0:
        print(w.closed_segments, flush=True)
        time.sleep(0.01)
"""


def test_stamped_recorder_uses_header_stamp_else_latest_clock(tmp_path: Path) -> None:
    T = TS.types
    w = SegmentedBagWriter(tmp_path / "bag", typestore=TS).open()
    rec = StampedRecorder(w)
    types = {"/clock": "rosgraph_msgs/msg/Clock", "/state_estimate": "biped_msgs/msg/BipedState",
             "/cmd_vel": "geometry_msgs/msg/Twist"}
    for topic, typ in types.items():
        rec.add_topic(topic, typ)
    twist = TS.serialize_cdr(T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=0.5, y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)), "geometry_msgs/msg/Twist")
    assert rec.on_message("/cmd_vel", twist) == 0  # before any clock
    assert rec.on_message("/clock", clock(1_234_000_000)) == 1_234_000_000
    assert rec.on_message("/state_estimate", state(1_500_000_000, 1500)) == 1_500_000_000
    assert rec.on_message("/cmd_vel", twist) == 1_234_000_000
    w.close()
    d = read_bag(tmp_path / "bag")
    assert [t for t, _ in d["/cmd_vel"]] == [0.0, 1.234]
    assert d["/cmd_vel"][1][1].linear.x == 0.5


def test_sigkill_leaves_closed_segments_readable(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    p = subprocess.Popen([sys.executable, "-c", WRITER_SCRIPT.format(bag=str(bag))],
                         stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        for line in p.stdout:  # type: ignore[union-attr]
            if int(line) >= 3 or time.monotonic() > deadline:
                break
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
    assert p.returncode == -signal.SIGKILL
    with pytest.warns(UserWarning, match="unclosed"):
        d = read_bag(bag)
    n = len(d["/clock"])
    assert n >= 1500 and n % 500 == 0  # whole segments of 0.5 s only
    assert [t for t, _ in d["/clock"]] == pytest.approx([k * 0.001 for k in range(n)])


def test_odd_stamps_and_cdr_are_recorded_at_the_clock(tmp_path: Path) -> None:
    """Negative, zero, far-future and overflowing header stamps and truncated CDR never raise: every message
    is written (an odd stamp at the latest /clock, counted); a past stamp keeps its stamp."""
    w = SegmentedBagWriter(tmp_path / "bag", typestore=TS).open()
    rec = StampedRecorder(w)
    rec.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    rec.add_topic("/state_estimate", "biped_msgs/msg/BipedState")
    rec.on_message("/clock", clock(2_000_000_000))
    good = bytes(state(1_000_000_000, 1000))

    def with_stamp(sec: int, nsec: int) -> bytes:
        return good[:4] + np.array([sec], "<i4").tobytes() + np.array([nsec], "<u4").tobytes() + good[12:]

    odd = [with_stamp(-5, 0), with_stamp(2**31 - 1, 0), with_stamp(3, 4_000_000_000), good[:7], b"",
           good[:30]]
    times = [rec.on_message("/state_estimate", d) for d in odd]
    assert times[:5] == [2_000_000_000] * 5  # at the clock
    assert times[5] == 1_000_000_000  # truncated after its stamp: the stamp is readable
    assert rec.on_message("/state_estimate", with_stamp(0, 0)) == 0  # zero and past stamps: as stamped
    assert rec.odd_stamps == {"/state_estimate": 5} and rec.unparsable == {"/state_estimate": 2}
    assert rec.counts["/state_estimate"] == 7
    rec.on_message("/clock", b"\x00\x01")  # an unparsable /clock does not move the clock
    assert rec.latest_clock_ns == 2_000_000_000
    w.close()
    with pytest.warns(UserWarning, match="do not deserialize"):
        d = read_bag(tmp_path / "bag")
    assert 1 <= len(d["/state_estimate"]) < 7  # the undecodable ones are skipped when read
    assert len(read_bag(tmp_path / "bag", raw=True)["/state_estimate"]) == 7


@given(st.binary(max_size=64))
@settings(max_examples=200, deadline=None)
def test_cdr_stamp_ns_is_total(data: bytes) -> None:
    ns = cdr_stamp_ns(data)
    assert ns is None or 0 <= ns < 2**31 * 10**9
