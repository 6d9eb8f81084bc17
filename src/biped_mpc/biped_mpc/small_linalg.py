"""numpy.linalg.solve and cholesky without their per-call overhead, for the controller's small systems.

np.linalg.solve on a 3x3 or 12x12 system spends most of its ~10 us in argument checks and an errstate
context; the computation itself is one call of numpy's LAPACK gufunc (dgesv). `solve` calls that gufunc
directly, so its result is the same bits as np.linalg.solve's; a singular or non-finite system (the gufunc
returns NaN, with numpy's invalid-value warning, instead of raising) is passed to np.linalg.solve, which
raises LinAlgError as before.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from biped_core.arrays import FloatArray, all_finite

_gufuncs: Any
try:  # numpy >= 2: the private module holding the gufuncs np.linalg.solve calls
    from numpy.linalg import _umath_linalg as _gufuncs
except ImportError:  # pragma: no cover - another numpy layout: the public function
    _gufuncs = None


def solve(a: FloatArray, b: FloatArray) -> FloatArray:
    """x with a x = b for float64 a (n, n) and b (n,) or (n, m): np.linalg.solve(a, b), bit for bit."""
    if _gufuncs is None or a.dtype != np.float64 or b.dtype != np.float64:
        return cast(FloatArray, np.linalg.solve(a, b))
    fn: Any = _gufuncs.solve1 if b.ndim == 1 else _gufuncs.solve
    x = fn(a, b, signature="dd->d")  # (no errstate context: it alone costs what the solve does)
    if not all_finite(x):
        return cast(FloatArray, np.linalg.solve(a, b))
    return cast(FloatArray, x)


def cholesky(a: FloatArray) -> FloatArray:
    """Lower L with L L^T = a for float64 a (n, n) (its lower triangle is read): np.linalg.cholesky(a), bit
    for bit; a matrix that is not positive definite (the gufunc returns NaN) goes to np.linalg.cholesky,
    which raises LinAlgError."""
    if _gufuncs is None or a.dtype != np.float64:
        return cast(FloatArray, np.linalg.cholesky(a))
    low = _gufuncs.cholesky_lo(a, signature="d->d")  # (no errstate, as in solve)
    if not np.isfinite(low).all():
        return cast(FloatArray, np.linalg.cholesky(a))
    return cast(FloatArray, low)
