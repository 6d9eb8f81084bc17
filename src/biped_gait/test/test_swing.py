"""Swing trajectory and foot placement (Li & Nguyen eq. (29))."""

import numpy as np
import pytest
from biped_gait.swing import FootPlacementConfig, SwingConfig, foot_placement, swing_samples, swing_trajectory

P0 = np.array([0.10, 0.08, 0.02])
P1 = np.array([0.25, 0.03, 0.095])  # onto a 0.075 m step
DUR = 0.15  # s


@pytest.mark.parametrize("p1", [P1, np.array([0.25, 0.03, 0.02]), np.array([0.0, 0.1, -0.05])])
def test_endpoints_and_zero_velocity(p1):
    cfg = SwingConfig()
    p, v = swing_trajectory(P0, p1, 0.0, DUR, cfg)
    np.testing.assert_allclose(p, P0, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    p, v = swing_trajectory(P0, p1, 1.0, DUR, cfg)
    np.testing.assert_allclose(p, p1, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)  # touch-down with zero vertical (and horizontal) speed


def test_apex_height_reached_at_apex_phase():
    cfg = SwingConfig(apex_height=0.10, apex_phase=0.4)
    top = max(P0[2], P1[2]) + 0.10
    # the trajectory runs over the first (1 - land_early) of the swing, so its apex is at 0.4 of that
    p, v = swing_trajectory(P0, P1, 0.4 * (1 - cfg.land_early), DUR, cfg)
    assert p[2] == pytest.approx(top, abs=1e-15)
    assert v[2] == pytest.approx(0.0, abs=1e-12)
    zs = [swing_trajectory(P0, P1, s, DUR, cfg)[0][2] for s in np.linspace(0, 1, 1001)]
    assert max(zs) == pytest.approx(top, abs=1e-12)
    assert min(zs) >= P0[2] - 1e-12  # never below the liftoff height on the way
    # the toe clears a 0.075 m riser: higher than the step top well before touch-down
    assert swing_trajectory(P0, P1, 0.2, DUR, cfg)[0][2] > P1[2]


def test_foot_rests_on_target_for_the_last_land_early_share():
    cfg = SwingConfig(land_early=0.1)
    for s in (0.9, 0.95, 1.0):
        p, v = swing_trajectory(P0, P1, s, DUR, cfg)
        np.testing.assert_allclose(p, P1, atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
    assert swing_trajectory(P0, P1, 0.85, DUR, cfg)[0][2] > P1[2] + 1e-4  # still descending before


def test_velocity_matches_finite_differences():
    cfg = SwingConfig()
    h = 1e-6
    for s in np.linspace(0.01, 0.99, 37):
        _, v = swing_trajectory(P0, P1, s, DUR, cfg)
        plus = swing_trajectory(P0, P1, s + h, DUR, cfg)[0]
        minus = swing_trajectory(P0, P1, s - h, DUR, cfg)[0]
        np.testing.assert_allclose(v, (plus - minus) / (2 * h * DUR), atol=1e-6)


def test_horizontal_path_is_minimum_jerk():
    cfg = SwingConfig()
    p, _ = swing_trajectory(P0, P1, 0.5 * (1 - cfg.land_early), DUR, cfg)
    np.testing.assert_allclose(p[:2], (P0[:2] + P1[:2]) / 2, atol=1e-15)


def test_foot_placement_formula():
    cfg = FootPlacementConfig(velocity_gain=0.1, max_offset=0.25)
    hip = np.array([1.0, -0.1, 0.45])
    v = np.array([0.5, -0.2, 0.1])
    v_cmd = np.array([0.4, 0.0, 0.0])
    p = foot_placement(hip, v, v_cmd, 0.15, 0.02, cfg)
    # p_hip + v T/2 + k (v - v_cmd), z the liftoff height
    expected = [1.0 + 0.5 * 0.075 + 0.1 * 0.1, -0.1 - 0.2 * 0.075 + 0.1 * (-0.2), 0.02]
    np.testing.assert_allclose(p, expected, atol=1e-15)


def test_foot_placement_centrifugal_term():
    """Turning left (wz > 0) at 0.5 m/s forward, the feet land (h / g) v wz outward (to the right, -y):
    k_c (h / g) v x omega; nothing without a yaw-rate command."""
    cfg = FootPlacementConfig(velocity_gain=0.1, max_offset=0.25, centrifugal_gain=1.0)
    hip = np.array([1.0, -0.1, 0.45])
    v = np.array([0.5, 0.0, 0.0])
    straight = foot_placement(hip, v, v, 0.15, 0.0, cfg)
    turning = foot_placement(hip, v, v, 0.15, 0.0, cfg, yaw_rate_cmd=1.0, height=0.5)
    np.testing.assert_allclose(turning - straight, [0.0, -0.5 / 9.81 * 0.5 * 1.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(foot_placement(hip, v, v, 0.15, 0.0, cfg, 0.0, 0.5), straight)
    half = foot_placement(hip, v, v, 0.15, 0.0, FootPlacementConfig(centrifugal_gain=0.5), 1.0, 0.5)
    assert half[1] - straight[1] == pytest.approx(0.5 * (turning[1] - straight[1]), abs=1e-15)


def test_foot_placement_clamped():
    cfg = FootPlacementConfig(velocity_gain=0.1, max_offset=0.25)
    hip = np.array([1.0, -0.1, 0.45])
    p = foot_placement(hip, np.array([5.0, -4.0, 0.0]), np.zeros(3), 0.15, 0.0, cfg)
    np.testing.assert_allclose(p, [1.25, -0.35, 0.0], atol=1e-15)
    p = foot_placement(hip, np.array([5.0, 0.1, 0.0]), np.array([5.0, 0.1, 0.0]), 0.15, 0.0, cfg)
    np.testing.assert_allclose(p, [1.25, -0.1 + 0.0075, 0.0], atol=1e-15)


def test_bad_configs_refused():
    with pytest.raises(ValueError):
        SwingConfig(apex_phase=0.95)
    with pytest.raises(ValueError):
        FootPlacementConfig(max_offset=0.0)


@pytest.mark.parametrize("blend", ["cubic", "quintic"])
def test_acceleration_is_the_velocity_derivative(blend):
    """swing_acceleration is d/dt of swing_trajectory's velocity (central differences, away from the kinks of
    z at the apex and of the land-early hold)."""
    from biped_gait.swing import swing_acceleration

    cfg = SwingConfig(horizontal_blend=blend)
    h = 1e-6
    for phase in np.linspace(0.02, 0.85, 30):
        if abs(phase / (1 - cfg.land_early) - cfg.apex_phase) < 0.01:
            continue
        a = swing_acceleration(P0, P1, phase, DUR, cfg)
        v0 = swing_trajectory(P0, P1, phase - h, DUR, cfg)[1]
        v1 = swing_trajectory(P0, P1, phase + h, DUR, cfg)[1]
        np.testing.assert_allclose(a, (v1 - v0) / (2 * h * DUR), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(swing_acceleration(P0, P1, 0.95, DUR, cfg), 0.0)  # holding the target


def test_flight_gaits_land_on_time():
    """Hop and run swing without the early landing (it would eat the flight); walking keeps it."""
    from biped_gait.swing import swing_config_for_gait

    cfg = SwingConfig(land_early=0.05)
    assert swing_config_for_gait(cfg, "walk") == cfg  # (cached: an equal config, maybe not this object)
    for gait in ("hop", "run"):
        flight = swing_config_for_gait(cfg, gait)
        assert flight.land_early == 0.0 and flight.apex_height == cfg.apex_height


def test_apex_hold_keeps_the_foot_at_the_apex_then_descends_to_the_target():
    cfg = SwingConfig(apex_phase=0.3, apex_hold=0.2)
    span = 1 - cfg.land_early
    top = max(P0[2], P1[2]) + cfg.apex_height
    for s in (0.3, 0.35, 0.4, 0.4999):
        p, v = swing_trajectory(P0, P1, s * span, DUR, cfg)
        assert p[2] == pytest.approx(top, abs=1e-12) and v[2] == 0.0
    assert swing_trajectory(P0, P1, 0.6 * span, DUR, cfg)[0][2] < top - 1e-4  # descending
    p, v = swing_trajectory(P0, P1, 1.0, DUR, cfg)
    np.testing.assert_allclose(p, P1, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    h = 1e-6  # the velocity is the position's derivative on the descent as well
    for s in np.linspace(0.52, 0.9, 9):
        _, v = swing_trajectory(P0, P1, s, DUR, cfg)
        fd = (swing_trajectory(P0, P1, s + h, DUR, cfg)[0] - swing_trajectory(P0, P1, s - h, DUR, cfg)[0])
        np.testing.assert_allclose(v, fd / (2 * h * DUR), atol=1e-6)
    with pytest.raises(ValueError):
        SwingConfig(apex_phase=0.5, apex_hold=0.5)


@pytest.mark.parametrize("cfg", [SwingConfig(), SwingConfig(apex_hold=0.2), SwingConfig(land_early=0.0),
                                 SwingConfig(horizontal_blend="quintic")])
def test_swing_samples_are_the_swing_trajectory_at_each_sample(cfg):
    """The planner's batch evaluation is swing_trajectory elementwise (to round-off), at every phase
    including the ends, the apex and outside [0, 1]."""
    rng = np.random.default_rng(3)
    n = 300
    p0, p1 = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    phases = np.concatenate([rng.uniform(-0.1, 1.1, n - 4), [0.0, 1.0, cfg.apex_phase,
                                                             cfg.apex_phase + cfg.apex_hold]])
    pos, vel = swing_samples(p0, p1, phases, DUR, cfg)
    for i in range(n):
        p, v = swing_trajectory(p0[i], p1[i], float(phases[i]), DUR, cfg)
        np.testing.assert_allclose(pos[i], p, rtol=0, atol=1e-14)
        np.testing.assert_allclose(vel[i], v, rtol=0, atol=1e-12)
