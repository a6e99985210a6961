"""The two-stage estimate: ridge regression per demonstration, then mean and covariance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..gaussian import symmetrize
from .statistics import DemoStatistics, data_scale, flat, residual_ss, ridge_solve

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FitResult:
    """What a learner returns.

    Parameters
    ----------
    weight_mean : ndarray, shape (n_weights,)
        Mean of the weights.
    weight_cov : ndarray, shape (n_weights, n_weights)
        Covariance of the weights.
    noise_var : ndarray, shape (n_dofs,)
        Observation noise variance per DoF.
    method : str
        ``"em"`` or ``"two_stage"``.
    n_iter : int
        EM iterations (0 for two-stage).
    converged : bool
        Whether EM met its tolerance.
    log_likelihood : ndarray, shape (n_iter,)
        Marginal log-likelihood of the data at each iteration's parameters.
    log_posterior : ndarray, shape (n_iter,)
        The objective EM increases (log-likelihood plus log-prior).
    """

    weight_mean: FloatArray
    weight_cov: FloatArray
    noise_var: FloatArray
    method: str
    n_iter: int
    converged: bool
    log_likelihood: FloatArray
    log_posterior: FloatArray


def centred_ridge_weights(stats: DemoStatistics, ridge: float) -> FloatArray:
    """Per-demo ridge solutions relative to ``stats.offset``, ``(n_demos, n_weights)``.

    The ridge shrinks towards ``offset`` (each DoF's mean position), not towards zero, so that
    a constant offset of the data (a change of origin) does not change the estimate.

    Parameters
    ----------
    stats : DemoStatistics
        The statistics.
    ridge : float
        Relative ridge.

    Returns
    -------
    ndarray, shape (n_demos, n_weights)
        The weights of each demo, relative to ``stats.offset``.
    """
    return flat(ridge_solve(stats.gram, stats.group, stats.proj, ridge))


def two_stage_centred(
    stats: DemoStatistics, ridge: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean (relative to ``stats.offset``), covariance and noise of the two-stage estimate.

    Parameters
    ----------
    stats : DemoStatistics
        The statistics.
    ridge : float
        Relative ridge.

    Returns
    -------
    mean : ndarray, shape (n_weights,)
        Mean weights relative to ``stats.offset``.
    cov : ndarray, shape (n_weights, n_weights)
        Sample covariance (ddof=1; zero for one demo).
    noise : ndarray, shape (n_dofs,)
        Mean squared residual per DoF, floored.
    """
    w = centred_ridge_weights(stats, ridge)
    mu = w.mean(axis=0)
    cov = np.cov(w, rowvar=False, ddof=1) if stats.n_demos > 1 else np.zeros((w.shape[1],) * 2)
    res = np.maximum(residual_ss(stats, w), 0.0).sum(axis=0) / stats.n_obs.sum()
    noise = np.maximum(res, (1e-9 * data_scale(stats)) ** 2)
    return mu, symmetrize(np.atleast_2d(cov)), noise


def fit_two_stage(stats: DemoStatistics, *, ridge: float = 1e-8) -> FitResult:
    """Ridge fit per demonstration, then sample mean and (ddof=1) covariance of the weights.

    The ridge shrinks each DoF's weights towards the DoF's mean position (``stats.offset``),
    so a constant offset of the data shifts the estimate and changes nothing else. The noise
    variance is the mean squared ridge residual per DoF. With one demonstration the
    covariance is zero.

    Parameters
    ----------
    stats : DemoStatistics
        From :func:`promp.learning.demo_statistics`.
    ridge : float, default 1e-8
        Relative ridge: ``lambda = ridge * tr(P^T P) / n_basis``.

    Returns
    -------
    FitResult
        With ``method="two_stage"`` and ``n_iter=0``.
    """
    mu, cov, noise = two_stage_centred(stats, ridge)
    empty = np.zeros(0)
    return FitResult(mu + stats.offset, cov, noise, "two_stage", 0, True, empty, empty)
