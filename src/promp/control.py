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

from ._validation import check_array, check_covariance, check_int, check_rng
from ._validation import frozen_copy as _ro
from .gaussian import symmetrize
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


def _clip_psd(a: FloatArray) -> FloatArray:
    """Batched symmetric PSD projection (eigenvalues clipped at zero)."""
    a = symmetrize(a)
    try:  # already positive definite everywhere (the usual case): nothing to clip
        np.linalg.cholesky(a)
        return a
    except np.linalg.LinAlgError:
        pass
    w, v = np.linalg.eigh(a)
    return symmetrize((v * np.maximum(w, 0.0)[..., None, :]) @ np.swapaxes(v, -1, -2))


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


def _tri_solve(lf: FloatArray, b: FloatArray, *, transpose: bool = False) -> FloatArray:
    """Solve ``L X = B`` (or ``L^T X = B``) for a batch of small lower-triangular ``L``.

    Substitution row by row, vectorised over the batch: for thousands of 14 x 14 systems this
    is several times faster than a batched LU solve, which pays a LAPACK call per matrix.
    """
    m = lf.shape[-1]
    x = np.empty(np.broadcast_shapes(lf.shape[:-2], b.shape[:-2]) + b.shape[-2:])
    rows = range(m - 1, -1, -1) if transpose else range(m)
    for i in rows:
        if transpose:  # row i of L^T is column i of L, entries below the diagonal
            acc = np.einsum("nj,njk->nk", lf[:, i + 1 :, i], x[:, i + 1 :])
        else:
            acc = np.einsum("nj,njk->nk", lf[:, i, :i], x[:, :i])
        x[:, i] = (b[:, i] - acc) / lf[:, i, i, None]
    return x


def _cholesky(a: FloatArray, what: str) -> FloatArray:
    try:
        return np.asarray(np.linalg.cholesky(a), dtype=np.float64)
    except np.linalg.LinAlgError:
        bad = [i for i in range(a.shape[0]) if np.linalg.eigvalsh(a[i])[0] <= 0][:1]
        raise ValueError(
            f"{what} is singular at step {bad[0] if bad else '?'}; pass a larger "
            "`regularization` (the variance of the robot's state measurement)"
        ) from None


def _solve_psd(a: FloatArray, b: FloatArray, what: str) -> FloatArray:
    """``a^{-1} b`` for a batch of SPD matrices, by Cholesky."""
    c = _cholesky(a, what)
    return _tri_solve(c, _tri_solve(c, b), transpose=True)


def _psd_sqrt_factor(a: FloatArray) -> FloatArray:
    """A batch of factors ``X`` with ``X X^T = a`` for symmetric ``a``, negative parts clipped.

    Cholesky where every matrix is positive definite (the usual case), else eigenvalues.
    """
    try:
        return np.asarray(np.linalg.cholesky(a), dtype=np.float64)
    except np.linalg.LinAlgError:
        ev, vec = np.linalg.eigh(a)
        return vec * np.sqrt(np.maximum(ev, 0.0))[..., None, :]


_NOT_FINITE = (
    "controller {name} is not finite; the distribution's covariance is too close to "
    "singular: pass a larger `regularization`"
)


class ReachabilityWarning(UserWarning):
    """The plant cannot follow the distribution at some steps; the warning names them.

    Raised, for example, for a blend that switches faster than a double integrator can follow.
    The message gives the steps and the expected shortfall of the closed-loop variance.
    """


class ControlNoiseWarning(ReachabilityWarning):
    """A given control noise is larger than the distribution allows at some steps."""


class GainWarning(UserWarning):
    """The continuous design's gains are too large for its time step (they explode)."""


def _psd_part(a: FloatArray) -> tuple[FloatArray, float]:
    """The PSD part of one symmetric matrix and the size of its dropped negative part."""
    w, v = np.linalg.eigh(a)
    neg = float(-min(w[0], 0.0))
    if neg == 0.0:
        return a, 0.0
    return (v * np.maximum(w, 0.0)) @ v.T, neg


def _step_ranges(steps: NDArray[np.intp]) -> str:
    """``[1, 2, 3, 7]`` -> ``"1-3, 7"`` (at most eight ranges)."""
    out: list[str] = []
    lo = prev = int(steps[0])
    for s in [int(x) for x in steps[1:]] + [-10]:
        if s != prev + 1:
            out.append(f"{lo}-{prev}" if prev > lo else f"{lo}")
            lo = s
        prev = s
    return ", ".join(out[:8]) + (", ..." if len(out) > 8 else "")


_MISS_TOL = 0.03  # a closed-loop variance off by more than 3 % of its maximum is reported


@dataclass(frozen=True)
class _Design:
    gain: FloatArray  # (n-1, D, 2D)
    ff: FloatArray  # (n-1, D)
    noise: FloatArray  # (n-1, D, D) W_t = Sigma_u,t / dt
    mean: FloatArray  # (n, 2D) designed closed-loop mean
    cov: FloatArray  # (n, 2D, 2D) designed closed-loop covariance
    missed: NDArray[np.bool_]  # (n,) steps whose variance misses the desired one


def _design_discrete(
    dist: TrajectoryDistribution,
    g_ref: FloatArray,
    w_ref: FloatArray | None,
    w_fix: FloatArray | None,
    delay: int,
) -> _Design:
    """Sequential moment matching against the closed loop's actual moments (see module doc).

    ``g_ref (n-1, D, 2D)`` is the reference map (the distribution's one-step conditional,
    ``V F``) that fixes the free rotation; ``w_ref`` the reference noise ``Sigma_u / dt`` of
    the derived design, ``w_fix`` a given one. ``delay`` is the sensor delay in steps.
    """
    n, d = dist.n_steps, dist.n_dofs
    s = 2 * d
    dt = float(dist.t[1] - dist.t[0])
    ad, bd = discrete_matrices(d, dt)
    v = np.linalg.pinv(bd)
    nmat = np.hstack([np.eye(d), -0.5 * dt * np.eye(d)])
    jm = nmat @ ad  # x1' = J y: the part of the next state no control reaches
    vad = v @ ad
    sig, mu = dist.cov, dist.mean
    d11 = nmat @ sig @ nmat.T  # (n, D, D) Cov(x1_t) desired
    nmu = mu @ nmat.T
    adbd = [np.linalg.matrix_power(ad, i) @ bd for i in range(delay + 1)]  # Ad^i Bd
    scale = np.max(np.diagonal(sig, axis1=1, axis2=2), axis=0)  # per component
    # variances below this are round-off of an exact zero (a deterministic start): no support
    floor = 1e-14 * max(float(np.max(np.linalg.eigvalsh(sig)[:, -1])), 1e-300)
    derived = w_fix is None

    gain = np.empty((n - 1, d, s))
    ff = np.empty((n - 1, d))
    noise = np.empty((n - 1, d, d))
    mean = np.empty((n, s))
    cov = np.empty((n, s, s))
    missed = np.zeros(n, dtype=bool)
    m = mu[0].copy()
    p = symmetrize(sig[0].copy())  # Cov(y_hat_t): what the controller knows
    e = np.zeros((s, s))  # Cov(y_t - y_hat_t): the noise of the last `delay` steps
    mean[0], cov[0] = m, p
    half = 0.5 * dt
    for t in range(n - 1):  # sequential: each design uses the moments actually reached
        st = p + e
        a11 = jm @ st @ jm.T  # Cov(x1_{t+1}), fixed by the plant
        x1m = jm @ m
        blk = sig[t + 1]
        vv = blk[d:, d:]
        if t + 2 < n:  # two-step target: x1_{t+2} = x1_{t+1} + dt qd_{t+1}
            qv = blk[:d, d:]
            c = (d11[t + 2] - a11) / (2 * dt) + 0.5 * (qv - qv.T)
            vqq = 0.5 * (a11 + d11[t + 2]) - 0.25 * dt * dt * vv
            vm = (nmu[t + 2] - x1m) / dt
        else:
            c = blk[:d, d:]
            vqq = a11 + half * (c + c.T) - 0.25 * dt * dt * vv
            vm = mu[t + 1, d:]
        tgt = np.block([[vqq, c], [c.T, vv]])
        tmean = np.concatenate([x1m + half * vm, vm])
        p12 = nmat @ tgt @ v.T  # target Cov(x1', x2')
        p22 = v @ tgt @ v.T  # target Cov(x2')
        if delay:
            p12 = p12 - jm @ e @ vad.T
            p22 = p22 - vad @ e @ vad.T
        lam, u = np.linalg.eigh(p)
        live = lam > floor + 1e-12 * max(float(lam[-1]), 0.0)
        ul, sq = u[:, live], np.sqrt(lam[live])
        zl = ul * sq  # a factor of P restricted to its support, (2D, r)
        r = zl.shape[1]
        if r:
            jr = jm @ zl
            uj, sj, vjh = np.linalg.svd(jr)
            rank = int(np.sum(sj > 1e-8 * sj[0] + 1e-300))
            # g = G Z: the linear target fixes its part in the row space of J Z ...
            hpar = ((vjh[:rank].T / sj[:rank]) @ (uj[:, :rank].T @ p12)).T
            nq = vjh[rank:].T  # ... its orthogonal part is free: (r, k)
        else:
            hpar, nq = np.zeros((d, 0)), np.zeros((0, 0))
        total = symmetrize(p22 - hpar @ hpar.T)
        if derived:
            assert w_ref is not None
            gram, _ = _psd_part(symmetrize(total - w_ref[t]))
        else:
            gram = symmetrize(total - w_fix[t])  # type: ignore[index]
        k = nq.shape[1]
        h = hpar
        if k:
            eg, ug = np.linalg.eigh(gram)
            keep = min(k, d)
            y0 = np.zeros((d, k))
            y0[:, :keep] = ug[:, -keep:] * np.sqrt(np.maximum(eg[-keep:], 0.0))
            # the remaining rotation: nearest to the reference map (orthogonal Procrustes)
            a, _, bh = np.linalg.svd(y0.T @ ((g_ref[t] @ zl) @ nq))
            h = hpar + (y0 @ (a @ bh)) @ nq.T
        if derived:
            w, _ = _psd_part(symmetrize(p22 - h @ h.T))
        else:
            w = w_fix[t]  # type: ignore[index]
        g = (h / sq) @ ul.T if r else np.zeros((d, s))
        kt = g - vad
        ft = v @ tmean - g @ m
        mcl = ad + bd @ kt
        m = mcl @ m + bd @ ft
        if delay:
            p = mcl @ p @ mcl.T
            if t >= delay:
                p += adbd[delay] @ noise[t - delay] @ adbd[delay].T
            noise[t] = w
            e = np.zeros((s, s))
            for i in range(min(delay, t + 1)):
                e += adbd[i] @ noise[t - i] @ adbd[i].T
        else:
            noise[t] = w
            p = mcl @ p @ mcl.T + bd @ w @ bd.T
        p = symmetrize(p)
        gain[t], ff[t] = kt, ft
        mean[t + 1], cov[t + 1] = m, p + e
        dev = np.abs(np.diagonal(cov[t + 1]) - np.diagonal(blk)) / np.maximum(scale, 1e-300)
        missed[t + 1] = bool(np.max(dev) > _MISS_TOL)
    return _Design(gain, ff, noise, mean, cov, missed)


def _warn_missed(design: _Design, dist: TrajectoryDistribution, given_noise: bool) -> None:
    """A warning naming the steps the plant cannot follow and the expected shortfall."""
    if not np.any(design.missed):
        return
    d = dist.n_dofs
    var, want = (np.diagonal(c, axis1=1, axis2=2) for c in (design.cov, dist.cov))
    rel = np.abs(var - want) / np.maximum(np.max(want, axis=0), 1e-300)
    steps = np.flatnonzero(design.missed)
    what = (
        "`control_noise` exceeds what the distribution allows"
        if given_noise
        else "the distribution is not reachable by the double integrator"
    )
    warnings.warn(
        f"{what} at {steps.size} step(s) ({_step_ranges(steps)}; first at "
        f"t={dist.t[steps[0]]:.4g} s): the closed-loop variance is expected to miss the desired "
        f"one by up to {100 * rel[:, :d].max():.3g} % (positions) and "
        f"{100 * rel[:, d:].max():.3g} % (velocities) of its maximum",
        ControlNoiseWarning if given_noise else ReachabilityWarning,
        stacklevel=3,
    )


def _warn_exploding(gain: FloatArray, dt: float, t: FloatArray) -> None:
    """Warn where the continuous gains change the state by more than itself in one step."""
    d = gain.shape[1]
    size = (
        np.linalg.norm(gain[:, :, :d], ord=2, axis=(1, 2)) * dt * dt
        + np.linalg.norm(gain[:, :, d:], ord=2, axis=(1, 2)) * dt
    )
    bad = np.flatnonzero(size > 1.0)
    if bad.size:
        warnings.warn(
            f"the continuous design's gains explode at {bad.size} step(s) ({_step_ranges(bad)}; "
            f"first at t={t[bad[0]]:.4g} s): |P| dt^2 + |D| dt reaches {size.max():.3g} (> 1), "
            "so the discretised loop is far from the continuous one there; use "
            "method='discrete'",
            GainWarning,
            stacklevel=3,
        )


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
    sensor_delay: int = 0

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
        sensor_delay: int = 0,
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
        delay = check_int(sensor_delay, "sensor_delay", low=0)
        if delay >= n:
            raise ValueError(
                f"`sensor_delay` must be < n_steps={n} (the number of time steps), got {delay}"
            )
        if delay and method == "continuous":
            raise ValueError("`sensor_delay` needs method='discrete'")
        reg = _regularizer(dist, regularization)
        sig = dist.cov
        sig_r = symmetrize(sig + reg)
        mu = dist.mean
        ad, bd = discrete_matrices(d, dt)
        bd_pinv = np.linalg.pinv(bd)  # (D, 2D)

        derived_noise = None
        f = None
        if dist.cross_cov is not None:
            c = dist.cross_cov  # (n-1, 2D, 2D) = Cov(y_t, y_{t+1})
            ft = _solve_psd(sig_r[:-1], c, "Sigma_t + regularization")  # F^T
            f = np.swapaxes(ft, -1, -2)
            # The reference split of the next step's variance into feedback and noise: the
            # residual of the (regularised) one-step conditional,
            # Q = Sigma_{t+1} - F Sigma_t F^T >= Sigma_{t+1} - C^T Sigma_t^-1 C >= 0.
            q = sig[1:] - f @ sig[:-1] @ ft
            derived_noise = _clip_psd(dt * (bd_pinv @ q @ np.swapaxes(bd_pinv, -1, -2)))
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
            assert f is not None
            given = control_noise is not None
            with np.errstate(over="ignore", invalid="ignore"):
                design = _design_discrete(
                    dist,
                    bd_pinv[None] @ f,
                    None if given else su[:-1] / dt,
                    su[:-1] / dt if given else None,
                    delay,
                )
            gain = np.concatenate([design.gain, design.gain[-1:]], axis=0)
            ff = np.concatenate([design.ff, design.ff[-1:]], axis=0)
            if not given:
                su = dt * np.concatenate([design.noise, design.noise[-1:]], axis=0)
            for name, val in (("K", gain), ("k", ff)):
                if not np.all(np.isfinite(val)):
                    raise ValueError(_NOT_FINITE.format(name=name))
            _warn_missed(design, dist, given)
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
            gain = np.swapaxes(_solve_psd(sig_r, np.swapaxes(m, -1, -2), "Sigma_t"), -1, -2)
            acl = a[None] + b[None] @ gain
            ff = dist.mean_dot[:, d:] - np.einsum("tij,tj->ti", acl, mu)[:, d:]
            for name, val in (("K", gain), ("k", ff)):
                if not np.all(np.isfinite(val)):
                    raise ValueError(_NOT_FINITE.format(name=name))
            _warn_exploding(gain, dt, dist.t)
        return cls(_ro(dist.t), _ro(gain), _ro(ff), _ro(su), _ro(mu[0]), _ro(sig[0]), method, delay)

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


class ControllerRunner:
    """A :class:`FeedbackController` in a robot loop: one control per call, with sensor delay.

    The one stateful piece of the controller. With ``controller.sensor_delay = L`` the reading
    that arrives at step ``t`` is the state of step ``t - L``; the runner predicts the current
    state from it and the commands it issued since,
    ``y_hat_t = Ad^L y_{t-L} + sum_{i=1..L} Ad^(i-1) Bd u_cmd,t-i``, and returns
    ``u_t = K_t y_hat_t + k_t`` (plus ``eps_u`` if ``noise``). The prediction uses the commands
    without their noise: the noise stands for what the controller does not know, and the design
    accounts for it. Before the first reading arrives (``t < L``) it predicts from
    ``initial_state``. With ``L = 0`` it is :meth:`FeedbackController.control` at the next step.

    Parameters
    ----------
    controller : FeedbackController
        The controller to run, from :meth:`FeedbackController.from_trajectory`.
    initial_state : array_like, shape (2D,), optional
        The state at ``t[0]`` (the robot's measured start state); default: the controller's
        ``initial_mean``.

    Raises
    ------
    TypeError
        If ``controller`` is not a :class:`FeedbackController`.
    ValueError
        If ``initial_state`` has the wrong shape.

    See Also
    --------
    FeedbackController.control : The stateless per-step law.
    simulate : The same loop vectorised over rollouts.

    Examples
    --------
    A loop on the double integrator whose position and velocity readings arrive one step late:

    >>> import numpy as np, promp
    >>> from promp.plant import step
    >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
    ...                 weight_cov=np.eye(6), duration=1.0)
    >>> ctl = promp.FeedbackController.from_trajectory(
    ...     p.trajectory(np.linspace(0, 1, 51)), sensor_delay=1)
    >>> y = np.zeros(2)
    >>> run = promp.ControllerRunner(ctl, initial_state=y)
    >>> readings = [None]                   # nothing has arrived at step 0
    >>> for i in range(ctl.n_steps - 1):
    ...     u = run.step(readings[i])       # the reading of step i - 1
    ...     readings.append(y)
    ...     y = step(y, u, ctl.dt)
    >>> run.steps_done, y.shape
    (50, (2,))
    """

    def __init__(self, controller: FeedbackController, initial_state: ArrayLike | None = None):
        if not isinstance(controller, FeedbackController):
            raise TypeError(
                f"`controller` must be a FeedbackController, got {type(controller).__name__}"
            )
        s = 2 * controller.n_dofs
        y0 = (
            controller.initial_mean
            if initial_state is None
            else check_array(initial_state, "initial_state", shape=(s,))
        )
        self._ctl = controller
        self._ad, self._bd = discrete_matrices(controller.n_dofs, controller.dt)
        self._yhat = np.array(y0, dtype=np.float64)  # prediction of the current state
        self._cmds: list[FloatArray] = []  # commands of the last `sensor_delay` steps
        self._t = 0

    @property
    def steps_done(self) -> int:
        """Number of controls returned so far (the index of the next step)."""
        return self._t

    def step(
        self,
        reading: ArrayLike | None = None,
        *,
        noise: bool = False,
        rng: np.random.Generator | int | None = None,
    ) -> FloatArray:
        """The control for the next step, given the reading that has just arrived.

        Parameters
        ----------
        reading : array_like, shape (2D,), or None
            The measured state of step ``t - sensor_delay`` (``t`` the current step); None
            before the first reading arrives (``t < sensor_delay``).
        noise : bool, default False
            Add the control noise ``eps_u ~ N(0, Sigma_u,t / dt)``.
        rng : numpy.random.Generator, int or None
            Source of the noise (pass one Generator for the whole loop).

        Returns
        -------
        numpy.ndarray, shape (D,)
            The control ``u_t`` (the desired acceleration).

        Raises
        ------
        ValueError
            A reading of the wrong shape, a missing reading at ``t >= sensor_delay`` (or one
            given before), or a call after the last step.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
        ...                 weight_cov=np.eye(6), duration=1.0)
        >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 51)))
        >>> run = promp.ControllerRunner(ctl)
        >>> bool(np.allclose(run.step(np.array([0.1, 0.0])), ctl.control(0, [0.1, 0.0])))
        True
        """
        ctl, t, lag = self._ctl, self._t, self._ctl.sensor_delay
        if t >= ctl.n_steps - 1:
            raise ValueError(f"the movement has {ctl.n_steps - 1} control steps; all are done")
        if t >= lag:
            if reading is None:
                raise ValueError(f"`reading` (the state of step {t - lag}) is needed at step {t}")
            y = check_array(reading, "reading", shape=(2 * ctl.n_dofs,))
            yhat = y
            for u in self._cmds[len(self._cmds) - lag :] if lag else []:
                yhat = self._ad @ yhat + self._bd @ u  # replay the commands since the reading
        elif reading is not None:
            raise ValueError(
                f"`reading` must be None at step {t}: the first reading (of step 0) arrives at "
                f"step {lag}"
            )
        else:
            yhat = self._yhat
        cmd = ctl.K[t] @ yhat + ctl.k[t]
        if lag:
            self._cmds = (self._cmds + [cmd])[-lag:]
            self._yhat = self._ad @ yhat + self._bd @ cmd
        self._t = t + 1
        if noise:
            fac = _noise_factors(ctl.control_noise[t][None], ctl.dt)[0]
            return cmd + fac @ check_rng(rng).standard_normal(ctl.n_dofs)
        return cmd


@dataclass(frozen=True)
class Rollouts:
    """Closed-loop simulation result.

    ``states (n_rollouts, n_steps, 2D)``, ``controls (n_rollouts, n_steps - 1, D)`` (the
    applied accelerations, noise included), ``t (n_steps,)``.
    """

    t: FloatArray
    states: FloatArray
    controls: FloatArray


def _noise_factors(su: FloatArray, dt: float) -> FloatArray:
    w, v = np.linalg.eigh(symmetrize(su / dt))
    return v * np.sqrt(np.maximum(w, 0.0))[..., None, :]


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
        w, v = np.linalg.eigh(controller.initial_cov)
        fac = v * np.sqrt(np.maximum(w, 0.0))
        y0 = controller.initial_mean + gen.standard_normal((nr, s)) @ fac.T
    else:
        y0 = check_array(initial_state, "initial_state", ndim=(1, 2))
        if y0.shape[-1] != s or (y0.ndim == 2 and y0.shape[0] != nr):
            raise ValueError(
                f"`initial_state` must have shape ({s},) or ({nr}, {s}), got {y0.shape}"
            )
        y0 = np.broadcast_to(y0, (nr, s))
    ad, bd = discrete_matrices(d, dt)
    fac_t = np.swapaxes(_noise_factors(controller.control_noise[:-1], dt), -1, -2)  # (n-1, D, D)
    delay = controller.sensor_delay
    # Time-major storage, so each step writes contiguous rows; the noise is drawn step by step
    # into one buffer (the same stream as one (n-1, n_rollouts, D) draw, without two more
    # arrays of that size, whose page faults cost more than the arithmetic).
    states = np.empty((n, nr, s))
    controls = np.empty((n - 1, nr, d))
    states[0] = y0
    k_mat, k_ff = controller.K, controller.k
    z = np.empty((nr, d))
    if delay:
        # The controller acts on its prediction y_hat_t from the reading of y_{t-delay} and
        # the commands since: y_hat' = Ad y_hat + Bd u_cmd + Ad^delay Bd eps_{t-delay}.
        late = np.linalg.matrix_power(ad, delay) @ bd
        eps = np.empty((n - 1, nr, d))
        yhat = np.array(y0)
        cmd = np.empty((nr, d))
    for i in range(n - 1):  # the recursion is sequential in time; rollouts are vectorised
        u = controls[i]  # written in place: no temporaries per step
        gen.standard_normal(out=z)
        if delay:
            np.matmul(yhat, k_mat[i].T, out=cmd)
            cmd += k_ff[i]
            np.matmul(z, fac_t[i], out=eps[i])
            np.add(cmd, eps[i], out=u)
            yhat = yhat @ ad.T + cmd @ bd.T
            if i >= delay:
                yhat += eps[i - delay] @ late.T
        else:
            np.matmul(states[i], k_mat[i].T, out=u)
            u += k_ff[i]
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


def _gram_factor(cols: FloatArray) -> FloatArray:
    """A square ``Z`` with ``Z Z^T = cols cols^T`` (from the QR factor of ``cols^T``)."""
    r: FloatArray = np.asarray(np.linalg.qr(cols.T, mode="r"), dtype=np.float64)
    return r.T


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
    # Square-root form: every covariance is a Gram matrix Z Z^T, so no variance is negative
    nfac = bd[None] @ _noise_factors(controller.control_noise, dt)  # (n, 2D, D)
    delay = controller.sensor_delay
    late = [np.linalg.matrix_power(ad, i) for i in range(delay + 1)]
    mean = np.empty((n, s))
    cov = np.empty((n, s, s))
    zp = _psd_sqrt_factor(c0[None])[0]  # factor of Cov(y_hat_t), the state the controller sees
    mean[0], cov[0] = m0, zp @ zp.T
    for i in range(n - 1):  # a sequential recursion on 2D x 2D matrices
        mean[i + 1] = mcl[i] @ mean[i] + bd @ controller.k[i]
        if delay:
            cols = [mcl[i] @ zp]
            if i >= delay:
                cols.append(late[delay] @ nfac[i - delay])
            zp = _gram_factor(np.hstack(cols))
            # the noise of the last `delay` steps, which the prediction cannot know
            ze = np.hstack([late[j] @ nfac[i - j] for j in range(min(delay, i + 1))])
            cov[i + 1] = zp @ zp.T + ze @ ze.T
        else:
            zp = _gram_factor(np.hstack([mcl[i] @ zp, nfac[i]]))
            cov[i + 1] = zp @ zp.T
    cov = symmetrize(cov)
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        raise ValueError(_DIVERGES.format(what="its moments"))
    return ClosedLoopMoments(_ro(controller.t), _ro(mean), _ro(cov))
