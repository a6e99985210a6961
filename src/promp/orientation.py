"""Orientation ProMPs: distributions over trajectories of unit quaternions (on S^3).

A Gaussian over quaternion components leaves the unit sphere. Here (after Rozo and Dave,
"Orientation Probabilistic Movement Primitives on Riemannian Manifolds", CoRL 2021) a
trajectory distribution is

    q(t) = exp(v(t)) * m(t),      v(t) = Psi_t w,   w ~ N(mu_w, Sigma_w),

with a smooth *mean trajectory on the sphere* ``m(t) = exp(Psi_t a) * r`` (a reference
quaternion ``r`` and mean weights ``a`` in its tangent space) and a Gaussian over weights of the
deviation ``v(t)``, a world-frame rotation vector in the tangent space at ``m(t)``
(:mod:`promp.kinematics` conventions: ``[w, x, y, z]``, left perturbation). The deviation is an
ordinary 3-DoF :class:`promp.ProMP`, so learning (EM), conditioning and sampling are those of
the joint-space primitives, and every sample is a unit quaternion by construction.

* Fitting: demonstrations are normalised (a zero quaternion is an error), then ``r`` is their
  intrinsic (Karcher) mean and ``a`` is fitted by iterated least squares so that the smoothed
  tangent residuals ``log(q * conj(m))`` vanish (the mean trajectory is a smoothed intrinsic
  mean). Every logarithm chooses the hemisphere (``w >= 0``), so demonstrations with sign flips
  give the same model: the double cover is handled.
* Tangent spaces at different points are identified by right translation (the group's own
  parallel transport for this left-trivialised representation); where the mean moves off
  ``m(t)`` (after conditioning), covariances are transported to the new mean with the SO(3)
  left Jacobian: ``Cov = J_l(v_bar) Sigma_v J_l(v_bar)^T``.
* Conditioning on a via-orientation ``g`` at ``t`` is an exact linear observation
  ``v(t) = log(g * conj(m(t)))``: an exact via-orientation is hit to round-off.

Limits: all orientations must stay within a rotation of pi of the reference (the log map's
chart), which holds for the usual demonstrations of one task.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import frozen_copy as _ro
from ._validation import (
    PlausibilityWarning,
    check_array,
    check_scalar,
    check_sequence,
    check_std,
    check_times,
)
from .basis import Basis, check_basis
from .io import ModelFileError, register_kind, save_model
from .io import load as load_model
from .kinematics import (
    check_quaternion,
    left_jacobian,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
    rotation_angle,
)
from .primitive import ProMP, ViaPoint

FloatArray = NDArray[np.float64]

__all__ = [
    "OrientationProMP",
    "OrientationTrajectory",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_multiply",
    "rotation_angle",
]

KIND = "orientation-promp"
"""The ``kind`` of an orientation ProMP in a model file."""


@dataclass(frozen=True)
class OrientationTrajectory:
    """Per-step distribution of an orientation ProMP.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
        Times (s).
    mean : ndarray, shape (n_steps, 4)
        Mean orientations, unit quaternions ``[w, x, y, z]``.
    cov : ndarray, shape (n_steps, 3, 3)
        Covariance (rad^2) of the world-frame rotation vector in the tangent space at ``mean``.
    """

    t: FloatArray
    mean: FloatArray
    cov: FloatArray

    @property
    def std(self) -> FloatArray:
        """Per-axis tangent standard deviation (rad), shape (n_steps, 3)."""
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))


def _karcher(q: FloatArray, start: FloatArray, n_iter: int = 50) -> FloatArray:
    mu = start
    for _ in range(n_iter):
        v = quaternion_log(quaternion_multiply(q, quaternion_conjugate(mu)))
        vbar = v.mean(axis=0)
        mu = quaternion_multiply(quaternion_exp(vbar), mu)
        if float(np.max(np.abs(vbar))) < 1e-14:
            break
    return mu


@dataclass(frozen=True, eq=False)
class OrientationProMP:
    """A distribution over unit-quaternion trajectories: ``q(t) = exp(v(t)) * m(t)``.

    Usually made by :meth:`fit`. See the module docstring for the model.

    Parameters
    ----------
    reference : array_like, shape (4,)
        Unit quaternion ``r`` whose tangent space holds the mean trajectory.
    mean_weights : array_like, shape (3 * n_basis,)
        Weights ``a`` of the mean trajectory ``m(t) = exp(Psi_t a) * r`` (DoF by DoF).
    tangent : ProMP
        The 3-DoF primitive of the deviation ``v(t)`` (world-frame rotation vectors at
        ``m(t)``); its basis and phase are the model's.

    Raises
    ------
    TypeError
        If ``tangent`` is not a ProMP.
    ValueError
        If ``tangent`` does not have 3 DoFs, is batched, or the shapes disagree.

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 40)
    >>> demos = [promp.orientation.quaternion_exp(np.stack([a * t, 0 * t, 0.5 * t], 1))
    ...          for a in (0.8, 1.0, 1.2)]
    >>> model = promp.OrientationProMP.fit(demos, promp.GaussianBasis(6), dt=t[1])
    >>> s = model.sample(t, 5, rng=0)
    >>> s.shape, bool(np.allclose(np.linalg.norm(s, axis=-1), 1.0, atol=1e-12))
    ((5, 40, 4), True)
    """

    reference: FloatArray
    mean_weights: FloatArray
    tangent: ProMP

    def __post_init__(self) -> None:
        ref = check_quaternion(check_array(self.reference, "reference", shape=(4,)), "reference")
        if not isinstance(self.tangent, ProMP):
            raise TypeError(f"`tangent` must be a ProMP, got {type(self.tangent).__name__}")
        if self.tangent.n_dofs != 3 or self.tangent.batch_shape:
            raise ValueError(
                f"`tangent` must be an unbatched 3-DoF ProMP, got {self.tangent.n_dofs} DoFs"
                f" and batch shape {self.tangent.batch_shape}"
            )
        a = check_array(self.mean_weights, "mean_weights", shape=(3 * self.tangent.n_basis,))
        object.__setattr__(self, "reference", _ro(ref))
        object.__setattr__(self, "mean_weights", _ro(a))

    # ------------------------------------------------------------------ shapes
    @property
    def basis(self) -> Basis:
        """The basis (shared with :attr:`tangent`)."""
        return self.tangent.basis

    @property
    def n_basis(self) -> int:
        """Basis functions per tangent axis."""
        return self.tangent.n_basis

    @property
    def duration(self) -> float:
        """Nominal duration (s)."""
        return float(self.tangent.duration or 0.0)

    # ------------------------------------------------------------------ learning
    @classmethod
    def fit(
        cls,
        quaternions: Sequence[ArrayLike],
        basis: Basis,
        *,
        times: Sequence[ArrayLike] | None = None,
        dt: float | None = None,
        method: str = "em",
        max_iter: int = 300,
        ridge: float = 1e-8,
        callback: Callable[[int, float], None] | None = None,
    ) -> OrientationProMP:
        """Learn from demonstrated quaternion trajectories.

        Parameters
        ----------
        quaternions : sequence of array_like, shape (n_steps_i, 4)
            One trajectory of quaternions ``[w, x, y, z]`` per demonstration (either sign at
            any step: the double cover is handled). Non-unit quaternions are normalised (with
            a warning above 1e-6 deviation); a zero quaternion is an error.
        basis : GaussianBasis
            The basis of the mean trajectory and of the tangent primitive.
        times : sequence of array_like, optional
            One strictly increasing time array per demonstration (give this or ``dt``).
        dt : float, optional
            A common sampling period (s).
        method : {"em", "two_stage"}, default "em"
            Learner of the tangent primitive, see :meth:`promp.ProMP.fit`.
        max_iter : int, default 300
            EM iterations.
        ridge : float, default 1e-8
            Relative ridge of the least squares.
        callback : callable, optional
            EM progress, ``callback(iteration, log_posterior)``.

        Returns
        -------
        OrientationProMP
            The fitted model.

        Raises
        ------
        ValueError, TypeError
            For empty, non-finite or zero quaternions, shapes other than ``(n_steps, 4)``,
            or bad times.
        """
        basis = check_basis(basis)
        qs = []
        for i, q in enumerate(check_sequence(quaternions, "quaternions")):
            a = check_array(q, f"quaternions[{i}]", ndim=2)
            if a.shape[1] != 4:
                raise ValueError(
                    f"`quaternions[{i}]` must have shape (n_steps, 4) ([w, x, y, z]), got {a.shape}"
                )
            qs.append(check_quaternion(a, f"quaternions[{i}]"))
        n = len(qs)
        if (times is None) == (dt is None):
            raise ValueError("give exactly one of `times` (one array per demo) or `dt`")
        if dt is not None:
            step = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
            ts = [np.arange(q.shape[0]) * step for q in qs]
        else:
            tl = check_sequence(times, "times")
            if len(tl) != n:
                raise ValueError(f"`times` must have {n} arrays (one per demo), got {len(tl)}")
            ts = [check_times(t, f"times[{i}]") for i, t in enumerate(tl)]
        for i, (t, q) in enumerate(zip(ts, qs, strict=True)):
            if t.shape[0] != q.shape[0] or t.shape[0] < 2:
                raise ValueError(
                    f"`times[{i}]` must have {q.shape[0]} (>= 2) entries, one per quaternion, "
                    f"got {t.shape[0]}"
                )
        zs = [(t - t[0]) / (t[-1] - t[0]) for t in ts]
        lam = check_scalar(ridge, "ridge", low=0.0)
        allq = np.concatenate(qs)
        phi = np.concatenate([basis(z) for z in zs])  # (N, K)
        ref = _karcher(allq, allq[0])
        gram = phi.T @ phi
        gram = gram + (lam * np.trace(gram) / gram.shape[0] + 1e-12) * np.eye(gram.shape[0])
        c = np.linalg.cholesky(gram)

        def lsq(y: FloatArray) -> FloatArray:
            return np.linalg.solve(c.T, np.linalg.solve(c, phi.T @ y))  # (K, 3)

        a = lsq(quaternion_log(quaternion_multiply(allq, quaternion_conjugate(ref))))
        for _ in range(30):  # smoothed intrinsic mean: the fitted residual vanishes
            m = quaternion_multiply(quaternion_exp(phi @ a), ref)
            b = lsq(quaternion_log(quaternion_multiply(allq, quaternion_conjugate(m))))
            if float(np.max(np.abs(b))) < 1e-13:
                break
            a = lsq(
                quaternion_log(
                    quaternion_multiply(
                        quaternion_multiply(quaternion_exp(phi @ b), m),
                        quaternion_conjugate(ref),
                    )
                )
            )
        m = quaternion_multiply(quaternion_exp(phi @ a), ref)
        v = quaternion_log(quaternion_multiply(allq, quaternion_conjugate(m)))
        splits = np.cumsum([q.shape[0] for q in qs])[:-1]
        tangent = ProMP.fit(
            np.split(v, splits),
            basis,
            times=ts,
            method=method,
            max_iter=max_iter,
            ridge=ridge,
            callback=callback,
            dof_names=("rx", "ry", "rz"),
        )
        return cls(reference=ref, mean_weights=a.T.reshape(-1), tangent=tangent)

    # ------------------------------------------------------------------ moments
    def _t(self, t: ArrayLike) -> FloatArray:
        return self.tangent._check_t(check_times(t))

    def mean_trajectory(self, t: ArrayLike) -> FloatArray:
        """The mean trajectory ``m(t) = exp(Psi_t a) * r`` on the sphere.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times (s), strictly increasing.

        Returns
        -------
        ndarray, shape (n_steps, 4)
            Unit quaternions.
        """
        tt = self._t(t)
        p0 = self.tangent.features(tt)[0]
        u = p0 @ self.mean_weights.reshape(3, -1).T
        return quaternion_multiply(quaternion_exp(u), self.reference)

    def trajectory(self, t: ArrayLike) -> OrientationTrajectory:
        """Mean quaternions and tangent covariances at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times (s), strictly increasing.

        Returns
        -------
        OrientationTrajectory
            ``mean (n_steps, 4) = exp(v_bar) * m(t)`` and the covariance ``(n_steps, 3, 3)`` of
            the rotation vector at that mean (transported by ``J_l(v_bar)``).

        Examples
        --------
        >>> import numpy as np, promp
        >>> t = np.linspace(0, 1, 30)
        >>> demos = [promp.orientation.quaternion_exp(np.stack([a * t, 0 * t, 0 * t], 1))
        ...          for a in (0.9, 1.0, 1.1)]
        >>> model = promp.OrientationProMP.fit(demos, promp.GaussianBasis(5), dt=t[1])
        >>> tr = model.trajectory([0.0, 1.0])
        >>> tr.mean.shape, tr.cov.shape
        ((2, 4), (2, 3, 3))
        """
        tt = self._t(t)
        d = self.tangent.trajectory(tt)
        vbar = d.position_mean
        jl = left_jacobian(vbar)
        cov = jl @ d.position_cov @ np.swapaxes(jl, 1, 2)
        mean = quaternion_multiply(quaternion_exp(vbar), self.mean_trajectory(tt))
        return OrientationTrajectory(_ro(tt), _ro(mean), _ro(0.5 * (cov + np.swapaxes(cov, 1, 2))))

    def sample(
        self, t: ArrayLike, n_samples: int, *, rng: np.random.Generator | int | None = None
    ) -> FloatArray:
        """Sample quaternion trajectories (unit norm to round-off).

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times (s).
        n_samples : int
            Number of trajectories.
        rng : numpy.random.Generator or int or None
            Seed.

        Returns
        -------
        ndarray, shape (n_samples, n_steps, 4)
            Unit quaternions ``[w, x, y, z]``.
        """
        tt = self._t(t)
        v = self.tangent.sample(tt, n_samples, rng=rng)  # (n, steps, 3)
        q = quaternion_multiply(quaternion_exp(v), self.mean_trajectory(tt)[None])
        return q / np.linalg.norm(q, axis=-1, keepdims=True)

    def tangent_coordinates(self, quaternions: ArrayLike, t: ArrayLike) -> FloatArray:
        """Rotation vectors ``v = log(q * conj(m(t)))`` of quaternions at times ``t``.

        Parameters
        ----------
        quaternions : array_like, shape (n_steps, 4)
            Quaternions (either sign).
        t : array_like, shape (n_steps,)
            Their times (s).

        Returns
        -------
        ndarray, shape (n_steps, 3)
            Tangent coordinates (rad) at the mean trajectory.
        """
        tt = self._t(t)
        q = check_quaternion(
            check_array(quaternions, "quaternions", shape=(tt.shape[0], 4)), "quaternions"
        )
        return quaternion_log(
            quaternion_multiply(q, quaternion_conjugate(self.mean_trajectory(tt)))
        )

    def log_likelihood(self, quaternions: ArrayLike, t: ArrayLike) -> float:
        """Log-density of one observed quaternion trajectory, in tangent coordinates.

        The density of ``v = log(q * conj(m(t)))`` under the tangent primitive (observation
        noise included), see :meth:`promp.ProMP.log_likelihood`.

        Parameters
        ----------
        quaternions : array_like, shape (n_steps, 4)
            The trajectory.
        t : array_like, shape (n_steps,)
            Its times (s).

        Returns
        -------
        float
            The log-likelihood.
        """
        return self.tangent.log_likelihood(self.tangent_coordinates(quaternions, t), t)

    # ------------------------------------------------------------------ conditioning
    def condition(
        self, t: ArrayLike, *, orientation: ArrayLike, orientation_std: ArrayLike = 0.0
    ) -> OrientationProMP:
        """Condition on via-orientations (exact for ``orientation_std = 0``).

        Parameters
        ----------
        t : float or array_like, shape (n_via,)
            Times (s), strictly increasing.
        orientation : array_like, shape (4,) or (n_via, 4)
            Quaternions ``[w, x, y, z]`` (either sign; normalised with a warning above 1e-6
            deviation; zero is an error).
        orientation_std : float or array_like, shape (n_via,), default 0
            Desired accuracy (rad) per tangent axis.

        Returns
        -------
        OrientationProMP
            The conditioned model (same mean trajectory, conditioned tangent primitive).

        Raises
        ------
        ValueError
            For bad shapes or values, times outside the movement, or a zero quaternion.

        Warns
        -----
        PlausibilityWarning
            A via-orientation more than 5 standard deviations from the distribution.

        Examples
        --------
        >>> import numpy as np, promp
        >>> t = np.linspace(0, 1, 30)
        >>> demos = [promp.orientation.quaternion_exp(np.stack([a * t, 0 * t, 0 * t], 1))
        ...          for a in (0.9, 1.0, 1.1)]
        >>> model = promp.OrientationProMP.fit(demos, promp.GaussianBasis(5), dt=t[1])
        >>> goal = promp.orientation.quaternion_exp([1.05, 0.0, 0.0])
        >>> c = model.condition(1.0, orientation=goal)
        >>> bool(promp.orientation.rotation_angle(c.trajectory([1.0]).mean[0], goal) < 1e-10)
        True
        """
        tt = self._t(t)
        n = tt.shape[0]
        g = check_quaternion(orientation, "orientation")
        if g.ndim == 1:
            g = g[None]
        if g.shape != (n, 4):
            raise ValueError(
                f"`orientation` must have shape (4,) or ({n}, 4), got {np.shape(orientation)}"
            )
        std = check_std(orientation_std, "orientation_std", n)
        v = quaternion_log(quaternion_multiply(g, quaternion_conjugate(self.mean_trajectory(tt))))
        d = self.tangent.trajectory(tt)
        r = v - d.position_mean
        s = d.position_cov + (std**2)[:, None, None] * np.eye(3)
        w, u = np.linalg.eigh(s)
        proj = np.einsum("nji,nj->ni", u, r)
        live = w > 1e-12 * np.maximum(w[:, -1:], 1e-300)
        dist = np.sqrt(np.sum(np.where(live, proj**2 / np.where(live, w, 1.0), 0.0), axis=1))
        for i in np.flatnonzero(dist > 5.0):
            warnings.warn(
                f"the via-orientation at t={tt[i]:g} is {dist[i]:.1f} std from the distribution",
                PlausibilityWarning,
                stacklevel=2,
            )
        vps = [ViaPoint(float(tt[i]), position=v[i], position_std=float(std[i])) for i in range(n)]
        try:
            with warnings.catch_warnings():  # judged above, on the orientation
                warnings.simplefilter("ignore", PlausibilityWarning)
                tangent = self.tangent.condition_on(vps)
        except ValueError as exc:
            raise ValueError(f"`orientation`: {exc}") from None
        return OrientationProMP(self.reference, self.mean_weights, tangent)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """Plain data (arrays and builtins) describing the model.

        Returns
        -------
        dict
            ``reference``, ``mean_weights`` and the tangent primitive's dict.
        """
        return {
            "reference": self.reference,
            "mean_weights": self.mean_weights,
            "tangent": self.tangent.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> OrientationProMP:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            As written by :meth:`to_dict`.

        Returns
        -------
        OrientationProMP
            The model.
        """
        return cls(
            reference=d["reference"],
            mean_weights=d["mean_weights"],
            tangent=ProMP.from_dict(d["tangent"]),
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a model file (JSON, no pickle, ``"kind": "orientation-promp"``).

        Read it back with :func:`promp.load` or :meth:`load`.

        Parameters
        ----------
        path : str or os.PathLike
            File to write.
        """
        save_model(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OrientationProMP:
        """Read a model file written by :meth:`save`.

        Parameters
        ----------
        path : str or os.PathLike
            The file.

        Returns
        -------
        OrientationProMP
            The model.

        Raises
        ------
        promp.ModelFileError
            If the file holds another kind of model, or is corrupt.
        """
        model = load_model(path)
        if not isinstance(model, cls):
            raise ModelFileError(
                f"{os.fspath(path)!r} holds a {type(model).__name__}, not an OrientationProMP; "
                "read it with promp.load"
            )
        return model


register_kind(KIND, OrientationProMP)
