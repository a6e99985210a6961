"""Mixtures of ProMPs (Ewerton et al., ICRA 2015): several movement patterns in one model.

:class:`ProMPMixture` is a value above :class:`promp.ProMP` (a tuple of components and their
weights); it is learned by the EM of :mod:`promp.mixture_em` (exact, with the weights latent,
k-means++ seeding from ``rng``, every component keeping :meth:`promp.ProMP.fit`'s prior).
Conditioning, phase estimation and held-out scoring work component by component, the mixing
weights updated by each component's evidence.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._validation import (
    PlausibilityWarning,
    check_array,
    check_int,
    check_rng,
    check_scalar,
    check_sequence,
    check_times,
)
from ._validation import frozen_copy as _ro
from .basis import Basis
from .conditioning import ViaPoint, via_point_observations
from .demonstrations import Demonstrations
from .fitting import FitInfo, duration_distribution, unpack_demonstrations
from .io import register_kind, save_model
from .mixture_em import ComponentCollapseError, mixture_em_restarts, prepare
from .phase_estimation import (
    PhaseEstimate,
    candidate_grid,
    check_durations,
    duration_prior,
    logsumexp,
    prior_at,
)
from .primitive import ProMP

FloatArray = NDArray[np.float64]


# --------------------------------------------------------------------------- the value
def _check_components(components: Any, weights: Any) -> tuple[tuple[ProMP, ...], FloatArray]:
    if isinstance(components, ProMP) or not isinstance(components, Sequence) or not components:
        raise TypeError("`components` must be a non-empty sequence of ProMP")
    comps = tuple(components)
    for i, c in enumerate(comps):
        if not isinstance(c, ProMP):
            raise TypeError(f"`components[{i}]` must be a ProMP, got {type(c).__name__}")
        if c.batch_shape:
            raise ValueError(f"`components[{i}]` is batched; a mixture needs unbatched primitives")
        if c.basis != comps[0].basis or c.n_dofs != comps[0].n_dofs:
            raise ValueError(f"`components[{i}]` has another basis or DoF count than components[0]")
    w = check_array(weights, "weights", shape=(len(comps),))
    if np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-9):
        raise ValueError(f"`weights` must be >= 0 and sum to 1, got {w}")
    return comps, _ro(w / w.sum())


@dataclass(frozen=True, eq=False)
class ProMPMixture:
    """A mixture of ProMPs: ``p(w) = sum_j weights_j N(w | mu_j, Sigma_j)``.

    Parameters
    ----------
    components : sequence of ProMP
        The components (same basis and DoFs, unbatched).
    weights : array_like, shape (n_components,)
        Mixing weights, >= 0, summing to 1.
    fit_info : dict, optional
        What :meth:`fit` recorded (iterations, log-likelihood, durations, selection scores).

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 50)
    >>> demos = [np.c_[s * np.sin(np.pi * t) * a] for s in (1, -1) for a in (0.9, 1.0, 1.1)]
    >>> mix = promp.ProMPMixture.fit(demos, promp.GaussianBasis(6), 2, dt=t[1], rng=0)
    >>> np.round(np.sort(mix.weights), 3)
    array([0.5, 0.5])
    >>> sorted(np.round(c.mean_positions([0.5])[0, 0], 1) for c in mix.components)
    [np.float64(-1.0), np.float64(1.0)]
    """

    components: tuple[ProMP, ...]
    weights: FloatArray
    fit_info: dict[str, Any] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        comps, w = _check_components(self.components, self.weights)
        object.__setattr__(self, "components", comps)
        object.__setattr__(self, "weights", w)

    # ---------------------------------------------------------------------- shapes
    @property
    def n_components(self) -> int:
        """Number of components."""
        return len(self.components)

    @property
    def n_dofs(self) -> int:
        """Degrees of freedom."""
        return self.components[0].n_dofs

    @property
    def dof_names(self) -> tuple[str, ...] | None:
        """Names of the DoFs (of the first component)."""
        return self.components[0].dof_names

    @property
    def duration(self) -> float:
        """Duration of the first component, seconds (all share it after fitting)."""
        return float(self.components[0].duration)  # type: ignore[arg-type]

    # ---------------------------------------------------------------------- learning
    @classmethod
    def fit(
        cls,
        demos: Demonstrations | Sequence[ArrayLike],
        basis: Basis,
        n_components: int,
        *,
        times: Sequence[ArrayLike] | None = None,
        dt: float | None = None,
        rng: np.random.Generator | int | None = None,
        dof_names: Sequence[str] | None = None,
        max_iter: int = 300,
        tol: float = 1e-7,
        prior_strength: float = 1.0,
        prior_scale: float = 0.1,
        n_init: int = 1,
    ) -> ProMPMixture:
        """Learn a mixture of ProMPs by EM (k-means++ seeding from ``rng``).

        Parameters
        ----------
        demos : Demonstrations or sequence of array_like
            ``(n_steps_i, n_dofs)`` demonstrations, or an ``(n_demos, n_steps, n_dofs)`` array.
            A :class:`promp.Demonstrations` gives its positions, with its times and DoF
            names unless ``times``/``dt`` or ``dof_names`` are given.
        basis : GaussianBasis or VonMisesBasis
            The basis of every component.
        n_components : int
            Number of components, 1 <= n_components <= n_demos.
        times : sequence of array_like, optional
            One strictly increasing time array per demonstration (any start).
        dt : float, optional
            A common sampling period in seconds (instead of ``times``).
        rng : Generator, int or None
            Seed of the k-means++ seeding.
        dof_names : sequence of str, optional
            Names kept in the components.
        max_iter, tol : int, float
            EM stops when the relative log-likelihood change is below ``tol``.
        prior_strength, prior_scale : float
            The prior of :meth:`ProMP.fit`, from all the demonstrations' spread, per component.
        n_init : int
            EM runs from different seedings; the one of highest likelihood is kept.

        Returns
        -------
        ProMPMixture
            ``fit_info`` holds iterations, convergence, the log-likelihood, the
            responsibilities and the demonstrations' durations.

        Raises
        ------
        ValueError
            ``n_components`` > demos or < 1, fewer distinct demos than components, a component
            that collapses (empty), and the input errors of :meth:`ProMP.fit`.
        """
        arrays, times, dof_names = unpack_demonstrations(demos, times, dt, None, dof_names)
        prep = prepare(arrays, basis, times, dt)
        n = prep.stats.n_demos
        nj = check_int(n_components, "n_components", low=1)
        if nj > n:
            raise ValueError(f"`n_components` must be <= the number of demos ({n}), got {nj}")
        res = mixture_em_restarts(
            prep.stats,
            nj,
            check_int(n_init, "n_init", low=1),
            check_rng(rng),
            max_iter=check_int(max_iter, "max_iter", low=1),
            tol=check_scalar(tol, "tol", low=0.0),
            prior_strength=check_scalar(
                prior_strength, "prior_strength", low=0.0, low_inclusive=False
            ),
            prior_scale=check_scalar(prior_scale, "prior_scale", low=0.0, low_inclusive=False),
        )
        log_mean, log_std = duration_distribution(prep.durations)
        dinfo = {
            "durations": [float(s) for s in prep.durations],
            "duration_log_mean": log_mean,
            "duration_log_std": log_std,
        }
        comps = tuple(
            ProMP(
                basis=basis,
                weight_mean=res.coef[j, 0],
                weight_cov=res.cov[j],
                duration=float(np.mean(prep.durations)),
                observation_noise=np.sqrt(res.noise_var[j]),
                dof_names=None if dof_names is None else tuple(dof_names),
                fit_info=FitInfo.from_durations(
                    prep.durations,
                    method="mixture_em",
                    n_demos=int(np.sum(np.argmax(res.responsibilities, 1) == j)),
                    n_iter=res.n_iter,
                    converged=res.converged,
                    noise_std=tuple(np.sqrt(res.noise_var[j]).tolist()),
                ),
            )
            for j in range(nj)
        )
        info = {
            "method": "mixture_em",
            "n_demos": n,
            "n_iter": res.n_iter,
            "converged": res.converged,
            "log_likelihood": float(res.log_likelihood[-1]),
            "log_likelihood_history": res.log_likelihood.tolist(),
            "responsibilities": res.responsibilities,
            **dinfo,
        }
        return cls(comps, res.weights, info)

    @classmethod
    def select(
        cls,
        demos: Sequence[ArrayLike],
        basis: Basis,
        n_components: Sequence[int] = (1, 2, 3, 4),
        *,
        criterion: str = "cv",
        n_folds: int = 5,
        times: Sequence[ArrayLike] | None = None,
        dt: float | None = None,
        rng: np.random.Generator | int | None = None,
        dof_names: Sequence[str] | None = None,
    ) -> ProMPMixture:
        """Choose ``n_components`` by held-out likelihood (``"cv"``) or ``"bic"``; fit it on all.

        Parameters
        ----------
        demos : sequence of array_like
            The demonstrations, as :meth:`fit`.
        basis : GaussianBasis or VonMisesBasis
            The basis of every component.
        n_components : sequence of int
            The candidates (each <= n_demos; for ``"cv"`` <= the demos of a training fold).
        criterion : {"cv", "bic"}
            ``"cv"``: mean held-out :meth:`demo_log_likelihood` over ``n_folds`` folds of the
            demonstrations; ``"bic"``: the Bayesian information criterion with the demos as the
            sample size (free parameters: means, covariances, noises, weights). A candidate
            whose fit collapses a component scores ``-inf``.
        n_folds : int
            Folds of the cross-validation (<= n_demos).
        times : sequence of array_like, optional
            As :meth:`fit`.
        dt : float, optional
            As :meth:`fit`.
        rng : Generator, int or None
            Seeds the folds and every fit.
        dof_names : sequence of str, optional
            Names kept in the components.

        Returns
        -------
        ProMPMixture
            The best, refitted on all demonstrations; ``fit_info["selection"]`` holds each
            candidate's score (higher is better; for BIC its negative).

        Raises
        ------
        ValueError
            A bad criterion, no candidates, or a candidate too large.
        """
        if criterion not in ("cv", "bic"):
            raise ValueError(f"`criterion` must be 'cv' or 'bic', got {criterion!r}")
        cands = [check_int(c, "n_components", low=1) for c in n_components]
        if not cands:
            raise ValueError("`n_components` must name at least one candidate")
        ys = check_sequence(demos, "demos")
        ts = None if times is None else check_sequence(times, "times")
        n = len(ys)
        gen = check_rng(rng)
        scores: dict[int, float] = {}
        if criterion == "bic":
            for c in cands:
                try:
                    mix = cls.fit(ys, basis, c, times=ts, dt=dt, rng=gen, dof_names=dof_names)
                except ComponentCollapseError:
                    scores[c] = -np.inf
                    continue
                scores[c] = -mix._bic(n)
        else:
            nf = check_int(n_folds, "n_folds", low=2)
            if nf > n:
                raise ValueError(f"`n_folds` must be <= the number of demos ({n}), got {nf}")
            folds = np.array_split(gen.permutation(n), nf)
            for c in cands:
                total = 0.0
                for f in folds:
                    held = set(f.tolist())
                    train = [i for i in range(n) if i not in held]
                    if c > len(train):
                        raise ValueError(
                            f"`n_components` candidate {c} exceeds a training fold's {len(train)} "
                            "demos; use fewer folds or candidates"
                        )
                    try:
                        mix = cls.fit(
                            [ys[i] for i in train],
                            basis,
                            c,
                            times=None if ts is None else [ts[i] for i in train],
                            dt=dt,
                            rng=gen,
                        )
                    except ComponentCollapseError:
                        total = -np.inf
                        break
                    for i in f:
                        ti = np.arange(len(ys[i])) * float(dt or 0.0) if ts is None else ts[i]
                        total += mix.demo_log_likelihood(ys[i], ti)
                scores[c] = total / n
        best = max(scores, key=lambda c: scores[c])
        out = cls.fit(ys, basis, best, times=ts, dt=dt, rng=gen, dof_names=dof_names)
        info = dict(out.fit_info or {})
        info["selection"] = {
            "criterion": criterion,
            "scores": {str(c): s for c, s in scores.items()},
        }
        return cls(out.components, out.weights, info)

    def _bic(self, n_demos: int) -> float:
        nw, d = self.components[0].n_weights, self.n_dofs
        n_par = self.n_components * (nw + nw * (nw + 1) / 2 + d) + self.n_components - 1
        ll = float((self.fit_info or {}).get("log_likelihood", np.nan))
        return -2.0 * ll + n_par * math.log(n_demos)

    # ---------------------------------------------------------------------- densities
    def _component_log_likelihoods(self, positions: ArrayLike, times: ArrayLike) -> FloatArray:
        return np.array([c.demo_log_likelihood(positions, times) for c in self.components])

    def demo_log_likelihood(self, positions: ArrayLike, times: ArrayLike) -> float:
        """Log-density of a held-out demonstration on its own clock (see ProMP's method).

        Parameters
        ----------
        positions : array_like, shape (n_steps, n_dofs)
            The demonstration.
        times : array_like, shape (n_steps,)
            Its sample times (any start).

        Returns
        -------
        float
            ``log sum_j weights_j p_j(demo)``.
        """
        ll = self._component_log_likelihoods(positions, times)
        with np.errstate(divide="ignore"):
            return float(logsumexp(np.log(self.weights) + ll))

    def responsibilities(self, positions: ArrayLike, times: ArrayLike) -> FloatArray:
        """Posterior probability of each component for one demonstration.

        Parameters
        ----------
        positions : array_like, shape (n_steps, n_dofs)
            The demonstration.
        times : array_like, shape (n_steps,)
            Its sample times (any start).

        Returns
        -------
        ndarray, shape (n_components,)
            Probabilities summing to 1.
        """
        with np.errstate(divide="ignore"):
            j = np.log(self.weights) + self._component_log_likelihoods(positions, times)
        return np.exp(j - logsumexp(j))

    def sample(
        self, t: ArrayLike, n_samples: int, *, rng: np.random.Generator | int | None = None
    ) -> FloatArray:
        """Sample position trajectories: a component by its weight, then from it.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times in seconds.
        n_samples : int
            Number of trajectories.
        rng : Generator, int or None
            Random source.

        Returns
        -------
        ndarray, shape (n_samples, n_steps, n_dofs)
            The samples, in the order drawn.
        """
        ns = check_int(n_samples, "n_samples", low=1)
        gen = check_rng(rng)
        who = gen.choice(self.n_components, size=ns, p=self.weights)
        tt = check_times(t)
        out = np.empty((ns, tt.shape[0], self.n_dofs))
        for j in np.unique(who):  # components (a handful)
            sel = np.flatnonzero(who == j)
            out[sel] = self.components[j].sample(tt, sel.size, rng=gen)
        return out

    def moments(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Moment-matched position mean and std ``(n_steps, n_dofs)`` each, at times ``t``.

        Parameters
        ----------
        t : array_like, shape (n_steps,)
            Times in seconds.

        Returns
        -------
        tuple of ndarray
            Mean and standard deviation of the mixture's positions per step and DoF.
        """
        means = np.stack([c.trajectory(t).position_mean for c in self.components])
        var = np.stack([c.trajectory(t).position_std ** 2 for c in self.components])
        w = self.weights[:, None, None]
        mean = np.sum(w * means, 0)
        second = np.sum(w * (var + means**2), 0)
        return mean, np.sqrt(np.maximum(second - mean**2, 0.0))

    # ---------------------------------------------------------------------- operations
    def _reweighted(self, comps: Sequence[ProMP], log_ev: FloatArray) -> ProMPMixture:
        with np.errstate(divide="ignore"):
            j = np.log(self.weights) + log_ev
        if not np.any(np.isfinite(j)):
            raise ValueError("the observation has zero density under every component")
        return ProMPMixture(tuple(comps), np.exp(j - logsumexp(j)), self.fit_info)

    def condition_on(self, via_points: Sequence[ViaPoint]) -> ProMPMixture:
        """Condition every component on via-points; reweight by each one's evidence.

        Parameters
        ----------
        via_points : sequence of ViaPoint
            Unbatched via-points (see :meth:`ProMP.condition_on`).

        Returns
        -------
        ProMPMixture
            Conditioned components, weights ``prop. weights_j p_j(via-points)``.

        Raises
        ------
        ValueError
            Batched targets, or via-points with zero density under a component's exact rows.
        """
        if isinstance(via_points, ViaPoint):
            via_points = [via_points]
        vps = list(check_sequence(via_points, "via_points"))
        log_ev = np.array([_via_evidence(c, vps) for c in self.components])
        with warnings.catch_warnings():  # far from some components by design: they lose weight
            warnings.simplefilter("ignore", PlausibilityWarning)
            comps = [c.condition_on(vps) for c in self.components]
        return self._reweighted(comps, log_ev)

    def condition(
        self,
        t: float,
        *,
        position: ArrayLike | None = None,
        velocity: ArrayLike | None = None,
        position_std: ArrayLike = 0.0,
        velocity_std: ArrayLike = 0.0,
        dofs: Sequence[int | str] | None = None,
    ) -> ProMPMixture:
        """Condition on one via-point (see :meth:`condition_on`).

        Parameters
        ----------
        t : float
            Time in seconds.
        position, velocity : array_like, optional
            Targets of the selected DoFs.
        position_std, velocity_std : float or array_like
            Their standard deviations.
        dofs : sequence of int or str, optional
            The DoFs the targets refer to.

        Returns
        -------
        ProMPMixture
            Conditioned and reweighted.
        """
        return self.condition_on(
            [ViaPoint(t, position, velocity, position_std, velocity_std, dofs)]
        )

    def estimate_phase(
        self,
        positions: ArrayLike,
        t: ArrayLike,
        *,
        dofs: Sequence[int | str] | None = None,
        durations: ArrayLike | None = None,
        n_candidates: int = 50,
    ) -> PhaseEstimate:
        """Duration posterior with the component marginalised (one shared candidate grid).

        Parameters
        ----------
        positions : array_like, shape (n_obs, n_selected)
            Observed positions.
        t : array_like, shape (n_obs,)
            Their times since the onset, seconds.
        dofs : sequence of int or str, optional
            The observed DoFs.
        durations : array_like, optional
            Explicit candidate durations.
        n_candidates : int
            Size of the default grid.

        Returns
        -------
        PhaseEstimate
            As :meth:`ProMP.estimate_phase`, over the mixture.
        """
        lm, ls = duration_prior(self.fit_info or self.components[0].fit_info, self.duration)
        if durations is None:
            grid, lprior = candidate_grid(lm, ls, check_int(n_candidates, "n_candidates", low=1))
        else:
            grid = check_durations(durations)
            lprior = prior_at(grid, lm, ls)
        ests = [c.estimate_phase(positions, t, dofs=dofs, durations=grid) for c in self.components]
        ll = np.stack([e.log_likelihoods for e in ests])  # (J, C)
        with np.errstate(divide="ignore"):
            joint = np.log(self.weights)[:, None] + ll
        lik = logsumexp(joint, axis=0)  # (C,) mixture likelihood per candidate
        total = lprior + lik
        ev = float(logsumexp(total))
        post = np.exp(total - ev)
        best = int(np.argmax(post))
        ph = self.components[0]._phase()
        t_last = float(check_times(t)[-1])
        zlast = float(ph.z(np.array([t_last * ph.duration / grid[best]]))[0])
        return PhaseEstimate(
            float(grid[best]), _ro(grid), _ro(post), ev, zlast, _ro(lik), _ro(lprior)
        )

    def condition_on_observation(
        self,
        positions: ArrayLike,
        t: ArrayLike,
        *,
        dofs: Sequence[int | str] | None = None,
        duration: float | None = None,
    ) -> ProMPMixture:
        """Retime every component to ``duration`` (default MAP) and condition on the samples.

        Parameters
        ----------
        positions : array_like, shape (n_obs, n_selected)
            Observed positions.
        t : array_like, shape (n_obs,)
            Their times since the onset, seconds.
        dofs : sequence of int or str, optional
            The observed DoFs.
        duration : float, optional
            Total duration; default the MAP of :meth:`estimate_phase`.

        Returns
        -------
        ProMPMixture
            Components conditioned as :meth:`ProMP.condition_on_observation`, weights updated
            by each component's evidence at that duration.
        """
        if duration is None:
            duration = self.estimate_phase(positions, t, dofs=dofs).duration
        dur = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
        log_ev = np.array(
            [
                c.estimate_phase(positions, t, dofs=dofs, durations=[dur]).log_likelihoods[0]
                for c in self.components
            ]
        )
        comps = [
            c.condition_on_observation(positions, t, dofs=dofs, duration=dur)
            for c in self.components
        ]
        return self._reweighted(comps, log_ev)

    # ---------------------------------------------------------------------- files
    def to_dict(self) -> dict[str, Any]:
        """Plain data describing the mixture (``kind`` "promp-mixture").

        Returns
        -------
        dict
            Weights, the components' dicts and the fit information.
        """
        return {
            "kind": "promp-mixture",
            "weights": self.weights,
            "components": [c.to_dict() for c in self.components],
            "fit_info": self.fit_info,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ProMPMixture:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        d : dict
            Output of :meth:`to_dict`.

        Returns
        -------
        ProMPMixture
            The mixture.
        """
        comps = d["components"]
        if not isinstance(comps, list):
            raise TypeError("`components` must be a list")
        return cls(tuple(ProMP.from_dict(c) for c in comps), d["weights"], d.get("fit_info"))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a model file readable by :func:`promp.load`.

        Parameters
        ----------
        path : str or path-like
            The file to write (JSON).
        """
        save_model(self, path)


def _via_evidence(c: ProMP, vps: list[ViaPoint]) -> float:
    """``log N(y | H mu, H Sigma H^T + R)`` of via-points under one component."""
    obs, _ = via_point_observations(vps, c.basis, c._phase(), c.n_dofs, c.dof_names, ())
    if obs.value.ndim != 1:
        raise ValueError("a mixture is conditioned on unbatched targets only")
    h = obs.rows
    s = gaussian.symmetrize(h @ c.weight_cov @ h.T + obs.noise)
    try:
        return float(gaussian.logpdf(obs.value, h @ c.weight_mean, s))
    except ValueError:
        raise ValueError(
            "the via-points have no density under a component (exact targets where it has no "
            "variance); give them a std > 0"
        ) from None


register_kind("promp-mixture", ProMPMixture)
