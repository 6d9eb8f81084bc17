"""Run metrics from ground truth: the numbers of ``metrics.json`` (issue 4). Pure core: numpy only.

Inputs are time series (:class:`RunSeries`), each with its own time vector in s of simulated time. Every
metric below is computed by :func:`compute_metrics`; ``None`` (JSON null) means the input it needs was
empty. "Evaluated span" = ground-truth samples with ``t <= t_end_eval``, where ``t_end_eval`` is the fall
time if the robot fell, else the last ground-truth sample (what happens after a fall is not tracking).

Frames and symbols: ``R(q)`` rotates body -> world (quaternion w, x, y, z); ``roll, pitch, yaw`` are the
ZYX Euler angles of ``R`` (``R = Rz(yaw) Ry(pitch) Rx(roll)``); the body's *yaw-aligned frame* is the world
frame rotated by ``yaw`` about z.

- ``sim_time_s``: last ground-truth time stamp ``t[-1]`` (the sim starts at 0).
- ``fell``, ``fall_time_s``: the earliest of (a) the first ``fall`` event of the simulator
  (``fall_event_t``) and (b) the first ground-truth sample with tilt ``acos(R[2,2]) > fall_tilt_deg`` or
  trunk height ``z < fall_height_fraction * z[0]``; ``fall_time_s`` is null when there is neither.
- Velocity tracking, ``vx/vy_error_{max,rms}_mps`` and ``yaw_rate_error_rms_radps``: per ground-truth
  sample i, ``v_i = Rz(yaw_i)^T v_world_i`` (x, y components; m/s) and the world yaw rate
  ``r_i = (R_i omega_body_i)_z`` (rad/s; from the unwrapped yaw's finite difference when no body rate is
  given). Each is averaged over the centred window ``[t_i - window_s/2, t_i + window_s/2]`` (window_s =
  0.30 s = one gait cycle, time average of the samples inside), and compared with the commanded value at
  the same instant: ``e_i = mean_window(v)_i - cmd(t_i)``. Samples count when ``t_i >= t[0] + settle_s``
  (0.5 s), the whole window lies inside the evaluated span. ``max = max_i |e_i|``,
  ``rms = sqrt(mean_i e_i^2)``.
- ``distance_x_m``: ``x(t_end_eval) - x(t[0])``, world frame, m.
- ``height_mean_m``, ``height_min_m``: mean / min of the trunk's world z over the evaluated span (m; on
  stairs this includes the terrain height).
- ``roll_max_abs_deg``, ``pitch_max_abs_deg``: max |roll|, |pitch| over the evaluated span, deg.
- ``roll_mean_deg``, ``pitch_mean_deg``: mean roll, pitch over the second half of the evaluated span
  (samples with ``t >= (t[0] + t_end_eval) / 2``), deg: the trunk's steady lean in a scenario that holds its
  command there (pitch > 0: nose down).
- ``max_abs_torque_nm``: max |tau| over all joints and samples of the torque series (the runner passes the
  controller's commanded torques, /joint_command, before the simulator's saturation), N m;
  ``torque_limit_violations``: number of torque samples (ticks) in which any joint has
  ``|tau| > torque_limit_nm`` (33.5 N m).
- ``max_abs_joint_speed_radps``, ``joint_speed_limit_violations``: the same for joint velocities
  (/joint_states) against ``speed_limit_radps`` (21 rad/s).
- ``mpc_solve_ms``: {p50, p99, max} of the QP solve times (ms, wall; numpy percentiles, linear);
  ``mpc_updates``: number of MPC updates; ``mpc_failures``: number with ``success == False``.
- ``estimator_velocity_rms_error_mps``: ``sqrt(mean_j |v_est_j - v_gt(t_j)|^2)`` over the estimate samples j
  in the evaluated span, ``v_gt`` linearly interpolated at the estimate's time stamp (world frame, m/s).
- ``flight_time_fraction``: share of the evaluated span's contact samples in which neither foot is in
  contact (time-weighted by the sample spacing, so irregular sampling does not bias it); contact is the
  simulator's: MuJoCo's normal force on the foot above 1 N (``contact_source``, see runner.py).
- ``non_finite_samples``: samples with a NaN or inf (e.g. a stranger's /joint_states in the bag), skipped
  before everything above (:func:`drop_non_finite`), so no metric is ``inf`` because of them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from biped_sim.robot_model import robot_constants

TORQUE_LIMIT_NM: float = robot_constants().torque_limit  # N m, actuator peak torque (MJCF; paper Table II)
SPEED_LIMIT_RADPS: float = robot_constants().speed_limit  # rad/s, joint speed limit (MJCF; paper Table II)


@dataclass(frozen=True)
class MetricsConfig:
    """settle_s, window_s: s; torque_limit_nm: N m; speed_limit_radps: rad/s; fall_tilt_deg: deg;
    fall_height_fraction: of the initial trunk height."""

    settle_s: float = 0.5
    window_s: float = 0.30
    torque_limit_nm: float = TORQUE_LIMIT_NM
    speed_limit_radps: float = SPEED_LIMIT_RADPS
    fall_tilt_deg: float = 60.0
    fall_height_fraction: float = 0.4

    def __post_init__(self) -> None:
        for k in ("settle_s", "window_s", "torque_limit_nm", "speed_limit_radps", "fall_tilt_deg"):
            if not getattr(self, k) >= 0.0:
                raise ValueError(f"MetricsConfig.{k} = {getattr(self, k)!r} must be >= 0")
        if not 0.0 <= self.fall_height_fraction < 1.0:
            raise ValueError("MetricsConfig.fall_height_fraction must be in [0, 1)")


def _arr(x: Any, ncol: int | None, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if ncol is None:
        a = a.reshape(-1)
    else:
        a = a.reshape(-1, ncol) if a.size else np.zeros((0, ncol))
    if a.ndim == 2 and ncol is not None and a.shape[-1] != ncol:
        raise ValueError(f"{name}: expected shape (n, {ncol}), got {a.shape}")
    return a


@dataclass(frozen=True)
class RunSeries:
    """Time series of one run; each group shares its time vector (s, sim time).

    t (N,), pos (N,3) m world, quat_wxyz (N,4), vel_world (N,3) m/s, omega_body (N,3) rad/s or empty,
    cmd (N,3) commanded (vx m/s, vy m/s, wz rad/s) sampled at t;
    tau_t (M,), tau (M,J) N m; qd_t (L,), qd (L,J) rad/s; contact_t (K,), contact (K,2) bool [left, right];
    est_t (E,), est_vel (E,3) m/s world; mpc_solve_ms (P,), mpc_success (P,) bool;
    fall_event_t: s of the simulator's first fall event, or None.
    """

    t: np.ndarray
    pos: np.ndarray
    quat_wxyz: np.ndarray
    vel_world: np.ndarray
    cmd: np.ndarray
    omega_body: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tau_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    qd_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    qd: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    contact_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=bool))
    est_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    est_vel: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    mpc_solve_ms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mpc_success: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    fall_event_t: float | None = None

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "t", _arr(self.t, None, "t"))
        n = len(self.t)
        if n < 2:
            raise ValueError(f"RunSeries.t: need at least 2 ground-truth samples, got {n}")
        if np.any(np.diff(self.t) < 0):
            raise ValueError("RunSeries.t must be non-decreasing")
        for k, c in (("pos", 3), ("quat_wxyz", 4), ("vel_world", 3), ("cmd", 3)):
            s(self, k, _arr(getattr(self, k), c, k))
            if len(getattr(self, k)) != n:
                raise ValueError(f"RunSeries.{k}: {len(getattr(self, k))} rows, expected {n} (len(t))")
        s(self, "omega_body", _arr(self.omega_body, 3, "omega_body"))
        if len(self.omega_body) not in (0, n):
            raise ValueError(f"RunSeries.omega_body: expected 0 or {n} rows")
        for tk, k, ncol in (("tau_t", "tau", 0), ("qd_t", "qd", 0), ("contact_t", "contact", 2),
                            ("est_t", "est_vel", 3)):
            tt = _arr(getattr(self, tk), None, tk)
            a = np.asarray(getattr(self, k), dtype=float)
            if a.size == 0:
                a = np.zeros((0, ncol))
            elif a.ndim != 2 or (ncol and a.shape[1] != ncol):
                raise ValueError(f"RunSeries.{k}: expected shape (n, {ncol or 'J'}), got {a.shape}")
            if len(a) != len(tt):
                raise ValueError(f"RunSeries.{k}: {len(a)} rows, expected {len(tt)} (len({tk}))")
            s(self, tk, tt)
            s(self, k, a)
        s(self, "contact", self.contact.astype(bool))
        s(self, "mpc_solve_ms", _arr(self.mpc_solve_ms, None, "mpc_solve_ms"))
        s(self, "mpc_success", np.asarray(self.mpc_success, dtype=bool).reshape(-1))
        if len(self.mpc_success) != len(self.mpc_solve_ms):
            raise ValueError("RunSeries.mpc_success and mpc_solve_ms must have the same length")


def rotation_matrices(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N,4) unit quaternions (w, x, y, z) -> (N,3,3) body -> world rotation matrices."""
    q = quat_wxyz / np.linalg.norm(quat_wxyz, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def euler_zyx(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N,4) quaternions -> (N,3) [roll, pitch, yaw] rad with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r = rotation_matrices(quat_wxyz)
    roll = np.arctan2(r[:, 2, 1], r[:, 2, 2])
    pitch = np.arcsin(np.clip(-r[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(r[:, 1, 0], r[:, 0, 0])
    return np.stack([roll, pitch, yaw], 1)


def centred_window_mean(t: np.ndarray, x: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of x (N,) or (N,k) over the samples with |t_j - t_i| <= window_s/2, per i.

    Returns (means, full) where full[i] says the window lies inside [t[0], t[-1]].
    """
    h = window_s / 2.0
    lo = np.searchsorted(t, t - h - 1e-9, side="left")
    hi = np.searchsorted(t, t + h + 1e-9, side="right")
    x2 = x.reshape(len(t), -1)
    c = np.vstack([np.zeros((1, x2.shape[1])), np.cumsum(x2, axis=0)])
    mean = (c[hi] - c[lo]) / (hi - lo)[:, None]
    full = (t - h >= t[0] - 1e-9) & (t + h <= t[-1] + 1e-9)
    return mean.reshape(x.shape), full


def _stat(e: np.ndarray) -> tuple[float | None, float | None]:
    if e.size == 0:
        return None, None
    return float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e)))


def fall_time(s: RunSeries, cfg: MetricsConfig) -> float | None:
    """s: earliest of the fall event and the geometric criterion (see module docstring), or None."""
    r = rotation_matrices(s.quat_wxyz)
    tilt = np.degrees(np.arccos(np.clip(r[:, 2, 2], -1.0, 1.0)))
    bad = (tilt > cfg.fall_tilt_deg) | (s.pos[:, 2] < cfg.fall_height_fraction * s.pos[0, 2])
    cands = [float(s.t[np.argmax(bad)])] if bad.any() else []
    if s.fall_event_t is not None:
        cands.append(float(s.fall_event_t))
    return min(cands) if cands else None


def _finite_rows(*arrays: np.ndarray) -> np.ndarray:
    """(N,) bool: row i of every array (N,) or (N, k) is finite (an empty (0, k) array passes)."""
    n = len(arrays[0])
    keep = np.ones(n, dtype=bool)
    for a in arrays:
        if len(a) == n and a.size:
            keep &= np.all(np.isfinite(a.reshape(n, -1)), axis=1)
    return keep


def drop_non_finite(s: RunSeries) -> tuple[RunSeries, int]:
    """`s` without its non-finite samples, and how many there were: a ground-truth sample (t, pos, quat,
    vel, cmd, omega) with any NaN/inf is dropped from all of them, a torque, joint-speed, contact, estimate
    or solve-time sample from its own series (with its time). The ground truth keeps >= 2 samples."""
    gt = _finite_rows(s.t, s.pos, s.quat_wxyz, s.vel_world, s.cmd, s.omega_body)
    if gt.sum() < 2:
        gt[:] = True  # nothing to evaluate without two samples: keep them (the metrics say NaN, not crash)
    changes: dict[str, Any] = {}
    dropped = int((~gt).sum())
    if dropped:
        changes.update(t=s.t[gt], pos=s.pos[gt], quat_wxyz=s.quat_wxyz[gt], vel_world=s.vel_world[gt],
                       cmd=s.cmd[gt], omega_body=s.omega_body[gt] if len(s.omega_body) else s.omega_body)
    for tk, k in (("tau_t", "tau"), ("qd_t", "qd"), ("contact_t", "contact"), ("est_t", "est_vel")):
        tt, a = getattr(s, tk), getattr(s, k)
        keep = _finite_rows(tt, a.astype(float))
        if not keep.all():
            dropped += int((~keep).sum())
            changes.update({tk: tt[keep], k: a[keep]})
    keep = _finite_rows(s.mpc_solve_ms)
    if not keep.all():
        dropped += int((~keep).sum())
        changes.update(mpc_solve_ms=s.mpc_solve_ms[keep], mpc_success=s.mpc_success[keep])
    return (dataclasses.replace(s, **changes) if changes else s), dropped


def compute_metrics(s: RunSeries, cfg: MetricsConfig | None = None) -> dict[str, Any]:
    """All numeric metrics of the module docstring, as a JSON-ready dict (floats, ints, None); non-finite
    samples are skipped first and counted as `non_finite_samples` (drop_non_finite)."""
    cfg = cfg or MetricsConfig()
    s, non_finite = drop_non_finite(s)
    t = s.t
    tf = fall_time(s, cfg)
    t_end = tf if tf is not None else float(t[-1])
    ev = t <= t_end + 1e-12
    if ev.sum() < 2:
        ev[:2] = True
    te = t[ev]

    eul = euler_zyx(s.quat_wxyz)
    yaw = np.unwrap(eul[:, 2])
    c, sn = np.cos(yaw), np.sin(yaw)
    vx = c * s.vel_world[:, 0] + sn * s.vel_world[:, 1]
    vy = -sn * s.vel_world[:, 0] + c * s.vel_world[:, 1]
    if len(s.omega_body):
        rate = np.einsum("nij,nj->ni", rotation_matrices(s.quat_wxyz), s.omega_body)[:, 2]
    else:
        rate = np.gradient(yaw, t) if len(np.unique(t)) == len(t) else np.zeros_like(t)
    means, full = centred_window_mean(te, np.stack([vx[ev], vy[ev], rate[ev]], 1), cfg.window_s)
    use = full & (te >= t[0] + cfg.settle_s)
    err = means[use] - s.cmd[ev][use]
    vx_max, vx_rms = _stat(err[:, 0])
    vy_max, vy_rms = _stat(err[:, 1])
    _, wz_rms = _stat(err[:, 2])

    out: dict[str, Any] = {
        "sim_time_s": float(t[-1]),
        "fell": tf is not None,
        "fall_time_s": tf,
        "vx_error_max_mps": vx_max,
        "vx_error_rms_mps": vx_rms,
        "vy_error_max_mps": vy_max,
        "vy_error_rms_mps": vy_rms,
        "yaw_rate_error_rms_radps": wz_rms,
        "velocity_error_samples": int(use.sum()),
        "distance_x_m": float(s.pos[ev][-1, 0] - s.pos[0, 0]),
        "height_mean_m": float(np.mean(s.pos[ev, 2])),
        "height_min_m": float(np.min(s.pos[ev, 2])),
        "roll_max_abs_deg": float(np.degrees(np.max(np.abs(eul[ev, 0])))),
        "pitch_max_abs_deg": float(np.degrees(np.max(np.abs(eul[ev, 1])))),
    }
    late = ev & (t >= (t[0] + t_end) / 2)
    out["roll_mean_deg"] = float(np.degrees(np.mean(eul[late, 0])))
    out["pitch_mean_deg"] = float(np.degrees(np.mean(eul[late, 1])))
    if s.tau.size:
        a = np.abs(s.tau)
        out["max_abs_torque_nm"] = float(a.max())
        out["torque_limit_violations"] = int(np.any(a > cfg.torque_limit_nm + 1e-9, axis=1).sum())
    else:
        out["max_abs_torque_nm"] = None
        out["torque_limit_violations"] = None
    if s.qd.size:
        a = np.abs(s.qd)
        out["max_abs_joint_speed_radps"] = float(a.max())
        out["joint_speed_limit_violations"] = int(np.any(a > cfg.speed_limit_radps + 1e-9, axis=1).sum())
    else:
        out["max_abs_joint_speed_radps"] = None
        out["joint_speed_limit_violations"] = None
    if len(s.mpc_solve_ms):
        p50, p99 = np.percentile(s.mpc_solve_ms, [50, 99])
        out["mpc_solve_ms"] = {"p50": float(p50), "p99": float(p99), "max": float(s.mpc_solve_ms.max())}
    else:
        out["mpc_solve_ms"] = {"p50": None, "p99": None, "max": None}
    out["mpc_updates"] = len(s.mpc_solve_ms)
    out["mpc_failures"] = int((~s.mpc_success).sum())
    if len(s.est_t):
        m = s.est_t <= t_end + 1e-12
        gt = np.stack([np.interp(s.est_t[m], t, s.vel_world[:, k]) for k in range(3)], 1)
        d = s.est_vel[m] - gt
        rms = float(np.sqrt(np.mean(np.sum(d * d, 1)))) if m.any() else None
        out["estimator_velocity_rms_error_mps"] = rms
    else:
        out["estimator_velocity_rms_error_mps"] = None
    out["flight_time_fraction"] = flight_fraction(s.contact_t, s.contact, t_end)
    out["non_finite_samples"] = non_finite
    return out


def flight_fraction(t: np.ndarray, contact: np.ndarray, t_end: float = math.inf) -> float | None:
    """Time-weighted share of samples (t <= t_end) with neither foot in contact; each sample weighs the time
    to the next one (the last one the median spacing)."""
    m = t <= t_end + 1e-12
    t, contact = t[m], contact[m]
    if len(t) == 0:
        return None
    if len(t) == 1:
        return float(not contact[0].any())
    dt = np.diff(t)
    w = np.append(dt, np.median(dt))
    if w.sum() <= 0:
        return float(np.mean(~contact.any(1)))
    return float(np.sum(w * ~contact.any(1)) / w.sum())
