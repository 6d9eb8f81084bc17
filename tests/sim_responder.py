"""Test helper process: answers each /joint_states tick of sim_node with a /joint_command, records it all.

    python tests/sim_responder.py OUT.json --mode zero|wave|bad [--timeout 30]

mode zero: zero torque; once: answers tick 0 only (the sim then steps on its lockstep timeout);
wave: tau_i = 4 sin(0.02 k + i) N m (a deterministic function of the tick);
bad: zero torque, except NaN at ticks 10-14, 9 efforts at 20-24, an unknown joint name at 30-34 and the
joint names reversed (a valid permutation, efforts reversed too) at 40-44.
Writes OUT.json when sim_node publishes its "done" event (or at the timeout): the ticks and positions of
every /joint_states message, the /sim/events, the last /diagnostics values and every sim status (stamp tick,
level, message), the stamp ticks of /tf and the frames of its first message, /tf_static's frames and the
/robot_description text (both latched: they arrive whenever the responder starts).
"""

import argparse
import json
import math
import sys
import time

import rclpy
import rclpy.executors
import rclpy.task
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from biped_msgs.msg import JointCommand


class Responder(Node):
    def __init__(self, mode: str) -> None:
        super().__init__("sim_responder")
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
        self.mode = mode
        self.pub = self.create_publisher(JointCommand, "/joint_command", qos)
        self.create_subscription(JointState, "/joint_states", self.on_state, qos)
        self.create_subscription(String, "/sim/events", self.on_event, qos)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diag, qos)
        latched = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(TFMessage, "/tf", self.on_tf, QoSProfile(depth=100))
        self.create_subscription(TFMessage, "/tf_static", self.on_tf_static, latched)
        self.create_subscription(String, "/robot_description", self.on_description, latched)
        self.diag_history: list[list] = []
        self.tf_ticks: list[int] = []
        self.tf_frames: list[list[str]] = []
        self.tf_static: list[list[str]] = []
        self.description = ""
        self.cmd = JointCommand()
        self.ticks: list[int] = []
        self.positions: list[list[float]] = []
        self.events: list[dict] = []
        self.diag: dict[str, str] = {}
        self.done = False
        self.t_first = None
        self.t_done = None
        self.finished = rclpy.task.Future()

    def on_state(self, msg: JointState) -> None:
        k = msg.header.stamp.sec * 1000 + msg.header.stamp.nanosec // 1_000_000
        if self.t_first is None:
            self.t_first = time.monotonic()
        self.ticks.append(k)
        self.positions.append(list(msg.position))
        if self.mode == "once" and k > 0:
            return
        names = list(msg.name)
        eff = [0.0] * len(names)
        if self.mode == "wave":
            eff = [4.0 * math.sin(0.02 * k + i) for i in range(len(names))]
        elif self.mode == "bad":
            if 10 <= k < 15:
                eff[0] = math.nan
            elif 20 <= k < 25:
                eff = eff[:9]
            elif 30 <= k < 35:
                names = names[:9] + ["left_elbow"]
            elif 40 <= k < 45:
                names = names[::-1]
                eff = [float(i) for i in range(len(names))]
        c = self.cmd
        c.header.stamp = msg.header.stamp
        c.tick = k
        c.name = names
        c.effort = eff
        self.pub.publish(c)

    def on_event(self, msg: String) -> None:
        ev = json.loads(msg.data)
        self.events.append(ev)
        if ev["event"] == "done":
            self.done = True
            self.t_done = time.monotonic()
            self.finished.set_result(True)

    def on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.startswith("sim_node"):
                self.diag = {kv.key: kv.value for kv in st.values}
                stamp = msg.header.stamp
                self.diag_history.append([stamp.sec * 1000 + stamp.nanosec // 1_000_000, st.level[0],
                                          st.message])

    def on_tf(self, msg: TFMessage) -> None:
        stamp = msg.transforms[0].header.stamp
        self.tf_ticks.append(stamp.sec * 1000 + stamp.nanosec // 1_000_000)
        if not self.tf_frames:
            self.tf_frames = [[t.header.frame_id, t.child_frame_id] for t in msg.transforms]

    def on_tf_static(self, msg: TFMessage) -> None:
        self.tf_static = [[t.header.frame_id, t.child_frame_id] for t in msg.transforms]

    def on_description(self, msg: String) -> None:
        self.description = msg.data


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--mode", default="zero", choices=["zero", "once", "wave", "bad"])
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    rclpy.init()
    node = Responder(a.mode)
    t0 = time.monotonic()
    try:
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin_until_future_complete(node.finished, timeout_sec=a.timeout)
        end = time.monotonic() + 0.3  # the last diagnostics may trail the done event
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        wall = (node.t_done or time.monotonic()) - (node.t_first or t0)
        with open(a.out, "w") as f:
            json.dump(
                {
                    "ticks": node.ticks,
                    "positions": node.positions,
                    "events": node.events,
                    "diagnostics": node.diag,
                    "diagnostics_history": node.diag_history,
                    "tf_ticks": node.tf_ticks,
                    "tf_frames": node.tf_frames,
                    "tf_static": node.tf_static,
                    "robot_description": node.description,
                    "done": node.done,
                    "wall_s": wall,
                },
                f,
            )
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(0 if node.done else 3)


if __name__ == "__main__":
    main()
