"""System test: the real recorder_node process records topics published by another process at known rates.

- SIGINT closes the bag: it reads back with rosbags (plain ``rosbags.rosbag2.Reader`` and ``bagio.read_bag``),
  in several MCAP segments, every topic at its expected rate in simulated time, with no message lost, logged
  at the newest /clock at reception (header stamps unchanged inside the messages).
- SIGKILL leaves the closed segments listed and readable; `biped bag-recover` (bagrecover.recover) then
  closes the open one with what of it reached the disk.
- A real lockstep run's bag read with ``mcap`` + ``mcap-ros2-support`` (:func:`check_bag`, not rosbags, not
  this project's code) replays in order and carries what a Jazzy recorder writes (QoS, hashes, metadata).
  ``python tests/test_recorder_system.py check BAG`` prints check_bag's figures for any bag.

Processes are started as a user does (the install-space executable), on a ROS_DOMAIN_ID of their own, and
none is left behind. Needs the workspace environment (``make test`` sources scripts/env.sh).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from installed import requires_install

ROOT = Path(__file__).resolve().parents[1]
RECORDER = ROOT / "ros2_ws/install/biped_bringup/lib/biped_bringup/recorder_node"

# One loop iteration = 5 ms of sim time (and ~5 ms of wall time): /clock and /joint_states at 200 Hz,
# /state_estimate (biped_msgs) at 100 Hz, /cmd_vel (no header) at 50 Hz. Waits for the recorder to
# subscribe, publishes for DURATION s of sim time, prints the number of iterations, exits.
PUBLISHER = textwrap.dedent("""
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from geometry_msgs.msg import Twist
    from biped_msgs.msg import BipedState
    DURATION = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("recorder_test_pub")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    types = (("/clock", Clock), ("/joint_states", JointState), ("/state_estimate", BipedState),
             ("/cmd_vel", Twist))
    pubs = {n: node.create_publisher(t, n, qos) for n, t in types}
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        if time.monotonic() > deadline:
            sys.exit("no recorder subscribed")
        time.sleep(0.05)
    time.sleep(0.3)
    js, st, tw, ck = JointState(), BipedState(), Twist(), Clock()
    js.name = ["j%d" % i for i in range(10)]
    js.position = [0.0] * 10
    n = int(round(DURATION / 0.005))
    t0 = time.monotonic()
    for k in range(n):
        ns = k * 5_000_000
        ck.clock.sec, ck.clock.nanosec = divmod(ns, 10**9)
        pubs["/clock"].publish(ck)
        js.header.stamp = ck.clock
        pubs["/joint_states"].publish(js)
        if k % 2 == 0:
            st.header.stamp = ck.clock
            st.tick = k * 5
            pubs["/state_estimate"].publish(st)
        if k % 4 == 0:
            tw.linear.x = 0.001 * k
            pubs["/cmd_vel"].publish(tw)
        time.sleep(max(0.0, t0 + (k + 1) * 0.005 - time.monotonic()))
    print(n, flush=True)
    time.sleep(1.0)  # let reliable delivery finish before the publisher goes away
    node.destroy_node()
    rclpy.try_shutdown()
""")

TOPICS = ["/clock", "/joint_states", "/state_estimate", "/cmd_vel"]
PERIOD = {"/clock": 0.005, "/joint_states": 0.005, "/state_estimate": 0.010, "/cmd_vel": 0.020}


def check_bag(bag: Path) -> dict[str, Any]:
    """What a ROS user's own tools see in a bag, read with ``mcap`` + ``mcap-ros2-support`` and PyYAML only
    (not rosbags, not this project's code): the files of metadata.yaml's ``relative_file_paths`` in that
    order (``ros2 bag play``'s order), every message decoded from the embedded ros2msg schemas.

    Returns: messages, undecodable, files, per file (start, end) ns of log time and message count,
    overlaps (files that start before the previous one ended), out_of_order (messages logged before an
    earlier-played one: playback order = files in list order, log-time order within a file, as rosbag2's
    reader plays them), out_of_order_written (the same in the order written), channel metadata per topic
    (one dict per file), per topic: messages, clock_mismatch (/clock messages not logged at their own
    time), lag_ns (min, max) of log time - header stamp, the metadata.yaml fields."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    out: dict[str, Any] = {"metadata": meta, "files": list(meta["relative_file_paths"]), "spans": [],
                           "messages": 0, "undecodable": 0, "channels": {}, "per_topic": {},
                           "file_counts": [], "clock_mismatch": 0, "lag_ns": {},
                           "first_clock_ns": None, "last_clock_ns": None, "first_log_ns": None}
    played: list[int] = []
    written: list[int] = []
    for name in meta["relative_file_paths"]:
        times = []
        with open(bag / name, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            for ch in summary.channels.values():
                out["channels"].setdefault(ch.topic, []).append(dict(ch.metadata))
            it = reader.iter_decoded_messages(log_time_order=False)
            while True:
                try:
                    _, ch, m, msg = next(it)
                except StopIteration:
                    break
                except Exception:  # noqa: BLE001 (a message the schema does not decode)
                    out["undecodable"] += 1
                    continue
                times.append(m.log_time)
                out["per_topic"][ch.topic] = out["per_topic"].get(ch.topic, 0) + 1
                if ch.topic == "/clock":
                    ns = msg.clock.sec * 10**9 + msg.clock.nanosec
                    if out["first_clock_ns"] is None:
                        out["first_clock_ns"] = ns
                    out["last_clock_ns"] = ns
                    out["clock_mismatch"] += m.log_time != ns
                elif hasattr(msg, "header"):
                    lag = m.log_time - (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                    lo, hi = out["lag_ns"].get(ch.topic, (lag, lag))
                    out["lag_ns"][ch.topic] = (min(lo, lag), max(hi, lag))
        out["messages"] += len(times)
        out["file_counts"].append(len(times))
        out["spans"].append((min(times), max(times)) if times else None)
        written += times
        played += sorted(times)
    spans = [sp for sp in out["spans"] if sp is not None]
    out["overlaps"] = sum(1 for a, b in zip(spans, spans[1:], strict=False) if b[0] < a[1])

    def behind(ts: list[int]) -> int:
        n, top = 0, -1
        for t in ts:
            n += t < top
            top = max(top, t)
        return n

    out["out_of_order"], out["out_of_order_written"] = behind(played), behind(written)
    out["first_log_ns"] = written[0] if written else None
    out["last_log_ns"] = written[-1] if written else None
    return out


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONUNBUFFERED="1")  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)


def _start_recorder(bag: Path, env: dict[str, str], segment_seconds: float,
                    chunk_bytes: int = 768 * 1024) -> subprocess.Popen:
    topics = "[" + ",".join(TOPICS) + "]"
    return subprocess.Popen(
        [str(RECORDER), "--ros-args", "-p", f"bag_path:={bag}", "-p", f"topics:={topics}",
         "-p", f"segment_seconds:={segment_seconds}", "-p", f"chunk_bytes:={chunk_bytes}",
         "-p", "custom_data:='{\"scenario\": \"recorder_test\"}'"],  # a YAML string, not a mapping
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(p: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 20.0) -> str:
    if p.poll() is None:
        p.send_signal(sig)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, _ = p.communicate()
    return out or ""


pytestmark = [requires_install(RECORDER), pytest.mark.usefixtures("ros_domain")]


def _publish(duration: float, env: dict[str, str]) -> int:
    pub = subprocess.run([sys.executable, "-c", PUBLISHER, str(duration)], env=env, capture_output=True,
                         text=True, timeout=90)
    assert pub.returncode == 0, pub.stderr
    return int(pub.stdout.split()[-1])


def test_sigint_closes_bag_with_every_topic_at_its_rate(tmp_path: Path) -> None:
    from biped_bringup.bagio import bag_info, read_bag
    from rosbags.rosbag2 import Reader

    bag, env = tmp_path / "bag", _env()
    rec = _start_recorder(bag, env, segment_seconds=1.0)
    try:
        n = _publish(3.0, env)
        time.sleep(1.0)
    finally:
        out = _stop(rec, signal.SIGINT)
    assert rec.returncode == 0, out
    assert not (bag / ".open").exists(), "bag not closed"
    info = bag_info(bag)
    assert len(info.files) >= 3, info.files  # 3 s of sim time in 1 s segments
    assert info.custom_data["scenario"] == "recorder_test"
    with Reader(bag) as r:  # the plain rosbags reader agrees
        assert r.message_count == sum(info.counts.values())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no unclosed-segment warning
        d = read_bag(bag)
    assert n == 600
    def sim_time(m) -> float:  # the sim time a message belongs to (header stamp, Clock time, /cmd_vel's x)
        if hasattr(m, "clock"):
            return m.clock.sec + 1e-9 * m.clock.nanosec
        if hasattr(m, "header"):
            return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        return m.linear.x * 5.0  # linear.x = 0.001 k, sim t = 0.005 k

    clock_times = {round(x[0], 9) for x in d["/clock"]}
    for topic in TOPICS:
        t = np.array([x[0] for x in d[topic]])
        expected = int(round(n * 0.005 / PERIOD[topic]))
        assert len(t) == expected, (topic, len(t), expected)  # nothing lost
        assert np.all(np.diff(t) >= 0), topic  # log times never decrease
        true = np.array([sim_time(m) for _, m in d[topic]])
        assert np.allclose(np.diff(true), PERIOD[topic], atol=1e-6), topic  # the stamps stay as published
        # log time = the newest /clock at reception: exactly one of the recorded /clock times (the topics are
        # separate DDS readers served in batches, so how far that clock is from the message's own stamp
        # depends on scheduling: 30 ms on a loaded 2-core machine, 80 ms once under a parallel soak; not a
        # bound to test), and at the stamp for most messages
        assert set(np.round(t, 9)) <= clock_times, (topic, sorted(set(np.round(t, 9)) - clock_times)[:3])
        lag = t - true
        assert np.median(np.abs(lag)) <= 0.005 + 1e-9, topic
    assert [x[0] for x in d["/clock"]] == pytest.approx([sim_time(m) for _, m in d["/clock"]], abs=1e-9)
    st = d["/state_estimate"][10][1]
    assert st.tick == 100 and sim_time(st) == pytest.approx(0.1)


def _open_segment_messages(open_dir: Path) -> tuple[str, int]:
    """(name, messages in complete chunks) of the recorder's open segment, ("", 0) when there is none."""
    from biped_bringup.bagrecover import _read_open_segment

    for seg in open_dir.glob("*.mcap"):
        try:
            return seg.name, len(_read_open_segment(seg)[2])
        except OSError:  # closed (moved) while looking
            pass
    return "", 0


def test_sigkill_leaves_closed_segments_readable(tmp_path: Path) -> None:
    from biped_bringup.bagio import OPEN_DIR, read_bag

    bag, env = tmp_path / "bag", _env()
    # 4 KB chunks: several reach the disk in each 0.5 s segment, so the open one has some to recover
    rec = _start_recorder(bag, env, segment_seconds=0.5, chunk_bytes=4096)
    try:
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, "20.0"], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60.0
            # 3 closed segments and the next one open with a complete chunk on disk: killed between a close
            # and the next open, nothing would be unclosed; killed right after an open, the open segment
            # would hold no chunk yet (fresh-clone CI runs hit each window once)
            checked = ("", 0)
            while time.monotonic() < deadline:
                if len(list(bag.glob("*.mcap"))) >= 3:
                    checked = _open_segment_messages(bag / OPEN_DIR)
                    if checked[1] > 0:
                        break
                time.sleep(0.05)
            os.kill(rec.pid, signal.SIGKILL)
            rec.wait(timeout=10)
        finally:
            _stop(pub, signal.SIGINT)
    finally:
        _stop(rec, signal.SIGKILL)
    assert rec.returncode == -signal.SIGKILL
    closed = len(list(bag.glob("*.mcap")))
    assert closed >= 3
    if any((bag / OPEN_DIR).glob("*")):  # the open segment is lost, with a warning
        with pytest.warns(UserWarning, match="unclosed"):
            d = read_bag(bag)
    else:  # killed in the microseconds between a close and the next open (waited against above)
        d = read_bag(bag)
    t = np.array([x[0] for x in d["/clock"]])
    assert len(t) >= 3 * 100  # at least 3 closed segments of 0.5 s at 200 Hz
    assert np.allclose(np.diff(t), 0.005, atol=1e-6)  # contiguous up to the lost open segment
    # biped bag-recover closes what the kill left open with its complete chunks
    from biped_bringup.bagrecover import recover

    recovered = recover(bag)
    assert checked[1] > 0, "no open segment with a complete chunk within 60 s"
    for r in recovered:  # the segment checked before the kill gives back at least the messages seen then
        if r.name == checked[0]:  # (another name: it closed in the milliseconds before the kill)
            assert r.messages >= checked[1], (recovered, checked)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no unclosed segment any more
        d2 = read_bag(bag)
    t2 = np.array([x[0] for x in d2["/clock"]])
    # every topic's recovered messages are in the bag now, the /clock still contiguous
    assert sum(map(len, d2.values())) == sum(map(len, d.values())) + sum(r.messages for r in recovered)
    assert len(t2) >= len(t) and np.allclose(np.diff(t2), 0.005, atol=1e-6)


INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE: the publishers' default
# what the graph's publishers offer (biped_ros.node: CONTROL_QOS, SCRIPTED_COMMAND_QOS for the runner's
# stamped commands): (reliability, durability)
OFFERED = {"/cmd_vel_stamped": ("reliable", "transient_local"),
           "/posture_cmd_stamped": ("reliable", "transient_local"),
           # the sim's latched robot model and static frames (biped_ros.frames)
           "/robot_description": ("reliable", "transient_local"),
           "/tf_static": ("reliable", "transient_local")}


def _rosidl_hash(msgtype: str) -> str:
    """The RIHS01 hash rosidl generated for msgtype (share/<pkg>/msg/<Name>.json of the install)."""
    pkg, _, name = msgtype.split("/")
    for prefix in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep):
        f = Path(prefix) / "share" / pkg / "msg" / f"{name}.json"
        if f.exists():
            hashes = json.loads(f.read_text())["type_hashes"]
            return next(h["hash_string"] for h in hashes if h["type_name"] == msgtype)
    raise FileNotFoundError(msgtype)


def test_lockstep_run_bag_replays_in_order(tmp_path: Path) -> None:
    """A real lockstep run (1 s standing, 0.25 s segments) read as a ROS user's tools read it
    (check_bag: mcap + mcap-ros2-support): every message decodes; log times never decrease over the files in
    relative_file_paths order and no file overlaps the next; /clock logged at its own time; metadata.yaml
    and every MCAP channel as a Jazzy recorder writes them (QoS of the publishers, transient local where
    offered, type hashes as rosidl generated them, ros_distro jazzy, starting_time/duration of sim time)."""
    from biped_bringup.cli import RosRunClient
    from biped_bringup.runner import scenario_session
    from biped_bringup.scenario import load_scenario

    scen_file = tmp_path / "stand_1s.yaml"
    scen_file.write_text("name: stand_1s\nduration: 1.0\ngait: stand\nmodel: 3\ncommands:\n  - {t: 0.0}\n")
    scen = load_scenario(scen_file)
    out = tmp_path / "r"
    out.mkdir()
    with scenario_session(scen, out, RosRunClient(), echo=lambda s: None,
                          overrides={"recorder_node": {"segment_seconds": 0.25}}) as session:
        assert session.run(scen, timeout_s=300.0) == 0
    bag = out / "bag"
    r = check_bag(bag)
    meta = r["metadata"]
    assert r["undecodable"] == 0 and r["messages"] == meta["message_count"] >= 7 * 1000
    assert r["files"] == [f"bag_{i}.mcap" for i in range(len(r["files"]))] and len(r["files"]) >= 4
    assert r["out_of_order"] == 0 and r["out_of_order_written"] == 0 and r["overlaps"] == 0, r["spans"]
    assert r["clock_mismatch"] == 0  # /clock logged at its own time: the recorder's clock is /clock
    assert r["first_clock_ns"] == 0 and r["last_clock_ns"] == 1_000_000_000
    # sim topics: logged at the newest /clock the recorder had taken, near the tick they belong to (a busy
    # recorder drains one topic's queue after the other, so a few ticks before or after it: we saw -9 ms
    # and +36 ms on a loaded 2-core machine); the runner's commands are stamped up to 2 s ahead of /clock
    for topic in ("/joint_states", "/imu", "/ground_truth/odom", "/state_estimate", "/joint_command"):
        assert -50_000_000 <= r["lag_ns"][topic][0], (topic, r["lag_ns"][topic])
    assert r["lag_ns"]["/cmd_vel_stamped"][0] < -900_000_000
    # metadata.yaml: rosbag2 Jazzy's, times of the log times (sim time, from 0: 1970-01-01 as a Jazzy
    # recorder with use_sim_time writes it when the sim starts at 0)
    assert (meta["version"], meta["storage_identifier"], meta["ros_distro"]) == (9, "mcap", "jazzy")
    assert meta["starting_time"]["nanoseconds_since_epoch"] == r["first_log_ns"] == 0
    assert meta["duration"]["nanoseconds"] == r["last_log_ns"] - r["first_log_ns"] == 1_000_000_000
    for f, span, n in zip(meta["files"], r["spans"], r["file_counts"], strict=True):
        start = f["starting_time"]["nanoseconds_since_epoch"]
        assert (start, start + f["duration"]["nanoseconds"], f["message_count"]) == (*span, n), f
    assert meta["relative_file_paths"] == [f["path"] for f in meta["files"]]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
            if t["message_count"]} == r["per_topic"]
    for t in meta["topics_with_message_count"]:
        tm = t["topic_metadata"]
        if not t["message_count"]:
            continue
        name = tm["name"]
        assert tm["type_description_hash"] == _rosidl_hash(tm["type"]), name
        assert tm["serialization_format"] == "cdr"
        profiles = tm["offered_qos_profiles"]
        assert profiles, name  # one per publisher discovered
        for q in profiles:  # what the publishers offered (history/depth: what DDS discovery reports)
            assert (q["reliability"], q["durability"]) == OFFERED.get(name, ("reliable", "volatile")), name
            assert q["deadline"] == q["lifespan"] == q["liveliness_lease_duration"] == INFINITE, name
            assert q["liveliness"] == "automatic" and q["avoid_ros_namespace_conventions"] is False
            assert q["history"] in ("unknown", "keep_last", "keep_all") and isinstance(q["depth"], int)
        chans = r["channels"][name]
        assert len(chans) >= (len(r["files"]) - 1 if t["message_count"] >= 1000 else 1), name
        for ch in chans:  # every file's channel: the rosidl hash and the same QoS (YAML text)
            assert ch["topic_type_hash"] == tm["type_description_hash"], name
            assert yaml.safe_load(ch["offered_qos_profiles"]) == profiles, name


if __name__ == "__main__":  # python tests/test_recorder_system.py check BAG: the figures of check_bag
    if len(sys.argv) == 3 and sys.argv[1] == "check":
        r = check_bag(Path(sys.argv[2]))
        m = r.pop("metadata")
        r.pop("channels")
        print(json.dumps({**r, "duration_ns": m["duration"]["nanoseconds"],
                          "starting_time_ns": m["starting_time"]["nanoseconds_since_epoch"],
                          "ros_distro": m["ros_distro"], "message_count": m["message_count"]}, indent=1))
        sys.exit(0)
    sys.exit(f"usage: {sys.argv[0]} check BAG")
