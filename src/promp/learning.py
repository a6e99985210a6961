"""Learning the weight distribution from demonstrations (seed eq. 3), arrays in, arrays out.

Model, per demonstration ``i`` and DoF ``d``: ``y_id = P_i w_id + e``, ``e ~ N(0, sigma_d^2 I)``,
``w_i ~ N(mu, Sigma)`` with ``w = [w_dof0 (K), w_dof1 (K), ...]`` and ``P_i (n_i, K)`` the basis
at the demo's phases. Everything runs on sufficient statistics: ``G_i = P_i^T P_i`` (shared by
demos on the same phase grid), ``b_i = P_i^T y_i (K, D)``, ``y_i^T y_i`` and ``n_i``, so memory is
``O(n_weights^2 * n_grids + n_demos * n_weights)`` and no ``(n_steps * n_dofs)^2`` matrix exists.

Two learners:

* :func:`fit_em` -- expectation maximisation on the marginal likelihood with conjugate priors
  (MAP): an inverse-Wishart-type prior ``p(Sigma) ~ |Sigma|^{-nu0/2} exp(-nu0/2 tr(S0 Sigma^-1))``
  (``nu0`` pseudo-demonstrations with covariance ``S0``), an optional normal prior on the mean
  (``kappa0`` pseudo-demonstrations at ``mu0``; default none), and inverse-gamma priors on the
  noise variances. It estimates the observation noise and stays well-posed with fewer
  demonstrations than weights, a single one included (Gomez-Gonzalez et al. 2016; Paraschos et
  al. 2018).
* :func:`fit_two_stage` -- ridge regression per demonstration, then the sample mean and
  covariance of the weights (singular when ``n_demos <= n_weights``).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ._validation import check_array, check_covariance, check_scalar, frozen_copy
from .gaussian import symmetrize

FloatArray = NDArray[np.float64]

DEFAULT_PRIOR_SCALE = 0.1
"""``EMPrior.scale`` when neither ``scale`` nor ``cov`` is given."""


class ConvergenceWarning(UserWarning):
    """EM stopped at ``max_iter`` before the objective converged."""


@dataclass(frozen=True, eq=False)
class EMPrior:
    """The conjugate priors of :func:`fit_em` (MAP estimation), validated and frozen.

    Parameters
    ----------
    strength : float, default 1.0
        ``nu0 > 0``, the number of pseudo-demonstrations of the weight-covariance prior
        ``p(Sigma) ~ |Sigma|^{-nu0/2} exp(-nu0/2 tr(S0 Sigma^-1))``.
    scale : float, optional
        ``> 0``; the default ``S0 = diag((scale * s_d)^2) (x) I_K``, ``s_d`` the positional
        spread of DoF ``d`` in the data. Default 0.1 when ``cov`` is not given; give one of
        ``scale`` and ``cov``, not both.
    cov : array_like, shape (n_weights, n_weights), optional
        An explicit symmetric positive semi-definite ``S0`` in the weight order (DoF by DoF).
    mean_strength : float, default 0.0
        ``kappa0 >= 0``, pseudo-demonstrations of a normal prior on the mean (0: none).
    mean : array_like, shape (n_weights,), optional
        ``mu0``, the prior mean (default zeros); needs ``mean_strength > 0``.
    noise_strength : float, default 1.0
        ``alpha0 > 0`` of the inverse-gamma prior on each DoF's noise variance.
    noise_floor : float, default 1e-3
        ``> 0``; the noise prior's scale is ``beta0 = alpha0 * (noise_floor * s_d)^2``, which
        keeps the estimated noise of noise-free data away from zero.

    Raises
    ------
    ValueError
        A field out of its range, non-finite, of the wrong shape, ``cov`` not symmetric PSD,
        ``scale`` and ``cov`` both given, or ``mean`` without ``mean_strength``.
    TypeError
        A field of the wrong kind (e.g. a string).

    Examples
    --------
    >>> import promp
    >>> prior = promp.EMPrior(strength=2.0)
    >>> prior.strength, prior.scale, prior.cov is None
    (2.0, 0.1, True)
    """

    strength: float = 1.0
    scale: float | None = None
    cov: FloatArray | None = None
    mean_strength: float = 0.0
    mean: FloatArray | None = None
    noise_strength: float = 1.0
    noise_floor: float = 1e-3

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("strength", check_scalar(self.strength, "strength", low=0.0, low_inclusive=False))
        put("mean_strength", check_scalar(self.mean_strength, "mean_strength", low=0.0))
        put(
            "noise_strength",
            check_scalar(self.noise_strength, "noise_strength", low=0.0, low_inclusive=False),
        )
        put(
            "noise_floor",
            check_scalar(self.noise_floor, "noise_floor", low=0.0, low_inclusive=False),
        )
        if self.cov is not None:
            if self.scale is not None:
                raise ValueError("give `scale` or `cov`, not both (`cov` sets S0 itself)")
            c = check_array(self.cov, "cov", ndim=2)
            if c.shape[0] != c.shape[1] or c.shape[0] == 0:
                raise ValueError(f"`cov` must be a non-empty square matrix, got shape {c.shape}")
            put("cov", frozen_copy(check_covariance(c, "cov", c.shape[0])))
        else:
            scale = DEFAULT_PRIOR_SCALE if self.scale is None else self.scale
            put("scale", check_scalar(scale, "scale", low=0.0, low_inclusive=False))
        if self.mean is not None:
            if self.mean_strength == 0:
                raise ValueError(
                    "`mean` has no effect with `mean_strength`=0; give `mean_strength` > 0"
                )
            m = check_array(self.mean, "mean", ndim=1, allow_empty=False)
            if self.cov is not None and m.shape[0] != self.cov.shape[0]:
                raise ValueError(
                    f"`mean` must have {self.cov.shape[0]} entries like `cov`, got {m.shape[0]}"
                )
            put("mean", frozen_copy(m))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EMPrior):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(EMPrior))

    __hash__ = None  # type: ignore[assignment]

    def check_size(self, n_weights: int) -> None:
        """Check ``cov`` and ``mean`` fit a primitive of ``n_weights`` weights.

        Parameters
        ----------
        n_weights : int
            ``n_dofs * n_basis`` of the primitive being fitted.

        Raises
        ------
        ValueError
            ``cov`` or ``mean`` of another size.
        """
        if self.cov is not None and self.cov.shape[0] != n_weights:
            raise ValueError(
                f"`prior.cov` must have shape ({n_weights}, {n_weights}) (n_dofs * n_basis), "
                f"got {self.cov.shape}"
            )
        if self.mean is not None and self.mean.shape[0] != n_weights:
            raise ValueError(
                f"`prior.mean` must have {n_weights} entries (n_dofs * n_basis), "
                f"got {self.mean.shape[0]}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain data (floats, arrays or None) describing the prior.

        Returns
        -------
        dict
            One entry per field; :meth:`from_dict` inverts it.
        """
        return {f.name: getattr(self, f.name) for f in fields(EMPrior)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EMPrior:
        """Inverse of :meth:`to_dict` (unknown keys are an error).

        Parameters
        ----------
        d : mapping
            As written by :meth:`to_dict`.

        Returns
        -------
        EMPrior
            The validated prior.

        Raises
        ------
        TypeError
            ``d`` not a mapping.
        ValueError
            Unknown keys, or a field out of range.
        """
        if not isinstance(d, Mapping):
            raise TypeError(f"`prior` must be a mapping, got {type(d).__name__}")
        known = {f.name for f in fields(EMPrior)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"`prior`: unknown field(s) {unknown}")
        return cls(**dict(d))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is not None and b is not None and np.array_equal(a, b)
    return bool(a == b)


@dataclass(frozen=True)
class DemoStatistics:
    """Sufficient statistics of a set of demonstrations.

    ``gram (n_groups, K, K)``, ``group (n_demos,)`` grid index of each demo, ``proj
    (n_demos, K, D)`` = ``P_i^T y_i``, ``yy (n_demos, D)``, ``n_obs (n_demos,)``.
    """

    gram: FloatArray
    group: NDArray[np.intp]
    proj: FloatArray
    yy: FloatArray
    n_obs: FloatArray
    y_var: FloatArray  # (D,) variance of all positions, a scale for the default priors
    y_absmax: FloatArray  # (D,)

    @property
    def n_demos(self) -> int:
        return int(self.proj.shape[0])

    @property
    def n_basis(self) -> int:
        return int(self.proj.shape[1])

    @property
    def n_dofs(self) -> int:
        return int(self.proj.shape[2])


def demo_statistics(
    grids: list[FloatArray], group: NDArray[np.intp], ys: list[FloatArray]
) -> DemoStatistics:
    """Statistics from basis matrices of the distinct phase grids and the demos.

    Parameters
    ----------
    grids : list of ``(n_g, K)`` basis matrices, one per distinct phase grid.
    group : (n_demos,) index into ``grids`` for each demo.
    ys : list of ``(n_i, D)`` demo positions, ``n_i`` matching the grid's rows.
    """
    n_demos = len(ys)
    k = grids[0].shape[1]
    d = ys[0].shape[1]
    proj = np.empty((n_demos, k, d))
    gram = np.stack([p.T @ p for p in grids])
    for g, p in enumerate(grids):  # one batched product per distinct grid
        idx = np.flatnonzero(group == g)
        yg = np.stack([ys[i] for i in idx])  # (n_g_demos, n_g, D)
        proj[idx] = np.einsum("tk,ntd->nkd", p, yg, optimize=True)
    y_all = np.concatenate(ys, axis=0)
    yy = np.array([np.einsum("td,td->d", y, y) for y in ys])
    n_obs = np.array([y.shape[0] for y in ys], dtype=float)
    return DemoStatistics(
        gram, np.asarray(group), proj, yy, n_obs, y_all.var(axis=0), np.abs(y_all).max(axis=0)
    )


@dataclass(frozen=True)
class FitResult:
    """What a learner returns.

    Attributes
    ----------
    weight_mean : (n_weights,)
    weight_cov : (n_weights, n_weights)
    noise_var : (D,) observation noise variance per DoF.
    method : "em" or "two_stage".
    n_iter : EM iterations (0 for two-stage).
    converged : whether EM met its tolerance.
    log_likelihood : (n_iter,) marginal log-likelihood of the data before each M-step.
    log_posterior : (n_iter,) the objective EM increases (log-likelihood plus log-prior).
    """

    weight_mean: FloatArray
    weight_cov: FloatArray
    noise_var: FloatArray
    method: str
    n_iter: int
    converged: bool
    log_likelihood: FloatArray
    log_posterior: FloatArray


def _scale(stats: DemoStatistics) -> FloatArray:
    """A per-DoF positive scale: the spread of the data, floored for constant DoFs.

    The floor is relative to the DoF's magnitude (else the data's), never absolute, so a fit
    does not depend on the units: demonstrations in micrometres give the fit in metres, scaled.
    """
    spread = np.sqrt(stats.y_var)
    ref = float(max(spread.max(), stats.y_absmax.max())) or 1.0  # 1.0: all data exactly zero
    return np.maximum(spread, 1e-6 * np.where(stats.y_absmax > 0, stats.y_absmax, ref))


def _flat(b: FloatArray) -> FloatArray:
    """``(..., K, D)`` per-DoF blocks -> ``(..., D*K)`` weight order (DoF by DoF)."""
    return np.swapaxes(b, -1, -2).reshape(b.shape[:-2] + (-1,))


def _ridge_weights(stats: DemoStatistics, ridge: float) -> FloatArray:
    """Per-demo ridge solutions ``(n_demos, D*K)``."""
    k = stats.n_basis
    w = np.empty((stats.n_demos, k, stats.n_dofs))
    for g in range(stats.gram.shape[0]):
        idx = np.flatnonzero(stats.group == g)
        gm = stats.gram[g]
        lam = ridge * max(float(np.trace(gm)) / k, 1e-300)
        c = sla.cho_factor(gm + lam * np.eye(k), lower=True)
        rhs = np.moveaxis(stats.proj[idx], 0, 1).reshape(k, -1)
        w[idx] = np.moveaxis(sla.cho_solve(c, rhs).reshape(k, idx.size, -1), 1, 0)
    return _flat(w)


def _residual_ss(stats: DemoStatistics, w: FloatArray) -> FloatArray:
    """``sum_t (y - P w)^2`` per demo and DoF, ``(n_demos, D)``, from the statistics."""
    wb = w.reshape(stats.n_demos, stats.n_dofs, stats.n_basis)  # (N, D, K)
    gw = np.einsum("nkl,ndl->ndk", stats.gram[stats.group], wb, optimize=True)
    return (
        stats.yy - 2 * np.einsum("ndk,nkd->nd", wb, stats.proj) + np.einsum("ndk,ndk->nd", wb, gw)
    )


def fit_two_stage(stats: DemoStatistics, *, ridge: float = 1e-8) -> FitResult:
    """Ridge fit per demonstration, then sample mean and (ddof=1) covariance of the weights.

    The noise variance is the mean squared ridge residual per DoF. With one demonstration the
    covariance is zero.
    """
    w = _ridge_weights(stats, ridge)
    mu = w.mean(axis=0)
    cov = np.cov(w, rowvar=False, ddof=1) if stats.n_demos > 1 else np.zeros((w.shape[1],) * 2)
    res = np.maximum(_residual_ss(stats, w), 0.0).sum(axis=0) / stats.n_obs.sum()
    noise = np.maximum(res, (1e-9 * _scale(stats)) ** 2)
    empty = np.zeros(0)
    return FitResult(mu, symmetrize(np.atleast_2d(cov)), noise, "two_stage", 0, True, empty, empty)


def fit_em(
    stats: DemoStatistics,
    *,
    max_iter: int = 300,
    tol: float = 1e-7,
    prior_strength: float = 1.0,
    prior_scale: float = 0.1,
    prior_cov: FloatArray | None = None,
    mean_prior_strength: float = 0.0,
    prior_mean: FloatArray | None = None,
    noise_prior_strength: float = 1.0,
    noise_floor: float = 1e-3,
    ridge: float = 1e-8,
    callback: Callable[[int, float], None] | None = None,
) -> FitResult:
    """EM for the MAP weight distribution and noise under conjugate priors.

    Parameters
    ----------
    stats : from :func:`demo_statistics`.
    max_iter, tol : stop when the relative increase of the log-posterior is below ``tol``.
    prior_strength : ``nu0``, pseudo-demonstrations of the covariance prior (> 0).
    prior_scale : default ``S0 = diag((prior_scale * s_d)^2) (x) I_K``, ``s_d`` the positional
        spread of DoF ``d`` in the data.
    prior_cov : explicit ``S0 (n_weights, n_weights)``, overrides ``prior_scale``.
    mean_prior_strength, prior_mean : ``kappa0`` and ``mu0`` (default: no mean prior).
    noise_prior_strength, noise_floor : inverse-gamma prior with ``alpha0 = strength`` and
        mode near ``(noise_floor * s_d)^2``.
    callback : called as ``callback(iteration, log_posterior)`` after each E-step (progress).

    Returns
    -------
    FitResult
    """
    k, d, n = stats.n_basis, stats.n_dofs, stats.n_demos
    nw = k * d
    scale = _scale(stats)
    s0 = np.kron(np.diag((prior_scale * scale) ** 2), np.eye(k)) if prior_cov is None else prior_cov
    mu0 = np.zeros(nw) if prior_mean is None else prior_mean
    nu0, kappa0 = float(prior_strength), float(mean_prior_strength)
    alpha0 = float(noise_prior_strength)
    beta0 = alpha0 * (noise_floor * scale) ** 2

    init = fit_two_stage(stats, ridge=ridge)
    mu = init.weight_mean
    sigma = symmetrize((nu0 * s0 + max(n - 1, 0) * init.weight_cov) / (nu0 + max(n - 1, 0)))
    noise = np.maximum(init.noise_var, beta0 / (alpha0 + 1))
    groups = stats.gram.shape[0]
    counts = np.bincount(stats.group, minlength=groups).astype(float)
    n_total = stats.n_obs.sum()
    b_flat = _flat(stats.proj)  # (N, nw)
    members = [np.flatnonzero(stats.group == g) for g in range(groups)]
    chunk = max(1, int(2**22 // (nw * nw)))  # <= 32 MB per (chunk, nw, nw) buffer
    dd = np.arange(d)

    ll_hist: list[float] = []
    lp_hist: list[float] = []
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        # ---- E-step: posterior N(m_i, V_g) of each demo's weights
        try:
            cs = np.linalg.cholesky(sigma)
        except np.linalg.LinAlgError:
            raise ValueError(
                "EM: the weight covariance became singular; increase `prior_strength` or "
                "`prior_scale`"
            ) from None
        eye = np.eye(nw)
        cs_inv = sla.solve_triangular(cs, eye, lower=True)
        sig_inv = cs_inv.T @ cs_inv
        rhs = (sig_inv @ mu)[None, :] + b_flat / np.repeat(noise, k)[None, :]
        mu_b = mu.reshape(d, k)
        u = _flat((stats.proj - np.einsum("nkl,dl->nkd", stats.gram[stats.group], mu_b)) / noise)
        m = np.empty((n, nw))
        uvu = np.empty(n)
        logdet_lam = np.empty(groups)
        v_sum = np.zeros((nw, nw))
        tr_dg = np.empty((d, groups))
        # Posterior covariances V_g = Lambda_g^-1 exist per phase grid; process them in chunks
        # so memory stays O(chunk * n_weights^2) however many distinct grids there are.
        for start in range(0, groups, chunk):
            stop = min(groups, start + chunk)
            lam = np.broadcast_to(sig_inv, (stop - start, nw, nw)).copy()
            l5 = lam.reshape(stop - start, d, k, d, k)
            l5[:, dd, :, dd, :] += stats.gram[None, start:stop] / noise[:, None, None, None]
            try:
                lc = np.linalg.cholesky(symmetrize(lam))
            except np.linalg.LinAlgError:
                raise ValueError(
                    "EM: posterior precision not positive definite; increase "
                    "`noise_floor` or `prior_strength`"
                ) from None
            lc_inv = np.linalg.solve(lc, np.broadcast_to(eye, lc.shape))
            v = np.swapaxes(lc_inv, -1, -2) @ lc_inv  # (chunk, nw, nw)
            logdet_lam[start:stop] = 2 * np.sum(np.log(np.diagonal(lc, axis1=1, axis2=2)), axis=1)
            v_sum += np.einsum("g,gij->ij", counts[start:stop], v)
            v5 = v.reshape(stop - start, d, k, d, k)[:, dd, :, dd, :]  # (D, chunk, K, K)
            tr_dg[:, start:stop] = np.einsum("dgkl,gkl->dg", v5, stats.gram[start:stop])
            for j, g in enumerate(range(start, stop)):  # demos sharing a grid: one product
                idx = members[g]
                m[idx] = rhs[idx] @ v[j]
                # (u V) . u with one GEMM; a three-operand einsum is an unblocked triple loop
                uvu[idx] = np.einsum("ni,ni->n", u[idx] @ v[j], u[idx])

        # ---- marginal log-likelihood at the current parameters (matrix determinant lemma)
        r_ss = _residual_ss(stats, np.broadcast_to(mu, (n, nw)))  # (N, D)
        logdet_sigma = 2 * np.sum(np.log(np.diag(cs)))
        quad = (r_ss / noise).sum(axis=1) - uvu
        logdet = stats.n_obs * np.sum(np.log(noise)) + logdet_sigma + logdet_lam[stats.group]
        ll = float(-0.5 * np.sum(quad + logdet + stats.n_obs * d * np.log(2 * np.pi)))
        # log-prior (up to constants) of the current parameters
        lprior = -0.5 * nu0 * (logdet_sigma + float(np.sum(sig_inv * s0)))
        if kappa0 > 0:
            dm = mu - mu0
            lprior += -0.5 * kappa0 * float(dm @ sig_inv @ dm)
        lprior += float(np.sum(-(alpha0 + 1) * np.log(noise) - beta0 / noise))
        lp = ll + lprior
        ll_hist.append(ll)
        lp_hist.append(lp)
        if callback is not None:
            callback(it, lp)
        if it > 1 and abs(lp - lp_hist[-2]) <= tol * (abs(lp) + 1.0):
            converged = True
            break

        # ---- M-step
        mu_new = (kappa0 * mu0 + m.sum(axis=0)) / (kappa0 + n)
        dev = m - mu_new
        scatter = dev.T @ dev + v_sum
        if kappa0 > 0:
            dm = mu_new - mu0
            scatter = scatter + kappa0 * np.outer(dm, dm)
        sigma = symmetrize((nu0 * s0 + scatter) / (nu0 + n))
        # expected residuals E||y_id - P_i w_id||^2 = residual at m_i + tr(G_i V_dd)
        exp_ss = _residual_ss(stats, m).sum(axis=0)
        tr = tr_dg @ counts
        noise = (beta0 + 0.5 * (np.maximum(exp_ss, 0.0) + tr)) / (alpha0 + 0.5 * n_total + 1)
        mu = mu_new

    if not converged:
        # with max_iter=1 there is no change to report yet
        change = (
            abs(lp_hist[-1] - lp_hist[-2]) / (abs(lp_hist[-1]) + 1)
            if len(lp_hist) > 1
            else float("inf")
        )
        warnings.warn(
            f"EM did not converge in {max_iter} iterations (last relative change "
            f"{change:.2g} > tol={tol:g}); "
            "increase `max_iter`",
            ConvergenceWarning,
            stacklevel=3,
        )
    return FitResult(mu, sigma, noise, "em", it, converged, np.array(ll_hist), np.array(lp_hist))
