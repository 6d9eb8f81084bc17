"""`biped teleop` on a pseudo-terminal (the `pty` module): a key press reaches /cmd_vel and /gait_cmd, the
command repeats, Ctrl-C quits with exit 0 after publishing a stop. About 10 s of wall time; DDS traffic on
the test's own ROS_DOMAIN_ID (run under the DDS lock like the other system tests)."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import time

import pytest
from installed import BIPED, requires_install

pytestmark = requires_install(BIPED)


def _read_until(fd: int, text: str, timeout: float) -> str:
    out = ""
    end = time.monotonic() + timeout
    while text not in out and time.monotonic() < end:
        if select.select([fd], [], [], 0.2)[0]:
            out += os.read(fd, 4096).decode(errors="replace")
    return out


def test_key_press_reaches_cmd_vel(ros_domain: str) -> None:
    import rclpy
    from geometry_msgs.msg import Twist
    from std_msgs.msg import String

    master, slave = pty.openpty()
    proc = subprocess.Popen([str(BIPED), "teleop"], stdin=slave, stdout=slave, stderr=slave,
                            start_new_session=True)
    os.close(slave)
    rclpy.init()
    node = rclpy.create_node("teleop_test")
    twists: list[tuple[float, float, float]] = []
    gaits: list[str] = []
    node.create_subscription(
        Twist, "/cmd_vel", lambda m: twists.append((m.linear.x, m.linear.y, m.angular.z)), 10)
    node.create_subscription(String, "/gait_cmd", lambda m: gaits.append(m.data), 10)
    try:
        banner = _read_until(master, "Ctrl-C  quit", 60.0)
        assert "mpc_node limit +-2.5 m/s" in banner, banner  # config/mpc_node.yaml's max_vx
        end = time.monotonic() + 30.0
        while node.count_publishers("/cmd_vel") == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        time.sleep(1.0)  # discovery both ways before the first key
        os.write(master, b"w")
        os.write(master, b"2")
        end = time.monotonic() + 10.0
        while (len(twists) < 5 or not gaits) and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert twists[:1] == [pytest.approx((0.1, 0.0, 0.0))], twists
        assert len(twists) >= 5 and all(t == twists[0] for t in twists)  # repeated every 0.1 s
        assert gaits == ["walk"]
        os.write(master, b"\x03")
        code = proc.wait(timeout=20)
        assert code == 0, _read_until(master, "never", 1.0)
        end = time.monotonic() + 3.0
        while twists[-1] != (0.0, 0.0, 0.0) and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        assert twists[-1] == (0.0, 0.0, 0.0)  # the stop on exit
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
        node.destroy_node()
        rclpy.try_shutdown()
