"""Contextual ProMPs: a joint Gaussian (mixture) over a task context and the weights.

A context ``c`` (a target or ball position, ``(n_context,)``) and a demonstration's weights
``w`` are jointly ``sum_j pi_j N([c; w] | m_j, C_j)``; one component is a joint Gaussian
(linear dependence of the movement on the context), several capture a nonlinear one. The joint
is learned by the exact EM of :func:`promp.mixture.mixture_em` with the weights latent (each
component written as ``c ~ N(mu_c, Sigma_cc)`` and ``w | c ~ N(A^T c + b, Sigma_w|c)``, the
same joint), so the observation noise is learned and a component with few demonstrations keeps
:meth:`promp.ProMP.fit`'s prior. For a new context, :meth:`ContextualProMP.given` returns the
ProMP of Gaussian mixture regression (GMR), moment-matched to one Gaussian, or the conditional
:class:`promp.ProMPMixture`. movement_primitives offers the same model through ``gmr`` on
per-demonstration least-squares weights.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._lazy import lazy_module
from ._validation import check_array, check_int, check_rng, check_scalar, check_std
from ._validation import frozen_copy as _ro
from .basis import Basis, basis_from_dict, check_basis
from .demonstrations import Demonstrations
from .fitting import FitInfo, duration_distribution, unpack_demonstrations
from .io import register_kind, save_model
from .mixture import ProMPMixture
from .mixture_em import mixture_em_restarts, prepare
from .phase import LinearPhase, Phase, check_phase, phase_from_dict
from .phase_estimation import logsumexp
from .primitive import ProMP

sla = lazy_module("scipy.linalg")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ContextualProMP:
    """A Gaussian mixture over ``[context, weights]`` and the basis, phase and noise of a ProMP.

    Parameters
    ----------
    basis : GaussianBasis or VonMisesBasis
        The basis of the weights.
    weights : array_like, shape (n_components,)
        Mixing weights (>= 0, sum 1).
    means : array_like, shape (n_components, n_context + n_weights)
        Joint means, context first.
    covs : array_like, shape (n_components, n_context + n_weights, n_context + n_weights)
        Joint covariances (symmetric PSD, context block positive definite).
    n_context : int
        Dimension of the context.
    phase : LinearPhase or SpeedProfilePhase
        The primitives' phase (its duration is the nominal duration).
    observation_noise : array_like, shape (n_components, n_dofs), optional
        Noise standard deviations per component.
    dof_names : tuple of str, optional
        Names of the DoFs.
    fit_info : dict, optional
        What :meth:`fit` recorded.

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 50)
    >>> goals = np.linspace(-1.0, 1.0, 8)[:, None]
    >>> demos = [np.c_[g * np.sin(np.pi * t / 2)] for g in goals[:, 0]]
    >>> cp = promp.ContextualProMP.fit(demos, goals, promp.GaussianBasis(6), dt=t[1])
    >>> p = cp.given([0.5])
    >>> round(float(p.mean_positions([1.0])[0, 0]), 2)
    0.5
    """

    basis: Basis
    weights: FloatArray
    means: FloatArray
    covs: FloatArray
    n_context: int
    phase: Phase = field(default_factory=lambda: LinearPhase(1.0))
    observation_noise: FloatArray | None = None
    dof_names: tuple[str, ...] | None = None
    fit_info: dict[str, Any] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        basis = check_basis(self.basis)
        nc = check_int(self.n_context, "n_context", low=1)
        w = check_array(self.weights, "weights", ndim=1)
        nj = w.shape[0]
        if np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-9):
            raise ValueError(f"`weights` must be >= 0 and sum to 1, got {w}")
        m = check_array(self.means, "means", ndim=2)
        if m.shape[0] != nj or m.shape[1] <= nc or (m.shape[1] - nc) % basis.n_basis:
            raise ValueError(
                f"`means` must have shape ({nj}, n_context + n_dofs * n_basis), got {m.shape}"
            )
        c = check_array(self.covs, "covs", shape=(nj, m.shape[1], m.shape[1]))
        if not np.allclose(c, np.swapaxes(c, 1, 2), rtol=1e-8, atol=1e-12 * np.abs(c).max()):
            raise ValueError("`covs` must be symmetric")
        n_dofs = (m.shape[1] - nc) // basis.n_basis
        noise = self.observation_noise
        if noise is not None:
            noise = check_array(noise, "observation_noise", shape=(nj, n_dofs))
            for j in range(nj):
                check_std(noise[j], "observation_noise", n_dofs)
        names = None if self.dof_names is None else tuple(str(s) for s in self.dof_names)
        if names is not None and (len(names) != n_dofs or len(set(names)) != n_dofs):
            raise ValueError(f"`dof_names` must be {n_dofs} distinct names, got {names}")
        object.__setattr__(self, "basis", basis)
        object.__setattr__(self, "n_context", nc)
        object.__setattr__(self, "weights", _ro(w / w.sum()))
        object.__setattr__(self, "means", _ro(m))
        object.__setattr__(self, "covs", _ro(gaussian.symmetrize(c)))
        object.__setattr__(self, "phase", check_phase(self.phase))
        object.__setattr__(self, "observation_noise", None if noise is None else _ro(noise))
        object.__setattr__(self, "dof_names", names)

    @property
    def n_components(self) -> int:
        """Number of joint Gaussian components."""
        return int(self.weights.shape[0])

    @property
    def n_weights(self) -> int:
        """Weights of the primitive (n_dofs * n_basis)."""
        return int(self.means.shape[1] - self.n_context)

    @property
    def n_dofs(self) -> int:
        """Degrees of freedom of the primitive."""
        return self.n_weights // self.basis.n_basis

    @property
    def duration(self) -> float:
        """Nominal duration in seconds."""
        return float(self.phase.duration)

    # ---------------------------------------------------------------------- learning
    @classmethod
    def fit(
        cls,
        demos: Demonstrations | Sequence[ArrayLike],
        contexts: ArrayLike,
        basis: Basis,
        *,
        n_components: int = 1,
        times: Sequence[ArrayLike] | None = None,
        dt: float | None = None,
        rng: np.random.Generator | int | None = None,
        dof_names: Sequence[str] | None = None,
        max_iter: int = 300,
        tol: float = 1e-7,
        prior_strength: float = 1.0,
        prior_scale: float = 0.1,
        n_init: int = 1,
    ) -> ContextualProMP:
        """Learn the joint distribution of contexts and weights by EM.

        Parameters
        ----------
        demos : Demonstrations or sequence of array_like
            ``(n_steps_i, n_dofs)`` demonstrations.
            A :class:`promp.Demonstrations` gives its positions, with its times and DoF
            names unless ``times``/``dt`` or ``dof_names`` are given.
        contexts : array_like, shape (n_demos, n_context)
            The context of each demonstration (1-D: one context value per demo).
        basis : GaussianBasis or VonMisesBasis
            The basis of the weights.
        n_components : int
            1 for a joint Gaussian (linear dependence), more for a mixture (nonlinear).
        times : sequence of array_like, optional
            One strictly increasing time array per demonstration.
        dt : float, optional
            A common sampling period (instead of ``times``).
        rng : Generator, int or None
            Seed of the k-means++ seeding over the contexts and weights.
        dof_names : sequence of str, optional
            Names of the DoFs.
        max_iter, tol, prior_strength, prior_scale : int, float, float, float
            As :meth:`ProMPMixture.fit`.
        n_init : int
            EM runs from different seedings; the one of highest likelihood is kept.

        Returns
        -------
        ContextualProMP
            The joint model.

        Raises
        ------
        ValueError
            Contexts of the wrong shape or not finite, ``n_components`` > demos, a collapsing
            component, and the input errors of :meth:`ProMP.fit`.
        """
        arrays, times, dof_names = unpack_demonstrations(demos, times, dt, None, dof_names)
        prep = prepare(arrays, basis, times, dt)
        n = prep.stats.n_demos
        ctx = check_array(contexts, "contexts", ndim=(1, 2))
        if ctx.ndim == 1:
            ctx = ctx[:, None]
        if ctx.shape[0] != n:
            raise ValueError(f"`contexts` must have {n} rows (one per demo), got {ctx.shape[0]}")
        nj = check_int(n_components, "n_components", low=1)
        if nj > n:
            raise ValueError(f"`n_components` must be <= the number of demos ({n}), got {nj}")
        res = mixture_em_restarts(
            prep.stats,
            nj,
            check_int(n_init, "n_init", low=1),
            check_rng(rng),
            contexts=ctx,
            max_iter=check_int(max_iter, "max_iter", low=1),
            tol=check_scalar(tol, "tol", low=0.0),
            prior_strength=check_scalar(
                prior_strength, "prior_strength", low=0.0, low_inclusive=False
            ),
            prior_scale=check_scalar(prior_scale, "prior_scale", low=0.0, low_inclusive=False),
        )
        nc = ctx.shape[1]
        a, b = res.coef[:, :nc, :], res.coef[:, nc, :]  # (J, nc, nw), (J, nw)
        mu_w = np.einsum("jc,jcw->jw", res.ctx_mean, a) + b
        s_cw = res.ctx_cov @ a  # (J, nc, nw)
        s_ww = res.cov + np.swapaxes(a, 1, 2) @ s_cw
        means = np.concatenate([res.ctx_mean, mu_w], axis=1)
        covs = np.block([[res.ctx_cov, s_cw], [np.swapaxes(s_cw, 1, 2), s_ww]])
        log_mean, log_std = duration_distribution(prep.durations)
        info = {
            "method": "contextual_em",
            "n_demos": n,
            "n_iter": res.n_iter,
            "converged": res.converged,
            "log_likelihood": float(res.log_likelihood[-1]),
            "durations": prep.durations.tolist(),
            "duration_log_mean": log_mean,
            "duration_log_std": log_std,
        }
        return cls(
            basis=basis,
            weights=res.weights,
            means=means,
            covs=covs,
            n_context=nc,
            phase=LinearPhase(float(np.mean(prep.durations))),
            observation_noise=np.sqrt(res.noise_var),
            dof_names=None if dof_names is None else tuple(dof_names),
            fit_info=info,
        )

    # ---------------------------------------------------------------------- conditioning
    def given(self, context: ArrayLike, *, collapse: bool = True) -> ProMP | ProMPMixture:
        """The primitive for a new context (Gaussian mixture regression).

        Parameters
        ----------
        context : array_like, shape (n_context,)
            The new context (a scalar when ``n_context`` is 1).
        collapse : bool
            True: one ProMP, the conditional mixture moment-matched to one Gaussian. False: the
            conditional :class:`ProMPMixture` (each component's conditional Gaussian, weighted
            by its density of the context).

        Returns
        -------
        ProMP or ProMPMixture
            The conditional distribution of the weights.

        Raises
        ------
        ValueError
            A context of the wrong size or not finite.
        TypeError
            ``collapse`` not a bool.
        """
        if not isinstance(collapse, (bool, np.bool_)):
            raise TypeError(f"`collapse` must be a bool, got {type(collapse).__name__}")
        c = np.atleast_1d(check_array(context, "context", ndim=(0, 1)))
        if c.shape != (self.n_context,):
            raise ValueError(f"`context` must have {self.n_context} value(s), got {c.shape[0]}")
        nc = self.n_context
        means, covs, logh = [], [], []
        for j in range(self.n_components):  # components (a handful)
            m, s = self.means[j], self.covs[j]
            scc, swc = s[:nc, :nc], s[nc:, :nc]
            cf = sla.cho_factor(scc, lower=True)
            gain = sla.cho_solve(cf, swc.T).T  # (nw, nc)
            means.append(m[nc:] + gain @ (c - m[:nc]))
            covs.append(gaussian.symmetrize(s[nc:, nc:] - gain @ swc.T))
            with np.errstate(divide="ignore"):
                logh.append(np.log(self.weights[j]) + gaussian.logpdf(c, m[:nc], scc))
        lh = np.array(logh, dtype=float)
        h = np.exp(lh - logsumexp(lh))
        noise = self.observation_noise

        fi = self.fit_info or {}
        durs = fi.get("durations")
        info = (
            FitInfo.from_durations(durs, method=fi.get("method"), n_demos=fi.get("n_demos"))
            if durs
            else None
        )

        def prim(mean: FloatArray, cov: FloatArray, nz: FloatArray | None) -> ProMP:
            return ProMP(
                basis=self.basis,
                weight_mean=mean,
                weight_cov=cov,
                phase=self.phase,
                observation_noise=nz,
                dof_names=self.dof_names,
                fit_info=info,
            )

        if not collapse:
            comps = [
                prim(means[j], covs[j], None if noise is None else noise[j])
                for j in range(self.n_components)
            ]
            return ProMPMixture(tuple(comps), h, self.fit_info)
        mu = np.einsum("j,jw->w", h, np.stack(means))
        dev = np.stack(means) - mu
        cov = np.einsum("j,jab->ab", h, np.stack(covs)) + np.einsum("j,ja,jb->ab", h, dev, dev)
        nz = None if noise is None else np.sqrt(h @ noise**2)
        return prim(mu, gaussian.symmetrize(cov), nz)

    # ---------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """Plain data describing the model (``kind`` "contextual-promp").

        Returns
        -------
        dict
            Basis, phase, joint moments, noise, names and fit information.
        """
        return {
            "kind": "contextual-promp",
            "basis": self.basis.to_dict(),
            "phase": self.phase.to_dict(),
            "weights": self.weights,
            "means": self.means,
            "covs": self.covs,
            "n_context": self.n_context,
            "observation_noise": self.observation_noise,
            "dof_names": None if self.dof_names is None else list(self.dof_names),
            "fit_info": self.fit_info,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ContextualProMP:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            Output of :meth:`to_dict`.

        Returns
        -------
        ContextualProMP
            The model.
        """
        return cls(
            basis=basis_from_dict(d["basis"]),
            weights=d["weights"],
            means=d["means"],
            covs=d["covs"],
            n_context=d["n_context"],
            phase=phase_from_dict(d["phase"]),
            observation_noise=d.get("observation_noise"),
            dof_names=d.get("dof_names"),
            fit_info=d.get("fit_info"),
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a model file readable by :func:`promp.load`.

        Parameters
        ----------
        path : str or path-like
            The file to write (JSON).
        """
        save_model(self, path)


register_kind("contextual-promp", ContextualProMP)
