"""biped_ros.spin's ways to wake less, on real DDS between two processes: a polled /clock (the controller
nodes' use_sim_time; also with two nodes in one loop, as in a controller_container), batched takes (the
recorder's `pause_s` + `on_batch`) and a self-taken stream (the realtime sim's /joint_command, `take_now`).

A publisher process sends /clock (1 kHz) and a /joint_states-like stream (1 kHz) for 2 s; the spinning
process is the node under test. Each case prints one JSON line of counts; the asserts are on those.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

PUBLISHER = textwrap.dedent(
    """
    import time, rclpy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import UInt64
    from biped_ros.node import STREAM_PUBLISHER_QOS
    rclpy.init()
    node = rclpy.create_node("spin_test_pub")
    clock = node.create_publisher(Clock, "/clock", STREAM_PUBLISHER_QOS)
    data = node.create_publisher(UInt64, "/stream", STREAM_PUBLISHER_QOS)
    t0 = time.monotonic()
    while data.get_subscription_count() < 1 and time.monotonic() - t0 < 20:
        time.sleep(0.01)
    time.sleep(0.3)
    c, d = Clock(), UInt64()
    for k in range(1, 2001):
        c.clock.sec, c.clock.nanosec = divmod(k, 1000)
        c.clock.nanosec *= 1_000_000
        clock.publish(c)
        d.data = k
        data.publish(d)
        time.sleep(0.001)
    time.sleep(1.0)
    """
)

SPINNER = textwrap.dedent(
    """
    import json, sys, time, rclpy
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt64
    from biped_ros.spin import CLOCK_POLLED, spin, take_now
    mode = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("spin_test", parameter_overrides=[Parameter("use_sim_time", value=True)])
    got, batches, pending, wakeups = [], [], [], [0]
    outside = [0]  # self_taken: samples whose callback ran outside the node's own take_now
    in_take = [False]
    qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    def on_sample(m):
        pending.append(m.data)
        outside[0] += not in_take[0]
    sub = node.create_subscription(UInt64, "/stream", on_sample, qos)
    def take():  # self_taken: the node takes its stream every 5 ms, as the realtime sim at its steps
        in_take[0] = True
        take_now(sub, node)
        in_take[0] = False
    def on_batch():
        if pending:
            batches.append(len(pending))
            got.extend(pending)
            pending.clear()
    t0 = time.monotonic()
    def until():
        wakeups[0] += 1
        return (got and got[-1] == 2000 and (mode != "per_node" or (other and other[-1] == 2000))) \
            or time.monotonic() - t0 > 30
    options = {"polled": CLOCK_POLLED} if mode.startswith("polled") else {"pause_s": 0.01}
    if mode == "self_taken":
        options = {"self_taken": frozenset({"/stream"}), "polled": CLOCK_POLLED}
        node.create_timer(0.005, take, clock=rclpy.clock.Clock())  # wall time
    nodes = [node]
    other = []  # per_node: the second node's samples of the same stream
    if mode == "per_node":  # the node self-takes its /stream by (name, topic); a second node in the same loop
        # subscribes to /stream too, every one of its subscriptions polled every 10 ms by (name, None)
        recorder = rclpy.create_node("spin_test_rec")
        recorder.create_subscription(UInt64, "/stream", lambda m: other.append(m.data), qos)
        nodes.append(recorder)
        options = {"self_taken": frozenset({("spin_test", "/stream")}),
                   "polled": {**CLOCK_POLLED, ("spin_test_rec", None): 0.01}}
        node.create_timer(0.005, take, clock=rclpy.clock.Clock())
    if mode == "polled_two_nodes":  # a second node in the same loop, its own /clock subscription polled too
        nodes.append(rclpy.create_node("spin_test_2",
                                       parameter_overrides=[Parameter("use_sim_time", value=True)]))
    spin(nodes if len(nodes) > 1 else node, until=until, on_batch=on_batch, **options)
    print(json.dumps({"got": len(got), "in_order": got == sorted(got), "last": got[-1] if got else None,
                      "batches": len(batches), "wakeups": wakeups[0], "outside_take_now": outside[0],
                      "other": len(other), "other_in_order": other == sorted(other),
                      "ros_time_s": node.get_clock().now().nanoseconds * 1e-9,
                      "ros_time_s_last_node": nodes[-1].get_clock().now().nanoseconds * 1e-9}))
    """
)


def _run(mode: str) -> dict:
    env = dict(os.environ)  # ROS_DOMAIN_ID: the test's own (ros_domain)
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER], env=env)
    try:
        out = subprocess.run([sys.executable, "-c", SPINNER, mode], env=env, capture_output=True, text=True,
                             timeout=60)
    finally:
        pub.wait(timeout=30)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.usefixtures("ros_domain")
def test_polled_clock_keeps_ros_time_without_waking_for_it() -> None:
    r = _run("polled")
    assert r["got"] == 2000 and r["in_order"], r  # the waited stream: every sample, in order
    # the node woke for the stream (~2000 wake-ups), not also for 2000 /clock samples (a busy loop on a
    # polled subscription's pending events would give tens of thousands)
    assert r["wakeups"] < 3000, r
    # the ROS time follows /clock, at most one 10 ms poll (plus the last samples' 1 ms spacing) behind
    assert 1.95 <= r["ros_time_s"] <= 2.0, r


@pytest.mark.usefixtures("ros_domain")
def test_two_nodes_in_one_loop_each_poll_their_clock() -> None:
    r = _run("polled_two_nodes")
    assert r["got"] == 2000 and r["in_order"], r
    assert r["wakeups"] < 3000, r  # neither node's polled /clock wakes the loop
    # each node's own /clock subscription is drained on its own poll (one per subscription, not per topic)
    assert 1.95 <= r["ros_time_s"] <= 2.0 and 1.95 <= r["ros_time_s_last_node"] <= 2.0, r


@pytest.mark.usefixtures("ros_domain")
def test_paused_spin_takes_in_batches_and_loses_nothing() -> None:
    r = _run("paused")
    assert r["got"] == 2000 and r["in_order"], r
    # 2 s of a 1 kHz stream with a 10 ms pause: some 200 batches of ~10, far fewer than the 2000 samples
    assert r["batches"] < 600, r
    assert r["wakeups"] < 800, r


@pytest.mark.usefixtures("ros_domain")
def test_a_self_taken_stream_is_taken_only_by_the_node() -> None:
    r = _run("self_taken")
    assert r["got"] == 2000 and r["in_order"], r  # every sample, in order, through take_now
    assert r["outside_take_now"] == 0, r  # the loop never took it itself
    # the loop woke for its 5 ms timer (measured 536 wake-ups in all), not for 2000 stream samples
    assert r["wakeups"] < 1200, r


@pytest.mark.usefixtures("ros_domain")
def test_self_taken_and_polled_per_node_in_one_loop() -> None:
    """Two nodes of one loop subscribe to the same stream: the one that self-takes it (node, topic) gets every
    sample through its take_now only; the other's subscription (node, None: all of its own) is polled."""
    r = _run("per_node")
    assert r["got"] == 2000 and r["in_order"] and r["outside_take_now"] == 0, r
    assert r["other"] == 2000 and r["other_in_order"], r
    # neither subscription of the stream wakes the loop (its 5 ms timer does: ~500 wake-ups)
    assert r["wakeups"] < 1200, r
