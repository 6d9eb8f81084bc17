"""recorder_node: records topics of a running graph to a segmented MCAP rosbag2 (see bagio).

Thin shell: parameters -> raw (serialized CDR) subscriptions -> ``bagio.StampedRecorder``. Timestamps are
simulated time: the message's header stamp where it has one, otherwise the latest /clock.

Parameters: biped_bringup.bagio.RecorderConfig (docs/PARAMETERS.md). A topic is 'name' (its type from the
graph table bagio.GRAPH_TOPICS, or discovered on the graph) or 'name:pkg/msg/Type'; segment_wall_seconds also
rolls the segment on wall time, so a SIGKILL loses at most that much wall time of recording even when the sim
runs slower than real time.

SIGINT / SIGTERM: the recorder first drains what is still queued (it keeps taking messages until none came
for DRAIN_QUIET_S, at most DRAIN_MAX_S: a recorder behind the graph at the end of a run would otherwise lose
its last ticks), then closes the bag properly (last segment footer + metadata.yaml). SIGKILL: the closed
segments stay listed in metadata.yaml and readable; the open one (at most segment_seconds of sim time or
segment_wall_seconds of wall time) is lost.

Odd input never stops the recording: a message whose header stamp cannot be a log time (negative, beyond
60 s past /clock, unparsable) is stored at the latest /clock and counted (bagio.StampedRecorder); a callback
that raises anyway is counted (custom_data recorder.refused) and logged, and the recorder carries on.
"""

from __future__ import annotations

import importlib
import json
import signal
import time

import rclpy
from biped_ros.params import declare_config
from biped_ros.refusals import RefusalCounter
from biped_ros.spin import spin
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from biped_bringup.bagio import (
    GRAPH_TOPICS,
    TRANSIENT_LOCAL_TOPICS,
    RecorderConfig,
    SegmentedBagWriter,
    StampedRecorder,
    normalize_type,
)


def _msg_class(msgtype: str):
    pkg, _, name = normalize_type(msgtype).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder_node")
        p = declare_config(self, RecorderConfig)  # biped_bringup.bagio; checked there
        custom = json.loads(p.custom_data) if p.custom_data else {}
        if not isinstance(custom, dict):
            raise ValueError("recorder_node: custom_data must be a JSON object")
        path = p.bag_path or time.strftime("bag_%Y%m%d_%H%M%S")
        self.writer = SegmentedBagWriter(path, segment_seconds=p.segment_seconds,
                                         custom_data={str(k): str(v) for k, v in custom.items()}).open()
        self.rec = StampedRecorder(self.writer)
        self.refusals = RefusalCounter(self.get_logger())  # callbacks that raised: counted, never fatal
        self.qos = QoSProfile(depth=p.depth, reliability=ReliabilityPolicy.RELIABLE if p.reliable
                              else ReliabilityPolicy.BEST_EFFORT)
        self.wanted: dict[str, str | None] = {}
        for entry in p.topics:
            name, _, typ = entry.partition(":")
            self.wanted[name] = typ or GRAPH_TOPICS.get(name)
        self.subs: dict[str, object] = {}
        self.last_msg_wall = 0.0  # time.monotonic() of the last message taken
        self.wall_first: float | None = None
        self.wall_last = 0.0
        self.sim_first_ns = 0
        if "/clock" not in self.wanted:  # the fallback time base even when /clock itself is not recorded
            self.subs["/clock#time"] = self.create_subscription(
                _msg_class(GRAPH_TOPICS["/clock"]), "/clock", self.refusals.guard("/clock", self._on_clock),
                self.qos, raw=True)
        self._subscribe_known()
        self.create_timer(0.5, self._subscribe_known)  # topics whose type is discovered later
        self.create_timer(p.segment_wall_seconds, self._roll)
        self.get_logger().info(f"recording {sorted(self.wanted)} to {self.writer.path}")

    def _on_clock(self, data: bytes) -> None:
        self.rec.on_clock(data)
        now = time.monotonic()
        if self.wall_first is None:
            self.wall_first, self.sim_first_ns = now, self.rec.latest_clock_ns
        self.wall_last = now

    def _subscribe_known(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        for name, typ in self.wanted.items():
            if name in self.subs:
                continue
            typ = typ or (graph.get(name) or [None])[0]
            if typ is None:
                continue
            try:
                cls = _msg_class(typ)
                self.rec.add_topic(name, typ)
            except (ImportError, AttributeError, ValueError, RuntimeError) as e:
                self.get_logger().warning(f"{name}: cannot record type {typ}: {e}")
                self.subs[name] = None
                continue

            def cb(data: bytes, name: str = name) -> None:
                if name == "/clock":
                    self._on_clock(data)
                self.rec.on_message(name, data)
                self.last_msg_wall = time.monotonic()

            qos = self.qos
            if name in TRANSIENT_LOCAL_TOPICS:
                qos = QoSProfile(depth=self.qos.depth, reliability=self.qos.reliability,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.subs[name] = self.create_subscription(cls, name, self.refusals.guard(name, cb), qos,
                                                       raw=True)

    def _stamp_custom_data(self) -> None:
        if self.wall_first is not None:
            self.writer.set_custom_data("recorder.wall_time_s", f"{self.wall_last - self.wall_first:.6f}")
            sim = (self.rec.latest_clock_ns - self.sim_first_ns) * 1e-9
            self.writer.set_custom_data("recorder.sim_time_s", f"{sim:.6f}")
        self.writer.set_custom_data("recorder.counts", json.dumps(self.rec.counts))
        # messages logged at /clock time (odd or unparsable header stamps) and callbacks that raised
        self.writer.set_custom_data("recorder.odd_stamps", json.dumps(self.rec.odd_stamps))
        self.writer.set_custom_data("recorder.unparsable", json.dumps(self.rec.unparsable))
        self.writer.set_custom_data("recorder.refused", json.dumps(
            {f"{t} {c}": n for (t, c), n in self.refusals.counts.items()}))

    def _roll(self) -> None:
        self._stamp_custom_data()
        self.writer.roll()

    def close(self) -> None:
        self._stamp_custom_data()
        self.writer.close()
        self.get_logger().info(f"closed {self.writer.path}: {self.rec.counts}")


DRAIN_QUIET_S = 0.5  # s wall without a message: the queues are empty
DRAIN_MAX_S = 4.0  # s wall, longest drain (below the launcher's 5 s grace before SIGTERM)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    node = None
    try:
        node = RecorderNode()
        # the lean loop: every queued message of every topic per wait, not one callback per executor spin
        spin(node, 0.1, until=lambda: bool(stop))
        t0 = time.monotonic()  # drain: take what is still queued before closing
        node.last_msg_wall = max(node.last_msg_wall, t0)
        spin(node, 0.05, until=lambda: (time.monotonic() - node.last_msg_wall >= DRAIN_QUIET_S
                                        or time.monotonic() - t0 >= DRAIN_MAX_S))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
