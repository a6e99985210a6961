"""The stochastic optimal controller behind the via-point and target demonstrations (private).

Shared by :mod:`promp.datasets.viapoint`, :mod:`promp.datasets.targets` and (through the first)
:mod:`promp.datasets.combination`: the finite-horizon tracking LQR and the batched simulation of
its demonstrations in the plant's loop (:func:`promp.plant.simulate_policy`).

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

import numpy as np
from numpy.typing import NDArray

from promp import plant
from promp._linalg import psd_factor
from promp.demonstrations import Demonstrations

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


# ----------------------------------------------------------------------------------------------
# The optimal controller


def tracking_lqr(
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


def optimal_control_demos(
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
    gains, feedforward = tracking_lqr(a, b, control_cost * dt * np.eye(n_dofs), quadratic, linear)

    # The randomness in order: the start states, then the noise of every step (drawn by the loop).
    start_noise = rng.standard_normal((n_demos, n_state))
    x0 = np.empty((n_demos, n_state))
    x0[:, :n_dofs] = start + start_noise[:, :n_dofs] * start_std
    x0[:, n_dofs:] = start_noise[:, n_dofs:] * start_velocity_std
    ff = feedforward[which]  # (n_demos, N, n_dofs)

    def policy(k: int, x: FloatArray) -> FloatArray:
        return -x @ gains[k].T - ff[:, k]

    run = plant.simulate_policy(
        policy, x0, n_steps, dt, noise_factor=psd_factor(noise / dt, rank_tol=0.0), rng=rng
    )
    states, controls = run.states, run.controls

    times: FloatArray = dt * np.arange(n_steps + 1, dtype=np.float64)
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
