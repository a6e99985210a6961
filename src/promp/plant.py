"""The linear plant of the seed's Section III: a multi-DoF double integrator, and its one loop.

State ``y = [q_1..q_D, qd_1..qd_D]``, control ``u = qdd`` (desired joint accelerations, realised on
a robot by inverse dynamics). Continuous time ``dy/dt = A y + B u`` (eq 16-17 in the limit); the
exact zero-order-hold discretisation over a step ``dt`` is

    q'  = q + dt qd + dt^2/2 u
    qd' = qd + dt u

The control noise is a Wiener-process increment (seed, after eq 18): ``u = u_ctrl + eps`` with
``eps ~ N(0, Sigma_u / dt)``, so its effect on the velocity has variance ``Sigma_u dt`` per step.
Everything here is vectorised over leading batch dimensions of ``y`` and ``u``.

:func:`simulate_policy` is the one closed-loop simulation of this plant: the ProMP controller,
the DMP baseline (:meth:`promp.DMP.as_controller`) and the optimal-control demonstration
generators of :mod:`promp.datasets` all run their policies through it. A time-varying linear
law given as a :class:`LinearPolicy` (the ProMP controller without sensor delay) runs fused,
one matrix product per step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._linalg import add_product, frozen_copy
from promp._validation import check_array, check_int, check_rng, check_scalar

FloatArray = NDArray[np.float64]

Policy = Callable[[int, FloatArray], ArrayLike]
"""``policy(k, y) -> u``: the control ``(n_rollouts, n_dofs)`` for the state batch ``y``."""

__all__ = [
    "LinearPolicy",
    "Policy",
    "PolicyRollouts",
    "continuous_matrices",
    "discrete_matrices",
    "simulate_policy",
    "step",
]


def continuous_matrices(n_dofs: int) -> tuple[FloatArray, FloatArray]:
    """The matrices ``A`` and ``B`` of the continuous double integrator ``dy/dt = A y + B u``.

    Parameters
    ----------
    n_dofs : int
        Number of degrees of freedom ``D``.

    Returns
    -------
    a : ndarray, shape (2 n_dofs, 2 n_dofs)
        ``[[0, I], [0, 0]]``.
    b : ndarray, shape (2 n_dofs, n_dofs)
        ``[[0], [I]]``.

    Examples
    --------
    >>> a, b = continuous_matrices(1)
    >>> a.tolist(), b.tolist()
    ([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    """
    eye = np.eye(n_dofs)
    zero = np.zeros((n_dofs, n_dofs))
    a = np.block([[zero, eye], [zero, zero]])
    b = np.vstack([zero, eye])
    return a, b


def discrete_matrices(n_dofs: int, dt: float) -> tuple[FloatArray, FloatArray]:
    """The matrices of the exact zero-order-hold discretisation ``y' = Ad y + Bd u``.

    Parameters
    ----------
    n_dofs : int
        Number of degrees of freedom ``D``.
    dt : float
        The step (s) over which ``u`` is held.

    Returns
    -------
    ad : ndarray, shape (2 n_dofs, 2 n_dofs)
        ``[[I, dt I], [0, I]]``.
    bd : ndarray, shape (2 n_dofs, n_dofs)
        ``[[dt^2 / 2 I], [dt I]]``.

    Examples
    --------
    >>> ad, bd = discrete_matrices(1, 0.1)
    >>> ad.tolist(), bd.round(6).tolist()
    ([[1.0, 0.1], [0.0, 1.0]], [[0.005], [0.1]])
    """
    eye = np.eye(n_dofs)
    zero = np.zeros((n_dofs, n_dofs))
    ad = np.block([[eye, dt * eye], [zero, eye]])
    bd = np.vstack([0.5 * dt * dt * eye, dt * eye])
    return ad, bd


def step(y: FloatArray, u: FloatArray, dt: float) -> FloatArray:
    """Advance states under accelerations held for one step (the exact zero-order hold).

    Parameters
    ----------
    y : ndarray, shape (..., 2 n_dofs)
        States ``[q, qd]``.
    u : ndarray, shape (..., n_dofs)
        Accelerations, broadcast with ``y``'s batch dimensions.
    dt : float
        The step (s).

    Returns
    -------
    ndarray, shape (..., 2 n_dofs)
        ``[q + dt qd + dt^2 / 2 u, qd + dt u]``.

    Examples
    --------
    >>> import numpy as np
    >>> step(np.array([0.0, 1.0]), np.array([2.0]), 0.5).tolist()
    [0.75, 2.0]
    """
    n = u.shape[-1]
    q, qd = y[..., :n], y[..., n:]
    return np.concatenate([q + dt * qd + 0.5 * dt * dt * u, qd + dt * u], axis=-1)


@dataclass(frozen=True, eq=False)
class PolicyRollouts:
    """Closed-loop rollouts of a policy on the plant (the result of :func:`simulate_policy`).

    The arrays are read-only views of time-major buffers (rollouts last in memory), shown
    rollout first.

    Parameters
    ----------
    states : ndarray, shape (n_rollouts, n_steps + 1, 2 n_dofs)
        ``[q, qd]`` at the start and after each step.
    controls : ndarray, shape (n_rollouts, n_steps, n_dofs)
        The policy's outputs ``u_k`` (the commanded accelerations, without the control noise).
    applied : ndarray, shape (n_rollouts, n_steps, n_dofs)
        The accelerations the plant received, ``u_k + eps_k``; the same array as ``controls``
        when the loop ran without noise.
    """

    states: FloatArray
    controls: FloatArray
    applied: FloatArray


@dataclass(frozen=True, eq=False)
class LinearPolicy:
    """The time-varying linear law ``u_k = K_k y_k + k_k``, a policy the loop runs fused.

    Callable as any :data:`Policy`; :func:`simulate_policy` recognises it and advances each
    step by one product with the closed-loop matrix instead of calling it.

    Parameters
    ----------
    gain : array_like, shape (n_steps, n_dofs, 2 n_dofs)
        ``K_k``.
    offset : array_like, shape (n_steps, n_dofs)
        ``k_k``.

    Raises
    ------
    ValueError
        If the shapes do not fit each other or the values are not finite.

    See Also
    --------
    simulate_policy : The loop that runs it.

    Examples
    --------
    >>> import numpy as np
    >>> law = LinearPolicy(np.full((5, 1, 2), -1.0), np.ones((5, 1)))
    >>> law(0, np.array([[1.0, 2.0]])).tolist()
    [[-2.0]]
    """

    gain: FloatArray
    offset: FloatArray

    def __post_init__(self) -> None:
        g = check_array(self.gain, "gain", ndim=3)
        m, d, s = g.shape
        if s != 2 * d:
            raise ValueError(f"`gain` must have shape (n_steps, n_dofs, 2 n_dofs), got {g.shape}")
        f = check_array(self.offset, "offset", shape=(m, d))
        object.__setattr__(self, "gain", frozen_copy(g))
        object.__setattr__(self, "offset", frozen_copy(f))

    def __call__(self, k: int, y: FloatArray) -> FloatArray:
        """``u = y K_k' + k_k`` for states ``y`` of shape ``(n_rollouts, 2 n_dofs)``."""
        out: FloatArray = y @ self.gain[k].T + self.offset[k]
        return out


_CHUNK = 1 << 17  # noise values per generator call (1 MB; 1 step per call measured slowest)


def simulate_policy(
    policy: Policy,
    initial_state: ArrayLike,
    n_steps: int,
    dt: float,
    *,
    noise_factor: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
    keep_controls: bool = True,
) -> PolicyRollouts:
    """Run a policy in closed loop on the noisy plant, vectorised over rollouts.

    For ``k = 0 .. n_steps - 1``: ``u_k = policy(k, y_k)`` for the whole batch of states, the
    control noise ``eps_k = z_k L_k'`` is added (``z_k`` a fresh ``(n_rollouts, n_dofs)``
    standard-normal draw, ``L_k L_k' = Sigma_u,k / dt``), and the states advance by the exact
    zero-order hold, ``y_{k+1} = Ad y_k + Bd (u_k + eps_k)`` (:func:`discrete_matrices`; the
    same map as :func:`step`, to rounding). The recursion is sequential in time; rollouts are
    batched. The noise is drawn and mapped through ``L_k`` for a few steps at a time, and the
    record is one time-major buffer, rollouts last, holding ``[y_k; u_k]`` per step, so that a
    step is one product on contiguous memory. For a :class:`LinearPolicy` the step is fused:
    ``[u_k; y_{k+1}] = [K_k; Ad + Bd K_k] y_k + [e_k; Bd e_k]``, ``e_k = k_k + eps_k``.

    The policy is called exactly once per step, in order, with the current states: a stateful
    policy (e.g. one that buffers past measurements to model a sensor delay, or integrates an
    observer) may keep its history between calls. ``y_k`` is a read-only view, valid during
    the call; copy it to keep it. A :class:`LinearPolicy` is not called.

    Parameters
    ----------
    policy : callable or LinearPolicy
        ``policy(k, y) -> u`` with ``y`` of shape ``(n_rollouts, 2 n_dofs)`` and ``u`` of shape
        ``(n_rollouts, n_dofs)`` (or broadcastable to it, e.g. one ``(n_dofs,)`` feed-forward
        control for all rollouts); a :class:`LinearPolicy` needs at least ``n_steps`` steps.
    initial_state : array_like, shape (n_rollouts, 2 n_dofs)
        The states ``y_0``.
    n_steps : int
        Number of steps, >= 1.
    dt : float
        The step (s), > 0.
    noise_factor : array_like, shape (n_dofs, n_dofs) or (n_steps, n_dofs, n_dofs), optional
        ``L`` (constant) or ``L_k`` (per step) with ``L_k L_k' = Sigma_u,k / dt``, the
        covariance of the acceleration noise. None: no noise and no draws.
    rng : numpy.random.Generator, int or None
        Seed or generator of the noise draws (``n_steps * n_rollouts * n_dofs`` standard
        normals in the order of one ``(n_rollouts, n_dofs)`` draw per step, so a generator
        shared with the caller continues its stream in order).
    keep_controls : bool, default True
        Keep the policy's outputs apart from the applied accelerations. False: the noise is
        added to them in place, and ``controls`` is the same array as ``applied`` (one buffer
        of ``(n_rollouts, n_steps, n_dofs)`` instead of two, which for many rollouts costs
        more in page faults than the loop's arithmetic).

    Returns
    -------
    PolicyRollouts
        ``states (n_rollouts, n_steps + 1, 2 n_dofs)``, ``controls`` and ``applied``
        ``(n_rollouts, n_steps, n_dofs)``.

    Raises
    ------
    TypeError
        If ``policy`` is not callable, or for arguments of the wrong kind.
    ValueError
        For an ``initial_state`` that is not 2-D with an even number of columns, a bad
        ``n_steps`` or ``dt``, a ``noise_factor`` of the wrong shape, or a policy output that
        does not fit ``(n_rollouts, n_dofs)`` (a :class:`LinearPolicy` of the wrong size).

    References
    ----------
    The plant of the seed's Section III (eq 16-18): ``eps ~ N(0, Sigma_u / dt)``.

    Examples
    --------
    A PD law on a 1-DoF plant, with a policy that sees the state one step late (a stateful
    policy keeping its own buffer):

    >>> import numpy as np
    >>> past = []
    >>> def delayed_pd(k, y):
    ...     past.append(y.copy())
    ...     q, qd = past[max(k - 1, 0)].T
    ...     return (-25.0 * (q - 1.0) - 10.0 * qd)[:, None]
    >>> run = simulate_policy(delayed_pd, np.zeros((3, 2)), 200, 0.01,
    ...                       noise_factor=[[0.1]], rng=0)
    >>> run.states.shape, run.controls.shape
    ((3, 201, 2), (3, 200, 1))
    >>> bool(np.all(np.abs(run.states[:, -1, 0] - 1.0) < 0.05))
    True
    """
    if not callable(policy):
        raise TypeError(f"`policy` must be callable as policy(k, y), got {type(policy).__name__}")
    y0 = check_array(initial_state, "initial_state", ndim=2)
    nr, s = y0.shape
    if s % 2:
        raise ValueError(
            f"`initial_state` must have 2 n_dofs columns [q, qd], got shape {y0.shape}"
        )
    d = s // 2
    n = check_int(n_steps, "n_steps", low=1)
    h = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
    fac: FloatArray | None = None
    if noise_factor is not None:
        fac = check_array(noise_factor, "noise_factor", ndim=(2, 3))
        if fac.shape[-2:] != (d, d) or (fac.ndim == 3 and fac.shape[0] != n):
            raise ValueError(
                f"`noise_factor` must have shape ({d}, {d}) or ({n}, {d}, {d}), got {fac.shape}"
            )
        fac = np.broadcast_to(fac, (n, d, d))  # L_k
    gen = check_rng(rng) if fac is not None else None
    if not isinstance(keep_controls, (bool, np.bool_)):
        raise TypeError(f"`keep_controls` must be a bool, got {type(keep_controls).__name__}")
    lin = policy if isinstance(policy, LinearPolicy) else None
    if lin is not None and (lin.gain.shape[0] < n or lin.gain.shape[1] != d):
        raise ValueError(
            f"`policy` must be a LinearPolicy of at least {n} steps and {d} DoFs, got gains of "
            f"shape {lin.gain.shape}"
        )

    ad, bd = discrete_matrices(d, h)
    w = s + d
    rec = np.empty((n + 1, w, nr))  # rec[k] = [y_k; u_k], rollouts last
    slab = rec.reshape((n + 1) * w, nr)  # [u_k; y_{k+1}] = slab[k w + s : (k + 1) w + s]
    rec[0, :s] = y0.T
    controls = np.empty((n, d, nr)) if fac is not None and keep_controls else None
    seen = rec.view()
    seen.flags.writeable = False  # the policy sees read-only views of the record
    plant_map = np.hstack([ad, bd])  # y_{k+1} = [Ad, Bd] [y_k; u_k]
    if lin is not None:
        loop_map = np.ascontiguousarray(np.concatenate([lin.gain[:n], ad + bd @ lin.gain[:n]], 1))
        # Bd e = [dt^2/2 e; dt e]: [e; Bd e] is e times (1, dt^2/2, dt), one broadcast product
        bd_coef = np.array([1.0, bd[0, 0], bd[d, 0]])[:, None, None]
    chunk = max(1, min(n, _CHUNK // (nr * d)))
    z = np.empty((chunk, nr, d)) if gen is not None else None
    e = np.empty((chunk, d, nr)) if lin is not None else None
    for k0 in range(0, n, chunk):
        c = min(chunk, n - k0)
        # the state-independent part of `c` steps at once: the noise e = L z (the draw order
        # of one (n_rollouts, n_dofs) draw per step), fused with the offset and through Bd
        noise = rec[k0 : k0 + c, s:] if e is None else e[:c]
        if gen is not None and z is not None and fac is not None:
            gen.standard_normal(out=z[:c])
            np.matmul(fac[k0 : k0 + c], np.swapaxes(z[:c], 1, 2), out=noise)
            if lin is not None:
                noise += lin.offset[k0 : k0 + c, :, None]
        elif lin is not None:
            noise[...] = lin.offset[k0 : k0 + c, :, None]
        if lin is not None:
            part = slab[k0 * w + s : (k0 + c) * w + s].reshape(c, 3, d, nr)
            np.multiply(noise[:, None], bd_coef, out=part)
        for k in range(k0, k0 + c):  # sequential in time; rollouts are batched
            if lin is not None:  # [u_k; y_{k+1}] += [K_k; Ad + Bd K_k] y_k
                add_product(slab[k * w + s : (k + 1) * w + s], loop_map[k], rec[k, :s])
                continue
            out = policy(k, seen[k, :s].T)
            u = rec[k, s:].T if controls is None else controls[k].T
            try:
                if gen is None or controls is not None:
                    u[...] = out  # broadcasts a shared (n_dofs,) control
                else:
                    u += out  # onto the noise already in the record
            except (ValueError, TypeError):
                raise ValueError(
                    f"`policy` must return controls of shape {(nr, d)} (or broadcastable to "
                    f"it), got {np.shape(out)} at step {k}"
                ) from None
            if controls is not None:
                rec[k, s:] += controls[k]
            np.matmul(plant_map, rec[k], out=rec[k + 1, :s])
    if lin is not None and controls is not None:  # the law's outputs, noise-free
        np.matmul(lin.gain[:n], rec[:n, :s], out=controls)
        controls += lin.offset[:n, :, None]
    rec.flags.writeable = False
    if controls is not None:
        controls.flags.writeable = False  # before the views, which inherit the flag
    applied = rec[:n, s:].transpose(2, 0, 1)
    shown = applied if controls is None else controls.transpose(2, 0, 1)
    return PolicyRollouts(states=rec[:, :s].transpose(2, 0, 1), controls=shown, applied=applied)
