"""The biped's MuJoCo model, with every index read from the model once, by name.

Pure core: no rclpy, no message packages. The MJCF (``models/biped.xml`` included by ``models/scene.xml``)
is the single source of truth; this module only looks names up in it.

Joint order (model order, used everywhere, see docs/DESIGN.md)::

    left_hip_yaw, left_hip_roll, left_hip_pitch, left_knee, left_ankle,
    right_hip_yaw, right_hip_roll, right_hip_pitch, right_knee, right_ankle
"""

from __future__ import annotations

import os

# Headless by default: MuJoCo picks its OpenGL backend when it is first imported, and this module is the
# first of the package to import it, so choose EGL here unless the user chose otherwise (render.py needs it).
os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from biped_core.arrays import FloatArray  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from biped_sim.terrain import TerrainConfig

MODELS_DIR: Path = Path(__file__).resolve().parent / "models"
ROBOT_XML: Path = MODELS_DIR / "biped.xml"
SCENE_XML: Path = MODELS_DIR / "scene.xml"

TRUNK_BODY: str = "trunk"
ROOT_JOINT: str = "root"
IMU_SITE: str = "imu"
FLOOR_GEOM: str = "floor"
HOME_KEY: str = "home"
FOOT_SITES: tuple[str, ...] = (
    "left_foot",
    "left_toe",
    "left_heel",
    "right_foot",
    "right_toe",
    "right_heel",
)
IMU_SENSORS: tuple[str, str, str] = ("imu_quat", "imu_gyro", "imu_acc")
SPEED_LIMIT_NUMERIC: str = "joint_speed_limit"


class ModelError(RuntimeError):
    """The MJCF does not hold what this module expects (a name is missing, a joint has the wrong type)."""


@dataclass(frozen=True)
class SensorSlice:
    """Where one sensor's values live in ``MjData.sensordata``: ``sensordata[adr:adr + dim]``."""

    adr: int
    dim: int


class RobotModel:
    """Named indices into a compiled biped model.

    Attributes (all read from the model once, in model order):
        joint_names: the 10 actuated joints, tuple of str.
        qpos_idx: (10,) int array, ``qpos[qpos_idx]`` are the joint angles (rad).
        qvel_idx: (10,) int array, ``qvel[qvel_idx]`` are the joint velocities (rad/s).
        actuator_idx: (10,) int array, ``ctrl[actuator_idx]`` are the joint torques (N m), in joint order.
        root_pos, root_quat: slices of the free joint in ``qpos``: position (3,), quaternion w, x, y, z (4,).
        root_linvel, root_angvel: slices of the free joint in ``qvel``: world linear velocity (3,),
            body angular velocity (3,).
        trunk_id, imu_site_id, site_ids: body / site ids.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        joint_names: list[str] = []
        for j in range(model.njnt):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                continue
            joint_names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
        self.joint_names: tuple[str, ...] = tuple(joint_names)
        self.n_joints: int = len(joint_names)
        self.joint_index: dict[str, int] = {n: i for i, n in enumerate(joint_names)}

        self.joint_ids = np.array([self._id(mujoco.mjtObj.mjOBJ_JOINT, n) for n in joint_names], dtype=int)
        for n, j in zip(joint_names, self.joint_ids, strict=True):
            if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ModelError(f"joint {n!r} is not a hinge joint")
        self.qpos_idx = model.jnt_qposadr[self.joint_ids].astype(int)
        self.qvel_idx = model.jnt_dofadr[self.joint_ids].astype(int)

        # Actuator for each joint, in joint order (looked up by transmission target, not by position).
        act_for_joint: dict[int, int] = {}
        for a in range(model.nu):
            if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ModelError(f"actuator {a} does not drive a joint")
            act_for_joint[int(model.actuator_trnid[a, 0])] = a
        missing = [n for n, j in zip(joint_names, self.joint_ids, strict=True) if int(j) not in act_for_joint]
        if missing:
            raise ModelError(f"joints without an actuator: {missing}")
        self.actuator_idx = np.array([act_for_joint[int(j)] for j in self.joint_ids], dtype=int)
        self.actuator_names: tuple[str, ...] = tuple(
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, int(a)) for a in self.actuator_idx
        )

        root_id = self._id(mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
        if model.jnt_type[root_id] != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError(f"joint {ROOT_JOINT!r} is not a free joint")
        qa, va = int(model.jnt_qposadr[root_id]), int(model.jnt_dofadr[root_id])
        self.root_pos = slice(qa, qa + 3)  # m, world
        self.root_quat = slice(qa + 3, qa + 7)  # w, x, y, z
        self.root_linvel = slice(va, va + 3)  # m/s, world frame
        self.root_angvel = slice(va + 3, va + 6)  # rad/s, body frame

        self.trunk_id: int = self._id(mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY)
        self.imu_site_id: int = self._id(mujoco.mjtObj.mjOBJ_SITE, IMU_SITE)
        self.site_ids: dict[str, int] = {s: self._id(mujoco.mjtObj.mjOBJ_SITE, s) for s in FOOT_SITES}
        self.home_key_id: int = self._id(mujoco.mjtObj.mjOBJ_KEY, HOME_KEY)

        self.sensors: dict[str, SensorSlice] = {}
        for s in IMU_SENSORS:
            sid = self._id(mujoco.mjtObj.mjOBJ_SENSOR, s)
            self.sensors[s] = SensorSlice(int(model.sensor_adr[sid]), int(model.sensor_dim[sid]))

    def _id(self, objtype: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, objtype, name)
        if i < 0:
            raise ModelError(f"model has no {objtype.name.removeprefix('mjOBJ_').lower()} named {name!r}")
        return int(i)

    def total_mass(self) -> float:
        """Sum of all body masses (kg)."""
        return float(np.sum(self.model.body_mass))

    def reset_home(self, data: mujoco.MjData) -> None:
        """Reset ``data`` to the ``home`` keyframe (trunk CoM at 0.5 m) and run forward kinematics."""
        mujoco.mj_resetDataKeyframe(self.model, data, self.home_key_id)
        mujoco.mj_forward(self.model, data)

    def sensor(self, data: mujoco.MjData, name: str) -> FloatArray:
        """View of one sensor's values in ``data.sensordata`` (no copy)."""
        s = self.sensors[name]
        values: FloatArray = data.sensordata[s.adr : s.adr + s.dim]
        return values


@dataclass(frozen=True)
class RobotConstants:
    """The physical constants the controller and the metrics use, read from the MJCF (never typed again).

    mass: kg, the whole robot (the MPC's single rigid body carries it all, paper Table I);
    trunk_inertia: (3,) kg m^2, the trunk's principal inertia in its body frame (the MPC's body inertia);
    torque_limit: N m, the actuators' |ctrlrange| (the same for every joint);
    speed_limit: rad/s, the custom numeric `joint_speed_limit`;
    l_toe, l_heel: m, the toe site ahead of and the heel site behind the ankle's foot point (the line foot).
    """

    mass: float
    trunk_inertia: tuple[float, float, float]
    torque_limit: float
    speed_limit: float
    l_toe: float
    l_heel: float


def robot_constants_of(model: mujoco.MjModel) -> RobotConstants:
    """RobotConstants of a compiled model; ModelError where the model does not say it unambiguously."""
    robot = RobotModel(model)
    if not np.allclose(model.body_iquat[robot.trunk_id], [1.0, 0.0, 0.0, 0.0]):
        raise ModelError("the trunk's principal axes are not its body axes: give it a diaginertia")
    ranges = model.actuator_ctrlrange[robot.actuator_idx]
    if not (np.all(model.actuator_ctrllimited[robot.actuator_idx]) and np.all(ranges[:, 1] == ranges[0, 1])
            and np.all(ranges[:, 0] == -ranges[0, 1])):
        raise ModelError("every actuator needs the same symmetric ctrlrange (the joint torque limit)")
    nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, SPEED_LIMIT_NUMERIC)
    if nid < 0:
        raise ModelError(f"model has no custom numeric {SPEED_LIMIT_NUMERIC!r} (rad/s)")
    speed = float(model.numeric_data[model.numeric_adr[nid]])
    site = model.site_pos
    toe, heel, foot = (site[robot.site_ids[f"left_{s}"]] for s in ("toe", "heel", "foot"))
    ixx, iyy, izz = (float(v) for v in model.body_inertia[robot.trunk_id])
    return RobotConstants(mass=float(model.body_subtreemass[robot.trunk_id]),
                          trunk_inertia=(ixx, iyy, izz),
                          torque_limit=float(ranges[0, 1]), speed_limit=speed,
                          l_toe=float(toe[0] - foot[0]), l_heel=float(foot[0] - heel[0]))


def robot_constants() -> RobotConstants:
    """RobotConstants of the shipped MJCF (models/biped.xml), read once."""
    global _CONSTANTS
    if _CONSTANTS is None:
        _CONSTANTS = robot_constants_of(mujoco.MjModel.from_xml_path(str(ROBOT_XML)))
    return _CONSTANTS


_CONSTANTS: RobotConstants | None = None


def load_model(terrain: TerrainConfig | None = None) -> mujoco.MjModel:
    """Compile the scene: the flat floor of ``scene.xml``, plus one box geom per terrain step when given
    (added through ``mujoco.MjSpec``, with the floor's contact parameters; see ``terrain.py``)."""
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    if terrain is not None and not terrain.is_flat:
        from biped_sim.terrain import add_terrain_to_spec

        add_terrain_to_spec(spec, terrain, FLOOR_GEOM)
    return spec.compile()


def load(terrain: TerrainConfig | None = None) -> tuple[mujoco.MjModel, mujoco.MjData, RobotModel]:
    """Compile the scene, make its data reset to ``home``, and return (model, data, named indices)."""
    model = load_model(terrain)
    data = mujoco.MjData(model)
    robot = RobotModel(model)
    robot.reset_home(data)
    return model, data, robot


TORQUE_LIMIT: float = robot_constants().torque_limit  # N m, from the MJCF's actuator ctrlrange
SPEED_LIMIT: float = robot_constants().speed_limit  # rad/s, from the MJCF's custom numeric
