"""Two via-point tasks whose combination passes all four via-points (seed Fig. 3b; the
combination experiment).

Two sets of via-point demonstrations (:func:`promp.datasets.via_point_demos`), each tight at
two different times and wide elsewhere, so that the product of the two learned primitives can
pass all four via-points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_int, check_rng
from promp._validation import frozen_copy as _frozen
from promp.datasets._arguments import check_grid, check_via_points
from promp.datasets.viapoint import via_point_demos
from promp.demonstrations import Demonstrations

__all__ = ["ViaPointTasks", "two_via_point_tasks"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ViaPointTasks:
    """Two via-point tasks and the four via-points their combination should pass (Fig. 3b).

    Parameters
    ----------
    first, second : Demonstrations
        The demonstrations of each task; each is tight at its own two via-points.
    via_times : ndarray, shape (4,)
        All four via-point times, sorted.
    via_positions : ndarray, shape (4, n_dofs)
        The positions at ``via_times``.
    """

    first: Demonstrations
    second: Demonstrations
    via_times: FloatArray
    via_positions: FloatArray


def two_via_point_tasks(
    n_demos: int = 20,
    *,
    first_via_points: Sequence[tuple[float, ArrayLike]] = ((0.2, 0.6), (0.8, -0.4)),
    second_via_points: Sequence[tuple[float, ArrayLike]] = ((0.4, 0.5), (0.6, 0.1)),
    duration: float = 1.0,
    dt: float = 0.01,
    n_dofs: int = 1,
    start: ArrayLike = 0.0,
    start_std: ArrayLike = 0.1,
    control_noise: ArrayLike = 20.0,
    via_weight: float = 1.0e6,
    control_cost: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> ViaPointTasks:
    """Two via-point tasks whose combination passes all four via-points (seed Fig. 3b).

    Each set is made by :func:`via_point_demos` with no goal (the end is free, at rest) and
    a large control noise, so each is tight at its own two via-points and wide elsewhere. The
    default via-points lie on one smooth curve, so each set's spread covers the other's
    via-points and the product of the two learned primitives can pass all four.

    Parameters
    ----------
    n_demos : int, default 20
        Demonstrations per task.
    first_via_points, second_via_points : sequence of (time, position)
        The via-points of each task, as in :func:`via_point_demos`; all times must differ.
    duration, dt : float
        Horizon and time step in seconds, as in :func:`via_point_demos`.
    n_dofs : int, default 1
        Number of degrees of freedom.
    start, start_std : float or array (n_dofs,)
        Mean start position and its standard deviation, as in :func:`via_point_demos`.
    control_noise : float or array (n_dofs, n_dofs), default 20.0
        ``Sigma_u``, as in :func:`via_point_demos`.
    via_weight, control_cost : float
        The cost weights, as in :func:`via_point_demos`.
    rng : numpy.random.Generator, int or None
        Seed or generator; it draws the first set, then the second.

    Returns
    -------
    ViaPointTasks
        ``first``, ``second`` and all four ``via_times`` (sorted) and ``via_positions``.

    Raises
    ------
    ValueError, TypeError
        As in :func:`via_point_demos`, and if the two tasks share a via-point time.

    References
    ----------
    Seed paper Sec. II-C (products of primitives) and Fig. 3b.

    Examples
    --------
    >>> tasks = two_via_point_tasks(20, rng=0)
    >>> tasks.via_times.tolist()
    [0.2, 0.4, 0.6, 0.8]
    >>> tasks.first.n_demos, tasks.second.n_demos
    (20, 20)
    """
    n_dofs = check_int(n_dofs, "n_dofs", low=1)
    duration, dt, n_steps = check_grid(duration, dt)
    first_steps, first_pos = check_via_points(
        first_via_points, n_dofs, dt, n_steps, name="first_via_points"
    )
    second_steps, second_pos = check_via_points(
        second_via_points, n_dofs, dt, n_steps, name="second_via_points"
    )
    steps = np.concatenate([first_steps, second_steps])
    if np.unique(steps).size != steps.size:
        raise ValueError("`first_via_points` and `second_via_points` must not share a time")
    generator = check_rng(rng)
    common: dict[str, Any] = {
        "goal": None,
        "duration": duration,
        "dt": dt,
        "n_dofs": n_dofs,
        "start": start,
        "start_std": start_std,
        "control_noise": control_noise,
        "via_weight": via_weight,
        "control_cost": control_cost,
        "rng": generator,
    }
    first = via_point_demos(n_demos, via_points=first_via_points, **common)
    second = via_point_demos(n_demos, via_points=second_via_points, **common)
    order = np.argsort(steps)
    return ViaPointTasks(
        first=first,
        second=second,
        via_times=_frozen(dt * steps[order]),
        via_positions=_frozen(np.concatenate([first_pos, second_pos])[order]),
    )
