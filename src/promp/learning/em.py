"""EM for the MAP weight distribution and observation noise: E-step, M-step, objective.

:func:`fit_em` alternates :func:`e_step` (the posterior of each demo's weights under the
current parameters, and the marginal log-likelihood), :func:`objective` (log-likelihood plus
log-prior, which EM never decreases) and :func:`m_step` (the MAP parameters given the
posteriors), under the priors of :class:`promp.EMPrior` (Gomez-Gonzalez et al. 2016;
Paraschos et al. 2018). It stays well-posed with fewer demonstrations than weights, a single
one included.

The E-step of a demo on a grid of ``n`` steps runs in one of two equivalent forms:

* weight space: the posterior precision ``Lambda = Sigma^-1 + I_D (x) P^T P / sigma^2``
  ``(n_weights, n_weights)``, factorised once per phase grid;
* observation space (Woodbury): the marginal covariance ``S = Psi Sigma Psi^T + R``
  ``(n * n_dofs, n * n_dofs)`` of the demo, when it is smaller than ``n_weights``
  (a demo of fewer observations than weights, e.g. ``n_basis`` 500 on 200 steps).

Parameters are held relative to the statistics' ``offset`` (see
:mod:`promp.learning.statistics`), so no residual cancels against a large offset.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._lazy import lazy_module
from .._linalg import inverse_cholesky_lower, mirror_upper, symmetrize_inplace
from ..gaussian import symmetrize
from .prior import EMPrior, ResolvedPrior, resolve_prior
from .reduction import row_space
from .statistics import DemoStatistics, flat, residual_ss
from .two_stage import FitResult, two_stage_centred

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]

FLOP_RATE = 5e9
"""Floating-point operations per second assumed by :func:`em_seconds_estimate` (one core)."""

EXPECTED_ITERATIONS = 50
"""Iterations assumed by :func:`em_seconds_estimate` (fewer when ``max_iter`` is smaller)."""

_LOG_2PI = float(np.log(2 * np.pi))


class ConvergenceWarning(UserWarning):
    """EM stopped at ``max_iter`` before the objective converged."""


@dataclass(frozen=True)
class EMParams:
    """The parameters EM iterates on.

    Parameters
    ----------
    mean : ndarray, shape (n_weights,)
        Weight mean, relative to ``stats.offset``.
    cov : ndarray, shape (n_weights, n_weights)
        Weight covariance.
    noise_var : ndarray, shape (n_dofs,)
        Observation noise variance per DoF.
    """

    mean: FloatArray
    cov: FloatArray
    noise_var: FloatArray


@dataclass(frozen=True)
class EStep:
    """The posteriors of the demos' weights under given parameters.

    Parameters
    ----------
    means : ndarray, shape (n_demos, n_weights)
        Posterior mean of each demo's weights (relative to ``stats.offset``).
    cov_sum : ndarray, shape (n_weights, n_weights)
        Sum over demos of the posterior covariances.
    trace_gv : ndarray, shape (n_dofs,)
        ``sum_i tr(P_i^T P_i V_i,dd)``: the expected squared residual beyond the posterior mean.
    log_likelihood : float
        Marginal log-likelihood of all demos under the parameters.
    """

    means: FloatArray
    cov_sum: FloatArray
    trace_gv: FloatArray
    log_likelihood: float


class CovFactor:
    """The Cholesky factor of the weight covariance, its log-determinant and inverses.

    Parameters
    ----------
    cov : ndarray, shape (n_weights, n_weights)
        Symmetric positive definite.

    Raises
    ------
    ValueError
        ``cov`` is not positive definite (say which prior to strengthen).
    """

    def __init__(self, cov: FloatArray) -> None:
        # LAPACK directly on a copy's transpose (Fortran order, the symmetric matrix itself):
        # no layout copies in and out, and trtri/potri take the factor as it lies
        chol, info = sla.lapack.dpotrf(
            np.array(cov, dtype=float).T, lower=1, clean=1, overwrite_a=1
        )
        if info != 0:
            raise ValueError(
                "EM: the weight covariance became singular; increase `prior_strength` or "
                "`prior_scale`"
            )
        self.chol: FloatArray = chol
        self.logdet = float(2 * np.sum(np.log(np.diag(self.chol))))
        self._inv_chol: FloatArray | None = None
        self._inv: FloatArray | None = None

    @property
    def inv_chol(self) -> FloatArray:
        """``L^-1`` (lower triangular), computed once."""
        if self._inv_chol is None:
            inv, info = sla.lapack.dtrtri(self.chol, lower=1)  # a third of a solve's flops
            if info != 0:
                raise ValueError("EM: the weight covariance became singular")
            self._inv_chol = inv  # lower triangular: the zeros above are the factor's
        return self._inv_chol

    @property
    def inv(self) -> FloatArray:
        """``Sigma^-1 = L^-T L^-1``, computed once."""
        if self._inv is None:
            self._inv = chol_inverse(self.chol)
        return self._inv

    def has_inverse(self) -> bool:
        """Whether ``inv`` has been computed already.

        Returns
        -------
        bool
            True once ``inv`` was read.
        """
        return self._inv is not None


def chol_inverse(chol: FloatArray) -> FloatArray:
    """``(L L^T)^-1`` from the lower Cholesky factor ``L`` (LAPACK potri), symmetric.

    Parameters
    ----------
    chol : ndarray, shape (n, n)
        Lower-triangular factor with zeros above the diagonal.

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric inverse.

    Raises
    ------
    ValueError
        A singular factor.
    """
    inv, info = sla.lapack.dpotri(chol, lower=1)
    if info != 0:
        raise ValueError("EM: a covariance became singular")
    # potri fills the lower triangle; above it are the factor's zeros
    full = inv + inv.T
    full[np.diag_indices_from(full)] *= 0.5
    return full


SYRK_STACK = 1 << 22
"""Entries (32 MB) of the stacked rows the observation-space E-step sums in one ``dsyrk``."""


def uses_observation_space(n_steps: int, n_dofs: int, n_basis: int) -> bool:
    """Whether a demo of ``n_steps`` takes the observation-space E-step (fewer observations).

    Parameters
    ----------
    n_steps, n_dofs, n_basis : int
        The demo's time steps, the DoFs and the basis functions per DoF.

    Returns
    -------
    bool
        ``n_steps * n_dofs < n_dofs * n_basis``.
    """
    return n_steps * n_dofs < n_dofs * n_basis


def e_step(
    stats: DemoStatistics,
    params: EMParams,
    *,
    factor: CovFactor | None = None,
    space: str = "auto",
) -> EStep:
    """Posterior of each demo's weights and the marginal log-likelihood (seed eq. 3's model).

    Parameters
    ----------
    stats : DemoStatistics
        The demonstrations.
    params : EMParams
        Current parameters.
    factor : CovFactor, optional
        ``CovFactor(params.cov)`` if already computed.
    space : {"auto", "weights", "observations"}
        Where to solve: "auto" takes observation space for the grids with fewer observations
        than weights (:func:`uses_observation_space`), weight space for the others.

    Returns
    -------
    EStep
        Posterior means, summed posterior covariances, expected residual traces and the
        log-likelihood.

    Raises
    ------
    ValueError
        A bad ``space``, or a posterior that is not positive definite.
    """
    if space not in ("auto", "weights", "observations"):
        raise ValueError(f"`space` must be 'auto', 'weights' or 'observations', got {space!r}")
    factor = CovFactor(params.cov) if factor is None else factor
    d, k = stats.n_dofs, stats.n_basis
    obs, wts = [], []
    for g, idx in enumerate(stats.members):
        if idx.size == 0:
            continue
        n_g = stats.grids[g].shape[0]
        if space == "observations" or (space == "auto" and uses_observation_space(n_g, d, k)):
            obs.append(g)
        else:
            wts.append(g)
    nw = stats.n_weights
    means = np.empty((stats.n_demos, nw))
    ll = np.zeros(stats.n_demos)
    cov_sum = np.zeros((nw, nw))
    trace = np.zeros(d)
    if wts:
        _weight_space(stats, params, factor, wts, means, ll, cov_sum, trace)
    if obs:
        _observation_space(stats, params, obs, means, ll, cov_sum, trace)
    return EStep(means, cov_sum, trace, float(ll.sum()))


def _weight_space(
    stats: DemoStatistics,
    params: EMParams,
    factor: CovFactor,
    groups: Sequence[int],
    means: FloatArray,
    ll: FloatArray,
    cov_sum: FloatArray,
    trace: FloatArray,
) -> None:
    """The E-step in weight space for ``groups``, written into the output arrays."""
    d, k, nw = stats.n_dofs, stats.n_basis, stats.n_weights
    mu, noise = params.mean, params.noise_var
    sig_inv = factor.inv
    eye = np.eye(nw)
    dd = np.arange(d)
    gs_all = np.asarray(groups, dtype=np.intp)
    idx_all = np.concatenate([stats.members[g] for g in gs_all])
    counts = np.array([stats.members[g].size for g in gs_all], dtype=float)
    b = stats.proj[idx_all]  # (n, K, D)
    rhs = (sig_inv @ mu)[None, :] + flat(b / noise)
    gram_demo = stats.gram[stats.group[idx_all]]
    u = flat((b - np.einsum("nkl,dl->nkd", gram_demo, mu.reshape(d, k))) / noise)
    m = np.empty((idx_all.size, nw))
    uvu = np.empty(idx_all.size)
    logdet_lam = np.empty(gs_all.size)
    pos = np.concatenate([[0], np.cumsum(counts).astype(np.intp)])
    # Posterior covariances V_g = Lambda_g^-1 exist per phase grid; process them in chunks
    # so memory stays O(chunk * n_weights^2) however many distinct grids there are.
    chunk = max(1, int(2**22 // (nw * nw)))  # <= 32 MB per (chunk, nw, nw) buffer
    for start in range(0, gs_all.size, chunk):
        stop = min(gs_all.size, start + chunk)
        gram = stats.gram[gs_all[start:stop]]
        lam = np.broadcast_to(sig_inv, (stop - start, nw, nw)).copy()
        l5 = lam.reshape(stop - start, d, k, d, k)
        l5[:, dd, :, dd, :] += gram[None] / noise[:, None, None, None]
        try:
            lc = np.linalg.cholesky(symmetrize(lam))
        except np.linalg.LinAlgError:
            raise ValueError(
                "EM: posterior precision not positive definite; increase "
                "`noise_floor` or `prior_strength`"
            ) from None
        if nw > 64:  # LAPACK's inverse from the factor: a fifth of a solve and a product
            v = np.stack([chol_inverse(f) for f in lc])
        else:  # small: one batched call beats a Python loop over the grids
            lc_inv = np.linalg.solve(lc, np.broadcast_to(eye, lc.shape))
            v = np.swapaxes(lc_inv, -1, -2) @ lc_inv  # (chunk, nw, nw)
        logdet_lam[start:stop] = 2 * np.sum(np.log(np.diagonal(lc, axis1=1, axis2=2)), axis=1)
        cov_sum += np.einsum("g,gij->ij", counts[start:stop], v)
        v5 = v.reshape(stop - start, d, k, d, k)[:, dd, :, dd, :]  # (D, chunk, K, K)
        trace += np.einsum("dgkl,gkl->dg", v5, gram) @ counts[start:stop]
        for j in range(stop - start):  # demos sharing a grid: one product
            sl = slice(pos[start + j], pos[start + j + 1])
            m[sl] = rhs[sl] @ v[j]
            # (u V) . u with one GEMM; a three-operand einsum is an unblocked triple loop
            uvu[sl] = np.einsum("ni,ni->n", u[sl] @ v[j], u[sl])
    means[idx_all] = m
    # marginal log-likelihood at the current parameters (matrix determinant lemma)
    r_ss = residual_ss(stats, np.broadcast_to(mu, (stats.n_demos, nw)))[idx_all]  # (n, D)
    n_i = stats.n_obs[idx_all]
    quad = (r_ss / noise).sum(axis=1) - uvu
    logdet = n_i * np.sum(np.log(noise)) + factor.logdet + np.repeat(logdet_lam, counts.astype(int))
    ll[idx_all] = -0.5 * (quad + logdet + n_i * d * _LOG_2PI)


def _observation_space(
    stats: DemoStatistics,
    params: EMParams,
    groups: Sequence[int],
    means: FloatArray,
    ll: FloatArray,
    cov_sum: FloatArray,
    trace: FloatArray,
) -> None:
    """The E-step through each demo's marginal ``S = Psi Sigma Psi^T + R`` (Woodbury).

    ``m_i = mu + A^T S^-1 r_i`` and ``V = Sigma - A^T S^-1 A`` with ``A = Psi Sigma``; the
    posterior covariances are only ever needed summed, as ``n Sigma - sum_g c_g W_g^T W_g``
    with ``W_g = chol(S_g)^-1 A_g``.
    """
    d, k, nw = stats.n_dofs, stats.n_basis, stats.n_weights
    mu, sigma, noise = params.mean, params.cov, params.noise_var
    mu_b = mu.reshape(d, k)
    sig3 = sigma.reshape(d, k, nw)
    wtw = np.zeros((nw, nw))
    gram_sum = np.zeros((k, k))
    tr_sub = np.zeros(d)
    count = 0
    # Rows sqrt(c_g) W_g of several grids are stacked and enter one rank-k update: a few
    # large dsyrk calls instead of one per grid (demos of their own lengths are one grid each).
    rows = sum(stats.grids[g].shape[0] * d for g in groups)
    stack = np.empty((min(rows, max(1, SYRK_STACK // nw)), nw))
    fill = 0
    for g in groups:
        p, idx = stats.grids[g], stats.members[g]
        n, c = p.shape[0], idx.size
        m = n * d
        a = p @ sig3  # (D, n, nw): the rows of Psi Sigma, DoF-major
        s = (a.reshape(d, n, d, k) @ p.T).reshape(m, m)
        s[np.diag_indices(m)] += np.repeat(noise, n)
        # L^-1 and products, not triangular solves: OpenBLAS's trsm with these thin shapes
        # runs several times below its product rate (see _linalg.inverse_cholesky_lower)
        li = inverse_cholesky_lower(s)  # reads the lower triangle
        if li is None:
            raise ValueError(
                "EM: a demonstration's marginal covariance is not positive definite; increase "
                "`noise_floor` or `prior_strength`"
            )
        a2 = a.reshape(m, nw)
        r = np.swapaxes(stats.centred[g] - (p @ mu_b.T)[None], 1, 2).reshape(c, m)  # (c, m)
        z = li @ r.T  # (m, c)
        logdet = -2 * np.sum(np.log(np.diag(li)))
        ll[idx] = -0.5 * (np.einsum("mc,mc->c", z, z) + logdet + m * _LOG_2PI)
        means[idx] = mu[None] + (li.T @ z).T @ a2
        if fill + m > stack.shape[0]:
            wtw = sla.blas.dsyrk(
                1.0, stack[:fill], beta=1.0, c=wtw, trans=1, lower=0, overwrite_c=1
            )
            fill = 0
        w = stack[fill : fill + m] if m <= stack.shape[0] else np.empty((m, nw))
        np.matmul(li, a2, out=w)  # (m, nw)
        wp = w.reshape(m, d, k) @ p.T  # (m, D, n): W_d P^T per DoF
        tr_sub += c * np.einsum("mdt,mdt->d", wp, wp)
        if c != 1:
            w *= np.sqrt(c)
        if m <= stack.shape[0]:
            fill += m
        else:  # a grid larger than the stack: its own update
            wtw = sla.blas.dsyrk(1.0, w, beta=1.0, c=wtw, trans=1, lower=0, overwrite_c=1)
        gram_sum += c * stats.gram[g]
        count += c
    if fill:
        wtw = sla.blas.dsyrk(1.0, stack[:fill], beta=1.0, c=wtw, trans=1, lower=0, overwrite_c=1)
    mirror_upper(wtw)  # dsyrk fills the upper triangle
    wtw -= count * sigma
    cov_sum -= wtw  # += count Sigma - W^T W
    dd = np.arange(d)
    sig_dd = sigma.reshape(d, k, d, k)[dd, :, dd, :]  # (D, K, K)
    trace += np.einsum("dkl,kl->d", sig_dd, gram_sum) - tr_sub


def m_step(stats: DemoStatistics, estep: EStep, prior: ResolvedPrior) -> EMParams:
    """The MAP parameters given the demos' posteriors.

    Parameters
    ----------
    stats : DemoStatistics
        The demonstrations.
    estep : EStep
        Their posteriors under the previous parameters.
    prior : ResolvedPrior
        The prior, from :func:`promp.learning.prior.resolve_prior`.

    Returns
    -------
    EMParams
        The updated mean, covariance (symmetric) and noise variances.
    """
    n = stats.n_demos
    m = estep.means
    mu = (prior.kappa0 * prior.mu0 + m.sum(axis=0)) / (prior.kappa0 + n)
    dev = m - mu
    scatter = dev.T @ dev
    scatter += estep.cov_sum
    if prior.kappa0 > 0:
        dm = mu - prior.mu0
        scatter += prior.kappa0 * np.outer(dm, dm)
    if prior.s0 is None:
        scatter[np.diag_indices_from(scatter)] += prior.nu0 * prior.s0_diag  # type: ignore[operator]
    else:
        scatter += prior.nu0 * prior.s0
    scatter /= prior.nu0 + n
    sigma = symmetrize_inplace(scatter)  # no full-size temporaries (n_weights^2 can be large)
    # expected residuals E||y_id - P_i w_id||^2 = residual at m_i + tr(G_i V_dd)
    exp_ss = residual_ss(stats, m).sum(axis=0)
    noise = (prior.beta0 + 0.5 * (np.maximum(exp_ss, 0.0) + estep.trace_gv)) / (
        prior.alpha0 + 0.5 * stats.n_obs.sum() + 1
    )
    return EMParams(mu, sigma, noise)


def log_prior(params: EMParams, prior: ResolvedPrior, factor: CovFactor | None = None) -> float:
    """Log-density of the priors at ``params``, up to constants.

    Parameters
    ----------
    params : EMParams
        The parameters.
    prior : ResolvedPrior
        The prior.
    factor : CovFactor, optional
        ``CovFactor(params.cov)`` if already computed.

    Returns
    -------
    float
        ``-nu0/2 (log|Sigma| + tr(S0 Sigma^-1)) - kappa0/2 |mu - mu0|^2_Sigma^-1`` plus the
        inverse-gamma terms of the noise variances.
    """
    factor = CovFactor(params.cov) if factor is None else factor
    if prior.s0 is None and not factor.has_inverse():
        li = factor.inv_chol  # diag(Sigma^-1) from L^-1: a third of the inverse's cost
        tr = float(np.einsum("ij,ij->j", li, li) @ prior.s0_diag)  # type: ignore[operator]
    elif prior.s0 is None:
        tr = float(np.diag(factor.inv) @ prior.s0_diag)  # type: ignore[operator]
    else:
        tr = float(np.sum(factor.inv * prior.s0))
    lp = -0.5 * prior.nu0 * (factor.logdet + tr)
    if prior.kappa0 > 0:
        z = sla.solve_triangular(factor.chol, params.mean - prior.mu0, lower=True)
        lp += -0.5 * prior.kappa0 * float(z @ z)
    noise = params.noise_var
    return lp + float(np.sum(-(prior.alpha0 + 1) * np.log(noise) - prior.beta0 / noise))


def objective(
    estep: EStep, params: EMParams, prior: ResolvedPrior, factor: CovFactor | None = None
) -> float:
    """The log-posterior EM increases: the E-step's log-likelihood plus :func:`log_prior`.

    Parameters
    ----------
    estep : EStep
        The E-step at ``params``.
    params : EMParams
        The parameters.
    prior : ResolvedPrior
        The prior.
    factor : CovFactor, optional
        ``CovFactor(params.cov)`` if already computed.

    Returns
    -------
    float
        Log-likelihood plus log-prior (up to constants).
    """
    return estep.log_likelihood + log_prior(params, prior, factor)


def fit_em(
    stats: DemoStatistics,
    *,
    prior: EMPrior | None = None,
    max_iter: int = 300,
    tol: float = 1e-7,
    ridge: float = 1e-8,
    callback: Callable[[int, float], None] | None = None,
    row_space_reduction: bool = True,
) -> FitResult:
    """EM for the MAP weight distribution and noise under conjugate priors.

    Parameters
    ----------
    stats : DemoStatistics
        From :func:`promp.learning.demo_statistics`.
    prior : EMPrior, optional
        The priors (default ``EMPrior()``).
    max_iter : int, default 300
        Most iterations.
    tol : float, default 1e-7
        Stop when the relative change of the log-posterior is at most ``tol``.
    ridge : float, default 1e-8
        Relative ridge of the two-stage estimate EM starts from.
    callback : callable, optional
        Called as ``callback(iteration, log_posterior)`` after each E-step (progress).
    row_space_reduction : bool, default True
        Run EM on the row space of the basis matrices when it is smaller than ``n_basis``
        and the reduction is exact (:mod:`promp.learning.reduction`); False runs it on all
        weights (the same result up to round-off, for comparison).

    Returns
    -------
    FitResult
        The parameters at which the last E-step ran, with the histories.

    Raises
    ------
    TypeError
        ``prior`` not an EMPrior.
    ValueError
        A prior of the wrong size, or a covariance that became singular.

    Warns
    -----
    ConvergenceWarning
        ``max_iter`` reached before the tolerance.
    """
    if prior is None:
        prior = EMPrior()
    elif not isinstance(prior, EMPrior):
        raise TypeError(f"`prior` must be a promp.EMPrior, got {type(prior).__name__}")
    red = row_space(stats, prior) if row_space_reduction else None
    work = stats if red is None else red.stats
    rp = resolve_prior(prior, work)
    n = stats.n_demos
    # the same ridge (lambda) on the reduced basis: tr(P^T P) is unchanged, K is not
    mu, cov, noise = two_stage_centred(
        work, ridge if red is None else ridge * red.rank / stats.n_basis
    )
    s0 = rp.s0_dense()
    sigma = symmetrize((rp.nu0 * s0 + max(n - 1, 0) * cov) / (rp.nu0 + max(n - 1, 0)))
    params = EMParams(mu, sigma, np.maximum(noise, rp.beta0 / (rp.alpha0 + 1)))
    gamma = 0.0 if red is None else red.gamma0(rp, n)
    ll_hist: list[float] = []
    lp_hist: list[float] = []
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        factor = CovFactor(params.cov)
        e = e_step(work, params, factor=factor)
        lp = objective(e, params, rp, factor)
        if red is not None:
            lp += red.log_prior(gamma, rp)
        ll_hist.append(e.log_likelihood)
        lp_hist.append(lp)
        if callback is not None:
            callback(it, lp)
        if it > 1 and abs(lp - lp_hist[-2]) <= tol * (abs(lp) + 1.0):
            converged = True
            break
        params = m_step(work, e, rp)
        if red is not None:
            gamma = red.next_gamma(gamma, rp, n)
    if not converged:
        # with max_iter=1 there is no change to report yet
        change = (
            abs(lp_hist[-1] - lp_hist[-2]) / (abs(lp_hist[-1]) + 1)
            if len(lp_hist) > 1
            else float("inf")
        )
        warnings.warn(
            f"EM did not converge in {max_iter} iterations (last relative change "
            f"{change:.2g} > tol={tol:g}); increase `max_iter`",
            ConvergenceWarning,
            stacklevel=3,
        )
    mean, cov = params.mean, params.cov
    if red is not None:
        mean, cov = red.expand(mean, cov, gamma, rp)
    return FitResult(
        mean + stats.offset,
        cov,
        params.noise_var,
        "em",
        it,
        converged,
        np.array(ll_hist),
        np.array(lp_hist),
    )


def em_iteration_flops(n_steps: Sequence[int], n_dofs: int, n_basis: int) -> float:
    """Floating-point operations of one EM iteration, estimated from the problem size.

    Demos of equal length are taken to share a phase grid (as with a common ``dt``), and the
    default prior's row-space reduction (:mod:`promp.learning.reduction`) to apply.

    Parameters
    ----------
    n_steps : sequence of int
        Time steps of each demonstration.
    n_dofs, n_basis : int
        DoFs and basis functions per DoF.

    Returns
    -------
    float
        The estimate (dense-algebra operation counts, leading terms).
    """
    steps, counts = np.unique(np.asarray(n_steps, dtype=float), return_counts=True)
    n_basis = min(n_basis, int(steps.sum()))  # the row-space reduction (default prior)
    nw = float(n_dofs * n_basis)
    flops = 2.0 * nw**3  # Cholesky and inverse of Sigma, the M-step
    for n, c in zip(steps, counts, strict=True):
        m = n * n_dofs
        if uses_observation_space(int(n), n_dofs, n_basis):
            flops += 2 * m * n_basis * nw + 2 * m * m * n_basis + m**3 / 3
            flops += m * m * nw + m * nw * nw + 2 * m * nw * n
            flops += c * (2 * m * m + 2 * m * nw)
        else:
            flops += 5 * nw**3 + c * 4 * nw * nw
    flops += len(n_steps) * (2 * nw * nw + 2 * n_dofs * n_basis**2)
    return float(flops)


def em_seconds_estimate(
    n_steps: Sequence[int], n_dofs: int, n_basis: int, max_iter: int = 300
) -> float:
    """Expected run time of :func:`fit_em` in seconds, from the problem size alone.

    ``em_iteration_flops * min(max_iter, EXPECTED_ITERATIONS) / FLOP_RATE``: a rough figure
    (within a few times of the measured one on one core), for deciding whether to show
    progress.

    Parameters
    ----------
    n_steps : sequence of int
        Time steps of each demonstration.
    n_dofs, n_basis : int
        DoFs and basis functions per DoF.
    max_iter : int, default 300
        The iteration limit.

    Returns
    -------
    float
        Seconds.

    Examples
    --------
    >>> from promp.learning import em_seconds_estimate
    >>> em_seconds_estimate([200] * 8, 3, 500) > 1.0, em_seconds_estimate([100] * 5, 2, 10) < 0.1
    (True, True)
    """
    iters = min(int(max_iter), EXPECTED_ITERATIONS)
    return em_iteration_flops(n_steps, n_dofs, n_basis) * iters / FLOP_RATE
