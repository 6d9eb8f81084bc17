"""foxglove_node: the running graph on a Foxglove WebSocket (live 3-D view and plots). Thin shell around
biped_bringup.foxglove_view (channels, messages) and foxglove_scene (geometry).

Serves ws://<host>:<port> (default 127.0.0.1:8765) with foxglove-sdk. Channels: the scene (/viz/...,
foxglove_view's docstring) and the ROS topics of its ``forward_topics`` parameter forwarded unchanged
(CDR, ros2msg schema). The terrain comes from ``terrain_file`` (the same YAML as sim_node's; `biped run
--foxglove` passes it), the robot from the MJCF: the same model the simulator steps.

Cost: the ROS subscriptions exist only while a Foxglove client subscribes to a channel that needs them
(checked every 0.1 s wall): with no client the node holds no subscription, so the graph sends it nothing.
They are raw (bytes, no deserialisation per message) and best effort (a slow viewer never holds up a
publisher). A scene frame is built at most ``scene_rate`` times per second of wall time, from the newest
/ground_truth/odom and /joint_states (and the newest wrenches, gait state and predicted CoM path).
"""

from __future__ import annotations

import importlib
import sys
import time
from typing import Any

import foxglove
import numpy as np
import rclpy
from biped_ros.node import NODE_OPTIONS, fast_subscription
from biped_ros.params import declare_config
from biped_ros.spin import spin_node
from biped_sim.terrain import load_terrain
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from biped_bringup.bagio import cdr_stamp_ns, make_typestore, starts_with_stamp
from biped_bringup.foxglove_scene import SceneModel
from biped_bringup.foxglove_view import (
    SCENE_TOPICS,
    FoxgloveNodeConfig,
    Frame,
    LiveView,
    RawForward,
    forward_types,
)

WATCH_PERIOD = 0.1  # s wall, how often subscriptions follow the clients' subscriptions
VIEW_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=1)


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _xyz(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


class FoxgloveNode(Node):
    def __init__(self) -> None:
        super().__init__("foxglove_node", start_parameter_services=NODE_OPTIONS["start_parameter_services"])
        p = declare_config(self, FoxgloveNodeConfig)
        self.scene = SceneModel(load_terrain(p.terrain_file))
        self.view = LiveView(self.scene, force_scale=p.force_scale)
        store = make_typestore()
        self.types = {**SCENE_TOPICS, **forward_types(p.forward_topics)}
        self.forwards = {t: RawForward(t, typ, store.generate_msgdef(typ, ros_version=2)[0])
                         for t, typ in forward_types(p.forward_topics).items()}
        self.stamped = {t: starts_with_stamp(store, typ) for t, typ in self.types.items()}
        self.latest: dict[str, bytes] = {}
        self.subs: dict[str, Any] = {}
        self.names = list(self.scene.joint_names)
        self.server = foxglove.start_server(name="biped", host=p.host, port=p.port)
        self.create_timer(WATCH_PERIOD, self.on_watch)
        self.create_timer(1.0 / p.scene_rate, self.on_frame)
        self.get_logger().info(f"Foxglove WebSocket on ws://{p.host}:{self.server.port}: open it in the "
                               "Foxglove app (Open connection); layout: "
                               "src/biped_bringup/config/foxglove_layout.json")

    def on_watch(self) -> None:
        """Subscribe to exactly the topics a client's subscriptions need."""
        scene = self.view.active()
        for topic in self.types:
            fwd = self.forwards.get(topic)
            need = (scene and topic in SCENE_TOPICS) or (fwd is not None and fwd.wanted())
            if need and topic not in self.subs:
                self.subs[topic] = fast_subscription(self, _msg_class(self.types[topic]), topic,
                                                     self._callback(topic, fwd), VIEW_QOS, raw=True)
            elif not need and topic in self.subs:
                self.destroy_subscription(self.subs.pop(topic))
                self.latest.pop(topic, None)

    def _callback(self, topic: str, fwd: RawForward | None) -> Any:
        stamped = self.stamped[topic]

        def on_raw(data: bytes) -> None:
            self.latest[topic] = data
            if fwd is not None and fwd.wanted():
                stamp = cdr_stamp_ns(data) if stamped else None
                fwd.log(data, stamp if stamp is not None else time.time_ns())
        return on_raw

    def _msg(self, topic: str) -> Any:
        data = self.latest.get(topic)
        return None if data is None else deserialize_message(data, _msg_class(self.types[topic]))

    def on_frame(self) -> None:
        if not self.view.active():
            return
        odom, js = self._msg("/ground_truth/odom"), self._msg("/joint_states")
        if odom is None or js is None:
            return
        index = {n: i for i, n in enumerate(js.name)}
        if any(n not in index for n in self.names) or len(js.position) != len(js.name):
            return
        q = np.array([js.position[index[n]] for n in self.names])
        o = odom.pose.pose.orientation
        st = odom.header.stamp
        frame = Frame(stamp_ns=st.sec * 1_000_000_000 + st.nanosec, quat=np.array([o.w, o.x, o.y, o.z]),
                      pos=np.array(_xyz(odom.pose.pose.position)), q=q)
        fc, fw = self._msg("/ground_truth/foot_contact"), self._msg("/foot_wrenches")
        if fc is not None:
            frame.measured = np.array([_xyz(f) for f in fc.force])
        if fw is not None:
            frame.commanded = np.array([_xyz(f.force) for f in fw.feet])
        gs = self._msg("/gait_state")
        if gs is not None:
            frame.touchdown = np.array([_xyz(p) for p in gs.touchdown])
            frame.swinging = ~np.array(gs.contact, dtype=bool)
        path = self._msg("/mpc/predicted_com")
        if path is not None:
            frame.com_path = np.array([_xyz(ps.pose.position) for ps in path.poses]).reshape(-1, 3)
        self.view.publish(frame, time.monotonic())

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main() -> None:
    rclpy.init()
    try:
        node = FoxgloveNode()
    except (ValueError, OSError, RuntimeError) as e:
        print(f"foxglove_node: cannot start: {e}", file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    spin_node(node)


if __name__ == "__main__":
    main()
