"""The ProMP stochastic feedback controller (seed Section III) and closed-loop simulation.

Control law (eq. 18, multi-DoF): ``u_t = K_t y_t + k_t + eps_u``, ``K_t = [P_t, D_t]`` of shape
``(D, 2D)``, ``eps_u ~ N(0, Sigma_u,t / dt)`` (a Wiener-process increment), on the double
integrator of :mod:`promp.plant`, ``y' = Ad y + Bd u``. Two designs:

``method="discrete"`` (default)
    Steers the moments the closed loop actually reaches. Going forward in time it keeps the
    closed loop's mean ``m_t`` and covariance ``S_t`` and chooses ``K_t``, ``k_t`` and the
    noise so that the next moments match the desired ones given ``m_t, S_t`` (not given the
    desired ``mu_t, Sigma_t``, which a deviation would never correct). In the coordinates
    ``x1 = N y`` (``N = [I, -dt/2 I]``, ``N Bd = 0``: ``q - dt/2 qd``, which no control moves
    within a step) and ``x2 = V y`` (``V = Bd^+``), ``Cov(x1')`` is the plant's; the targets for
    ``Cov(x1', x2')`` and ``Cov(x2')`` are set so that ``x1`` two steps ahead,
    ``x1_{t+2} = x1_{t+1} + dt qd_{t+1}``, gets its desired mean and covariance (a two-step
    target), which corrects any deviation of ``x1`` in the next step. Exact and near-singular
    covariances (a deterministic start, an exact via-point) need no regulariser: the design
    works on the support of ``S_t``. The free rotation of the gain and the split of the next
    variance between feedback and noise follow the distribution's one-step conditional
    (``regularization`` only shapes this reference). Without sensor delay the design is
    batched over the steps where its outcome is predictable and runs step by step around the
    others. ``sensor_delay=L``: the reading of ``y_{t-L}`` arrives at step ``t``; the controller
    acts on the prediction from it and the commands since (:class:`ControllerRunner`), and the
    design treats the noise of the last ``L`` steps as unknown.
``method="continuous"``
    The continuous-time design of Paraschos et al. (NIPS 2013), the paper's reference, replacing
    the seed's garbled eq. 24-32: ``K_t = B^+ (Cov(dy/dt, y) - A Sigma_t - Sigma_s / 2)
    (Sigma_t + R)^{-1}`` and ``k_t = B^+ (dmu_t/dt - (A + B K_t) mu_t)``, with
    ``Sigma_s = B Sigma_u B^T`` and ``R`` the ``regularization`` (default: the observation
    noise). Exact only as ``dt -> 0``; a :class:`GainWarning` says where its gains explode.

Where the plant cannot follow the distribution (a blend switching faster than a double
integrator can, a given noise larger than the distribution allows), a
:class:`ReachabilityWarning` (:class:`ControlNoiseWarning`) names the steps and the expected
shortfall. :func:`closed_loop_moments` propagates in square-root form, so no variance it
returns is negative.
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
from .plant import LinearPolicy, Policy, continuous_matrices, discrete_matrices, simulate_policy
from .trajectory import ReachabilityWarning, TrajectoryDistribution
from .trajectory import _ranges as _step_ranges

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


class ControlNoiseWarning(ReachabilityWarning):
    """A given control noise is larger than the distribution allows at some steps."""


class GainWarning(UserWarning):
    """The continuous design's gains are too large for its time step (they explode)."""


_MISS_TOL = 0.03  # a closed-loop variance off by more than 3 % of its maximum is reported
_SYNC_TOL = 1e-9  # moments this close (relative) to the predicted ones count as equal


@dataclass(frozen=True)
class _Design:
    gain: FloatArray  # (n-1, D, 2D)
    ff: FloatArray  # (n-1, D)
    noise: FloatArray  # (n-1, D, D) W_t = Sigma_u,t / dt
    mean: FloatArray  # (n, 2D) designed closed-loop mean
    cov: FloatArray  # (n, 2D, 2D) designed closed-loop covariance
    missed: NDArray[np.bool_]  # (n,) steps whose variance misses the desired one


class _Plan:
    """What every step of the discrete design needs: plant, coordinates, desired moments."""

    def __init__(self, dist: TrajectoryDistribution, delay: int) -> None:
        d = dist.n_dofs
        self.n, self.d, self.s = dist.n_steps, d, 2 * d
        self.dt = dt = float(dist.t[1] - dist.t[0])
        self.ad, self.bd = discrete_matrices(d, dt)
        self.v = np.linalg.pinv(self.bd)  # x2 = V y, V Bd = I: the part u sets this step
        self.nmat = np.hstack([np.eye(d), -0.5 * dt * np.eye(d)])  # x1 = N y, N Bd = 0
        self.jm = self.nmat @ self.ad  # x1' = J y: the part of the next state no u reaches
        self.jnull = np.vstack([-0.5 * dt * np.eye(d), np.eye(d)])  # J [-dt/2 I; I] = 0
        self.vad = self.v @ self.ad
        self.sig, self.mu = dist.cov, dist.mean
        self.d11 = self.nmat @ self.sig @ self.nmat.T  # desired Cov(x1_t)
        self.nmu = self.mu @ self.nmat.T
        self.adbd = [np.linalg.matrix_power(self.ad, i) @ self.bd for i in range(delay + 1)]
        self.scale = np.max(np.diagonal(self.sig, axis1=1, axis2=2), axis=0)  # per component
        self.scale = np.maximum(self.scale, 1e-300 + 1e-12 * float(np.max(self.scale)))
        self.std = np.sqrt(self.scale)
        # scaled variances below this are round-off of an exact zero (a deterministic start)
        self.floor = 1e-10

    def targets(
        self, ts: NDArray[np.intp], a11: FloatArray, x1m: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Target moments of ``y_{t+1}`` for steps ``ts``, given ``Cov(x1_{t+1})`` and its mean.

        ``x1 = q - dt/2 qd`` at ``t+1`` is fixed by the plant; the rest is chosen so that
        ``x1_{t+2} = x1_{t+1} + dt qd_{t+1}`` gets its desired mean and covariance (two-step
        target), which corrects any deviation of ``x1`` in the next step. The last step has
        no ``t+2`` and takes the desired velocity moments.
        """
        d, dt, n = self.d, self.dt, self.n
        blk = self.sig[ts + 1]
        vv, qv = blk[:, d:, d:], blk[:, :d, d:]
        two = (ts + 2 < n)[:, None, None]
        nxt = np.minimum(ts + 2, n - 1)
        c_two = (self.d11[nxt] - a11) / (2 * dt) + 0.5 * (qv - np.swapaxes(qv, 1, 2))
        c = np.where(two, c_two, qv)
        ct = np.swapaxes(c, 1, 2)
        vqq = np.where(
            two,
            0.5 * (a11 + self.d11[nxt]) - 0.25 * dt * dt * vv,
            a11 + 0.5 * dt * (c + ct) - 0.25 * dt * dt * vv,
        )
        vm = np.where(two[:, :, 0], (self.nmu[nxt] - x1m) / dt, self.mu[ts + 1, d:])
        tgt = np.concatenate(
            [np.concatenate([vqq, c], axis=2), np.concatenate([ct, vv], axis=2)], axis=1
        )
        return symmetrize(tgt), np.concatenate([x1m + 0.5 * dt * vm, vm], axis=1)


def _predicted_path(
    plan: _Plan, g_ref: FloatArray, w_ref: FloatArray | None, w_fix: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """The design for all steps at once, assuming each step reaches its target.

    Without sensor delay a step that reaches its target leaves ``Cov(x1_{t+2})`` at the desired
    value, so from step 2 on every target is known in closed form; this batches the design
    over steps. Returns the predicted covariances and means ``(n, .)``, gains, feed-forward,
    noise, and the steps where the prediction may not hold (rank-deficient or unreachable),
    which the caller designs one by one.
    """
    n, d, s = plan.n, plan.d, plan.s
    ts = np.arange(n - 1)
    a11 = plan.d11[np.minimum(ts + 1, n - 1)].copy()
    a11[0] = plan.jm @ plan.sig[0] @ plan.jm.T
    x1m = plan.nmu[ts + 1].copy()
    x1m[0] = plan.jm @ plan.mu[0]
    tgt, tmean = plan.targets(ts, a11, x1m)
    cov = np.concatenate([plan.sig[:1], tgt], axis=0)
    mean = np.concatenate([plan.mu[:1], tmean], axis=0)
    st, mt = cov[:-1], mean[:-1]
    flag = np.zeros(n - 1, dtype=bool)
    try:
        lf = np.asarray(np.linalg.cholesky(st), dtype=np.float64)
    except np.linalg.LinAlgError:
        # steps whose target is singular to round-off go to the step-by-step design (flag);
        # the smallest eigenvalue's sign alone is not a safe test (Cholesky can still fail
        # on a tiny positive one), so the cut is relative, and any step it misses is found
        # one by one (this failure path only)
        ev = np.linalg.eigvalsh(st)
        bad = ev[:, 0] <= 1e-12 * np.maximum(ev[:, -1], 1e-300)
        try:
            lf = np.asarray(
                np.linalg.cholesky(np.where(bad[:, None, None], np.eye(s), st)), dtype=np.float64
            )
        except np.linalg.LinAlgError:
            lf = np.empty_like(st)
            for i in range(st.shape[0]):
                try:
                    lf[i] = np.linalg.cholesky(np.eye(s) if bad[i] else st[i])
                except np.linalg.LinAlgError:
                    bad[i] = True
                    lf[i] = np.eye(s)
        flag |= bad
    diag = np.diagonal(lf, axis1=1, axis2=2) / plan.std  # Cholesky of the scaled covariance
    flag |= np.min(diag**2 / np.maximum(np.max(diag**2, axis=1, keepdims=True), 1e-300), 1) < 1e-10
    p12 = plan.nmat @ tgt @ plan.v.T
    p22 = plan.v @ tgt @ plan.v.T
    j = plan.jm[None] @ lf  # (n-1, D, 2D)
    try:
        # the design depends on the row space of j and its complement, not on their bases:
        # r1 from the Cholesky factor of j j^T, the complement lf^-1 null(J) orthonormalised
        # (cheaper than a complete QR of every j^T)
        r1 = np.asarray(np.linalg.cholesky(j @ np.swapaxes(j, 1, 2)), dtype=np.float64)
        x = tri_solve(r1, p12)  # r1^-1 p12, (n-1, D, D)
        gpar = np.swapaxes(tri_solve(r1, x, transpose=True), 1, 2) @ j
        nul = tri_solve(lf, np.broadcast_to(plan.jnull, (n - 1, s, d)))
        cn = np.asarray(np.linalg.cholesky(np.swapaxes(nul, 1, 2) @ nul), dtype=np.float64)
        q2 = np.swapaxes(tri_solve(cn, np.swapaxes(nul, 1, 2)), 1, 2)
    except np.linalg.LinAlgError:
        q, rr = np.linalg.qr(np.swapaxes(j, 1, 2), mode="complete")
        r1 = np.swapaxes(rr[:, :d, :], 1, 2)  # lower triangular, j j^T = r1 r1^T
        x = tri_solve(r1, p12)
        gpar = np.swapaxes(x, 1, 2) @ np.swapaxes(q[:, :, :d], 1, 2)  # in the row space of j
        q2 = q[:, :, d:]
    total = symmetrize(p22 - np.swapaxes(x, 1, 2) @ x)
    tol = 1e-9 * np.abs(np.trace(p22, axis1=1, axis2=2))
    w_use = w_fix if w_fix is not None else w_ref
    assert w_use is not None
    gram = symmetrize(total - w_use)
    try:  # any factor of the Gram matrix will do: the rotation below absorbs the choice
        y0 = np.asarray(np.linalg.cholesky(gram), dtype=np.float64)
        low = np.zeros(n - 1)  # positive definite at every step: nothing to clip
    except np.linalg.LinAlgError:
        eg, ug = np.linalg.eigh(gram)
        y0 = ug * np.sqrt(np.maximum(eg, 0.0))[:, None, :]
        low = eg[:, 0]
    if w_fix is not None:
        flag |= low < -tol
    us, _, vt = np.linalg.svd(np.swapaxes(y0, 1, 2) @ ((g_ref @ lf) @ q2))
    y = y0 @ (us @ vt)  # the free rotation: nearest to the reference map
    h = gpar + y @ np.swapaxes(q2, 1, 2)
    if w_fix is None:
        # where the feedback Gram matrix needed no clipping, the noise is the reference itself
        noise = np.array(w_use)
        cut = np.flatnonzero(low < 0)
        if cut.size:
            ew, vw = np.linalg.eigh(symmetrize(total[cut] - y[cut] @ np.swapaxes(y[cut], 1, 2)))
            flag[cut] |= ew[:, 0] < -tol[cut]
            noise[cut] = (vw * np.maximum(ew, 0.0)[:, None, :]) @ np.swapaxes(vw, 1, 2)
    else:
        noise = w_fix
    g = np.swapaxes(tri_solve(lf, np.swapaxes(h, 1, 2), transpose=True), 1, 2)
    gain = g - plan.vad[None]
    ff = tmean @ plan.v.T - np.einsum("tij,tj->ti", g, mt)
    return cov, mean, gain, ff, noise, flag


def _design_step(
    plan: _Plan,
    t: int,
    m: FloatArray,
    p: FloatArray,
    e: FloatArray,
    g_ref: FloatArray,
    w_ref: FloatArray | None,
    w_fix: FloatArray | None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One step of the design from the actual moments ``m``, ``Cov(y_hat) = p``, error ``e``.

    Coordinates ``x1 = N y`` (not actuated this step) and ``x2 = V y`` (``V Bd = I``). With
    ``G = V Ad + K`` and ``g = G Z`` (``Z Z^T = p``, on its support) the closed loop gives
    ``Cov(x1', x2') = J p G^T + J e (V Ad)^T`` and
    ``Cov(x2') = G p G^T + V Ad e (V Ad)^T + Sigma_u / dt``. The first target is linear and
    fixes the part of ``g`` in the row space of ``J Z``; the second fixes the Gram matrix of
    the orthogonal part (less the noise), whose rotation is chosen nearest (orthogonal
    Procrustes) to the reference map. Returns ``K_t``, ``k_t`` and ``Sigma_u,t / dt``.
    """
    d, s = plan.d, plan.s
    st = p + e
    tgt, tmean = plan.targets(np.array([t]), (plan.jm @ st @ plan.jm.T)[None], (plan.jm @ m)[None])
    p12 = plan.nmat @ tgt[0] @ plan.v.T
    p22 = plan.v @ tgt[0] @ plan.v.T
    if e.any():
        p12 = p12 - plan.jm @ e @ plan.vad.T
        p22 = p22 - plan.vad @ e @ plan.vad.T
    # rank decisions in units of each component's scale (positions and velocities differ)
    dsc = plan.std
    lam, u = np.linalg.eigh(p / np.outer(dsc, dsc))
    live = lam > plan.floor + 1e-12 * max(float(lam[-1]), 0.0)
    ul, sq = u[:, live], np.sqrt(lam[live])
    zl = dsc[:, None] * (ul * sq)  # a factor of p on its support, (2D, r)
    if zl.shape[1]:
        uj, sj, vjh = np.linalg.svd(plan.jm @ zl)
        rank = int(np.sum(sj > 1e-8 * sj[0] + 1e-300))
        hpar = ((vjh[:rank].T / sj[:rank]) @ (uj[:, :rank].T @ p12)).T
        nq = vjh[rank:].T  # the free directions, (r, k)
    else:
        hpar, nq = np.zeros((d, 0)), np.zeros((0, 0))
    total = symmetrize(p22 - hpar @ hpar.T)
    gram = symmetrize(total - (w_ref[t] if w_fix is None else w_fix[t]))  # type: ignore[index]
    h = hpar
    k = nq.shape[1]
    if k:
        eg, ug = np.linalg.eigh(gram)
        keep = min(k, d)
        y0 = np.zeros((d, k))
        y0[:, :keep] = ug[:, -keep:] * np.sqrt(np.maximum(eg[-keep:], 0.0))
        a, _, bh = np.linalg.svd(y0.T @ ((g_ref[t] @ zl) @ nq))
        h = hpar + (y0 @ (a @ bh)) @ nq.T
    if w_fix is None:
        ew, vw = np.linalg.eigh(symmetrize(p22 - h @ h.T))
        w = (vw * np.maximum(ew, 0.0)) @ vw.T
    else:
        w = w_fix[t]
    g = ((h / sq) @ ul.T) / dsc if zl.shape[1] else np.zeros((d, s))  # G Z = g
    return g - plan.vad, plan.v @ tmean[0] - g @ m, w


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
    the derived design, ``w_fix`` a given one. ``delay`` is the sensor delay in steps. Without
    delay the batched prediction is used wherever it holds, and the steps around any step it
    cannot predict are designed one by one.
    """
    plan = _Plan(dist, delay)
    n, d, s = plan.n, plan.d, plan.s
    gain = np.empty((n - 1, d, s))
    ff = np.empty((n - 1, d))
    noise = np.empty((n - 1, d, d))
    mean = np.empty((n, s))
    cov = np.empty((n, s, s))
    mean[0], cov[0] = plan.mu[0], plan.sig[0]
    pre = None if delay else _predicted_path(plan, g_ref, w_ref, w_fix)
    m = plan.mu[0].copy()
    p = symmetrize(plan.sig[0].copy())  # Cov(y_hat_t): what the controller knows
    e = np.zeros((s, s))  # Cov(y_t - y_hat_t): the noise of the last `delay` steps
    synced = pre is not None
    std = plan.std
    ad, bd = plan.ad, plan.bd
    odd = np.append(np.flatnonzero(pre[5]), n - 1) if pre is not None else None
    t = -1
    while t < n - 2:  # sequential: each design uses the moments actually reached
        t += 1
        if pre is not None and odd is not None and synced:
            if not pre[5][t]:  # on the predicted path up to the next step it cannot predict
                t_end = int(odd[np.searchsorted(odd, t)])
                gain[t:t_end], ff[t:t_end], noise[t:t_end] = (a[t:t_end] for a in pre[2:5])
                cov[t + 1 : t_end + 1] = pre[0][t + 1 : t_end + 1]
                mean[t + 1 : t_end + 1] = pre[1][t + 1 : t_end + 1]
                t = t_end - 1
                continue
            m, p = pre[1][t].copy(), pre[0][t].copy()
        kt, ft, w = _design_step(plan, t, m, p, e, g_ref, w_ref, w_fix)
        mcl = ad + bd @ kt
        m = mcl @ m + bd @ ft
        noise[t] = w
        if delay:
            p = mcl @ p @ mcl.T
            if t >= delay:
                p += plan.adbd[delay] @ noise[t - delay] @ plan.adbd[delay].T
            e = np.zeros((s, s))
            for i in range(min(delay, t + 1)):
                e += plan.adbd[i] @ noise[t - i] @ plan.adbd[i].T
        else:
            p = mcl @ p @ mcl.T + bd @ w @ bd.T
        p = symmetrize(p)
        gain[t], ff[t] = kt, ft
        mean[t + 1], cov[t + 1] = m, p + e
        if pre is not None:  # back on the predicted path?
            sc = np.sqrt(np.outer(plan.scale, plan.scale))
            synced = bool(
                np.max(np.abs(p - pre[0][t + 1]) / sc) < _SYNC_TOL
                and np.max(np.abs(m - pre[1][t + 1]) / std) < _SYNC_TOL
            )
    var = np.diagonal(cov, axis1=1, axis2=2)
    want = np.diagonal(plan.sig, axis1=1, axis2=2)
    missed = np.max(np.abs(var - want) / plan.scale, axis=1) > _MISS_TOL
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

    Construct it with :meth:`from_trajectory`. The control at the last step is never applied
    by :func:`simulate` (there is no next step); it repeats the previous one.

    Parameters
    ----------
    t : numpy.ndarray, shape (n_steps,)
        Uniform time grid in seconds.
    K : numpy.ndarray, shape (n_steps, D, 2D)
        Gains ``[P_t, D_t]``.
    k : numpy.ndarray, shape (n_steps, D)
        Feed-forward terms.
    control_noise : numpy.ndarray, shape (n_steps, D, D)
        ``Sigma_u,t``; the applied noise is ``N(0, Sigma_u,t / dt)``.
    initial_mean : numpy.ndarray, shape (2D,)
        The desired state mean at ``t[0]`` (for rollouts).
    initial_cov : numpy.ndarray, shape (2D, 2D)
        The desired state covariance at ``t[0]``.
    method : str
        "discrete" or "continuous".
    sensor_delay : int, default 0
        Steps by which the state reading arrives late; ``K`` and ``k`` then act on the
        predicted state (see :class:`ControllerRunner`).

    See Also
    --------
    ControllerRunner : The controller in a robot loop, with sensor delay.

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
        dist : TrajectoryDistribution
            On a uniform grid, unbatched: a primitive's trajectory, conditioned (exactly or
            softly), a product or a blend. The discrete design needs its ``cross_cov``; the
            continuous one its ``mean_dot`` and ``cov_dot`` (and uses ``rate_cov`` if present).
        control_noise : array_like, shape (D, D) or (n_steps, D, D), optional
            The plant's noise ``Sigma_u`` (PSD); the gains compensate it. Default: derived from
            the distribution (the residual of its one-step conditional, lowered where the
            closed loop needs less).
        method : {"discrete", "continuous"}, default "discrete"
            The design (see the module documentation).
        regularization : array_like, optional
            Variances ``(2D,)``, a scalar or a ``(2D, 2D)`` covariance ``R`` added to
            ``Sigma_t`` before inverting it: in the continuous design, where it bounds the
            gains; in the discrete one only for the reference conditional, which shapes the
            split between feedback and noise (its accuracy does not depend on it). Default:
            the distribution's observation noise.
        sensor_delay : int, default 0
            Steps by which the state reading arrives late (>= 0, < ``n_steps``; discrete
            design only). The controller predicts the current state from the late reading and
            the commands since (:class:`ControllerRunner`); the design accounts for the noise
            of the last ``sensor_delay`` steps, which the prediction cannot know.

        Returns
        -------
        FeedbackController
            Gains, feed-forward and control noise for every step.

        Raises
        ------
        TypeError
            If ``dist`` is not a TrajectoryDistribution, or ``sensor_delay`` not an integer.
        ValueError
            A batched ``dist``, a non-uniform or too short grid, a missing ``cross_cov`` (or
            derivatives, for the continuous design), a bad ``control_noise``,
            ``regularization`` or ``sensor_delay``, or gains that are not finite.

        Warns
        -----
        ReachabilityWarning
            Where the closed loop is expected to miss the desired variance by more than 3 % of
            its maximum (the message names the steps and the shortfall);
            :class:`ControlNoiseWarning` when a given ``control_noise`` is the cause.
        GainWarning
            Where the continuous design's gains explode for the time step.

        References
        ----------
        Paraschos et al., Humanoids 2013, Section III, eq. 16-23.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
        ...                 weight_cov=np.eye(6), duration=1.0)
        >>> ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 101)))
        >>> ctl.K.shape, ctl.k.shape, ctl.control_noise.shape
        ((101, 1, 2), (101, 1), (101, 1, 1))

        Conditioned exactly on the robot's state (zero start variance), read one step late:

        >>> start = p.condition(0.0, position=[0.2], velocity=[0.0])
        >>> dist = start.trajectory(np.linspace(0, 1, 101))
        >>> ctl = promp.FeedbackController.from_trajectory(dist, sensor_delay=1)
        >>> cl = promp.closed_loop_moments(ctl)
        >>> var, want = (np.diagonal(c, axis1=1, axis2=2) for c in (cl.cov, dist.cov))
        >>> bool(np.abs(var - want).max() < 0.01 * want.max())
        True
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
            ft = solve_psd(sig_r[:-1], c, "Sigma_t + regularization", _REMEDY)  # F^T
            f = np.swapaxes(ft, -1, -2)
            # The reference split of the next step's variance into feedback and noise: the
            # residual of the (regularised) one-step conditional,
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
                su = symmetrize(dt * np.concatenate([design.noise, design.noise[-1:]], axis=0))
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
            gain = np.swapaxes(solve_psd(sig_r, np.swapaxes(m, -1, -2), "Sigma_t", _REMEDY), -1, -2)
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

        Parameters
        ----------
        step : int
            Time index, ``0 <= step < n_steps``.
        state : array_like, shape (2D,) or (n, 2D)
            The state ``[q, qd]`` (with a sensor delay: the predicted state, see
            :class:`ControllerRunner`).
        rng : numpy.random.Generator, int or None
            Source of the noise.
        noise : bool, default False
            Add ``eps_u ~ N(0, Sigma_u,t / dt)``.

        Returns
        -------
        numpy.ndarray, shape (D,) or (n, D)
            The desired accelerations.

        Raises
        ------
        ValueError
            A ``step`` out of range or a ``state`` of the wrong shape or not finite.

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
        kmat = self.K
        if (  # the robot-loop fast path: nothing to convert, and a state whose |y|_inf is
            # within the bound cannot overflow K y + k (see _state_bound), so no errstate
            # (entering it costs more than the product); NaN, inf or a huge state fail the
            # bound and take the checked path below
            type(step) is int
            and 0 <= step < kmat.shape[0]
            and type(state) is np.ndarray
            and state.dtype == np.float64
            and state.shape == (kmat.shape[2],)
            and float(np.maximum.reduce(np.abs(state))) <= self._state_bound()
        ):
            u = np.dot(kmat[step], state) + self.k[step]  # np.dot: less call overhead than @
            return self._noisy(step, u, rng) if noise else u
        i = check_int(step, "step", low=0)
        if i >= self.n_steps:
            raise ValueError(f"`step` must be < n_steps={self.n_steps}, got {i}")
        y = check_array(state, "state", ndim=(1, 2))
        if y.shape[-1] != 2 * self.n_dofs:
            raise ValueError(
                f"`state` must have {2 * self.n_dofs} entries [q, qd], got shape {y.shape}"
            )
        with np.errstate(over="ignore", invalid="ignore"):  # reported below instead
            u = y @ kmat[i].T + self.k[i]
        if not np.isfinite(u).all():
            raise ValueError(
                "the control for this `state` overflows: the state is far outside the "
                "distribution the controller was derived for"
            )
        return self._noisy(i, u, rng) if noise else u

    def _noisy(self, i: int, u: FloatArray, rng: np.random.Generator | int | None) -> FloatArray:
        """``u`` plus a draw of step ``i``'s control noise ``N(0, Sigma_u / dt)``."""
        gen = check_rng(rng)
        fac = psd_factor(self.control_noise[i][None] / self.dt, rank_tol=0.0)[0]
        out: FloatArray = u + gen.standard_normal(u.shape) @ fac.T
        return out

    def _noise_factor(self) -> FloatArray:
        """Factors ``L_t`` of ``Sigma_u,t / dt`` for the applied steps, ``(n_steps - 1, D, D)``.

        Cholesky where every step is positive definite (any factor gives the same noise
        distribution), eigenvalues where one is singular. The one factor of :func:`simulate`
        and of the arm's execution, which reproduce each other's draws.
        """
        return sqrt_factor(self.control_noise[:-1] / self.dt)

    def _state_bound(self) -> float:
        """A bound on ``|y|_inf`` below which every entry of ``K_t y + k_t`` stays below 1e300.

        ``|K_t y + k_t|_inf <= max|K| * 2D * |y|_inf + max|k|``; computed once per controller.
        """
        cached = self.__dict__.get("_bound_cache")
        if cached is None:
            kmax = float(np.max(np.abs(self.K), initial=0.0))
            fmax = float(np.max(np.abs(self.k), initial=0.0))
            cached = min(max(1e300 - fmax, 0.0) / max(kmax * self.K.shape[2], 1e-300), 1e300)
            object.__setattr__(self, "_bound_cache", cached)
        return float(cached)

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
            fac = psd_factor(ctl.control_noise[t][None] / ctl.dt, rank_tol=0.0)[0]
            return cmd + fac @ check_rng(rng).standard_normal(ctl.n_dofs)
        return cmd


@dataclass(frozen=True)
class Rollouts:
    """Closed-loop simulation result.

    Parameters
    ----------
    t : numpy.ndarray, shape (n_steps,)
        Times in seconds.
    states : numpy.ndarray, shape (n_rollouts, n_steps, 2D)
        The plant's states ``[q, qd]``.
    controls : numpy.ndarray, shape (n_rollouts, n_steps - 1, D)
        The applied accelerations, noise included.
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

    With ``controller.sensor_delay = L`` the controller acts on its prediction of the state
    from the reading of step ``t - L`` and its commands since (as :class:`ControllerRunner`).

    Parameters
    ----------
    controller : FeedbackController
        The controller to run.
    n_rollouts : int
        Number of rollouts, >= 1.
    initial_state : array_like, shape (2D,) or (n_rollouts, 2D), optional
        Default: samples of the desired distribution at ``t[0]``.
    rng : numpy.random.Generator, int or None
        Source of the initial states and the noise.

    Returns
    -------
    Rollouts
        States ``(n_rollouts, n_steps, 2D)`` and applied controls.

    Raises
    ------
    TypeError
        If ``controller`` is not a FeedbackController.
    ValueError
        A bad ``n_rollouts`` or ``initial_state``, or a loop that diverges.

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
    fac = controller._noise_factor()
    k_mat, k_ff = controller.K, controller.k
    delay = controller.sensor_delay
    policy: Policy
    if not delay:
        policy = LinearPolicy(k_mat[:-1], k_ff[:-1])  # the loop runs it fused
    else:
        # The controller acts on its prediction from the reading of y_{t-delay} and its
        # commands since (ControllerRunner's rule, batched over rollouts).
        ad, bd = discrete_matrices(d, dt)
        late: list[FloatArray] = []  # the last delay + 1 states, oldest first
        cmds: list[FloatArray] = []  # the last `delay` commands, oldest first
        pred = [np.array(y0)]  # before the first reading: from the initial state

        def delayed(i: int, y: FloatArray) -> FloatArray:
            late.append(np.array(y))
            del late[: -(delay + 1)]
            if i >= delay:
                yhat = late[0]
                for u_old in cmds:
                    yhat = yhat @ ad.T + u_old @ bd.T
            else:
                yhat = pred[0]
            u: FloatArray = yhat @ k_mat[i].T + k_ff[i]
            cmds.append(u)
            del cmds[:-delay]
            pred[0] = yhat @ ad.T + u @ bd.T
            return u

        policy = delayed

    run = simulate_policy(policy, y0, n - 1, dt, noise_factor=fac, rng=gen, keep_controls=False)
    if not np.all(np.isfinite(run.states[:, -1])):  # non-finite values propagate to the end
        raise ValueError(_DIVERGES.format(what="the states"))
    return Rollouts(_ro(controller.t), run.states, run.applied)


def _gram_factor(cols: FloatArray) -> FloatArray:
    """A square ``Z`` with ``Z Z^T = cols cols^T`` (from the QR factor of ``cols^T``)."""
    r: FloatArray = np.asarray(np.linalg.qr(cols.T, mode="r"), dtype=np.float64)
    return r.T


@dataclass(frozen=True)
class ClosedLoopMoments:
    """Exact moments of the closed loop.

    Parameters
    ----------
    t : numpy.ndarray, shape (n_steps,)
        Times in seconds.
    mean : numpy.ndarray, shape (n_steps, 2D)
        State mean.
    cov : numpy.ndarray, shape (n_steps, 2D, 2D)
        State covariance (PSD, no negative variance).
    """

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

    ``mu' = (Ad + Bd K) mu + Bd k``, ``S' = (Ad + Bd K) S (Ad + Bd K)^T + Bd (Sigma_u / dt) Bd^T``,
    in square-root form (every covariance is a Gram matrix, so no variance is negative). With a
    sensor delay the controller's prediction and its error (the noise of the last steps) are
    propagated separately. Comparing this with the desired distribution measures a design's
    bias free of sampling noise.

    Parameters
    ----------
    controller : FeedbackController
        The controller.
    initial_mean : array_like, shape (2D,), optional
        Default: the controller's ``initial_mean``.
    initial_cov : array_like, shape (2D, 2D), optional
        Default: the controller's ``initial_cov``.

    Returns
    -------
    ClosedLoopMoments
        Mean ``(n_steps, 2D)`` and covariance ``(n_steps, 2D, 2D)``.

    Raises
    ------
    TypeError
        If ``controller`` is not a FeedbackController.
    ValueError
        Bad initial moments, or a loop that diverges.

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
    nfac = bd[None] @ psd_factor(controller.control_noise / dt, rank_tol=0.0)  # (n, 2D, D)
    delay = controller.sensor_delay
    late = [np.linalg.matrix_power(ad, i) for i in range(delay + 1)]
    mean = np.empty((n, s))
    cov = np.empty((n, s, s))
    zp = sqrt_factor(c0[None])[0]  # factor of Cov(y_hat_t), the state the controller sees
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
