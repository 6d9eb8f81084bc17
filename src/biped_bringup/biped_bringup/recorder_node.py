"""recorder_node: records topics of a running graph to a segmented MCAP rosbag2 as a Jazzy
``ros2 bag record --use-sim-time -s mcap`` writes it (format in bagio's module docstring).

Thin shell: parameters -> raw (serialized CDR) subscriptions -> ``bagio.StampedRecorder``. Log time of a
message = the sim time at which it was received: the newest /clock received before it; messages received
before the first /clock are written at its time. Header stamps stay inside the messages.
Batches: the recorder sleeps `take_period` (10 ms wall) between two takes of its queues (biped_ros.spin
`pause_s`), so it wakes some 100 times per second instead of once per message (seven 1 kHz topics); each
batch is written in the order the messages were received (DDS reception timestamp, every topic of the batch
merged), so each message still gets the newest /clock received before it.
Publish time = the publisher's DDS source timestamp (wall clock), as rosbag2 writes it.

Parameters: biped_bringup.bagio.RecorderConfig (docs/PARAMETERS.md). A topic is 'name' (its type from the
graph table bagio.GRAPH_TOPICS, or discovered on the graph) or 'name:pkg/msg/Type'. Segments roll on sim
time only (segment_seconds of log time).

Offered QoS: the QoS profile of every publisher of a recorded topic (``get_publishers_info_by_topic``, one
profile per publisher, what a Jazzy recorder stores), looked up every DISCOVERY_PERIOD_S and at the topic's
first message, then kept (every channel and metadata.yaml carry the same list; a publisher that appears
later is not added, as in a Jazzy recorder, which takes them when it subscribes).
Subscriptions: reliable (parameter `reliable`) and volatile, transient
local on bagio.TRANSIENT_LOCAL_TOPICS and on a topic discovered later whose publishers all offer it (so a
replayed transient-local topic keeps its late-joiner samples).

SIGINT / SIGTERM: the recorder first drains what is still queued (it keeps taking messages until none came
for DRAIN_QUIET_S, at most DRAIN_MAX_S: a recorder behind the graph at the end of a run would otherwise lose
its last ticks), then closes the bag properly (last segment footer + metadata.yaml). SIGKILL: the closed
segments stay listed in metadata.yaml and readable; the open one (at most segment_seconds of sim time) is
lost.

Odd input never stops the recording: an odd header stamp or /clock is counted (bagio.StampedRecorder;
custom_data recorder.odd_stamps, recorder.unparsable) and recorded as received; a callback that raises
anyway is counted (custom_data recorder.refused) and logged, and the recorder carries on.
"""

from __future__ import annotations

import importlib
import json
import signal
import time
from typing import Any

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
    Qos,
    RecorderConfig,
    SegmentedBagWriter,
    StampedRecorder,
    normalize_type,
)

DISCOVERY_PERIOD_S = 0.5  # s wall between two looks at the graph (new topics, new publishers' QoS)
QOS_RETRY_S = 0.02  # s wall between two QoS look-ups of a topic whose messages come but no publisher is seen


def _msg_class(msgtype: str):
    pkg, _, name = normalize_type(msgtype).split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _qos(profile: QoSProfile) -> Qos:
    """rclpy's QoSProfile of a discovered endpoint -> bagio.Qos (the rmw names of the policies)."""
    return Qos(history=profile.history.name.lower(), depth=int(profile.depth),
               reliability=profile.reliability.name.lower(), durability=profile.durability.name.lower(),
               deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
               liveliness=profile.liveliness.name.lower(),
               liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder_node")
        p = declare_config(self, RecorderConfig)  # biped_bringup.bagio; checked there
        custom = json.loads(p.custom_data) if p.custom_data else {}
        if not isinstance(custom, dict):
            raise ValueError("recorder_node: custom_data must be a JSON object")
        path = p.bag_path or time.strftime("bag_%Y%m%d_%H%M%S")
        self.writer = SegmentedBagWriter(path, segment_seconds=p.segment_seconds,
                                         custom_data={str(k): str(v) for k, v in custom.items()},
                                         on_segment_close=self._stamp_custom_data,
                                         chunk_size=p.chunk_bytes).open()
        self.rec = StampedRecorder(self.writer)
        self.refusals = RefusalCounter(self.get_logger())  # callbacks that raised: counted, never fatal
        self.qos = QoSProfile(depth=p.depth, reliability=ReliabilityPolicy.RELIABLE if p.reliable
                              else ReliabilityPolicy.BEST_EFFORT)
        self.wanted: dict[str, str | None] = {}
        for entry in p.topics:
            name, _, typ = entry.partition(":")
            self.wanted[name] = typ or GRAPH_TOPICS.get(name)
        self.subs: dict[str, object] = {}
        self.offered: dict[str, dict[tuple[int, ...], Qos]] = {}  # topic -> publisher gid -> its QoS
        self.last_msg_wall = 0.0  # time.monotonic() of the last message taken
        self.wall_first: float | None = None
        self.wall_last = 0.0
        self.sim_first_ns = 0
        self.take_period = p.take_period
        # taken, not yet written: (reception time ns, order taken, handler, (data, info))
        self._batch: list[tuple[int, int, Any, tuple[bytes, dict[str, Any]]]] = []
        if "/clock" not in self.wanted:  # the log time even when /clock itself is not recorded
            on_clock = self.refusals.guard("/clock", lambda taken: self._on_clock(taken[0]))
            self.subs["/clock#time"] = self.create_subscription(
                _msg_class(GRAPH_TOPICS["/clock"]), "/clock", self._enqueue(on_clock), self.qos, raw=True)
        self._subscribe_known()
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        self.get_logger().info(f"recording {sorted(self.wanted)} to {self.writer.path}")

    def _enqueue(self, handler):
        """A raw subscription callback that puts (data, info) into the batch for `handler`."""
        batch = self._batch

        def cb(data: bytes, info: dict[str, Any]) -> None:
            batch.append((info.get("received_timestamp") or 0, len(batch), handler, (data, info)))

        return cb

    def write_batch(self) -> None:
        """Write the batch in reception order (module docstring); called by the spin after each take."""
        if not self._batch:
            return
        batch = sorted(self._batch, key=lambda e: (e[0], e[1]))
        self._batch.clear()
        for _, _, handler, taken in batch:
            handler(taken)

    def _on_clock(self, data: bytes) -> None:
        self.rec.on_clock(data)
        now = time.monotonic()
        if self.wall_first is None:
            self.wall_first, self.sim_first_ns = now, self.rec.latest_clock_ns
        self.wall_last = now

    def _discover(self) -> None:
        self._subscribe_known()
        for name in self.offered:
            if not self.writer.qos_fixed(name):
                self._look_up_qos(name)

    def _look_up_qos(self, name: str) -> None:
        """Add the QoS of publishers of `name` not seen before (until its first message is written)."""
        known = self.offered.setdefault(name, {})
        n = len(known)
        for info in self.get_publishers_info_by_topic(name):
            known.setdefault(tuple(info.endpoint_gid), _qos(info.qos_profile))
        if len(known) != n:
            self.writer.set_offered_qos(name, list(known.values()))

    def _subscribe_known(self) -> None:
        graph = dict(self.get_topic_names_and_types())
        # /clock first: the lean spin takes the subscriptions' queues in creation order, so each batch's
        # messages are logged at the newest /clock of the batch (never before the tick they belong to)
        for name, typ in sorted(self.wanted.items(), key=lambda kv: kv[0] != "/clock"):
            if name in self.subs:
                continue
            typ = typ or next(iter(graph.get(name) or []), None)
            if typ is None:
                continue
            try:
                cls = _msg_class(typ)
                self.rec.add_topic(name, typ)
            except (ImportError, AttributeError, ValueError, RuntimeError) as e:
                self.get_logger().warning(f"{name}: cannot record type {typ}: {e}")
                self.subs[name] = None
                continue
            self._look_up_qos(name)
            qos = self.qos
            offers = self.offered[name].values()
            if name in TRANSIENT_LOCAL_TOPICS or (offers and all(q.durability == "transient_local"
                                                                 for q in offers)):
                qos = QoSProfile(depth=self.qos.depth, reliability=self.qos.reliability,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            on_message = self.refusals.guard(name, self._message_handler(name))
            self.subs[name] = self.create_subscription(cls, name, self._enqueue(on_message), qos, raw=True)

    def _message_handler(self, name: str):
        """The callback body of topic `name`: (serialized message, rclpy message info) -> the bag."""
        rec, offered, is_clock = self.rec, self.offered, name == "/clock"
        last_look = [0.0]  # time.monotonic() of the last QoS look-up from here

        def handle(taken: tuple[bytes, dict[str, Any]]) -> None:
            data, info = taken
            now = time.monotonic()
            if is_clock:
                self._on_clock(data)
            if not offered[name] and now - last_look[0] >= QOS_RETRY_S:  # the publisher is known by now
                last_look[0] = now
                self._look_up_qos(name)
            rec.on_message(name, data, info.get("source_timestamp"))
            self.last_msg_wall = now

        return handle

    def _stamp_custom_data(self) -> None:
        if self.wall_first is not None:
            self.writer.set_custom_data("recorder.wall_time_s", f"{self.wall_last - self.wall_first:.6f}")
            sim = (self.rec.latest_clock_ns - self.sim_first_ns) * 1e-9
            self.writer.set_custom_data("recorder.sim_time_s", f"{sim:.6f}")
        self.writer.set_custom_data("recorder.counts", json.dumps(self.rec.counts))
        # odd header stamps / clocks (recorded as received), callbacks that raised, before the first /clock
        self.writer.set_custom_data("recorder.odd_stamps", json.dumps(self.rec.odd_stamps))
        self.writer.set_custom_data("recorder.unparsable", json.dumps(self.rec.unparsable))
        self.writer.set_custom_data("recorder.refused", json.dumps(
            {f"{t} {c}": n for (t, c), n in self.refusals.counts.items()}))
        self.writer.set_custom_data("recorder.before_first_clock", str(self.rec.preclock))
        self.writer.set_custom_data("recorder.clamped", str(self.writer.clamped))

    def close(self) -> None:
        self.write_batch()
        self.rec.flush()
        self.writer.close()
        self.get_logger().info(f"closed {self.writer.path}: {self.rec.counts}")


DRAIN_QUIET_S = 0.5  # s wall without a message: the queues are empty
DRAIN_MAX_S = 4.0  # s wall, longest drain (below the launcher's 5 s grace before SIGTERM)


def drain(node: RecorderNode) -> None:
    """After the stop: take and write what is still queued, until DRAIN_QUIET_S without a message (at most
    DRAIN_MAX_S of wall time); then the caller closes the bag."""
    t0 = time.monotonic()
    node.last_msg_wall = max(node.last_msg_wall, t0)
    spin(node, 0.05, until=lambda: (time.monotonic() - node.last_msg_wall >= DRAIN_QUIET_S
                                    or time.monotonic() - t0 >= DRAIN_MAX_S),
         pause_s=node.take_period, on_batch=node.write_batch)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    node = None
    try:
        node = RecorderNode()
        # the lean loop: every queued message of every topic per wait, not one callback per executor spin
        spin(node, 0.1, until=lambda: bool(stop), pause_s=node.take_period, on_batch=node.write_batch)
        drain(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
