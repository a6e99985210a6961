"""Checks of the arguments the synthetic generators share (private to :mod:`promp.datasets`).

Each returns a cleaned float64 value or raises an error naming the parameter, through the
helpers of :mod:`promp._validation`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from promp._validation import (
    check_array,
    check_covariance,
    check_scalar,
    check_sequence,
    check_std,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Relative tolerance for "duration is a whole number of steps".
_GRID_RTOL = 1e-9


def check_grid(duration: Any, dt: Any) -> tuple[float, float, int]:
    duration = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
    dt = check_scalar(dt, "dt", low=0.0, low_inclusive=False, high=duration)
    ratio = duration / dt
    n_steps = round(ratio)
    if abs(ratio - n_steps) > _GRID_RTOL * max(ratio, 1.0):
        raise ValueError(
            f"`duration` must be a whole number of steps `dt`, got duration / dt = {ratio!r}"
        )
    return duration, dt, n_steps


def scalar_or_array(x: Any, name: str, ndim: tuple[int, ...]) -> FloatArray:
    # check_array returns at least 1-D arrays (np.ascontiguousarray), so restore a scalar's 0-D.
    arr = check_array(x, name, ndim=ndim)
    return arr.reshape(()) if np.ndim(x) == 0 else arr


def check_stds(x: Any, name: str, n: int) -> FloatArray:
    if np.ndim(x) == 0 and not isinstance(x, (str, bytes)) and x is not None:
        x = np.full(n, x)
    return check_std(x, name, n)


def check_position(x: Any, name: str, n_dofs: int) -> FloatArray:
    arr = scalar_or_array(x, name, (0, 1))
    if arr.ndim == 0:
        return np.full(n_dofs, float(arr))
    if arr.shape != (n_dofs,):
        raise ValueError(f"`{name}` must be a scalar or have length {n_dofs}, got {arr.shape}")
    return arr


def check_noise(x: Any, n_dofs: int) -> FloatArray:
    arr = scalar_or_array(x, "control_noise", (0, 2))
    if arr.ndim == 0:
        if arr < 0:
            raise ValueError(f"`control_noise` must be >= 0, got {float(arr)!r}")
        return float(arr) * np.eye(n_dofs)
    return check_covariance(arr, "control_noise", n_dofs)


def check_via_points(
    via_points: Any, n_dofs: int, dt: float, n_steps: int, name: str = "via_points"
) -> tuple[IntArray, FloatArray]:
    """``(time, position)`` pairs -> step indices (n_via,) and positions (n_via, n_dofs)."""
    if isinstance(via_points, np.ndarray):
        if via_points.ndim != 2 or via_points.shape[1] != 2:
            raise ValueError(
                f"`{name}` as an array must have shape (n_via, 2), got {via_points.shape}"
            )
        via_points = list(via_points)
    items = check_sequence(via_points, name)
    steps = np.empty(len(items), dtype=np.int64)
    positions = np.empty((len(items), n_dofs))
    duration = n_steps * dt
    for i, item in enumerate(items):
        if isinstance(item, (str, bytes)) or not isinstance(item, (Sequence, np.ndarray)):
            raise TypeError(
                f"`{name}[{i}]` must be a (time, position) pair, got {type(item).__name__}"
            )
        if len(item) != 2:
            raise ValueError(
                f"`{name}[{i}]` must be a (time, position) pair, got {len(item)} items"
            )
        t = check_scalar(item[0], f"{name}[{i}] time", low=0.0, low_inclusive=False, high=duration)
        # Snap to the grid: the cost acts on the state at a step.
        steps[i] = min(max(round(t / dt), 1), n_steps)
        positions[i] = check_position(item[1], f"{name}[{i}] position", n_dofs)
    if np.unique(steps).size != steps.size:
        raise ValueError(f"`{name}` must have distinct times on the grid of step dt={dt}")
    order = np.argsort(steps)
    return steps[order], positions[order]
