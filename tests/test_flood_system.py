"""A flood and mismatched QoS from the network do not crash, trip or stall the graph (issue 13).

While the lockstep graph stands for 2 s, a separate rclpy process (this file's ``flood`` mode) waits for the
sim's /clock, then for 1.5 s of wall time publishes /cmd_vel (a zero Twist, so the robot's task does not
change) as fast as it can (its rate is asserted and reported), and alongside, with a QoS the graph's
subscriptions do not match, a /joint_command of 30 N m on every joint (best effort: the sim's reliable
reader never connects to it) and a /state_estimate (best effort too). Asserted: the run ends normally, no
fall, no Traceback in any node's log, every sim tick in the bag, the torques the sim applied never near
the stranger's 30 N m, and the flood reached the graph (the bag holds its /cmd_vel samples).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from installed import ROOT, requires_install

pytestmark = requires_install()
SCENARIO = ROOT / "tests/scenarios/stand_2s.yaml"
FLOOD_S = 1.5  # s wall


def flood_main(out_json: str) -> int:
    """Publish the flood and the mismatched-QoS messages once the sim runs; write what was sent."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from biped_msgs.msg import BipedState, JointCommand

    rclpy.init()
    node = rclpy.create_node("flood")
    best_effort = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                             depth=1)
    cmd = node.create_publisher(Twist, "/cmd_vel", 10)
    jc = node.create_publisher(JointCommand, "/joint_command", best_effort)
    est = node.create_publisher(BipedState, "/state_estimate", best_effort)
    clock = {"t": -1.0}
    node.create_subscription(Clock, "/clock", lambda m: clock.update(t=m.clock.sec + 1e-9 * m.clock.nanosec),
                             10)
    deadline = time.monotonic() + 120.0
    while clock["t"] < 0.2 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    strange = JointCommand()
    strange.name = [f"j{i}" for i in range(10)]
    strange.effort = [30.0] * 10
    twist, state = Twist(), BipedState()
    sent = mismatched = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < FLOOD_S:
        cmd.publish(twist)
        sent += 1
        if sent % 50 == 0:
            jc.publish(strange)
            est.publish(state)
            mismatched += 2
    wall = time.monotonic() - t0
    Path(out_json).write_text(json.dumps({"sent": sent, "rate_hz": sent / wall, "mismatched": mismatched,
                                          "clock_at_start": clock["t"]}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def test_flood_and_mismatched_qos_leave_the_graph_standing(tmp_path: Path, graph_run) -> None:
    from biped_bringup.bagio import bag_info, read_bag

    log = open(tmp_path / "flood.log", "w")
    helper = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "flood",
                               str(tmp_path / "sent.json")], stdout=log, stderr=subprocess.STDOUT)
    try:
        r = graph_run(SCENARIO, tmp_path / "r", timeout_s=300.0)
        helper.wait(timeout=60)
    finally:
        if helper.poll() is None:
            helper.kill()
    assert r.code == 0, r.output[-3000:]
    sent = json.loads((tmp_path / "sent.json").read_text())
    assert sent["sent"] >= 1000 and sent["mismatched"] >= 40, sent  # a flood, however fast this machine is
    print(f"flood: {sent['sent']} /cmd_vel at {sent['rate_hz']:.0f} Hz, {sent['mismatched']} mismatched")
    m = r.metrics
    assert m["fell"] is False and abs(m["sim_time_s"] - 2.0) < 0.01, m
    assert m["max_abs_torque_nm"] < 25.0, m  # the stranger's 30 N m never reached the joints
    for f in sorted((r.out / "logs").glob("*.log")):
        assert "Traceback" not in f.read_text(), (f.name, f.read_text()[-3000:])
    info = bag_info(r.out / "bag")
    assert not info.unclosed, info
    bag = read_bag(r.out / "bag", topics=["/clock", "/cmd_vel"])
    ticks = {c.clock.sec * 1000 + c.clock.nanosec // 1_000_000 for _, c in bag["/clock"]}
    assert ticks == set(range(2001)), sorted(set(range(2001)) - ticks)[:10]
    assert len(bag["/cmd_vel"]) >= 100, len(bag["/cmd_vel"])  # the flood reached the graph


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "flood":
        sys.exit(flood_main(sys.argv[2]))
    sys.exit(f"usage: {sys.argv[0]} flood OUT.json")
