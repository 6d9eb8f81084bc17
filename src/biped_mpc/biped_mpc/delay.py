"""Solve-delay compensation (realtime runs): plan from the state the robot will be in when the plan arrives.

In realtime the simulator does not wait for the MPC: a plan computed from the estimate of tick k reaches the
low level some d s of sim time later (the MPC update itself, plus the transport), and its first step's
wrenches are applied from then on. The MPC node therefore plans at t + d from the estimate predicted over d
(`predict_estimate`), with d the expected delay measured over the last updates (`DelayEstimate`). In lockstep
the sim waits for the plan, d is 0 and nothing here runs (runs stay deterministic).

Prediction over d (a few ms, far below the 30 ms MPC step): the trunk is the single rigid body of the MPC
(Section III, eq. (3)) under the wrenches now applied: p'' = sum f / m + g, so p += v d + a d^2 / 2 and
v += a d; the orientation turns by omega d (omega, world frame, held: the moments' effect on omega over a few
ms is left out); the joints move on at their rate (q += dq d), so the stance feet computed from the predicted
trunk and joints stay about where they are.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from biped_core.arrays import BoolArray, FloatArray
from biped_core.rotations import quat_mul

from biped_mpc.state import BodyEstimate

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2, world frame


def predict_estimate(est: BodyEstimate, delay: float, wrenches: FloatArray | None, contact: BoolArray,
                     mass: float) -> BodyEstimate:
    """`est` moved on by `delay` s (module docstring): wrenches (2, 6) [F; M] world frame of the plan now
    applied (None: no plan yet, gravity alone), contact (2,) bool the feet that push, mass kg. Returns a new
    BodyEstimate with the same tick (the caller plans at t + delay)."""
    if delay <= 0.0:
        return est
    force = np.zeros(3) if wrenches is None else wrenches[np.asarray(contact, bool), :3].sum(axis=0)
    acc = force / mass + GRAVITY
    v = est.linear_velocity
    w = est.angular_velocity
    angle = float(np.linalg.norm(w)) * delay
    if angle > 0.0:
        axis = w / np.linalg.norm(w)
        turn = np.array([np.cos(angle / 2), *(np.sin(angle / 2) * axis)])
        quat = quat_mul(turn, est.quat)  # world-frame rotation first: q' = exp(omega d / 2) q
        quat = quat / np.linalg.norm(quat)
    else:
        quat = est.quat.copy()
    return replace(est, position=est.position + v * delay + 0.5 * acc * delay ** 2,
                   linear_velocity=v + acc * delay, quat=quat, q=est.q + est.dq * delay)


@dataclass
class DelayEstimate:
    """The expected delay d (s of sim time) from an estimate to its plan taking effect: an exponential mean
    of the measured ones (`weight` of the newest), plus `transport` s (estimate -> MPC and plan -> low
    level), clipped to [0, `max_delay`]."""

    weight: float = 0.2
    transport: float = 0.001
    max_delay: float = 0.01
    mean: float | None = None

    def add(self, measured: float) -> None:
        """One update's measured delay (s of sim time: its wall time times the sim's rate)."""
        m = max(float(measured), 0.0)
        self.mean = m if self.mean is None else (1.0 - self.weight) * self.mean + self.weight * m

    @property
    def expected(self) -> float:
        """d (s): 0 before the first measurement's transport is known to matter (first update)."""
        if self.mean is None:
            return 0.0
        return float(np.clip(self.mean + self.transport, 0.0, self.max_delay))


@dataclass
class SimRate:
    """Sim seconds per wall second, from (tick, wall time) pairs of successive estimates: an exponential
    mean (`weight` of the newest) of the rates between them, 1.0 before two pairs."""

    weight: float = 0.2
    rate: float = 1.0
    _last: tuple[int, float] | None = None

    def add(self, tick: int, wall: float) -> None:
        if self._last is not None and wall > self._last[1] and tick > self._last[0]:
            r = (tick - self._last[0]) * 1e-3 / (wall - self._last[1])
            self.rate = (1.0 - self.weight) * self.rate + self.weight * r
        self._last = (int(tick), float(wall))
