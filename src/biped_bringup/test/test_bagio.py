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
import yaml
from biped_bringup.bagio import (
    BagError,
    Qos,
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
        foot_contact=np.array([True, False]), foot_switch=np.array([], dtype=bool), auth="")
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


TL = Qos(reliability="reliable", durability="transient_local")
VOLATILE = Qos(reliability="reliable", durability="volatile", deadline_ns=5_000_000)


def test_jazzy_format_qos_hash_and_metadata(tmp_path: Path) -> None:
    """What a Jazzy recorder writes, read back with the mcap library (not rosbags, not bagio): channel
    metadata offered_qos_profiles (YAML text) and topic_type_hash, ros2msg schemas, a 'rosbag2' metadata
    record; metadata.yaml v9 with QoS lists, hashes, files, ros_distro jazzy, times of the log times."""
    from mcap.reader import make_reader

    bag = tmp_path / "bag"
    w = SegmentedBagWriter(bag, segment_seconds=1.0, typestore=TS).open()
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock", offered_qos=[VOLATILE])
    w.add_topic("/cmd_vel", "geometry_msgs/msg/Twist")
    w.add_topic("/never", "geometry_msgs/msg/Twist")  # no message: listed, no channel
    assert w.set_offered_qos("/cmd_vel", [TL, VOLATILE])  # known before its first message: taken
    w.write("/cmd_vel", 500_000_000, twist_cdr(), publish_ns=17)
    assert not w.set_offered_qos("/cmd_vel", [VOLATILE])  # later: channels and metadata keep the first
    for k in range(500, 2600):
        w.write("/clock", k * 1_000_000, clock(k * 1_000_000))
    w.write("/cmd_vel", 2_599_000_000, twist_cdr())
    w.close()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (meta["version"], meta["storage_identifier"], meta["ros_distro"]) == (9, "mcap", "jazzy")
    assert meta["relative_file_paths"] == ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"]
    assert meta["starting_time"] == {"nanoseconds_since_epoch": 500_000_000}
    assert meta["duration"] == {"nanoseconds": 2_099_000_000} and meta["message_count"] == 2102
    assert [(f["starting_time"]["nanoseconds_since_epoch"], f["duration"]["nanoseconds"], f["message_count"])
            for f in meta["files"]] == [(500_000_000, 999_000_000, 1001), (1_500_000_000, 999_000_000, 1000),
                                        (2_500_000_000, 99_000_000, 101)]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {k: v["message_count"] for k, v in topics.items()} == {"/clock": 2100, "/cmd_vel": 2, "/never": 0}
    cmd = topics["/cmd_vel"]["topic_metadata"]
    INF = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
    assert cmd["type_description_hash"] == TS.hash_rihs01("geometry_msgs/msg/Twist")
    assert cmd["offered_qos_profiles"] == [TL.as_yaml(), VOLATILE.as_yaml()]
    assert cmd["offered_qos_profiles"][0] == {
        "history": "unknown", "depth": 0, "reliability": "reliable", "durability": "transient_local",
        "deadline": INF, "lifespan": INF, "liveliness": "automatic", "liveliness_lease_duration": INF,
        "avoid_ros_namespace_conventions": False}
    last = -1
    for i, name in enumerate(meta["relative_file_paths"]):
        with open(bag / name, "rb") as f:
            r = make_reader(f)
            header = r.get_header()
            assert header.profile == "ros2"
            summary = r.get_summary()
            assert summary is not None
            chans = {c.topic: c for c in summary.channels.values()}
            schemas = {s.name: s for s in summary.schemas.values()}
            assert schemas["rosgraph_msgs/msg/Clock"].encoding == "ros2msg"
            assert b"builtin_interfaces/Time clock" in schemas["rosgraph_msgs/msg/Clock"].data
            assert chans["/clock"].message_encoding == "cdr"
            assert yaml.safe_load(chans["/clock"].metadata["offered_qos_profiles"]) == [VOLATILE.as_yaml()]
            assert chans["/clock"].metadata["topic_type_hash"] == TS.hash_rihs01("rosgraph_msgs/msg/Clock")
            assert "/never" not in chans
            if "/cmd_vel" in chans:
                want = [TL.as_yaml(), VOLATILE.as_yaml()]
                assert yaml.safe_load(chans["/cmd_vel"].metadata["offered_qos_profiles"]) == want
            md = [m for m in r.iter_metadata() if m.name == "rosbag2"]
            assert len(md) == 1
            inner = yaml.safe_load(md[0].metadata["serialized_metadata"])
            assert inner["relative_file_paths"] == meta["relative_file_paths"][:i + 1]
            for _, ch, m in r.iter_messages(log_time_order=False):  # the order written
                assert m.log_time >= last
                last = m.log_time
                assert m.publish_time == (17 if m.log_time == 500_000_000 and ch.topic == "/cmd_vel"
                                          else m.log_time)


def test_log_times_never_decrease_and_segments_do_not_overlap(tmp_path: Path) -> None:
    """An earlier log time is written at the last one (counted); each segment starts after the previous
    one ends."""
    w = SegmentedBagWriter(tmp_path / "bag", segment_seconds=0.5, typestore=TS).open()
    w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    times = [0, 300, 200, 700, 600, 1200, 1199, -5, 1300]
    written = [w.write("/clock", t * 1_000_000, clock(t * 1_000_000)) for t in times]
    assert written == [t * 1_000_000 for t in (0, 300, 300, 700, 700, 1200, 1200, 1200, 1300)]
    assert w.clamped == 4
    w.close()
    files = bag_info(tmp_path / "bag").files
    assert files == ("bag_0.mcap", "bag_1.mcap", "bag_2.mcap")
    meta = yaml.safe_load((tmp_path / "bag/metadata.yaml").read_text())["rosbag2_bagfile_information"]
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]]
    spans = [(t, t + f["duration"]["nanoseconds"]) for t, f in zip(starts, meta["files"], strict=True)]
    assert spans == [(0, 300_000_000), (700_000_000, 700_000_000), (1_200_000_000, 1_300_000_000)]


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


def twist_cdr(x: float = 0.5) -> bytes:
    T = TS.types
    return TS.serialize_cdr(T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)), "geometry_msgs/msg/Twist")


def recorder(path: Path, **kw) -> tuple[SegmentedBagWriter, StampedRecorder]:
    w = SegmentedBagWriter(path, typestore=TS, **kw).open()
    rec = StampedRecorder(w)
    for topic, typ in {"/clock": "rosgraph_msgs/msg/Clock", "/state_estimate": "biped_msgs/msg/BipedState",
                       "/cmd_vel": "geometry_msgs/msg/Twist"}.items():
        rec.add_topic(topic, typ)
    return w, rec


def test_log_time_is_the_newest_clock_at_reception(tmp_path: Path) -> None:
    """Header stamps do not set the log time (they stay in the messages); messages before the first /clock
    are written at its time, ahead of it; an older /clock does not move the time back."""
    w, rec = recorder(tmp_path / "bag")
    assert rec.on_message("/cmd_vel", twist_cdr(0.1)) is None  # before any clock: held
    assert rec.on_message("/state_estimate", state(3_000_000_000, 3000)) is None  # stamped ahead: held too
    assert rec.on_message("/clock", clock(1_234_000_000)) == 1_234_000_000
    assert rec.on_message("/state_estimate", state(1_500_000_000, 1500)) == 1_234_000_000
    assert rec.on_message("/state_estimate", state(1_000_000_000, 1000)) == 1_234_000_000  # stamped behind
    assert rec.on_message("/clock", clock(1_000_000_000)) == 1_234_000_000  # an older clock
    assert rec.on_message("/cmd_vel", twist_cdr(0.2)) == 1_234_000_000
    assert rec.on_message("/clock", clock(1_235_000_000)) == 1_235_000_000
    assert rec.on_message("/cmd_vel", twist_cdr(0.3)) == 1_235_000_000
    assert rec.preclock == 2 and rec.odd_stamps == {}
    w.close()
    d = read_bag(tmp_path / "bag")
    assert [(t, m.linear.x) for t, m in d["/cmd_vel"]] == [(1.234, 0.1), (1.234, 0.2), (1.235, 0.3)]
    assert [(t, m.tick) for t, m in d["/state_estimate"]] == [(1.234, 3000), (1.234, 1500), (1.234, 1000)]
    assert [m.clock.sec * 10**9 + m.clock.nanosec for _, m in d["/clock"]] == [
        1_234_000_000, 1_000_000_000, 1_235_000_000]  # recorded as received, logged at the newest
    info = bag_info(tmp_path / "bag")
    assert (info.start_ns, info.end_ns) == (1_234_000_000, 1_235_000_000)


def test_no_clock_at_all_writes_at_zero(tmp_path: Path) -> None:
    """Past preclock_max held messages (no /clock on the graph) everything is written at 0, as rosbag2 does
    before its first /clock; a /clock then sets the time; held ones are written at close."""
    w = SegmentedBagWriter(tmp_path / "a", typestore=TS).open()
    rec = StampedRecorder(w, preclock_max=3)
    rec.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    rec.add_topic("/cmd_vel", "geometry_msgs/msg/Twist")
    assert [rec.on_message("/cmd_vel", twist_cdr(0.1 * i)) for i in range(5)] == [None] * 3 + [0, 0]
    assert rec.on_message("/clock", clock(7_000_000_000)) == 7_000_000_000
    rec.flush()
    w.close()
    d = read_bag(tmp_path / "a")
    assert [t for t, _ in d["/cmd_vel"]] == [0.0] * 5
    assert [round(m.linear.x, 3) for _, m in d["/cmd_vel"]] == [0.0, 0.1, 0.2, 0.3, 0.4]  # in order received
    w2, rec2 = recorder(tmp_path / "b")
    rec2.on_message("/cmd_vel", twist_cdr())
    rec2.flush()  # closing without any /clock: the held message at 0
    w2.close()
    assert [t for t, _ in read_bag(tmp_path / "b")["/cmd_vel"]] == [0.0]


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
    """Negative, far-future and overflowing header stamps and truncated CDR never raise: every message is
    written at the newest /clock, the odd stamps counted; odd /clock messages do not move the time."""
    w = SegmentedBagWriter(tmp_path / "bag", typestore=TS).open()
    rec = StampedRecorder(w)
    rec.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    rec.add_topic("/state_estimate", "biped_msgs/msg/BipedState")
    rec.on_message("/clock", clock(2_000_000_000))
    good = bytes(state(1_000_000_000, 1000))

    def with_stamp(sec: int, nsec: int) -> bytes:
        return good[:4] + np.array([sec], "<i4").tobytes() + np.array([nsec], "<u4").tobytes() + good[12:]

    odd = [with_stamp(-5, 0), with_stamp(2**31 - 1, 0), with_stamp(3, 4_000_000_000), good[:7], b"",
           good[:30], with_stamp(0, 0)]
    times = [rec.on_message("/state_estimate", d) for d in odd]
    assert times == [2_000_000_000] * 7  # all at the clock
    assert rec.odd_stamps == {"/state_estimate": 5} and rec.unparsable == {"/state_estimate": 2}
    assert rec.counts["/state_estimate"] == 7
    assert rec.on_message("/clock", b"\x00\x01") == 2_000_000_000  # unparsable: the clock stays
    assert rec.on_message("/clock", clock(2_000_000_000 + 61 * 10**9)) == 2_000_000_000  # 61 s ahead: odd
    assert rec.latest_clock_ns == 2_000_000_000 and rec.odd_stamps["/clock"] == 2
    assert rec.on_message("/clock", clock(2_001_000_000)) == 2_001_000_000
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
