"""Demonstrations to several final targets with a shared shape (seed Fig. 4a, target experiment).

The optimal controller of :func:`promp.datasets.via_point_demos`, for several final targets
with one intermediate via-point whose height moves with the target. Its feedback gains are
shared; its feed-forward terms are computed for all targets at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from promp._validation import check_array, check_int, check_rng, check_scalar
from promp.datasets._arguments import check_grid, check_noise, check_position, check_stds
from promp.datasets._optimal_control import optimal_control_demos
from promp.demonstrations import Demonstrations

__all__ = ["target_demos"]


def target_demos(
    targets: ArrayLike,
    *,
    n_per_target: int = 5,
    via_time: float = 0.5,
    via_offset: ArrayLike = 1.0,
    via_target_gain: float = 0.5,
    duration: float = 1.0,
    dt: float = 0.01,
    start: ArrayLike = 0.0,
    start_std: ArrayLike = 0.0,
    start_velocity_std: ArrayLike = 0.0,
    control_noise: ArrayLike = 0.05,
    via_weight: float = 1.0e6,
    goal_weight: float = 1.0e6,
    final_velocity_weight: float = 1.0e4,
    control_cost: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> Demonstrations:
    """Optimal-control demonstrations to several final targets with a shared shape (Fig. 4a).

    Every demonstration goes from ``start`` through one intermediate via-point to its target
    ``g``, at rest. The via-point, at ``via_time``, lies at height

        start + via_offset + via_target_gain * (g - start)

    so the shape (a bump of height ``via_offset`` over a line that tilts with the target) is
    shared and moves smoothly with the target. The controller is that of
    :func:`via_point_demos`; its feedback gains are shared, its feed-forward terms are computed
    for all targets at once.

    Parameters
    ----------
    targets : array (n_targets,) or (n_targets, n_dofs)
        Final positions. A 1-D array means one DoF.
    n_per_target : int, default 5
        Demonstrations per target; demonstration ``i`` goes to target ``i // n_per_target``.
    via_time : float, default 0.5
        Time of the intermediate via-point, in ``(0, duration)``.
    via_offset : float or array (n_dofs,), default 1.0
        Height of the via-point above the straight start-target line.
    via_target_gain : float, default 0.5
        How much the via-point moves with the target.
    duration, dt : float
        Horizon and time step in seconds, as in :func:`via_point_demos`.
    start, start_std, start_velocity_std : float or array (n_dofs,)
        Mean start position and the standard deviations of the start, as in
        :func:`via_point_demos`.
    control_noise : float or array (n_dofs, n_dofs), default 0.05
        ``Sigma_u``, as in :func:`via_point_demos`.
    via_weight, goal_weight, final_velocity_weight, control_cost : float
        The cost weights, as in :func:`via_point_demos`; the goal cost is always on
        (``goal_weight > 0``).
    rng : numpy.random.Generator, int or None
        Seed or generator for the start states and the control noise.

    Returns
    -------
    Demonstrations
        ``n_targets * n_per_target`` demonstrations, grouped by target, with ``targets``
        (n_demos, n_dofs), the per-demonstration ``via_positions`` and the ``controls``.

    Raises
    ------
    ValueError, TypeError
        As in :func:`via_point_demos`, and for ``targets`` that are not 1-D or 2-D.

    References
    ----------
    Seed paper Fig. 4a.

    Examples
    --------
    >>> demos = target_demos([-0.5, 0.0, 0.5], n_per_target=4, rng=1)
    >>> demos.n_demos, demos.targets[:, 0].tolist()[::4]
    (12, [-0.5, 0.0, 0.5])
    >>> final = np.stack(demos.positions)[:, -1, 0]
    >>> bool(np.allclose(final, demos.targets[:, 0], atol=0.05))
    True
    """
    goals = check_array(targets, "targets", ndim=(1, 2))
    if goals.ndim == 1:
        goals = goals[:, None]
    n_dofs = goals.shape[1]
    n_per_target = check_int(n_per_target, "n_per_target", low=1)
    duration, dt, n_steps = check_grid(duration, dt)
    via_time = check_scalar(
        via_time, "via_time", low=0.0, high=duration, low_inclusive=False, high_inclusive=False
    )
    start_arr = check_position(start, "start", n_dofs)
    offset = check_position(via_offset, "via_offset", n_dofs)
    gain = check_scalar(via_target_gain, "via_target_gain")
    via_step = round(via_time / dt)
    if not 1 <= via_step < n_steps:
        raise ValueError(
            f"`via_time` must lie on a step strictly between 0 and `duration` (dt={dt}), "
            f"got {via_time!r}"
        )
    via_steps = np.array([via_step], dtype=np.int64)
    via_targets = (start_arr + offset + gain * (goals - start_arr))[:, None, :]
    which = np.repeat(np.arange(goals.shape[0]), n_per_target)
    return optimal_control_demos(
        n_dofs=n_dofs,
        dt=dt,
        n_steps=n_steps,
        via_steps=via_steps,
        via_targets=via_targets,
        goals=goals,
        which=which,
        via_weight=check_scalar(via_weight, "via_weight", low=0.0, low_inclusive=False),
        goal_weight=check_scalar(goal_weight, "goal_weight", low=0.0, low_inclusive=False),
        final_velocity_weight=check_scalar(final_velocity_weight, "final_velocity_weight", low=0.0),
        control_cost=check_scalar(control_cost, "control_cost", low=0.0, low_inclusive=False),
        start=start_arr,
        start_std=check_stds(start_std, "start_std", n_dofs),
        start_velocity_std=check_stds(start_velocity_std, "start_velocity_std", n_dofs),
        noise=check_noise(control_noise, n_dofs),
        rng=check_rng(rng),
    )
