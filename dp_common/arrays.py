"""The array type every dp_* module annotates with: float64 numpy arrays of any shape; and the
small pieces the one-vessel float paths share (a matrix as rows of floats, rows times a vector)."""

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Rows = tuple[tuple[float, ...], ...]  # a matrix as rows of Python floats


def float_rows(m: ArrayLike) -> Rows:
    """The matrix m as a tuple of rows of Python floats."""
    return tuple(map(tuple, np.asarray(m, float).tolist()))


def rows_times(rows: Rows, w0: float, w1: float, w2: float) -> list[float]:
    """rows (m, 3) times the vector (w0, w1, w2), each row summed left to right."""
    return [row[0] * w0 + row[1] * w1 + row[2] * w2 for row in rows]
