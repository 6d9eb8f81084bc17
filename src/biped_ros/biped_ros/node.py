"""Node options, the control loop's QoS, and publishers/subscriptions without QoS-event handlers: what every
1 kHz node of the graph is built with."""

from __future__ import annotations

from typing import TypedDict

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# every topic of the lockstep loop (sensors, estimate, plan, commands): reliable, the last 10
CONTROL_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10)
# the publishers of the 1 kHz streams (sensors, ground truth, /clock, estimate, joint command): reliable like
# CONTROL_QOS, but 1 s of samples kept, so a reliable reader that falls behind for a while (the recorder
# under a 30 kHz /cmd_vel flood lost two /clock samples with depth 10: tests/test_flood_system.py) still gets
# every one; depth does not enter QoS matching
STREAM_PUBLISHER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                  depth=1000)
# realtime: what a 1 kHz stream's subscriber takes (sensors, estimate, joint command): best effort, only the
# newest sample. A consumer that falls behind then works on the newest state instead of a queue of stale
# ones; the publishers stay CONTROL_QOS (reliable), so a reliable recorder still matches and records all.
STREAM_QOS_REALTIME = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                                 depth=1)


def stream_qos(sync: str) -> QoSProfile:
    """The subscription QoS of a 1 kHz control stream: CONTROL_QOS in lockstep (every tick is answered, in
    order), STREAM_QOS_REALTIME in realtime."""
    return CONTROL_QOS if sync == "lockstep" else STREAM_QOS_REALTIME


# the stamped commands of scripted runs (/cmd_vel_stamped, /posture_cmd_stamped): reliable and transient
# local, so the samples published before mpc_node matched still reach it (depth: samples ahead of /clock)
SCRIPTED_COMMAND_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)

# The clock of every wall-time timer of the nodes (lockstep waits, timeouts, re-publishing, the diagnostics
# heartbeat): steady time, also when use_sim_time is true. A timer on the node's clock would then run on
# /clock, which stands still exactly when these timers must fire (the sim waiting for a command).
WALL_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)

# The 1 kHz nodes run without the six parameter services: they would add six entities to every executor spin.
# Parameters are still set at start-up (--ros-args -p / --params-file); they cannot be changed at run time.
class NodeOptions(TypedDict):
    """The keyword arguments of rclpy's Node that NODE_OPTIONS sets."""

    start_parameter_services: bool


NODE_OPTIONS: NodeOptions = {"start_parameter_services": False}


def fast_subscription(node, msg_type, topic: str, callback, qos, raw: bool = False):
    """A subscription without the default QoS-event handlers: each one is an extra wait-set entity that the
    rclpy executor rebuilds on every spin, which is what limits a 1 kHz Python loop. `raw`: the callback
    gets the serialized bytes."""
    return node.create_subscription(msg_type, topic, callback, qos, raw=raw,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


def fast_publisher(node, msg_type, topic: str, qos):
    """A publisher without the default QoS-event handlers (see fast_subscription)."""
    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
