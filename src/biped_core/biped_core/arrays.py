"""Array types of the annotations: `FloatArray` is what every numeric vector and matrix of the controller
and the simulator is (float64, any shape; the docstrings give the shape, e.g. `(3,)`, `(n_x, n_x)`).

mypy (mypy.ini, strict on the core) checks the dtype; the shape is not part of the type.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
"""float64 array of any shape."""

BoolArray = npt.NDArray[np.bool_]
"""bool array of any shape (e.g. contact flags per foot and horizon step)."""

IntArray = npt.NDArray[np.intp]
"""Index array (numpy's default integer) of any shape, e.g. a permutation of the joints."""

_sum = np.add.reduce  # ndarray.sum without its Python wrapper (axis None: all elements)


def all_finite(a: FloatArray) -> bool:
    """np.isfinite(a).all() for a float array: the sum of the elements is finite when they all are (one
    reduction instead of two calls), and only a non-finite sum (some element non-finite, or an overflow)
    checks element by element."""
    return math.isfinite(_sum(a, None)) or bool(np.isfinite(a).all())
