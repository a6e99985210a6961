"""Sufficient statistics of demonstrations, formed from centred data.

Model, per demonstration ``i`` and DoF ``d``: ``y_id = P_i w_id + e``, ``e ~ N(0, sigma_d^2 I)``,
``w_i ~ N(mu, Sigma)`` with ``w = [w_dof0 (K), w_dof1 (K), ...]`` and ``P_i (n_i, K)`` the basis
at the demo's phases. The learners run on ``G_i = P_i^T P_i`` (shared by demos on the same
phase grid), ``b_i = P_i^T y_i``, ``y_i^T y_i`` and ``n_i``.

Residuals ``||y - P w||^2 = y'y - 2 w'b + w'G w`` cancel catastrophically when the data sit far
from zero (positions in micrometres, encoder counts): at an offset of 1e6 the three terms are
~1e12 times the residual. So the statistics are those of the *centred* demonstrations
``y_i - P_i w_ref``, formed directly from the data, with ``w_ref`` (``offset``) each DoF's mean
position on every one of its weights (for the normalised bases, ``P w_ref`` is that constant).
The learners estimate weights relative to ``offset``, whose residual terms are of the size of
the data's spread, and their ridge shrinks towards ``offset``, not zero, so a change of origin
changes no estimate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._lazy import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DemoStatistics:
    """Sufficient statistics of a set of demonstrations, relative to ``offset``.

    Parameters
    ----------
    gram : ndarray, shape (n_groups, n_basis, n_basis)
        ``P^T P`` of each distinct phase grid.
    group : ndarray of int, shape (n_demos,)
        The grid of each demo.
    proj : ndarray, shape (n_demos, n_basis, n_dofs)
        ``P_i^T (y_i - P_i W_ref)`` with ``W_ref`` the ``(n_basis, n_dofs)`` view of ``offset``.
    yy : ndarray, shape (n_demos, n_dofs)
        Squared norm of each centred demo, per DoF.
    n_obs : ndarray, shape (n_demos,)
        Time steps of each demo.
    y_var : ndarray, shape (n_dofs,)
        Variance of all positions, a scale for the default priors.
    y_absmax : ndarray, shape (n_dofs,)
        Largest absolute position per DoF.
    y_absdev : ndarray, shape (n_dofs,)
        Largest absolute deviation from the DoF's mean.
    offset : ndarray, shape (n_weights,)
        The reference weights ``w_ref`` the statistics are centred on: each DoF's mean
        position, repeated over its ``n_basis`` weights (DoF by DoF).
    grids : tuple of ndarray
        The basis matrix ``P (n_g, n_basis)`` of each grid.
    members : tuple of ndarray of int
        The demos on each grid.
    centred : tuple of ndarray
        ``(n_members, n_g, n_dofs)`` centred demos of each grid, in the order of ``members``.
    """

    gram: FloatArray
    group: NDArray[np.intp]
    proj: FloatArray
    yy: FloatArray
    n_obs: FloatArray
    y_var: FloatArray
    y_absmax: FloatArray
    y_absdev: FloatArray
    offset: FloatArray
    grids: tuple[FloatArray, ...]
    members: tuple[NDArray[np.intp], ...]
    centred: tuple[FloatArray, ...]

    @property
    def n_demos(self) -> int:
        """Number of demonstrations."""
        return int(self.proj.shape[0])

    @property
    def n_basis(self) -> int:
        """Basis functions per DoF."""
        return int(self.proj.shape[1])

    @property
    def n_dofs(self) -> int:
        """Degrees of freedom."""
        return int(self.proj.shape[2])

    @property
    def n_weights(self) -> int:
        """``n_dofs * n_basis``."""
        return self.n_basis * self.n_dofs

    @property
    def n_groups(self) -> int:
        """Distinct phase grids."""
        return int(self.gram.shape[0])


def flat(b: FloatArray) -> FloatArray:
    """``(..., K, D)`` per-DoF blocks -> ``(..., D*K)`` weight order (DoF by DoF).

    Parameters
    ----------
    b : ndarray, shape (..., n_basis, n_dofs)
        One column per DoF.

    Returns
    -------
    ndarray, shape (..., n_dofs * n_basis)
        The weights DoF by DoF.
    """
    return np.swapaxes(b, -1, -2).reshape(b.shape[:-2] + (-1,))


def _project(
    grids: Sequence[FloatArray],
    members: Sequence[NDArray[np.intp]],
    stacks: Sequence[FloatArray],
    n_demos: int,
) -> FloatArray:
    k, d = grids[0].shape[1], stacks[0].shape[2]
    proj = np.empty((n_demos, k, d))
    for p, idx, yg in zip(grids, members, stacks, strict=True):  # one product per grid
        proj[idx] = np.einsum("tk,ntd->nkd", p, yg, optimize=True)
    return proj


def ridge_solve(
    gram: FloatArray,
    group: NDArray[np.intp],
    rhs: FloatArray,
    ridge: float,
) -> FloatArray:
    """``(G_i + lam_i I)^{-1} rhs_i`` per demo, ``(n_demos, K, D)``, ``lam_i = ridge tr(G_i)/K``.

    With ``rhs = P^T (y - P w_ref)`` this is the ridge solution shrunk towards ``w_ref``,
    minus ``w_ref``.

    Parameters
    ----------
    gram : ndarray, shape (n_groups, K, K)
        ``P^T P`` per grid.
    group : ndarray of int, shape (n_demos,)
        The grid of each demo.
    rhs : ndarray, shape (n_demos, K, D)
        Right-hand sides.
    ridge : float
        Relative ridge.

    Returns
    -------
    ndarray, shape (n_demos, K, D)
        The solutions.
    """
    k = gram.shape[1]
    out = np.empty(rhs.shape)
    for g in range(gram.shape[0]):
        idx = np.flatnonzero(group == g)
        if idx.size == 0:
            continue
        gm = gram[g]
        lam = ridge * max(float(np.trace(gm)) / k, 1e-300)
        try:
            c = sla.cho_factor(gm + lam * np.eye(k), lower=True)
        except np.linalg.LinAlgError:
            raise ValueError(
                "the least-squares problem of a demonstration is singular (more basis "
                "functions than it constrains); give `ridge` > 0 or fewer basis functions"
            ) from None
        sol = sla.cho_solve(c, np.moveaxis(rhs[idx], 0, 1).reshape(k, -1))
        out[idx] = np.moveaxis(sol.reshape(k, idx.size, -1), 1, 0)
    return out


def demo_statistics(
    grids: Sequence[FloatArray], group: NDArray[np.intp], ys: Sequence[FloatArray]
) -> DemoStatistics:
    """Statistics from basis matrices of the distinct phase grids and the demos, centred.

    Parameters
    ----------
    grids : sequence of ndarray
        ``(n_g, K)`` basis matrices, one per distinct phase grid.
    group : ndarray of int, shape (n_demos,)
        Index into ``grids`` for each demo.
    ys : sequence of ndarray
        ``(n_i, D)`` demo positions, ``n_i`` matching the grid's rows.

    Returns
    -------
    DemoStatistics
        The statistics of the demos centred on each DoF's mean position.
    """
    group = np.asarray(group, dtype=np.intp)
    n_demos, d = len(ys), ys[0].shape[1]
    members = tuple(np.flatnonzero(group == g) for g in range(len(grids)))
    stacks = [
        np.stack([ys[int(i)] for i in idx]) if idx.size else np.zeros((0, p.shape[0], d))
        for p, idx in zip(grids, members, strict=True)
    ]
    gram = np.stack([p.T @ p for p in grids])
    y_all = np.concatenate(list(ys), axis=0)
    mean = y_all.mean(axis=0)
    ref = np.broadcast_to(mean, (grids[0].shape[1], d))  # (K, D)
    # the centred demos, formed directly: their statistics carry no offset to cancel
    centred = tuple(y - (p @ ref)[None] for p, y in zip(grids, stacks, strict=True))
    proj = _project(grids, members, centred, n_demos)
    yy = np.empty((n_demos, d))
    for idx, yc in zip(members, centred, strict=True):
        yy[idx] = np.einsum("ntd,ntd->nd", yc, yc)
    n_obs = np.array([y.shape[0] for y in ys], dtype=float)
    for c in centred:
        c.setflags(write=False)
    return DemoStatistics(
        gram=gram,
        group=group,
        proj=proj,
        yy=yy,
        n_obs=n_obs,
        y_var=y_all.var(axis=0),
        y_absmax=np.abs(y_all).max(axis=0),
        y_absdev=np.abs(y_all - mean).max(axis=0),
        offset=flat(ref),
        grids=tuple(grids),
        members=members,
        centred=centred,
    )


def data_scale(stats: DemoStatistics) -> FloatArray:
    """A per-DoF positive scale: the spread of the data, floored for constant DoFs.

    The floor is relative to the DoF's magnitude (its largest deviation from its mean, else
    its largest value, else the data's), never absolute, so a fit does not depend on the
    units (demonstrations in micrometres give the fit in metres, scaled) nor on a common
    offset of the positions.

    Parameters
    ----------
    stats : DemoStatistics
        The statistics.

    Returns
    -------
    ndarray, shape (n_dofs,)
        The scale, > 0.
    """
    spread = np.sqrt(stats.y_var)
    ref = float(max(spread.max(), stats.y_absmax.max())) or 1.0  # 1.0: all data exactly zero
    mag = np.where(stats.y_absdev > 0, stats.y_absdev, stats.y_absmax)
    return np.maximum(spread, 1e-6 * np.where(mag > 0, mag, ref))


def residual_ss(stats: DemoStatistics, w: FloatArray) -> FloatArray:
    """``sum_t (y - P w)^2`` per demo and DoF, ``(n_demos, D)``, ``w`` relative to ``offset``.

    Parameters
    ----------
    stats : DemoStatistics
        The statistics.
    w : ndarray, shape (n_demos, n_weights)
        Weights relative to ``stats.offset``.

    Returns
    -------
    ndarray, shape (n_demos, n_dofs)
        Squared residuals.
    """
    wb = w.reshape(stats.n_demos, stats.n_dofs, stats.n_basis)  # (N, D, K)
    gw = wb @ stats.gram[stats.group]  # (N, D, K); each gram is symmetric
    return (
        stats.yy - 2 * np.einsum("ndk,nkd->nd", wb, stats.proj) + np.einsum("ndk,ndk->nd", wb, gw)
    )
