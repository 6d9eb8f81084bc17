"""The robot's URDF, generated from the compiled MJCF (one model: ``models/biped.xml``; never hand-written).

Pure core: no rclpy, no message packages. ``urdf_of(model)`` writes the URDF that ``/robot_description``
carries and ``biped urdf`` prints; ``KinematicTree`` holds the same joints as numbers, for the TF of the sim.

Mapping (MuJoCo -> URDF):
- every body under the world is a link, with its inertial (``body_mass``, ``body_ipos``, ``body_iquat``,
  ``body_inertia``); the root body (the one with the free joint, ``trunk``) is named ``base_link`` (REP-105);
  the free joint itself is not in the URDF: ``odom -> base_link`` comes from the ground truth on /tf;
- every hinge joint is a revolute joint: origin = the child body's ``body_pos``/``body_quat`` in its parent,
  axis ``jnt_axis``, limits ``jnt_range`` (rad), effort = the actuator's ``ctrlrange`` (N m), velocity = the
  custom numeric ``joint_speed_limit`` (rad/s), dynamics = ``dof_damping`` / ``dof_frictionloss``;
- every site is a link on a fixed joint (``imu`` and the feet's sole/toe/heel points; a site named like a
  body gets ``_site`` appended: ``left_foot_site``);
- geoms: contype/conaffinity 0 -> visual, else collision; box, sphere and cylinder as such, a capsule as a
  cylinder and two spheres (URDF has no capsule). Other geom types (mesh, ellipsoid, plane) raise ModelError:
  the biped has none, and an exporter that silently drops shapes would draw a different robot.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
from biped_core.arrays import FloatArray
from biped_core.rotations import quat_mul

from biped_sim.robot_model import ROBOT_XML, ROOT_JOINT, SPEED_LIMIT_NUMERIC, ModelError

BASE_LINK: str = "base_link"  # REP-105: the frame rigidly attached to the trunk (MJCF body "trunk")
ROBOT_NAME: str = "biped"


def quat_to_rpy(q: FloatArray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll)) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: `child`'s frame is at `xyz` (m) / `quat` (w, x, y, z) in `parent`'s frame, then turns
    by the joint angle about `axis` (unit (3,), child frame) if `qpos_adr` >= 0 (revolute), else fixed."""

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    qpos_adr: int = -1


class KinematicTree:
    """The URDF's joints as numbers (model order: bodies depth first, then the sites).

    ``revolute``: the joints that move, in MuJoCo's joint order; ``fixed``: the sites' fixed joints.
    ``transforms(qpos)`` gives each revolute joint's child pose in its parent for a MuJoCo ``qpos``.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.link_of_body: dict[int, str] = {}
        root = _root_body(model)
        for b in range(1, model.nbody):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
            self.link_of_body[b] = BASE_LINK if b == root else name
        joints: list[UrdfJoint] = []
        for b in range(1, model.nbody):
            if b == root:
                continue
            n_jnt, adr = int(model.body_jntnum[b]), int(model.body_jntadr[b])
            if n_jnt > 1:
                raise ModelError(f"body {self.link_of_body[b]!r} has {n_jnt} joints; URDF allows one")
            parent = self.link_of_body.get(int(model.body_parentid[b]))
            if parent is None:
                raise ModelError(f"body {self.link_of_body[b]!r} is not under the robot's root body")
            xyz = _tuple3(model.body_pos[b])
            quat = _tuple4(model.body_quat[b])
            if n_jnt == 0:
                link = self.link_of_body[b]
                joints.append(UrdfJoint(f"{link}_fixed", parent, link, xyz, quat))
                continue
            if model.jnt_type[adr] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ModelError(f"joint {adr} of body {self.link_of_body[b]!r} is not a hinge")
            if not np.allclose(model.jnt_pos[adr], 0.0):
                raise ModelError(f"joint {adr} is not at its body's origin (jnt_pos); URDF cannot say that")
            joints.append(UrdfJoint(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, adr), parent,
                                    self.link_of_body[b], xyz, quat, _tuple3(model.jnt_axis[adr]),
                                    int(model.jnt_qposadr[adr])))
        body_names = set(self.link_of_body.values())
        self.site_links: dict[int, str] = {}
        for s in range(model.nsite):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, s)
            link = f"{name}_site" if name in body_names else name
            self.site_links[s] = link
            parent = self.link_of_body[int(model.site_bodyid[s])]
            joints.append(UrdfJoint(f"{link}_fixed", parent, link, _tuple3(model.site_pos[s]),
                                    _tuple4(model.site_quat[s])))
        self.root_link = BASE_LINK
        self.root_body = root
        self.joints: tuple[UrdfJoint, ...] = tuple(joints)
        self.revolute = tuple(j for j in joints if j.qpos_adr >= 0)
        self.fixed = tuple(j for j in joints if j.qpos_adr < 0)
        self._origin_xyz = np.array([j.xyz for j in self.revolute])  # (n, 3)
        self._origin_quat = np.array([j.quat for j in self.revolute])  # (n, 4)
        self._axis = np.array([j.axis for j in self.revolute])  # (n, 3)
        self._adr = np.array([j.qpos_adr for j in self.revolute], dtype=int)

    def transforms(self, qpos: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Child poses of the revolute joints for MuJoCo's ``qpos`` (nq,): positions (n, 3) m and
        quaternions (n, 4) w, x, y, z, in the order of ``revolute``."""
        half = 0.5 * np.asarray(qpos, dtype=float)[self._adr]
        rot = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * self._axis], axis=1)
        return self._origin_xyz, quat_mul(self._origin_quat, rot)


def _root_body(model: mujoco.MjModel) -> int:
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
    if jid < 0 or model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_FREE:
        raise ModelError(f"model has no free joint named {ROOT_JOINT!r}")
    root = int(model.jnt_bodyid[jid])
    if int(model.body_parentid[root]) != 0:
        raise ModelError("the free joint's body is not a child of the world")
    others = [b for b in range(1, model.nbody) if int(model.body_parentid[b]) == 0 and b != root]
    if others:
        raise ModelError(f"bodies {others} are outside the robot (a URDF has one tree): compile the robot "
                         "alone")
    return root


def _tuple3(v: FloatArray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _tuple4(v: FloatArray) -> tuple[float, float, float, float]:
    return float(v[0]), float(v[1]), float(v[2]), float(v[3])


def _num(x: float) -> str:
    return repr(round(float(x), 12) + 0.0)  # +0.0: no "-0.0"


Vec = FloatArray | tuple[float, ...]


def _origin(parent: ET.Element, xyz: Vec, quat: Vec) -> None:
    rpy = quat_to_rpy(np.asarray(quat, dtype=float))
    ET.SubElement(parent, "origin", xyz=" ".join(_num(v) for v in xyz), rpy=" ".join(_num(v) for v in rpy))


def _speed_limit(model: mujoco.MjModel) -> float:
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, SPEED_LIMIT_NUMERIC)
    if nid < 0:
        raise ModelError(f"model has no custom numeric {SPEED_LIMIT_NUMERIC!r} (rad/s)")
    return float(model.numeric_data[model.numeric_adr[nid]])


def _effort_limits(model: mujoco.MjModel) -> dict[int, float]:
    """N m per joint id: the |ctrlrange| of the motor driving it (gear 1)."""
    out: dict[int, float] = {}
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT or not model.actuator_ctrllimited[a]:
            continue
        gear = abs(float(model.actuator_gear[a, 0]))
        out[int(model.actuator_trnid[a, 0])] = gear * float(np.max(np.abs(model.actuator_ctrlrange[a])))
    return out


def _geometry(parent: ET.Element, model: mujoco.MjModel, g: int, tag: str) -> None:
    """One <visual>/<collision> per primitive of geom `g` (a capsule is three) under link element `parent`."""
    gtype, size = int(model.geom_type[g]), model.geom_size[g]
    pos, quat = model.geom_pos[g], model.geom_quat[g]
    shapes: list[tuple[str, dict[str, str], FloatArray]] = []  # (URDF shape, attributes, offset in the geom)
    zero = np.zeros(3)
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        shapes.append(("box", {"size": " ".join(_num(2.0 * s) for s in size)}, zero))
    elif gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
        shapes.append(("sphere", {"radius": _num(size[0])}, zero))
    elif gtype in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
        shapes.append(("cylinder", {"radius": _num(size[0]), "length": _num(2.0 * size[1])}, zero))
        if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            for sign in (1.0, -1.0):
                shapes.append(("sphere", {"radius": _num(size[0])}, np.array([0.0, 0.0, sign * size[1]])))
    else:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}"
        raise ModelError(f"{name}: geom type {mujoco.mjtGeom(gtype).name} is not exported to URDF")
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    for shape, attrs, offset in shapes:
        el = ET.SubElement(parent, tag)
        _origin(el, pos + rot.reshape(3, 3) @ offset, quat)
        ET.SubElement(ET.SubElement(el, "geometry"), shape, attrs)
        if tag == "visual":
            rgba = " ".join(repr(round(float(c), 4)) for c in model.geom_rgba[g])
            ET.SubElement(ET.SubElement(el, "material", name=f"rgba_{rgba.replace(' ', '_')}"), "color",
                          rgba=rgba)


def urdf_of(model: mujoco.MjModel) -> str:
    """The URDF (XML text) of a compiled robot model (the robot alone: ``load_robot_model()``)."""
    tree = KinematicTree(model)
    robot = ET.Element("robot", name=ROBOT_NAME)
    robot.append(ET.Comment(" generated from the MJCF by biped_sim.urdf (biped urdf); do not edit "))
    for b, link_name in tree.link_of_body.items():
        link = ET.SubElement(robot, "link", name=link_name)
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, model.body_ipos[b], model.body_iquat[b])
        ET.SubElement(inertial, "mass", value=_num(model.body_mass[b]))
        ixx, iyy, izz = model.body_inertia[b]
        ET.SubElement(inertial, "inertia", ixx=_num(ixx), ixy="0.0", ixz="0.0", iyy=_num(iyy), iyz="0.0",
                      izz=_num(izz))
        for g in range(int(model.body_geomadr[b]), int(model.body_geomadr[b] + model.body_geomnum[b])):
            collides = bool(model.geom_contype[g] or model.geom_conaffinity[g])
            _geometry(link, model, g, "collision" if collides else "visual")
    for link_name in tree.site_links.values():
        ET.SubElement(robot, "link", name=link_name)
    effort, speed = _effort_limits(model), _speed_limit(model)
    jid_of = {j.name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in tree.revolute}
    for j in tree.joints:
        el = ET.SubElement(robot, "joint", name=j.name, type="revolute" if j.qpos_adr >= 0 else "fixed")
        _origin(el, j.xyz, j.quat)
        ET.SubElement(el, "parent", link=j.parent)
        ET.SubElement(el, "child", link=j.child)
        if j.qpos_adr < 0:
            continue
        jid = jid_of[j.name]
        ET.SubElement(el, "axis", xyz=" ".join(_num(v) for v in j.axis))
        if jid not in effort:
            raise ModelError(f"joint {j.name!r} has no torque-limited motor (URDF needs an effort limit)")
        lo, hi = model.jnt_range[jid] if model.jnt_limited[jid] else (-math.pi, math.pi)
        ET.SubElement(el, "limit", lower=_num(lo), upper=_num(hi), effort=_num(effort[jid]),
                      velocity=_num(speed))
        dof = int(model.jnt_dofadr[jid])
        ET.SubElement(el, "dynamics", damping=_num(model.dof_damping[dof]),
                      friction=_num(model.dof_frictionloss[dof]))
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def load_robot_model() -> mujoco.MjModel:
    """The robot alone (``models/biped.xml``, no floor or terrain), compiled."""
    return mujoco.MjModel.from_xml_path(str(ROBOT_XML))


def robot_urdf() -> str:
    """The URDF of the shipped robot (what ``/robot_description`` carries)."""
    return urdf_of(load_robot_model())
