"""The sim's per-tick messages as CDR bytes, laid out once and rewritten in place each tick
(biped_core.cdr_write: why and how). No rclpy here: sim_node publishes the bytes (`Publisher.publish(bytes)`
sends them as the serialized message of the publisher's type); tests/test_state_cdr.py checks each against
`rclpy.serialization` of the same message built field by field.

Each encoder's `encode(...)` returns the message's bytes. Quaternions come in MuJoCo's (w, x, y, z) order
and are written in ROS's (x, y, z, w).
"""

from __future__ import annotations

import numpy as np
from biped_core.cdr_write import CdrBuffer, CdrLayout

FloatArray = np.ndarray


class ClockCdr:
    """rosgraph_msgs/Clock."""

    def __init__(self) -> None:
        layout = CdrLayout()
        self._stamp = layout.i32(0)
        layout.u32(0)
        self.msg = CdrBuffer(layout)

    def encode(self, sec: int, nanosec: int) -> bytes:
        self.msg.stamp(self._stamp, sec, nanosec)
        return self.msg.bytes()


class JointStateCdr:
    """sensor_msgs/JointState with the model's joint names: position, velocity, effort (n,) each."""

    def __init__(self, names: list[str], frame_id: str) -> None:
        n, z = len(names), np.zeros(len(names))
        layout = CdrLayout()
        self._stamp = layout.header(frame_id)
        layout.seq_string(names)
        offsets = [layout.seq_f64(z) for _ in range(3)]
        self.msg = CdrBuffer(layout)
        self._position, self._velocity, self._effort = (self.msg.f64(o, n) for o in offsets)

    def encode(self, sec: int, nanosec: int, q: FloatArray, dq: FloatArray, tau: FloatArray) -> bytes:
        """q rad, dq rad/s, tau N m: (n,) in the names' order."""
        self.msg.stamp(self._stamp, sec, nanosec)
        self._position[:] = q
        self._velocity[:] = dq
        self._effort[:] = tau
        return self.msg.bytes()


class ImuCdr:
    """sensor_msgs/Imu; the covariances stay 0 ("unknown" is -1 in [0]; the default message has zeros)."""

    def __init__(self, frame_id: str) -> None:
        layout = CdrLayout()
        self._stamp = layout.header(frame_id)
        o = layout.f64s(np.zeros(4))
        layout.f64s(np.zeros(9))
        g = layout.f64s(np.zeros(3))
        layout.f64s(np.zeros(9))
        a = layout.f64s(np.zeros(3))
        layout.f64s(np.zeros(9))
        self.msg = CdrBuffer(layout)
        self._xyzw, self._gyro, self._accel = self.msg.f64(o, 4), self.msg.f64(g, 3), self.msg.f64(a, 3)

    def encode(self, sec: int, nanosec: int, quat_wxyz: FloatArray, gyro: FloatArray,
               accel: FloatArray) -> bytes:
        """quat (4,) w x y z; gyro (3,) rad/s; accel (3,) m/s^2."""
        self.msg.stamp(self._stamp, sec, nanosec)
        self._xyzw[:3] = quat_wxyz[1:]
        self._xyzw[3] = quat_wxyz[0]
        self._gyro[:] = gyro
        self._accel[:] = accel
        return self.msg.bytes()


class OdometryCdr:
    """nav_msgs/Odometry; the covariances stay 0."""

    def __init__(self, frame_id: str, child_frame_id: str) -> None:
        layout = CdrLayout()
        self._stamp = layout.header(frame_id)
        layout.string(child_frame_id)
        pose = layout.f64s(np.zeros(7))  # position x y z, orientation x y z w
        layout.f64s(np.zeros(36))
        twist = layout.f64s(np.zeros(6))  # linear x y z, angular x y z
        layout.f64s(np.zeros(36))
        self.msg = CdrBuffer(layout)
        self._pose, self._twist = self.msg.f64(pose, 7), self.msg.f64(twist, 6)

    def encode(self, sec: int, nanosec: int, pos: FloatArray, quat_wxyz: FloatArray, linvel: FloatArray,
               angvel: FloatArray) -> bytes:
        """pos (3,) m; quat (4,) w x y z; linvel, angvel (3,) m/s, rad/s (in child_frame_id)."""
        self.msg.stamp(self._stamp, sec, nanosec)
        p = self._pose
        p[:3] = pos
        p[3:6] = quat_wxyz[1:]
        p[6] = quat_wxyz[0]
        self._twist[:3] = linvel
        self._twist[3:] = angvel
        return self.msg.bytes()


class FootContactsCdr:
    """biped_msgs/FootContacts (frame_id empty, like the message built field by field)."""

    def __init__(self, contact_threshold: float) -> None:
        layout = CdrLayout()
        self._stamp = layout.header("")
        tick = layout.u64(0)
        contact = layout.bools([False, False])
        force = layout.f64s(np.zeros(6))
        layout.f64s([contact_threshold])
        self.msg = CdrBuffer(layout)
        self._tick, self._contact, self._force = self.msg.u64(tick), self.msg.u8(contact, 2), \
            self.msg.f64(force, 6)

    def encode(self, sec: int, nanosec: int, tick: int, forces: FloatArray, in_contact: FloatArray) -> bytes:
        """forces (2, 3) N world [left, right]; in_contact (2,) bool."""
        self.msg.stamp(self._stamp, sec, nanosec)
        self._tick[0] = tick
        self._contact[:] = in_contact
        self._force[:] = forces.ravel()
        return self.msg.bytes()


class FootSwitchesCdr:
    """biped_msgs/FootSwitches."""

    def __init__(self, frame_id: str, threshold: float) -> None:
        layout = CdrLayout()
        self._stamp = layout.header(frame_id)
        pressed = layout.bools([False, False])
        layout.f64s([threshold])
        self.msg = CdrBuffer(layout)
        self._pressed = self.msg.u8(pressed, 2)

    def encode(self, sec: int, nanosec: int, pressed: FloatArray) -> bytes:
        """pressed (2,) bool [left, right]."""
        self.msg.stamp(self._stamp, sec, nanosec)
        self._pressed[:] = pressed
        return self.msg.bytes()
