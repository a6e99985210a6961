"""Small helpers shared by the modules of :mod:`promp.sim.table_tennis` (private)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._linalg import frozen_copy
from promp._validation import check_array

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _ro_any(a: NDArray[Any]) -> NDArray[Any]:
    """A read-only copy keeping the dtype (booleans and step indices)."""
    return frozen_copy(a, None)


def _vectors(x: ArrayLike, name: str, size: int = 3) -> FloatArray:
    """``(n, size)`` from ``(size,)`` or ``(n, size)``."""
    a = check_array(x, name, ndim=(1, 2))
    if a.shape[-1] != size:
        raise ValueError(f"`{name}` must have shape ({size},) or (n, {size}), got {a.shape}")
    return np.atleast_2d(a)
