"""The live 3-D view's geometry: the simulated scene as primitives and poses. Pure core: no rclpy, no message
packages, no Foxglove (biped_bringup.foxglove_view turns these into Foxglove messages).

The scene is the model the simulator runs: ``biped_sim.robot_model.load_model(terrain)`` (the MJCF plus one
box per stair, terrain.py), so what is drawn is what is simulated. Every geom of the world body (floor,
stairs) and every visual geom (group 2) of the robot's bodies becomes primitives in its body's frame:

    box -> one cube (full extents 2 size); sphere/ellipsoid -> one sphere; cylinder -> one cylinder along
    its z; capsule -> a cylinder plus a sphere at each end; plane -> a thin cube (a size of 0 = 20 m);
    meshes and other types are not drawn.

Poses: ``set_state(pos, quat, q)`` writes qpos (free joint from the ground truth, joints in model order from
/joint_states) and runs ``mj_kinematics``; ``body_poses()`` then gives every drawn body's world pose, and
``site_pos(name)`` a site's (the foot points where the wrenches act). Quaternions are w, x, y, z (MuJoCo's
order) throughout; the Foxglove layer reorders them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from biped_core.arrays import FloatArray
from biped_sim.robot_model import RobotModel, load_model
from biped_sim.terrain import TerrainConfig

VISUAL_GROUP = 2  # the MJCF's visual default class
WORLD_FRAME = "odom"  # the root frame of the view (REP-105: the world-fixed frame of a legged robot)
PLANE_EXTENT = 20.0  # m, side of a plane geom whose MJCF size is 0 (infinite)
PLANE_THICKNESS = 0.002  # m, a plane is drawn as a box this thick just below z = 0 of its frame
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Shape:
    """One drawable primitive in its body's frame.

    kind: "cube" | "sphere" | "cylinder" (a cylinder's axis is its local z); pos (3,) m; quat (4,) w, x, y, z;
    size (3,) m, full extents along its local axes; rgba (4,) in [0, 1]; geom: the MuJoCo geom's name or
    "geom<id>".
    """

    kind: str
    pos: FloatArray
    quat: FloatArray
    size: FloatArray
    rgba: FloatArray
    geom: str


def _rotate(quat: FloatArray, v: FloatArray) -> FloatArray:
    """v (3,) rotated by the unit quaternion quat (4,) w, x, y, z."""
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(quat, float))
    return out


def geom_shapes(model: mujoco.MjModel, gid: int) -> list[Shape]:
    """The primitives of geom ``gid`` in its body's frame (module docstring); [] for types not drawn."""
    t = int(model.geom_type[gid])
    pos, quat = model.geom_pos[gid].copy(), model.geom_quat[gid].copy()
    size, rgba = model.geom_size[gid], model.geom_rgba[gid].copy()
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid) or f"geom{gid}"
    g = mujoco.mjtGeom
    if t == g.mjGEOM_BOX:
        return [Shape("cube", pos, quat, 2.0 * size.copy(), rgba, name)]
    if t == g.mjGEOM_SPHERE:
        return [Shape("sphere", pos, quat, np.full(3, 2.0 * size[0]), rgba, name)]
    if t == g.mjGEOM_ELLIPSOID:
        return [Shape("sphere", pos, quat, 2.0 * size.copy(), rgba, name)]
    if t in (g.mjGEOM_CYLINDER, g.mjGEOM_CAPSULE):
        r, half = float(size[0]), float(size[1])
        out = [Shape("cylinder", pos, quat, np.array([2 * r, 2 * r, 2 * half]), rgba, name)]
        if t == g.mjGEOM_CAPSULE:
            axis = _rotate(quat, np.array([0.0, 0.0, half]))
            out += [Shape("sphere", pos + s * axis, quat, np.full(3, 2 * r), rgba, name) for s in (1.0, -1.0)]
        return out
    if t == g.mjGEOM_PLANE:
        sx = 2.0 * size[0] if size[0] > 0 else PLANE_EXTENT
        sy = 2.0 * size[1] if size[1] > 0 else PLANE_EXTENT
        centre = pos + _rotate(quat, np.array([0.0, 0.0, -PLANE_THICKNESS / 2]))
        colour = rgba if model.geom_matid[gid] < 0 else np.array([0.25, 0.33, 0.42, 1.0])  # material: checker
        return [Shape("cube", centre, quat, np.array([sx, sy, PLANE_THICKNESS]), colour, name)]
    return []


def quat_x_to(v: FloatArray) -> FloatArray:
    """(4,) w, x, y, z: the rotation taking +x onto the direction of v (3,) (identity for |v| = 0; a half
    turn about z for v along -x)."""
    n = float(np.linalg.norm(v))
    if n == 0.0:
        return IDENTITY.copy()
    d = np.asarray(v, float) / n
    c = float(d[0])  # cos of the angle between +x and d
    if c < -1.0 + 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = np.array([0.0, -d[2], d[1]])  # x cross d
    q = np.array([1.0 + c, *axis])  # the half-angle quaternion, unnormalised
    return q / np.linalg.norm(q)


@dataclass(frozen=True)
class Arrow:
    """A force drawn as an arrow from ``origin`` (3,) m along ``quat`` (4,) w, x, y, z (its +x), ``length`` m
    = |force| * scale."""

    origin: FloatArray
    quat: FloatArray
    length: float


def force_arrow(origin: FloatArray, force: FloatArray, scale: float) -> Arrow:
    """The arrow of a force (3,) N at origin (3,) m, world frame, drawn ``scale`` m per N."""
    return Arrow(np.asarray(origin, float).copy(), quat_x_to(force), float(np.linalg.norm(force)) * scale)


class SceneModel:
    """The simulated scene's geometry and its poses at one state (module docstring)."""

    def __init__(self, terrain: TerrainConfig | None = None) -> None:
        self.model = load_model(terrain)
        self.data = mujoco.MjData(self.model)
        self.robot = RobotModel(self.model)
        m = self.model
        self.terrain: tuple[Shape, ...] = tuple(
            s for gid in range(m.ngeom) if m.geom_bodyid[gid] == 0 for s in geom_shapes(m, gid))
        shapes: dict[str, list[Shape]] = {}
        self._body_ids: dict[str, int] = {}
        for gid in range(m.ngeom):
            bid = int(m.geom_bodyid[gid])
            if bid == 0 or m.geom_group[gid] != VISUAL_GROUP:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, bid) or f"body{bid}"
            shapes.setdefault(name, []).extend(geom_shapes(m, gid))
            self._body_ids[name] = bid
        self.bodies: dict[str, tuple[Shape, ...]] = {b: tuple(s) for b, s in shapes.items()}
        self.robot.reset_home(self.data)
        mujoco.mj_kinematics(self.model, self.data)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names

    def set_state(self, pos: FloatArray, quat: FloatArray, q: FloatArray) -> None:
        """Trunk position (3,) m and orientation (4,) w, x, y, z in the world, joint angles q (10,) rad in
        model order: qpos, then mj_kinematics (body and site poses)."""
        d, r = self.data, self.robot
        d.qpos[r.root_pos] = pos
        d.qpos[r.root_quat] = quat
        d.qpos[r.qpos_idx] = q
        mujoco.mj_kinematics(self.model, d)

    def body_poses(self) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Drawn body -> (position (3,) m, orientation (4,) w, x, y, z) in the world, at the last state."""
        d = self.data
        return {b: (d.xpos[i].copy(), d.xquat[i].copy()) for b, i in self._body_ids.items()}

    def site_pos(self, name: str) -> FloatArray:
        """(3,) m, world position of a named site (e.g. "left_foot") at the last state."""
        pos: FloatArray = self.data.site_xpos[self.robot.site_ids[name]].copy()
        return pos


def path_length(points: FloatArray) -> float:
    """m, length of the polyline points (n, 3)."""
    p = np.asarray(points, float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def yaw_quat(yaw: float) -> FloatArray:
    """(4,) w, x, y, z of a rotation by yaw rad about z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
