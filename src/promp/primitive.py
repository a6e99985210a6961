"""The ProMP value: a Gaussian over basis-function weights (seed Section II).

Conventions (said once, used everywhere):

* weights are ordered DoF by DoF, ``w = [w_dof0 (n_basis), w_dof1 (n_basis), ...]``;
* ``Psi_t = I_D (x) psi_t``, so every product with the basis is a per-DoF contraction of the
  ``(D, K, D, K)`` view of the weight covariance, never a dense block-diagonal matrix;
* trajectories are time first, ``(n_steps, n_dofs)``; samples ``(n_samples, n_steps, n_dofs)``;
* states are ``[q_1..q_D, qd_1..qd_D]``;
* a *batched* primitive has ``weight_mean (n_batch, n_weights)`` and one shared covariance (the
  result of conditioning on many targets at once); its trajectories and samples carry the
  leading batch dimension.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import InitVar, dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import conditioning, gaussian
from ._linalg import adopt as _adopt
from ._linalg import freeze, psd_factor, symmetrize_inplace
from ._linalg import frozen_copy as _ro
from ._validation import (
    check_array,
    check_covariance,
    check_int,
    check_rng,
    check_scalar,
    check_std,
    check_times,
)
from .basis import Basis, basis_from_dict, check_basis
from .conditioning import ViaPoint, flush_tiny
from .demonstrations import Demonstrations
from .fitting import (
    FitInfo,
    check_fit_info,
    fit_info_from,
    prepare_demos,
    resolve_prior,
    unpack_demonstrations,
)
from .io import ModelFileError, register_kind, save_model
from .io import load as load_model
from .learning import EMPrior, demo_statistics, fit_em, fit_two_stage
from .phase import LinearPhase, Phase, check_phase, phase_from_dict
from .trajectory import TrajectoryDistribution

FloatArray = NDArray[np.float64]


def _same_phase(a: Phase, b: Phase) -> bool:
    da, db = a.to_dict(), b.to_dict()
    if da.keys() != db.keys():
        return False
    return all(np.array_equal(np.asarray(da[k]), np.asarray(db[k])) for k in da)


@dataclass(frozen=True, eq=False)
class ProMP:
    """A probabilistic movement primitive: ``w ~ N(weight_mean, weight_cov)``.

    Parameters
    ----------
    basis : GaussianBasis or VonMisesBasis
        The basis functions over the phase (``n_basis`` per DoF).
    weight_mean : array_like
        Shape ``(n_weights,)``, or ``(n_batch, n_weights)`` for a batch sharing one covariance;
        ``n_weights = n_dofs * n_basis``, ordered DoF by DoF.
    weight_cov : array_like
        Shape ``(n_weights, n_weights)``: symmetric positive semi-definite.
    duration : float, optional
        Nominal duration in seconds (a linear phase). Give ``phase`` instead for a non-linear
        speed profile.
    phase : LinearPhase or SpeedProfilePhase, optional
        The phase ``z(t)``; overrides ``duration``.
    observation_noise : array_like, optional
        Shape ``(n_dofs,)``: standard deviations of the position observation noise.
    dof_names : sequence of str, optional
        Names of the DoFs, distinct.
    via_points : tuple of ViaPoint, default ()
        The via-points this primitive was conditioned on (kept for plots and model files).
    fit_info : dict, optional
        What the learner reported (method, iterations, convergence, log-likelihood).
    _validate : bool, default True
        Internal: False for results of promp's own operations (no re-validation).

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 50)
    >>> demos = [np.stack([np.sin(np.pi * t) * a, t * a], axis=1) for a in (0.9, 1.0, 1.1)]
    >>> p = promp.ProMP.fit(demos, promp.GaussianBasis(8), dt=t[1])
    >>> p.n_dofs, p.n_weights, round(p.duration, 3)
    (2, 16, 1.0)
    >>> q = p.condition(0.5, position=[1.2, 0.55], position_std=0.0)
    >>> np.round(q.trajectory([0.5]).position_mean, 6)
    array([[1.2 , 0.55]])
    """

    basis: Basis
    weight_mean: FloatArray
    weight_cov: FloatArray
    duration: float | None = None
    phase: Phase | None = None
    observation_noise: FloatArray | None = None
    dof_names: tuple[str, ...] | None = None
    via_points: tuple[ViaPoint, ...] = ()
    fit_info: FitInfo | None = field(default=None, repr=False)
    _validate: InitVar[bool] = True

    def __post_init__(self, _validate: bool = True) -> None:
        basis = check_basis(self.basis)
        object.__setattr__(self, "fit_info", check_fit_info(self.fit_info))
        if _validate:
            mean = check_array(self.weight_mean, "weight_mean", ndim=(1, 2))
        else:
            mean = _adopt(self.weight_mean)
        nw = mean.shape[-1]
        if nw % basis.n_basis:
            raise ValueError(
                f"`weight_mean` length must be a multiple of basis.n_basis={basis.n_basis}, "
                f"got {nw}"
            )
        if _validate:
            cov = check_covariance(self.weight_cov, "weight_cov", nw)
        else:  # results of our own operations: symmetric PSD by construction, skip the checks
            cov = _adopt(self.weight_cov)
            if cov.shape != (nw, nw):
                raise ValueError(f"`weight_cov` must have shape ({nw}, {nw}), got {cov.shape}")
        if self.phase is None:
            if self.duration is None:
                raise ValueError("give `duration` (seconds) or `phase`")
            phase: Phase = LinearPhase(self.duration)
        else:
            phase = check_phase(self.phase)
            if self.duration is not None and not np.isclose(self.duration, phase.duration):
                raise ValueError(
                    f"`duration`={self.duration} disagrees with phase.duration={phase.duration}"
                )
        n_dofs = nw // basis.n_basis
        noise = self.observation_noise
        if noise is not None:
            noise = check_std(noise, "observation_noise", n_dofs)
        names = self.dof_names
        if names is not None:
            if isinstance(names, (str, bytes)) or not isinstance(names, (Sequence, np.ndarray)):
                raise TypeError(f"`dof_names` must be a sequence of names, got {names!r}")
            names = tuple(str(s) for s in names)
            if len(names) != n_dofs or len(set(names)) != n_dofs:
                raise ValueError(f"`dof_names` must be {n_dofs} distinct names, got {names}")
        # `mean` and `cov` are fresh copies made above, or frozen arrays of our own (_adopt)
        mean.setflags(write=False)
        cov.setflags(write=False)
        object.__setattr__(self, "weight_mean", mean)
        object.__setattr__(self, "weight_cov", cov)
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "duration", float(phase.duration))
        object.__setattr__(self, "observation_noise", None if noise is None else _ro(noise))
        object.__setattr__(self, "dof_names", names)
        vps = self.via_points
        if (
            isinstance(vps, (str, bytes))
            or not isinstance(vps, Sequence)
            or not all(isinstance(v, ViaPoint) for v in vps)
        ):
            raise TypeError(f"`via_points` must be a sequence of ViaPoint, got {vps!r}")
        object.__setattr__(self, "via_points", tuple(vps))

    # ---------------------------------------------------------------------- shapes
    @property
    def n_basis(self) -> int:
        return self.basis.n_basis

    @property
    def n_weights(self) -> int:
        return int(self.weight_mean.shape[-1])

    @property
    def n_dofs(self) -> int:
        return self.n_weights // self.n_basis

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return tuple(self.weight_mean.shape[:-1])

    def _phase(self) -> Phase:
        return self.phase  # type: ignore[return-value]

    # ---------------------------------------------------------------------- learning
    @classmethod
    def fit(
        cls,
        demos: Demonstrations | Sequence[ArrayLike],
        basis: Basis,
        *,
        times: Sequence[ArrayLike] | None = None,
        dt: float | None = None,
        phases: Sequence[ArrayLike] | None = None,
        period: float | None = None,
        method: str = "em",
        dof_names: Sequence[str] | None = None,
        max_iter: int = 300,
        tol: float = 1e-7,
        prior_strength: float | None = None,
        prior_scale: float | None = None,
        prior: EMPrior | None = None,
        ridge: float = 1e-8,
        callback: Callable[[int, float], None] | None = None,
    ) -> ProMP:
        """Learn a ProMP from demonstrations of possibly different lengths and durations.

        Each demo is mapped onto the phase ``z in [0, 1]`` by its own time span; the nominal
        duration is the mean demo duration. The weight distribution is learned by EM (seed
        eq. 3 with conjugate priors, :class:`promp.EMPrior`) or the two-stage estimate, from
        statistics of the centred data (so positions far from zero lose no precision).

        Parameters
        ----------
        demos : Demonstrations or sequence of array_like or array_like
            ``(n_steps_i, n_dofs)`` arrays, one per demonstration, or one
            ``(n_demos, n_steps, n_dofs)`` array, or a :class:`promp.Demonstrations` (from
            :func:`promp.read_demos`): its positions, with its times and DoF names unless
            ``times``/``dt``/``phases`` or ``dof_names`` are given.
        basis : GaussianBasis or VonMisesBasis
            The basis; its ``n_basis`` sets the weights per DoF.
        times : sequence of array_like, optional
            One strictly increasing time array per demo, in seconds (any start). Give
            ``times`` or ``dt``.
        dt : float, optional
            A common sampling period in seconds.
        phases : sequence of array_like, optional
            Explicit phase arrays ``z_i`` per demo (e.g. a learned, non-uniform phase);
            overrides the linear time normalisation.
        period : float, optional
            For a periodic basis: demos may span several periods of this length (phase
            ``(t - t_0) / period``); the primitive's duration is then one period.
        method : {"em", "two_stage"}, default "em"
            "em": EM with a Normal-inverse-Wishart-type prior, which also estimates the
            observation noise; "two_stage": ridge per demo, then sample mean and covariance.
        dof_names : sequence of str, optional
            Names kept in the model.
        max_iter : int, default 300
            EM's most iterations.
        tol : float, default 1e-7
            EM stops when the relative change of its objective is at most ``tol``.
        prior_strength : float, optional
            Shortcut for ``prior=EMPrior(strength=...)`` (default 1.0).
        prior_scale : float, optional
            Shortcut for ``prior=EMPrior(scale=...)`` (default 0.1).
        prior : EMPrior, optional
            The full EM prior; not together with the shortcuts, and only with ``method="em"``.
        ridge : float, default 1e-8
            Relative ridge of the per-demo least squares (shrinking towards each DoF's mean
            position).
        callback : callable, optional
            EM only: called as ``callback(iteration, log_posterior)`` each iteration (for
            progress bars).

        Returns
        -------
        ProMP
            With ``fit_info`` (a :class:`promp.FitInfo`) holding the learner, iterations,
            convergence, log-likelihood, noise estimate, prior and the demos' durations.

        Raises
        ------
        ValueError
            Empty or non-finite demos, mismatched DoFs or time lengths, non-increasing times,
            a bad ``method``, or a prior out of range or of the wrong size.
        TypeError
            Inputs of the wrong kind (e.g. ``prior`` not an EMPrior).

        Warns
        -----
        PlausibilityWarning
            A demonstration with fewer time steps than DoFs (probably transposed), or
            ``n_basis`` larger than the shortest demonstration's number of samples.
        ConvergenceWarning
            EM reached ``max_iter`` before ``tol``.

        Examples
        --------
        >>> import numpy as np, promp
        >>> rng = np.random.default_rng(0)
        >>> times = [np.linspace(0, d, n) for d, n in ((1.0, 60), (1.2, 80), (0.9, 50))]
        >>> demos = [np.sin(np.pi * t / t[-1])[:, None] * rng.normal(1, 0.1) for t in times]
        >>> p = promp.ProMP.fit(demos, promp.GaussianBasis(6), times=times)
        >>> round(p.duration, 3), p.fit_info.method, p.fit_info.converged
        (1.033, 'em', True)
        >>> q = promp.ProMP.fit(demos, promp.GaussianBasis(6), times=times, method="two_stage")
        >>> q.fit_info.method
        'two_stage'
        """
        arrays, times, dof_names = unpack_demonstrations(demos, times, dt, phases, dof_names)
        basis = check_basis(basis)
        if method not in ("em", "two_stage"):
            raise ValueError(f"`method` must be 'em' or 'two_stage', got {method!r}")
        prep = prepare_demos(arrays, basis, times=times, dt=dt, phases=phases, period=period)
        n_weights = basis.n_basis * prep.n_dofs
        em_prior = resolve_prior(prior, prior_strength, prior_scale, method, n_weights)
        ridge = check_scalar(ridge, "ridge", low=0.0)
        if method == "em":
            max_iter = check_int(max_iter, "max_iter", low=1)
            tol = check_scalar(tol, "tol", low=0.0)
        grids = [flush_tiny(basis(z)) for z in prep.grid_phases]
        stats = demo_statistics(grids, prep.group, list(prep.positions))
        if method == "em":
            res = fit_em(
                stats, prior=em_prior, max_iter=max_iter, tol=tol, ridge=ridge, callback=callback
            )
        else:
            res = fit_two_stage(stats, ridge=ridge)
        return cls(
            basis=basis,
            weight_mean=res.weight_mean,
            weight_cov=res.weight_cov,
            duration=prep.duration,
            observation_noise=np.sqrt(res.noise_var),
            dof_names=None if dof_names is None else tuple(dof_names),
            fit_info=fit_info_from(res, prep, em_prior),
            _validate=False,  # symmetric PSD by construction (EM's factorised it)
        )

    # ---------------------------------------------------------------------- features
    def _check_t(self, t: ArrayLike, name: str = "t") -> FloatArray:
        return conditioning.check_t(t, self.basis, self._phase(), name)

    def features(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Basis values and their first and second *time* derivatives.

        Parameters
        ----------
        t : array_like
            Shape ``(n_steps,)``: times in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).

        Returns
        -------
        psi, dpsi, ddpsi : ndarray
            Each ``(n_steps, n_basis)``: ``psi(z(t))``, ``d psi / dt`` and ``d^2 psi / dt^2``.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.zeros(4),
        ...                 weight_cov=np.eye(4), duration=2.0)
        >>> psi, dpsi, ddpsi = p.features([0.0, 1.0, 2.0])
        >>> psi.shape, bool(np.allclose(dpsi.sum(axis=1), 0.0))
        ((3, 4), True)
        """
        p0, p1, p2 = self._features(t, 2)
        return p0.copy(), p1.copy(), p2.copy()

    def _features(self, t: ArrayLike, order: int) -> tuple[FloatArray, ...]:
        """The first ``order + 1`` of :meth:`features`, read-only (cached per time grid)."""
        return conditioning.features(self.basis, self._phase(), self._check_t(t), order)

    def _cov4(self) -> FloatArray:
        d, k = self.n_dofs, self.n_basis
        return self.weight_cov.reshape(d, k, d, k)

    def _mean3(self) -> FloatArray:
        return self.weight_mean.reshape(self.batch_shape + (self.n_dofs, self.n_basis))

    # ---------------------------------------------------------------------- moments
    def trajectory(self, t: ArrayLike) -> TrajectoryDistribution:
        """Per-step distribution of the state ``[q, qd]`` at times ``t`` (seed eq. 4-5).

        Also carries the one-step cross-covariance ``Cov(y_t, y_{t+1})`` and the analytic time
        derivatives of the mean and covariance (for the feedback controller).

        Parameters
        ----------
        t : array_like
            Shape ``(n_steps,)``: times in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).

        Returns
        -------
        TrajectoryDistribution
            Mean ``(..., n_steps, 2 n_dofs)`` and covariance ``(n_steps, 2 n_dofs, 2 n_dofs)``
            of ``[q, qd]`` per step, with the cross-covariance and time derivatives.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.ones(10),
        ...                 weight_cov=np.eye(10), duration=2.0)
        >>> d = p.trajectory(np.linspace(0, 2, 4))
        >>> d.mean.shape, d.cov.shape, d.position_mean[0]
        ((4, 4), (4, 4, 4), array([1., 1.]))
        """
        tt = freeze(
            conditioning.within_movement(check_times(t), self.basis, self._phase(), increasing=True)
        )
        b, db = conditioning.state_features(self.basis, self._phase(), tt)  # (n, 2, K)
        n, d, k = tt.shape[0], self.n_dofs, self.n_basis
        s4 = self._cov4()
        # T1[t, a, d, e, l] = sum_k B[t, a, k] S[d, k, e, l]
        t1 = (b.reshape(2 * n, k) @ s4.transpose(1, 0, 2, 3).reshape(k, d * d * k)).reshape(
            n, 2 * d * d, k
        )

        # all three per-step contractions in one batched product: (n, 2*D*D, K) x (n, K, 5)
        # against [B_t; dB_t/dt; B_{t+1}] (rows 0-1, 1-2, 3-4 of the moment features)
        r = conditioning.moment_features(self.basis, self._phase(), tt)
        out = (t1 @ np.swapaxes(r, 1, 2)).reshape(n, 2, d, d, 5)

        def fold(o: FloatArray) -> FloatArray:
            # (m, 2, D, D, 2) [a, d, e, b] -> (m, 2D, 2D) in state order [a*D + d, b*D + e]
            return o.transpose(0, 1, 2, 4, 3).reshape(-1, 2 * d, 2 * d)

        cov = fold(out[..., 0:2])
        x = freeze(fold(out[..., 1:3]))  # B S dB^T
        cov_dot = x + x.transpose(0, 2, 1)
        cross = fold(out[:-1, ..., 3:5])
        m3 = self._mean3()
        if self.batch_shape:
            mean = np.einsum("tak,...dk->...tad", b, m3).reshape(self.batch_shape + (n, 2 * d))
            mean_dot = np.einsum("tak,...dk->...tad", db, m3).reshape(mean.shape)
        else:  # one product for both: rows 0-1 of the moment features are B, rows 1-2 dB/dt
            mm = (r.reshape(5 * n, k) @ m3.T).reshape(n, 5, d)
            mean, mean_dot = mm[:, 0:2].reshape(n, 2 * d), mm[:, 1:3].reshape(n, 2 * d)
        noise = None
        if self.observation_noise is not None:
            var = self.observation_noise**2
            ph = self._phase()
            dz = 1.0 / ph.duration if type(ph) is LinearPhase else np.median(ph.dz(tt))
            # velocity noise of a finite difference at the basis' resolution
            noise = freeze(np.concatenate([var, var * (dz * self.n_basis) ** 2]))
        # fresh arrays of ours, frozen: the distribution shares them (the lean path)
        return TrajectoryDistribution(
            tt,
            freeze(mean),
            freeze(cov),
            freeze(cross),
            freeze(mean_dot),
            freeze(cov_dot),
            noise,
            rate_cov=x.transpose(0, 2, 1),
            _validate=False,
        )

    def position_cov(self, t: ArrayLike) -> FloatArray:
        """Full cross-time position covariance ``(n_steps * n_dofs, n_steps * n_dofs)``.

        Time-major order: index ``i * n_dofs + d`` is DoF ``d`` at ``t[i]``. Memory grows as
        ``(n_steps * n_dofs)^2``; it exists only on this request.

        Parameters
        ----------
        t : array_like
            Shape ``(n_steps,)``: times in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).

        Returns
        -------
        ndarray
            Shape ``(n_steps * n_dofs, n_steps * n_dofs)``, exactly symmetric.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.zeros(10),
        ...                 weight_cov=np.eye(10), duration=1.0)
        >>> p.position_cov(np.linspace(0, 1, 3)).shape
        (6, 6)
        """
        tt = check_times(t)
        p0 = self._features(tt, 0)[0]
        n, d, k = tt.shape[0], self.n_dofs, self.n_basis
        # A[d, k, s, e] = sum_l S[d, k, e, l] P[s, l]
        a4 = (self.weight_cov.reshape(d * k * d, k) @ p0.T).reshape(d, k, d, n)
        a2 = a4.transpose(1, 0, 3, 2).reshape(k, d * n * d)
        return symmetrize_inplace((p0 @ a2).reshape(n * d, n * d))

    def mean_positions(self, t: ArrayLike) -> FloatArray:
        """Mean positions at times ``t``.

        Parameters
        ----------
        t : array_like
            Shape ``(n_steps,)``: times in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).

        Returns
        -------
        ndarray
            Shape ``(..., n_steps, n_dofs)`` (a leading batch dimension when batched).

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.full(3, 2.0),
        ...                 weight_cov=np.eye(3), duration=1.0)
        >>> p.mean_positions([0.0, 1.0])
        array([[2.],
               [2.]])
        """
        p0 = self._features(check_times(t), 0)[0]
        return np.einsum("tk,...dk->...td", p0, self._mean3())

    def sample(
        self,
        t: ArrayLike,
        n_samples: int,
        *,
        rng: np.random.Generator | int | None = None,
        with_noise: bool = False,
    ) -> FloatArray:
        """Sample position trajectories.

        Parameters
        ----------
        t : array_like
            Shape ``(n_steps,)``: times in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).
        n_samples : int
            Number of trajectories, >= 1.
        rng : numpy.random.Generator or int or None, optional
            Source of randomness (``numpy.random.default_rng``).
        with_noise : bool, default False
            Add the observation noise.

        Returns
        -------
        ndarray
            Shape ``(n_samples, n_steps, n_dofs)``, or ``(n_batch, n_samples, n_steps,
            n_dofs)`` when batched.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.zeros(4),
        ...                 weight_cov=np.eye(4), duration=1.0)
        >>> p.sample(np.linspace(0, 1, 5), 3, rng=0).shape
        (3, 5, 1)
        """
        ns = check_int(n_samples, "n_samples", low=1)
        gen = check_rng(rng)
        p0 = self._features(check_times(t), 0)[0]
        n, d, k = p0.shape[0], self.n_dofs, self.n_basis
        factor = self._factor()
        if self.batch_shape:  # draws in (batch, sample) order: one stream, reshaped
            nb = self.batch_shape[0]
            zero = np.zeros(self.n_weights)
            w = gaussian.sample(zero, self.weight_cov, nb * ns, gen, factor=factor)
            w = w.reshape(nb, ns, -1) + self.weight_mean[:, None, :]
        else:
            w = gaussian.sample(self.weight_mean, self.weight_cov, ns, gen, factor=factor)
        # One GEMM (n_all * D, K) x (K, n) instead of n_all products with only D columns; the
        # result is the (..., ns, n, d) view of an (..., ns, d, n) array (one block per sample).
        out = (w.reshape(-1, k) @ p0.T).reshape(self.batch_shape + (ns, d, n))
        out = np.swapaxes(out, -1, -2)
        if with_noise and self.observation_noise is not None:
            out = out + gen.standard_normal(out.shape) * self.observation_noise
        return out

    def _factor(self) -> FloatArray:
        cached = self.__dict__.get("_factor_cache")
        if cached is None:
            cached = psd_factor(self.weight_cov)
            object.__setattr__(self, "_factor_cache", cached)
        return cached

    def log_likelihood(self, positions: ArrayLike, t: ArrayLike) -> float:
        """Marginal log-density of one observed demonstration, observation noise included.

        ``log N(vec(Y) | Psi mu_w, Psi Sigma_w Psi^T + sigma^2 I)`` evaluated with the Woodbury
        identity and the per-DoF structure (no ``(n_steps * n_dofs)^2`` matrix).

        Parameters
        ----------
        positions : array_like
            Shape ``(n_steps, n_dofs)``: the observed positions.
        t : array_like
            Shape ``(n_steps,)``: times of the observations in seconds, strictly increasing (within
            ``[0, duration]`` unless the basis is periodic).

        Returns
        -------
        float
            ``log p(positions)`` under the primitive and its observation noise.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.zeros(3),
        ...                 weight_cov=np.eye(3), duration=1.0, observation_noise=[0.1])
        >>> t = np.linspace(0, 1, 5)
        >>> bool(p.log_likelihood(np.zeros((5, 1)), t) > p.log_likelihood(np.ones((5, 1)), t))
        True
        """
        if self.batch_shape:
            raise ValueError("log_likelihood needs an unbatched primitive")
        if self.observation_noise is None or np.any(self.observation_noise <= 0):
            raise ValueError("log_likelihood needs a positive `observation_noise`")
        tt = check_times(t)
        y = check_array(positions, "positions", shape=(tt.shape[0], self.n_dofs))
        p0 = self._features(tt, 0)[0]
        d, k, n = self.n_dofs, self.n_basis, tt.shape[0]
        var = self.observation_noise**2
        r = y - p0 @ self.weight_mean.reshape(d, k).T  # (n, d)
        # Woodbury with U = Psi L (Psi = I_D (x) P), kept in per-DoF form: U^T N^-1 U =
        # L^T (diag(1/var) (x) P^T P) L and U^T N^-1 r = L^T vec(P^T r / var)
        f3 = self._factor().reshape(d, k, -1)
        gf = np.einsum("kl,dlr->dkr", p0.T @ p0, f3) / var[:, None, None]
        core = np.eye(f3.shape[2]) + np.einsum("dkr,dks->rs", f3, gf)
        b = np.einsum("dkr,kd->r", f3, (p0.T @ r) / var)
        return gaussian.logpdf_lowrank(
            float(np.sum(r * r / var)), float(n * np.sum(np.log(var))), core, b, n * d
        )

    # ---------------------------------------------------------------------- operations
    def _dof_index(self, dofs: Sequence[int | str] | None, name: str) -> NDArray[np.intp]:
        return conditioning.dof_index(dofs, self.n_dofs, self.dof_names, name)

    def condition(
        self,
        t: float,
        *,
        position: ArrayLike | None = None,
        velocity: ArrayLike | None = None,
        position_std: ArrayLike = 0.0,
        velocity_std: ArrayLike = 0.0,
        dofs: Sequence[int | str] | None = None,
    ) -> ProMP:
        """Condition on a desired position and/or velocity at time ``t`` (seed eq. 8-11).

        ``position`` of shape ``(n_targets, n_selected)`` conditions on many targets at once and
        returns a batched primitive (one gain, one matrix product). See :class:`ViaPoint`.

        Parameters
        ----------
        t : float
            Time in seconds.
        position : array_like, optional
            Shape ``(n_selected,)`` or ``(n_targets, n_selected)``: desired positions.
        velocity : array_like, optional
            Desired velocities, shaped like ``position``.
        position_std : float or array_like, default 0.0
            Desired accuracy of the positions (0: exact).
        velocity_std : float or array_like, default 0.0
            Desired accuracy of the velocities (0: exact).
        dofs : sequence of int or str, optional
            The DoFs the targets refer to (default: all).

        Returns
        -------
        ProMP
            The conditioned primitive (batched for many targets).

        Warns
        -----
        PlausibilityWarning
            A target more than 5 prior standard deviations from the primitive's mean.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(6),
        ...                 weight_cov=np.eye(6), duration=1.0)
        >>> q = p.condition(0.5, position=[1.0], velocity=[0.0])
        >>> d = q.trajectory([0.5])
        >>> np.round(d.mean, 9) + 0.0, np.round(d.position_std, 6)  # + 0.0: no -0.
        (array([[1., 0.]]), array([[0.]]))
        >>> many = p.condition(0.5, position=np.array([[0.0], [1.0], [2.0]]), position_std=0.1)
        >>> many.weight_mean.shape, many.weight_cov.shape
        ((3, 6), (6, 6))
        """
        return self.condition_on(ViaPoint(t, position, velocity, position_std, velocity_std, dofs))

    def condition_on(self, via_points: ViaPoint | Sequence[ViaPoint]) -> ProMP:
        """Condition on several via-points in one joint solve.

        Parameters
        ----------
        via_points : sequence of ViaPoint
            The via-points (a single ViaPoint is accepted too).

        Returns
        -------
        ProMP
            The conditioned primitive; its ``via_points`` gain these.

        Raises
        ------
        ValueError
            Times outside the movement, targets of the wrong size, negative std, or exact
            via-points that contradict each other or the distribution's support.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(12),
        ...                 weight_cov=np.eye(12), duration=1.0, dof_names=("x", "y"))
        >>> q = p.condition_on([promp.ViaPoint(0.2, position=[1.0], dofs=["x"]),
        ...                     promp.ViaPoint(0.8, velocity=[0.5, 0.0], velocity_std=0.01)])
        >>> np.round(q.trajectory([0.2]).position_mean[0, 0], 9)
        np.float64(1.0)
        """
        obs, vps = conditioning.via_point_observations(
            via_points, self.basis, self._phase(), self.n_dofs, self.dof_names, self.batch_shape
        )
        cache = self.__dict__.get("_gain_cache")
        if cache is None:  # this primitive's reusable updates (its covariance never changes)
            cache = {}
            object.__setattr__(self, "_gain_cache", cache)
        post = conditioning.condition(
            self.weight_mean, self.weight_cov, obs, "via_points", cache=cache
        )
        return self._new(
            weight_mean=post.mean, weight_cov=post.cov, via_points=self.via_points + vps
        )

    def condition_linear(
        self, t: ArrayLike, matrix: ArrayLike, value: ArrayLike, cov: ArrayLike
    ) -> ProMP:
        """Condition on linear-Gaussian observations ``matrix @ [q_t, qd_t] ~ N(value, cov)``.

        The primitive underneath via-points (a via-point is a unit row on one DoF's position or
        velocity) and task-space conditioning (a row of a kinematic Jacobian): all times and
        rows are solved together, in one PSD-safe update (seed eq. 8-11 with ``H = A Psi_t``).

        Parameters
        ----------
        t : float or array_like
            Scalar, or shape ``(n_times,)``: times in seconds (within ``[0, duration]`` for a
            stroke basis); a time may repeat.
        matrix : array_like
            Shape ``(n_obs, 2 * n_dofs)``, the same at every time, or ``(n_times, n_obs,
            2 * n_dofs)``: rows over the state ``[q_1..q_D, qd_1..qd_D]``.
        value : array_like
            Shape ``(n_obs,)``, the same at every time, or ``(n_times, n_obs)``: the observed
            values.
        cov : array_like
            Shape ``(n_obs, n_obs)`` or ``(n_times, n_obs, n_obs)``: symmetric PSD covariance
            of the observation at each time; zero means exact. Observations at different
            times are independent.

        Returns
        -------
        ProMP
            The posterior primitive (its ``via_points`` are unchanged: these observations are
            not via-points).

        Raises
        ------
        ValueError
            Times outside the movement, non-finite values, wrong shapes, a ``cov`` that is not
            symmetric PSD.
        ConditioningError
            Exact observations that contradict each other or the distribution's support.

        Warns
        -----
        PlausibilityWarning
            An observation more than 5 prior standard deviations from the primitive's mean.

        See Also
        --------
        condition : A position and/or velocity at one time.
        condition_on : Several via-points.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(6), weight_mean=np.zeros(12),
        ...                 weight_cov=np.eye(12), duration=1.0)
        >>> a = np.array([[1.0, 1.0, 0.0, 0.0]])  # q_0 + q_1
        >>> q = p.condition_linear(0.5, a, [1.0], np.zeros((1, 1)))
        >>> round(float(q.trajectory([0.5]).position_mean[0].sum()), 9)
        1.0
        """
        obs = conditioning.linear_observations(
            t, matrix, value, cov, self.basis, self._phase(), self.n_dofs
        )
        return self._condition_observations(obs, warn=True)

    def _condition_linear_rows(
        self, t: FloatArray, matrix: FloatArray, value: FloatArray, cov: FloatArray
    ) -> ProMP:
        """:meth:`condition_linear` on arrays promp made itself, without their validation or
        plausibility warnings (task-space conditioning judges plausibility in task space):
        checked times ``t (n_t,)``, float64 ``matrix (n_t, n_obs, 2 n_dofs)``, ``value (n_t,
        n_obs)`` and symmetric PSD ``cov (n_t, n_obs, n_obs)``."""
        tt = conditioning.within_movement(t, self.basis, self._phase())
        obs = conditioning.linear_rows(tt, matrix, value, cov, self.basis, self._phase())
        return self._condition_observations(obs, warn=False)

    def _condition_observations(self, obs: conditioning.Observations, *, warn: bool) -> ProMP:
        post = conditioning.condition(
            self.weight_mean, self.weight_cov, obs, "condition_linear", warn=warn
        )
        return self._new(weight_mean=post.mean, weight_cov=post.cov)

    def _new(self, **changes: Any) -> ProMP:
        """A new value from results of promp's own operations: the lean path.

        Nothing is validated again and frozen arrays are shared, not copied (every operation
        hands over fresh arrays it has frozen, or arrays of this value); the cached weight
        factor is kept when the covariance is.
        """
        new = object.__new__(type(self))
        vals = {name: getattr(self, name) for name in _FIELDS}
        vals.update(changes)
        vals["duration"] = float(vals["phase"].duration)
        vals["weight_mean"] = _adopt(vals["weight_mean"])
        vals["weight_cov"] = _adopt(vals["weight_cov"])
        if vals["observation_noise"] is not None:
            vals["observation_noise"] = _adopt(vals["observation_noise"])
        cached = self.__dict__.get("_factor_cache")
        if cached is not None and vals["weight_cov"] is self.weight_cov:
            vals["_factor_cache"] = cached
        new.__dict__.update(vals)  # a frozen dataclass: its fields live in __dict__
        return new

    def retimed(self, duration: float) -> ProMP:
        """The same primitive executed over ``duration`` seconds (speed scaled).

        Parameters
        ----------
        duration : float
            The new duration in seconds, > 0.

        Returns
        -------
        ProMP
            The retimed primitive (via-point times scaled with it).

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.arange(4.0),
        ...                 weight_cov=np.eye(4), duration=1.0)
        >>> slow = p.retimed(2.0)
        >>> bool(np.allclose(slow.mean_positions([1.0]), p.mean_positions([0.5])))
        True
        """
        phase = self._phase().retimed(duration)
        f = phase.duration / self._phase().duration
        vps = tuple(replace(v, t=v.t * f) for v in self.via_points)
        return self._new(duration=None, phase=phase, via_points=vps)

    def with_phase(self, phase: Phase) -> ProMP:
        """The same primitive executed with another phase (e.g. a non-linear speed profile).

        Parameters
        ----------
        phase : LinearPhase or SpeedProfilePhase
            The new phase.

        Returns
        -------
        ProMP
            The primitive on the new phase (its via-points are dropped: their times refer to
            the old one).

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.arange(4.0),
        ...                 weight_cov=np.eye(4), duration=1.0)
        >>> q = p.with_phase(promp.SpeedProfilePhase([0.0, 1.0, 2.0], [1.0, 3.0, 1.0]))
        >>> q.duration
        2.0
        """
        check_phase(phase)
        return self._new(duration=None, phase=phase, via_points=())

    def unbatched(self, index: int) -> ProMP:
        """Member ``index`` of a batched primitive.

        Parameters
        ----------
        index : int
            In ``[-n_batch, n_batch)``.

        Returns
        -------
        ProMP
            The unbatched member.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.zeros(4),
        ...                 weight_cov=np.eye(4), duration=1.0)
        >>> many = p.condition(1.0, position=np.array([[0.0], [1.0]]))
        >>> np.round(many.unbatched(1).mean_positions([1.0]), 9)
        array([[1.]])
        """
        if not self.batch_shape:
            raise ValueError("the primitive is not batched")
        i, n = check_int(index, "index"), self.batch_shape[0]
        if not -n <= i < n:
            raise ValueError(f"`index` must be in [-{n}, {n}) for a batch of {n}, got {i}")
        return self._new(weight_mean=self.weight_mean[i])

    # ---------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """Plain data (arrays and builtins) describing the primitive; see :mod:`promp.io`.

        Returns
        -------
        dict
            Basis, phase, weights, noise, names, fit info and via-points.
        """
        return {
            "basis": self.basis.to_dict(),
            "phase": self._phase().to_dict(),
            "weight_mean": self.weight_mean,
            "weight_cov": self.weight_cov,
            "observation_noise": self.observation_noise,
            "dof_names": None if self.dof_names is None else list(self.dof_names),
            "fit_info": None if self.fit_info is None else self.fit_info.to_dict(),
            "via_points": [
                {
                    "t": v.t,
                    "position": v.position,
                    "velocity": v.velocity,
                    "position_std": v.position_std,
                    "velocity_std": v.velocity_std,
                    "dofs": None if v.dofs is None else list(v.dofs),
                }
                for v in self.via_points
            ],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ProMP:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            As :meth:`to_dict` returns it (arrays may be lists).

        Returns
        -------
        ProMP
            The validated primitive.
        """
        if not isinstance(d.get("basis"), dict) or not isinstance(d.get("phase"), dict):
            raise TypeError("`basis` and `phase` must be objects")
        return cls(
            basis=basis_from_dict(d["basis"]),
            weight_mean=d["weight_mean"],
            weight_cov=d["weight_cov"],
            phase=phase_from_dict(d["phase"]),
            observation_noise=d.get("observation_noise"),
            dof_names=d.get("dof_names"),
            fit_info=d.get("fit_info"),
            via_points=tuple(ViaPoint(**v) for v in d.get("via_points", [])),
        )

    def save(self, path: str) -> None:
        """Write a versioned model file (JSON, no pickle); see :func:`promp.load`.

        Parameters
        ----------
        path : str or os.PathLike
            Where to write.

        Examples
        --------
        >>> import numpy as np, promp, tempfile, os
        >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.zeros(3),
        ...                 weight_cov=np.eye(3), duration=1.0)
        >>> path = os.path.join(tempfile.mkdtemp(), "model.json")
        >>> p.save(path)
        >>> bool(np.array_equal(promp.load(path).weight_cov, p.weight_cov))
        True
        """
        save_model(self, path)

    @classmethod
    def load(cls, path: str) -> ProMP:
        """Read a model file written by :meth:`save` (see :func:`promp.load`).

        Parameters
        ----------
        path : str or os.PathLike
            The model file.

        Returns
        -------
        ProMP
            The primitive.

        Raises
        ------
        ModelFileError
            Not a model file of this kind, corrupt or hostile content.

        Examples
        --------
        >>> import numpy as np, promp, tempfile, os
        >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.zeros(3),
        ...                 weight_cov=np.eye(3), duration=1.0)
        >>> path = os.path.join(tempfile.mkdtemp(), "model.json")
        >>> p.save(path)
        >>> promp.ProMP.load(path).n_weights
        3
        """
        model = load_model(path)
        if not isinstance(model, cls):
            raise ModelFileError(
                f"{str(path)!r} holds a {type(model).__name__}, not a {cls.__name__}; read it "
                "with promp.load"
            )
        return model

    # ---------------------------------------------------------------------- partial observations
    # Thin wrappers over promp.phase_estimation (arrays in, arrays out; it imports no ProMP).
    def estimate_phase(
        self,
        positions: ArrayLike,
        t: ArrayLike,
        *,
        dofs: Sequence[int | str] | None = None,
        durations: ArrayLike | None = None,
        n_candidates: int = 50,
    ) -> Any:
        """Estimate the total duration (phase speed) of a partially observed movement.

        The exact marginal likelihood of the observed samples (observation noise included) is
        evaluated for every candidate duration, vectorised over the candidates, and combined
        with the log-normal prior of the demonstrations' durations (``fit_info``; see
        :func:`promp.phase_estimation.duration_prior`).

        Parameters
        ----------
        positions : array_like, shape (n_obs, n_selected)
            Observed positions of the DoFs ``dofs``.
        t : array_like, shape (n_obs,)
            Their times in seconds since the movement's onset: ``t[0] >= 0``, strictly
            increasing, any spacing, possibly a small part of the movement.
        dofs : sequence of int or str, optional
            The observed DoFs (indices or names); default all.
        durations : array_like, shape (n_candidates,), optional
            Explicit candidate durations (s, increasing); default a log-spaced grid over the
            prior's +-3.5 log-std.
        n_candidates : int
            Size of the default grid.

        Returns
        -------
        PhaseEstimate
            MAP ``duration``, the candidates' ``posterior``, ``log_evidence`` and ``phase``.

        Raises
        ------
        ValueError
            Empty, negative or non-increasing ``t``, wrong shapes, unknown DoFs, no positive
            observation noise, a batched primitive, or (``PhaseSupportError``) an observation
            longer than every candidate duration.

        Examples
        --------
        >>> import numpy as np, promp
        >>> times = [np.linspace(0, d, 100) for d in (0.8, 1.0, 1.2, 1.1, 0.9)]
        >>> demos = [np.c_[np.sin(np.pi * t / t[-1]), t / t[-1]] for t in times]
        >>> p = promp.ProMP.fit(demos, promp.GaussianBasis(8), times=times)
        >>> t = np.linspace(0, 0.6, 30)  # the first half of a 1.2 s movement
        >>> est = p.estimate_phase(np.c_[np.sin(np.pi * t / 1.2), t / 1.2], t)
        >>> bool(abs(est.duration - 1.2) < 0.05), round(float(est.posterior.sum()), 6)
        (True, 1.0)
        """
        from .phase_estimation import check_observation, duration_prior, estimate

        if self.batch_shape:
            raise ValueError("estimate_phase needs an unbatched primitive")
        if self.observation_noise is None or np.any(self.observation_noise <= 0):
            raise ValueError(
                "estimate_phase needs a positive `observation_noise` (fit the primitive with EM)"
            )
        idx = self._dof_index(dofs, "dofs")
        y, tt = check_observation(positions, t, idx.size)
        log_mean, log_std = duration_prior(self.fit_info, self._phase().duration)
        return estimate(
            self.basis,
            self._phase(),
            self.weight_mean,
            self.weight_cov,
            self.observation_noise,
            idx,
            y,
            tt,
            log_mean,
            log_std,
            durations=durations,
            n_candidates=n_candidates,
        )

    def condition_on_observation(
        self,
        positions: ArrayLike,
        t: ArrayLike,
        *,
        dofs: Sequence[int | str] | None = None,
        duration: float | None = None,
    ) -> ProMP:
        """Retime to the movement's duration and condition on every observed sample jointly.

        The result predicts the rest of the movement and every unobserved DoF: a primitive
        fitted on human and robot DoFs together is an Interaction ProMP (observe the human's
        DoFs, read the robot's).

        Parameters
        ----------
        positions : array_like, shape (n_obs, n_selected)
            Observed positions of the DoFs ``dofs``.
        t : array_like, shape (n_obs,)
            Their times in seconds since the onset (``>= 0``, increasing, ``<= duration``).
        dofs : sequence of int or str, optional
            The observed DoFs (indices or names); default all.
        duration : float, optional
            Total duration in seconds; default the MAP estimate of :meth:`estimate_phase`.

        Returns
        -------
        ProMP
            Retimed to ``duration`` and conditioned with the observation noise (exactly, when
            the primitive has no noise: then more samples than weights usually contradict).

        Raises
        ------
        ValueError
            As :meth:`estimate_phase`; an observation beyond ``duration``;
            ``ConditioningError`` for exact observations the weights cannot explain.

        Examples
        --------
        >>> import numpy as np, promp
        >>> times = [np.linspace(0, d, 100) for d in (0.8, 1.0, 1.2, 1.1, 0.9)]
        >>> demos = [np.c_[np.sin(np.pi * t / t[-1]) * a, a * t / t[-1]]
        ...          for t, a in zip(times, (1.0, 1.2, 0.8, 1.1, 0.9))]
        >>> p = promp.ProMP.fit(demos, promp.GaussianBasis(8), times=times)
        >>> t = np.linspace(0, 0.5, 25)  # observe DoF 0 only, of a 1.0 s movement, a = 1.2
        >>> q = p.condition_on_observation(np.c_[1.2 * np.sin(np.pi * t)], t, dofs=[0])
        >>> end = q.mean_positions([q.duration])[0]  # DoF 1 predicted from DoF 0
        >>> bool(abs(q.duration - 1.0) < 0.1), bool(abs(end[1] - 1.2) < 0.1)
        (True, True)
        """
        from .phase_estimation import check_observation, observation_posterior

        if self.batch_shape:
            raise ValueError("condition_on_observation needs an unbatched primitive")
        idx = self._dof_index(dofs, "dofs")
        y, tt = check_observation(positions, t, idx.size)
        if duration is None:
            duration = self.estimate_phase(y, tt, dofs=list(idx)).duration
        q = self.retimed(check_scalar(duration, "duration", low=0.0, low_inclusive=False))
        p0 = q._features(q._check_t(tt, "t"), 0)[0]
        post = observation_posterior(
            q.weight_mean, q.weight_cov, q._factor(), p0, y, idx, q.observation_noise
        )
        mean, cov = np.array(post.mean, dtype=float), np.array(post.cov, dtype=float)
        mean.setflags(write=False)
        cov.setflags(write=False)
        return q._new(weight_mean=mean, weight_cov=cov)

    def demo_log_likelihood(self, positions: ArrayLike, times: ArrayLike) -> float:
        """Marginal log-density of a held-out demonstration on its own clock.

        The demonstration may start at any time and last its own duration: it is mapped onto
        the phase by its own time span, as :meth:`fit` saw the demonstrations (a periodic basis:
        ``(t - t_0) / duration``). The duration itself is not scored.

        Parameters
        ----------
        positions : array_like, shape (n_steps, n_dofs)
            The demonstration.
        times : array_like, shape (n_steps,)
            Its sample times (strictly increasing, any start, at least 2).

        Returns
        -------
        float
            ``log N(vec Y | Psi mu_w, Psi Sigma_w Psi^T + sigma^2 I)`` at the normalised phases.

        Raises
        ------
        ValueError
            Bad shapes, fewer than 2 samples, no positive observation noise, a batched primitive.

        Examples
        --------
        >>> import numpy as np, promp
        >>> t = np.linspace(0, 1, 50)
        >>> p = promp.ProMP.fit([np.c_[np.sin(np.pi * t) * a] for a in (0.9, 1.0, 1.1)],
        ...                     promp.GaussianBasis(6), dt=t[1])
        >>> s = np.linspace(3.0, 5.0, 80)  # the same shape, later and slower
        >>> near = p.demo_log_likelihood(np.c_[np.sin(np.pi * (s - 3) / 2)], s)
        >>> far = p.demo_log_likelihood(np.c_[np.cos(np.pi * (s - 3) / 2)], s)
        >>> bool(near > far)
        True
        """
        from .phase_estimation import log_marginals

        if self.batch_shape:
            raise ValueError("demo_log_likelihood needs an unbatched primitive")
        noise = self.observation_noise
        if noise is None or np.any(noise <= 0):
            raise ValueError("demo_log_likelihood needs a positive `observation_noise`")
        tt = check_times(times, "times")
        if tt.shape[0] < 2:
            raise ValueError(f"`times` must have at least 2 samples, got {tt.shape[0]}")
        y = check_array(positions, "positions", shape=(tt.shape[0], self.n_dofs))
        span = self._phase().duration if self.basis.periodic else tt[-1] - tt[0]
        z = self._phase().z((tt - tt[0]) * (self._phase().duration / span))
        zz = np.clip(z, 0.0, 1.0)[None] if not self.basis.periodic else z[None]
        k = self.n_basis
        return float(
            log_marginals(
                self.basis,
                np.ascontiguousarray(zz, dtype=float),
                y,
                self.weight_mean.reshape(self.n_dofs, k),
                self.weight_cov,
                noise**2,
            )[0]
        )

    # ---------------------------------------------------------------------- task space
    def condition_task(
        self,
        t: ArrayLike,
        kinematics: Any,
        *,
        position: ArrayLike | None = None,
        orientation: ArrayLike | None = None,
        position_std: ArrayLike = 0.0,
        orientation_std: ArrayLike = 0.0,
        max_iter: int = 20,
        tol: float = 1e-6,
        via_points: Sequence[ViaPoint] = (),
    ) -> ProMP:
        """Condition on end-effector positions and/or orientations at times ``t``.

        Iterated linearisation of the kinematics around the posterior mean (Gauss-Newton /
        iterated EKF); redundancy is resolved by the primitive's own distribution. The result's
        :attr:`task_conditioning` reports iterations, convergence and errors. See
        :func:`promp.task_space.condition_task` for the parameters, warnings and errors.

        Parameters
        ----------
        t : float or array_like, shape (n_via,)
            Times (s), strictly increasing.
        kinematics : Kinematics
            The robot's forward kinematics (e.g. :class:`promp.sim.MujocoKinematics`).
        position : array_like, shape (3,) or (n_via, 3), optional
            Desired end-effector positions (m).
        orientation : array_like, shape (4,) or (n_via, 4), optional
            Desired orientations, quaternions ``[w, x, y, z]``.
        position_std : float or array_like, shape (n_via,), default 0
            Desired accuracy (m); 0 means exact.
        orientation_std : float or array_like, shape (n_via,), default 0
            Desired accuracy (rad, tangent space); 0 means exact.
        max_iter : int, default 20
            Most iterations.
        tol : float, default 1e-6
            Convergence tolerance on the change of the mean posture.
        via_points : sequence of ViaPoint, optional
            Joint-space via-points conditioned on in the same posterior.

        Returns
        -------
        ProMP
            The conditioned primitive.

        Examples
        --------
        >>> import numpy as np, promp
        >>> arm = promp.PlanarArm([1.0, 1.0])
        >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.full(10, 0.6),
        ...                 weight_cov=0.1 * np.eye(10), duration=1.0)
        >>> q = p.condition_task(0.5, arm, position=[1.1, 1.5, 0.0])
        >>> pos, _ = arm.forward(q.mean_positions([0.5])[0])
        >>> np.round(pos, 9), q.task_conditioning.converged
        (array([1.1, 1.5, 0. ]), True)
        """
        from .task_space import condition_task

        res = condition_task(
            self,
            t,
            kinematics,
            position=position,
            orientation=orientation,
            position_std=position_std,
            orientation_std=orientation_std,
            max_iter=max_iter,
            tol=tol,
            via_points=via_points,
        )
        out = self._new(
            weight_mean=res.weight_mean,
            weight_cov=res.weight_cov,
            via_points=self.via_points + tuple(via_points),
        )
        object.__setattr__(out, "_task_conditioning", res)
        return out

    @property
    def task_conditioning(self) -> Any:
        """The :class:`promp.task_space.TaskConditioning` report that made this primitive.

        ``None`` unless the primitive is the result of :meth:`condition_task` (later
        operations return new primitives without it).
        """
        return self.__dict__.get("_task_conditioning")

    def task_trajectory(self, t: ArrayLike, kinematics: Any, method: str = "linearized") -> Any:
        """Per-step mean and covariance of the end-effector pose.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times (s), strictly increasing.
        kinematics : Kinematics
            The robot's forward kinematics.
        method : {"linearized", "unscented"}, default "linearized"
            First-order propagation, or the unscented transform with ``2 n_dofs`` sigma
            points; see :func:`promp.task_space.task_trajectory`.

        Returns
        -------
        TaskTrajectory
            Mean positions ``(n_steps, 3)``, quaternions ``(n_steps, 4)`` and covariances
            ``(n_steps, 6, 6)`` of ``[position, rotation vector]``.

        Examples
        --------
        >>> import numpy as np, promp
        >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.zeros(8),
        ...                 weight_cov=0.01 * np.eye(8), duration=1.0)
        >>> tr = p.task_trajectory([0.0, 1.0], promp.PlanarArm([1.0, 1.0]), method="unscented")
        >>> tr.position.shape, tr.orientation.shape, tr.cov.shape
        ((2, 3), (2, 4), (2, 6, 6))
        """
        from .task_space import task_trajectory

        return task_trajectory(self, t, kinematics, method)  # type: ignore[arg-type]


_FIELDS = tuple(f.name for f in fields(ProMP))


def product(primitives: Sequence[ProMP], activations: ArrayLike | None = None) -> ProMP:
    """Co-activate primitives: ``p(w) ~ prod_i p_i(w)^{alpha_i}`` (seed eq. 12).

    All primitives need the same basis, phase and DoFs, and full-rank covariances (the EM
    learner guarantees this).

    The product is formed in covariance form, without inverses of the factors' covariances
    (:func:`promp.gaussian.product`), so a factor conditioned to high accuracy keeps its
    via-points.

    Parameters
    ----------
    primitives : sequence of ProMP
        Unbatched primitives with the same basis, phase and DoFs.
    activations : array_like, optional
        Shape ``(n_primitives,)``: exponents >= 0, not all zero (default ones).

    Returns
    -------
    ProMP
        The product, with the via-points of all factors.

    Examples
    --------
    >>> import numpy as np, promp
    >>> b = promp.GaussianBasis(3)
    >>> p = promp.ProMP(basis=b, weight_mean=np.zeros(3), weight_cov=np.eye(3), duration=1.0)
    >>> q = promp.ProMP(basis=b, weight_mean=np.ones(3), weight_cov=np.eye(3), duration=1.0)
    >>> promp.product([p, q]).weight_mean
    array([0.5, 0.5, 0.5])
    """
    if isinstance(primitives, ProMP) or not isinstance(primitives, Sequence):
        raise TypeError("`primitives` must be a sequence of ProMP")
    ps = list(primitives)
    if not ps:
        raise ValueError("`primitives` must not be empty")
    for i, p in enumerate(ps):
        if not isinstance(p, ProMP):
            raise TypeError(f"`primitives[{i}]` must be a ProMP, got {type(p).__name__}")
        if p.batch_shape:
            raise ValueError(f"`primitives[{i}]` is batched; products need unbatched primitives")
        if p.basis != ps[0].basis:
            raise ValueError(f"`primitives[{i}]` has basis {p.basis}, expected {ps[0].basis}")
        if p.n_dofs != ps[0].n_dofs:
            raise ValueError(f"`primitives[{i}]` has {p.n_dofs} DoFs, expected {ps[0].n_dofs}")
        if not _same_phase(p._phase(), ps[0]._phase()):
            raise ValueError(f"`primitives[{i}]` has another phase/duration than primitives[0]")
    if activations is None:
        alpha = np.ones(len(ps))
    else:
        alpha = check_array(activations, "activations", shape=(len(ps),))
        if np.any(alpha < 0) or not np.any(alpha > 0):
            raise ValueError(f"`activations` must be >= 0 and not all zero, got {alpha}")
    g, noise = conditioning.product(
        [p.weight_mean for p in ps],
        [p.weight_cov for p in ps],
        [p.observation_noise for p in ps],
        alpha,
    )
    return ps[0]._new(
        weight_mean=g.mean,
        weight_cov=g.cov,
        observation_noise=noise,
        via_points=tuple(v for p in ps for v in p.via_points),
        fit_info=None,
    )


register_kind("promp", ProMP)
