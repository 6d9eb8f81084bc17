"""Array types of the annotations: `FloatArray` is what every numeric vector and matrix of the controller
and the simulator is (float64, any shape; the docstrings give the shape, e.g. `(3,)`, `(n_x, n_x)`).

mypy (mypy.ini, strict on the core) checks the dtype; the shape is not part of the type.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
"""float64 array of any shape."""

BoolArray = npt.NDArray[np.bool_]
"""bool array of any shape (e.g. contact flags per foot and horizon step)."""

IntArray = npt.NDArray[np.intp]
"""Index array (numpy's default integer) of any shape, e.g. a permutation of the joints."""
