"""The live 3-D view's Foxglove side: channels of a foxglove-sdk WebSocket server and the messages on them,
built from biped_bringup.foxglove_scene's geometry. No rclpy, no message packages (foxglove_node is the ROS
shell that feeds it).

Channels (Foxglove schemas, protobuf on the wire; every pose in frame ``odom`` or a body frame):
  /viz/transforms  foxglove.FrameTransforms: odom -> every drawn body (MuJoCo body names: trunk, left_hip...)
  /viz/robot       foxglove.SceneUpdate: one entity per body, its visual geoms in the body frame
                   (frame_locked: it follows /viz/transforms)
  /viz/terrain     foxglove.SceneUpdate: the floor and the stairs, frame odom
  /viz/wrenches    foxglove.SceneUpdate: per foot, the measured contact force (green) and the MPC's
                   commanded ground reaction force (orange) as arrows from the foot point
  /viz/footholds   foxglove.SceneUpdate: the planned touch-down point of each foot (disc; bright: swinging)
  /viz/com_path    foxglove.SceneUpdate: the MPC's predicted CoM positions over its horizon (line + dots)
plus ROS topics forwarded unchanged (CDR bytes with their ros2msg schema, :class:`RawForward`).

Cost: nothing is built or encoded unless a client has subscribed to the channel (``has_sinks``); the static
scenes (robot shapes, terrain) are re-sent every ``static_period`` s wall so a client that joins late gets
them.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import BoolArray, FloatArray
from biped_core.config import param
from biped_sim.node_config import terrain_file_param
from foxglove import Channel, Context, Schema
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from biped_bringup.foxglove_scene import WORLD_FRAME, Arrow, SceneModel, Shape, force_arrow

FORCE_SCALE = 0.002  # m of arrow per N (the robot's weight, ~120 N, is a 0.24 m arrow)
MEASURED_RGBA = (0.2, 0.8, 0.3, 1.0)
COMMANDED_RGBA = (1.0, 0.55, 0.1, 0.9)
PATH_RGBA = (0.9, 0.2, 0.8, 1.0)
FOOTHOLD_RGBA = ((0.2, 0.6, 1.0, 0.9), (0.2, 0.6, 1.0, 0.35))  # swinging, in stance
LEGS = ("left", "right")
# what foxglove_node forwards unchanged by default, for plots (topic -> type; bagio.GRAPH_TOPICS names them)
FORWARD_TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/ground_truth/foot_contact": "biped_msgs/msg/FootContacts",
    "/state_estimate": "biped_msgs/msg/BipedState",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/cmd_vel_stamped": "geometry_msgs/msg/TwistStamped",
    "/foot_wrenches": "biped_msgs/msg/FootWrenches",
    "/gait_state": "biped_msgs/msg/GaitState",
    "/mpc/diagnostics": "biped_msgs/msg/MpcDiagnostics",
    "/mpc/predicted_com": "nav_msgs/msg/Path",
}
# what the scene is drawn from (subscribed while a client subscribes to any /viz channel)
SCENE_TOPICS: dict[str, str] = {t: FORWARD_TOPICS[t] for t in (
    "/ground_truth/odom", "/joint_states", "/ground_truth/foot_contact", "/foot_wrenches", "/gait_state",
    "/mpc/predicted_com")}


@dataclass(frozen=True)
class FoxgloveNodeConfig:
    """foxglove_node's parameters."""

    port: int = param(8765, "", "TCP port of the Foxglove WebSocket server (0: any free port)")
    host: str = param("127.0.0.1", "", "address the server binds to ('0.0.0.0': every interface)")
    scene_rate: float = param(30.0, "1/s wall", "scene frames per second of wall time at most")
    terrain_file: str = terrain_file_param()
    force_scale: float = param(FORCE_SCALE, "m/N", "length of a force arrow per newton")
    forward_topics: tuple[str, ...] = param(tuple(FORWARD_TOPICS), "", "ROS topics forwarded unchanged (CDR) "
                                            "for plots: 'name' (of FORWARD_TOPICS) or 'name:pkg/msg/Type'")

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"parameter 'port' = {self.port}: allowed [0, 65535]")
        if not 0.1 <= self.scene_rate <= 1000.0:
            raise ValueError(f"parameter 'scene_rate' = {self.scene_rate}: allowed [0.1, 1000] 1/s")
        if not 0.0 < self.force_scale <= 1.0:
            raise ValueError(f"parameter 'force_scale' = {self.force_scale}: allowed (0, 1] m/N")
        forward_types(self.forward_topics)


def forward_types(topics: Sequence[str]) -> dict[str, str]:
    """topic -> type of the `topics` parameter's entries; ValueError on a name without a known type."""
    out = {}
    for entry in topics:
        name, _, typ = entry.partition(":")
        typ = typ or FORWARD_TOPICS.get(name, "")
        if not name.startswith("/") or typ.count("/") != 2:
            raise ValueError(f"parameter 'forward_topics': {entry!r} is not '/name' of "
                             f"{sorted(FORWARD_TOPICS)} or '/name:pkg/msg/Type'")
        out[name] = typ
    return out


@dataclass
class Frame:
    """One state of the running graph, as arrays.

    stamp_ns: sim time of the state (ns); pos (3,) m, quat (4,) w, x, y, z: trunk pose (ground truth);
    q (10,) rad, model joint order; measured (2, 3) N or None: contact force of the terrain on each foot
    [left, right], world; commanded (2, 3) N or None: the MPC's ground reaction forces, world;
    touchdown (2, 3) m or None: planned touch-down points; swinging (2,) bool or None;
    com_path (k, 3) m or None: the MPC's predicted CoM positions.
    """

    stamp_ns: int
    pos: FloatArray
    quat: FloatArray
    q: FloatArray
    measured: FloatArray | None = None
    commanded: FloatArray | None = None
    touchdown: FloatArray | None = None
    swinging: BoolArray | None = None
    com_path: FloatArray | None = None


def _ts(stamp_ns: int) -> Timestamp:
    return Timestamp(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)


def _pose(pos: FloatArray, quat_wxyz: FloatArray) -> Pose:
    w, x, y, z = (float(v) for v in quat_wxyz)
    return Pose(position=Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                orientation=Quaternion(x=x, y=y, z=z, w=w))


def _color(rgba: Sequence[float] | FloatArray) -> Color:
    r, g, b, a = (float(v) for v in rgba)
    return Color(r=r, g=g, b=b, a=a)


def _size(s: FloatArray) -> Vector3:
    return Vector3(x=float(s[0]), y=float(s[1]), z=float(s[2]))


def shapes_entity(entity_id: str, frame_id: str, shapes: Sequence[Shape], stamp_ns: int) -> SceneEntity:
    """A SceneEntity of ``shapes`` (in ``frame_id``), frame-locked: it moves with its frame."""
    cubes, spheres, cylinders = [], [], []
    for s in shapes:
        pose, size, color = _pose(s.pos, s.quat), _size(s.size), _color(s.rgba)
        if s.kind == "cube":
            cubes.append(CubePrimitive(pose=pose, size=size, color=color))
        elif s.kind == "sphere":
            spheres.append(SpherePrimitive(pose=pose, size=size, color=color))
        else:
            cylinders.append(CylinderPrimitive(pose=pose, size=size, color=color, bottom_scale=1.0,
                                               top_scale=1.0))
    return SceneEntity(timestamp=_ts(stamp_ns), frame_id=frame_id, id=entity_id, frame_locked=True,
                       cubes=cubes, spheres=spheres, cylinders=cylinders)


def robot_scene(scene: SceneModel, stamp_ns: int = 0) -> SceneUpdate:
    """/viz/robot: one entity per drawn body, its shapes in the body frame."""
    bodies = scene.bodies.items()
    return SceneUpdate(entities=[shapes_entity(f"robot/{b}", b, s, stamp_ns) for b, s in bodies])


def terrain_scene(scene: SceneModel, stamp_ns: int = 0) -> SceneUpdate:
    """/viz/terrain: the world body's geoms (floor, stairs) in frame odom."""
    return SceneUpdate(entities=[shapes_entity("terrain", WORLD_FRAME, scene.terrain, stamp_ns)])


def body_transforms(scene: SceneModel, stamp_ns: int) -> FrameTransforms:
    """/viz/transforms: odom -> each drawn body at the scene's last state (SceneModel.set_state)."""
    ts = _ts(stamp_ns)
    out = []
    for body, (p, q) in scene.body_poses().items():
        w, x, y, z = (float(v) for v in q)
        out.append(FrameTransform(timestamp=ts, parent_frame_id=WORLD_FRAME, child_frame_id=body,
                                  translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                                  rotation=Quaternion(x=x, y=y, z=z, w=w)))
    return FrameTransforms(transforms=out)


def _arrow(a: Arrow, rgba: Sequence[float]) -> ArrowPrimitive:
    head = min(0.04, 0.4 * a.length)
    return ArrowPrimitive(pose=_pose(a.origin, a.quat), shaft_length=max(a.length - head, 0.0),
                          shaft_diameter=0.012, head_length=head, head_diameter=0.03, color=_color(rgba))


def wrench_scene(feet: FloatArray, measured: FloatArray | None, commanded: FloatArray | None,
                 stamp_ns: int, scale: float = FORCE_SCALE) -> SceneUpdate:
    """/viz/wrenches: arrows of the measured and commanded forces (2, 3) N at the foot points feet (2, 3)
    m."""
    entities = []
    kinds = (("measured", measured, MEASURED_RGBA), ("commanded", commanded, COMMANDED_RGBA))
    for kind, forces, rgba in kinds:
        arrows = [] if forces is None else [_arrow(force_arrow(feet[i], forces[i], scale), rgba)
                                            for i in range(2) if np.linalg.norm(forces[i]) > 1e-6]
        entities.append(SceneEntity(timestamp=_ts(stamp_ns), frame_id=WORLD_FRAME, id=f"wrench/{kind}",
                                    arrows=arrows))
    return SceneUpdate(entities=entities)


def foothold_scene(touchdown: FloatArray, swinging: BoolArray, stamp_ns: int) -> SceneUpdate:
    """/viz/footholds: a flat disc at each planned touch-down point (2, 3) m."""
    discs = [CylinderPrimitive(pose=_pose(touchdown[i] + np.array([0.0, 0.0, 0.002]),
                                          np.array([1.0, 0.0, 0.0, 0.0])),
                               size=Vector3(x=0.06, y=0.06, z=0.004), bottom_scale=1.0, top_scale=1.0,
                               color=_color(FOOTHOLD_RGBA[0 if swinging[i] else 1])) for i in range(2)]
    return SceneUpdate(entities=[SceneEntity(timestamp=_ts(stamp_ns), frame_id=WORLD_FRAME, id="footholds",
                                             cylinders=discs)])


def com_path_scene(points: FloatArray, stamp_ns: int) -> SceneUpdate:
    """/viz/com_path: the predicted CoM positions (k, 3) m as a line strip with a dot at each."""
    pts = [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points]
    line = LinePrimitive(pose=_pose(np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])), thickness=0.008,
                         points=pts, color=_color(PATH_RGBA))
    dot = Vector3(x=0.02, y=0.02, z=0.02)
    dots = [SpherePrimitive(pose=_pose(p, np.array([1.0, 0.0, 0.0, 0.0])), size=dot, color=_color(PATH_RGBA))
            for p in points]
    return SceneUpdate(entities=[SceneEntity(timestamp=_ts(stamp_ns), frame_id=WORLD_FRAME, id="com_path",
                                             lines=[line], spheres=dots)])


class RawForward:
    """A ROS topic forwarded to Foxglove unchanged: CDR bytes on a channel with the ros2msg schema
    (``definition``: the message definition with its dependencies, as rosbag2's MCAP files embed it)."""

    def __init__(self, topic: str, ros_type: str, definition: str, context: Context | None = None) -> None:
        self.topic, self.ros_type = topic, ros_type
        self.channel = Channel(topic, schema=Schema(name=ros_type, encoding="ros2msg",
                                                    data=definition.encode()),
                               message_encoding="cdr", context=context)

    def wanted(self) -> bool:
        return self.channel.has_sinks()

    def log(self, data: bytes, stamp_ns: int) -> None:
        self.channel.log(data, log_time=stamp_ns)


class LiveView:
    """The scene channels (module docstring). ``publish(frame, now)`` logs what a client subscribed to."""

    def __init__(self, scene: SceneModel, context: Context | None = None, static_period: float = 1.0,
                 force_scale: float = FORCE_SCALE) -> None:
        self.scene, self.static_period, self.force_scale = scene, static_period, force_scale
        self.transforms = FrameTransformsChannel("/viz/transforms", context=context)
        self.robot = SceneUpdateChannel("/viz/robot", context=context)
        self.terrain = SceneUpdateChannel("/viz/terrain", context=context)
        self.wrenches = SceneUpdateChannel("/viz/wrenches", context=context)
        self.footholds = SceneUpdateChannel("/viz/footholds", context=context)
        self.com_path = SceneUpdateChannel("/viz/com_path", context=context)
        self._channels = (self.transforms, self.robot, self.terrain, self.wrenches, self.footholds,
                          self.com_path)
        self._static_sent: dict[str, float] = {}
        self.frames = 0  # frames published (with at least one subscribed channel)

    def active(self) -> bool:
        """Has a client subscribed to any scene channel?"""
        return any(ch.has_sinks() for ch in self._channels)

    def _static(self, key: str, channel: SceneUpdateChannel, build: Callable[[], SceneUpdate],
                now: float, stamp_ns: int) -> None:
        last = self._static_sent.get(key)
        if last is None or now - last >= self.static_period:
            channel.log(build(), log_time=stamp_ns)
            self._static_sent[key] = now

    def publish(self, frame: Frame, now: float) -> bool:
        """Log ``frame`` on every subscribed channel (``now``: s wall, for the static re-sends); False, and
        nothing computed, when no client is subscribed."""
        if not self.active():
            self._static_sent.clear()  # a new client gets the static scenes at once
            return False
        scene, t = self.scene, frame.stamp_ns
        scene.set_state(frame.pos, frame.quat, frame.q)
        if self.robot.has_sinks():
            self._static("robot", self.robot, lambda: robot_scene(scene, t), now, t)
        if self.terrain.has_sinks():
            self._static("terrain", self.terrain, lambda: terrain_scene(scene, t), now, t)
        if self.transforms.has_sinks():
            self.transforms.log(body_transforms(scene, t), log_time=t)
        if self.wrenches.has_sinks() and (frame.measured is not None or frame.commanded is not None):
            feet = np.array([scene.site_pos(f"{leg}_foot") for leg in LEGS])
            self.wrenches.log(wrench_scene(feet, frame.measured, frame.commanded, t, self.force_scale),
                              log_time=t)
        if self.footholds.has_sinks() and frame.touchdown is not None and frame.swinging is not None:
            self.footholds.log(foothold_scene(frame.touchdown, frame.swinging, t), log_time=t)
        if self.com_path.has_sinks() and frame.com_path is not None and len(frame.com_path):
            self.com_path.log(com_path_scene(frame.com_path, t), log_time=t)
        self.frames += 1
        return True


def layout_json() -> str:
    """The Foxglove layout shipped as src/biped_bringup/config/foxglove_layout.json (a test keeps the file
    equal to this): a 3D panel of the /viz channels in frame odom following the trunk, beside plots of the
    trunk's forward velocity (ground truth) against the commanded one, and of the vertical foot forces."""
    import foxglove.layouts as fl

    scene = {t: fl.BaseRendererSceneUpdateTopicSettings(visible=True)
             for t in ("/viz/robot", "/viz/terrain", "/viz/wrenches", "/viz/footholds", "/viz/com_path")}
    three_d = fl.ThreeDeePanel(title="biped (live)", config=fl.ThreeDeeConfig(
        follow_tf="trunk", fixed_frame=WORLD_FRAME, follow_mode="follow-position",
        camera_state=fl.ThreeDeeCameraState(distance=2.2, perspective=True, phi=65.0, theta_offset=35.0,
                                             target=(0.0, 0.0, 0.3), fovy=45.0, near=0.01, far=100.0),
        topics=dict(scene)))

    def series(path: str, label: str) -> fl.PlotSeries:
        return fl.PlotSeries(value=path, label=label, timestamp_method="headerStamp")

    vx = fl.PlotPanel(title="forward velocity (m/s)", config=fl.PlotConfig(x_axis_val="timestamp", paths=[
        series("/ground_truth/odom.twist.twist.linear.x", "vx (ground truth)"),
        series("/state_estimate.linear_velocity.x", "vx (estimate)"),
        series("/cmd_vel_stamped.twist.linear.x", "vx commanded")]))
    forces = fl.PlotPanel(title="vertical foot forces (N)", config=fl.PlotConfig(x_axis_val="timestamp",
                                                                                 paths=[
        series("/ground_truth/foot_contact.force[0].z", "left measured"),
        series("/ground_truth/foot_contact.force[1].z", "right measured"),
        series("/foot_wrenches.feet[0].force.z", "left commanded"),
        series("/foot_wrenches.feet[1].force.z", "right commanded")]))
    layout = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=three_d),
        fl.SplitItem(proportion=1, content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(content=vx), fl.SplitItem(content=forces)]))]))
    return json.dumps(json.loads(layout.to_json()), indent=2, sort_keys=True) + "\n"
