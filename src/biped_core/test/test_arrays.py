"""biped_core.arrays.all_finite: np.isfinite(a).all(), with one reduction on the usual path."""

import numpy as np
from biped_core.arrays import all_finite


def test_all_finite_is_isfinite_all() -> None:
    """all_finite agrees with np.isfinite(a).all(), an overflowing sum of finite elements included."""
    rng = np.random.default_rng(0)
    big = np.finfo(float).max
    cases = [rng.normal(size=(12, 12)), rng.normal(size=10), np.array([big, big]),
             np.array([-big, -big, 1.0])]
    for bad in (np.nan, np.inf, -np.inf):
        a = rng.normal(size=(2, 6))
        a[1, 3] = bad
        cases.append(a)
    cases.append(np.array([np.inf, -np.inf]))  # a NaN sum
    for a in cases:
        assert all_finite(a) == bool(np.isfinite(a).all())
