"""Quaternion arithmetic shared by the simulator's frames (biped_sim.urdf) and the controller's delay
prediction (biped_mpc.delay). Quaternions are (w, x, y, z), numpy only."""

from __future__ import annotations

import numpy as np

from biped_core.arrays import FloatArray


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product a * b of quaternions (w, x, y, z), shape (4,) or (..., 4)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    out: FloatArray = np.stack([aw * bw - ax * bx - ay * by - az * bz,
                                aw * bx + ax * bw + ay * bz - az * by,
                                aw * by - ax * bz + ay * bw + az * bx,
                                aw * bz + ax * by - ay * bx + az * bw], axis=-1)
    return out
