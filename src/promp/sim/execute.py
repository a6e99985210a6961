"""Run a ProMP feedback controller on the simulated 7-DoF arm, and measure how it behaves.

The chain is: demonstrations -> :meth:`promp.ProMP.fit` -> :meth:`promp.ProMP.trajectory` on a
uniform grid -> :meth:`promp.FeedbackController.from_trajectory` -> :func:`execute_on_arm`. At
each control instant ``t_k`` the arm's measured joint state ``y_k = [q, qd]`` goes into the
controller's per-step call, the desired acceleration ``u_k = K_k y_k + k_k + eps_k`` (seed
eq. 18, ``eps_k ~ N(0, Sigma_u,k / dt)``) comes out, and :class:`promp.sim.ArmSimulator` turns
it into joint torques by inverse dynamics (``mujoco.mj_inverse`` with the discrete-inverse flag).
Both runners use ``acceleration_profile="zoh"``, with which the arm's states at the control
instants are those of the exactly discretised double integrator of :mod:`promp.plant` for which
the controller was designed, so the arm reproduces the distribution as :func:`promp.simulate`
does. :func:`execute_on_arm` draws the initial states and the control noise in the same order
as :func:`promp.simulate`: with the same seed its rollouts equal the double-integrator rollouts
path by path, to rounding, as long as no joint limit is touched.

:func:`replay_mean_feedforward` is the comparison: the mean's accelerations played open loop,
so a push is never undone. The feedback controller returns a pushed state into the
distribution at the pace of the distribution's own temporal correlation, a property of the
demonstrations rather than a tuning knob: the closed loop reproduces the one-step conditionals
``p(y_{t+1} | y_t)``, so each step multiplies a deviation, in whitened coordinates, by
(approximately) the matrix of canonical correlations between consecutive states; deviations
die out only as fast as the distribution decorrelates. :func:`arm_demonstrations` makes strokes
whose variability has a set correlation time (the stationary response of a critically damped
second-order system to white noise, a Matern-3/2 process). A primitive learned from
demonstrations that differ only in slowly varying features (start, goal) follows a push
instead of correcting it; and fast decorrelation means large accelerations, hence large
torques (most of them the control noise ``eps``).

Shapes are time first, states ``[q_1..q_7, qd_1..qd_7]``. MuJoCo is needed only to run the arm
(the optional extra ``promp[sim]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._linalg import frozen_copy as _ro
from promp._linalg import psd_factor, symmetrize
from promp._validation import check_array, check_int, check_rng, check_scalar
from promp.control import ControllerRunner, FeedbackController, uniform_dt
from promp.demonstrations import Demonstrations
from promp.sim.arm import ArmSimulator, Policy, Push
from promp.trajectory import TrajectoryDistribution

FloatArray = NDArray[np.float64]

__all__ = [
    "ARM_GOAL",
    "ARM_START",
    "ArmRollouts",
    "arm_demonstrations",
    "execute_on_arm",
    "position_deviation",
    "recovery_time",
    "replay_mean_feedforward",
]

# The nominal stroke of arm_demonstrations: start and goal joint positions (rad) and the
# amplitude of a sin^2 detour, all at least 0.9 rad inside the joint limits of arm7.xml.


ARM_START = _ro([0.2, -0.4, 0.1, -1.0, 0.3, 0.5, -0.2])
ARM_GOAL = _ro([0.9, 0.4, -0.5, -0.3, -0.4, -0.2, 0.8])
_ARM_DETOUR = _ro([0.3, -0.3, 0.2, 0.4, -0.3, 0.3, -0.4])


@dataclass(frozen=True)
class ArmRollouts:
    """Rollouts on the arm, time first.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
        Control instants (s), ``t[0]`` the grid's start.
    states : ndarray, shape (n_rollouts, n_steps, 2 n_dofs)
        Measured ``[q, qd]`` at the control instants.
    controls : ndarray, shape (n_rollouts, n_steps - 1, n_dofs)
        The commanded joint accelerations, control noise included (as
        :attr:`promp.Rollouts.controls`).
    torques : ndarray, shape (n_rollouts, n_steps - 1, n_dofs)
        Joint torques from the inverse dynamics, averaged over each control period (N m),
        pushes excluded.
    limit_distance : ndarray, shape (n_rollouts,)
        The smallest distance (rad) of any joint to its limit over the run; ``<= 0`` means the
        arm reached a limit, where it no longer follows the plant.
    """

    t: FloatArray
    states: FloatArray
    controls: FloatArray
    torques: FloatArray
    limit_distance: FloatArray

    @property
    def n_rollouts(self) -> int:
        """Number of rollouts."""
        return int(self.states.shape[0])

    @property
    def n_dofs(self) -> int:
        """Number of joints."""
        return int(self.torques.shape[-1])

    @property
    def positions(self) -> FloatArray:
        """Joint positions, shape (n_rollouts, n_steps, n_dofs)."""
        return self.states[..., : self.n_dofs]

    @property
    def velocities(self) -> FloatArray:
        """Joint velocities, shape (n_rollouts, n_steps, n_dofs)."""
        return self.states[..., self.n_dofs :]


def _matern32_paths(
    gen: np.random.Generator, n: int, n_steps: int, dt: float, ell: float
) -> tuple[FloatArray, FloatArray]:
    """Unit-variance Matern-3/2 paths ``(n, n_steps)`` and their derivatives, sampled exactly.

    State ``x = [e, de/dt]``, ``d2e/dt2 = -lam^2 e - 2 lam de/dt + noise``, ``lam = sqrt(3)/ell``:
    a critically damped oscillator whose stationary covariance of ``e`` is
    ``(1 + sqrt(3) tau / ell) exp(-sqrt(3) tau / ell)``.
    """
    lam = np.sqrt(3.0) / ell
    # Stationary covariance for unit position variance: diag(1, lam^2).
    p_inf = np.diag([1.0, lam * lam])
    e1 = np.exp(-lam * dt)
    # exp(A dt) for A = [[0, 1], [-lam^2, -2 lam]] (a repeated eigenvalue -lam)
    f = e1 * np.array([[1.0 + lam * dt, dt], [-lam * lam * dt, 1.0 - lam * dt]])
    q = symmetrize(p_inf - f @ p_inf @ f.T)
    root_q = psd_factor(q, rank_tol=0.0)
    x = gen.standard_normal((n, 2)) * np.sqrt(np.diag(p_inf))
    out = np.empty((n, n_steps, 2))
    for k in range(n_steps):  # a recursion in time; the demonstrations are vectorised
        out[:, k] = x
        x = x @ f.T + gen.standard_normal((n, 2)) @ root_q.T
    return out[..., 0], out[..., 1]


def arm_demonstrations(
    n_demos: int = 50,
    *,
    duration: float = 1.0,
    dt: float = 0.01,
    deviation_std: float = 0.05,
    correlation_time: float = 0.05,
    endpoint_std: float = 0.03,
    joint_correlation: float = 0.5,
    rng: np.random.Generator | int | None = None,
) -> Demonstrations:
    """Joint-space strokes of the 7-DoF arm with correlated, decorrelating variability.

    Each demonstration is a nominal stroke from :data:`ARM_START` to :data:`ARM_GOAL` (a
    minimum-jerk blend plus a ``sin^2`` detour), with a random start and goal
    (``endpoint_std``) and a random deviation that decorrelates over ``correlation_time``:
    per joint a stationary Matern-3/2 process (the response of a critically damped
    second-order system, natural frequency ``sqrt(3) / correlation_time``, to white noise)
    with standard deviation ``deviation_std``. Both are correlated across joints with
    correlation ``joint_correlation``. Positions and velocities are exact (no differencing).

    Parameters
    ----------
    n_demos : int, default 50
        Number of demonstrations, >= 2.
    duration : float, default 1.0
        Length (s), > 0.
    dt : float, default 0.01
        Sampling period (s), > 0, dividing ``duration``.
    deviation_std : float, default 0.05
        Standard deviation (rad) of the decorrelating deviation, >= 0.
    correlation_time : float, default 0.05
        Its length scale (s), > 0: the correlation at lag ``tau`` is
        ``(1 + sqrt(3) tau / ell) exp(-sqrt(3) tau / ell)``, 0.14 at ``tau = 2 ell``.
    endpoint_std : float, default 0.03
        Standard deviation (rad) of the start and goal offsets, >= 0.
    joint_correlation : float, default 0.5
        Correlation between any two joints' variations, in ``(-1/6, 1)``.
    rng : numpy.random.Generator or int or None
        Seed.

    Returns
    -------
    promp.Demonstrations
        ``times``, ``positions`` and ``velocities`` of the ``n_demos`` strokes.

    Raises
    ------
    ValueError, TypeError
        For a bad count, period, standard deviation or correlation.

    Examples
    --------
    >>> import numpy as np
    >>> from promp.sim.execute import arm_demonstrations
    >>> demos = arm_demonstrations(20, rng=0)
    >>> demos.n_demos, demos.positions[0].shape
    (20, (101, 7))
    >>> bool(np.max(np.abs(np.stack(demos.positions))) < 2.0)   # limits are >= 2.09 rad
    True
    """
    n = check_int(n_demos, "n_demos", low=2)
    total = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
    step = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
    n_int = round(total / step)
    if n_int < 2 or abs(n_int * step - total) > 1e-9 * total:
        raise ValueError(
            f"`dt` must divide `duration` into at least 2 steps, got dt={step!r}, "
            f"duration={total!r}"
        )
    dev = check_scalar(deviation_std, "deviation_std", low=0.0)
    ell = check_scalar(correlation_time, "correlation_time", low=0.0, low_inclusive=False)
    end = check_scalar(endpoint_std, "endpoint_std", low=0.0)
    d = ARM_START.shape[0]
    rho = check_scalar(
        joint_correlation,
        "joint_correlation",
        low=-1.0 / (d - 1),
        high=1.0,
        low_inclusive=False,
        high_inclusive=False,
    )
    gen = check_rng(rng)
    mix = np.linalg.cholesky((1.0 - rho) * np.eye(d) + rho * np.ones((d, d)))

    t = step * np.arange(n_int + 1)
    s = t / total
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / total
    detour = np.sin(np.pi * s) ** 2
    ddetour = np.pi / total * np.sin(2 * np.pi * s)
    start = ARM_START + end * gen.standard_normal((n, d)) @ mix.T  # (n, d)
    goal = ARM_GOAL + end * gen.standard_normal((n, d)) @ mix.T
    e, de = _matern32_paths(gen, n * d, t.shape[0], step, ell)
    e = np.einsum("ij,ntj->nti", mix, e.reshape(n, d, -1).transpose(0, 2, 1))
    de = np.einsum("ij,ntj->nti", mix, de.reshape(n, d, -1).transpose(0, 2, 1))
    span = (goal - start)[:, None, :]
    q = start[:, None, :] + span * blend[None, :, None] + _ARM_DETOUR * detour[:, None]
    qd = span * dblend[None, :, None] + _ARM_DETOUR * ddetour[:, None]
    q = q + dev * e
    qd = qd + dev * de
    return Demonstrations(
        times=tuple(t for _ in range(n)), positions=tuple(q), velocities=tuple(qd)
    )


def _check_simulator(simulator: ArmSimulator | None, n_dofs: int, dt: float) -> ArmSimulator:
    sim = ArmSimulator() if simulator is None else simulator
    if not isinstance(sim, ArmSimulator):
        raise TypeError(
            f"`simulator` must be a promp.sim.ArmSimulator or None, got {type(sim).__name__}"
        )
    if sim.n_dofs != n_dofs:
        raise ValueError(
            f"the controller has {n_dofs} DoFs but `simulator` has {sim.n_dofs} joints"
        )
    h = sim.timestep
    n_sub = round(dt / h)
    if n_sub < 2 or abs(n_sub * h - dt) > 1e-9 * dt:
        raise ValueError(
            f"the control period dt={dt!r} s must be an integer multiple >= 2 of the "
            f"simulator's timestep {h!r} s: evaluate the distribution on a grid with such a step"
        )
    return sim


def _check_initial(initial_state: ArrayLike, n: int | None, s: int) -> FloatArray:
    y0 = check_array(initial_state, "initial_state", ndim=(1, 2))
    if y0.shape[-1] != s or (n is not None and y0.ndim == 2 and y0.shape[0] != n):
        want = f"({s},)" + ("" if n is None else f" or ({n}, {s})")
        raise ValueError(f"`initial_state` must have shape {want}, got {y0.shape}")
    return y0


def _run_all(
    sim: ArmSimulator,
    t: FloatArray,
    y0: FloatArray,
    policies: Sequence[Policy],
    push: Push | Sequence[Push] | None,
) -> ArmRollouts:
    d = sim.n_dofs
    n_steps = t.shape[0] - 1
    dt = float(t[1] - t[0])
    jr = sim.joint_range
    runs = [
        sim.run(
            policy,
            q0=y[:d],
            qd0=y[d:],
            n_steps=n_steps,
            dt=dt,
            push=push,
            acceleration_profile="zoh",
        )
        for policy, y in zip(policies, y0, strict=True)
    ]  # MuJoCo is sequential: one run per rollout
    states = np.stack([r.states for r in runs])
    q = states[..., :d]
    dist_lim = np.minimum(q - jr[:, 0], jr[:, 1] - q).min(axis=(1, 2))
    return ArmRollouts(
        t=_ro(t),
        states=_ro(states),
        controls=_ro(np.stack([r.accelerations_desired for r in runs])),
        torques=_ro(np.stack([r.torques for r in runs])),
        limit_distance=_ro(dist_lim),
    )


def execute_on_arm(
    controller: FeedbackController,
    n_rollouts: int,
    *,
    simulator: ArmSimulator | None = None,
    push: Push | Sequence[Push] | None = None,
    rng: np.random.Generator | int | None = None,
    initial_state: ArrayLike | None = None,
    noise: bool = True,
) -> ArmRollouts:
    """Run the stochastic feedback controller on the MuJoCo arm.

    At each control instant the measured state goes through the controller's per-step call
    ``controller(k, y)`` and the drawn control noise ``eps_k ~ N(0, Sigma_u,k / dt)`` is added;
    the simulator realises the acceleration by inverse dynamics with
    ``acceleration_profile="zoh"``, so between pushes and joint limits the arm's control-instant
    states follow the plant the controller was designed for. Initial states and noise are drawn
    in the order of :func:`promp.simulate`: the same ``rng`` gives the same rollouts.

    Parameters
    ----------
    controller : promp.FeedbackController
        On a grid whose step is an integer multiple (>= 2) of the simulator's timestep.
    n_rollouts : int
        Number of rollouts, >= 1.
    simulator : promp.sim.ArmSimulator, optional
        Default: a fresh ``ArmSimulator()`` (the package's 7-DoF arm).
    push : promp.sim.Push or sequence of Push, optional
        Applied in every rollout, at times measured from ``controller.t[0]``.
    rng : numpy.random.Generator or int or None
        Seed for the initial states and the control noise.
    initial_state : array_like, shape (2 n_dofs,) or (n_rollouts, 2 n_dofs), optional
        Default: samples of the desired distribution at ``t[0]``. Must be within the joint
        limits.
    noise : bool, default True
        Add the control noise ``eps``. ``False`` runs the deterministic part ``K y + k`` (the
        noise is still drawn, so a seed gives the same initial states either way).

    Returns
    -------
    ArmRollouts
        ``states (n_rollouts, n_steps, 2 n_dofs)``, ``controls`` and ``torques``
        ``(n_rollouts, n_steps - 1, n_dofs)``, ``limit_distance (n_rollouts,)``.

    Raises
    ------
    TypeError
        If ``controller`` or ``simulator`` is of the wrong kind, or ``push`` is not a Push.
    ValueError
        On a bad ``n_rollouts``, a control period that is not a multiple of the timestep, an
        ``initial_state`` of the wrong shape or outside the joint limits.
    ImportError
        Without MuJoCo.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.sim.execute import arm_demonstrations, execute_on_arm
    >>> demos = arm_demonstrations(20, rng=0)
    >>> model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(15), times=demos.times)
    >>> ctl = promp.FeedbackController.from_trajectory(model.trajectory(np.linspace(0, 1, 21)))
    >>> runs = execute_on_arm(ctl, 2, rng=0)
    >>> runs.states.shape, runs.torques.shape
    ((2, 21, 14), (2, 20, 7))
    >>> ref = promp.simulate(ctl, 2, rng=0)   # the double integrator, same draws
    >>> bool(np.allclose(runs.states, ref.states, atol=1e-9))
    True
    """
    if not isinstance(controller, FeedbackController):
        raise TypeError(
            f"`controller` must be a promp.FeedbackController, got {type(controller).__name__}"
        )
    nr = check_int(n_rollouts, "n_rollouts", low=1)
    if not isinstance(noise, (bool, np.bool_)):
        raise TypeError(f"`noise` must be a bool, got {type(noise).__name__}")
    n, d, dt = controller.n_steps, controller.n_dofs, controller.dt
    s = 2 * d
    sim = _check_simulator(simulator, d, dt)
    y0_given = None if initial_state is None else _check_initial(initial_state, nr, s)
    gen = check_rng(rng)
    # The draws of promp.simulate, in its order: initial states, then (n-1, nr, d) noise.
    if y0_given is None:
        y0 = (
            controller.initial_mean
            + gen.standard_normal((nr, s)) @ psd_factor(controller.initial_cov, rank_tol=0.0).T
        )
    else:
        y0 = np.broadcast_to(y0_given, (nr, s))
    fac = controller._noise_factor()  # (n-1, d, d), simulate's factor
    eps = np.einsum("trd,ted->rte", gen.standard_normal((n - 1, nr, d)), fac)
    if not noise:
        eps = np.zeros_like(eps)

    lag = controller.sensor_delay

    def make_policy(e: FloatArray, y_start: FloatArray) -> Policy:
        if not lag:
            return lambda k, y: controller(k, y) + e[k]
        run, seen = ControllerRunner(controller, initial_state=y_start), []  # late readings

        def delayed(k: int, y: FloatArray) -> FloatArray:
            seen.append(np.array(y))
            return run.step(seen[k - lag] if k >= lag else None) + e[k]

        return delayed

    policies = [make_policy(e, y) for e, y in zip(eps, y0, strict=True)]
    return _run_all(sim, controller.t, y0, policies, push)


def replay_mean_feedforward(
    dist: TrajectoryDistribution,
    *,
    simulator: ArmSimulator | None = None,
    push: Push | Sequence[Push] | None = None,
    initial_state: ArrayLike | None = None,
) -> ArmRollouts:
    """Replay the distribution's mean open loop: feed-forward accelerations, no feedback.

    The commanded acceleration over ``[t_k, t_{k+1})`` is the mean's velocity difference
    ``(mu_qd[k+1] - mu_qd[k]) / dt``: on the ZOH plant it reproduces the mean velocity at every
    control instant exactly and the mean position up to the trapezoidal rule's error (well
    below a standard deviation for a smooth mean). Any deviation (a push, a different start)
    is never corrected.

    Parameters
    ----------
    dist : promp.TrajectoryDistribution
        Unbatched, on a uniform grid whose step is an integer multiple (>= 2) of the
        simulator's timestep.
    simulator : promp.sim.ArmSimulator, optional
        Default: a fresh ``ArmSimulator()``.
    push : promp.sim.Push or sequence of Push, optional
        Applied in every rollout.
    initial_state : array_like, shape (2 n_dofs,) or (n, 2 n_dofs), optional
        Start state(s); one rollout per row. Default: the mean at ``t[0]``.

    Returns
    -------
    ArmRollouts
        One rollout per initial state.

    Raises
    ------
    TypeError
        If ``dist`` is not a TrajectoryDistribution.
    ValueError
        If ``dist`` is batched, its grid not uniform or too coarse, or ``initial_state`` is of
        the wrong shape or outside the joint limits.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.sim.execute import arm_demonstrations, replay_mean_feedforward
    >>> demos = arm_demonstrations(20, rng=0)
    >>> model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(15), times=demos.times)
    >>> dist = model.trajectory(np.linspace(0, 1, 51))
    >>> run = replay_mean_feedforward(dist)
    >>> err = np.abs(run.positions[0] - dist.position_mean) / dist.position_std
    >>> bool(err.max() < 0.05)   # without a push the open-loop replay stays on the mean
    True
    """
    if not isinstance(dist, TrajectoryDistribution):
        raise TypeError(f"`dist` must be a promp.TrajectoryDistribution, got {type(dist).__name__}")
    if dist.batch_shape:
        raise ValueError("`dist` is batched; replay one member (e.g. a ProMP.unbatched(i))")
    t = dist.t
    dt = uniform_dt(t, min_steps=2, who="`dist`")
    d, s = dist.n_dofs, 2 * dist.n_dofs
    sim = _check_simulator(simulator, d, dt)
    y0 = dist.mean[0] if initial_state is None else _check_initial(initial_state, None, s)
    y0 = np.atleast_2d(y0)
    u = np.diff(dist.velocity_mean, axis=0) / dt  # (n-1, d)

    def policy(k: int, y: FloatArray) -> FloatArray:
        return u[k]

    return _run_all(sim, t, y0, [policy] * y0.shape[0], push)


def position_deviation(dist: TrajectoryDistribution, states: ArrayLike) -> FloatArray:
    """Joint-position deviations from the desired mean in units of the desired std.

    Parameters
    ----------
    dist : promp.TrajectoryDistribution
        Unbatched.
    states : array_like, shape (n_steps, 2 n_dofs) or (n_rollouts, n_steps, 2 n_dofs)
        On ``dist.t``.

    Returns
    -------
    ndarray, shape (n_rollouts, n_steps, n_dofs)
        ``(q - mu_q) / sigma_q``; a single trajectory becomes one rollout.

    Raises
    ------
    TypeError, ValueError
        For a wrong kind of ``dist``, a batched one, ``states`` of the wrong shape, or a zero
        desired standard deviation.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.sim.execute import position_deviation
    >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.zeros(5),
    ...                 weight_cov=np.eye(5), duration=1.0)
    >>> dist = p.trajectory(np.linspace(0, 1, 11))
    >>> y = dist.mean + np.concatenate([2 * dist.position_std, 0 * dist.velocity_std], axis=1)
    >>> np.round(position_deviation(dist, y)[0, :3, 0], 6)
    array([2., 2., 2.])
    """
    if not isinstance(dist, TrajectoryDistribution):
        raise TypeError(f"`dist` must be a promp.TrajectoryDistribution, got {type(dist).__name__}")
    if dist.batch_shape:
        raise ValueError("`dist` is batched; pass one member")
    n, d = dist.n_steps, dist.n_dofs
    y = check_array(states, "states", ndim=(2, 3))
    if y.shape[-2:] != (n, 2 * d):
        raise ValueError(
            f"`states` must have shape ({n}, {2 * d}) or (n_rollouts, {n}, {2 * d}), got {y.shape}"
        )
    std = dist.position_std
    if np.any(std <= 0):
        raise ValueError("`dist` has a zero position std at some step; deviations are undefined")
    y = y.reshape((-1, n, 2 * d))
    return (y[..., :d] - dist.position_mean) / std


def recovery_time(
    dist: TrajectoryDistribution,
    states: ArrayLike,
    *,
    after: float,
    level: float = 2.0,
) -> FloatArray:
    """Time from ``after`` until every joint position stays within ``level`` std of the mean.

    Parameters
    ----------
    dist : promp.TrajectoryDistribution
        The desired distribution, unbatched.
    states : array_like, shape (n_steps, 2 n_dofs) or (n_rollouts, n_steps, 2 n_dofs)
        Measured states on ``dist.t``.
    after : float
        Start of the measurement (s), e.g. the end of a push; within ``dist.t``.
    level : float, default 2.0
        The band's half-width in standard deviations, > 0.

    Returns
    -------
    ndarray, shape (n_rollouts,)
        ``t_j - after`` for the first control instant ``t_j >= after`` from which on all
        ``|q - mu_q| / sigma_q < level``; 0 if the state is inside from ``after`` on; ``inf`` if
        it is still outside at the last step.

    Raises
    ------
    TypeError, ValueError
        As :func:`position_deviation`, and for an ``after`` outside ``dist.t`` or a ``level``
        that is not > 0.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.sim.execute import recovery_time
    >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.zeros(5),
    ...                 weight_cov=np.eye(5), duration=1.0)
    >>> dist = p.trajectory(np.linspace(0, 1, 11))
    >>> y = np.array(dist.mean)
    >>> y[3:6, 0] += 3 * dist.position_std[3:6, 0]     # outside at t = 0.3, 0.4, 0.5
    >>> [round(float(v), 6) for v in recovery_time(dist, y, after=0.2)]
    [0.4]
    """
    z = np.abs(position_deviation(dist, states)).max(axis=-1)  # (n_rollouts, n_steps)
    t = dist.t
    t_from = check_scalar(after, "after", low=float(t[0]), high=float(t[-1]))
    lev = check_scalar(level, "level", low=0.0, low_inclusive=False)
    i0 = int(np.searchsorted(t, t_from - 1e-9 * max(abs(t_from), 1.0)))
    outside = z[:, i0:] >= lev
    out = np.zeros(z.shape[0])
    any_out = outside.any(axis=1)
    last = outside.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1)  # last index outside
    inside_at_end = ~outside[:, -1]
    j = i0 + last + 1
    rec = np.where(inside_at_end, t[np.minimum(j, t.shape[0] - 1)] - t_from, np.inf)
    out[any_out] = rec[any_out]
    return out
