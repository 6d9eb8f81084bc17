"""Leg kinematics of the biped from the single MJCF model, computed with Pinocchio.

Conventions: world frame z up; the trunk pose is given as position (3,) and a MuJoCo-order quaternion
(w, x, y, z); the trunk twist as world-frame linear (3,) and world-frame angular (3,) velocity. Joint vectors
are (10,) in model order (left_hip_yaw ... right_ankle). Leg Jacobians are (6, 5): rows [linear; angular]
[J_v; J_w] of the foot site in the world-aligned frame, columns the leg's own five joints (the trunk held
fixed): the J_i of Li & Nguyen eq. (26)-(27) (stance torques), (28) (foot velocity, here J q_dot) and (31)
(swing torques).
`swing_bias()` (dJ/dt dq of both feet, one second-order forward kinematics) and `leg_inverse_dynamics()`
(M_ll ddq + h_l, one RNEA) give the low level's feedforward the same without forming M;
`leg_dynamics()` gives a leg's joint-space mass matrix M_ll (5, 5), its Coriolis + gravity torques h_l (5,)
and the foot's velocity-product acceleration dJ/dt dq (6,) [linear; angular] (the trunk's acceleration taken
as zero), for the swing inverse-dynamics feedforward.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np
import pinocchio as pin
from biped_core.arrays import FloatArray, IntArray

LEGS: tuple[str, str] = ("left", "right")
JOINTS_PER_LEG = 5


def default_model_path() -> str:
    """Path of the robot MJCF shipped with biped_sim (the one source of truth)."""
    return str(resources.files("biped_sim") / "models" / "biped.xml")


@dataclass
class LegState:
    """Kinematic quantities of one leg at the current configuration (world frame)."""

    foot_pos: FloatArray  # (3,) m, foot site (sole point below the ankle)
    foot_vel: FloatArray  # (3,) m/s, world-frame velocity of the foot site
    foot_rot: FloatArray  # (3, 3) foot orientation
    foot_omega: FloatArray  # (3,) rad/s, foot angular velocity in the world frame
    jacobian: FloatArray  # (6, 5) [J_v; J_w] of the foot site w.r.t. the leg joints
    hip_pos: FloatArray  # (3,) m, hip-yaw joint location
    toe_pos: FloatArray  # (3,) m
    heel_pos: FloatArray  # (3,) m


class BipedKinematics:
    """Forward kinematics and foot Jacobians of both legs (Pinocchio, MJCF read directly)."""

    def __init__(self, mjcf_path: str | None = None) -> None:
        self.model = pin.buildModelFromMJCF(mjcf_path or default_model_path())
        self.data = self.model.createData()
        self.joint_names: list[str] = [self.model.names[i] for i in range(2, self.model.njoints)]
        if len(self.joint_names) != 2 * JOINTS_PER_LEG:
            raise ValueError(f"expected 10 actuated joints, model has {self.joint_names}")
        self._frame = {}
        for leg in LEGS:
            for site in ("foot", "toe", "heel"):
                name = f"{leg}_{site}"
                self._frame[name] = self._site_frame_id(name)
        self._hip_joint = {leg: self.model.getJointId(f"{leg}_hip_yaw") for leg in LEGS}
        self._foot_frame = tuple(self._frame[f"{leg}_foot"] for leg in LEGS)
        # velocity-vector columns of each leg's joints (after the 6 free-flyer columns)
        self._leg_cols: dict[str, IntArray] = {
            leg: np.array([self.model.joints[self.model.getJointId(f"{leg}_{j}")].idx_v
                           for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle")])
            for leg in LEGS
        }
        self.mass = float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))
        self._q = pin.neutral(self.model)
        self._v = np.zeros(self.model.nv)
        self._dyn_valid = False  # crba / nonLinearEffects of the current configuration computed
        self._rot = np.eye(3)  # the trunk's rotation of the last update
        # update's relative part (_relative_legs) and the inputs it is of
        self._rel_points = np.zeros((2, 4, 3))
        self._rel_vel = np.zeros((2, 3))
        self._rel_frames: tuple[tuple[FloatArray, FloatArray, FloatArray], ...] = ()
        self._relative_key: tuple[bytes, bool, bool] | None = None
        self._centroidal_data = self.model.createData()  # computeCentroidalMap's own workspace
        self._h = np.zeros(self.model.nv)
        self._zero_v = np.zeros(self.model.nv)
        self._acc = np.zeros(self.model.nv)  # leg_inverse_dynamics' acceleration vector
        self._bias: dict[str, FloatArray] | None = None  # swing_bias of the current configuration
        self._bias_pass = False  # data holds swing_bias' zero-acceleration pass (no RNEA since)
        self._lower = np.tril_indices(JOINTS_PER_LEG, -1)
        # each leg's joints are consecutive velocity columns: slices instead of fancy indexing
        self._leg_slice: dict[str, slice] = {}
        for leg in LEGS:
            c = self._leg_cols[leg]
            if not np.array_equal(c, np.arange(c[0], c[0] + JOINTS_PER_LEG)):
                raise ValueError(f"the {leg} leg's joints are not consecutive in the model: {c}")
            self._leg_slice[leg] = slice(int(c[0]), int(c[0]) + JOINTS_PER_LEG)
        # views into data.oMf / data.oMi (eigenpy maps the placements' memory; createData allocates it once),
        # read after each update: [foot translation, foot rotation, hip, toe, heel] per leg
        self._views = {leg: (self.data.oMf[self._frame[f"{leg}_foot"]].translation,
                             self.data.oMf[self._frame[f"{leg}_foot"]].rotation,
                             self.data.oMi[self._hip_joint[leg]].translation,
                             self.data.oMf[self._frame[f"{leg}_toe"]].translation,
                             self.data.oMf[self._frame[f"{leg}_heel"]].translation) for leg in LEGS}

    def _site_frame_id(self, name: str) -> int:
        for i, f in enumerate(self.model.frames):
            if f.name == name and f.type == pin.FrameType.OP_FRAME:
                return i
        raise KeyError(f"no site frame named {name!r} in the model")

    def leg_columns(self, leg: str) -> IntArray:
        """Indices (5,) of the leg's joints in the 10-joint vector."""
        return self._leg_cols[leg] - 6

    def update(self, base_pos: FloatArray, base_quat_wxyz: FloatArray, q: FloatArray,
               base_lin_vel: FloatArray | None = None, base_ang_vel: FloatArray | None = None,
               dq: FloatArray | None = None) -> dict[str, LegState]:
        """Compute both legs' kinematics at a configuration: forward kinematics, the foot Jacobian J (6, 5)
        of eq. (27) and the foot's world velocity J_full v (eq. (28), the trunk's twist included).

        base_pos (3,) m; base_quat_wxyz (4,); q (10,) rad; base_lin_vel (3,) m/s, base_ang_vel (3,) rad/s,
        world frame; dq (10,) rad/s. Returns {leg: LegState}.

        Pinocchio runs with the trunk at the origin and at rest in translation (what the Jacobians, the
        foot orientations and the feet's velocities relative to the trunk depend on); the trunk's position
        and linear velocity are then added (p_foot = p + p_rel, v_foot = v + v_rel). That relative part is
        kept for the next call: the estimator, the planner and the low level ask for the same orientation,
        joints and rates within a tick, and pay for one Pinocchio pass. Its arrays are read-only.
        """
        self._relative(base_quat_wxyz, q, base_ang_vel, dq)
        rot = self._rot
        self._v[:3] = 0.0 if base_lin_vel is None else rot.T @ base_lin_vel  # for leg_dynamics
        self._dyn_valid = False
        self._bias = None
        points = self._rel_points + np.asarray(base_pos, float)  # (2, 4, 3): foot, hip, toe, heel
        vel = self._rel_vel if base_lin_vel is None else self._rel_vel + np.asarray(base_lin_vel, float)
        return {leg: LegState(points[i, 0], vel[i], rot_i, omega_i, jac_i, points[i, 1], points[i, 2],
                              points[i, 3])
                for i, (leg, (rot_i, omega_i, jac_i)) in enumerate(zip(LEGS, self._rel_frames, strict=True))}

    def relative_feet(self, base_quat_wxyz: FloatArray, q: FloatArray, base_ang_vel: FloatArray,
                      dq: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The feet relative to the trunk, world axes: positions p_foot - p (2, 3) m [left, right] and
        velocities (2, 3) m/s with the trunk not translating; `update(0, base_quat_wxyz, q, 0, base_ang_vel,
        dq)`'s foot_pos and foot_vel (the estimator's measurements) without building the LegStates.
        Read-only arrays; the configuration becomes the one of the last update (trunk at rest in
        translation)."""
        self._relative(base_quat_wxyz, q, base_ang_vel, dq)
        self._v[:3] = 0.0
        self._dyn_valid = False
        self._bias = None
        return self._rel_points[:, 0], self._rel_vel

    def _relative(self, base_quat_wxyz: FloatArray, q: FloatArray, base_ang_vel: FloatArray | None,
                  dq: FloatArray | None) -> None:
        """_relative_legs at these inputs unless they are those of the last pass (compared as bytes)."""
        quat = np.asarray(base_quat_wxyz, float)
        q = np.asarray(q, float)
        key = (quat.tobytes() + q.tobytes()
               + (b"" if base_ang_vel is None else np.asarray(base_ang_vel, float).tobytes())
               + (b"" if dq is None else np.asarray(dq, float).tobytes()), base_ang_vel is None, dq is None)
        if key != self._relative_key:
            self._relative_legs(quat, q, base_ang_vel, dq)
            self._relative_key = key

    def _relative_legs(self, quat: FloatArray, q: FloatArray, base_ang_vel: FloatArray | None,
                       dq: FloatArray | None) -> None:
        """The legs' kinematics with the trunk at the origin, moving only by base_ang_vel (world, rad/s):
        self._rel_points (2, 4, 3) m [foot, hip, toe, heel], self._rel_vel (2, 3) m/s and self._rel_frames
        (foot rotation (3, 3), foot angular velocity (3,), Jacobian (6, 5)) per leg, all read-only; sets
        self._q, self._rot and self._v's angular and joint parts."""
        w, x, y, z = quat.tolist()  # Python floats: the same doubles, faster
        self._q[3:7] = (x, y, z, w)  # (its position part stays at the origin: pin.neutral)
        self._q[7:] = q
        rot = self._rot = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        v = self._v
        v[:3] = 0.0
        v[3:6] = 0.0 if base_ang_vel is None else rot.T @ base_ang_vel
        v[6:] = 0.0 if dq is None else dq
        model, data = self.model, self.data
        # computeJointJacobians runs the forward kinematics of the placements itself (the same products as
        # forwardKinematics, bit for bit); the foot twists are J v below, so no velocity pass is needed
        pin.computeJointJacobians(model, data, self._q)
        pin.updateFramePlacements(model, data)
        points, twists = np.empty((2, 4, 3)), np.empty((2, 6))  # twists: [linear, angular] per foot
        rots, jacs = np.empty((2, 3, 3)), np.empty((2, 6, JOINTS_PER_LEG))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i, leg in enumerate(LEGS):
            jac = pin.getFrameJacobian(model, data, self._foot_frame[i], lwa)
            np.matmul(jac, v, out=twists[i])
            foot_t, foot_r, hip_t, toe_t, heel_t = self._views[leg]
            pts = points[i]
            pts[0], pts[1], pts[2], pts[3] = foot_t, hip_t, toe_t, heel_t
            rots[i], jacs[i] = foot_r, jac[:, self._leg_slice[leg]]
        for arr in (points, twists, rots, jacs):
            arr.flags.writeable = False  # (before the views below are made: they inherit it)
        self._rel_points, self._rel_vel = points, twists[:, :3]
        self._rel_frames = ((rots[0], twists[0, 3:], jacs[0]), (rots[1], twists[1, 3:], jacs[1]))

    def centroidal_legs(self) -> tuple[FloatArray, FloatArray]:
        """At the configuration of the last `update()`, from Pinocchio's centroidal map A_G (world axes, about
        the CoM): its angular rows for the 10 leg joints, (3, 10) N m s per rad/s (h_legs = A dq), and the
        composite inertia I_c (3, 3) kg m^2 of the whole robot with its joints locked (h = I_c omega +
        h_legs, omega the trunk's world angular velocity)."""
        ag = pin.computeCentroidalMap(self.model, self._centroidal_data, self._q)
        rot = pin.Quaternion(*self._q[[6, 3, 4, 5]]).toRotationMatrix()  # (w, x, y, z) of the trunk
        return np.array(ag[3:6, 6:]), np.array(ag[3:6, 3:6]) @ rot.T

    def _dynamics(self) -> None:
        if not self._dyn_valid:
            pin.crba(self.model, self.data, self._q)  # upper triangle of data.M
            self._h[:] = pin.nonLinearEffects(self.model, self.data, self._q, self._v)
            self._bias_pass = False
            self._dyn_valid = True

    def swing_bias(self, leg: str) -> FloatArray:
        """The foot point's dJ/dt dq (6,) (m/s^2, rad/s^2; world axes) of the leg at the configuration of the
        last `update()`, the trunk's acceleration taken as zero: a_foot = J ddq_l + dJ/dt dq. One
        second-order forward kinematics pass at zero acceleration per update gives both legs' (each read
        when first asked for; the pass is run again if an RNEA has overwritten it since)."""
        if self._bias is None:
            self._bias, self._bias_pass = {}, False
        bias = self._bias.get(leg)
        if bias is None:
            model, data = self.model, self.data
            if not self._bias_pass:
                pin.forwardKinematics(model, data, self._q, self._v, self._zero_v)
                self._bias_pass = True
            acc = pin.getFrameClassicalAcceleration(model, data, self._frame[f"{leg}_foot"],
                                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            bias = self._bias[leg] = acc.vector.copy()
            bias.flags.writeable = False
        return bias

    def leg_inverse_dynamics(self, leg: str, ddq_leg: FloatArray) -> FloatArray:
        """(5,) N m, M_ll ddq_leg + h_l: the leg's joint torques for joint accelerations ddq_leg (5,) rad/s^2
        (the other joints and the trunk not accelerating) at the configuration and velocity of the last
        `update()`, by one RNEA (what `leg_dynamics`' M_ll and h_l give, without forming M)."""
        cols = self._leg_slice[leg]
        acc = self._acc
        acc[:] = 0.0
        acc[cols] = ddq_leg
        tau = pin.rnea(self.model, self.data, self._q, self._v, acc)
        self._bias_pass = False  # (the RNEA's accelerations replace the pass' in data)
        return np.array(tau[cols])

    def leg_dynamics(self, leg: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M_ll (5, 5) kg m^2, h_l (5,) N m and the foot point's dJ/dt dq (6,) (m/s^2, rad/s^2; world axes) of
        the leg at the configuration of the last `update()`, the trunk's acceleration taken as zero:
            M_ll ddq_l + h_l = tau_l,   a_foot = J ddq_l + dJ/dt dq."""
        self._dynamics()
        cols = self._leg_slice[leg]
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, self._q, self._v, self._zero_v)
        bias = pin.getFrameClassicalAcceleration(model, data, self._frame[f"{leg}_foot"],
                                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector
        # crba fills the upper triangle: mirror it (C order: a product with an F-ordered copy differs in bits)
        m_ll = np.array(data.M[cols, cols], order="C")
        m_ll[self._lower] = m_ll.T[self._lower]
        return m_ll, self._h[cols].copy(), bias.copy()
