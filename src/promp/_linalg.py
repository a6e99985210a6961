"""Private numerics used everywhere: PSD factors, triangular solves, symmetrisation, frozen copies.

One home for each of these small helpers (the controller, the DMP, the simulators, the data
generators and the Gaussian algebra all call them). Every function works on the last two axes,
so a stack of matrices ``(..., m, m)`` is handled in one call.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._lazy import lazy_module

lapack = lazy_module("scipy.linalg.lapack")  # imported on first use: start-up time
blas = lazy_module("scipy.linalg.blas")

FloatArray = NDArray[np.float64]


def frozen_copy(a: ArrayLike, dtype: Any = np.float64) -> NDArray[Any]:
    """A read-only copy (float64 unless ``dtype`` says otherwise; ``None`` keeps the dtype)."""
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def adopt(a: Any) -> FloatArray:
    """A frozen float64 array as it is (shared, not copied); anything else as a frozen copy.

    For results of promp's own operations, which freeze the fresh arrays they hand over: a value
    built from them shares them instead of copying (they can never change).
    """
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and not a.flags.writeable:
        return a
    return frozen_copy(a)


def freeze(a: FloatArray) -> FloatArray:
    """Mark a fresh array we own read-only, in place, and return it (no copy)."""
    a.setflags(write=False)
    return a


def add_product(c: FloatArray, a: FloatArray, b: FloatArray) -> None:
    """``c += a @ b`` in place for C-contiguous 2-D float64 arrays: one BLAS ``dgemm``.

    numpy's ``c += a @ b`` writes the product to a temporary and adds it in a second pass;
    ``dgemm`` with ``beta = 1`` accumulates into ``c`` directly (the closed-loop step of
    :func:`promp.plant.simulate_policy`, where the second pass cost a third of the step).
    """
    ct = c.T  # F-contiguous: BLAS's C' = b' a' + C' is c += a b
    out = blas.dgemm(1.0, b.T, a.T, beta=1.0, c=ct, overwrite_c=True)
    if out is not ct:  # not contiguous after all: f2py worked on a copy
        c[...] = out.T


def symmetrize(a: FloatArray) -> FloatArray:
    """``(A + A^T) / 2`` over the last two axes."""
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def symmetrize_inplace(c: FloatArray, block: int = 256) -> FloatArray:
    """``(C + C^T) / 2`` of a square matrix, written into ``c`` tile by tile, and returned.

    Equal entry for entry to :func:`symmetrize`, without its two temporaries of the full size
    and its cache-hostile full transpose (this matrix can hold 10^8 entries).
    """
    m = c.shape[0]
    for i in range(0, m, block):
        u = c[i : i + block, i : i + block]
        u[...] = 0.5 * (u + u.T)
        for j in range(i + block, m, block):
            u, low = c[i : i + block, j : j + block], c[j : j + block, i : i + block]
            avg = 0.5 * (u + low.T)
            u[...] = avg
            low[...] = avg.T
    return c


def mirror_upper(c: FloatArray, block: int = 256) -> FloatArray:
    """Copy the upper triangle of a square matrix onto its lower one, in place, tile by tile.

    For the results of BLAS ``syrk`` and LAPACK routines that fill one triangle: no temporary
    of the full size (``np.triu`` twice costs two and three passes).
    """
    m = c.shape[0]
    for i in range(0, m, block):
        u = c[i : i + block, i : i + block]
        low = np.tril_indices(u.shape[0], -1)
        u[low] = u.T[low]
        for j in range(i + block, m, block):
            c[j : j + block, i : i + block] = c[i : i + block, j : j + block].T
    return c


def psd_factor(cov: FloatArray, *, rank_tol: float = 1e-12) -> FloatArray:
    """Factors ``L`` with ``L L^T = cov`` for symmetric PSD matrices ``(..., m, m)``, also singular.

    By ``eigh``; eigenvalues at or below ``rank_tol`` times each matrix's largest are set to
    zero, so round-off negatives of a rank-deficient covariance never turn into NaN
    (``rank_tol=0`` clips only the negative ones).
    """
    w, v = np.linalg.eigh(symmetrize(cov))
    top = np.maximum(w[..., -1:], 0.0) if w.shape[-1] else np.zeros(w.shape[:-1] + (1,))
    w = np.where(w > rank_tol * top, w, 0.0)
    return v * np.sqrt(w)[..., None, :]


def sqrt_factor(a: FloatArray) -> FloatArray:
    """Factors ``X`` with ``X X^T = a`` for symmetric ``a (..., m, m)``, negative parts clipped.

    Cholesky where every matrix is positive definite (the usual case, and the cheaper one),
    else eigenvalues (:func:`psd_factor` with ``rank_tol=0``).
    """
    try:
        return np.asarray(np.linalg.cholesky(a), dtype=np.float64)
    except np.linalg.LinAlgError:
        return psd_factor(a, rank_tol=0.0)


def clip_psd(a: FloatArray) -> FloatArray:
    """Symmetric PSD projection of matrices ``(..., m, m)`` (eigenvalues clipped at zero)."""
    a = symmetrize(a)
    try:  # already positive definite everywhere (the usual case): nothing to clip
        np.linalg.cholesky(a)
        return a
    except np.linalg.LinAlgError:
        pass
    return project_psd(a)


def project_psd(a: FloatArray) -> FloatArray:
    """Nearest symmetric PSD matrices to symmetric ``a (..., m, m)``, always by ``eigh``."""
    w, v = np.linalg.eigh(a)
    return symmetrize((v * np.maximum(w, 0.0)[..., None, :]) @ np.swapaxes(v, -1, -2))


def tri_solve(lf: FloatArray, b: FloatArray, *, transpose: bool = False) -> FloatArray:
    """Solve ``L X = B`` (or ``L^T X = B``) for a batch ``(n, m, m)`` of lower-triangular ``L``.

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


def cholesky(a: FloatArray, what: str, remedy: str) -> FloatArray:
    """Lower Cholesky factors of ``a (n, m, m)``; a singular matrix is a ``ValueError``.

    The message names ``what`` is singular, the first step ``i`` where it is, and ``remedy``
    (what the caller should change), never a raw ``LinAlgError``.
    """
    try:
        return np.asarray(np.linalg.cholesky(a), dtype=np.float64)
    except np.linalg.LinAlgError:
        bad = [i for i in range(a.shape[0]) if np.linalg.eigvalsh(a[i])[0] <= 0][:1]
        raise ValueError(f"{what} is singular at step {bad[0] if bad else '?'}; {remedy}") from None


def solve_psd(a: FloatArray, b: FloatArray, what: str, remedy: str) -> FloatArray:
    """``a^{-1} b`` for a batch ``(n, m, m)`` of SPD matrices, by Cholesky (:func:`cholesky`)."""
    c = cholesky(a, what, remedy)
    return tri_solve(c, tri_solve(c, b), transpose=True)


def inverse_cholesky_lower(a: FloatArray) -> FloatArray | None:
    """``L^-1`` for the lower Cholesky factor ``L`` of one small SPD matrix, or None if not PD.

    LAPACK ``potrf`` then ``trtri``, called directly (scipy's ``cho_factor`` wrapper costs more
    than the factorisation for the few rows of a via-point). Solves then are matrix products
    with ``L^-1``, not ``trtrs``: OpenBLAS runs a triangular solve with a thin right-hand side
    (a few rows, tens of columns) on all its threads, which costs milliseconds instead of
    microseconds whenever another process holds a core (OpenBLAS issue #536). The upper
    triangle of the result is zero.
    """
    c, info = lapack.dpotrf(a, lower=1, clean=1)
    if info != 0:
        return None
    li, info = lapack.dtrtri(c, lower=1)
    return None if info != 0 else np.asarray(li)


def eigvalsh_small(a: FloatArray) -> FloatArray:
    """Ascending eigenvalues of one symmetric matrix (lower triangle) by LAPACK ``syevd``."""
    w, _, info = lapack.dsyevd(a, compute_v=0, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"eigenvalues did not converge (LAPACK info={info})")
    return np.asarray(w)


def min_eig_above(a: FloatArray, floor: float) -> bool:
    """Whether the smallest eigenvalue of one small symmetric matrix ``a`` (lower triangle)
    exceeds ``floor``, to round-off: whether ``a - floor I`` has a Cholesky factor (LAPACK
    ``potrf``, a fraction of :func:`eigh_small`'s cost)."""
    shifted = a.copy()
    shifted.flat[:: a.shape[0] + 1] -= floor
    return int(lapack.dpotrf(shifted, lower=1, overwrite_a=1)[1]) == 0


def eigh_small(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Ascending eigenvalues and eigenvectors (columns) of one small symmetric matrix (lower
    triangle) by LAPACK ``syevd``, called directly: ``numpy.linalg.eigh``'s wrapper costs
    several times the decomposition of a matrix of a few rows."""
    w, v, info = lapack.dsyevd(a, compute_v=1, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"eigenvalues did not converge (LAPACK info={info})")
    return np.asarray(w), np.asarray(v)
