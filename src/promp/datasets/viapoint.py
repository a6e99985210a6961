"""Via-point demonstrations by a stochastic optimal controller (seed Fig. 2b, the via-point task).

A finite-horizon stochastic optimal controller (discrete-time LQR with additive control noise,
full state observed, see :mod:`promp.datasets._optimal_control`) drives the noisy double
integrator of :mod:`promp.plant` through via-points. Because the optimal controller corrects
deviations only where they matter for the cost (the minimum intervention principle, Todorov &
Jordan 2002), the demonstrations' spread shrinks at the via-points and grows between them.
Shapes are time first: positions and velocities ``(n_steps, n_dofs)``, times ``(n_steps,)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from promp._validation import check_int, check_rng, check_scalar
from promp.datasets._arguments import (
    check_grid,
    check_noise,
    check_position,
    check_stds,
    check_via_points,
)
from promp.datasets._optimal_control import optimal_control_demos
from promp.demonstrations import Demonstrations

__all__ = ["via_point_demos"]


def via_point_demos(
    n_demos: int = 20,
    *,
    via_points: Sequence[tuple[float, ArrayLike]] = ((0.3, 1.0), (0.65, -0.5)),
    goal: ArrayLike | None = 0.5,
    duration: float = 1.0,
    dt: float = 0.01,
    n_dofs: int = 1,
    start: ArrayLike = 0.0,
    start_std: ArrayLike = 0.0,
    start_velocity_std: ArrayLike = 0.0,
    control_noise: ArrayLike = 20.0,
    via_weight: float = 1.0e6,
    goal_weight: float = 1.0e6,
    final_velocity_weight: float = 1.0e4,
    control_cost: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> Demonstrations:
    """Demonstrations of a via-point task by a stochastic optimal controller (seed Fig. 2b).

    A finite-horizon LQR (the backward Riccati recursion with a linear value term, see the module
    docstring) drives the noisy double integrator of :mod:`promp.plant` from ``start`` through
    the via-points to ``goal``. Under noise the optimal feedback controller corrects deviations
    only where the cost needs it, so the spread of the demonstrations is small at the via-points
    and the goal and large between them (the minimum intervention principle).

    Parameters
    ----------
    n_demos : int, default 20
        Number of demonstrations (all simulated at once).
    via_points : sequence of (time, position), or array (n_via, 2)
        ``time`` in ``(0, duration]`` (snapped to the nearest step), ``position`` a scalar (all
        DoFs) or an ``(n_dofs,)`` array. Costs ``via_weight * |q(time) - position|^2``.
    goal : float or array (n_dofs,) or None, default 0.5
        Final position, cost ``goal_weight * |q(duration) - goal|^2``; None for no final
        position cost.
    duration, dt : float
        Horizon and time step in seconds; ``duration`` must be a whole number of steps.
    n_dofs : int, default 1
        Number of degrees of freedom.
    start : float or array (n_dofs,), default 0.0
        Mean initial position; the initial velocity has mean 0.
    start_std, start_velocity_std : float or array (n_dofs,), default 0.0
        Standard deviations of the (independent Gaussian) initial positions and velocities.
    control_noise : float or array (n_dofs, n_dofs), default 20.0
        ``Sigma_u`` (a scalar means ``Sigma_u * I``): the noise on the acceleration is
        ``N(0, Sigma_u / dt)``, so the velocity's variance grows by ``Sigma_u * dt`` per step.
    via_weight, goal_weight : float
        Weights (> 0, >= 0) of the via-point and final position costs.
    final_velocity_weight : float, default 1e4
        Weight (>= 0) of ``|qd(duration)|^2``.
    control_cost : float, default 1.0
        ``r_u > 0`` of the control cost ``r_u * sum_k |u_k|^2 dt``.
    rng : numpy.random.Generator, int or None
        Seed or generator for the start states and the control noise.

    Returns
    -------
    Demonstrations
        ``n_demos`` demonstrations of ``duration / dt + 1`` steps, with ``controls`` (the
        commanded accelerations), ``control_noise``, ``via_times`` (snapped to the grid and
        sorted), ``via_positions`` (in that order) and ``targets`` (the goal, if given).

    Raises
    ------
    ValueError
        For out-of-range counts, weights, times or noise, via-points on the same step, or a
        ``duration`` that is not a whole number of steps.
    TypeError
        For non-numeric inputs or malformed via-points.

    References
    ----------
    Seed paper Sec. IV and Fig. 2b; the plant of eq 16-18. Todorov and Jordan (2002).

    Examples
    --------
    >>> demos = via_point_demos(20, rng=0)
    >>> demos.n_demos, demos.positions[0].shape, demos.controls[0].shape
    (20, (101, 1), (100, 1))
    >>> q = np.stack(demos.positions)[:, :, 0]
    >>> bool(q[:, 30].std() < 0.2 * q[:, 48].std())
    True
    """
    n_demos = check_int(n_demos, "n_demos", low=1)
    n_dofs = check_int(n_dofs, "n_dofs", low=1)
    duration, dt, n_steps = check_grid(duration, dt)
    via_steps, via_pos = check_via_points(via_points, n_dofs, dt, n_steps)
    goals = None if goal is None else check_position(goal, "goal", n_dofs)[None]
    return optimal_control_demos(
        n_dofs=n_dofs,
        dt=dt,
        n_steps=n_steps,
        via_steps=via_steps,
        via_targets=via_pos[None],
        goals=goals,
        which=np.zeros(n_demos, dtype=np.int64),
        via_weight=check_scalar(via_weight, "via_weight", low=0.0, low_inclusive=False),
        goal_weight=check_scalar(goal_weight, "goal_weight", low=0.0),
        final_velocity_weight=check_scalar(final_velocity_weight, "final_velocity_weight", low=0.0),
        control_cost=check_scalar(control_cost, "control_cost", low=0.0, low_inclusive=False),
        start=check_position(start, "start", n_dofs),
        start_std=check_stds(start_std, "start_std", n_dofs),
        start_velocity_std=check_stds(start_velocity_std, "start_velocity_std", n_dofs),
        noise=check_noise(control_noise, n_dofs),
        rng=check_rng(rng),
    )
