"""Capture-point (divergent component of motion) lateral foot placement, added on top of eq. (29).

A linear inverted pendulum of height h over the stance foot p (lateral coordinate y, yaw frame) has the
divergent component xi = y + v_y / omega, omega = sqrt(g / h), with xi - p = (xi_0 - p) e^(omega t): the CoM
follows xi, which runs away from the foot. A walk with the feet w apart alternating every T seconds is
periodic when each foot lands d = w / (1 + e^(omega T)) outside xi (so xi ends the step d inside the next
foot): the target of a foot whose inside is the +y side (the right foot) is xi_td - d, the left foot's
xi_td + d, with xi_td the pendulum's xi at the touch-down, (xi_0 - p) e^(omega lead) from now.

Raibert's eq. (29) extrapolates the CoM linearly over the swing and gains 0.175 s on the velocity: after a
lateral push (90 N for 0.1 s is 0.76 m/s on 11.84 kg) it lands the foot short of xi, the stance pushes the
CoM outward again and the error grows each step. `capture_correction` is the lateral shift that moves the
eq. (29) target toward the capture target: gain a of the difference beyond a deadband (so ordinary walking,
where the two agree within it, is unchanged). `crossing_limit` keeps a swing foot on its own side of the
stance foot (the feet are capsules of 12 mm radius: crossing puts one foot on the other); then the next
step of the outer foot, placed by the capture target, takes the correction (xi has grown by e^(omega T) over
the inner foot's stance, and the capture target follows it).
"""

from __future__ import annotations

import math


def capture_target(stance_y: float, com_y: float, vel_y: float, lead: float, inside: float, width: float,
                   stance_time: float, height: float, gravity: float = 9.81) -> float:
    """Lateral touch-down target (m, the same frame as the inputs) of the capture placement.

    stance_y, com_y m: the stance foot and the CoM, lateral; vel_y m/s the CoM's lateral velocity;
    lead s until the touch-down; inside +1 for a foot whose inside is +y (the right foot), -1 for the
    left; width m the nominal distance between the feet; stance_time s of the next stance; height m of the
    CoM above the feet. Returns xi_td - inside * width / (1 + e^(omega stance_time)).
    """
    omega = math.sqrt(gravity / height)
    xi_td = stance_y + (com_y + vel_y / omega - stance_y) * math.exp(omega * max(lead, 0.0))
    return xi_td - inside * width / (1.0 + math.exp(omega * stance_time))


def capture_correction(raibert_y: float, capture_y: float, gain: float, deadband: float) -> float:
    """m, lateral shift of the eq. (29) target `raibert_y` toward `capture_y` (m): gain times the part of
    their difference beyond `deadband` (m, >= 0), zero within it."""
    diff = capture_y - raibert_y
    excess = math.copysign(max(abs(diff) - deadband, 0.0), diff)
    return gain * excess


def crossing_limit(target_y: float, stance_y: float, inside: float, min_width: float) -> float:
    """m, a lateral target kept at least `min_width` (m) on the swing foot's own side of the stance foot
    (`inside` as in capture_target: the right foot, inside +1, stays at most stance_y - min_width)."""
    if inside > 0:
        return min(target_y, stance_y - min_width)
    return max(target_y, stance_y + min_width)


def correction_crossing_limit(target_y: float, raibert_y: float, stance_y: float, inside: float,
                              min_width: float) -> float:
    """m, `crossing_limit` for the capture correction only: the target (m) is kept on the foot's own side
    of the stance foot by `min_width` m, or where eq. (29) put it (`raibert_y` m) if that is further across
    (the correction does not carry a foot across; eq. (29)'s own crossing is kept)."""
    bound = max(inside * raibert_y, inside * stance_y - min_width)  # in the inside direction
    return crossing_limit(target_y, inside * (bound + min_width), inside, min_width)
