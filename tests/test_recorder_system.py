"""System test: the real recorder_node process records topics published by another process at known rates.

- SIGINT closes the bag: it reads back with rosbags (plain ``rosbags.rosbag2.Reader`` and ``bagio.read_bag``),
  in several MCAP segments, every topic at its expected rate in simulated time, with no message lost, stamped
  with the header stamp, or the latest /clock for a header-less type (/cmd_vel).
- SIGKILL leaves the closed segments listed and readable; only the open one is lost.

Processes are started as a user does (the install-space executable), on a ROS_DOMAIN_ID of their own, and
none is left behind. Needs the workspace environment (``make test`` sources scripts/env.sh).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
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


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONUNBUFFERED="1")  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)


def _start_recorder(bag: Path, env: dict[str, str], segment_seconds: float) -> subprocess.Popen:
    topics = "[" + ",".join(TOPICS) + "]"
    return subprocess.Popen(
        [str(RECORDER), "--ros-args", "-p", f"bag_path:={bag}", "-p", f"topics:={topics}",
         "-p", f"segment_seconds:={segment_seconds}", "-p", "segment_wall_seconds:=10.0",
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
    for topic in TOPICS:
        t = np.array([x[0] for x in d[topic]])
        expected = int(round(n * 0.005 / PERIOD[topic]))
        assert len(t) == expected, (topic, len(t), expected)  # nothing lost
        if topic != "/cmd_vel":  # header / Clock stamps: exactly the publisher's sim time
            assert np.allclose(np.diff(t), PERIOD[topic], atol=1e-6), topic
    # /cmd_vel has no header: stamped with the latest /clock at reception; the topics are separate DDS
    # readers served in batches, so that clock may be some periods ahead of or behind the one current at
    # publication (we saw 30 ms on a loaded 2-core machine); a /cmd_vel at 50 Hz is still placed within 50 ms
    t_cmd = np.array([x[0] for x in d["/cmd_vel"]])
    true = np.array([x[1].linear.x for x in d["/cmd_vel"]]) * 5.0  # linear.x = 0.001 k, sim t = 0.005 k
    lag = true - t_cmd
    assert np.all(np.abs(lag) <= 0.050 + 1e-9), (np.abs(lag).max(), np.argmax(np.abs(lag)), len(lag))
    assert np.median(np.abs(lag)) <= 0.005 + 1e-9
    st = d["/state_estimate"][10][1]
    assert st.tick == 100 and d["/state_estimate"][10][0] == pytest.approx(0.1)


def test_sigkill_leaves_closed_segments_readable(tmp_path: Path) -> None:
    from biped_bringup.bagio import OPEN_DIR, read_bag

    bag, env = tmp_path / "bag", _env()
    rec = _start_recorder(bag, env, segment_seconds=0.5)
    try:
        pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, "20.0"], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60.0
            # 3 closed segments and the next one open: killed between a close and the next open, nothing
            # would be unclosed (a fresh-clone CI run hit that window once)
            while (len(list(bag.glob("*.mcap"))) < 3 or not any((bag / OPEN_DIR).glob("*"))) \
                    and time.monotonic() < deadline:
                time.sleep(0.1)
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
