"""biped_msgs builds, imports, and a custom message crosses DDS between two OS processes.

Runs two real processes (a publisher and a subscriber) with the workspace environment of the caller
(`make test` sources it) on a ROS_DOMAIN_ID of their own.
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
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from biped_msgs.msg import FootWrenches
    rclpy.init()
    node = rclpy.create_node("msgs_test_pub")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(FootWrenches, "/foot_wrenches", qos)
    msg = FootWrenches()
    msg.model = 3
    msg.valid = True
    msg.feet[0].name = "left"
    msg.feet[0].force.z = 58.1
    msg.feet[1].name = "right"
    msg.feet[1].moment_y = -1.25
    deadline = time.monotonic() + 30.0
    k = 0
    try:
        while time.monotonic() < deadline:
            msg.tick = k
            pub.publish(msg)
            k += 1
            time.sleep(0.02)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    """
)

SUBSCRIBER = textwrap.dedent(
    """
    import json, sys
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from biped_msgs.msg import FootWrenches
    rclpy.init()
    node = rclpy.create_node("msgs_test_sub")
    got = []
    node.create_subscription(FootWrenches, "/foot_wrenches", got.append,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    while not got:
        rclpy.spin_once(node, timeout_sec=0.1)
    m = got[0]
    print(json.dumps({"model": m.model, "valid": m.valid, "names": [f.name for f in m.feet],
                      "fz": m.feet[0].force.z, "my": m.feet[1].moment_y, "tick": m.tick}))
    node.destroy_node()
    rclpy.try_shutdown()
    """
)


def test_message_imports() -> None:
    from biped_msgs.msg import FootWrenches, JointCommand

    m = FootWrenches()
    assert len(m.feet) == 2
    assert JointCommand.MODE_SAFE_DAMPING == 1


def test_foot_wrenches_cross_dds_between_processes(ros_domain: str) -> None:
    env = dict(os.environ)  # ROS_DOMAIN_ID: the test's own (conftest ros_domain)
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER], env=env)
    try:
        out = subprocess.run(
            [sys.executable, "-c", SUBSCRIBER], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        pub.terminate()
        try:
            pub.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pub.kill()
            pub.wait()
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["model"] == 3 and got["valid"] is True
    assert got["names"] == ["left", "right"]
    assert got["fz"] == pytest.approx(58.1)
    assert got["my"] == pytest.approx(-1.25)
