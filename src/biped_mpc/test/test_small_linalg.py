"""small_linalg.solve: np.linalg.solve's bits, and its errors."""

import numpy as np
import pytest
from biped_mpc.small_linalg import solve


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
