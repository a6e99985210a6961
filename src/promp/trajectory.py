"""Time-indexed trajectory distributions, and time-varying blending of them (seed eq. 13-15).

A :class:`TrajectoryDistribution` holds, at ``n_steps`` times, the Gaussian over the state
``y_t = [q_1..q_D, qd_1..qd_D]``: ``mean (n_steps, 2D)`` (or ``(n_batch, n_steps, 2D)`` for a
batched primitive) and ``cov (n_steps, 2D, 2D)``. For the feedback controller it can also carry
the one-step cross-covariance ``Cov(y_t, y_{t+1})`` and the time derivatives of the mean and the
covariance.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import InitVar, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import check_array, check_increasing
from .gaussian import symmetrize

FloatArray = NDArray[np.float64]


def _frozen(a: FloatArray | None) -> FloatArray | None:
    if a is None:
        return None
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class TrajectoryDistribution:
    """Per-step Gaussian state distribution of a movement.

    Attributes
    ----------
    t : (n_steps,) times in seconds.
    mean : (n_steps, 2D) or batched (n_batch, n_steps, 2D); state order [q, qd].
    cov : (n_steps, 2D, 2D) joint position/velocity covariance across all DoFs (seed eq. 5).
    cross_cov : (n_steps - 1, 2D, 2D) or None; ``Cov(y_t, y_{t+1})``.
    mean_dot, cov_dot : time derivatives of ``mean`` and ``cov``, or None.
    rate_cov : (n_steps, 2D, 2D) or None; ``Cov(dy_t/dt, y_t)`` (so ``cov_dot = R + R^T``).
        Known for primitives; a blend carries only ``cov_dot``.
    observation_noise : (2D,) or None; variances of the observation noise on [q, qd], used by
        the controller to regularise near-singular covariances.

    Raises
    ------
    ValueError
        Wrong shapes, non-finite values, times that do not increase, or step covariances that
        are not symmetric PSD (up to round-off of the largest entry).

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 5)
    >>> d = promp.TrajectoryDistribution(t, np.zeros((5, 2)), np.tile(np.eye(2), (5, 1, 1)))
    >>> d.n_dofs, d.position_std[:, 0]
    (1, array([1., 1., 1., 1., 1.]))
    """

    t: FloatArray
    mean: FloatArray
    cov: FloatArray
    cross_cov: FloatArray | None = None
    mean_dot: FloatArray | None = None
    cov_dot: FloatArray | None = None
    observation_noise: FloatArray | None = None
    rate_cov: FloatArray | None = None
    _validate: InitVar[bool] = True

    def __post_init__(self, _validate: bool = True) -> None:
        t = check_array(self.t, "t", ndim=1)
        if _validate:  # results of ProMP.trajectory and blend are valid by construction
            check_increasing(t, "t")
        n = t.shape[0]
        cov = check_array(self.cov, "cov", ndim=3)
        if cov.shape[0] != n or cov.shape[1] != cov.shape[2] or cov.shape[1] % 2:
            raise ValueError(f"`cov` must have shape ({n}, 2D, 2D), got {cov.shape}")
        s = cov.shape[1]
        mean = check_array(self.mean, "mean", ndim=(2, 3))
        if mean.shape[-2:] != (n, s):
            raise ValueError(f"`mean` must have shape (..., {n}, {s}), got {mean.shape}")
        for name, shape in (
            ("cross_cov", (n - 1, s, s)),
            ("mean_dot", mean.shape),
            ("cov_dot", (n, s, s)),
            ("observation_noise", (s,)),
            ("rate_cov", (n, s, s)),
        ):
            v = getattr(self, name)
            if v is not None:
                v = check_array(v, name, allow_empty=True)
                if v.shape != shape:
                    raise ValueError(f"`{name}` must have shape {shape}, got {v.shape}")
                if _validate and name == "observation_noise" and np.any(v < 0):
                    raise ValueError(f"`observation_noise` variances must be >= 0, got {v.min()!r}")
                object.__setattr__(self, name, _frozen(v))
        if _validate:
            _check_step_covariances(cov)
        object.__setattr__(self, "t", _frozen(t))
        object.__setattr__(self, "mean", _frozen(mean))
        object.__setattr__(self, "cov", _frozen(symmetrize(cov)))

    # ----------------------------------------------------------------- shapes and views
    @property
    def n_steps(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_dofs(self) -> int:
        return int(self.cov.shape[1] // 2)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return tuple(self.mean.shape[:-2])

    @property
    def position_mean(self) -> FloatArray:
        """(..., n_steps, D)"""
        return self.mean[..., : self.n_dofs]

    @property
    def velocity_mean(self) -> FloatArray:
        """(..., n_steps, D)"""
        return self.mean[..., self.n_dofs :]

    def _std(self, sl: slice) -> FloatArray:
        var = np.diagonal(self.cov, axis1=1, axis2=2)[:, sl]
        return np.sqrt(np.maximum(var, 0.0))  # round-off negatives at exact via-points

    @property
    def position_std(self) -> FloatArray:
        """(n_steps, D)"""
        return self._std(slice(0, self.n_dofs))

    @property
    def velocity_std(self) -> FloatArray:
        """(n_steps, D)"""
        return self._std(slice(self.n_dofs, None))

    @property
    def position_cov(self) -> FloatArray:
        """(n_steps, D, D) per-step position covariance."""
        d = self.n_dofs
        return self.cov[:, :d, :d]

    @property
    def dt(self) -> FloatArray:
        return np.diff(self.t)


def _check_step_covariances(cov: FloatArray) -> None:
    """Every step's covariance symmetric PSD, round-off judged against the largest entry."""
    scale = max(float(np.max(np.abs(cov))), 1e-300)
    asym = np.max(np.abs(cov - np.swapaxes(cov, 1, 2)), axis=(1, 2))
    if asym.max() > 1e-8 * scale:
        i = int(np.argmax(asym))
        raise ValueError(
            f"`cov` must be symmetric at every step, got max |C - C^T| = {asym[i]:.3g} at step {i}"
        )
    ev = np.linalg.eigvalsh(symmetrize(cov))[:, 0]
    if ev.min() < -1e-9 * scale:
        i = int(np.argmin(ev))
        raise ValueError(
            "`cov` must be positive semi-definite at every step, got smallest eigenvalue "
            f"{ev[i]:.3g} at step {i}"
        )


def _activation_array(
    activations: ArrayLike | Callable[[FloatArray], ArrayLike], t: FloatArray, p: int
) -> tuple[FloatArray, FloatArray]:
    """Activations ``(n_steps, p)`` and their time derivative."""
    if callable(activations):
        a = check_array(activations(t), "activations(t)", shape=(t.shape[0], p))
        span = float(t[-1] - t[0]) if t.shape[0] > 1 else 1.0
        h = 1e-6 * max(span, 1e-3)
        ap = check_array(activations(t + h), "activations(t)", shape=(t.shape[0], p))
        am = check_array(activations(t - h), "activations(t)", shape=(t.shape[0], p))
        da = (ap - am) / (2 * h)
    else:
        a = check_array(activations, "activations", shape=(t.shape[0], p))
        da = np.gradient(a, t, axis=0) if t.shape[0] > 1 else np.zeros_like(a)
    if np.any(a < 0):
        raise ValueError(f"`activations` must be >= 0, got minimum {a.min()!r}")
    dead = np.flatnonzero(a.sum(axis=1) <= 0)
    if dead.size:
        raise ValueError(
            f"`activations` must not all be zero at any step; all zero at t={t[dead[0]]!r} "
            f"({dead.size} step(s))"
        )
    return a, da


class ReachabilityWarning(UserWarning):
    """A distribution the double integrator cannot follow at some steps; the warning names them.

    Raised by :func:`blend` where the blended positions move faster than the blended velocity
    variance allows, and by :meth:`promp.FeedbackController.from_trajectory` where the closed
    loop is expected to miss the desired variance. The message gives the steps and the size of
    the shortfall.
    """


def _sym_factor(
    cov: FloatArray, sc: FloatArray, *, inverse: bool = False
) -> FloatArray | tuple[FloatArray, FloatArray]:
    """Square roots ``L = D S^(1/2)`` (``L L^T = cov``) of a batch of PSD matrices, ``S`` the
    covariance in units of each component's scale ``D = diag(sc)``, and the pseudo-inverses.

    Eigenvalues of ``S`` at most ``1e-12`` of its largest, or below ``1e-15`` (round-off of an
    exact zero: a deterministic start or an exact via-point), count as zero.
    """
    w, u = np.linalg.eigh(symmetrize(cov / np.outer(sc, sc)))
    live = w > np.maximum(1e-12 * np.max(w, axis=-1, keepdims=True), _FLOOR)
    sq = np.sqrt(np.where(live, w, 0.0))
    ut = np.swapaxes(u, -1, -2)
    lf = sc[:, None] * ((u * sq[..., None, :]) @ ut)
    if not inverse:
        return lf
    inv = np.where(live, 1.0 / np.where(live, sq, 1.0), 0.0)
    return lf, ((u * inv[..., None, :]) @ ut) / sc


def _pinv_psd(a: FloatArray, sc: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Pseudo-inverses of a batch of PSD matrices (in units of ``sc``) and the projectors
    along their ranges onto their null spaces (same thresholds as :func:`_sym_factor`)."""
    w, u = np.linalg.eigh(symmetrize(a / np.outer(sc, sc)))
    live = w > np.maximum(1e-12 * np.max(w, axis=-1, keepdims=True), _FLOOR)
    inv = np.where(live, 1.0 / np.where(live, w, 1.0), 0.0)
    ut = np.swapaxes(u, -1, -2)
    null = (u * (~live)[..., None, :]) @ ut
    return ((u * inv[..., None, :]) @ ut) / np.outer(sc, sc), sc[:, None] * null / sc


_FLOOR = 1e-15  # scaled variances below this are round-off of an exact zero


def _scales(covs: FloatArray) -> FloatArray:
    """Per-component std scale: the largest std over factors and steps (floored)."""
    var = np.max(np.diagonal(covs, axis1=-2, axis2=-1).reshape(-1, covs.shape[-1]), axis=0)
    return np.sqrt(np.maximum(var, 1e-300 + 1e-12 * float(np.max(var))))


def _whitened_cross(cov: FloatArray, cross: FloatArray, sc: FloatArray) -> FloatArray:
    """``R_t = L_t^+ C_t L_{t+1}^{+T}``, the one-step correlation in whitened coordinates.

    Eigen-based square roots, so directions without variance (exact via-points, a
    deterministic start) get no correlation instead of a failed Cholesky factorisation.
    """
    _, inv = _sym_factor(cov, sc, inverse=True)  # type: ignore[misc]
    return inv[:-1] @ cross @ np.swapaxes(inv[1:], -1, -2)


def _product(
    means: FloatArray, covs: FloatArray, a: FloatArray, sc: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-step products ``prod_i N(mu_i, Sigma_i)^{a_i}`` for covariances singular anywhere.

    Sequential update form (one Kalman update per factor, starting from the most active one),
    ``G = Sigma (Sigma + Sigma_i / a_i)^+``, Joseph-form covariance, so that a zero variance (an
    exact start or via-point) is the exact limit instead of a failed inverse. In a direction
    where two factors both have zero variance the mean is their ``a``-weighted average, the
    limit of equal small variances.

    Returns the mean ``(n, s)``, covariance ``(n, s, s)`` and ``Sigma P_i`` per factor
    ``(p, n, s, s)`` (``P_i = Sigma_i^{-1}``, finite in the limit), for the derivatives.
    """
    p, n, s = means.shape
    steps = np.arange(n)
    eye = np.broadcast_to(np.eye(s), (n, s, s))
    base = np.argmax(a, axis=1)
    tot = a[steps, base]
    mu = means[base, steps].copy()
    sig = covs[base, steps] / tot[:, None, None]
    hh = np.zeros((p, n, s, s))
    hh[base, steps] = eye / tot[:, None, None]
    for i in range(p):  # a handful of factors; steps are vectorised
        on = base != i
        ai = np.where(on, a[:, i], 0.0)
        sinv, null = _pinv_psd(ai[:, None, None] * sig + covs[i], sc)
        ghat = sig @ sinv
        share = np.where(on, ai / (tot + ai), 0.0)[:, None, None]
        g = ai[:, None, None] * ghat + share * null
        imk = eye - g
        mu = mu + np.einsum("tij,tj->ti", g, means[i] - mu)
        gs = ghat @ covs[i] @ np.swapaxes(ghat, -1, -2)
        sig = symmetrize(imk @ sig @ np.swapaxes(imk, -1, -2) + ai[:, None, None] * gs)
        hh = imk[None] @ hh
        hh[i] = np.where(on[:, None, None], ghat + null / (tot + ai)[:, None, None], hh[i])
        tot = tot + ai
    return mu, sig, hh


def blend(
    primitives: Sequence[Any],
    t: ArrayLike,
    activations: ArrayLike | Callable[[FloatArray], ArrayLike],
    *,
    kinematics: str = "consistent",
) -> TrajectoryDistribution:
    """Blend trajectory distributions with time-varying activations (seed eq. 13-15).

    At each step ``Sigma_new = (sum_i alpha_i Sigma_i^{-1})^{-1}`` and
    ``mu_new = Sigma_new sum_i alpha_i Sigma_i^{-1} mu_i`` (the seed's eq. 15 prints the inverse
    of ``Sigma_new``; the product of Gaussians has ``Sigma_new`` itself). It is computed in
    sequential-update form, one Kalman update ``G = Sigma (Sigma + Sigma_i / alpha_i)^+`` per
    primitive, so covariances that are singular somewhere (primitives conditioned exactly on
    the robot's start state or on an exact via-point) give the exact limit instead of a failed
    inverse: zero variance where one primitive has none, and in a direction where several have
    none the ``alpha``-weighted average of their means. (At a step that falls exactly on an
    exact via-point the velocity part of ``mean_dot``, an acceleration, is the pseudo-inverse
    value rather than the two-sided limit.)

    The time derivatives of the blended mean and covariance are analytic, given the primitives'
    own derivatives and ``d alpha / dt`` (central differences for a callable, ``np.gradient``
    for an array). The blend defines only per-step marginals; for the controller's one-step
    conditional it carries a substitute cross-covariance: the blended marginals joined by the
    activation-weighted average of the components' whitened one-step correlations
    ``R_i = L_t^{-1} C_i L_{t+1}^{-T}``. A convex combination of contractions is a contraction,
    so the joint of consecutive steps stays PSD, and a blend with a single active primitive
    reproduces that primitive's cross-covariance exactly. (Where no primitive is active at both
    of two consecutive steps, a hard switch, those steps are taken as uncorrelated.)

    Kinematics: eq. 14-15 applied to the full state ``[q, qd]`` give a velocity mean that is
    *not* the time derivative of the blended position mean while the activations change (the
    ``d alpha / dt`` terms are missing), so no plant can follow it: a feedback controller then
    misses the blended positions by several standard deviations during the switch. With
    ``kinematics="consistent"`` (default) the positions are exactly eq. 14-15, and the velocity
    mean and the symmetric part of the position/velocity covariance are replaced by those the
    blended positions imply (``d mu_q / dt`` and ``(d Sigma_qq / dt) / 2``, analytic); the
    velocity covariance stays eq. 14. The derivatives of these replaced moments (the velocity
    part of ``mean_dot`` and ``cov_dot``) are then finite differences (``np.gradient``) on
    ``t``. ``kinematics="per_step"`` returns eq. 14-15 for the whole
    state unchanged. Where the implied ``Cov(q, qd)`` needs more velocity variance than eq. 14
    gives (the positions' variance changes faster than the velocities can carry: activations
    switching fast), the velocity covariance is raised by the least amount that keeps the
    step PSD, and a :class:`ReachabilityWarning` names the steps and the size of the change
    when it exceeds 1 % of the largest velocity variance.

    Parameters
    ----------
    primitives : sequence of ProMP or TrajectoryDistribution
        The primitives (distributions on the same ``t``), all with the same DoFs.
    t : array_like, shape (n_steps,)
        Times in seconds.
    activations : array_like, shape (n_steps, n_primitives), or callable
        Activations ``alpha_i(t) >= 0``, not all zero at any step, or a callable
        ``t -> array``.
    kinematics : {"consistent", "per_step"}, default "consistent"
        See above.

    Returns
    -------
    TrajectoryDistribution
        The blend, with ``cross_cov`` and time derivatives for the controller.

    Raises
    ------
    TypeError
        If ``primitives`` is not a sequence of primitives.
    ValueError
        Empty or batched primitives, mismatched DoFs or grids, bad activations or
        ``kinematics``.

    Warns
    -----
    ReachabilityWarning
        Where consistent kinematics raise the velocity variance by more than 1 %.

    Examples
    --------
    >>> import numpy as np, promp
    >>> b = promp.GaussianBasis(5)
    >>> p1 = promp.ProMP(basis=b, weight_mean=np.zeros(5), weight_cov=np.eye(5), duration=1.0)
    >>> p2 = promp.ProMP(basis=b, weight_mean=np.ones(5), weight_cov=np.eye(5), duration=1.0)
    >>> t = np.linspace(0, 1, 11)
    >>> d = promp.blend([p1, p2], t, np.stack([1 - t, t], axis=1) + 1e-9)
    >>> round(float(d.position_mean[5, 0]), 6)
    0.5
    """
    if isinstance(primitives, (str, bytes)) or not isinstance(primitives, Sequence):
        raise TypeError("`primitives` must be a sequence of ProMP or TrajectoryDistribution")
    if len(primitives) == 0:
        raise ValueError("`primitives` must not be empty")
    tt = np.atleast_1d(check_array(t, "t", ndim=(0, 1)))
    dists = []
    for i, p in enumerate(primitives):
        if isinstance(p, TrajectoryDistribution):
            if p.t.shape != tt.shape or not np.allclose(p.t, tt, rtol=0, atol=1e-12):
                raise ValueError(f"`primitives[{i}].t` must equal `t`")
            dists.append(p)
        elif hasattr(p, "trajectory"):
            dists.append(p.trajectory(tt))
        else:
            raise TypeError(
                f"`primitives[{i}]` must be a ProMP or TrajectoryDistribution, got "
                f"{type(p).__name__}"
            )
        if dists[-1].batch_shape:
            raise ValueError(f"`primitives[{i}]` is batched; blend unbatched primitives")
    d0 = dists[0]
    for i, d in enumerate(dists[1:], 1):
        if d.n_dofs != d0.n_dofs:
            raise ValueError(
                f"`primitives[{i}]` has {d.n_dofs} DoFs, expected {d0.n_dofs} like primitives[0]"
            )
    p = len(dists)
    a, da = _activation_array(activations, tt, p)
    means = np.stack([d.mean for d in dists])
    covs = np.stack([d.cov for d in dists])
    sc = _scales(covs)
    mean, cov, hh = _product(means, covs, a, sc)

    mean_dot = cov_dot = None
    if all(d.mean_dot is not None and d.cov_dot is not None for d in dists):
        # Sigma = (sum_i a_i P_i)^-1, so with Hh_i = Sigma P_i (finite even where Sigma_i is
        # singular): dSigma = sum_i (a_i Hh_i dSigma_i Hh_i^T - a_i' Hh_i Sigma) and
        # dmu = sum_i Hh_i (a_i' (mu_i - mu) + a_i dmu_i - a_i dSigma_i P_i (mu_i - mu)).
        mdots = np.stack([d.mean_dot for d in dists])  # type: ignore[misc]
        cdots = np.stack([d.cov_dot for d in dists])  # type: ignore[misc]
        hht = np.swapaxes(hh, -1, -2)
        cov_dot = symmetrize(
            np.einsum("tp,ptij->tij", a, hh @ cdots @ hht)
            - np.einsum("tp,ptij->tij", da, hh @ cov[None])
        )
        dev = means - mean[None]
        pinv_i, _ = _pinv_psd(covs, sc)
        inner = (
            da.T[:, :, None] * dev
            + a.T[:, :, None] * mdots
            - a.T[:, :, None] * np.einsum("ptij,ptj->pti", cdots @ pinv_i, dev)
        )
        mean_dot = np.einsum("ptij,ptj->ti", hh, inner)

    cross = None
    if tt.shape[0] > 1 and all(d.cross_cov is not None for d in dists):
        w = a[:-1] / a[:-1].sum(axis=1, keepdims=True)
        rs = np.zeros((p,) + cov.shape[:1] + cov.shape[1:])[:, :-1]
        for i, d in enumerate(dists):  # a primitive enters only where it is active
            on = a[:, i] > 0
            pair = on[:-1] & on[1:]
            cc = np.where(pair[:, None, None], d.cross_cov, 0.0)  # type: ignore[arg-type]
            rs[i] = _whitened_cross(d.cov, cc, sc)
            w[~pair, i] = 0.0
        w = w / np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
        r = np.einsum("tp,ptij->tij", w, rs)
        lf = _sym_factor(cov, sc)
        cross = lf[:-1] @ r @ np.swapaxes(lf[1:], -1, -2)  # type: ignore[index]

    noise = None
    if all(d.observation_noise is not None for d in dists):
        noise = np.min(np.stack([d.observation_noise for d in dists]), axis=0)  # type: ignore[misc]
    if kinematics == "consistent":
        if mean_dot is None or cov_dot is None:
            raise ValueError(
                'kinematics="consistent" needs the primitives\' mean_dot and cov_dot; use '
                'kinematics="per_step"'
            )
        mean, cov, cross, mean_dot, cov_dot = _consistent(
            tt, mean, cov, cross, mean_dot, cov_dot, sc
        )
    elif kinematics != "per_step":
        raise ValueError(f"`kinematics` must be 'consistent' or 'per_step', got {kinematics!r}")
    return TrajectoryDistribution(tt, mean, cov, cross, mean_dot, cov_dot, noise, _validate=False)


def _consistent(
    t: FloatArray,
    mean: FloatArray,
    cov: FloatArray,
    cross: FloatArray | None,
    mean_dot: FloatArray,
    cov_dot: FloatArray,
    sc: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray | None, FloatArray, FloatArray]:
    """Velocity moments implied by the blended positions (see :func:`blend`).

    Where the implied ``Cov(q, qd)`` is larger than the blended velocity variance allows
    (positions whose variance changes faster than the velocities can carry, a fast switch), the
    velocity covariance is raised by the least amount that makes the step covariance PSD, and a
    :class:`ReachabilityWarning` names the steps.
    """
    d = mean.shape[-1] // 2
    new_mean = mean.copy()
    new_mean[:, d:] = mean_dot[:, :d]
    s = cov.copy()
    qv = s[:, :d, d:]
    anti = 0.5 * (qv - np.swapaxes(qv, 1, 2))
    block = 0.5 * cov_dot[:, :d, :d] + anti
    s[:, :d, d:] = block
    s[:, d:, :d] = np.swapaxes(block, 1, 2)
    # Schur complement Sigma_vv - C^T Sigma_qq^+ C must be PSD; add its negative part
    qq_inv, _ = _pinv_psd(s[:, :d, :d], sc[:d])
    schur = symmetrize(s[:, d:, d:] - np.swapaxes(block, 1, 2) @ qq_inv @ block)
    ev, vec = np.linalg.eigh(schur)
    neg = np.minimum(ev, 0.0)
    raise_by = -(vec * neg[:, None, :]) @ np.swapaxes(vec, 1, 2)
    vv = np.maximum(np.max(np.diagonal(cov[:, d:, d:], axis1=1, axis2=2), axis=0), 1e-300)
    rel = np.max(np.diagonal(raise_by, axis1=1, axis2=2) / vv, axis=1)
    s[:, d:, d:] += raise_by
    s = symmetrize(s)
    bad = np.flatnonzero(rel > 0.01)
    if bad.size:
        warnings.warn(
            "the blend is not reachable by a double integrator at "
            f"{bad.size} step(s) ({_ranges(bad)}; first at t={t[bad[0]]:.4g} s): its positions "
            "move faster than its velocity variance allows (activations switching too fast); "
            f"the velocity variance is raised there, by up to {100 * rel.max():.3g} % of its "
            "maximum",
            ReachabilityWarning,
            stacklevel=3,
        )
    new_cross = None
    if cross is not None:
        r = _whitened_cross(cov, cross, sc)
        lf = _sym_factor(s, sc)
        new_cross = lf[:-1] @ r @ np.swapaxes(lf[1:], -1, -2)  # type: ignore[index]
    new_mean_dot = mean_dot.copy()
    if t.shape[0] > 1:
        new_mean_dot[:, d:] = np.gradient(mean_dot[:, :d], t, axis=0)
        new_cov_dot = symmetrize(np.gradient(s, t, axis=0))
    else:
        new_cov_dot = cov_dot
    return new_mean, s, new_cross, new_mean_dot, new_cov_dot


def _ranges(steps: NDArray[np.intp]) -> str:
    """``[1, 2, 3, 7]`` -> ``"1-3, 7"`` (at most eight ranges)."""
    out: list[str] = []
    lo = prev = int(steps[0])
    for k in [int(x) for x in steps[1:]] + [-10]:
        if k != prev + 1:
            out.append(f"{lo}-{prev}" if prev > lo else f"{lo}")
            lo = k
        prev = k
    return ", ".join(out[:8]) + (", ..." if len(out) > 8 else "")
