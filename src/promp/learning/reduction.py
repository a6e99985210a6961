"""An exact reduction of EM to the weights the data can see.

When the phase grids of all demonstrations have fewer rows in total (``R``) than there are
basis functions (``K``), e.g. ``n_basis`` 500 on demos that share one grid of 200 steps, the
data constrain only the ``R``-dimensional row space ``V`` of the stacked basis matrices, per
DoF. Under the default prior (``S0 = diag(s_d^2) (x) I_K``, isotropic within each DoF, no mean
prior) EM keeps the weight covariance block-diagonal in ``[V, V_perp]``: in ``V_perp`` the
posterior is the prior, the mean stays at the offset and the covariance is ``gamma_t S0`` with
``gamma_{t+1} = (nu0 + n gamma_t) / (nu0 + n)``. So EM runs on ``R`` weights per DoF, the
complement in closed form, and the iterates, the objective and the result are those of EM on
all ``K`` (up to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .prior import EMPrior, ResolvedPrior
from .statistics import DemoStatistics

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RowSpace:
    """EM's problem restricted to the row space of the basis matrices.

    Parameters
    ----------
    basis : ndarray, shape (n_basis, rank)
        Orthonormal columns ``V`` spanning the rows of every phase grid's basis matrix.
    stats : DemoStatistics
        The statistics on the reduced basis ``P V``.
    n_basis : int
        ``K`` of the full problem.
    """

    basis: FloatArray
    stats: DemoStatistics
    n_basis: int

    @property
    def rank(self) -> int:
        """``R``, weights per DoF of the reduced problem."""
        return int(self.basis.shape[1])

    def gamma0(self, prior: ResolvedPrior, n_demos: int) -> float:
        """The complement's covariance scale at EM's start (the two-stage initialisation).

        Parameters
        ----------
        prior : ResolvedPrior
            The prior.
        n_demos : int
            Number of demonstrations.

        Returns
        -------
        float
            ``gamma_0 = nu0 / (nu0 + n_demos - 1)``.
        """
        return prior.nu0 / (prior.nu0 + max(n_demos - 1, 0))

    def next_gamma(self, gamma: float, prior: ResolvedPrior, n_demos: int) -> float:
        """The complement's covariance scale after one M-step.

        Parameters
        ----------
        gamma : float
            The scale before.
        prior : ResolvedPrior
            The prior.
        n_demos : int
            Number of demonstrations.

        Returns
        -------
        float
            ``(nu0 + n_demos gamma) / (nu0 + n_demos)``.
        """
        return (prior.nu0 + n_demos * gamma) / (prior.nu0 + n_demos)

    def log_prior(self, gamma: float, prior: ResolvedPrior) -> float:
        """The covariance prior's log-density on the complement, ``Sigma_cc = gamma S0_cc``.

        Parameters
        ----------
        gamma : float
            The complement's covariance scale.
        prior : ResolvedPrior
            The (reduced) prior.

        Returns
        -------
        float
            ``-nu0/2 (log|Sigma_cc| + tr(S0_cc Sigma_cc^-1))``.
        """
        s0 = self._s0_per_dof(prior)
        free = self.n_basis - self.rank
        return float(-0.5 * prior.nu0 * free * np.sum(np.log(gamma * s0) + 1.0 / gamma))

    def _s0_per_dof(self, prior: ResolvedPrior) -> FloatArray:
        d = self.stats.n_dofs
        return np.asarray(prior.s0_diag).reshape(d, self.rank)[:, 0]

    def expand(
        self, mean: FloatArray, cov: FloatArray, gamma: float, prior: ResolvedPrior
    ) -> tuple[FloatArray, FloatArray]:
        """Mean and covariance of all ``n_dofs * n_basis`` weights (relative to the offset).

        Parameters
        ----------
        mean : ndarray, shape (n_dofs * rank,)
            Reduced mean.
        cov : ndarray, shape (n_dofs * rank, n_dofs * rank)
            Reduced covariance.
        gamma : float
            The complement's covariance scale.
        prior : ResolvedPrior
            The (reduced) prior, for ``S0``.

        Returns
        -------
        mean : ndarray, shape (n_dofs * n_basis,)
            The full mean.
        cov : ndarray, shape (n_dofs * n_basis, n_dofs * n_basis)
            The full covariance, symmetric.
        """
        d, r, k, v = self.stats.n_dofs, self.rank, self.n_basis, self.basis
        m = (mean.reshape(d, r) @ v.T).reshape(-1)
        c4 = np.swapaxes(cov.reshape(d, r, d, r), 1, 2)  # (D, D, R, R) blocks
        full = np.swapaxes(v @ c4 @ v.T, 1, 2).reshape(d * k, d * k)  # V C_de V^T per block
        comp = np.eye(k) - v @ v.T  # the projector onto V_perp
        s0 = self._s0_per_dof(prior)
        for j in range(d):  # one block per DoF
            full[j * k : (j + 1) * k, j * k : (j + 1) * k] += gamma * s0[j] * comp
        return m, 0.5 * (full + full.T)


def row_space(stats: DemoStatistics, prior: EMPrior) -> RowSpace | None:
    """The reduction of ``stats`` when it is exact and smaller, else None.

    Parameters
    ----------
    stats : DemoStatistics
        The demonstrations.
    prior : EMPrior
        The prior: the reduction needs the default isotropic ``S0`` (no ``cov``) and no mean
        prior.

    Returns
    -------
    RowSpace or None
        The reduced problem, or None when the grids have ``n_basis`` rows or more in all.
    """
    used = [p for p, idx in zip(stats.grids, stats.members, strict=True) if idx.size]
    k = stats.n_basis
    if prior.cov is not None or prior.mean_strength > 0 or sum(p.shape[0] for p in used) >= k:
        return None
    _, _, vt = np.linalg.svd(np.concatenate(used, axis=0), full_matrices=False)
    v = np.ascontiguousarray(vt.T)  # (K, R), orthonormal columns
    grids = tuple(p @ v for p in stats.grids)
    reduced = replace(
        stats,
        gram=np.stack([g.T @ g for g in grids]),
        proj=np.einsum("kr,nkd->nrd", v, stats.proj),
        offset=np.zeros(stats.n_dofs * v.shape[1]),
        grids=grids,
    )
    return RowSpace(v, reduced, k)
