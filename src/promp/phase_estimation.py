"""Partial observations: phase (duration) estimation, conditioning on an observed prefix,
recognition and held-out scoring (Maeda et al. 2017; Amor et al. 2014).

Arrays in, arrays out: nothing here knows the :class:`promp.ProMP` class. Its methods
(``estimate_phase``, ``condition_on_observation``, ``demo_log_likelihood``) hand over their
parts (basis, phase, weight moments, noise) and wrap the results into new values, so data
flows one way (this module imports no primitive).

Model. A primitive with phase ``z(t)`` and nominal duration ``T0``, executed over ``T``
seconds, has phase ``z_T(t) = z(t T0 / T)``. Observing DoFs ``S`` at times ``t_1..t_n`` with
noise ``sigma_d``, the samples are jointly Gaussian given ``T``:

    y = Phi_T w_S + e,   w_S ~ N(mu_S, Sigma_SS),   e ~ N(0, diag(sigma_d^2)),

so ``log p(y | T)`` is exact, evaluated with the Woodbury identity in weight space
(``(n_selected * n_basis)`` systems, never the ``(n_obs * n_selected)^2`` covariance), once per
candidate ``T`` in one batched factorisation. The duration prior is log-normal (the
demonstrations' durations, see :func:`duration_prior`), discretised on a log-spaced grid of
candidates; the posterior over the grid and the evidence ``log sum_T p(T) p(y | T)`` follow.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._lazy import lazy_module
from ._validation import check_array, check_int, check_times
from ._validation import frozen_copy as _ro
from .fitting import duration_distribution
from .learning.em import chol_inverse

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]

DEFAULT_CANDIDATES = 50
"""Candidate durations of :meth:`promp.ProMP.estimate_phase` by default."""
PRIOR_SPAN = 3.5
"""The candidate grid spans the prior's log-mean +- this many log-stds."""
MIN_LOG_STD = 0.1
"""Floor of the duration prior's log-std: equal-length demonstrations still allow +-10 %."""
FALLBACK_LOG_STD = 0.25
"""Log-std of the duration prior of a primitive without recorded demonstration durations."""

__all__ = [
    "PhaseEstimate",
    "PhaseSupportError",
    "duration_prior",
    "recognize",
]


class PhaseSupportError(ValueError):
    """No candidate duration can cover the observation (it lasts longer than all of them)."""


@dataclass(frozen=True)
class PhaseEstimate:
    """Result of :meth:`promp.ProMP.estimate_phase`.

    Parameters
    ----------
    duration : float
        MAP total duration of the movement, seconds.
    durations : ndarray, shape (n_candidates,)
        The candidate durations, increasing.
    posterior : ndarray, shape (n_candidates,)
        Their posterior probabilities (sum to 1; 0 where a candidate is shorter than the
        observation).
    log_evidence : float
        ``log p(observation)`` with the duration marginalised over the discretised prior.
    phase : float
        The phase ``z`` reached at the last observation under the MAP duration.
    log_likelihoods : ndarray, shape (n_candidates,)
        ``log p(observation | duration)`` per candidate (``-inf`` where it cannot cover).
    log_prior : ndarray, shape (n_candidates,)
        The discretised log-prior of the candidates (``logsumexp`` is 0).
    """

    duration: float
    durations: FloatArray
    posterior: FloatArray
    log_evidence: float
    phase: float
    log_likelihoods: FloatArray
    log_prior: FloatArray


def logsumexp(a: ArrayLike, axis: int | None = None) -> Any:
    """``log sum exp(a)`` (over ``axis``), ``-inf`` for all ``-inf``; a lean scipy equivalent
    (scipy's costs ~1 ms per call in its array-API layer, a recognition makes hundreds)."""
    x = np.asarray(a, dtype=float)
    top = np.max(x, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(x - top), axis=axis, keepdims=True)) + top
    return out.item() if axis is None else np.squeeze(out, axis=axis)


# --------------------------------------------------------------------------- duration prior
def _info_get(info: Any, key: str) -> Any:
    """``info[key]`` of a dict or ``info.key`` of a typed fit record; ``None`` if absent."""
    if info is None:
        return None
    if isinstance(info, dict):
        return info.get(key)
    return getattr(info, key, None)


def duration_prior(fit_info: Any, nominal: float) -> tuple[float, float]:
    """Log-normal prior ``(log_mean, log_std)`` of a primitive's total duration.

    Read from the fit record (``duration_log_mean`` and ``duration_log_std``, else the
    demonstrations' ``durations``) and rescaled by ``nominal / mean(durations)`` (the fit's
    nominal duration is the mean duration, so a retimed primitive's prior moves with it);
    without a record, centred on the nominal duration with log-std :data:`FALLBACK_LOG_STD`.
    The log-std is floored at :data:`MIN_LOG_STD`.

    Parameters
    ----------
    fit_info : dict or object or None
        A primitive's ``fit_info``.
    nominal : float
        The primitive's nominal duration, seconds (the fallback centre).

    Returns
    -------
    tuple of float
        ``(log_mean, log_std)`` of the duration in seconds.

    Examples
    --------
    >>> m, s = duration_prior({"durations": [1.0, 1.0, 1.0]}, 1.0)
    >>> round(float(m), 6), s
    (0.0, 0.1)
    """
    mean, std = _info_get(fit_info, "duration_log_mean"), _info_get(fit_info, "duration_log_std")
    durs = _info_get(fit_info, "durations")
    known = durs is not None and len(durs) > 0 and bool(np.all(np.asarray(durs, dtype=float) > 0))
    if mean is None or std is None:
        if known:
            mean, std = duration_distribution(durs)
        else:
            mean, std = float(np.log(nominal)), FALLBACK_LOG_STD
    if known:  # the fit's nominal duration is the mean duration; a retimed primitive moves it
        mean = float(mean) + float(np.log(nominal / np.mean(np.asarray(durs, dtype=float))))
    return float(mean), max(float(std), MIN_LOG_STD)


def candidate_grid(
    log_mean: ArrayLike, log_std: ArrayLike, n: int = DEFAULT_CANDIDATES
) -> tuple[FloatArray, FloatArray]:
    """Log-spaced candidate durations over the prior's +-:data:`PRIOR_SPAN` std, and their
    discretised log-prior (normalised): ``(n,)`` each, or ``(G, n)`` for ``G`` priors."""
    lm, ls = np.asarray(log_mean, dtype=float), np.asarray(log_std, dtype=float)
    logs = np.linspace(lm - PRIOR_SPAN * ls, lm + PRIOR_SPAN * ls, n, axis=-1)
    lp = -0.5 * ((logs - lm[..., None]) / ls[..., None]) ** 2
    return np.exp(logs), lp - logsumexp(lp, axis=-1)[..., None]


def prior_at(durations: FloatArray, log_mean: float, log_std: float) -> FloatArray:
    """Log-normal log-density of ``log T`` at given candidates, normalised over them."""
    lp = -0.5 * ((np.log(durations) - log_mean) / log_std) ** 2
    return lp - logsumexp(lp)


# --------------------------------------------------------------------------- checks
def check_observation(
    positions: ArrayLike, t: ArrayLike, n_selected: int
) -> tuple[FloatArray, FloatArray]:
    """Observation times (``>= 0``, strictly increasing) and ``(n_obs, n_selected)`` positions."""
    tt = check_times(t, "t")
    if tt[0] < 0:
        raise ValueError(
            f"`t` must be >= 0 (seconds since the movement's onset), got t[0]={float(tt[0])!r}"
        )
    y = check_array(positions, "positions", shape=(tt.shape[0], n_selected))
    return y, tt


def check_durations(durations: ArrayLike) -> FloatArray:
    """Explicit candidate durations: 1-D, > 0, strictly increasing."""
    d = check_times(durations, "durations")
    if d[0] <= 0:
        raise ValueError(f"`durations` must be > 0, got {float(d[0])!r}")
    return d


# --------------------------------------------------------------------------- the algebra
def phases_for(phase: Any, t: FloatArray, durations: FloatArray) -> FloatArray:
    """``z_T(t) = z(t T0 / T)`` for every candidate: ``(n_candidates, n_obs)``."""
    scaled = t[None, :] * (phase.duration / durations)[:, None]
    return np.asarray(phase.z(scaled.ravel()), dtype=float).reshape(scaled.shape)


def basis_batch(basis: Any, z: FloatArray) -> FloatArray:
    """Basis values ``z.shape + (n_basis,)`` at phases ``z`` (any shape), entries below
    ``1e-150`` set to 0 (subnormals make every BLAS product slow; see the basis' ``_values_t``);
    a view of the basis' ``(n_basis, z.size)`` layout."""
    vt = basis._values_t(np.ascontiguousarray(z, dtype=float).ravel())
    return np.moveaxis(vt.reshape((basis.n_basis,) + z.shape), 0, -1)  # type: ignore[no-any-return]


def precision_parts(cov: FloatArray) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
    """Batched ``(ok, Sigma^-1, log|Sigma|)`` of covariances ``(M, m, m)`` by Cholesky.

    ``ok`` is False where a covariance is singular or ill-conditioned (its smallest Cholesky
    pivot squared below ``1e-9`` of its largest variance); those need the factor form.
    """
    n_mod, m = cov.shape[0], cov.shape[-1]
    ok = np.ones(n_mod, dtype=bool)
    chol = np.zeros_like(cov)
    try:
        chol[...] = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:  # rare: find the singular ones
        for i in range(n_mod):
            try:
                chol[i] = np.linalg.cholesky(cov[i])
            except np.linalg.LinAlgError:
                ok[i] = False
                chol[i] = np.eye(m)
    piv = np.diagonal(chol, axis1=1, axis2=2)
    top = np.max(np.diagonal(cov, axis1=1, axis2=2), axis=1)
    ok &= (top > 0) & (np.min(piv, axis=1) ** 2 >= 1e-9 * np.where(top > 0, top, 1.0))
    chol[~ok] = np.eye(m)
    prec = np.stack([chol_inverse(f) for f in chol])  # LAPACK potri, per prior (not candidate)
    return ok, prec, 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)


BLOCK = 1 << 17
"""Entries (1 MB) of the bordered systems built and factorised at once, with their basis
values: the whole block's work stays in a core's cache."""


def _bordered(
    basis: Any,
    z: FloatArray,
    y: FloatArray,
    mean: FloatArray,
    prec: FloatArray,
    logdet: FloatArray,
    cov: FloatArray,
    var: FloatArray,
) -> FloatArray:
    """Log-marginals in precision form for ``G`` priors with ``C`` candidates each (see
    :func:`log_marginals`): phases ``z (G, C, n)``, ``mean (G, s, K)``, ``prec``/``cov (G, m,
    m)``, ``logdet (G,)`` = ``log|Sigma|``, ``var (G, s)``; returns ``(G, C)``.

    Each prior's arrays enter once, broadcast over its candidates (never copied per
    candidate). The work runs in blocks of whole priors, or of one prior's candidates, of at
    most :data:`BLOCK` entries (the same numbers as one batch): each block evaluates its own
    basis values, in the layout ``(K, n)`` per candidate that the products take as it lies,
    and reuses one buffer for its bordered systems, so nothing of the size of the whole batch
    is ever allocated or leaves the cache.
    """
    n_pri, n_cand, n = z.shape
    k = basis.n_basis
    s = y.shape[1]
    m = s * k
    size = (m + 1) ** 2 + k * n  # a candidate's bordered system and basis values
    per = max(1, BLOCK // (size * n_cand))  # priors per block
    step = n_cand if size * n_cand <= BLOCK else max(1, BLOCK // size)  # candidates
    out = np.empty((n_pri, n_cand))
    # Whitened by the noise, W = blockdiag(sigma_d I): M_w = W M W = W Sigma^-1 W + blockdiag(G),
    # so the candidates' Gram matrices enter unscaled, and log|M| = log|M_w| - K sum log var.
    sd = np.sqrt(var)
    w = np.repeat(sd, k, axis=1)  # (G, m)
    prec_w = prec * w[:, :, None] * w[:, None, :]
    logdet_r = (n - k) * np.sum(np.log(var), axis=1) + logdet
    mean_t = np.swapaxes(mean, 1, 2)[:, None]  # (G, 1, K, s)
    buf = np.empty(min(n_pri, per) * min(n_cand, step) * (m + 1) ** 2)
    for a in range(0, n_pri, per):
        for c0 in range(0, n_cand, step):
            sl, cl = slice(a, a + per), slice(c0, c0 + step)
            zb = z[sl, cl]
            g, c = zb.shape[:2]
            vb = var[sl, None, None, :]
            # basis values (K, g c n) -> per candidate P^T (K, n), a strided view
            pt = basis._values_t(zb.ravel()).reshape(k, g, c, n).transpose(1, 2, 0, 3)
            pb = np.swapaxes(pt, 2, 3)  # (g, c, n, K)
            r = y - pb @ mean_t[sl]  # (g, c, n, s)
            gram = pt @ pb  # (g, c, K, K)
            pr = np.swapaxes(pt @ r, 2, 3)  # (g, c, s, K): P^T r per DoF
            rhs = (pr / vb[..., 0, :, None]).reshape(g, c, m)  # b = P^T R^-1 r, DoF by DoF
            quad0 = np.einsum("gcnd,gcnd->gc", r, r / vb)
            # One Cholesky per candidate of the bordered matrix [[M_w, W b], [(W b)^T, beta]]:
            # its last row is (L^-1 W b)^T, so the quadratic b^T M^-1 b needs no triangular
            # solve. beta >= b^T Sigma b >= b^T M^-1 b keeps it positive definite.
            aug = buf[: g * c * (m + 1) ** 2].reshape(g, c, m + 1, m + 1)
            aug[:, :, :m, :m] = prec_w[sl, None]  # whole rows: a strided block copy is slower
            a6 = aug[:, :, :m, :m].reshape(g, c, s, k, s, k)  # a view (axes split)
            for d in range(s):  # the diagonal blocks (s <= n_dofs, a handful), in place
                a6[:, :, d, :, d] += gram
            bound = np.einsum("gcm,gcm->gc", rhs @ cov[sl], rhs)
            aug[:, :, :m, m] = (pr / sd[sl, None, :, None]).reshape(g, c, m)
            aug[:, :, m, :m] = aug[:, :, :m, m]
            aug[:, :, m, m] = bound + 1.0 + 1e-12 * np.abs(bound)
            lt = _cholesky_inplace(aug.reshape(g * c, m + 1, m + 1)).reshape(aug.shape)
            sol = lt[:, :, :m, m]  # L^-1 W b: the last column of L^T
            quad = quad0 - np.einsum("gcm,gcm->gc", sol, sol)
            diag = np.diagonal(lt, axis1=2, axis2=3)[:, :, :m]
            logdet_all = logdet_r[sl, None] + 2.0 * np.sum(np.log(diag), axis=2)
            out[sl, cl] = -0.5 * (quad + logdet_all + n * s * np.log(2.0 * np.pi))
    return out


_NOT_PD = (
    "the observation's marginal covariance is not positive definite; the primitive's "
    "weight covariance or observation noise is degenerate"
)


def _cholesky(a: FloatArray) -> FloatArray:
    try:
        out: FloatArray = np.linalg.cholesky(a).astype(np.float64, copy=False)
        return out
    except np.linalg.LinAlgError:
        raise ValueError(_NOT_PD) from None


def _cholesky_inplace(a: FloatArray) -> FloatArray:
    """Cholesky factors of the C-contiguous symmetric ``a (M, m, m)``, in place: each matrix's
    upper triangle becomes ``L^T`` (``A = L L^T``; the strict lower triangles keep entries).

    numpy's batched Cholesky copies every matrix into a Fortran buffer and back; LAPACK
    handed each C-ordered matrix as its (Fortran-ordered) transpose factorises it where it
    lies (the lower factor of ``A^T = A`` in Fortran order is ``L^T`` in C order), a third
    faster here, and OpenBLAS's lower factorisation is the faster one at these sizes.
    """
    potrf = sla.lapack.dpotrf
    for x in a:  # one LAPACK call per matrix, nothing else: the batch is the work
        _, info = potrf(x.T, lower=1, clean=0, overwrite_a=1)
        if info != 0:
            raise ValueError(_NOT_PD)
    return a


def log_marginals(
    basis: Any,
    z: FloatArray,
    y: FloatArray,
    mean_s: FloatArray,
    cov_ss: FloatArray,
    var_s: FloatArray,
) -> FloatArray:
    """``log N(vec Y | Phi_c mu, Phi_c Sigma Phi_c^T + R)`` for a batch of phase vectors.

    Parameters
    ----------
    basis : GaussianBasis or VonMisesBasis
        The primitive's basis; ``Phi_c`` holds its values at the phases ``z[c]``.
    z : ndarray, shape (n_candidates, n_obs)
        The observation times' phases, one row per candidate.
    y : ndarray, shape (n_obs, n_selected)
        Observed positions.
    mean_s : ndarray, shape (n_selected, n_basis)
        Weight mean of the selected DoFs.
    cov_ss : ndarray, shape (n_selected * n_basis, n_selected * n_basis)
        Their weight covariance (DoF by DoF).
    var_s : ndarray, shape (n_selected,)
        Observation noise variances, > 0.

    Returns
    -------
    ndarray, shape (n_candidates,)
        The log-densities (Woodbury identity, one batched Cholesky over the candidates):
        in precision form ``Sigma^-1 + blockdiag(G / var)`` when ``Sigma_SS`` is well
        conditioned (the EM prior keeps it so), else in the factor form
        ``I + L^T blockdiag(G / var) L`` (singular covariances allowed).
    """
    ok, prec, logdet = precision_parts(cov_ss[None])
    if ok[0]:
        return _bordered(basis, z[None], y, mean_s[None], prec, logdet, cov_ss[None], var_s[None])[
            0
        ]
    p = basis_batch(basis, z)
    c, n, k = p.shape
    s = y.shape[1]
    m = s * k
    r = y[None] - np.einsum("cnk,dk->cnd", p, mean_s, optimize=True)  # (C, n, s)
    gram = np.swapaxes(p, 1, 2) @ p
    b = (np.swapaxes(p, 1, 2) @ r) / var_s
    bvec = np.swapaxes(b, 1, 2).reshape(c, m)
    quad0 = np.einsum("cnd,cnd->c", r, r / var_s)
    fac = gaussian.psd_factor(cov_ss)  # (m, m), zero columns where singular
    f3 = fac.reshape(s, k, m)
    gf = np.einsum("ckl,dlr->cdkr", gram, f3, optimize=True) / var_s[None, :, None, None]
    aug = np.empty((c, m + 1, m + 1))
    aug[:, :m, :m] = gaussian.symmetrize(np.einsum("dkr,cdks->crs", f3, gf, optimize=True))
    aug[:, np.arange(m), np.arange(m)] += 1.0
    rhs = bvec @ fac
    bound = np.einsum("cm,cm->c", rhs, rhs)  # M >= I
    aug[:, :m, m] = rhs
    aug[:, m, :m] = rhs
    aug[:, m, m] = bound + 1.0 + 1e-12 * np.abs(bound)
    lc = _cholesky(aug)
    sol = lc[:, m, :m]
    quad = quad0 - np.einsum("cm,cm->c", sol, sol)
    diag = np.diagonal(lc, axis1=1, axis2=2)[:, :m]
    logdet_all = n * float(np.sum(np.log(var_s))) + 2.0 * np.sum(np.log(diag), axis=1)
    return -0.5 * (quad + logdet_all + n * s * np.log(2.0 * np.pi))


def estimate(
    basis: Any,
    phase: Any,
    weight_mean: FloatArray,
    weight_cov: FloatArray,
    noise: FloatArray,
    idx: NDArray[np.intp],
    y: FloatArray,
    t: FloatArray,
    log_mean: float,
    log_std: float,
    durations: ArrayLike | None = None,
    n_candidates: int = DEFAULT_CANDIDATES,
) -> PhaseEstimate:
    """The duration posterior of one primitive's parts given an observation (see module).

    Raises
    ------
    PhaseSupportError
        When every candidate is shorter than the observation (stroke bases only).
    """
    if durations is None:
        cand, lprior = candidate_grid(
            log_mean, log_std, check_int(n_candidates, "n_candidates", low=1)
        )
    else:
        cand = check_durations(durations)
        lprior = prior_at(cand, log_mean, log_std)
    k = basis.n_basis
    d = weight_mean.shape[-1] // k
    covers = np.ones(cand.shape, dtype=bool)
    if not basis.periodic:
        covers = cand >= t[-1] * (1.0 - 1e-12)
    if not np.any(covers):
        raise PhaseSupportError(
            f"the observation lasts {float(t[-1]):.4g} s, longer than every candidate duration "
            f"(at most {float(cand[-1]):.4g} s); give longer `durations`"
        )
    live = np.flatnonzero(covers)
    z = phases_for(phase, t, cand[live])
    if not basis.periodic:
        z = np.minimum(z, 1.0)
    mean_s = weight_mean.reshape(d, k)[idx]
    cols = (idx[:, None] * k + np.arange(k)[None, :]).ravel()
    cov_ss = weight_cov[np.ix_(cols, cols)]
    ll = np.full(cand.shape, -np.inf)
    ll[live] = log_marginals(basis, z, y, mean_s, cov_ss, noise[idx] ** 2)
    joint = lprior + ll
    evidence = float(logsumexp(joint))
    post = np.exp(joint - evidence)
    best = int(np.argmax(post))
    tmax = float(cand[best])
    zlast = float(phase.z(np.array([t[-1] * phase.duration / tmax]))[0])
    return PhaseEstimate(tmax, _ro(cand), _ro(post), evidence, zlast, _ro(ll), _ro(lprior))


def observation_posterior(
    weight_mean: FloatArray,
    weight_cov: FloatArray,
    factor: FloatArray,
    p: FloatArray,
    y: FloatArray,
    idx: NDArray[np.intp],
    noise: FloatArray | None,
) -> gaussian.Gaussian:
    """Weight posterior after observing ``y (n_obs, n_selected)`` of DoFs ``idx`` jointly.

    ``p (n_obs, n_basis)`` is the basis at the observations' phases; ``factor`` a square root
    of ``weight_cov`` (``L L^T``). With positive noise the posterior is
    ``N(mu + L C^-1 L^T b, L C^-1 L^T)``, ``C = I + L^T H^T R^-1 H L`` (PSD by construction,
    singular priors allowed); with zero or no noise the exact conditioning of
    :func:`promp.gaussian.condition` (which refuses observations the weights cannot explain).
    """
    k = p.shape[1]
    d = weight_mean.shape[-1] // k
    s = idx.size
    if noise is None or np.any(noise[idx] <= 0):
        n = p.shape[0]
        h = np.zeros((n, s, d, k))
        h[:, np.arange(s), idx, :] = p[:, None, :]
        h2 = h.reshape(n * s, d * k)
        var = np.zeros((n, s)) if noise is None else np.broadcast_to(noise[idx] ** 2, (n, s))
        return gaussian.condition(weight_mean, weight_cov, h2, y.ravel(), np.diag(var.ravel()))
    var = noise[idx] ** 2
    rr = factor.shape[1]
    f3 = factor.reshape(d, k, rr)[idx]  # (s, K, r)
    g = p.T @ p
    core = np.eye(rr) + np.einsum("dkr,kl,dls->rs", f3, g, f3 / var[:, None, None], optimize=True)
    resid = y - p @ weight_mean.reshape(d, k)[idx].T  # (n, s)
    rhs = np.einsum("dkr,kd->r", f3, (p.T @ resid) / var)
    try:
        c = np.linalg.cholesky(gaussian.symmetrize(core))
    except np.linalg.LinAlgError:
        raise ValueError("the observation's posterior is degenerate (core not PD)") from None
    u = sla.solve_triangular(c, factor.T, lower=True, check_finite=False)  # (r, nw)
    v = sla.solve_triangular(c, rhs, lower=True, check_finite=False)
    mean = weight_mean + u.T @ v
    cov = gaussian.symmetrize(u.T @ u)
    return gaussian.Gaussian(mean, cov)


# --------------------------------------------------------------------------- recognition
def recognize(
    models: Sequence[Any],
    positions: ArrayLike,
    t: ArrayLike,
    *,
    dofs: Sequence[int | str] | None = None,
    prior: ArrayLike | None = None,
    n_candidates: int = DEFAULT_CANDIDATES,
) -> FloatArray:
    """Posterior probabilities over models of a partially observed movement.

    Action recognition from the first part of a movement, the duration marginalised. Each
    model's evidence is the ``log_evidence`` of its ``estimate_phase``; the posterior is
    ``prior_i exp(evidence_i)``, normalised. A model none of whose candidate durations covers
    the observation gets probability 0.

    Parameters
    ----------
    models : sequence of ProMP or ProMPMixture
        The candidate movements (anything with an ``estimate_phase`` method).
    positions : array_like, shape (n_obs, n_selected)
        Observed positions of the DoFs ``dofs``.
    t : array_like, shape (n_obs,)
        Their times in seconds since the movement's onset (>= 0, increasing).
    dofs : sequence of int or str, optional
        Which DoFs are observed (indices or names); default all.
    prior : array_like, shape (n_models,), optional
        Prior probabilities of the models (>= 0, not all 0); default uniform.
    n_candidates : int
        Candidate durations per model.

    Returns
    -------
    ndarray, shape (n_models,)
        Posterior probabilities, summing to 1.

    Raises
    ------
    ValueError
        No model can cover the observation, an empty model list, or a bad ``prior``.

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 50)
    >>> up = promp.ProMP.fit([np.c_[t * a] for a in (0.9, 1.0, 1.1)], promp.GaussianBasis(5),
    ...                      dt=t[1])
    >>> down = promp.ProMP.fit([np.c_[-t * a] for a in (0.9, 1.0, 1.1)],
    ...                        promp.GaussianBasis(5), dt=t[1])
    >>> post = promp.recognize([up, down], np.c_[t[:15]], t[:15])
    >>> bool(post[0] > 0.99)
    True
    """
    if isinstance(models, (str, bytes)) or not isinstance(models, Sequence) or not models:
        raise ValueError("`models` must be a non-empty sequence of primitives")
    ms = list(models)
    for i, m in enumerate(ms):
        if not hasattr(m, "estimate_phase"):
            raise TypeError(
                f"`models[{i}]` must be a ProMP or ProMPMixture, got {type(m).__name__}"
            )
    if prior is None:
        lp = np.zeros(len(ms))
    else:
        pr = check_array(prior, "prior", shape=(len(ms),))
        if np.any(pr < 0) or not np.any(pr > 0):
            raise ValueError(f"`prior` must be >= 0 and not all 0, got {pr}")
        with np.errstate(divide="ignore"):
            lp = np.log(pr / pr.sum())
    ev = np.full(len(ms), -np.inf)
    n_cand = check_int(n_candidates, "n_candidates", low=1)
    slow = _batched_evidence(ms, lp, positions, t, dofs, n_cand, ev)
    for i in slow:  # mixtures, singular or batched primitives: their own estimate_phase
        try:
            ev[i] = ms[i].estimate_phase(positions, t, dofs=dofs, n_candidates=n_cand).log_evidence
        except PhaseSupportError:
            continue
    if not np.any(np.isfinite(ev)):
        raise ValueError(
            "no model can cover the observation: it lasts longer than every model's candidate "
            "durations"
        )
    joint = lp + ev
    return np.exp(joint - logsumexp(joint))


def _batched_evidence(
    ms: list[Any],
    lp: FloatArray,
    positions: ArrayLike,
    t: ArrayLike,
    dofs: Sequence[int | str] | None,
    n_candidates: int,
    ev: FloatArray,
) -> list[int]:
    """Fill ``ev`` with the log-evidence of every plain primitive, all models sharing a basis
    in one basis evaluation and one batched Cholesky (the same numbers as ``estimate_phase``);
    return the indices left to ``estimate_phase``.

    Every model keeps all its candidates (a stroke's phase clipped at 1), so the batch is a
    regular ``(models, candidates)`` grid; those shorter than the observation get ``-inf``.
    """
    slow: list[int] = []
    checked: dict[int, tuple[FloatArray, FloatArray]] = {}  # one check per observed width
    groups: dict[tuple[Any, int], list[tuple[int, Any, NDArray[np.intp]]]] = {}
    for i, m in enumerate(ms):
        if lp[i] == -np.inf:
            continue
        noise = getattr(m, "observation_noise", None)
        if (
            not hasattr(m, "weight_cov")
            or len(getattr(m, "batch_shape", ())) > 0
            or noise is None
            or np.any(noise <= 0)
        ):
            slow.append(i)
            continue
        idx = m._dof_index(dofs, "dofs")
        if idx.size not in checked:
            checked[idx.size] = check_observation(positions, t, idx.size)
        groups.setdefault((m.basis, idx.size), []).append((i, m, idx))
    for (basis, width), members in groups.items():
        y, tt = checked[width]
        k = basis.n_basis
        phases = [mm._phase() for _, mm, _ in members]
        priors = np.array(
            [
                duration_prior(mm.fit_info, ph.duration)
                for (_, mm, _), ph in zip(members, phases, strict=True)
            ]
        )
        cand, lprior = candidate_grid(priors[:, 0], priors[:, 1], n_candidates)  # (G, C)
        z = np.stack([phases_for(ph, tt, row) for ph, row in zip(phases, cand, strict=True)])
        covers = np.ones(cand.shape, dtype=bool)
        if not basis.periodic:
            covers = cand >= tt[-1] * (1.0 - 1e-12)
            np.minimum(z, 1.0, out=z)
        cols = [(idx[:, None] * k + np.arange(k)[None, :]).ravel() for _, _, idx in members]
        cov = np.stack(
            [mm.weight_cov[np.ix_(c, c)] for (_, mm, _), c in zip(members, cols, strict=True)]
        )
        ok, prec, logdet = precision_parts(cov)
        can = np.any(covers, axis=1)  # a model that cannot cover keeps ev = -inf
        slow += [members[j][0] for j in np.flatnonzero(can & ~ok)]  # singular: factor form
        use = np.flatnonzero(can & ok)
        if use.size == 0:
            continue
        means = np.stack([members[j][1].weight_mean.reshape(-1, k)[members[j][2]] for j in use])
        var = np.stack([members[j][1].observation_noise[members[j][2]] ** 2 for j in use])
        ll = _bordered(basis, z[use], y, means, prec[use], logdet[use], cov[use], var)
        ll[~covers[use]] = -np.inf
        ev[[members[j][0] for j in use]] = logsumexp(lprior[use] + ll, axis=1)
    return slow
