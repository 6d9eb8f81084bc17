"""Stance moment gate of a blind foot: the MPC's foot moment only on a foot resting flat and still.

The MPC's line foot (eq. (20)-(25)) can take a pitch moment about its sole and a torsion, both of which a
foot cannot resist when it is not lying flat on the ground: a foot still in the air at its scheduled
touch-down (a stair lower than the blind target), resting on its heel or toe, or across a stair's edge. The
low level then turns the moment into ankle and hip-yaw torques that spin a free foot: on random stairs at
1.6 m/s a late foot was pitched toe-up 15 deg and turned 55 deg about the vertical within 60 ms of its
scheduled touch-down, and the trunk followed (most falls on the tuning seeds begin with such a turn).

From the leg's kinematics alone (blind: no terrain, no contact sensor) the gate measures how far the foot is
from lying flat and still, with the sole's pitch from level theta (rad), the foot point's speed |v| (m/s)
and the foot's angular speed about its pitch axis and the vertical |w| (rad/s):

    s = r(|theta|; tilt, tilt_span) r(|v|; speed, speed_span) r(|w|; spin, spin_span)
    r(x; a, b) = min(max(1 - (x - a) / b, 0), 1)                                   (1 at rest, 0 beyond a + b)

and, from the scheduled touch-down until the foot first lies flat and still (s = 1) or for at most `window`
s (later in stance a foot pushing off rolls onto its toe, and the MPC's moment is what it needs), the stance
leg applies s M (the MPC's moment) plus (1 - s) M_hold, the foot held level and its yaw
rate damped (M_hold = -kp theta l - kd (w.l l + w_z e_z), l the foot's level pitch axis), while the MPC's
force is applied in full (a late foot is pushed on down to the ground). Not in the paper (whose feet land
on time on flat ground).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import param

_EZ = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class FootHoldConfig:
    """The stance moment gate (lowlevel_node)."""

    tilt: float = param(0.0, "rad", "sole pitch from level at which a stance foot's MPC moment starts to "
                        "fade (0: no gate)", name="hold_tilt")
    tilt_span: float = param(0.1, "rad", "further pitch over which it fades to none", name="hold_tilt_span")
    speed: float = param(0.3, "m/s", "foot point speed at which the moment starts to fade",
                         name="hold_speed")
    speed_span: float = param(0.3, "m/s", "further speed over which it fades to none",
                              name="hold_speed_span")
    spin: float = param(3.0, "rad/s", "foot angular speed (pitch and yaw) at which it starts to fade",
                        name="hold_spin")
    spin_span: float = param(3.0, "rad/s", "further angular speed over which it fades to none",
                             name="hold_spin_span")
    window: float = param(0.05, "s", "the gate acts only this long after a scheduled touch-down, and only "
                          "until the foot first lies flat and still (a pushing-off foot rolls onto its toe)",
                          name="hold_window")
    yaw_only: bool = param(False, "", "fade the torsion only (the pitch moment is applied in full)",
                           name="hold_yaw_only")
    kp: float = param(15.0, "N m/rad", "stiffness of the hold toward a level sole", name="hold_kp")
    kd: float = param(0.5, "N m s/rad", "damping of the hold on the foot's pitch and yaw rates",
                      name="hold_kd")

    def __post_init__(self) -> None:
        if min(self.tilt, self.speed, self.spin, self.kp, self.kd, self.window) < 0:
            raise ValueError("hold_tilt, hold_speed, hold_spin, hold_window, hold_kp, hold_kd must be >= 0")
        if min(self.tilt_span, self.speed_span, self.spin_span) <= 0:
            raise ValueError("hold_tilt_span, hold_speed_span and hold_spin_span must be > 0")

    @property
    def enabled(self) -> bool:
        return self.tilt > 0


def _ramp(x: float, start: float, span: float) -> float:
    """1 for x <= start, 0 for x >= start + span, linear between."""
    return min(max(1.0 - (x - start) / span, 0.0), 1.0)


def sole_pitch(rot: FloatArray) -> tuple[float, FloatArray]:
    """(pitch rad of the sole from level, the foot's level pitch axis (3,)) of a foot rotation (3, 3)."""
    x_axis = rot[:, 0]
    pitch = -float(np.arcsin(min(max(x_axis[2], -1.0), 1.0)))
    yaw = float(np.arctan2(x_axis[1], x_axis[0]))
    return pitch, np.array([-np.sin(yaw), np.cos(yaw), 0.0])


def rest_share(rot: FloatArray, vel: FloatArray, omega: FloatArray, cfg: FootHoldConfig) -> float:
    """s in [0, 1]: how far a stance foot (rotation (3, 3), point velocity (3,) m/s and angular velocity
    (3,) rad/s, world) lies flat and still (1: fully, 0: not at all); 1 when the gate is off."""
    if not cfg.enabled:
        return 1.0
    pitch, lateral = sole_pitch(rot)
    spin = float(np.hypot(omega @ lateral, omega[2]))
    return (_ramp(abs(pitch), cfg.tilt, cfg.tilt_span) * _ramp(float(np.linalg.norm(vel)), cfg.speed,
                                                               cfg.speed_span)
            * _ramp(spin, cfg.spin, cfg.spin_span))


def hold_moment(rot: FloatArray, omega: FloatArray, cfg: FootHoldConfig) -> FloatArray:
    """(3,) N m world, the moment on the foot that turns its sole toward level and damps its pitch and
    yaw rates (omega (3,) rad/s world)."""
    pitch, lateral = sole_pitch(rot)
    m: FloatArray = -cfg.kp * pitch * lateral - cfg.kd * (float(omega @ lateral) * lateral + omega[2] * _EZ)
    return m
