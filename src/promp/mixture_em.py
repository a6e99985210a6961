"""EM for mixtures of ProMP weight distributions, with or without a task context.

Arrays in, arrays out (it imports no ProMP): :class:`promp.ProMPMixture` and
:class:`promp.ContextualProMP` call down into it and wrap the results.

Model: demonstration ``i`` belongs to component ``j`` with probability ``pi_j``; given ``j``,
its weights are ``w_i ~ N(B_j^T x_i, Sigma_j)`` and its samples ``y_i = P_i w_i + e``,
``e ~ N(0, sigma_jd^2)``. Without a context ``x_i = [1]`` (``B_j`` is the component's mean);
a contextual ProMP uses ``x_i = [c_i, 1]`` with a Gaussian ``c_i ~ N(mu_cj, Sigma_ccj)`` per
component, which together is a joint Gaussian (mixture) over context and weights.
:func:`mixture_em` is the exact EM of that model with the weights latent: its E-step is the
per-demonstration weight posterior and marginal likelihood of :func:`promp.learning.fit_em`
for every component, its M-step responsibility-weighted means, covariances and noises. Every
component keeps the MAP prior that one :meth:`promp.ProMP.fit` on all the demonstrations uses
(``S0`` from the whole data's spread), so a component with few demonstrations still
generalises; with one component the EM is exactly that fit.

Seeding is k-means++ (Arthur and Vassilvitskii 2007) on the demonstrations' ridge weights (for
a contextual model: on the standardised contexts and weights together), followed by a few
Lloyd iterations, all drawn from ``rng``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._lazy import lazy_module
from .basis import Basis, check_basis
from .conditioning import flush_tiny
from .fitting import prepare_demos
from .learning.em import chol_inverse
from .learning.statistics import DemoStatistics, demo_statistics
from .learning.statistics import data_scale as _scale
from .learning.statistics import flat as _flat
from .learning.statistics import residual_ss as _residual_ss
from .learning.two_stage import centred_ridge_weights as _ridge_weights
from .phase_estimation import logsumexp

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]

COLLAPSE = 1e-6
"""A component whose summed responsibility falls below this many demonstrations collapsed."""


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Prepared:
    """Demonstrations mapped onto the phase as :meth:`ProMP.fit` does (linear, own span)."""

    stats: DemoStatistics
    durations: FloatArray
    ys: list[FloatArray]
    zs: list[FloatArray]


def prepare(
    demos: Sequence[ArrayLike], basis: Basis, times: Sequence[ArrayLike] | None, dt: float | None
) -> Prepared:
    """Validate demonstrations and their times; sufficient statistics on shared phase grids.

    The same preparation as :meth:`ProMP.fit` (:func:`promp.fitting.prepare_demos`).
    """
    basis = check_basis(basis)
    prep = prepare_demos(demos, basis, times=times, dt=dt)
    grids = [flush_tiny(basis(z)) for z in prep.grid_phases]
    ys = list(prep.positions)
    zs = [prep.grid_phases[g] for g in prep.group]
    assert prep.durations is not None  # times or dt: every demo has a duration
    return Prepared(demo_statistics(grids, prep.group, ys), prep.durations, ys, zs)


# --------------------------------------------------------------------------- EM
class ComponentCollapseError(ValueError):
    """A mixture component lost all its demonstrations during EM (an empty cluster)."""


@dataclass(frozen=True)
class MixtureFit:
    """Parameters found by :func:`mixture_em` (``J`` components, ``X`` regressors)."""

    weights: FloatArray  # (J,)
    coef: FloatArray  # (J, X, nw): weight mean B_j^T x
    cov: FloatArray  # (J, nw, nw): Sigma_j (conditional on the context if any)
    noise_var: FloatArray  # (J, D)
    ctx_mean: FloatArray  # (J, n_context)
    ctx_cov: FloatArray  # (J, n_context, n_context)
    responsibilities: FloatArray  # (N, J)
    log_likelihood: FloatArray  # (n_iter,)
    log_posterior: FloatArray  # (n_iter,) the objective: log-likelihood plus log-prior
    n_iter: int
    converged: bool


def kmeanspp(
    x: FloatArray, n: int, rng: np.random.Generator, n_lloyd: int = 10
) -> NDArray[np.intp]:
    """Hard k-means++ labels ``(N,)`` of the rows of ``x``: seeding, then Lloyd iterations."""
    first = int(rng.integers(x.shape[0]))
    centers = [x[first]]
    d2 = np.sum((x - centers[0]) ** 2, axis=1)
    for j in range(1, n):
        total = float(d2.sum())
        if not total > 1e-20 * (float(np.sum(x * x)) + 1e-300):  # round-off of duplicates
            raise ComponentCollapseError(
                f"`n_components`={n}: only {j} distinct demonstrations to seed components from"
            )
        pick = int(rng.choice(x.shape[0], p=d2 / total))
        centers.append(x[pick])
        d2 = np.minimum(d2, np.sum((x - x[pick]) ** 2, axis=1))
    c = np.stack(centers)
    labels = np.zeros(x.shape[0], dtype=np.intp)
    for _ in range(n_lloyd):
        dist = np.sum(x * x, 1)[:, None] - 2 * x @ c.T + np.sum(c * c, 1)[None, :]
        labels = np.argmin(dist, axis=1)
        for j in range(n):  # components (a handful)
            if np.any(labels == j):
                c[j] = x[labels == j].mean(axis=0)
    return labels


def mixture_em(
    stats: DemoStatistics,
    n_components: int,
    *,
    contexts: FloatArray | None = None,
    rng: np.random.Generator,
    max_iter: int = 300,
    tol: float = 1e-7,
    prior_strength: float = 1.0,
    prior_scale: float = 0.1,
    noise_prior_strength: float = 1.0,
    noise_floor: float = 1e-3,
    ridge: float = 1e-8,
) -> MixtureFit:
    """EM for a (contextual) mixture of weight distributions with latent weights (see module).

    Raises
    ------
    ValueError
        A component collapses (its summed responsibility drops below :data:`COLLAPSE`
        demonstrations), or a covariance becomes singular.
    """
    k, d, n = stats.n_basis, stats.n_dofs, stats.n_demos
    nw, nj = k * d, n_components
    scale = _scale(stats)
    s0: FloatArray = np.kron(np.diag((prior_scale * scale) ** 2), np.eye(k)).astype(float)
    nu0, alpha0 = float(prior_strength), float(noise_prior_strength)
    beta0 = alpha0 * (noise_floor * scale) ** 2
    nc = 0 if contexts is None else contexts.shape[1]
    x = np.ones((n, 1)) if contexts is None else np.concatenate([contexts, np.ones((n, 1))], 1)
    if contexts is not None:
        c_var = contexts.var(axis=0)
        c_var = np.where(c_var > 0, c_var, np.maximum(np.abs(contexts).max(0), 1.0) ** 2)
        s0c = np.diag((prior_scale**2) * c_var)
        reg = np.diag(np.concatenate([1e-6 * c_var, [0.0]]))
    w_ridge = _ridge_weights(stats, ridge)  # (N, nw)
    # ---- seeding: k-means++ on the weights (mixtures), with the contexts (contextual models)
    labels: NDArray[np.intp]
    if nj == 1:
        labels = np.zeros(n, dtype=np.intp)
    else:
        if contexts is None:
            feats = w_ridge / np.repeat(scale, k)[None, :]
        else:
            # the joint [context, weights], each standardised (the weights carry how the
            # movement changes with the context)
            wz = (w_ridge - w_ridge.mean(0)) / np.maximum(w_ridge.std(0), 1e-300)
            feats = np.concatenate([(contexts - contexts.mean(0)) / np.sqrt(c_var), wz], axis=1)
        labels = kmeanspp(feats, nj, rng)
    resp = np.zeros((n, nj))
    resp[np.arange(n), labels] = 1.0
    noise0 = np.maximum(
        np.maximum(_residual_ss(stats, w_ridge), 0.0).sum(0) / stats.n_obs.sum(),
        (1e-9 * scale) ** 2,
    )
    noise = np.broadcast_to(np.maximum(noise0, beta0 / (alpha0 + 1)), (nj, d)).copy()
    m_all = np.broadcast_to(w_ridge, (nj, n, nw))
    coef, cov, ctx_mean, ctx_cov, weights = _m_step(
        resp,
        m_all,
        np.zeros((nj, nw, nw)),
        x,
        nc,
        s0,
        nu0,
        contexts,
        s0c if contexts is not None else None,
        reg if contexts is not None else None,
    )
    groups = stats.gram.shape[0]
    members = [np.flatnonzero(stats.group == g) for g in range(groups)]
    dd = np.arange(d)
    hist: list[float] = []
    lp_hist: list[float] = []
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        ll = np.empty((n, nj))
        m = np.empty((nj, n, nw))
        vs: list[list[FloatArray]] = []
        lprior = 0.0  # the log-prior of fit_em per component (up to constants)
        for j in range(nj):  # components (a handful); demos sharing a grid are one product
            try:
                cs = np.linalg.cholesky(cov[j])
            except np.linalg.LinAlgError:
                raise ValueError(
                    f"EM: component {j}'s weight covariance became singular; increase "
                    "`prior_strength` or `prior_scale`"
                ) from None
            sig_inv = chol_inverse(cs)  # LAPACK potri: a fifth of a solve against I
            logdet_cs = 2 * float(np.sum(np.log(np.diag(cs))))
            lprior += -0.5 * nu0 * (logdet_cs + float(np.sum(sig_inv * s0)))
            lprior += float(np.sum(-(alpha0 + 1) * np.log(noise[j]) - beta0 / noise[j]))
            m0 = x @ coef[j]  # (N, nw) prior mean of each demo's weights
            gm0 = np.empty((n, d, k))
            for g in range(groups):  # P^T P m0 per grid: one product (each gram symmetric)
                gm0[members[g]] = m0[members[g]].reshape(-1, d, k) @ stats.gram[g]
            u = _flat((stats.proj - np.swapaxes(gm0, 1, 2)) / noise[j])
            uvu = np.empty(n)
            logdet_lam = np.empty(groups)
            vj = []
            for g in range(groups):
                lam = sig_inv.copy()
                l4 = lam.reshape(d, k, d, k)
                l4[dd, :, dd, :] += stats.gram[g][None] / noise[j][:, None, None]
                try:
                    lc: FloatArray = np.linalg.cholesky(gaussian.symmetrize(lam))  # type: ignore[assignment]
                    v = chol_inverse(lc)
                except (np.linalg.LinAlgError, ValueError):
                    raise ValueError(
                        "EM: posterior precision not positive definite; increase `noise_floor` "
                        "or `prior_strength`"
                    ) from None
                vj.append(v)
                logdet_lam[g] = 2 * np.sum(np.log(np.diag(lc)))
                idx = members[g]
                # the posterior mean m0 + V (b - G m0) / sigma^2 = V (Sigma^-1 m0 + b / sigma^2),
                # one product that also gives the quadratic u^T V u of the evidence
                uv = u[idx] @ v
                m[j, idx] = m0[idx] + uv
                uvu[idx] = np.einsum("ni,ni->n", uv, u[idx])
            vs.append(vj)
            r_ss = _residual_ss(stats, m0)
            quad = (r_ss / noise[j]).sum(1) - uvu
            logdet = stats.n_obs * np.sum(np.log(noise[j])) + logdet_cs + logdet_lam[stats.group]
            ll[:, j] = -0.5 * (quad + logdet + stats.n_obs * d * np.log(2 * np.pi))
            if contexts is not None:
                ll[:, j] += gaussian.logpdf(contexts, ctx_mean[j], ctx_cov[j])
                cc = np.linalg.cholesky(ctx_cov[j])
                lprior += (
                    -0.5
                    * nu0
                    * (
                        2 * np.sum(np.log(np.diag(cc)))
                        + float(np.sum(sla.cho_solve((cc, True), s0c).diagonal()))
                    )
                )
        joint = np.log(weights)[None, :] + ll
        norm = logsumexp(joint, axis=1)
        resp = np.exp(joint - norm[:, None])
        total = float(norm.sum())
        hist.append(total)
        lp_hist.append(total + lprior)  # the objective EM increases
        if it > 1 and abs(lp_hist[-1] - lp_hist[-2]) <= tol * (abs(lp_hist[-1]) + 1.0):
            converged = True
            break
        counts = resp.sum(0)
        if np.any(counts < COLLAPSE):
            j = int(np.argmin(counts))
            raise ComponentCollapseError(
                f"mixture component {j} collapsed (no demonstrations left in it); use fewer "
                "`n_components` or another `rng`"
            )
        vsum = np.zeros((nj, nw, nw))
        trw = np.zeros((nj, d))
        for j in range(nj):
            for g in range(groups):
                rg = float(resp[members[g], j].sum())
                vsum[j] += rg * vs[j][g]
                v4 = vs[j][g].reshape(d, k, d, k)[dd, :, dd, :]  # (D, K, K)
                trw[j] += rg * np.einsum("dkl,kl->d", v4, stats.gram[g])
        coef, cov, ctx_mean, ctx_cov, weights = _m_step(
            resp,
            m,
            vsum,
            x,
            nc,
            s0,
            nu0,
            contexts,
            s0c if contexts is not None else None,
            reg if contexts is not None else None,
        )
        for j in range(nj):
            exp_ss = (resp[:, j, None] * _residual_ss(stats, m[j])).sum(0)
            n_tot = float(resp[:, j] @ stats.n_obs)
            noise[j] = (beta0 + 0.5 * (np.maximum(exp_ss, 0.0) + trw[j])) / (
                alpha0 + 0.5 * n_tot + 1
            )
    # the statistics are centred on `stats.offset`: the weights' intercept carries it back
    coef = coef.copy()
    coef[:, -1, :] += stats.offset
    return MixtureFit(
        weights,
        coef,
        cov,
        noise,
        ctx_mean,
        ctx_cov,
        resp,
        np.array(hist),
        np.array(lp_hist),
        it,
        converged,
    )


def mixture_em_restarts(
    stats: DemoStatistics, n_components: int, n_init: int, rng: np.random.Generator, **kw: Any
) -> MixtureFit:
    """The best (highest final log-posterior, EM's objective) of ``n_init`` runs of
    :func:`mixture_em`.

    Runs whose seeding or EM collapses a component are skipped; if all do, the last error
    is raised.
    """
    best: MixtureFit | None = None
    err: ComponentCollapseError | None = None
    for _ in range(n_init):
        try:
            res = mixture_em(stats, n_components, rng=rng, **kw)
        except ComponentCollapseError as exc:
            err = exc
            continue
        if best is None or res.log_posterior[-1] > best.log_posterior[-1]:
            best = res
        if n_components == 1:  # deterministic: one run is all runs
            break
    if best is None:
        assert err is not None
        raise err
    return best


def _m_step(
    resp: FloatArray,
    m: FloatArray,
    vsum: FloatArray,
    x: FloatArray,
    nc: int,
    s0: FloatArray,
    nu0: float,
    contexts: FloatArray | None,
    s0c: FloatArray | None,
    reg: FloatArray | None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    nj, n, nw = m.shape
    counts = resp.sum(0)
    coef = np.empty((nj, x.shape[1], nw))
    cov = np.empty((nj, nw, nw))
    ctx_mean = np.zeros((nj, nc))
    ctx_cov = np.zeros((nj, nc, nc))
    for j in range(nj):  # components (a handful)
        r = resp[:, j]
        if counts[j] < COLLAPSE:
            raise ComponentCollapseError(
                f"mixture component {j} is empty (no demonstrations assigned); use fewer "
                "`n_components` or another `rng`"
            )
        xr = x * r[:, None]
        lhs = xr.T @ x
        if reg is not None:
            lhs = lhs + counts[j] * reg
        coef[j] = sla.solve(lhs, xr.T @ m[j], assume_a="pos")
        dev = m[j] - x @ coef[j]
        scatter = (dev * r[:, None]).T @ dev + vsum[j]
        cov[j] = gaussian.symmetrize((nu0 * s0 + scatter) / (nu0 + counts[j]))
        if contexts is not None and s0c is not None:
            ctx_mean[j] = r @ contexts / counts[j]
            dc = contexts - ctx_mean[j]
            ctx_cov[j] = gaussian.symmetrize(
                (nu0 * s0c + (dc * r[:, None]).T @ dc) / (nu0 + counts[j])
            )
    return coef, cov, ctx_mean, ctx_cov, counts / counts.sum()
