"""Simplified dynamics (Li & Nguyen eq. (1)-(12)) against hand-computed cases and scipy's matrix
exponential."""

import numpy as np
import pytest
from biped_mpc.dynamics import (
    N_STATE,
    ModelSpec,
    continuous_a,
    continuous_b,
    discretize,
    rot_z,
    skew,
    wrench_map,
)
from scipy.linalg import expm

MASS = 11.84  # kg
INERTIA = np.diag([0.0443, 0.0535, 0.0214])  # kg m^2, body frame
I_XX, I_YY, I_ZZ = 0.0443, 0.0535, 0.0214
# left foot 0.1 m ahead, 0.05 m to the left, 0.5 m below the CoM; right foot mirrored in y
R_FEET = np.array([[0.1, 0.05, -0.5], [0.1, -0.05, -0.5]])


def test_a_c_yaw_zero_blocks():
    a = continuous_a(0.0)
    expected = np.zeros((N_STATE, N_STATE))
    expected[0:3, 6:9] = np.eye(3)  # Theta_dot = omega
    expected[3:6, 9:12] = np.eye(3)  # p_dot = v
    expected[11, 12] = -1.0  # v_z_dot = -g
    np.testing.assert_array_equal(a, expected)


def test_a_c_yaw_quarter_turn():
    a = continuous_a(np.pi / 2)
    # R_z(pi/2)^T maps world omega (1, 0, 0) to yaw-frame (0, -1, 0): roll_dot = omega_y, pitch_dot = -omega_x
    np.testing.assert_allclose(a[0:3, 6:9], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    rest = a.copy()
    rest[0:3, 6:9] = 0.0
    np.testing.assert_array_equal(rest, continuous_a(0.0) - np.pad(np.eye(3), ((0, 10), (6, 4))))


def _state_rows(b: np.ndarray) -> None:
    """Inputs never act directly on Theta, p or g (eq. (9))."""
    np.testing.assert_array_equal(b[0:6], 0.0)
    np.testing.assert_array_equal(b[12], 0.0)


def test_b_c_model2_unit_vertical_force_yaw_zero():
    spec = ModelSpec(2)
    b = continuous_b(spec, MASS, INERTIA, 0.0, R_FEET, np.zeros(2))
    _state_rows(b)
    col = b[:, 2]  # left F_z
    # r x e_z = (r_y, -r_x, 0) = (0.05, -0.1, 0)
    np.testing.assert_allclose(col[6:9], [0.05 / I_XX, -0.1 / I_YY, 0.0], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(col[9:12], [0.0, 0.0, 1.0 / MASS], rtol=1e-14, atol=1e-15)
    col = b[:, 6 + 0]  # right F_x: r x e_x = (0, r_z, -r_y) = (0, -0.5, 0.05)
    np.testing.assert_allclose(col[6:9], [0.0, -0.5 / I_YY, 0.05 / I_ZZ], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(col[9:12], [1.0 / MASS, 0.0, 0.0], rtol=1e-14, atol=1e-15)
    # a pure moment: omega_dot = I^-1 M
    np.testing.assert_allclose(b[6:9, 3:6], np.diag([1 / I_XX, 1 / I_YY, 1 / I_ZZ]), rtol=1e-14)
    np.testing.assert_array_equal(b[9:12, 3:6], 0.0)


def test_b_c_trunk_yawed_quarter_turn_swaps_world_inertia():
    spec = ModelSpec(2)
    b = continuous_b(spec, MASS, INERTIA, np.pi / 2, R_FEET, np.zeros(2))
    # I_G = R_z I R_z^T = diag(I_yy, I_xx, I_zz) at yaw pi/2 (eq. (10))
    np.testing.assert_allclose(b[6:9, 2], [0.05 / I_YY, -0.1 / I_XX, 0.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b[6:9, 3:6], np.diag([1 / I_YY, 1 / I_XX, 1 / I_ZZ]), rtol=1e-12, atol=1e-12)


def test_b_c_model3_moments_in_foot_yaw_frame():
    spec = ModelSpec(3)
    for foot_yaw, my_world, mz_world in [(0.0, [0, 1, 0], [0, 0, 1]), (np.pi / 2, [-1, 0, 0], [0, 0, 1])]:
        b = continuous_b(spec, MASS, INERTIA, 0.0, R_FEET, np.array([foot_yaw, 0.0]))
        _state_rows(b)
        assert b.shape == (N_STATE, 10)
        inv_i = np.diag([1 / I_XX, 1 / I_YY, 1 / I_ZZ])
        np.testing.assert_allclose(b[6:9, 3], inv_i @ np.array(my_world, float), atol=1e-12)  # left M_y
        np.testing.assert_allclose(b[6:9, 4], inv_i @ np.array(mz_world, float), atol=1e-12)  # left M_z
        np.testing.assert_array_equal(b[9:12, 3:5], 0.0)
    # the right foot (yaw 0) is unaffected by the left foot's yaw
    np.testing.assert_allclose(b[6:9, 8], [0, 1 / I_YY, 0], atol=1e-12)


def test_model2_moment_rotated_by_foot_yaw():
    w = wrench_map(ModelSpec(2), 0.3)
    np.testing.assert_allclose(w[3:, 3:], rot_z(0.3), atol=1e-15)
    np.testing.assert_array_equal(w[:3, :3], np.eye(3))
    np.testing.assert_array_equal(w[3:, :3], 0.0)


def test_model1_toe_heel_lever_arms():
    spec = ModelSpec(1, l_toe=0.09, l_heel=0.05)
    b = continuous_b(spec, MASS, INERTIA, 0.0, R_FEET, np.zeros(2))
    _state_rows(b)
    inv_i = np.diag([1 / I_XX, 1 / I_YY, 1 / I_ZZ])
    r = R_FEET[0]
    # toe F_z at r + (0.09, 0, 0): moment (r_y, -(r_x + 0.09), 0)
    np.testing.assert_allclose(b[6:9, 2], inv_i @ [r[1], -(r[0] + 0.09), 0.0], rtol=1e-13)
    np.testing.assert_allclose(b[6:9, 5], inv_i @ [r[1], -(r[0] - 0.05), 0.0], rtol=1e-13)
    np.testing.assert_allclose(b[9:12, 2], [0, 0, 1 / MASS], rtol=1e-14)
    np.testing.assert_allclose(b[9:12, 5], [0, 0, 1 / MASS], rtol=1e-14)
    # foot yawed by pi/2: the toe lies 0.09 m along world +y
    b = continuous_b(spec, MASS, INERTIA, 0.0, R_FEET, np.array([np.pi / 2, 0.0]))
    np.testing.assert_allclose(b[6:9, 2], inv_i @ [r[1] + 0.09, -r[0], 0.0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b[6:9, 5], inv_i @ [r[1] - 0.05, -r[0], 0.0], rtol=1e-12, atol=1e-12)


def test_model1_toe_force_is_model3_moment_at_the_toe_cop_bound():
    """A vertical toe force of model 1 is, about the foot point, F_z plus M_y = -l_toe F_z: the CoP bound of
    models 2/3 (M_y >= -l_toe F_z) is exactly the toe."""
    w1 = wrench_map(ModelSpec(1), 0.0)
    wrench = w1 @ np.array([0, 0, 10.0, 0, 0, 0])
    np.testing.assert_allclose(wrench, [0, 0, 10.0, 0, -0.9, 0], atol=1e-14)
    wrench = w1 @ np.array([0, 0, 0, 0, 0, 10.0])
    np.testing.assert_allclose(wrench, [0, 0, 10.0, 0, 0.5, 0], atol=1e-14)


@pytest.mark.parametrize("model", [1, 2, 3])
@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.9])
def test_discretisation_matches_expm(model, yaw):
    spec = ModelSpec(model)
    rng = np.random.default_rng(model)
    r = rng.normal(scale=0.2, size=(2, 3))
    a = continuous_a(yaw)
    b = continuous_b(spec, MASS, INERTIA, yaw, r, rng.uniform(-3, 3, 2))
    dt = 0.03
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b
    e = expm(aug * dt)
    ad, bd = discretize(a, b, dt)
    np.testing.assert_allclose(ad, e[:n, :n], atol=1e-13)
    np.testing.assert_allclose(bd, e[:n, n:], atol=1e-12)
    np.testing.assert_allclose(np.linalg.matrix_power(a, 3), 0.0, atol=1e-15)  # the nilpotency used


def test_gravity_compensating_forces_keep_the_state():
    """Each foot carrying m g / 2 straight up, feet symmetric about the CoM: x_{k+1} = x_k exactly."""
    spec = ModelSpec(3)
    r = np.array([[0.0, 0.08, -0.5], [0.0, -0.08, -0.5]])
    ad, bd = discretize(continuous_a(0.4), continuous_b(spec, MASS, INERTIA, 0.4, r, np.zeros(2)), 0.03)
    x = np.zeros(N_STATE)
    x[3:6] = (0.2, -0.1, 0.5)
    x[12] = 9.81
    u = np.zeros(10)
    u[2] = u[7] = MASS * 9.81 / 2
    np.testing.assert_allclose(ad @ x + bd @ u, x, atol=1e-12)
    # without the legs the CoM falls g dt^2 / 2 and gains -g dt
    x1 = ad @ x
    assert x1[5] == pytest.approx(0.5 - 9.81 * 0.03**2 / 2, abs=1e-14)
    assert x1[11] == pytest.approx(-9.81 * 0.03, abs=1e-14)


def test_skew_is_cross_product():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b), atol=1e-15)
