"""Swing-foot planning: Raibert-style foot placement (Li & Nguyen eq. (29)) and the swing trajectory.

Foot placement, world frame, at touch-down:
    p_td = p_hip,td + v T_stance / 2 + k_v (v - v_cmd) + k_c (h / g) v x omega_cmd    (eq. (29) + feedback)
where p_hip,td is the hip position predicted at touch-down (the planner moves the current hip by the estimated
velocity), v (3,) the body velocity estimate, v_cmd (3,) the commanded velocity, T_stance (s) the stance
duration, omega_cmd = [0, 0, wz] the commanded yaw rate and h the CoM height: the last term is the
centrifugal one of the MIT Cheetah placement that eq. (29) comes from (Di Carlo et al. 2018; their k_c is
1/2, ours 1): turning, the CoM must accelerate toward the centre by v wz, and a linear inverted pendulum
accelerates by g / h times the CoM's offset from the foot, so over a stance placed symmetrically about the
hip (the v T / 2 term) the feet must land (h / g) v wz further outward. The offset from the hip is clamped
to `max_offset` (m). The height of the target is the liftoff height: the controller is blind, it knows
nothing of the terrain.

Swing trajectory from liftoff p0 to touch-down p1 over swing phase s in [0, 1]: x, y follow a cubic smoothstep
(or a quintic, minimum-jerk) blend — the cubic's lower peak speed keeps the swing hip under the 21 rad/s
joint-speed limit at higher walking speeds; z rises with a cubic smoothstep to max(z0, z1) + apex (peak at s =
`apex_phase`), which lifts the toe before it moves forward much, then descends onto z1 with zero vertical
velocity at touch-down. The cubic keeps the peak vertical foot speed (and so the knee speed) 20 % below a
quintic's.
`swing_acceleration` is the same curve's second derivative (m/s^2), the low level's inverse-dynamics
feedforward. The paper gives no swing curve: it is the p_foot_d(t) the swing PD of eq. (30) tracks.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from biped_core.arrays import FloatArray
from biped_core.config import param


@dataclass(frozen=True)
class FootPlacementConfig:
    """Raibert foot placement (eq. (29) + velocity feedback); mpc_node parameters."""

    velocity_gain: float = param(0.10, "s", "k_v in p_td = p_hip + v T/2 + k_v (v - v_cmd)",
                                 name="placement_velocity_gain")
    max_offset: float = param(0.25, "m", "clamp of the foot target around the hip, in x and in y",
                              name="placement_max_offset")
    lateral_inset: float = param(0.03, "m", "foot target shifted toward the body centre line, per leg",
                                 name="placement_lateral_inset")
    centrifugal_gain: float = param(1.0, "", "k_c in k_c (h / g) v x omega_cmd: feet outward while turning "
                                    "(1: the inverted pendulum's centripetal offset)",
                                    name="placement_centrifugal_gain")
    # capture-point placement (biped_gait.capture): lateral only, for a swing foot whose other foot stands
    capture_gain: float = param(0.0, "", "share of the lateral gap between the eq. (29) target and the "
                                "capture-point target (biped_gait/capture.py) added to the target of a "
                                "swinging foot (0: eq. (29) alone)", name="placement_capture_gain")
    capture_deadband: float = param(0.0, "m", "the part of that gap left uncorrected",
                                    name="placement_capture_deadband")
    min_width: float = param(0.0, "m", "a swinging foot's target kept this far on its own side of the "
                             "stance foot, laterally (0: no limit; capture.crossing_limit)",
                             name="placement_min_width")

    def __post_init__(self) -> None:
        if self.velocity_gain < 0 or self.max_offset <= 0 or self.centrifugal_gain < 0:
            raise ValueError("velocity_gain must be >= 0 s, max_offset > 0 m, centrifugal_gain >= 0")
        if self.capture_gain < 0 or self.capture_deadband < 0 or self.min_width < 0:
            raise ValueError("capture_gain, capture_deadband (m) and min_width (m) must be >= 0")


def foot_placement(hip_at_touchdown: FloatArray, velocity: FloatArray, velocity_cmd: FloatArray,
                   stance_time: float, liftoff_z: float, cfg: FootPlacementConfig, yaw_rate_cmd: float = 0.0,
                   height: float = 0.5) -> FloatArray:
    """Touch-down target (3,) m in the world frame: eq. (29), p_hip + v dt_stance / 2, plus the velocity
    feedback k_v (v - v_cmd) and, turning, the centrifugal term k_c (h / g) v x [0, 0, yaw_rate_cmd], the
    offset clamped to max_offset.

    hip_at_touchdown (3,) m world; velocity, velocity_cmd (3,) m/s world (x, y used); stance_time s;
    liftoff_z m, the target's height (blind: no terrain); yaw_rate_cmd rad/s; height m, the CoM above the
    feet."""
    offset = velocity[:2] * stance_time / 2.0 + cfg.velocity_gain * (velocity[:2] - velocity_cmd[:2])
    if yaw_rate_cmd != 0.0 and cfg.centrifugal_gain != 0.0:  # (v x omega)_xy = (v_y wz, -v_x wz)
        offset = offset + cfg.centrifugal_gain * height / 9.81 * yaw_rate_cmd * np.array([velocity[1],
                                                                                        -velocity[0]])
    offset = np.clip(offset, -cfg.max_offset, cfg.max_offset)
    return np.array([hip_at_touchdown[0] + offset[0], hip_at_touchdown[1] + offset[1], liftoff_z])


def _cubic(s: float) -> tuple[float, float, float]:
    """Smoothstep blend b(s) = 3 s^2 - 2 s^3, db/ds and d2b/ds2: peak speed 1.5x the mean (the quintic's is
    1.875x). Outside [0, 1] the blend holds its end value (zero derivatives)."""
    if s <= 0.0 or s >= 1.0:
        return (0.0 if s <= 0.0 else 1.0), 0.0, 0.0
    return 3 * s**2 - 2 * s**3, 6 * s - 6 * s**2, 6 - 12 * s


def _quintic(s: float) -> tuple[float, float, float]:
    """Minimum-jerk blend b(s), db/ds and d2b/ds2, s in [0, 1]."""
    if s <= 0.0 or s >= 1.0:
        return (0.0 if s <= 0.0 else 1.0), 0.0, 0.0
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


@dataclass(frozen=True)
class SwingConfig:
    """The swing curve; read by mpc_node (touch-down timing) and lowlevel_node (the curve it tracks), so its
    parameters are set once for both in config/shared.yaml."""

    apex_height: float = param(0.08, "m", "swing apex above the higher of lift-off and touch-down (clears "
                               "a 0.075 m riser)", name="swing_apex_height")
    apex_phase: float = param(0.4, "", "swing phase of the apex, in [0.1, 0.9]", name="swing_apex_phase")
    apex_hold: float = param(0.0, "", "fraction of the swing held at the apex before the descent",
                             name="swing_apex_hold")
    apex_reference_duration: float = param(
        0.15, "s", "swings shorter than this (a hop's flight) lift proportionally less, which bounds the "
        "foot's vertical speed and so the knee's", name="swing_apex_reference_duration")
    horizontal_blend: str = param("cubic", "", "x, y blend: cubic (peak speed 1.5x the mean) or quintic "
                                  "(minimum jerk, 1.875x)", choices=("cubic", "quintic"),
                                  name="swing_horizontal_blend")
    land_early: float = param(0.05, "", "fraction of a walking swing left at the end with the foot already "
                              "on its target, so a lagging foot is down when stance begins",
                              name="swing_land_early")

    def __post_init__(self) -> None:
        if self.apex_height < 0 or not 0.1 <= self.apex_phase <= 0.9 or not 0.0 <= self.land_early <= 0.5:
            raise ValueError("apex_height must be >= 0 m, apex_phase in [0.1, 0.9], land_early in [0, 0.5]")
        if not 0.0 <= self.apex_hold <= 0.9 - self.apex_phase:
            raise ValueError(f"apex_hold must be in [0, 0.9 - apex_phase], got {self.apex_hold}")
        if self.horizontal_blend not in ("cubic", "quintic"):
            raise ValueError(f"horizontal_blend: {self.horizontal_blend!r} is not one of cubic|quintic")


FLIGHT_GAITS = ("hop", "run")


@functools.lru_cache(maxsize=8)
def swing_config_for_gait(cfg: SwingConfig, gait: str) -> SwingConfig:
    """The swing configuration a gait uses: gaits with flight phases (hop, run) land on time (land_early 0),
    since landing early would eat the flight; the others use `cfg` as it is."""
    if gait in FLIGHT_GAITS and cfg.land_early > 0:
        return dataclasses.replace(cfg, land_early=0.0)
    return cfg


def swing_trajectory(p0: FloatArray, p1: FloatArray, phase: float, duration: float,
                     cfg: SwingConfig) -> tuple[FloatArray, FloatArray]:
    """Desired foot position (3,) m and velocity (3,) m/s at swing `phase` in [0, 1] of `duration` s: the
    p_foot_d and its rate that the swing PD of eq. (30) tracks; p0, p1 (3,) m world.

    The trajectory is run over the first (1 - land_early) of the swing and then holds p1."""
    pos, vel, _acc = _swing(p0, p1, phase, duration, cfg)
    return pos, vel


def swing_acceleration(p0: FloatArray, p1: FloatArray, phase: float, duration: float,
                       cfg: SwingConfig) -> FloatArray:
    """Desired foot acceleration (3,) m/s^2 of `swing_trajectory` at the same arguments (zero once on p1)."""
    return _swing(p0, p1, phase, duration, cfg)[2]


def swing_state(p0: FloatArray, p1: FloatArray, phase: float, duration: float,
                cfg: SwingConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """`swing_trajectory`'s position (3,) m and velocity (3,) m/s and `swing_acceleration`'s (3,) m/s^2 at
    the same arguments, in one evaluation (the low level needs all three every tick)."""
    return _swing(p0, p1, phase, duration, cfg)


def _cubic_many(s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """`_cubic`'s blend and db/ds over an array of s (n,), elementwise."""
    inside = (s > 0.0) & (s < 1.0)
    b = np.where(inside, 3 * s**2 - 2 * s**3, np.where(s <= 0.0, 0.0, 1.0))
    db = np.where(inside, 6 * s - 6 * s**2, 0.0)
    return b, db


def swing_samples(p0: FloatArray, p1: FloatArray, phases: FloatArray, duration: float,
                  cfg: SwingConfig) -> tuple[FloatArray, FloatArray]:
    """`swing_trajectory` at many points of swings of one `duration` (s): p0, p1 (n, 3) m world (each
    sample's lift-off and touch-down), phases (n,) in [0, 1]; returns positions (n, 3) m and velocities
    (n, 3) m/s, the same operations elementwise (the planner samples its horizon's swings with it)."""
    apex = cfg.apex_height * min(1.0, duration / cfg.apex_reference_duration)
    span = 1.0 - cfg.land_early
    phase = np.minimum(np.asarray(phases, float) / span, 1.0)
    duration = duration * span
    if cfg.horizontal_blend == "cubic":
        b, db = _cubic_many(phase)
    else:
        blends = [_quintic(float(x)) for x in phase]
        b, db = np.array([x[0] for x in blends]), np.array([x[1] for x in blends])
    d = p1 - p0
    pos = p0 + d * b[:, None]
    vel = d * db[:, None] / duration
    top = np.maximum(p0[:, 2], p1[:, 2]) + apex
    a, hold = cfg.apex_phase, cfg.apex_hold
    held = (a <= phase) & (phase < a + hold)
    rising = phase < a
    bz_r, dbz_r = _cubic_many(phase / a)
    desc = 1 - a - hold  # the descent's share of the curve
    bz_f, dbz_f = _cubic_many((phase - a - hold) / desc)
    z0, z1 = p0[:, 2], p1[:, 2]
    pos[:, 2] = np.where(held, top, np.where(rising, z0 + (top - z0) * bz_r, top + (z1 - top) * bz_f))
    vel[:, 2] = np.where(held, 0.0, np.where(rising, (top - z0) * dbz_r / (a * duration),
                                             (z1 - top) * dbz_f / (desc * duration)))
    return pos, vel


def _swing(p0: FloatArray, p1: FloatArray, phase: float, duration: float,
           cfg: SwingConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position (3,) m, velocity (3,) m/s and acceleration (3,) m/s^2 of the swing curve."""
    pos, vel, acc = swing_point(np.asarray(p0, float).tolist(), np.asarray(p1, float).tolist(), phase,
                                duration, cfg)
    return np.array(pos), np.array(vel), np.array(acc)


def swing_point(p0: list[float], p1: list[float], phase: float, duration: float,
                cfg: SwingConfig) -> tuple[list[float], list[float], list[float]]:
    """`swing_state` in Python floats: p0, p1 [x, y, z] m world; returns the position [x, y, z] m, velocity
    m/s and acceleration m/s^2 as new lists (the low level's per-tick call, without numpy's per-call
    overhead on 3-vectors)."""
    apex = cfg.apex_height * min(1.0, duration / cfg.apex_reference_duration)
    span = 1.0 - cfg.land_early
    phase = min(phase / span, 1.0)
    duration = duration * span
    b, db, ddb = _cubic(phase) if cfg.horizontal_blend == "cubic" else _quintic(phase)
    # Python floats, component by component: the same operations as numpy's on the (3,) vectors, without
    # their per-call overhead
    x0, y0, z0 = p0
    x1, y1, z1 = p1
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    pos = [x0 + dx * b, y0 + dy * b, z0 + dz * b]
    vel = [dx * db / duration, dy * db / duration, dz * db / duration]
    acc = [dx * ddb / duration**2, dy * ddb / duration**2, dz * ddb / duration**2]
    top = max(z0, z1) + apex
    a, hold = cfg.apex_phase, cfg.apex_hold
    if a <= phase < a + hold:
        pos[2], vel[2], acc[2] = top, 0.0, 0.0
    elif phase < a:
        bz, dbz, ddbz = _cubic(phase / a)
        pos[2] = z0 + (top - z0) * bz
        vel[2] = (top - z0) * dbz / (a * duration)
        acc[2] = (top - z0) * ddbz / (a * duration) ** 2
    else:
        d = 1 - a - hold  # the descent's share of the curve
        bz, dbz, ddbz = _cubic((phase - a - hold) / d)
        pos[2] = top + (z1 - top) * bz
        vel[2] = (z1 - top) * dbz / (d * duration)
        acc[2] = (z1 - top) * ddbz / (d * duration) ** 2
    return pos, vel, acc

