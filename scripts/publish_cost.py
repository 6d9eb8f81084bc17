"""What one rclpy publish of a small message (a serialized sensor_msgs/Imu, as bytes) costs the publishing
thread (CPU time) with 0, 1 and 2 reader processes, and the first publish after a sleep against the next
ones. Reliable QoS, depth 10, Fast DDS defaults (shared memory between local processes).

    source scripts/env.sh && python scripts/publish_cost.py     # about 30 s
"""

from __future__ import annotations

import subprocess
import sys
import time

READER = """
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
rclpy.init()
node = rclpy.create_node(sys.argv[1])
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
subs = [node.create_subscription(Imu, t, lambda m: None, qos, raw=True) for t in sys.argv[2:]]
t0 = time.monotonic()
try:
    while time.monotonic() - t0 < 40:
        rclpy.spin_once(node, timeout_sec=0.1)
except (KeyboardInterrupt, Exception):  # terminated by the benchmark
    pass
"""


def main() -> None:
    import numpy as np
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    # /cost_1: one reader process; /cost_2: two; /cost_0: none
    readers = [subprocess.Popen([sys.executable, "-c", READER, "cost_reader_a", "/cost_1", "/cost_2"]),
               subprocess.Popen([sys.executable, "-c", READER, "cost_reader_b", "/cost_2"])]
    try:
        rclpy.init()
        node = rclpy.create_node("cost_publisher")
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pubs = {k: node.create_publisher(Imu, f"/cost_{k}", qos) for k in (0, 1, 2)}
        deadline = time.monotonic() + 20
        while (pubs[1].get_subscription_count() < 1 or pubs[2].get_subscription_count() < 2) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        raw = serialize_message(Imu())
        for k in (0, 1, 2):
            first, rest = [], []
            for _ in range(3000):
                time.sleep(0.0005)
                t0 = time.thread_time_ns()
                pubs[k].publish(raw)
                t1 = time.thread_time_ns()
                pubs[k].publish(raw)
                t2 = time.thread_time_ns()
                first.append(t1 - t0)
                rest.append(t2 - t1)
            a, b = np.median(first) / 1e3, np.median(rest) / 1e3
            print(f"{k} reader process(es): first publish after a sleep p50 {a:5.1f} us, the next one p50 "
                  f"{b:5.1f} us", flush=True)
        node.destroy_node()
        rclpy.shutdown()
    finally:
        for r in readers:
            r.terminate()
            r.wait(timeout=10)


if __name__ == "__main__":
    main()
