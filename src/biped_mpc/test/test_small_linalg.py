"""small_linalg.solve and cholesky: numpy.linalg's bits, and its errors."""

import numpy as np
import pytest
from biped_mpc.small_linalg import cholesky, solve


@pytest.mark.parametrize("n,m", [(3, None), (5, None), (12, 12), (12, 3)])
def test_solve_is_numpy_solve_bit_for_bit(n: int, m: int | None) -> None:
    rng = np.random.default_rng(n)
    for _ in range(200):
        a = rng.normal(size=(n, n)) + n * np.eye(n)
        b = rng.normal(size=n if m is None else (n, m))
        assert np.array_equal(solve(a, b), np.linalg.solve(a, b))


def test_singular_system_raises_as_numpy_does() -> None:
    with pytest.raises(np.linalg.LinAlgError), pytest.warns(RuntimeWarning):
        solve(np.zeros((3, 3)), np.ones(3))


@pytest.mark.parametrize("n", [3, 50, 100])
def test_cholesky_is_numpy_cholesky_bit_for_bit(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(20):
        g = rng.normal(size=(n, n))
        a = g @ g.T + 1e-3 * np.eye(n)
        low = cholesky(a)
        assert np.array_equal(low, np.linalg.cholesky(a))
        assert np.allclose(low @ low.T, a) and np.all(np.triu(low, 1) == 0.0)


def test_indefinite_matrix_raises_as_numpy_does() -> None:
    with pytest.raises(np.linalg.LinAlgError), pytest.warns(RuntimeWarning):
        cholesky(np.diag([1.0, -1.0, 2.0]))
