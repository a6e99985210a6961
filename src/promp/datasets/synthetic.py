"""Synthetic demonstrations for the experiments of the seed paper (Paraschos et al. 2013, Sec. IV).

Four generators, each returning a :class:`Demonstrations` value:

- :func:`via_point_demos` (Fig. 2b): a finite-horizon stochastic optimal controller (discrete-time
  LQR with additive control noise, full state observed) drives the noisy double integrator of
  :mod:`promp.plant` through via-points. Because the optimal controller corrects deviations only
  where they matter for the cost (the minimum intervention principle, Todorov & Jordan 2002),
  the demonstrations' spread shrinks at the via-points and grows between them.
- :func:`target_demos` (Fig. 4a): the same controller for several final targets, with a shared
  shape (one intermediate via-point whose height moves with the target).
- :func:`rhythmic_demos` (Fig. 3a): periodic movements, a few Fourier harmonics of a phase ``z``
  that advances at a non-uniform speed, with per-demonstration amplitude, shape and phase
  variations. Positions and velocities are analytic.
- :func:`two_via_point_tasks` (Fig. 3b): two sets of via-point demonstrations, each tight at two
  different times and wide elsewhere, so that the product of the two learned primitives can pass
  all four via-points.

Shapes follow promp's convention, time first: a demonstration's positions and velocities are
``(n_steps, n_dofs)``, its times ``(n_steps,)``; a state is ``[q_1..q_D, qd_1..qd_D]``.

The optimal controller
----------------------
Time ``t_k = k dt`` for ``k = 0..N`` with ``N = duration / dt``. The plant is the exact ZOH double
integrator ``x_{k+1} = A x_k + B (u_k + eps_k)`` with ``eps_k ~ N(0, Sigma_u / dt)`` (seed, after
eq 18; :mod:`promp.plant`). The controller minimises the expected cost

    sum_v w_v |q_{k_v} - r_v|^2 + w_g |q_N - g|^2 + w_d |qd_N|^2 + sum_k r_u |u_k|^2 dt

(via-points ``(t_v, r_v)``, goal ``g``, control cost ``r_u``). With full state observation and
additive noise the optimal policy is the deterministic one (certainty equivalence):
``u_k = -K_k x_k - k_k``, from the backward Riccati recursion with the linear value-function term
(``V_k(x) = x' P_k x + 2 s_k' x + const``):

    S_k = r_u dt I + B' P_{k+1} B,   K_k = S_k^-1 B' P_{k+1} A,   k_k = S_k^-1 B' s_{k+1}
    P_k = Q_k + A' P_{k+1} (A - B K_k),   s_k = s^Q_k + (A - B K_k)' s_{k+1}

``K`` does not depend on the targets, so it is computed once; ``s`` and ``k`` are computed for all
target sets at once, and all demonstrations are simulated in one batched loop over time steps.

References
----------
A. Paraschos, C. Daniel, J. Peters and G. Neumann, "Probabilistic Movement Primitives", NIPS 2013.
E. Todorov and M. I. Jordan, "Optimal feedback control as a theory of motor coordination",
Nature Neuroscience 5(11), 2002.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp import plant
from promp._validation import (
    check_array,
    check_covariance,
    check_int,
    check_rng,
    check_scalar,
    check_sequence,
    check_std,
)
from promp.demonstrations import Demonstrations

__all__ = [
    "Demonstrations",
    "ViaPointTasks",
    "rhythmic_demos",
    "target_demos",
    "two_via_point_tasks",
    "via_point_demos",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Relative tolerance for "duration is a whole number of steps".
_GRID_RTOL = 1e-9


def _frozen(x: ArrayLike) -> FloatArray:
    arr = np.array(x, dtype=np.float64, copy=True)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class ViaPointTasks:
    """Two via-point tasks and the four via-points their combination should pass (Fig. 3b).

    Attributes
    ----------
    first, second : Demonstrations
        The demonstrations of each task; each is tight at its own two via-points.
    via_times : ndarray (4,)
        All four via-point times, sorted.
    via_positions : ndarray (4, n_dofs)
        The positions at ``via_times``.
    """

    first: Demonstrations
    second: Demonstrations
    via_times: FloatArray
    via_positions: FloatArray


# ----------------------------------------------------------------------------------------------
# Input parsing


def _check_grid(duration: Any, dt: Any) -> tuple[float, float, int]:
    duration = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
    dt = check_scalar(dt, "dt", low=0.0, low_inclusive=False, high=duration)
    ratio = duration / dt
    n_steps = round(ratio)
    if abs(ratio - n_steps) > _GRID_RTOL * max(ratio, 1.0):
        raise ValueError(
            f"`duration` must be a whole number of steps `dt`, got duration / dt = {ratio!r}"
        )
    return duration, dt, n_steps


def _scalar_or_array(x: Any, name: str, ndim: tuple[int, ...]) -> FloatArray:
    # check_array returns at least 1-D arrays (np.ascontiguousarray), so restore a scalar's 0-D.
    arr = check_array(x, name, ndim=ndim)
    return arr.reshape(()) if np.ndim(x) == 0 else arr


def _check_std(x: Any, name: str, n: int) -> FloatArray:
    if np.ndim(x) == 0 and not isinstance(x, (str, bytes)) and x is not None:
        x = np.full(n, x)
    return check_std(x, name, n)


def _check_position(x: Any, name: str, n_dofs: int) -> FloatArray:
    arr = _scalar_or_array(x, name, (0, 1))
    if arr.ndim == 0:
        return np.full(n_dofs, float(arr))
    if arr.shape != (n_dofs,):
        raise ValueError(f"`{name}` must be a scalar or have length {n_dofs}, got {arr.shape}")
    return arr


def _check_noise(x: Any, n_dofs: int) -> FloatArray:
    arr = _scalar_or_array(x, "control_noise", (0, 2))
    if arr.ndim == 0:
        if arr < 0:
            raise ValueError(f"`control_noise` must be >= 0, got {float(arr)!r}")
        return float(arr) * np.eye(n_dofs)
    return check_covariance(arr, "control_noise", n_dofs)


def _check_via_points(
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
        positions[i] = _check_position(item[1], f"{name}[{i}] position", n_dofs)
    if np.unique(steps).size != steps.size:
        raise ValueError(f"`{name}` must have distinct times on the grid of step dt={dt}")
    order = np.argsort(steps)
    return steps[order], positions[order]


# ----------------------------------------------------------------------------------------------
# The optimal controller


def _tracking_lqr(
    a: FloatArray,
    b: FloatArray,
    control_weight: FloatArray,
    quadratic: FloatArray,
    linear: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Finite-horizon LQR with linear state-cost terms, batched over target sets.

    Minimises ``sum_{k=0}^{N} x_k' Q_k x_k + 2 s^Q_k' x_k + sum_{k=0}^{N-1} u_k' R u_k`` for
    ``x_{k+1} = A x_k + B u_k``.

    Parameters
    ----------
    a, b : (n, n), (n, m)
    control_weight : (m, m)
        ``R``, symmetric positive definite.
    quadratic : (N + 1, n, n)
        ``Q_k``, symmetric positive semi-definite.
    linear : (n_batch, N + 1, n)
        ``s^Q_k`` for each target set.

    Returns
    -------
    gains : (N, m, n)
        ``K_k``, shared by all target sets.
    feedforward : (n_batch, N, m)
        ``k_k``; the optimal control is ``u_k = -K_k x_k - k_k``.
    """
    n_steps = quadratic.shape[0] - 1
    m = b.shape[1]
    gains = np.empty((n_steps, m, a.shape[0]))
    feedforward = np.empty((linear.shape[0], n_steps, m))
    p = quadratic[-1].copy()
    s = linear[:, -1].copy()
    for k in range(n_steps - 1, -1, -1):
        pb = p @ b
        big_s = control_weight + b.T @ pb
        rhs = np.concatenate([pb.T @ a, (s @ b).T], axis=1)
        # S is symmetric positive definite (R > 0), so the solve cannot fail.
        sol = np.linalg.solve(big_s, rhs)
        gain = sol[:, : a.shape[0]]
        gains[k] = gain
        feedforward[:, k] = sol[:, a.shape[0] :].T
        closed = a - b @ gain
        p = quadratic[k] + a.T @ p @ closed
        p = 0.5 * (p + p.T)
        s = linear[:, k] + s @ closed
    return gains, feedforward


def _psd_sqrt(cov: FloatArray) -> FloatArray:
    """``L`` with ``L L' = cov`` for a PSD (possibly singular) ``cov``."""
    vals, vecs = np.linalg.eigh(cov)
    return vecs * np.sqrt(np.clip(vals, 0.0, None))


def _optimal_control_demos(
    *,
    n_dofs: int,
    dt: float,
    n_steps: int,
    via_steps: IntArray,
    via_targets: FloatArray,
    goals: FloatArray | None,
    which: IntArray,
    via_weight: float,
    goal_weight: float,
    final_velocity_weight: float,
    control_cost: float,
    start: FloatArray,
    start_std: FloatArray,
    start_velocity_std: FloatArray,
    noise: FloatArray,
    rng: np.random.Generator,
) -> Demonstrations:
    """Simulate the LQR controller for demos whose target set is ``which`` (n_demos,).

    ``via_targets`` is (n_sets, n_via, n_dofs), ``goals`` (n_sets, n_dofs) or None.
    """
    n_sets = via_targets.shape[0]
    n_state = 2 * n_dofs
    n_demos = which.size
    a, b = plant.discrete_matrices(n_dofs, dt)
    quadratic = np.zeros((n_steps + 1, n_state, n_state))
    linear = np.zeros((n_sets, n_steps + 1, n_state))
    pos = np.arange(n_dofs)
    vel = pos + n_dofs
    for v, k in enumerate(via_steps):
        quadratic[k, pos, pos] += via_weight
        linear[:, k, :n_dofs] -= via_weight * via_targets[:, v]
    if goals is not None:
        quadratic[n_steps, pos, pos] += goal_weight
        linear[:, n_steps, :n_dofs] -= goal_weight * goals
    quadratic[n_steps, vel, vel] += final_velocity_weight
    gains, feedforward = _tracking_lqr(a, b, control_cost * dt * np.eye(n_dofs), quadratic, linear)

    # Draw all randomness up front (start states, then the noise of every step).
    start_noise = rng.standard_normal((n_demos, n_state))
    step_noise = rng.standard_normal((n_steps, n_demos, n_dofs))
    x = np.empty((n_steps + 1, n_demos, n_state))
    u = np.empty((n_steps, n_demos, n_dofs))
    x[0, :, :n_dofs] = start + start_noise[:, :n_dofs] * start_std
    x[0, :, n_dofs:] = start_noise[:, n_dofs:] * start_velocity_std
    noise_sqrt = _psd_sqrt(noise / dt)
    for k in range(n_steps):
        u[k] = -x[k] @ gains[k].T - feedforward[which, k]
        x[k + 1] = plant.step(x[k], u[k] + step_noise[k] @ noise_sqrt.T, dt)

    times: FloatArray = dt * np.arange(n_steps + 1, dtype=np.float64)
    states = np.moveaxis(x, 1, 0)
    controls = np.moveaxis(u, 1, 0)
    return Demonstrations(
        times=(times,) * n_demos,
        positions=tuple(states[:, :, :n_dofs]),
        velocities=tuple(states[:, :, n_dofs:]),
        controls=tuple(controls),
        control_noise=noise,
        via_times=times[via_steps],
        via_positions=via_targets[which],
        targets=None if goals is None else goals[which],
    )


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
    duration, dt, n_steps = _check_grid(duration, dt)
    via_steps, via_pos = _check_via_points(via_points, n_dofs, dt, n_steps)
    goals = None if goal is None else _check_position(goal, "goal", n_dofs)[None]
    return _optimal_control_demos(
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
        start=_check_position(start, "start", n_dofs),
        start_std=_check_std(start_std, "start_std", n_dofs),
        start_velocity_std=_check_std(start_velocity_std, "start_velocity_std", n_dofs),
        noise=_check_noise(control_noise, n_dofs),
        rng=check_rng(rng),
    )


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
    duration, dt, start, start_std, start_velocity_std, control_noise
        As in :func:`via_point_demos`.
    via_weight, goal_weight, final_velocity_weight, control_cost, rng
        As in :func:`via_point_demos`; the goal cost is always on (``goal_weight > 0``).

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
    duration, dt, n_steps = _check_grid(duration, dt)
    via_time = check_scalar(
        via_time, "via_time", low=0.0, high=duration, low_inclusive=False, high_inclusive=False
    )
    start_arr = _check_position(start, "start", n_dofs)
    offset = _check_position(via_offset, "via_offset", n_dofs)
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
    return _optimal_control_demos(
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
        start_std=_check_std(start_std, "start_std", n_dofs),
        start_velocity_std=_check_std(start_velocity_std, "start_velocity_std", n_dofs),
        noise=_check_noise(control_noise, n_dofs),
        rng=check_rng(rng),
    )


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
    duration, dt, n_dofs, start, start_std, control_noise, via_weight, control_cost, rng
        As in :func:`via_point_demos`. ``rng`` draws the first set, then the second.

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
    duration, dt, n_steps = _check_grid(duration, dt)
    first_steps, first_pos = _check_via_points(
        first_via_points, n_dofs, dt, n_steps, name="first_via_points"
    )
    second_steps, second_pos = _check_via_points(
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


# ----------------------------------------------------------------------------------------------
# Rhythmic movements

_DEFAULT_COEFFICIENTS = ((0.0, 1.0), (0.3, 0.0), (0.0, 0.2))


def rhythmic_demos(
    n_demos: int = 10,
    *,
    n_periods: int = 3,
    period: float = 1.0,
    dt: float = 0.01,
    n_dofs: int = 1,
    coefficients: ArrayLike | None = None,
    offset: ArrayLike = 0.0,
    amplitude_std: float = 0.1,
    coefficient_std: float = 0.05,
    phase_std: float = 0.02,
    period_std: float = 0.0,
    speed_modulation: float = 0.3,
    speed_peak: float = 0.25,
    rng: np.random.Generator | int | None = None,
) -> Demonstrations:
    """Periodic demonstrations with variability and a non-uniform phase speed (seed Fig. 3a).

    Demonstration ``i`` is, for each DoF ``d``,

        q_i,d(t) = offset_d + s_i f_i,d(z_i(t)),
        f_i,d(z) = sum_h a_i,d,h cos(2 pi h z) + b_i,d,h sin(2 pi h z),

    a 1-periodic function of the phase ``z`` (in periods). The phase advances at a speed that
    repeats every period and peaks once per period, a fraction ``p = speed_peak`` into it:

        u = t / T_i + phi_i,   z_i(t) = u + (m / 2 pi) (sin(2 pi (u - p)) + sin(2 pi p)),
        dz/dt = (1 + m cos(2 pi (u - p))) / T_i,

    so ``z`` is 0 at ``u = 0``, grows by exactly one per period ``T_i``, and ``dz/dt`` lies
    between ``(1 - m) / T_i`` and ``(1 + m) / T_i`` with its maximum at ``u = p`` (mod 1).
    Velocities are the analytic ``dq/dt = s_i f_i'(z) dz/dt``.

    Per demonstration: the amplitude ``s_i = 1 + amplitude_std * N(0, 1)``, the Fourier
    coefficients ``base + coefficient_std * N(0, 1)`` (shape), the phase offset
    ``phi_i = phase_std * N(0, 1)`` (in periods; ``z_i(0) = 0`` only if ``phi_i = 0``) and the
    period ``T_i = period * exp(period_std * N(0, 1))``. Each lasts ``n_periods * T_i``, sampled
    every ``dt`` from 0, so with ``period_std > 0`` the durations differ.

    Parameters
    ----------
    n_demos : int, default 10
    n_periods : int, default 3
    period : float, default 1.0
        Mean period ``T`` in seconds.
    dt : float, default 0.01
        Sampling step, at most ``period``.
    n_dofs : int, default 1
    coefficients : array (n_harmonics, 2) or (n_dofs, n_harmonics, 2), optional
        Base ``(a_h, b_h)`` for harmonics ``h = 1..n_harmonics``; a 2-D array is shared by all
        DoFs. Default ``((0, 1), (0.3, 0), (0, 0.2))``: ``sin(2 pi z) + 0.3 cos(4 pi z) +
        0.2 sin(6 pi z)``.
    offset : float or array (n_dofs,), default 0.0
        Mean position.
    amplitude_std, coefficient_std, phase_std, period_std : float
        The variabilities described above (>= 0).
    speed_modulation : float, default 0.3
        ``m`` in ``[0, 1)``; 0 gives a constant phase speed.
    speed_peak : float, default 0.25
        ``p``: the fraction of each period (in ``u``) at which ``dz/dt`` is largest.
    rng : numpy.random.Generator, int or None

    Returns
    -------
    Demonstrations
        With ``phase`` (``z_i(t)``) and ``phase_velocity`` (``dz/dt``).

    Raises
    ------
    ValueError
        For out-of-range counts, periods, steps, variabilities, ``speed_modulation`` outside
        ``[0, 1)``, or ``coefficients`` of the wrong shape.
    TypeError
        For non-numeric inputs.

    References
    ----------
    Seed paper Sec. II-A (rhythmic movements, von Mises basis), Sec. IV-B and Fig. 3a.

    Examples
    --------
    >>> demos = rhythmic_demos(5, n_periods=2, rng=0)
    >>> demos.n_demos, demos.positions[0].shape
    (5, (201, 1))
    >>> z = demos.phase[0]
    >>> bool(np.all(np.diff(z) > 0)), round(float(z[-1] - z[0]), 6)
    (True, 2.0)
    """
    n_demos = check_int(n_demos, "n_demos", low=1)
    n_periods = check_int(n_periods, "n_periods", low=1)
    period = check_scalar(period, "period", low=0.0, low_inclusive=False)
    dt = check_scalar(dt, "dt", low=0.0, low_inclusive=False, high=period)
    n_dofs = check_int(n_dofs, "n_dofs", low=1)
    if coefficients is None:
        coefficients = _DEFAULT_COEFFICIENTS
    coef = check_array(coefficients, "coefficients", ndim=(2, 3))
    if coef.ndim == 2:
        coef = np.broadcast_to(coef, (n_dofs, *coef.shape))
    if coef.shape[0] != n_dofs or coef.shape[2] != 2:
        raise ValueError(
            f"`coefficients` must have shape (n_harmonics, 2) or ({n_dofs}, n_harmonics, 2), "
            f"got {np.shape(coefficients)}"
        )
    offset_arr = _check_position(offset, "offset", n_dofs)
    amplitude_std = check_scalar(amplitude_std, "amplitude_std", low=0.0)
    coefficient_std = check_scalar(coefficient_std, "coefficient_std", low=0.0)
    phase_std = check_scalar(phase_std, "phase_std", low=0.0)
    period_std = check_scalar(period_std, "period_std", low=0.0)
    m = check_scalar(speed_modulation, "speed_modulation", low=0.0, high=1.0, high_inclusive=False)
    speed_peak = check_scalar(speed_peak, "speed_peak")
    generator = check_rng(rng)

    n_harmonics = coef.shape[1]
    scale = 1.0 + amplitude_std * generator.standard_normal(n_demos)
    demo_coef = coef + coefficient_std * generator.standard_normal((n_demos, *coef.shape))
    phi = phase_std * generator.standard_normal(n_demos)
    periods = period * np.exp(period_std * generator.standard_normal(n_demos))

    # One padded grid for all demos; each is cut to its own duration afterwards.
    n_steps = np.floor(n_periods * periods / dt + 1e-9).astype(np.int64) + 1
    t: FloatArray = dt * np.arange(int(n_steps.max()), dtype=np.float64)
    u = t[None, :] / periods[:, None] + phi[:, None]  # (n_demos, n_t)
    angle = 2.0 * np.pi * (u - speed_peak)
    z = u + m / (2.0 * np.pi) * (np.sin(angle) + np.sin(2.0 * np.pi * speed_peak))
    dz = (1.0 + m * np.cos(angle)) / periods[:, None]

    h = np.arange(1, n_harmonics + 1)
    arg = 2.0 * np.pi * z[:, :, None] * h  # (n_demos, n_t, n_harmonics)
    cos, sin = np.cos(arg), np.sin(arg)
    a = demo_coef[..., 0]  # (n_demos, n_dofs, n_harmonics)
    b = demo_coef[..., 1]
    f = np.einsum("ith,idh->itd", cos, a) + np.einsum("ith,idh->itd", sin, b)
    df = (
        2.0
        * np.pi
        * (np.einsum("ith,idh->itd", -sin, a * h) + np.einsum("ith,idh->itd", cos, b * h))
    )
    positions = offset_arr + scale[:, None, None] * f
    velocities = scale[:, None, None] * df * dz[:, :, None]
    cut = [slice(0, int(n)) for n in n_steps]
    return Demonstrations(
        times=tuple(t[c] for c in cut),
        positions=tuple(p[c] for p, c in zip(positions, cut, strict=True)),
        velocities=tuple(v[c] for v, c in zip(velocities, cut, strict=True)),
        phase=tuple(zi[c] for zi, c in zip(z, cut, strict=True)),
        phase_velocity=tuple(di[c] for di, c in zip(dz, cut, strict=True)),
    )
