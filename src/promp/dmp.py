"""Dynamic Movement Primitives: the baseline the seed compares ProMPs against.

A discrete DMP (Ijspeert et al. 2013) with the moving goal of Muelling/Kober et al. (the seed's
ref [3]) so that it reaches a goal position *and* a goal velocity. Every DoF shares one canonical
system; the DoFs are otherwise independent. With ``tau = duration`` (seconds):

    canonical system    tau dx/dt = -alpha_x x,   so  x(t) = exp(-alpha_x t / tau)
    moving goal         g_m(t) = g - gd tau ln(x(t)) / alpha_x - gd tau
                               = g + gd (t - tau)           (g_m(tau) = g, dg_m/dt = gd)
    transformation      tau dz/dt = alpha_z (beta_z (g_m - y) + tau gd - z) + f(x),  tau dy/dt = z
    forcing term        f(x) = a * x * sum_i psi_i(x) w_i / sum_i psi_i(x)
    basis               psi_i(x) = exp(-h_i (x - c_i)^2)

so the commanded acceleration is the PD law plus a feed-forward term,

    qdd = K_p (g_m(t) - q) + K_d (gd - qd) + f(x(t)) / tau^2,
    K_p = alpha_z beta_z / tau^2,   K_d = alpha_z / tau.

Because ``x`` is a closed-form function of time, :meth:`DMP.acceleration` is a pure state-feedback
policy ``(t, q, qd) -> qdd``; executed on the plant (``promp.plant``: double integrator, exact
zero-order hold, control noise ``eps ~ N(0, Sigma_u / dt)``) it is compared with the ProMP
controller on equal terms. With ``gd = 0`` this is the standard DMP with a fixed goal. After
``t = tau`` the goal keeps moving at ``gd`` (a hitting movement is followed by another primitive).

Amplitude of the forcing term. Ijspeert et al. (2013) scale ``f`` by ``(g - y0)``: a demonstration
with ``g == y0`` then carries no information and a goal change mirrors or blows up the shape.
The default here, ``goal_scaling=False``, uses a fixed amplitude ``a = 1`` (the well-posed
variant they discuss, after Hoffmann et al. 2009): a new goal or start is absorbed by the
spring-damper, the forcing term is unchanged, and ``g == y0`` is an ordinary case. With
``goal_scaling=True`` the classic scaling is kept as ``a = (g - y0) / (g_demo - y0_demo)`` per DoF
(``reference_amplitude = g_demo - y0_demo``, which must be non-zero).

The basis centres ``c_i = exp(-alpha_x s_i)`` sit at equally spaced normalised times
``s_i = i / (n_basis - 1)``; the widths ``h_i = 1 / (2 (alpha_x c_i ds)^2)`` give every basis the
same width ``ds = 1 / (n_basis - 1)`` in normalised time.

Shapes: a trajectory is ``(n_steps, n_dofs)``, states are ``[q_1..q_D, qd_1..qd_D]``, a batch of
rollouts is ``(n_rollouts, n_steps, 2 n_dofs)``. Weights are ``(n_dofs, n_basis)``.

References
----------
A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor, S. Schaal, "Dynamical movement primitives:
learning attractor models for motor behaviors", Neural Computation 25(2), 2013 (eqs 2.1-2.3).
K. Muelling, J. Kober, O. Kroemer, J. Peters, "Learning to select and generalize striking
movements in robot table tennis", IJRR 32(3), 2013 (moving goal with goal velocity).
A. Paraschos, C. Daniel, J. Peters, G. Neumann, "Probabilistic Movement Primitives", NIPS 2013
(Fig. 2c, Fig. 4 and Fig. 6 use this baseline).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import plant
from ._validation import (
    check_array,
    check_covariance,
    check_int,
    check_rng,
    check_scalar,
    check_times,
)

FloatArray = NDArray[np.float64]

DEFAULT_ALPHA_X = float(np.log(100.0))
"""``-ln(0.01)``: the phase decays to ``x(duration) = 0.01``, so the forcing term has faded."""


def _readonly(a: FloatArray) -> FloatArray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def _vector(x: ArrayLike, name: str, n: int) -> FloatArray:
    """A scalar (broadcast) or a length-``n`` finite vector, as a new float64 array."""
    v = check_array(x, name, ndim=(0, 1))
    if np.ndim(x) == 0:  # robust to check_array returning 0-d input as (1,)
        return np.full(n, float(v.reshape(-1)[0]))
    if v.shape != (n,):
        raise ValueError(f"`{name}` must be a scalar or have shape ({n},), got {v.shape}")
    return v


def _check_bool(x: Any, name: str) -> bool:
    if not isinstance(x, (bool, np.bool_)):
        raise TypeError(f"`{name}` must be a bool, got {type(x).__name__}")
    return bool(x)


def _uniform_grid(t: ArrayLike) -> tuple[FloatArray, float]:
    """A strictly increasing, uniformly spaced time grid of at least two points, and its step."""
    tt = check_times(t, "t")
    if tt.size < 2:
        raise ValueError(f"`t` must have at least 2 time points, got {tt.size}")
    d = np.diff(tt)
    dt = float((tt[-1] - tt[0]) / (tt.size - 1))
    tol = 1e-6 * dt + 1e-12 * float(np.max(np.abs(tt)))
    if float(np.max(np.abs(d - dt))) > tol:
        raise ValueError(
            f"`t` must be uniformly spaced, got steps between {d.min():.6g} and {d.max():.6g}"
        )
    return tt, dt


def _basis(n_basis: int, alpha_x: float) -> tuple[FloatArray, FloatArray]:
    """Centres ``c_i`` and widths ``h_i`` of the phase basis (see the module docstring)."""
    if n_basis == 1:
        s, ds = np.array([0.5]), 1.0
    else:
        s, ds = np.linspace(0.0, 1.0, n_basis), 1.0 / (n_basis - 1)
    centers = np.exp(-alpha_x * s)
    widths = 1.0 / (2.0 * (alpha_x * centers * ds) ** 2)
    return centers, widths


@dataclass(frozen=True, eq=False)
class DMP:
    """A multi-DoF discrete DMP with a moving goal (goal position and goal velocity).

    Usually built with :meth:`DMP.fit`; every operation returns a new value.

    Parameters
    ----------
    weights : array_like, shape (n_dofs, n_basis)
        Forcing-term weights ``w`` (in units of ``tau^2 qdd``).
    start : array_like, shape (n_dofs,)
        Start position ``y0``.
    goal : array_like, shape (n_dofs,)
        Goal position ``g``, reached at ``t = duration``.
    goal_velocity : array_like, shape (n_dofs,)
        Goal velocity ``gd`` at ``t = duration`` (zeros: a fixed goal).
    start_velocity : array_like, shape (n_dofs,)
        Velocity of the default initial state.
    duration : float
        The temporal scaling ``tau`` (s), > 0.
    alpha_z : float, default 25.0
        Gain of the transformation system, > 0.
    beta_z : float, default 6.25
        Spring gain of the transformation system, > 0 (``alpha_z / 4``: critical damping).
    alpha_x : float, default ln(100)
        Decay rate of the canonical system, > 0.
    reference_amplitude : array_like, shape (n_dofs,), optional
        Non-zero ``g_demo - y0_demo`` for the classic goal scaling, or None for a fixed forcing
        amplitude (see the module docstring).

    Raises
    ------
    ValueError
        For arrays of the wrong shape, non-finite values, non-positive gains or duration, or a
        zero ``reference_amplitude``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> s = t / t[-1]
    >>> q = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]    # minimum jerk from 0 to 1
    >>> dmp = DMP.fit(t, q, n_basis=20)
    >>> dmp.n_dofs, dmp.n_basis
    (1, 20)
    >>> states = dmp.rollout(t)
    >>> bool(np.max(np.abs(states[:, 0] - q[:, 0])) < 1e-2)
    True
    >>> far = dmp.with_goal([2.0]).rollout(t)
    >>> round(float(far[-1, 0]), 3)
    2.0
    """

    weights: FloatArray
    start: FloatArray
    goal: FloatArray
    goal_velocity: FloatArray
    start_velocity: FloatArray
    duration: float
    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = DEFAULT_ALPHA_X
    reference_amplitude: FloatArray | None = None

    def __post_init__(self) -> None:
        w = check_array(self.weights, "weights", ndim=2)
        n = w.shape[0]
        set_ = object.__setattr__
        set_(self, "weights", _readonly(w))
        for name in ("start", "goal", "goal_velocity", "start_velocity"):
            set_(self, name, _readonly(_vector(getattr(self, name), name, n)))
        for name in ("duration", "alpha_z", "beta_z", "alpha_x"):
            set_(self, name, check_scalar(getattr(self, name), name, low=0.0, low_inclusive=False))
        if self.reference_amplitude is not None:
            ref = _vector(self.reference_amplitude, "reference_amplitude", n)
            if np.any(ref == 0.0):
                raise ValueError(
                    "`reference_amplitude` must be non-zero in every DoF, got "
                    f"{np.count_nonzero(ref == 0.0)} zero(s)"
                )
            set_(self, "reference_amplitude", _readonly(ref))

    # ----------------------------------------------------------------------------- properties
    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom.

        Returns
        -------
        int
            The number of rows of :attr:`weights`.
        """
        return int(self.weights.shape[0])

    @property
    def n_basis(self) -> int:
        """Number of basis functions per DoF.

        Returns
        -------
        int
            The number of columns of :attr:`weights`.
        """
        return int(self.weights.shape[1])

    @property
    def tau(self) -> float:
        """The temporal scaling factor, equal to :attr:`duration`."""
        return self.duration

    @property
    def stiffness(self) -> float:
        """``K_p = alpha_z beta_z / tau^2`` of the equivalent PD law (1/s^2)."""
        return self.alpha_z * self.beta_z / self.duration**2

    @property
    def damping(self) -> float:
        """``K_d = alpha_z / tau`` of the equivalent PD law (1/s)."""
        return self.alpha_z / self.duration

    @property
    def centers(self) -> FloatArray:
        """(n_basis,) basis centres ``c_i`` in phase ``x``."""
        return _basis(self.n_basis, self.alpha_x)[0]

    @property
    def widths(self) -> FloatArray:
        """(n_basis,) basis widths ``h_i``: ``psi_i(x) = exp(-h_i (x - c_i)^2)``."""
        return _basis(self.n_basis, self.alpha_x)[1]

    @property
    def amplitude(self) -> FloatArray:
        """(n_dofs,) forcing amplitude ``a``: ones, or ``(g - y0) / reference_amplitude``."""
        if self.reference_amplitude is None:
            return np.ones(self.n_dofs)
        return (self.goal - self.start) / self.reference_amplitude

    # ------------------------------------------------------------------------------- learning
    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        positions: ArrayLike,
        *,
        velocities: ArrayLike | None = None,
        n_basis: int = 30,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        alpha_x: float | None = None,
        final_velocity: bool = True,
        goal_scaling: bool = False,
        regularization: float = 1e-8,
    ) -> DMP:
        """Learn a DMP from one demonstration by regularised least squares on the forcing term.

        The target forcing term ``f_t = tau^2 qdd_t - alpha_z (beta_z (g_m(t) - q_t) +
        tau (gd - qd_t))`` is fitted by ``W = F^T Phi (Phi^T Phi + lambda I)^-1``, one Cholesky
        solve for all DoFs (``Phi_ti = a x_t psi_i / sum psi``; ``a = 1`` on the demonstration
        in both amplitude conventions).

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Strictly increasing times, ``n_steps >= 3`` (need not be uniform). The DMP's time
            starts at ``t[0]``; ``duration = t[-1] - t[0]``.
        positions : array_like, shape (n_steps, n_dofs)
            The demonstrated trajectory.
        velocities : array_like, shape (n_steps, n_dofs), optional
            If None, second-order finite differences (``numpy.gradient``, ``edge_order=2``) of
            ``positions``. Accelerations are always second-order finite differences of the
            velocities.
        n_basis : int, default 30
            Basis functions per DoF, >= 1.
        alpha_z : float, default 25.0
            Gain of the transformation system, > 0.
        beta_z : float, optional
            Spring gain, > 0; default ``alpha_z / 4`` (critical damping).
        alpha_x : float, optional
            Decay rate of the canonical system, > 0; default ``ln(100)`` so that
            ``x(duration) = 0.01``.
        final_velocity : bool, default True
            If True the goal velocity is the demonstration's final velocity (moving goal); if
            False it is zero (the standard fixed-goal DMP).
        goal_scaling : bool, default False
            If True, scale the forcing term by ``(g - y0)`` relative to the demonstration
            (classic Ijspeert); requires ``g != y0`` in every DoF.
        regularization : float, default 1e-8
            ``lambda >= 0`` added to the diagonal of ``Phi^T Phi``.

        Returns
        -------
        DMP
            The learned primitive.

        Raises
        ------
        ValueError
            For bad shapes, non-finite values, out-of-range parameters, ``goal_scaling`` with
            ``g == y0``, or a singular least-squares system (increase ``regularization``).
        TypeError
            For arguments of the wrong kind.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.linspace(0, 1, 101)
        >>> y = (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]
        >>> dmp = DMP.fit(t, y, n_basis=20)
        >>> states = dmp.with_goal([2.0]).rollout(t)
        >>> round(float(states[-1, 0]), 2)
        2.0
        """
        tt = check_times(t, "t")
        if tt.size < 3:
            raise ValueError(f"`t` must have at least 3 time points, got {tt.size}")
        n_steps = tt.size
        pos = check_array(positions, "positions", ndim=2)
        if pos.shape[0] != n_steps:
            raise ValueError(
                f"`positions` must have shape ({n_steps}, n_dofs) to match `t`, got {pos.shape}"
            )
        if velocities is None:
            vel = np.gradient(pos, tt, axis=0, edge_order=2)
        else:
            vel = check_array(velocities, "velocities", shape=pos.shape)
        acc = np.gradient(vel, tt, axis=0, edge_order=2)
        k = check_int(n_basis, "n_basis", low=1)
        az = check_scalar(alpha_z, "alpha_z", low=0.0, low_inclusive=False)
        bz = az / 4.0 if beta_z is None else beta_z
        bz = check_scalar(bz, "beta_z", low=0.0, low_inclusive=False)
        ax = DEFAULT_ALPHA_X if alpha_x is None else alpha_x
        ax = check_scalar(ax, "alpha_x", low=0.0, low_inclusive=False)
        fv = _check_bool(final_velocity, "final_velocity")
        gs = _check_bool(goal_scaling, "goal_scaling")
        lam = check_scalar(regularization, "regularization", low=0.0)

        tau = float(tt[-1] - tt[0])
        s = tt - tt[0]
        start, goal = pos[0], pos[-1]
        gd = vel[-1] if fv else np.zeros(pos.shape[1])
        ref = None
        if gs:
            ref = goal - start
            scale = np.maximum(np.ptp(pos, axis=0), 1.0)
            bad = np.abs(ref) <= 1e-8 * scale
            if np.any(bad):
                j = int(np.argmax(bad))
                raise ValueError(
                    "`goal_scaling=True` needs goal != start in every DoF (the (g - y0) scaling "
                    f"is degenerate), got |goal - start| = {abs(ref[j]):.3g} in DoF {j}; "
                    "use goal_scaling=False (fixed amplitude)"
                )

        g_m = goal + np.outer(s - tau, gd)
        target = tau**2 * acc - az * (bz * (g_m - pos) + tau * (gd - vel))
        phi = _features(s, tau, ax, k)
        gram = phi.T @ phi + lam * np.eye(k)
        try:
            factor = scipy.linalg.cho_factor(gram, lower=True)
            pivots = np.diag(factor[0]) ** 2
            if pivots.min() <= 1e-14 * pivots.max():
                raise np.linalg.LinAlgError("numerically singular")
        except np.linalg.LinAlgError:
            raise ValueError(
                "the forcing-term least-squares system is singular: increase `regularization` "
                f"(got {lam}) or give more time points than `n_basis` ({k})"
            ) from None
        w = scipy.linalg.cho_solve(factor, phi.T @ target).T
        return cls(
            weights=w,
            start=start,
            goal=goal,
            goal_velocity=gd,
            start_velocity=vel[0],
            duration=tau,
            alpha_z=az,
            beta_z=bz,
            alpha_x=ax,
            reference_amplitude=ref,
        )

    # --------------------------------------------------------------------------- modulation
    def with_goal(
        self,
        goal: ArrayLike | None = None,
        *,
        goal_velocity: ArrayLike | None = None,
        start: ArrayLike | None = None,
    ) -> DMP:
        """The same DMP with a new goal, goal velocity and/or start (the built-in generalisation).

        Parameters
        ----------
        goal : array_like, shape (n_dofs,), optional
            New goal position, or a scalar for every DoF; None keeps the current one.
        goal_velocity : array_like, shape (n_dofs,), optional
            New goal velocity, or a scalar; None keeps the current one.
        start : array_like, shape (n_dofs,), optional
            New start position, or a scalar; None keeps the current one.

        Returns
        -------
        DMP
            A new value; ``self`` is unchanged.

        Raises
        ------
        ValueError
            For arrays of the wrong shape or non-finite values.

        Examples
        --------
        >>> import numpy as np
        >>> dmp = DMP(np.zeros((2, 5)), start=[0, 0], goal=[1, 1], goal_velocity=[0, 0],
        ...           start_velocity=[0, 0], duration=1.0)
        >>> dmp.with_goal([2.0, 3.0], goal_velocity=0.5).goal_velocity
        array([0.5, 0.5])
        """
        n = self.n_dofs
        changes: dict[str, Any] = {}
        if goal is not None:
            changes["goal"] = _vector(goal, "goal", n)
        if goal_velocity is not None:
            changes["goal_velocity"] = _vector(goal_velocity, "goal_velocity", n)
        if start is not None:
            changes["start"] = _vector(start, "start", n)
        return dataclasses.replace(self, **changes)

    def retimed(self, duration: float) -> DMP:
        """The same movement executed over ``duration`` seconds (temporal scaling ``tau``).

        Positions are the original ones at ``t * self.duration / duration``; the goal and start
        velocities are scaled by ``self.duration / duration``.

        Parameters
        ----------
        duration : float
            The new duration ``tau`` (s), > 0.

        Returns
        -------
        DMP
            A new value; ``self`` is unchanged.

        Raises
        ------
        ValueError
            If ``duration`` is not > 0.

        Examples
        --------
        >>> import numpy as np
        >>> dmp = DMP(np.zeros((1, 5)), start=[0], goal=[1], goal_velocity=[1.0],
        ...           start_velocity=[0], duration=1.0)
        >>> dmp.retimed(2.0).goal_velocity
        array([0.5])
        """
        d = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
        c = self.duration / d
        return dataclasses.replace(
            self,
            duration=d,
            goal_velocity=self.goal_velocity * c,
            start_velocity=self.start_velocity * c,
        )

    # ------------------------------------------------------------------------------- policy
    def forcing(self, t: ArrayLike) -> FloatArray:
        """The feed-forward acceleration ``f(x(t)) / tau^2`` at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times (DMP time, 0 at the movement's start); a scalar is one time.

        Returns
        -------
        ndarray, shape (n_steps, n_dofs)
            The forcing term divided by ``tau^2``.

        Examples
        --------
        >>> import numpy as np
        >>> dmp = DMP(np.ones((1, 3)), start=[0], goal=[1], goal_velocity=[0],
        ...           start_velocity=[0], duration=1.0)
        >>> dmp.forcing([0.0, 1.0]).round(3).tolist()   # x(0) = 1, x(1) = 0.01
        [[1.0], [0.01]]
        """
        tt = np.atleast_1d(check_array(t, "t", ndim=(0, 1)))
        return self._forcing(tt)

    def _forcing(self, tt: FloatArray) -> FloatArray:
        phi = _features(tt, self.duration, self.alpha_x, self.n_basis)
        return (phi @ self.weights.T) * (self.amplitude / self.duration**2)

    def _moving_goal(self, tt: FloatArray) -> FloatArray:
        return self.goal + np.outer(tt - self.duration, self.goal_velocity)

    def acceleration(self, t: float, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """The transformation system as a feedback policy: commanded ``qdd`` at time ``t``.

        Parameters
        ----------
        t : float
            The DMP's time (0 at the start of the movement).
        q : array_like, shape (..., n_dofs)
            Positions of a batch of states.
        qd : array_like, shape (..., n_dofs)
            Velocities, broadcast with ``q``.

        Returns
        -------
        ndarray, shape (..., n_dofs)
            The commanded accelerations.

        Raises
        ------
        ValueError
            For arrays of the wrong shape, or ``q`` and ``qd`` that do not broadcast.

        Examples
        --------
        >>> import numpy as np
        >>> dmp = DMP(np.zeros((1, 3)), start=[0], goal=[1], goal_velocity=[0],
        ...           start_velocity=[0], duration=1.0)
        >>> dmp.acceleration(1.0, np.zeros((2, 1)), np.zeros((2, 1)))  # K_p (g - q)
        array([[156.25],
               [156.25]])
        """
        tt = check_scalar(t, "t")
        n = self.n_dofs
        qq = check_array(q, "q", allow_empty=True)
        vv = check_array(qd, "qd", allow_empty=True)
        for name, raw, a in (("q", q, qq), ("qd", qd, vv)):
            if np.ndim(raw) < 1 or a.shape[-1] != n:
                raise ValueError(f"`{name}` must have shape (..., {n}), got {a.shape}")
        try:
            np.broadcast_shapes(qq.shape, vv.shape)
        except ValueError:
            raise ValueError(
                f"`q` and `qd` must broadcast together, got {qq.shape} and {vv.shape}"
            ) from None
        ta = np.array([tt])
        return self._policy(self._moving_goal(ta)[0], self._forcing(ta)[0], qq, vv)

    def _policy(self, g_m: FloatArray, ff: FloatArray, q: FloatArray, qd: FloatArray) -> FloatArray:
        return self.stiffness * (g_m - q) + self.damping * (self.goal_velocity - qd) + ff

    def as_controller(self, t: ArrayLike) -> DMPController:
        """The DMP as a feedback policy on the uniform grid ``t`` (for :mod:`promp.plant`'s loop).

        ``controller(k, y)`` is :meth:`acceleration` at ``t[k]`` for states ``y = [q, qd]``,
        with the moving goal and the forcing term evaluated once for the whole grid. The same
        policy runs on the MuJoCo arm (:meth:`promp.sim.ArmSimulator.run`).

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Uniformly spaced, strictly increasing times (DMP time, 0 at the movement's start),
            at least 2.

        Returns
        -------
        DMPController
            The policy on that grid.

        Raises
        ------
        ValueError
            If ``t`` is not uniformly spaced, too short, or so coarse that the sampled
            spring-damper loop is unstable (spectral radius > 1).

        Examples
        --------
        >>> import numpy as np
        >>> from promp import plant
        >>> dmp = DMP(np.zeros((1, 3)), start=[0], goal=[1], goal_velocity=[0],
        ...           start_velocity=[0], duration=1.0)
        >>> t = np.linspace(0, 1, 101)
        >>> ctl = dmp.as_controller(t)
        >>> run = plant.simulate_policy(ctl, np.zeros((2, 2)), ctl.n_steps - 1, ctl.dt)
        >>> bool(np.allclose(run.states[0], dmp.rollout(t)))
        True
        """
        tt, dt = _uniform_grid(t)
        return DMPController(self, tt, dt)

    def rollout(self, t: ArrayLike, *, initial_state: ArrayLike | None = None) -> FloatArray:
        """Deterministic execution on the plant (no control noise).

        The acceleration is held over each step of the uniform grid ``t`` and the state advanced
        by the exact zero-order hold (:func:`simulate_dmp` with one rollout).

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Uniformly spaced, strictly increasing times (DMP time), at least 2.
        initial_state : array_like, shape (2 n_dofs,), optional
            ``[q, qd]`` at ``t[0]``; default ``[start, start_velocity]``.

        Returns
        -------
        ndarray, shape (n_steps, 2 n_dofs)
            The states ``[q, qd]`` on ``t``.

        Raises
        ------
        ValueError
            As :func:`simulate_dmp`.

        Examples
        --------
        >>> import numpy as np
        >>> dmp = DMP(np.zeros((1, 3)), start=[0], goal=[1], goal_velocity=[0],
        ...           start_velocity=[0], duration=1.0)
        >>> dmp.rollout(np.linspace(0, 2, 201)).shape
        (201, 2)
        """
        return simulate_dmp(self, t, 1, initial_state=initial_state).states[0].copy()


def _features(t: FloatArray, tau: float, alpha_x: float, n_basis: int) -> FloatArray:
    """(n_steps, n_basis) ``x psi_i(x) / sum_j psi_j(x)`` at ``x = exp(-alpha_x t / tau)``.

    The phase is clamped at ``t = -5 tau`` (long before the movement) to stay finite.
    """
    centers, widths = _basis(n_basis, alpha_x)
    x = np.exp(-alpha_x * np.clip(t / tau, -5.0, None))
    logits = -widths * (x[:, None] - centers) ** 2
    # Normalised like a softmax so that no phase underflows every basis to 0 / 0.
    logits -= logits.max(axis=1, keepdims=True)
    psi = np.exp(logits)
    return psi / psi.sum(axis=1, keepdims=True) * x[:, None]


@dataclass(frozen=True, eq=False)
class DMPSimulation:
    """Closed-loop executions of a DMP on the noisy double integrator.

    The arrays are stored as read-only float64 copies.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
        The time grid.
    states : ndarray, shape (n_rollouts, n_steps, 2 n_dofs)
        ``[q, qd]`` at each time.
    controls : ndarray, shape (n_rollouts, n_steps - 1, n_dofs)
        Commanded accelerations (the noise-free policy output); the plant applied
        ``controls + eps``.
    """

    t: FloatArray
    states: FloatArray
    controls: FloatArray

    def __post_init__(self) -> None:
        for name in ("t", "states", "controls"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))


class DMPController:
    """A DMP as a feedback policy on a uniform time grid (made by :meth:`DMP.as_controller`).

    ``controller(k, y)`` is the commanded acceleration ``K_p (g_m(t_k) - q) + K_d (gd - qd) +
    f(x(t_k)) / tau^2`` for states ``y = [q, qd]`` of shape ``(2 n_dofs,)`` or
    ``(n_rollouts, 2 n_dofs)``: the ``policy(k, y)`` signature of
    :func:`promp.plant.simulate_policy` and :meth:`promp.sim.ArmSimulator.run`.

    Parameters
    ----------
    dmp : DMP
        The primitive.
    t : ndarray, shape (n_steps,)
        The uniform grid (DMP time), validated by :meth:`DMP.as_controller`.
    dt : float
        Its step (s).

    Raises
    ------
    ValueError
        If the sampled loop is unstable on this grid (a step too coarse for the DMP's gains).
    """

    def __init__(self, dmp: DMP, t: FloatArray, dt: float) -> None:
        # The held-acceleration PD loop diverges on too coarse a grid: refuse rather than return
        # states that grow without bound (and overflow to inf/NaN on a long grid).
        kp, kd = dmp.stiffness, dmp.damping
        loop = np.array(
            [[1.0 - 0.5 * kp * dt * dt, dt - 0.5 * kd * dt * dt], [-kp * dt, 1.0 - kd * dt]]
        )
        rho = float(np.max(np.abs(np.linalg.eigvals(loop))))
        if rho > 1.0 + 1e-9:
            raise ValueError(
                f"`t` step {dt:.4g} s is too coarse for this DMP (K_p={kp:.4g} 1/s^2, "
                f"K_d={kd:.4g} 1/s): the sampled loop is unstable (spectral radius {rho:.4g} "
                "> 1); use a finer grid"
            )
        self._dmp = dmp
        self._t = _readonly(t)
        self._dt = float(dt)
        self._goal = _readonly(dmp._moving_goal(t))
        self._forcing = _readonly(dmp._forcing(t))

    @property
    def dmp(self) -> DMP:
        """The primitive.

        Returns
        -------
        DMP
            The DMP this policy executes.
        """
        return self._dmp

    @property
    def t(self) -> FloatArray:
        """The time grid.

        Returns
        -------
        ndarray, shape (n_steps,)
            Uniform, strictly increasing times (DMP time).
        """
        return self._t

    @property
    def dt(self) -> float:
        """The grid's step.

        Returns
        -------
        float
            The step (s).
        """
        return self._dt

    @property
    def n_steps(self) -> int:
        """Number of grid points.

        Returns
        -------
        int
            The length of :attr:`t`; a run on the grid has ``n_steps - 1`` steps.
        """
        return int(self._t.shape[0])

    def __call__(self, step: int, state: FloatArray) -> FloatArray:
        """The commanded acceleration at grid point ``step`` for a batch of states.

        Parameters
        ----------
        step : int
            The grid index ``k``, ``0 <= k < n_steps``.
        state : ndarray, shape (..., 2 n_dofs)
            States ``[q, qd]``.

        Returns
        -------
        ndarray, shape (..., n_dofs)
            ``K_p (g_m(t_k) - q) + K_d (gd - qd) + f(x(t_k)) / tau^2``.
        """
        n = self._dmp.n_dofs
        return self._dmp._policy(
            self._goal[step], self._forcing[step], state[..., :n], state[..., n:]
        )


def _noise_factor(control_noise: ArrayLike, n: int) -> FloatArray:
    """``L`` with ``L L^T = Sigma_u`` from a scalar, per-DoF or full PSD control-noise variance."""
    c = check_array(control_noise, "control_noise", ndim=(0, 1, 2))
    if np.ndim(control_noise) == 0:  # robust to check_array returning 0-d input as (1,)
        c = np.full(n, float(c.reshape(-1)[0]))
    if c.ndim == 2:
        cov = check_covariance(c, "control_noise", n)
        ev, vec = np.linalg.eigh(cov)
        return vec * np.sqrt(np.clip(ev, 0.0, None))
    if c.ndim == 1 and c.shape != (n,):
        raise ValueError(
            f"`control_noise` must be a scalar, shape ({n},) or ({n}, {n}), got {c.shape}"
        )
    if np.any(c < 0):
        raise ValueError(f"`control_noise` variances must be >= 0, got {float(c.min())!r}")
    return np.diag(np.sqrt(c))


def simulate_dmp(
    dmp: DMP,
    t: ArrayLike,
    n_rollouts: int,
    *,
    control_noise: ArrayLike = 0.0,
    initial_state: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
) -> DMPSimulation:
    """Execute a DMP as a closed-loop policy on the noisy double integrator (seed Sec. III).

    The policy :meth:`DMP.as_controller` (``u = dmp.acceleration(t_k, q, qd)`` at each step of
    the uniform grid ``t``) runs in the plant's one closed loop,
    :func:`promp.plant.simulate_policy`: the noise ``eps ~ N(0, Sigma_u / dt)`` is added and the
    state advanced by the exact zero-order hold, the same plant and noise convention as the
    ProMP controller.

    Parameters
    ----------
    dmp : DMP
        The primitive.
    t : array_like, shape (n_steps,)
        Uniformly spaced, strictly increasing times (DMP time), ``n_steps >= 2``.
    n_rollouts : int
        Number of rollouts, >= 1.
    control_noise : float or array_like, default 0.0
        ``Sigma_u``: a scalar variance, ``(n_dofs,)`` variances or an ``(n_dofs, n_dofs)``
        positive semi-definite matrix.
    initial_state : array_like, shape (2 n_dofs,) or (n_rollouts, 2 n_dofs), optional
        Default ``[start, start_velocity]``.
    rng : numpy.random.Generator, int or None
        Seed or generator of the control noise.

    Returns
    -------
    DMPSimulation
        ``t``, ``states (n_rollouts, n_steps, 2 n_dofs)`` and ``controls``.

    Raises
    ------
    TypeError
        If ``dmp`` is not a DMP, or for arguments of the wrong kind.
    ValueError
        For a grid that is not uniform or too coarse for the DMP's gains, a bad count, a
        ``control_noise`` that is negative, not symmetric or not positive semi-definite, or an
        ``initial_state`` of the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> dmp = DMP(np.zeros((1, 3)), start=[0], goal=[1], goal_velocity=[0],
    ...           start_velocity=[0], duration=1.0)
    >>> sim = simulate_dmp(dmp, np.linspace(0, 1, 101), 5, control_noise=0.01, rng=0)
    >>> sim.states.shape, sim.controls.shape
    ((5, 101, 2), (5, 100, 1))
    """
    if not isinstance(dmp, DMP):
        raise TypeError(f"`dmp` must be a DMP, got {type(dmp).__name__}")
    tt, dt = _uniform_grid(t)
    r = check_int(n_rollouts, "n_rollouts", low=1)
    n = dmp.n_dofs
    chol = _noise_factor(control_noise, n)
    gen = check_rng(rng)
    if initial_state is None:
        y0 = np.broadcast_to(np.concatenate([dmp.start, dmp.start_velocity]), (r, 2 * n))
    else:
        y0 = check_array(initial_state, "initial_state", ndim=(1, 2))
        if y0.shape not in ((2 * n,), (r, 2 * n)):
            raise ValueError(
                f"`initial_state` must have shape ({2 * n},) or ({r}, {2 * n}), got {y0.shape}"
            )
        y0 = np.broadcast_to(y0, (r, 2 * n))

    controller = DMPController(dmp, tt, dt)
    noisy = bool(np.any(chol != 0.0))
    run = plant.simulate_policy(
        controller,
        y0,
        tt.size - 1,
        dt,
        noise_factor=chol / np.sqrt(dt) if noisy else None,
        rng=gen,
    )
    return DMPSimulation(t=tt, states=run.states, controls=run.controls)
