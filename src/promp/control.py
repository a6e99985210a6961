"""The ProMP stochastic feedback controller (seed Section III) and closed-loop simulation.

Control law (eq. 18, multi-DoF): ``u_t = K_t y_t + k_t + eps_u``, ``K_t = [P_t, D_t]`` of shape
``(D, 2D)``, ``eps_u ~ N(0, Sigma_u,t / dt)`` (a Wiener-process increment), on the double
integrator of :mod:`promp.plant`. Two designs, both closed form and vectorised over steps:

``method="discrete"`` (default)
    Matches the distribution's one-step conditional ``p(y_{t+1} | y_t) = N(F_t y_t + f_t, Q_t)``
    with ``F_t = C_t^T Sigma_t^{-1}``, ``Q_t = Sigma_{t+1} - C_t^T Sigma_t^{-1} C_t`` and
    ``C_t = Cov(y_t, y_{t+1})``, through the exactly (zero-order-hold) discretised plant
    ``y' = Ad y + Bd u``: ``K_t = Bd^+ (F_t - Ad)``, ``k_t = Bd^+ (mu_{t+1} - Ad mu_t) - K_t mu_t``
    and ``Sigma_u,t = dt Bd^+ Q_t Bd^{+T}``.
``method="continuous"``
    The continuous-time design of Paraschos et al. (NIPS 2013), replacing the seed's garbled
    eq. 24-32: ``K_t = B^+ (Cov(dy/dt, y) - A Sigma_t - Sigma_s / 2) Sigma_t^{-1}`` and
    ``k_t = B^+ (dmu_t/dt - (A + B K_t) mu_t)``, with ``Sigma_s = B Sigma_u B^T``. Exact only as
    ``dt -> 0``.

Near-singular ``Sigma_t`` (all demonstrations start at one state) would make ``Sigma_t^{-1}``
and the gains explode. Both designs regularise it as ``Sigma_t + R``, ``R`` the covariance of the
robot's state measurement (default: the primitive's observation noise). This is the one-step
conditional given a noisy measurement of the state: gains stay bounded by about ``|C| / |R|``,
and the closed-loop covariance is smaller than the desired one by
``C^T (Sigma + R)^{-1} R (Sigma + R)^{-1} C``, i.e. only where ``Sigma_t`` is comparable to ``R``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import clip_psd, psd_factor, solve_psd, sqrt_factor, symmetrize, tri_solve
from ._linalg import frozen_copy as _ro
from ._validation import check_array, check_covariance, check_int, check_rng
from .plant import continuous_matrices, discrete_matrices
from .trajectory import TrajectoryDistribution

FloatArray = NDArray[np.float64]


def uniform_dt(t: FloatArray, *, min_steps: int = 3, who: str = "the controller") -> float:
    """The step of a uniform time grid, or a ``ValueError`` saying how to make one."""
    if t.shape[0] < min_steps:
        raise ValueError(f"{who} needs at least {min_steps} time steps, got {t.shape[0]}")
    steps = np.diff(t)
    dt = float(np.mean(steps))
    if np.max(np.abs(steps - dt)) > 1e-6 * dt:
        raise ValueError(
            f"{who} needs a uniform time grid (equal steps); got steps from "
            f"{steps.min():.6g} to {steps.max():.6g} s: evaluate the distribution on "
            "np.linspace(t0, t1, n)"
        )
    return dt


def _regularizer(dist: TrajectoryDistribution, regularization: Any) -> FloatArray:
    s = 2 * dist.n_dofs
    if regularization is None:
        if dist.observation_noise is not None and np.all(dist.observation_noise > 0):
            return np.diag(dist.observation_noise)
        scale = np.max(np.diagonal(dist.cov, axis1=1, axis2=2), axis=0)
        # a state component without variance (the velocity of a one-basis primitive) is floored
        # against the others: a subnormal regulariser would overflow the gains
        floor = max(1e-9 * float(np.max(scale)), 1e-300)
        return np.diag(1e-9 * np.maximum(scale, floor))
    r = check_array(regularization, "regularization", ndim=(0, 1, 2))
    if r.ndim == 0:
        r = np.full(s, float(r))
    if r.ndim == 1:
        if r.shape != (s,) or np.any(r < 0):
            raise ValueError(
                f"`regularization` must be >= 0 with shape ({s},) (variances of [q, qd]), got {r}"
            )
        return np.diag(r)
    return check_covariance(r, "regularization", s)


_REMEDY = "pass a larger `regularization` (the variance of the robot's state measurement)"

_NOT_FINITE = (
    "controller {name} is not finite; the distribution's covariance is too close to "
    "singular: pass a larger `regularization`"
)


class ControlNoiseWarning(UserWarning):
    """A given control noise is larger than the distribution allows at some steps."""


def _match_moments(
    f: FloatArray,
    sig: FloatArray,
    sig_r: FloatArray,
    ad: FloatArray,
    bd: FloatArray,
    noise: FloatArray,
    warn: bool,
) -> FloatArray:
    """Gains whose closed loop gives the next covariance exactly where the plant allows it.

    Coordinates ``x1 = N y`` (``N = [I, -dt/2 I]``, ``N Bd = 0``: not actuated this step) and
    ``x2 = V y`` (``V = Bd^+``, ``V Bd = I``). With ``G = V Ad + K`` the closed loop gives
    ``Cov(x1', x2') = J Sigma_t G^T`` (``J = N Ad``) and
    ``Cov(x2') = G Sigma_t G^T + Sigma_u / dt``; ``Cov(x1')`` is the plant's alone. In whitened
    form ``g = G L`` (``L L^T = Sigma_t``, regularised) the two targets are a linear condition,
    which fixes the part of ``g`` in the row space of ``j = J L``, and a quadratic one, which
    fixes the Gram matrix of the orthogonal part. The remaining rotation is chosen nearest
    (orthogonal Procrustes) to the distribution's own one-step conditional mean map ``F``.
    Where the noise alone exceeds the target, the orthogonal part is as small as possible.
    """
    d = sig.shape[1] // 2
    dt = float(ad[0, d])
    v = np.linalg.pinv(bd)
    nmat = np.hstack([np.eye(d), -0.5 * dt * np.eye(d)])
    lf = np.asarray(np.linalg.cholesky(sig_r[:-1]), dtype=np.float64)
    jm = nmat @ ad
    j = jm[None] @ lf  # (n-1, D, 2D)
    jt = np.swapaxes(j, -1, -2)
    q, _ = np.linalg.qr(jt, mode="complete")
    q_perp = q[:, :, d:]  # (n-1, 2D, D): orthonormal complement of row(j)
    c = (v[None] @ f) @ lf @ q_perp  # the conditional map's orthogonal part
    s12_0 = nmat[None] @ sig[1:] @ v.T[None]  # target Cov(x1', x2')
    w_0 = symmetrize(v[None] @ sig[1:] @ v.T[None] - noise)  # target Cov(x2') minus the noise
    extra = sig_r[:-1] - sig[:-1]  # the regulariser: L L^T = Sigma_t + R
    # The targets hold for Sigma_t, the factor is of Sigma_t + R: correct them by the
    # regulariser's share G R G^T, evaluated at the conditional map's G (a small correction).
    gain_0 = v[None] @ f
    gr = extra @ np.swapaxes(gain_0, -1, -2)
    s12 = s12_0 + jm[None] @ gr
    w = symmetrize(w_0 + gain_0 @ gr)
    jjt = np.asarray(np.linalg.cholesky(symmetrize(j @ jt)), dtype=np.float64)
    g_par = np.swapaxes(jt @ tri_solve(jjt, tri_solve(jjt, s12), transpose=True), -1, -2)
    r = symmetrize(w - g_par @ np.swapaxes(g_par, -1, -2))
    r_fac = sqrt_factor(r)  # any X with X X^T = R; the rotation is fitted below
    us, _, vt = np.linalg.svd(np.swapaxes(r_fac, -1, -2) @ c)
    g = g_par + r_fac @ (us @ vt) @ np.swapaxes(q_perp, -1, -2)
    # G = g L^-1, i.e. L^T G^T = g^T
    gain_g = np.swapaxes(tri_solve(lf, np.swapaxes(g, -1, -2), transpose=True), -1, -2)
    ev = np.linalg.eigvalsh(r) if warn else np.zeros((r.shape[0], 1))
    floor = 1e-6 * np.abs(np.trace(w, axis1=1, axis2=2))[:, None]
    short = ev[:, 0] < -floor[:, 0]
    if warn and np.any(short):
        warnings.warn(
            f"`control_noise` exceeds what the distribution allows at {int(short.sum())} "
            f"step(s) (first at index {int(np.argmax(short))}); the closed loop is wider than "
            "desired there (feedback at its tightest)",
            ControlNoiseWarning,
            stacklevel=4,
        )
    return gain_g - (v @ ad)[None]


@dataclass(frozen=True, eq=False)
class FeedbackController:
    """Time-varying stochastic feedback controller ``u_t = K_t y_t + k_t + eps_u``.

    Attributes
    ----------
    t : (n_steps,) uniform time grid.
    K : (n_steps, D, 2D) gains ``[P_t, D_t]``.
    k : (n_steps, D) feed-forward terms.
    control_noise : (n_steps, D, D) ``Sigma_u,t``; the applied noise is ``N(0, Sigma_u,t / dt)``.
    initial_mean, initial_cov : the desired state distribution at ``t[0]`` (for rollouts).
    method : "discrete" or "continuous".

    The control at the last step is never applied by :func:`simulate` (there is no next step);
    it repeats the previous one.

    Examples
    --------
    >>> import numpy as np, promp
    >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(12),
    ...                 weight_cov=np.eye(12), duration=1.0)
    >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 51)))
    >>> u = ctl.control(10, np.zeros(4))       # inside a robot loop: state in, control out
    >>> u.shape, ctl.method, round(ctl.dt, 3)
    ((2,), 'discrete', 0.02)
    """

    t: FloatArray
    K: FloatArray
    k: FloatArray
    control_noise: FloatArray
    initial_mean: FloatArray
    initial_cov: FloatArray
    method: str

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_dofs(self) -> int:
        return int(self.K.shape[1])

    @classmethod
    def from_trajectory(
        cls,
        dist: TrajectoryDistribution,
        *,
        control_noise: ArrayLike | None = None,
        method: str = "discrete",
        regularization: ArrayLike | None = None,
    ) -> FeedbackController:
        """Derive the controller that reproduces ``dist`` in closed loop.

        Parameters
        ----------
        dist : TrajectoryDistribution on a uniform grid (unbatched). The discrete design needs
            its ``cross_cov``; the continuous one its ``mean_dot`` and ``cov_dot`` (and uses
            ``rate_cov`` when present).
        control_noise : (D, D) PSD, or (n_steps, D, D), or None to derive it from the
            distribution: ``Sigma_u dt = Bd^+ (Sigma_{t+1} - C^T Sigma_t^{-1} C) Bd^{+T}``,
            projected onto the PSD cone.
        method : "discrete" (default) or "continuous".
        regularization : variances ``(2D,)``, a scalar or a ``(2D, 2D)`` covariance added to
            ``Sigma_t`` before inverting (default: the distribution's observation noise).

        Returns
        -------
        FeedbackController

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
        ...                 weight_cov=np.eye(6), duration=1.0)
        >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 101)))
        >>> ctl.K.shape, ctl.k.shape, ctl.control_noise.shape
        ((101, 1, 2), (101, 1), (101, 1, 1))
        """
        if not isinstance(dist, TrajectoryDistribution):
            raise TypeError(f"`dist` must be a TrajectoryDistribution, got {type(dist).__name__}")
        if dist.batch_shape:
            raise ValueError("`dist` is batched; derive one controller per member")
        if method not in ("discrete", "continuous"):
            raise ValueError(f"`method` must be 'discrete' or 'continuous', got {method!r}")
        dt = uniform_dt(dist.t)
        n, d = dist.n_steps, dist.n_dofs
        reg = _regularizer(dist, regularization)
        sig = dist.cov
        sig_r = symmetrize(sig + reg)
        mu = dist.mean
        ad, bd = discrete_matrices(d, dt)
        bd_pinv = np.linalg.pinv(bd)  # (D, 2D)

        derived_noise = None
        if dist.cross_cov is not None:
            c = dist.cross_cov  # (n-1, 2D, 2D) = Cov(y_t, y_{t+1})
            ft = solve_psd(sig_r[:-1], c, "Sigma_t + regularization", _REMEDY)  # F^T
            f = np.swapaxes(ft, -1, -2)
            # Noise that makes the next covariance exact for the regularised gain:
            # Q = Sigma_{t+1} - F Sigma_t F^T >= Sigma_{t+1} - C^T Sigma_t^-1 C >= 0.
            q = sig[1:] - f @ sig[:-1] @ ft
            derived_noise = clip_psd(dt * (bd_pinv @ q @ np.swapaxes(bd_pinv, -1, -2)))
        elif method == "discrete":
            raise ValueError(
                "the discrete design needs `dist.cross_cov` (Cov(y_t, y_t+1)); use a "
                "distribution from ProMP.trajectory or blend, or method='continuous'"
            )

        if control_noise is None:
            if derived_noise is None:
                raise ValueError(
                    "deriving the control noise needs `dist.cross_cov`; pass `control_noise`"
                )
            su = np.concatenate([derived_noise, derived_noise[-1:]], axis=0)
        else:
            su = check_array(control_noise, "control_noise", ndim=(2, 3))
            if su.ndim == 2:
                su = np.broadcast_to(check_covariance(su, "control_noise", d), (n, d, d))
            elif su.shape != (n, d, d):
                raise ValueError(
                    f"`control_noise` must have shape ({d}, {d}) or ({n}, {d}, {d}), got {su.shape}"
                )
            else:
                for i in range(n):  # validation only
                    check_covariance(su[i], f"control_noise[{i}]", d)
            su = np.array(su)

        if method == "discrete":
            try:
                gain = _match_moments(
                    f, sig, sig_r, ad, bd, su[:-1] / dt, warn=control_noise is not None
                )  # (n-1, D, 2D)
            except np.linalg.LinAlgError:  # e.g. a (numerically) zero Sigma_t + R
                raise ValueError(_NOT_FINITE.format(name="K")) from None
            ff = (bd_pinv @ (mu[1:] - mu[:-1] @ ad.T)[..., None])[..., 0] - np.einsum(
                "tij,tj->ti", gain, mu[:-1]
            )
            gain = np.concatenate([gain, gain[-1:]], axis=0)
            ff = np.concatenate([ff, ff[-1:]], axis=0)
        else:
            if dist.mean_dot is None or (dist.cov_dot is None and dist.rate_cov is None):
                raise ValueError(
                    "the continuous design needs `dist.mean_dot` and `dist.cov_dot`; use a "
                    "distribution from ProMP.trajectory or blend"
                )
            a, b = continuous_matrices(d)
            if dist.rate_cov is not None:
                rate = dist.rate_cov[:, d:, :]  # Cov(qdd, y), (n, D, 2D)
            else:
                # Only the symmetric part of Cov(qd, qdd) is known: take it symmetric
                cd = np.asarray(dist.cov_dot)
                rate = np.concatenate([cd[:, d:, :d] - sig[:, d:, d:], 0.5 * cd[:, d:, d:]], axis=2)
            # B^+ (Cov(ydot, y) - A Sigma - B Sigma_u B^T / 2): the velocity rows
            m = rate.copy()
            m[:, :, d:] -= 0.5 * su
            gain = np.swapaxes(solve_psd(sig_r, np.swapaxes(m, -1, -2), "Sigma_t", _REMEDY), -1, -2)
            acl = a[None] + b[None] @ gain
            ff = dist.mean_dot[:, d:] - np.einsum("tij,tj->ti", acl, mu)[:, d:]
        for name, v in (("K", gain), ("k", ff)):
            if not np.all(np.isfinite(v)):
                raise ValueError(_NOT_FINITE.format(name=name))
        return cls(_ro(dist.t), _ro(gain), _ro(ff), _ro(su), _ro(mu[0]), _ro(sig[0]), method)

    def control(
        self, step: int, state: ArrayLike, *, rng: Any = None, noise: bool = False
    ) -> FloatArray:
        """The control ``u = K y + k`` (plus ``eps_u`` if ``noise``) for one state at ``step``.

        For use inside a robot loop: ``state`` is ``(2D,)`` or a batch ``(n, 2D)``.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
        ...                 weight_cov=np.eye(6), duration=1.0)
        >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 51)))
        >>> y = np.array([0.1, 0.0])
        >>> bool(np.allclose(ctl.control(5, y), ctl.K[5] @ y + ctl.k[5]))
        True
        >>> ctl.control(5, y, noise=True, rng=0).shape
        (1,)
        """
        i = check_int(step, "step", low=0)
        if i >= self.n_steps:
            raise ValueError(f"`step` must be < n_steps={self.n_steps}, got {i}")
        y = check_array(state, "state", ndim=(1, 2))
        if y.shape[-1] != 2 * self.n_dofs:
            raise ValueError(
                f"`state` must have {2 * self.n_dofs} entries [q, qd], got shape {y.shape}"
            )
        u = y @ self.K[i].T + self.k[i]
        if noise:
            gen = check_rng(rng)
            fac = np.linalg.cholesky(self.control_noise[i] / self.dt + 1e-300 * np.eye(self.n_dofs))
            u = u + gen.standard_normal(u.shape) @ fac.T
        return u

    def __call__(self, step: int, state: ArrayLike) -> FloatArray:
        """Noise-free control, ``policy(k, y)`` signature for :mod:`promp.sim`."""
        return self.control(step, state)


@dataclass(frozen=True)
class Rollouts:
    """Closed-loop simulation result.

    ``states (n_rollouts, n_steps, 2D)``, ``controls (n_rollouts, n_steps - 1, D)`` (the
    applied accelerations, noise included), ``t (n_steps,)``.
    """

    t: FloatArray
    states: FloatArray
    controls: FloatArray


_DIVERGES = (
    "the closed loop diverges ({what} overflow): the controller's gains are too large "
    "for its time step; derive it on a finer grid, with method='discrete', or with a "
    "larger `regularization`"
)


@np.errstate(over="ignore", invalid="ignore")  # an overflow is reported below, as an error
def simulate(
    controller: FeedbackController,
    n_rollouts: int,
    *,
    initial_state: ArrayLike | None = None,
    rng: np.random.Generator | int | None = None,
) -> Rollouts:
    """Run the controller on the noisy double integrator, vectorised over rollouts.

    Parameters
    ----------
    controller : FeedbackController
    n_rollouts : int >= 1
    initial_state : (2D,) or (n_rollouts, 2D); default: samples of the desired distribution at
        ``t[0]``.
    rng : Generator, int seed or None.

    Returns
    -------
    Rollouts

    Examples
    --------
    >>> import numpy as np, promp
    >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
    ...                 weight_cov=np.eye(6), duration=1.0)
    >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 101)))
    >>> promp.simulate(ctl, 50, rng=0).states.shape
    (50, 101, 2)
    """
    if not isinstance(controller, FeedbackController):
        raise TypeError(
            f"`controller` must be a FeedbackController, got {type(controller).__name__}"
        )
    nr = check_int(n_rollouts, "n_rollouts", low=1)
    gen = check_rng(rng)
    n, d, dt = controller.n_steps, controller.n_dofs, controller.dt
    s = 2 * d
    if initial_state is None:
        fac = psd_factor(controller.initial_cov, rank_tol=0.0)
        y0 = controller.initial_mean + gen.standard_normal((nr, s)) @ fac.T
    else:
        y0 = check_array(initial_state, "initial_state", ndim=(1, 2))
        if y0.shape[-1] != s or (y0.ndim == 2 and y0.shape[0] != nr):
            raise ValueError(
                f"`initial_state` must have shape ({s},) or ({nr}, {s}), got {y0.shape}"
            )
        y0 = np.broadcast_to(y0, (nr, s))
    ad, bd = discrete_matrices(d, dt)
    fac_t = np.swapaxes(
        psd_factor(controller.control_noise[:-1] / dt, rank_tol=0.0), -1, -2
    )  # (n-1, D, D)
    # Time-major storage, so each step writes contiguous rows; the noise is drawn step by step
    # into one buffer (the same stream as one (n-1, n_rollouts, D) draw, without two more
    # arrays of that size, whose page faults cost more than the arithmetic).
    states = np.empty((n, nr, s))
    controls = np.empty((n - 1, nr, d))
    states[0] = y0
    k_mat, k_ff = controller.K, controller.k
    z = np.empty((nr, d))
    for i in range(n - 1):  # the recursion is sequential in time; rollouts are vectorised
        u = controls[i]  # written in place: no temporaries per step
        np.matmul(states[i], k_mat[i].T, out=u)
        u += k_ff[i]
        gen.standard_normal(out=z)
        u += z @ fac_t[i]
        y = states[i + 1]
        np.matmul(states[i], ad.T, out=y)
        y += u @ bd.T
    if not np.all(np.isfinite(states[-1])):  # non-finite values propagate to the last step
        raise ValueError(_DIVERGES.format(what="the states"))
    states.setflags(write=False)
    controls.setflags(write=False)
    # (n_rollouts, n_steps, .) views of the time-major arrays: values as documented, no copy
    return Rollouts(_ro(controller.t), np.swapaxes(states, 0, 1), np.swapaxes(controls, 0, 1))


@dataclass(frozen=True)
class ClosedLoopMoments:
    """Exact mean ``(n_steps, 2D)`` and covariance ``(n_steps, 2D, 2D)`` of the closed loop."""

    t: FloatArray
    mean: FloatArray
    cov: FloatArray


@np.errstate(over="ignore", invalid="ignore")  # an overflow is reported below, as an error
def closed_loop_moments(
    controller: FeedbackController,
    *,
    initial_mean: ArrayLike | None = None,
    initial_cov: ArrayLike | None = None,
) -> ClosedLoopMoments:
    """Propagate the state distribution through the closed loop exactly (no Monte Carlo).

    ``mu' = (Ad + Bd K) mu + Bd k``, ``S' = (Ad + Bd K) S (Ad + Bd K)^T + Bd (Sigma_u / dt) Bd^T``.
    Comparing this with the desired distribution measures a design's bias free of sampling
    noise.

    Examples
    --------
    >>> import numpy as np, promp
    >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
    ...                 weight_cov=np.eye(6), duration=1.0)
    >>> d = p.trajectory(np.linspace(0, 1, 101))
    >>> cl = promp.closed_loop_moments(promp.FeedbackController.from_trajectory(d))
    >>> err = np.linalg.norm(cl.cov - d.cov, axis=(1, 2)) / np.linalg.norm(d.cov, axis=(1, 2))
    >>> bool(err.max() < 0.01)
    True
    """
    if not isinstance(controller, FeedbackController):
        raise TypeError(
            f"`controller` must be a FeedbackController, got {type(controller).__name__}"
        )
    d, n, dt = controller.n_dofs, controller.n_steps, controller.dt
    s = 2 * d
    m0 = (
        controller.initial_mean
        if initial_mean is None
        else check_array(initial_mean, "initial_mean", shape=(s,))
    )
    c0 = (
        controller.initial_cov
        if initial_cov is None
        else check_covariance(initial_cov, "initial_cov", s)
    )
    ad, bd = discrete_matrices(d, dt)
    mcl = ad[None] + bd[None] @ controller.K  # (n, 2D, 2D)
    noise = bd[None] @ (controller.control_noise / dt) @ bd.T[None]
    mean = np.empty((n, s))
    cov = np.empty((n, s, s))
    mean[0], cov[0] = m0, c0
    for i in range(n - 1):  # a sequential recursion on 2D x 2D matrices
        mean[i + 1] = mcl[i] @ mean[i] + bd @ controller.k[i]
        cov[i + 1] = symmetrize(mcl[i] @ cov[i] @ mcl[i].T + noise[i])
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        raise ValueError(_DIVERGES.format(what="its moments"))
    return ClosedLoopMoments(_ro(controller.t), _ro(mean), _ro(cov))
