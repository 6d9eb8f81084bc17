"""Plain data shared by the controller cores (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from biped_core.arrays import BoolArray, FloatArray


def quat_to_rot(q_wxyz: FloatArray) -> FloatArray:
    """(3, 3) rotation matrix of a unit quaternion (w, x, y, z)."""
    q = np.asarray(q_wxyz, float)
    # np.linalg.norm's own operations on a vector, then Python floats (the same doubles as numpy's scalars)
    w, x, y, z = (q / np.sqrt(q.dot(q))).tolist()
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rot_to_rpy(r: FloatArray) -> FloatArray:
    """(3,) roll, pitch, yaw (rad) of R = R_z(yaw) R_y(pitch) R_x(roll)."""
    pitch = -np.arcsin(np.clip(r[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(r[2, 1], r[2, 2]), pitch, np.arctan2(r[1, 0], r[0, 0])])


def yaw_of(r: FloatArray) -> float:
    """Heading (rad) of a rotation matrix's x axis."""
    return float(np.arctan2(r[1, 0], r[0, 0]))


@dataclass
class BodyEstimate:
    """State estimate of the robot (world frame): what the MPC and low-level controllers consume."""

    tick: int
    position: FloatArray  # (3,) m, trunk CoM
    quat: FloatArray  # (4,) w, x, y, z
    linear_velocity: FloatArray  # (3,) m/s, world frame
    angular_velocity: FloatArray  # (3,) rad/s, world frame
    q: FloatArray  # (10,) rad, joints in model order
    dq: FloatArray  # (10,) rad/s
    # (2,) assumed stance: bool from the estimator (trust > 0.5); the ground-truth estimate carries the trust
    foot_contact: BoolArray | FloatArray = field(default_factory=lambda: np.ones(2, bool))
    source: str = "kf"
    # (2,) bool, the feet's contact switches at this tick (a sensor, passed on by the estimator); None: the
    # robot runs without them (the shared parameter foot_switches false)
    foot_switch: BoolArray | None = None

    @property
    def rotation(self) -> FloatArray:
        return quat_to_rot(self.quat)

    def is_finite(self) -> bool:
        return bool(np.isfinite(np.concatenate((self.position, self.quat, self.linear_velocity,
                                                self.angular_velocity, self.q, self.dq))).all())


@dataclass
class Plan:
    """What the MPC node sends the low-level node every MPC tick (FootWrenches + GaitState)."""

    tick: int
    wrenches: FloatArray  # (2, 6) [F; M] world frame at each foot point, ground on robot
    mpc_contact: BoolArray  # (2,) bool, stance in the MPC's first step
    valid: bool  # False: solver failed and wrenches are the documented fallback
    gait: str
    phase: float
    swing_start: FloatArray  # (2,) s, current or next swing start of each leg
    swing_duration: FloatArray  # (2,) s (0: the gait never swings this leg)
    touchdown: FloatArray  # (2, 3) m, planned touch-down positions
    touchdown_yaw: FloatArray  # (2,) rad
    apex_height: float  # m
    horizon_contact: BoolArray = field(default_factory=lambda: np.ones((10, 2), bool))
    cycle_time: float = 0.3
    foot_yaw: FloatArray = field(default_factory=lambda: np.zeros(2))  # (2,) rad, stance feet's yaw now

    def in_swing(self, t: float) -> BoolArray:
        """(2,) bool: leg in swing at sim time t (s) according to this plan's timing."""
        # Python floats (the same doubles as numpy's): two legs are cheaper than numpy's per-call overhead
        starts, durations = self.swing_start.tolist(), self.swing_duration.tolist()
        return np.array([d > 0 and s - 1e-9 <= t < s + d - 1e-9
                         for s, d in zip(starts, durations, strict=True)])

    def swing_phase(self, t: float, swinging: BoolArray | None = None) -> FloatArray:
        """(2,) progress in [0, 1] of each leg's swing at time t (0 where not swinging); `swinging` is
        in_swing(t) when the caller has it already."""
        swinging = self.in_swing(t) if swinging is None else swinging
        # min(max()) is np.clip's operations on a scalar
        return np.array([min(max((t - s) / d, 0.0), 1.0) if sw else 0.0 for s, d, sw in
                         zip(self.swing_start.tolist(), self.swing_duration.tolist(), swinging.tolist(),
                             strict=True)])
