"""Operations on weight distributions: observation rows, conditioning and products (seed eq. 8-12).

Arrays, bases and phases in, arrays out: nothing here knows the :class:`~promp.ProMP` value
(it imports this module, never the other way round). The value's methods
(``condition``, ``condition_on``, ``condition_linear``) and :func:`promp.product` validate
their own arguments, call down into these functions and wrap the result in a new value.

Every conditioning reduces to one linear-Gaussian observation of the weights,
``y = H w + e``, ``e ~ N(0, R)``, solved in one call of :func:`promp.gaussian.condition`. A row
of ``H`` observes ``a^T [q_t, qd_t]`` for a vector ``a`` over the state at a time ``t``:

    H_r = sum_d a_r[d] (e_d (x) psi_t) + a_r[D + d] (e_d (x) dpsi_t/dt)

so via-points (``a`` a unit vector on a DoF's position or velocity) and general linear
observations (:func:`linear_observations`) share one row builder, :func:`state_rows`.
"""

from __future__ import annotations

import functools
import os
import sys
import warnings
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._linalg import freeze, frozen_copy
from ._validation import (
    PlausibilityWarning,
    check_array,
    check_scalar,
    check_sequence,
)
from .basis import Basis
from .phase import Phase

FloatArray = NDArray[np.float64]

PLAUSIBLE_STD = 5.0
"""A via-point farther than this many prior standard deviations from the mean warns."""


# ------------------------------------------------------------------------- via-points
_ZERO = freeze(np.array(0.0))


@dataclass(frozen=True)
class ViaPoint:
    """A desired position and/or velocity at time ``t`` with a desired accuracy (seed eq. 8).

    Parameters
    ----------
    t : float
        Time in seconds.
    position : array_like, optional
        Shape ``(n_selected,)``: targets for the selected DoFs, or ``(n_targets, n_selected)``
        for many targets at once (a batched result).
    velocity : array_like, optional
        Velocity targets, shaped like ``position``.
    position_std : float or array_like, default 0.0
        Scalar or ``(n_selected,)``: desired accuracy (standard deviation); 0 means exact.
    velocity_std : float or array_like, default 0.0
        Scalar or ``(n_selected,)``: the same for the velocity.
    dofs : sequence of int or str, optional
        Which DoFs the targets refer to (indices, or names when the primitive has
        ``dof_names``). Default: all.

    Raises
    ------
    ValueError
        Neither ``position`` nor ``velocity``, non-finite values, or a negative std.

    Examples
    --------
    >>> ViaPoint(0.5, position=[1.0], position_std=0.01).t
    0.5
    """

    t: float
    position: ArrayLike | None = None
    velocity: ArrayLike | None = None
    position_std: ArrayLike = 0.0
    velocity_std: ArrayLike = 0.0
    dofs: Sequence[int | str] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_scalar(self.t, "t"))
        if self.position is None and self.velocity is None:
            raise ValueError("a via-point needs `position` and/or `velocity`")
        for name in ("position", "velocity"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, freeze(check_array(v, name, ndim=(0, 1, 2))))
        for name in ("position_std", "velocity_std"):
            v = getattr(self, name)
            if type(v) in (float, int) and 0.0 <= v <= 1e150:  # the usual case, no numpy
                object.__setattr__(self, name, _ZERO if v == 0 else freeze(np.array(float(v))))
                continue
            s = check_array(v, name, ndim=(0, 1))
            if np.any(s < 0):
                raise ValueError(f"`{name}` must be >= 0, got {s.min()!r}")
            if np.any(s > 1e150):  # its square, the variance, must be finite
                raise ValueError(f"`{name}` must be <= 1e150, got {s.max()!r}")
            object.__setattr__(self, name, freeze(s))
        if self.dofs is not None:
            if isinstance(self.dofs, (str, bytes, int, np.integer)):
                object.__setattr__(self, "dofs", (self.dofs,))
            object.__setattr__(self, "dofs", tuple(self.dofs))  # type: ignore[arg-type]


# ------------------------------------------------------------------------- features
def flush_tiny(a: FloatArray) -> FloatArray:
    """Set entries below ``1e-150 * max|a|`` to zero, in place, and return ``a``.

    Far from its centre a basis function underflows into subnormal numbers, which make every
    later BLAS product several times slower. Entries this small cannot change any sum that
    also holds the matrix's large entries (a double keeps 16 digits), so results are unchanged.
    """
    if a.size:
        m = np.abs(a)
        np.putmask(a, m < 1e-150 * m.max(), 0.0)
    return a


def check_t(t: ArrayLike, basis: Basis, phase: Phase, name: str = "t") -> FloatArray:
    """Times as a 1-D float64 array, within ``[0, duration]`` for a stroke basis (clipped there)."""
    return within_movement(np.atleast_1d(check_array(t, name, ndim=(0, 1))), basis, phase, name)


def within_movement(
    tt: FloatArray, basis: Basis, phase: Phase, name: str = "t", *, increasing: bool = False
) -> FloatArray:
    """Checked times ``tt`` within ``[0, duration]`` for a stroke basis (clipped there).

    ``increasing``: ``tt`` is known to be increasing (checked), so its ends are its range.
    """
    if not basis.periodic:
        dur = phase.duration
        if increasing:
            lo, hi = float(tt[0]), float(tt[-1])
        else:
            lo, hi = float(tt.min()), float(tt.max())
        tol = 1e-9 * dur
        if lo < -tol or hi > dur + tol:
            raise ValueError(
                f"`{name}` must lie within [0, duration={dur:g}] for a stroke "
                f"basis, got range [{lo:g}, {hi:g}]"
            )
        if lo < 0.0 or hi > dur:
            tt = np.clip(tt, 0.0, dur)
    return tt


_CACHE: OrderedDict[tuple[Any, ...], tuple[FloatArray, ...]] = OrderedDict()
_CACHE_BYTES = [0]
_CACHE_MAX_BYTES = 32 << 20  # all grids together
_CACHE_MAX_ENTRY = 4 << 20  # a larger grid is computed each time (its cost dwarfs the basis')


def _compute_features(basis: Basis, phase: Phase, tt: FloatArray, order: int) -> list[FloatArray]:
    z = phase.z(tt)
    out = [flush_tiny(basis(z, 0))]
    if order >= 1:
        dz = phase.dz(tt)
        b1 = basis(z, 1)
        out.append(flush_tiny(b1 * dz[:, None]))
        if order >= 2:
            ddz = phase.ddz(tt)
            out.append(flush_tiny(basis(z, 2) * (dz * dz)[:, None] + b1 * ddz[:, None]))
    return out


def _cached(key: tuple[Any, ...], make: Any) -> tuple[FloatArray, ...]:
    """``make()`` (a tuple of arrays, frozen here) memoised under ``key`` in the LRU."""
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    out = tuple(freeze(a) for a in make())
    size = sum(a.nbytes for a in out)
    if size <= _CACHE_MAX_ENTRY:
        _CACHE[key] = out
        _CACHE_BYTES[0] += size
        while _CACHE_BYTES[0] > _CACHE_MAX_BYTES:
            _, old = _CACHE.popitem(last=False)
            _CACHE_BYTES[0] -= sum(a.nbytes for a in old)
    return out


def features(basis: Basis, phase: Phase, tt: FloatArray, order: int) -> tuple[FloatArray, ...]:
    """Basis values and their first ``order`` *time* derivatives at checked times ``tt``.

    Each is ``(n_steps, n_basis)`` and read-only. Results are cached per (basis, phase, time
    grid) in a small LRU (at most 32 MB in all), since the same grid is asked for again and
    again (a controller loop, re-conditioning online); values are immutable, so a cached
    entry can never go stale.
    """
    key = ("features", basis, phase, order, tt.shape[0], tt.tobytes())
    return _cached(key, lambda: _compute_features(basis, phase, tt, order))


def state_features(basis: Basis, phase: Phase, tt: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``B = [psi; dpsi/dt]`` and ``dB/dt`` per step, each ``(n_steps, 2, n_basis)``, cached.

    ``B_t`` maps one DoF's weights to its ``[q_t, qd_t]``; the trajectory moments contract it
    with the weight distribution.
    """

    def make() -> tuple[FloatArray, FloatArray]:
        p0, p1, p2 = features(basis, phase, tt, 2)
        return np.stack([p0, p1], axis=1), np.stack([p1, p2], axis=1)

    b, db = _cached(("state", basis, phase, tt.shape[0], tt.tobytes()), make)
    return b, db


def moment_features(basis: Basis, phase: Phase, tt: FloatArray) -> FloatArray:
    """``[psi_t, dpsi_t, ddpsi_t, psi_{t+1}, dpsi_{t+1}]`` per step, ``(n_steps, 5, n_basis)``.

    Time derivatives; the last step's ``t+1`` rows are zero. Rows 0-1 are ``B_t``, rows 1-2
    ``dB_t/dt`` and rows 3-4 ``B_{t+1}``: the right-hand sides of all three per-step
    contractions of the trajectory moments, for one batched product. Cached like
    :func:`state_features`.
    """

    def make() -> tuple[FloatArray]:
        p0, p1, p2 = features(basis, phase, tt, 2)
        out = np.zeros((tt.shape[0], 5, p0.shape[1]))
        out[:, 0], out[:, 1], out[:, 2] = p0, p1, p2
        out[:-1, 3], out[:-1, 4] = p0[1:], p1[1:]
        return (out,)

    (r,) = _cached(("moments", basis, phase, tt.shape[0], tt.tobytes()), make)
    return r


# ------------------------------------------------------------------------- observation rows
class Observations(NamedTuple):
    """A linear-Gaussian observation ``value = rows @ w + e``, ``e ~ N(0, noise)``.

    ``rows (m, n_weights)``, ``value (..., m)`` (leading batch dimensions for many targets),
    ``noise (m, m)``; ``labels`` names each row for messages (``"via_points[0] at t=0.5, DoF
    1 position"``).
    """

    rows: FloatArray
    value: FloatArray
    noise: FloatArray
    labels: Sequence[str]
    key: Any = None
    """Hashable identity of ``rows`` and ``noise`` (not ``value``), or None: observations
    with equal keys share their update's gain and posterior covariance (see :func:`condition`)."""


def state_rows(p0: FloatArray, p1: FloatArray, matrix: FloatArray) -> FloatArray:
    """Weight-space rows ``(m, D * K)`` observing ``matrix[r] @ [q_t, qd_t]`` at row ``r``'s time.

    ``p0``, ``p1`` are ``(m, K)``: basis values and time derivatives at each row's time;
    ``matrix`` is ``(m, 2D)``.
    """
    m, k = p0.shape
    d = matrix.shape[1] // 2
    h = matrix[:, :d, None] * p0[:, None, :] + matrix[:, d:, None] * p1[:, None, :]
    return h.reshape(m, d * k)


def dof_index(
    dofs: Sequence[int | str] | None, n_dofs: int, dof_names: tuple[str, ...] | None, name: str
) -> NDArray[np.intp]:
    """Indices of the named or numbered DoFs (all when ``dofs`` is None), checked distinct."""
    if dofs is None:
        return np.arange(n_dofs)
    out = []
    for j in dofs:
        if isinstance(j, str):
            if dof_names is None or j not in dof_names:
                raise ValueError(f"`{name}`: unknown DoF name {j!r}; names: {dof_names}")
            out.append(dof_names.index(j))
        elif isinstance(j, (int, np.integer)) and not isinstance(j, bool):
            if not -n_dofs <= j < n_dofs:
                raise ValueError(f"`{name}`: DoF index {j} out of range for {n_dofs}")
            out.append(int(j) % n_dofs)
        else:
            raise TypeError(f"`{name}` entries must be int or str, got {type(j).__name__}")
    idx = np.array(out, dtype=np.intp)
    if idx.size == 0 or np.unique(idx).size != idx.size:
        raise ValueError(f"`{name}` must name distinct DoFs, got {list(dofs)}")
    return idx


def via_point_observations(
    via_points: Any,
    basis: Basis,
    phase: Phase,
    n_dofs: int,
    dof_names: tuple[str, ...] | None,
    batch_shape: tuple[int, ...],
) -> tuple[Observations, tuple[ViaPoint, ...]]:
    """Validate via-points and turn them into one :class:`Observations` (one row per target).

    A via-point's targets are unit rows on the selected DoFs' positions or velocities of the
    state at its time; all go through :func:`state_rows` in one call.
    """
    if isinstance(via_points, ViaPoint):
        vps: tuple[ViaPoint, ...] = (via_points,)
    else:
        vps = tuple(check_sequence(via_points, "via_points"))
    ts: list[float] = []
    mats: list[NDArray[np.intp]] = []
    ys, labels, signature = [], [], []
    var: list[FloatArray | None] = []
    exact = True
    batch: tuple[int, ...] = ()
    for i, vp in enumerate(vps):
        if not isinstance(vp, ViaPoint):
            raise TypeError(f"`via_points[{i}]` must be a ViaPoint, got {type(vp).__name__}")
        t = _check_time(vp.t, basis, phase, i)
        idx = (
            _all_dofs(n_dofs)
            if vp.dofs is None
            else dof_index(vp.dofs, n_dofs, dof_names, f"via_points[{i}].dofs")
        )
        for kind, offset, target, std in (
            ("position", 0, vp.position, vp.position_std),
            ("velocity", n_dofs, vp.velocity, vp.velocity_std),
        ):
            if target is None:
                continue
            tgt = np.asarray(target)
            if tgt.ndim == 0:
                tgt = tgt[None]
            if tgt.shape[-1] != idx.size:
                raise ValueError(
                    f"`via_points[{i}].{kind}` must have {idx.size} value(s) (one per "
                    f"selected DoF), got shape {tgt.shape}"
                )
            if tgt.ndim == 2:
                if batch and batch != tgt.shape[:1]:
                    raise ValueError("batched targets must share one batch size")
                batch = tgt.shape[:1]
            signature.append((t, offset, vp.dofs))
            labels.append((i, vp.t, idx, kind))
            if std is _ZERO:  # exact (the shared zero of ViaPoint): no variances to build
                mats.append(offset + idx)
                ts.append(t)
                ys.append(tgt)
                var.append(None)
                continue
            sd = np.asarray(std)  # validated by ViaPoint: >= 0, finite, 0-d or 1-d
            if sd.ndim == 0:
                sd = sd.reshape(1).repeat(idx.size)
            elif sd.shape != (idx.size,):
                raise ValueError(
                    f"`via_points[{i}].{kind}_std` must be a scalar or have length {idx.size}, "
                    f"got shape {sd.shape}"
                )
            mats.append(offset + idx)
            ts.append(t)
            ys.append(tgt)
            var.append(sd * sd)
            exact = False
    if batch and batch_shape and batch != batch_shape:
        raise ValueError(
            f"batched targets ({batch[0]}) must match the primitive's batch ({batch_shape[0]})"
        )
    # rows depend on the times and the selected state components only (names resolved by
    # dof_names, part of the key)
    key = ("via rows", basis, phase, n_dofs, dof_names, tuple(signature))
    (rows,) = _cached(key, lambda: (_unit_rows(basis, phase, n_dofs, ts, mats),))
    one = len(ts) == 1
    if one and ys[0].ndim == len(batch) + 1:
        value = ys[0]
    else:
        value = np.concatenate([np.broadcast_to(y, batch + y.shape[-1:]) for y in ys], axis=-1)
    m = rows.shape[0]
    if m <= 64 and exact:  # all exact: a shared read-only zero matrix
        noise = _zero_noise(m)
    else:
        v = np.concatenate(
            [np.zeros(c.size) if s is None else s for s, c in zip(var, mats, strict=True)]
        )
        noise = np.zeros((m, m))
        noise.flat[:: m + 1] = v
    gain_key = (key, None if exact else tuple(float(x) for x in np.diagonal(noise)))
    return Observations(rows, value, noise, _LazyLabels(labels, dof_names), gain_key), vps


@functools.lru_cache(maxsize=64)
def _all_dofs(n_dofs: int) -> NDArray[np.intp]:
    """A read-only ``arange(n_dofs)`` (the DoFs of a via-point without ``dofs``), shared."""
    idx = np.arange(n_dofs, dtype=np.intp)
    idx.setflags(write=False)
    return idx


@functools.lru_cache(maxsize=64)
def _zero_noise(m: int) -> FloatArray:
    """A read-only ``(m, m)`` zero matrix (the noise of exact via-points), shared."""
    return freeze(np.zeros((m, m)))


class _LazyLabels(Sequence[str]):
    """Row names for messages, built only when a message needs one (not per call)."""

    def __init__(self, parts: list[tuple[int, float, NDArray[np.intp], str]], names: Any) -> None:
        self._parts, self._names = parts, names

    def __getitem__(self, i: Any) -> Any:
        out = [
            f"via_points[{k}] at t={t:g}, DoF {_dof_label(j, self._names)} {kind}"
            for k, t, idx, kind in self._parts
            for j in idx
        ]
        return out[i]

    def __len__(self) -> int:
        return sum(idx.size for _, _, idx, _ in self._parts)


class _RowLabels(Sequence[str]):
    """Names of the rows of :func:`linear_observations`, made on demand."""

    def __init__(self, tt: FloatArray, n_obs: int) -> None:
        self._tt, self._n = tt, n_obs

    def __getitem__(self, i: Any) -> Any:
        if not isinstance(i, (int, np.integer)):
            return [self[j] for j in range(len(self))[i]]
        return f"row {int(i) % self._n} of `matrix` at t={self._tt[int(i) // self._n]:g}"

    def __len__(self) -> int:
        return self._tt.shape[0] * self._n


def _check_time(t: float, basis: Basis, phase: Phase, i: int) -> float:
    """:func:`check_t` for the checked float time of ``via_points[i]``, without arrays."""
    if basis.periodic:
        return t
    dur = phase.duration
    if t < -1e-9 * dur or t > dur + 1e-9 * dur:
        raise ValueError(
            f"`via_points[{i}].t` must lie within [0, duration={dur:g}] for a stroke basis, got "
            "range "
            f"[{t:g}, {t:g}]"
        )
    return min(max(t, 0.0), dur)


def _unit_rows(
    basis: Basis, phase: Phase, n_dofs: int, ts: list[float], cols: list[NDArray[np.intp]]
) -> FloatArray:
    """Rows observing state components ``cols[i]`` at times ``ts[i]``, via :func:`state_rows`."""
    m = sum(c.size for c in cols)
    a = np.zeros((m, 2 * n_dofs))
    a[np.arange(m), np.concatenate(cols)] = 1.0
    tt = np.concatenate([np.full(c.size, t) for t, c in zip(ts, cols, strict=True)])
    p0, p1 = _row_features(basis, phase, tt)
    return state_rows(p0, p1, a)


def _dof_label(j: int, dof_names: tuple[str, ...] | None) -> str:
    return f"{int(j)} ({dof_names[j]!r})" if dof_names else str(int(j))


def _row_features(basis: Basis, phase: Phase, tt: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Features at each row's time: one basis call for the distinct times, then gathered."""
    if tt[0] == tt[-1] and (tt.shape[0] < 3 or bool((tt == tt[0]).all())):  # one time
        p0, p1 = features(basis, phase, tt[:1], 1)
        if tt.shape[0] == 1:
            return p0, p1
        return np.repeat(p0, tt.shape[0], axis=0), np.repeat(p1, tt.shape[0], axis=0)
    uniq, inv = np.unique(tt, return_inverse=True)
    p0, p1 = features(basis, phase, uniq, 1)
    if uniq.shape[0] == tt.shape[0] and np.array_equal(uniq, tt):
        return p0, p1
    return p0[inv], p1[inv]


def linear_observations(
    t: ArrayLike,
    matrix: ArrayLike,
    value: ArrayLike,
    cov: ArrayLike,
    basis: Basis,
    phase: Phase,
    n_dofs: int,
) -> Observations:
    """Validate ``matrix @ [q_t, qd_t] ~ N(value, cov)`` at one or more times; see
    :meth:`promp.ProMP.condition_linear` for the shapes."""
    tt = check_t(t, basis, phase, "t")
    n_t, s = tt.shape[0], 2 * n_dofs
    a = check_array(matrix, "matrix", ndim=(2, 3))
    if a.shape[-1] != s:
        raise ValueError(
            f"`matrix` must have {s} columns (the state [q, qd] of {n_dofs} DoF(s)), got shape "
            f"{a.shape}"
        )
    if a.ndim == 3 and a.shape[0] != n_t:
        raise ValueError(
            f"`matrix` of shape (n_times, n_obs, {s}) must have n_times = {n_t} (one per time), "
            f"got shape {a.shape}"
        )
    n_obs = a.shape[-2]
    if n_obs == 0:
        raise ValueError(f"`matrix` must have at least one row, got shape {a.shape}")
    a = np.broadcast_to(a, (n_t, n_obs, s))
    y = check_array(value, "value", ndim=(1, 2))
    if y.shape[-1] != n_obs or (y.ndim == 2 and y.shape[0] != n_t):
        raise ValueError(
            f"`value` must have shape ({n_obs},) or ({n_t}, {n_obs}) (one per row of `matrix` "
            f"at each time), got {y.shape}"
        )
    y = np.broadcast_to(y, (n_t, n_obs))
    c = check_array(cov, "cov", ndim=(2, 3))
    if c.shape[-2:] != (n_obs, n_obs) or (c.ndim == 3 and c.shape[0] != n_t):
        raise ValueError(
            f"`cov` must have shape ({n_obs}, {n_obs}) or ({n_t}, {n_obs}, {n_obs}), got {c.shape}"
        )
    c = np.broadcast_to(c, (n_t, n_obs, n_obs))
    diag = np.diagonal(c, axis1=1, axis2=2)
    if np.count_nonzero(c) == np.count_nonzero(diag):  # diagonal, e.g. task-space rows:
        scale = np.maximum(np.abs(diag).max(axis=1), 1e-300)  # symmetric, and the eigenvalues
        ev = diag.min(axis=1)  # are on the diagonal
    else:
        scale = np.maximum(np.max(np.abs(c), axis=(1, 2)), 1e-300)
        asym = np.max(np.abs(c - np.swapaxes(c, 1, 2)), axis=(1, 2))
        if np.any(asym > 1e-8 * scale):
            i = int(np.argmax(asym / scale))
            raise ValueError(
                f"`cov` must be symmetric, got max |C - C^T| = {asym[i]:.3g} at time {i}"
            )
        c = 0.5 * (c + np.swapaxes(c, 1, 2))
        ev = np.linalg.eigvalsh(c)[:, 0]
    if np.any(ev < -1e-9 * scale):
        i = int(np.argmin(ev / scale))
        raise ValueError(
            f"`cov` must be positive semi-definite, got smallest eigenvalue {ev[i]:.3g} at time {i}"
        )
    if np.max(np.diagonal(c, axis1=1, axis2=2)) > 1e300:
        raise ValueError("`cov` must be <= 1e300 (its entries are variances)")
    return linear_rows(tt, a, y, c, basis, phase)


def linear_rows(
    tt: FloatArray, a: FloatArray, y: FloatArray, c: FloatArray, basis: Basis, phase: Phase
) -> Observations:
    """The observations of :func:`linear_observations` from arrays it has checked (or that
    promp made itself): times ``tt (n_t,)`` within the movement, rows ``a (n_t, n_obs, 2D)``,
    values ``y (n_t, n_obs)``, covariances ``c (n_t, n_obs, n_obs)``."""
    n_t, n_obs, s = a.shape
    tr = np.repeat(tt, n_obs)
    p0, p1 = _row_features(basis, phase, tr)
    rows = state_rows(p0, p1, a.reshape(n_t * n_obs, s))
    noise = np.zeros((n_t, n_obs, n_t, n_obs))
    ii = np.arange(n_t)
    noise[ii, :, ii, :] = c
    labels = _RowLabels(tt, n_obs)
    return Observations(rows, y.reshape(-1), noise.reshape(n_t * n_obs, -1), labels)


# ------------------------------------------------------------------------- conditioning
GAIN_CACHE_ENTRIES = 4
"""Updates a primitive keeps for reuse (see :func:`condition`)."""
GAIN_CACHE_MAX_WEIGHTS = 1024
"""Primitives with more weights keep none (an entry holds an ``(n, n)`` covariance)."""


def condition(
    mean: FloatArray,
    cov: FloatArray,
    obs: Observations,
    name: str,
    *,
    cache: dict[Any, gaussian.UpdateParts] | None = None,
    warn: bool = True,
) -> gaussian.Gaussian:
    """Posterior of the weights after ``obs`` (one solve), read-only arrays; warns when implausible.

    A row whose target lies more than :data:`PLAUSIBLE_STD` standard deviations from the
    prior's prediction (prior variance plus the row's own noise) raises a
    :class:`~promp.PlausibilityWarning` naming it (unless not ``warn``: a caller that judges
    plausibility in its own terms); the posterior is returned all the same.

    ``cache`` (a primitive's own dict, for its ``cov``) keeps the target-independent part of
    the update (gain, posterior covariance, null directions) under ``obs.key``, for at most
    :data:`GAIN_CACHE_ENTRIES` keys: conditioning the same primitive at the same times, on
    the same DoFs with the same accuracy, on a new target (online goal adaptation) then costs
    two products. The covariance is then shared, read-only, between the results.
    """
    store = cache if obs.key is not None and cov.shape[0] <= GAIN_CACHE_MAX_WEIGHTS else None
    parts = None if store is None else store.get(obs.key)
    try:
        if parts is None:
            parts = gaussian.update_parts(cov, obs.rows, obs.noise)
            freeze(parts.cov)
            if store is not None:
                if len(store) >= GAIN_CACHE_ENTRIES:  # forget the oldest
                    store.pop(next(iter(store), None), None)
                store[obs.key] = parts
        new_mean, innov = gaussian.apply_update(parts, mean, obs.rows, obs.value)
    except gaussian.ConditioningError as exc:
        raise gaussian.ConditioningError(f"`{name}`: {exc}") from None
    if warn:  # after the solve: an error, if any, says more
        _warn_implausible(innov, parts.var, obs.labels)
    return gaussian.Gaussian(freeze(new_mean), parts.cov)


def _warn_implausible(innov: FloatArray, var: FloatArray, labels: Sequence[str]) -> None:
    m = var.shape[0]
    sq = innov * innov
    dev2 = sq if sq.ndim == 1 else np.maximum.reduce(sq.reshape(-1, m), 0)
    # the cheap screen (squares, no division): nothing beyond PLAUSIBLE_STD, the usual case
    if not np.logical_or.reduce(dev2 > (PLAUSIBLE_STD * PLAUSIBLE_STD * 0.9999999) * var):
        return
    dev = np.abs(innov).reshape(-1, m).max(axis=0)
    z = np.zeros(m)  # zero variance: the solve decides (an exact contradiction or none)
    np.divide(dev, np.sqrt(np.maximum(var, 0.0)), out=z, where=var > 0)
    if not (z > PLAUSIBLE_STD).any():
        return
    bad = np.flatnonzero(z > PLAUSIBLE_STD)
    if bad.size:
        i = int(bad[np.argmax(z[bad])])
        more = f" (and {bad.size - 1} more)" if bad.size > 1 else ""
        warnings.warn(
            f"{labels[i]} lies {z[i]:.3g} prior standard deviations from the primitive's "
            f"mean (more than {PLAUSIBLE_STD:g}){more}; the result is valid but probably not what "
            "was meant: check the units, the time and the DoF",
            PlausibilityWarning,
            stacklevel=_user_stacklevel(),
        )


def _user_stacklevel() -> int:
    """The ``stacklevel`` of the first frame outside the promp package (the user's call)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(here):
        frame, level = frame.f_back, level + 1  # type: ignore[assignment]
    return level


# ------------------------------------------------------------------------- products
def product(
    means: Sequence[FloatArray],
    covs: Sequence[FloatArray],
    noises: Sequence[FloatArray | None],
    alpha: FloatArray,
) -> tuple[gaussian.Gaussian, FloatArray | None]:
    """Weight product (covariance form, :func:`promp.gaussian.product`) and the combined noise.

    The observation noise of the product combines as precisions,
    ``sigma^-2 = sum_i alpha_i sigma_i^-2`` (None unless every factor has one).
    """
    g = gaussian.product(list(means), list(covs), alpha)
    noise = None
    if all(n is not None for n in noises):
        with np.errstate(divide="ignore"):  # a zero noise: infinite precision, zero noise
            prec = np.zeros_like(np.asarray(noises[0]))
            for a, n in zip(alpha, noises, strict=True):
                if a > 0:
                    prec = prec + a / np.asarray(n) ** 2
            noise = frozen_copy(np.sqrt(1.0 / prec))
    return gaussian.Gaussian(freeze(g.mean), freeze(g.cov)), noise
