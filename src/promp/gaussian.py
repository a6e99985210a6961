"""Closed-form Gaussian algebra, as pure array functions.

Nothing here knows about basis functions, phases or primitives: every operation of the library
(conditioning on via-points, products of primitives, blending, marginals, sampling,
log-densities) reduces to one of these functions. All covariance results are symmetrised and
computed in forms that keep them positive semi-definite (square-root updates, eigenvalue-clipped
factors).

Means may carry leading batch dimensions ``(..., n)`` where stated; covariances are shared
across the batch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._lazy import lazy_module
from ._linalg import (
    clip_psd,
    eigvalsh_small,
    inverse_cholesky_lower,
    project_psd,
    psd_factor,
    symmetrize,
)

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]

# ufunc reductions, called directly on the small arrays of a via-point solve
_sum, _max, _min = np.add.reduce, np.maximum.reduce, np.minimum.reduce
_any, _all = np.logical_or.reduce, np.logical_and.reduce
_NO_NULL = [np.zeros((m, 0)) for m in range(16)]  # shared, never written (empty)


class Gaussian(NamedTuple):
    """A (possibly batched) Gaussian: ``mean (..., n)``, ``cov (n, n)``."""

    mean: FloatArray
    cov: FloatArray


class ConditioningError(ValueError):
    """Exact observations that contradict each other or the prior's support."""


def _robust_pinv_solve(
    s: FloatArray,
    rhs: FloatArray,
    rcond: float,
    ref: FloatArray | None = None,
    noise: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
    """Solve ``S X = rhs`` for symmetric PSD ``S = A + noise``; return ``X``, a basis of the
    directions where exact observations can contradict (null(S) outside the noise), ``U``
    with ``U^T U = rhs^T X`` (a square root, so the posterior ``Sigma - U^T U`` is accurate to
    round-off of ``Sigma``: ``|U|^2 <= |Sigma|``, however large the gain), and whether ``S`` is
    ill-conditioned against the prior's scale (``S / sqrt(ref_i ref_j)`` has an eigenvalue
    < 1e-6, or ``S`` is singular): the round-off of ``Sigma`` is then amplified in the result.

    Rows with ``S_ii <= rcond * ref_i`` (default ``ref``: the largest ``S_ii``;
    :func:`condition` passes the prior's scale per row) observe a quantity of (numerically) zero
    variance: their rows of ``X`` are zero. The others are solved on the Jacobi-scaled
    ``D^-1 S D^-1`` (``D = sqrt(diag S)``; one loose observation, a huge noise variance, must not
    make the exact ones look singular): by Cholesky, or where that is singular (redundant exact
    observations, or noise tiny against the prior) by an eigendecomposition whose dropped
    directions are left to the noise, which is the limit of ``S^-1`` as the noise shrinks.
    """
    m = s.shape[0]
    diag = s.diagonal()
    if ref is None:
        ref = np.full(m, float(_max(np.abs(diag))) if m else 0.0)
    live = diag > rcond * np.maximum(ref, 1e-300)
    if m and _all(live):  # the usual case: all rows observe something, S positive definite
        fast = _cholesky_solve(s, rhs, diag, ref, rcond)
        if fast is not None:
            return fast
    noise = np.zeros((m, m)) if noise is None else noise
    idx = np.flatnonzero(live)
    d = np.sqrt(diag[idx])
    ss = s[np.ix_(idx, idx)] / np.outer(d, d)
    rs = rhs[idx] / d[:, None]
    x = np.zeros(rhs.shape)
    v0 = np.zeros((idx.size, 0))
    root = np.zeros((0, rhs.shape[1]))
    try:
        c = sla.cho_factor(ss, lower=True, check_finite=False)
        # Cholesky can succeed on numerically singular matrices; check the pivots.
        solved = idx.size == 0 or np.abs(np.diag(c[0])).min() ** 2 > rcond
    except (np.linalg.LinAlgError, ValueError):
        solved = False
    ill = not solved
    if solved and idx.size:
        x[idx] = sla.cho_solve(c, rs, check_finite=False) / d[:, None]
        root = sla.solve_triangular(c[0], rs, lower=True, check_finite=False)
        with np.errstate(over="ignore", divide="ignore"):  # a loose row's huge ratio is fine
            rel = diag[idx] / ref[idx]
        # lambda_min(S / sqrt(ref_i ref_j)) >= lambda_min(ss) min_i rel_i (m x m: cheap)
        ill = bool(np.linalg.eigvalsh(ss)[0] * rel.min() < 1e-6)
    elif not solved:
        w, v = np.linalg.eigh(ss)
        keep = w > rcond
        v1, v0 = v[:, keep], v[:, ~keep]
        # Block inverse of S in the basis [V1, V0] as the noise R' in V0 shrinks: the range
        # part (W1 + R11 - R10 R00^+ R01)^-1, and the noise's share -R00^+ R01 of it in V0.
        rn = noise[np.ix_(idx, idx)] / np.outer(d, d)
        r01 = v0.T @ rn @ v1
        e, u = np.linalg.eigh(v0.T @ rn @ v0)  # noise in V0; round-off of it is no noise
        big = e > 1e-12 * float(np.max(np.diag(rn), initial=0.0))
        share = (u * np.where(big, 1.0 / np.where(big, e, 1.0), 0.0)) @ u.T @ r01
        lk = np.linalg.cholesky(symmetrize(np.diag(w[keep]) + v1.T @ rn @ v1 - r01.T @ share))
        root = sla.solve_triangular(lk, v1.T @ rs, lower=True, check_finite=False)
        z = sla.solve_triangular(lk.T, root, lower=False, check_finite=False)
        x[idx] = (v1 @ z - v0 @ (share @ z)) / d[:, None]
    null = np.zeros((m, v0.shape[1]))
    null[idx] = v0 / d[:, None]  # S (D^-1 n) = D (D^-1 S D^-1) n = 0
    null = np.concatenate([null, np.eye(m)[:, ~live]], axis=1)
    null = null / np.maximum(np.linalg.norm(null, axis=0), 1e-300)
    noisy = np.diag(noise) > 0
    if np.any(noisy) and null.shape[1]:  # noise explains any innovation it takes part in
        _, sv, vt = np.linalg.svd(null[noisy])
        null = null @ vt[int(np.sum(sv > 1e-6)) :].T
    return x, null, root, ill


def _cholesky_solve(
    s: FloatArray, rhs: FloatArray, diag: FloatArray, ref: FloatArray, rcond: float
) -> tuple[FloatArray, FloatArray, FloatArray, bool] | None:
    """:func:`_robust_pinv_solve` where every row is live and the Jacobi-scaled ``S`` is
    positive definite with ``lambda_min > rcond``; None otherwise (the caller takes the robust
    path).

    With ``L^-1`` of the scaled ``S`` (:func:`~promp._linalg.inverse_cholesky_lower`) both
    solves are matrix products, and ``1 / |L^-1|_F^2`` is a lower bound on its smallest
    eigenvalue (within a factor ``m``): it decides the fall-back, and screens ``ill`` (the
    eigenvalue itself is computed only when the screen fires). For the few rows of a via-point
    these calls are most of the solve's cost.
    """
    d = np.sqrt(diag)
    ss = s / (d[:, None] * d)
    li = inverse_cholesky_lower(ss)
    if li is None:
        return None
    fro2 = float(_sum(li * li, None))  # |L^-1|_F^2 >= 1 / lambda_min
    if not fro2 * rcond < 1.0:  # (also catches inf and NaN)
        return None
    li /= d  # L^-1 D^-1: U = L^-1 D^-1 rhs, X = D^-1 L^-T U
    root = li @ rhs
    x = li.T @ root
    # lambda_min(S / sqrt(ref_i ref_j)) >= lambda_min(ss) min_i diag_i / ref_i; ref_i / diag_i
    # cannot overflow (a live row has diag_i > rcond ref_i) and is inf for a broken row
    ratio = float(_max(ref / diag))
    ill = fro2 * ratio > 1e6  # a screen (|L^-1|_F^2 <= m / lambda_min); exact only if it fires
    if ill and math.isfinite(ratio):
        ill = bool(eigvalsh_small(ss)[0] < 1e-6 * ratio)
    return x, _NO_NULL[s.shape[0]] if s.shape[0] < 16 else np.zeros((s.shape[0], 0)), root, ill


def condition(
    mean: FloatArray,
    cov: FloatArray,
    h: FloatArray,
    y: FloatArray,
    noise_cov: FloatArray,
    *,
    rcond: float = 1e-12,
    cov_ht: FloatArray | None = None,
) -> Gaussian:
    """Posterior of ``x ~ N(mean, cov)`` after observing ``y = H x + e``, ``e ~ N(0, noise_cov)``.

    Parameters
    ----------
    mean : (..., n) prior mean; leading dimensions are a batch sharing one covariance.
    cov : (n, n) prior covariance (PSD, may be singular).
    h : (m, n) observation matrix.
    y : (..., m) observations, broadcastable against ``mean``'s batch.
    noise_cov : (m, m) observation noise covariance (PSD; zero rows mean exact observations).
    rcond : relative cut-off below which the innovation covariance is treated as singular.
    cov_ht : (n, m) ``cov @ h.T`` if the caller has it already (it is not computed again).

    Returns
    -------
    Gaussian
        Posterior mean ``(..., n)`` and covariance ``(n, n)`` (square-root form, symmetrised).

    Raises
    ------
    ConditioningError
        When exact observations are inconsistent: the innovation has a component in a direction
        where neither the prior nor the noise has variance (e.g. two different exact values for
        the same quantity, or an exact value where the prior variance is zero).

    References
    ----------
    Seed paper, eq. (8)-(11).

    Examples
    --------
    >>> import numpy as np
    >>> g = condition(np.zeros(2), np.eye(2), np.array([[1.0, 0.0]]), np.array([2.0]),
    ...               np.zeros((1, 1)))
    >>> g.mean.round(12), g.cov.round(12)
    (array([2., 0.]), array([[0., 0.],
           [0., 1.]]))
    """
    post, _, _ = condition_with_innovation(mean, cov, h, y, noise_cov, rcond=rcond, cov_ht=cov_ht)
    return post


class UpdateParts(NamedTuple):
    """The part of a linear-Gaussian update that does not depend on the prior mean or the
    observed value (:func:`update_parts`): reusable for every target observed through the same
    rows and noise of the same prior covariance."""

    gain: FloatArray
    """``(n, m)``: ``Sigma H^T S^+``."""
    null: FloatArray
    """``(m, k)``: directions of the innovation that nothing can explain (exact observations)."""
    cov: FloatArray
    """``(n, n)``: the posterior covariance."""
    var: FloatArray
    """``(m,)``: ``diag(S)``, the prediction's variance per row (prior plus noise)."""


def condition_with_innovation(
    mean: FloatArray,
    cov: FloatArray,
    h: FloatArray,
    y: FloatArray,
    noise_cov: FloatArray,
    *,
    rcond: float = 1e-12,
    cov_ht: FloatArray | None = None,
) -> tuple[Gaussian, FloatArray, FloatArray]:
    """:func:`condition`, also returning the innovation ``y - H mean (..., m)`` and its
    variance ``diag(H cov H^T + noise_cov) (m,)`` (for plausibility checks, at no extra cost).
    """
    parts = update_parts(cov, h, noise_cov, rcond=rcond, cov_ht=cov_ht)
    new_mean, innov = apply_update(parts, mean, h, y)
    return Gaussian(new_mean, parts.cov), innov, parts.var


def update_parts(
    cov: FloatArray,
    h: FloatArray,
    noise_cov: FloatArray,
    *,
    rcond: float = 1e-12,
    cov_ht: FloatArray | None = None,
) -> UpdateParts:
    """Gain, null directions, posterior covariance and prediction variances of observing
    ``y = H x + e``, ``e ~ N(0, noise_cov)``, for ``x ~ N(., cov)`` (see :func:`condition`)."""
    ph = cov @ h.T if cov_ht is None else cov_ht  # (n, m)
    hp = h @ ph
    s = hp + noise_cov
    s += s.T  # (ufuncs buffer overlapping operands: the same as s + s.T)
    s *= 0.5
    # An observation's variance is round-off when it is tiny against |h_i|^2 max(diag Sigma),
    # the prior's scale, not against other observations' noise (a loose via-point must not
    # make an exact one look singular); or when it breaks Cauchy-Schwarz, |Sigma h|^2 <=
    # lambda_max h Sigma h^T, as only the round-off left by earlier exact via-points does.
    # (Array methods and ufuncs only: this runs on every via-point, often with a few rows.)
    # (ufunc reductions called directly: the array methods add a Python layer per call)
    # (A negative round-off h Sigma h^T counts as broken too: then |Sigma h|^2 > 0 unless
    # Sigma h = 0, and then h Sigma h^T is exactly 0.)
    top = float(_max(np.abs(cov.diagonal()))) if cov.shape[0] else 0.0
    ref = _sum(h * h, 1) * top
    broken = _sum(ph * ph, 0) > (4.0 * cov.shape[0] * top) * hp.diagonal()
    if _any(broken):
        ref = np.where(broken, np.inf, ref)
    gain_t, null, root, ill = _robust_pinv_solve(s, ph.T, rcond, ref, noise_cov)  # S^+ H Sigma
    # Sigma - Sigma H^T S^-1 H Sigma as Sigma - U^T U (U = L^-1 H Sigma, L L^T = S, Jacobi-
    # scaled): the subtracted part is exactly symmetric PSD and bounded by Sigma, so the result
    # is PSD to round-off of Sigma even when the gain is huge (an expanded Joseph form is not).
    new_cov = root.T @ root
    np.subtract(cov, new_cov, out=new_cov)
    new_cov += new_cov.T  # (ufuncs buffer overlapping operands: the same as C + C^T)
    new_cov *= 0.5
    if ill:  # observations of what earlier exact ones (all but) pinned down: few digits survive,
        # so project onto the PSD cone (O(n^3), only then)
        new_cov = project_psd(new_cov)
    return UpdateParts(gain_t.T, null, new_cov, s.diagonal())


def apply_update(
    parts: UpdateParts, mean: FloatArray, h: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Posterior mean ``(..., n)`` and innovation ``y - H mean (..., m)`` of an update.

    Raises
    ------
    ConditioningError
        The innovation has a component in one of ``parts.null``'s directions (see
        :func:`condition`).
    """
    innov = y - mean @ h.T  # (..., m)
    null = parts.null
    if null.shape[1]:
        off = innov @ null  # components nothing can explain
        tol = 1e-7 * (1.0 + _max(np.abs(y), None) + _max(np.abs(mean @ h.T), None))
        if _max(np.abs(off), None) > tol:
            raise ConditioningError(
                "exact observations are inconsistent: they contradict each other or ask for a "
                "value where the distribution has zero variance; give them a std > 0"
            )
    new_mean = innov @ parts.gain.T  # in place below: a second (n_batch, n) temporary costs
    new_mean += mean  # more than the product (its page faults) for many targets
    return new_mean, innov


def precision_and_shift(
    mean: FloatArray, cov: FloatArray, name: str
) -> tuple[FloatArray, FloatArray]:
    """Information form ``(Lambda, Lambda mu)`` of a full-rank Gaussian, by Cholesky."""
    try:
        c = sla.cho_factor(cov, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"`{name}` has a singular covariance, so its information form does not exist; fit it "
            "with the EM learner (its prior keeps the covariance full rank) or add variance"
        ) from None
    n = cov.shape[-1]
    lam = sla.cho_solve(c, np.eye(n), check_finite=False)
    return symmetrize(lam), sla.cho_solve(c, mean.T, check_finite=False).T


_NOT_PD = (
    "the product's precision (the sum of the factors' inverse covariances) is not positive "
    "definite: a factor's covariance is numerically singular; add variance to it (fit with the "
    "EM learner, or condition with a std > 0)"
)


def product(means: list[FloatArray], covs: list[FloatArray], exponents: FloatArray) -> Gaussian:
    """Normalised product ``prod_i N(x | mu_i, Sigma_i)^{alpha_i}`` (covariance form).

    Each factor with ``alpha_i > 0`` needs a full-rank covariance; factors with ``alpha_i = 0``
    are ignored. Means may be batched ``(..., n)``.

    The factors ``N(mu_i, Sigma_i / alpha_i)`` are folded in pairwise without any inverse of a
    covariance: with ``S = A + B = L L^T``, ``U = L^-1 A`` and ``V = L^-1 B``, the product of
    ``N(a, A)`` and ``N(b, B)`` is ``N(V^T L^-1 a + U^T L^-1 b, U^T V)``. Only ``S`` is factored,
    and it is at least as well conditioned as the better factor, so a factor that is (nearly)
    exact in some directions (conditioned on via-points with a tiny std) keeps those values to
    round-off of the prior's scale; the information form loses them to ``cond(Sigma_i) eps``.

    Parameters
    ----------
    means : list of ndarray
        ``(..., n)`` mean of each factor.
    covs : list of ndarray
        ``(n, n)`` covariance of each factor.
    exponents : ndarray
        ``(n_factors,)`` exponents ``alpha_i >= 0``, not all zero.

    Returns
    -------
    Gaussian
        The normalised product.

    Raises
    ------
    ValueError
        An active factor's covariance is singular (its Cholesky factorisation fails).

    References
    ----------
    Seed paper, eq. (12) (weights) and (14)-(15) (per-step blending).

    Examples
    --------
    >>> import numpy as np
    >>> g = product([np.zeros(1), np.ones(1)], [np.eye(1), np.eye(1)], np.ones(2))
    >>> g.mean, g.cov
    (array([0.5]), array([[0.5]]))
    """
    mean: FloatArray | None = None
    cov = np.zeros((0, 0))
    for i, (m, c, a) in enumerate(zip(means, covs, exponents, strict=True)):
        if a == 0:
            continue
        try:
            sla.cho_factor(c, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            raise ValueError(
                f"`primitives[{i}]` has a singular covariance, so its information form does not "
                "exist; fit it with the EM learner (its prior keeps the covariance full rank) or "
                "add variance"
            ) from None
        ci = c / a
        if mean is None:
            mean, cov = np.asarray(m, dtype=np.float64), ci
            continue
        try:
            lf = np.linalg.cholesky(symmetrize(cov + ci))
        except np.linalg.LinAlgError:
            raise ValueError(_NOT_PD) from None
        u = sla.solve_triangular(lf, cov, lower=True, check_finite=False)
        v = sla.solve_triangular(lf, ci, lower=True, check_finite=False)
        n = lf.shape[0]
        shape = np.broadcast_shapes(mean.shape, np.shape(m))
        wa = sla.solve_triangular(lf, mean.reshape(-1, n).T, lower=True, check_finite=False)
        wb = sla.solve_triangular(lf, np.reshape(m, (-1, n)).T, lower=True, check_finite=False)
        mean = (v.T @ wa + u.T @ wb).T.reshape(shape)  # (batch, n) -> (..., n)
        cov = clip_psd(u.T @ v)
    if mean is None:
        raise ValueError("`exponents` must not all be zero")
    return Gaussian(np.ascontiguousarray(mean), cov)


def batched_product(
    means: FloatArray, covs: FloatArray, exponents: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-step products of ``p`` Gaussians, vectorised over steps.

    Parameters
    ----------
    means : (p, n_steps, n)
    covs : (p, n_steps, n, n), full rank wherever the exponent is positive.
    exponents : (n_steps, p), >= 0 and not all zero at any step.

    Returns
    -------
    mean (n_steps, n), cov (n_steps, n, n), and the factors' precisions (p, n_steps, n, n)
    (zero where the exponent is zero), reused by derivative computations.
    """
    p, n_steps, n = means.shape
    eye = np.broadcast_to(np.eye(n), (n_steps, n, n))
    prec = np.zeros_like(covs)
    for i in range(p):  # p primitives (a handful); steps are vectorised
        active = exponents[:, i] > 0
        if not np.any(active):
            continue
        ci = np.where(active[:, None, None], covs[i], eye)
        try:
            li = np.linalg.cholesky(ci)
        except np.linalg.LinAlgError:
            raise ValueError(
                f"primitive {i} has a singular state covariance at a step where it is active; "
                "blending needs full-rank covariances (fit with the EM learner, or add noise)"
            ) from None
        inv_l = np.linalg.solve(li, eye)
        pi = np.swapaxes(inv_l, -1, -2) @ inv_l
        prec[i] = np.where(active[:, None, None], symmetrize(pi), 0.0)
    lam = np.einsum("tp,ptij->tij", exponents, prec)
    eta = np.einsum("tp,ptij,ptj->ti", exponents, prec, means)
    try:
        lc = np.linalg.cholesky(symmetrize(lam))
    except np.linalg.LinAlgError:
        raise ValueError(_NOT_PD) from None
    inv_lc = np.linalg.solve(lc, eye)
    cov = symmetrize(np.swapaxes(inv_lc, -1, -2) @ inv_lc)
    mean = np.einsum("tij,tj->ti", cov, eta)
    return mean, cov, prec


def sample(
    mean: FloatArray,
    cov: FloatArray,
    n_samples: int,
    rng: np.random.Generator,
    *,
    factor: FloatArray | None = None,
) -> FloatArray:
    """Draw ``(n_samples, n)`` (or ``(n_samples, ..., n)`` for a batched mean) samples.

    The factor is eigenvalue-clipped (:func:`psd_factor`), so singular covariances are fine;
    pass ``factor`` (any ``F`` with ``F F^T = cov``) when it is known already.
    """
    f = psd_factor(cov) if factor is None else factor
    z = rng.standard_normal((n_samples,) + mean.shape[:-1] + (f.shape[1],))
    return mean + z @ f.T


def logpdf_lowrank(
    quad_noise: float, logdet_noise: float, core: FloatArray, b: FloatArray, m: int
) -> float:
    """``log N(r | 0, N + U U^T)`` from its Woodbury pieces, so structure can be kept outside.

    Parameters
    ----------
    quad_noise : float
        ``r^T N^-1 r``.
    logdet_noise : float
        ``log det N``.
    core : ndarray
        ``(k, k)``: ``I + U^T N^-1 U`` (symmetric positive definite).
    b : ndarray
        ``(k,)``: ``U^T N^-1 r``.
    m : int
        Dimension of ``r``.

    Returns
    -------
    float
        The log-density.

    Raises
    ------
    ValueError
        ``core`` is not positive definite (it cannot be, for a positive noise).
    """
    try:
        c = sla.cho_factor(symmetrize(core), lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        raise ValueError("the Woodbury core I + U^T N^-1 U is not positive definite") from None
    quad = float(quad_noise - b @ sla.cho_solve(c, b, check_finite=False))
    logdet = float(logdet_noise + 2.0 * np.sum(np.log(np.diag(c[0]))))
    return -0.5 * (quad + logdet + m * np.log(2.0 * np.pi))


def logpdf_woodbury(
    residual: FloatArray,
    noise_var: FloatArray,
    u: FloatArray,
) -> float:
    """``log N(r | 0, diag(noise_var) + U U^T)`` via the Woodbury identity.

    Parameters
    ----------
    residual : (m,) observed minus mean.
    noise_var : (m,) positive noise variances.
    u : (m, r) low-rank factor.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.stats import multivariate_normal
    >>> r = np.array([0.3, -0.2]); u = np.array([[1.0], [0.5]]); nv = np.array([0.1, 0.2])
    >>> bool(np.isclose(logpdf_woodbury(r, nv, u),
    ...      multivariate_normal(np.zeros(2), np.diag(nv) + u @ u.T).logpdf(r)))
    True
    """
    inv_n = 1.0 / noise_var
    ut = u.T * inv_n  # (r, m)
    return logpdf_lowrank(
        float(residual @ (inv_n * residual)),
        float(np.sum(np.log(noise_var))),
        np.eye(u.shape[1]) + ut @ u,
        ut @ residual,
        residual.shape[0],
    )


def logpdf(x: FloatArray, mean: FloatArray, cov: FloatArray) -> FloatArray:
    """Log-density of ``x (..., n)`` under a full-rank ``N(mean, cov)`` (Cholesky)."""
    try:
        c = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise ValueError("`cov` must be positive definite for a log-density") from None
    r = np.asarray(x - mean)
    z = sla.solve_triangular(c, r.reshape(-1, r.shape[-1]).T, lower=True).T
    n = cov.shape[-1]
    out = -0.5 * (np.sum(z * z, axis=-1) + 2 * np.sum(np.log(np.diag(c))) + n * np.log(2 * np.pi))
    return out.reshape(r.shape[:-1])
