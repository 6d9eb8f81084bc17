"""metrics.compute_metrics on synthetic trajectories whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from biped_bringup.metrics import MetricsConfig, RunSeries, centred_window_mean, compute_metrics, euler_zyx

DT = 0.001  # s


def quat_yaw(yaw: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], 1)


def straight(duration: float = 3.0, v=(0.5, 0.0, 0.0), cmd=(0.5, 0.0, 0.0), z: float = 0.6,
             **kw) -> RunSeries:
    t = np.arange(0.0, duration + DT / 2, DT)
    vel = np.tile(np.asarray(v, float), (len(t), 1))
    pos = np.cumsum(vel * DT, 0) - vel[0] * DT
    pos[:, 2] = z
    return RunSeries(t=t, pos=pos, quat_wxyz=quat_yaw(np.zeros_like(t)), vel_world=vel,
                     cmd=np.tile(np.asarray(cmd, float), (len(t), 1)), **kw)


def test_perfect_tracking_is_zero_error() -> None:
    m = compute_metrics(straight())
    assert m["vx_error_max_mps"] == pytest.approx(0.0, abs=1e-12)
    assert m["vx_error_rms_mps"] == pytest.approx(0.0, abs=1e-12)
    assert m["vy_error_rms_mps"] == pytest.approx(0.0, abs=1e-12)
    assert m["distance_x_m"] == pytest.approx(0.5 * 3.0, rel=1e-3)
    assert m["height_mean_m"] == pytest.approx(0.6) and m["height_min_m"] == pytest.approx(0.6)
    assert m["fell"] is False and m["fall_time_s"] is None
    assert m["sim_time_s"] == pytest.approx(3.0)


def test_constant_offset_is_the_error() -> None:
    m = compute_metrics(straight(cmd=(0.4, 0.1, 0.0)))
    assert m["vx_error_max_mps"] == pytest.approx(0.1)
    assert m["vx_error_rms_mps"] == pytest.approx(0.1)
    assert m["vy_error_max_mps"] == pytest.approx(0.1)
    # samples: t >= 0.5 and the 0.30 s window inside [0, 3]: t in [0.5, 2.85] -> 2351 samples at 1 ms
    assert m["velocity_error_samples"] == 2351


def test_velocity_expressed_in_yaw_frame() -> None:
    # facing +y (yaw = 90 deg) and moving along world +y at 0.3 m/s: body-frame vx = 0.3, vy = 0
    t = np.arange(0.0, 2.0, DT)
    n = len(t)
    vel = np.tile([0.0, 0.3, 0.0], (n, 1))
    s = RunSeries(t=t, pos=np.tile([0.0, 0.0, 0.6], (n, 1)), quat_wxyz=quat_yaw(np.full(n, math.pi / 2)),
                  vel_world=vel, cmd=np.tile([0.3, 0.0, 0.0], (n, 1)))
    m = compute_metrics(s)
    assert m["vx_error_max_mps"] == pytest.approx(0.0, abs=1e-9)
    assert m["vy_error_max_mps"] == pytest.approx(0.0, abs=1e-9)


def test_gait_cycle_oscillation_averages_out_but_settle_error_does_not_count() -> None:
    t = np.arange(0.0, 3.0, DT)
    v = 0.5 + 0.2 * np.sin(2 * np.pi * t / 0.30)  # one full period per 0.30 s window
    v[t < 0.3] = 2.0  # a large error before the settle time; windows centred at t >= 0.5 do not see it
    n = len(t)
    s = RunSeries(t=t, pos=np.tile([0.0, 0.0, 0.6], (n, 1)), quat_wxyz=quat_yaw(np.zeros(n)),
                  vel_world=np.stack([v, np.zeros(n), np.zeros(n)], 1), cmd=np.tile([0.5, 0, 0], (n, 1)))
    m = compute_metrics(s)
    # the 301-sample window covers one period plus one sample: residual <= 0.2 / 301
    assert m["vx_error_max_mps"] < 0.2 / 301 + 1e-9
    # and an unaveraged metric would see the 0.2 amplitude: make sure the window is what removes it
    m2 = compute_metrics(s, MetricsConfig(window_s=0.0))
    assert m2["vx_error_max_mps"] == pytest.approx(0.2, rel=1e-3)
    # with no settle time the initial 2.0 m/s enters the windows
    assert compute_metrics(s, MetricsConfig(settle_s=0.0))["vx_error_max_mps"] > 1.0


def test_yaw_rate_error_with_and_without_body_rate() -> None:
    t = np.arange(0.0, 3.0, DT)
    n = len(t)
    yaw = 0.5 * t
    base = dict(t=t, pos=np.tile([0.0, 0.0, 0.6], (n, 1)), quat_wxyz=quat_yaw(yaw),
                vel_world=np.zeros((n, 3)), cmd=np.tile([0.0, 0.0, 0.4], (n, 1)))
    m = compute_metrics(RunSeries(**base, omega_body=np.tile([0.0, 0.0, 0.5], (n, 1))))
    assert m["yaw_rate_error_rms_radps"] == pytest.approx(0.1)
    m = compute_metrics(RunSeries(**base))  # from the unwrapped yaw (crosses +-pi at t = 2pi)
    assert m["yaw_rate_error_rms_radps"] == pytest.approx(0.1, abs=1e-6)


def test_fall_from_height_and_from_event() -> None:
    s = straight(duration=4.0)
    pos = s.pos.copy()
    pos[s.t >= 2.0, 2] = 0.1  # trunk on the ground from t = 2 s
    s2 = RunSeries(t=s.t, pos=pos, quat_wxyz=s.quat_wxyz, vel_world=s.vel_world, cmd=s.cmd)
    m = compute_metrics(s2)
    assert m["fell"] is True and m["fall_time_s"] == pytest.approx(2.0)
    assert m["distance_x_m"] == pytest.approx(1.0, rel=1e-3)  # evaluated up to the fall
    assert m["height_min_m"] == pytest.approx(0.1)  # the sample at the fall instant is included
    m = compute_metrics(straight(duration=4.0, fall_event_t=1.5))
    assert m["fell"] is True and m["fall_time_s"] == 1.5
    assert m["distance_x_m"] == pytest.approx(0.75, rel=1e-3)


def test_roll_pitch_from_quaternion() -> None:
    q = np.array([[math.cos(0.05), math.sin(0.05), 0, 0], [math.cos(0.1), 0, math.sin(0.1), 0]])
    e = euler_zyx(q)
    assert e[0, 0] == pytest.approx(0.1) and e[1, 1] == pytest.approx(0.2)
    s = straight()
    quat = s.quat_wxyz.copy()
    quat[100] = [math.cos(math.radians(5)), 0, math.sin(math.radians(5)), 0]  # 10 deg pitch at one sample
    m = compute_metrics(RunSeries(t=s.t, pos=s.pos, quat_wxyz=quat, vel_world=s.vel_world, cmd=s.cmd))
    assert m["pitch_max_abs_deg"] == pytest.approx(10.0)
    assert m["roll_max_abs_deg"] == pytest.approx(0.0, abs=1e-9)


def test_mean_lean_is_over_the_second_half() -> None:
    s = straight(duration=2.0)
    quat = s.quat_wxyz.copy()
    late = s.t >= 1.0
    quat[late] = [math.cos(math.radians(2)), 0, math.sin(math.radians(2)), 0]  # 4 deg nose down from t = 1 s
    quat[:100] = [math.cos(math.radians(10)), 0, math.sin(math.radians(10)), 0]  # early transient: ignored
    m = compute_metrics(RunSeries(t=s.t, pos=s.pos, quat_wxyz=quat, vel_world=s.vel_world, cmd=s.cmd))
    assert m["pitch_mean_deg"] == pytest.approx(4.0)
    assert m["roll_mean_deg"] == pytest.approx(0.0, abs=1e-9)


def test_torque_speed_limits_counted_per_sample() -> None:
    tau = np.zeros((100, 10))
    tau[3, 2] = 40.0
    tau[3, 5] = -35.0  # same tick: one violation
    tau[50, 0] = -33.5  # exactly at the limit: no violation
    tau[60, 9] = 33.6
    qd = np.zeros((100, 10))
    qd[7, 1] = -22.0
    ticks = np.arange(100) * DT
    m = compute_metrics(straight(tau_t=ticks, tau=tau, qd_t=ticks, qd=qd))
    assert m["max_abs_torque_nm"] == 40.0 and m["torque_limit_violations"] == 2
    assert m["max_abs_joint_speed_radps"] == 22.0 and m["joint_speed_limit_violations"] == 1


def test_mpc_and_estimator_and_flight() -> None:
    solve = np.arange(1, 101, dtype=float)  # 1..100 ms
    ok = np.ones(100, bool)
    ok[[4, 9]] = False
    s = straight()
    est_t = s.t[::10]
    est = s.vel_world[::10] + np.array([0.06, 0.08, 0.0])  # |error| = 0.1
    # contact at 1 kHz for 3 s: a 0.4 s cycle with 0.1 s flight at phase 0.75-1 -> 7 flights in 3 s
    ph = (s.t % 0.4) / 0.4
    contact = np.stack([ph < 0.5, (ph >= 0.5) & (ph < 0.75)], 1)
    m = compute_metrics(RunSeries(t=s.t, pos=s.pos, quat_wxyz=s.quat_wxyz, vel_world=s.vel_world, cmd=s.cmd,
                                  mpc_solve_ms=solve, mpc_success=ok, est_t=est_t, est_vel=est,
                                  contact_t=s.t, contact=contact))
    assert m["mpc_updates"] == 100 and m["mpc_failures"] == 2
    assert m["mpc_solve_ms"] == {"p50": pytest.approx(50.5), "p99": pytest.approx(99.01), "max": 100.0}
    assert m["estimator_velocity_rms_error_mps"] == pytest.approx(0.1)
    assert m["flight_time_fraction"] == pytest.approx(0.7 / 3.0, abs=1e-3)


def test_missing_inputs_are_null() -> None:
    m = compute_metrics(straight())
    assert m["max_abs_torque_nm"] is None and m["mpc_updates"] == 0 and m["flight_time_fraction"] is None
    assert m["estimator_velocity_rms_error_mps"] is None and m["mpc_solve_ms"]["p50"] is None


def test_bad_shapes_refused() -> None:
    s = straight()
    with pytest.raises(ValueError, match="cmd"):
        RunSeries(t=s.t, pos=s.pos, quat_wxyz=s.quat_wxyz, vel_world=s.vel_world, cmd=s.cmd[:-1])
    with pytest.raises(ValueError, match="tau"):
        RunSeries(t=s.t, pos=s.pos, quat_wxyz=s.quat_wxyz, vel_world=s.vel_world, cmd=s.cmd,
                  tau_t=np.zeros(3), tau=np.zeros((4, 10)))


def test_window_mean_helper() -> None:
    t = np.arange(11) * 0.1
    mean, full = centred_window_mean(t, t.copy(), 0.2)
    assert mean[5] == pytest.approx(0.5) and mean[0] == pytest.approx(0.05)
    assert full.tolist() == [False] + [True] * 9 + [False]


def test_non_finite_samples_are_skipped_and_counted() -> None:
    """A NaN/inf joint speed, torque, ground-truth or estimate sample is skipped (no metric is inf) and
    counted in non_finite_samples."""
    n = 3001
    base = straight()
    qd = np.zeros((n, 10))
    qd[100, 3], qd[200, 0] = math.inf, math.nan
    tau = np.ones((n, 10))
    tau[5, 5] = -math.inf
    pos = base.pos.copy()
    pos[50, 0] = math.nan
    s = RunSeries(t=base.t, pos=pos, quat_wxyz=base.quat_wxyz, vel_world=base.vel_world, cmd=base.cmd,
                  qd_t=base.t, qd=qd, tau_t=base.t, tau=tau, est_t=base.t[:10],
                  est_vel=np.full((10, 3), math.nan))
    m = compute_metrics(s)
    assert m["non_finite_samples"] == 2 + 1 + 1 + 10
    assert m["max_abs_joint_speed_radps"] == 0.0 and m["max_abs_torque_nm"] == 1.0
    assert m["estimator_velocity_rms_error_mps"] is None
    assert all(v is None or not isinstance(v, float) or math.isfinite(v) for v in m.values())
    assert compute_metrics(base)["non_finite_samples"] == 0
