"""Rhythmic movement (seed Fig. 3a, Sec. IV-B): a von Mises ProMP keeps the variability.

Ten periodic demonstrations (:func:`promp.datasets.rhythmic_demos`, three periods each) differ
in amplitude, shape and phase offset, and all advance with one non-uniform phase speed.

Phase estimation. The absolute speed profile of a phase is not identifiable from the
demonstrations alone: any periodic monotone warp ``z(t)`` can be absorbed into the shape
(``f(z(t))`` is just another periodic function of ``t``). It becomes identifiable relative to a
*template*, the nominal movement in its own phase. Here the template is the generator's
nominal shape (its base Fourier coefficients, passed to the generator explicitly), and
:func:`estimate_phase` fits one shared periodic warp (a Fourier series of the phase speed) plus
a phase offset, an amplitude and a position offset per demonstration by non-linear least
squares. The speed profile enters the primitive as
:meth:`promp.SpeedProfilePhase.from_phase`; the estimated per-demonstration phases are the
``phases=`` of :meth:`promp.ProMP.fit`. The phase offsets are timing variability: the
reproduction draws them too (a normal fitted to the estimated offsets), evaluating each weight
sample at its own shifted time.

For comparison the ProMP is also learned with a linear phase (``period=``; the timing
variability then lives in the weights) and with the generator's true phase.

Baseline. promp has a discrete DMP only (no rhythmic DMP). The point of the seed's sentence
"the DMP approach would repeat always exactly the same movement" is structural: a DMP is a
deterministic policy. It is shown by a discrete DMP learned on the mean demonstration (all
three periods as one movement), executed repeatedly without noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from promp._validation import (
    check_array,
    check_int,
    check_scalar,
    check_sequence,
    check_times,
    frozen_copy,
)
from promp.basis import VonMisesBasis
from promp.control import FeedbackController, closed_loop_moments, simulate
from promp.datasets import rhythmic_demos
from promp.phase import SpeedProfilePhase
from promp.primitive import ProMP

from .common import (
    Claim,
    ExperimentResult,
    Table,
    fmt,
    new_figure,
    profile_error,
    require,
    rmse,
)

FloatArray = NDArray[np.float64]

NAME = "rhythmic"

NOMINAL_COEFFICIENTS = ((0.0, 1.0), (0.3, 0.0), (0.0, 0.2))
"""``(a_h, b_h)`` of the nominal shape ``sum_h a_h cos(2 pi h z) + b_h sin(2 pi h z)``."""

STD_RATIO_RANGE = (0.8, 1.25)  # "shows the demonstrated variability"
P2P_MIN_FRACTION = 0.1  # executions "differ from period to period": > 10% of the demos' own
PER_PERIOD_VARIABILITY = 0.1  # relative std of the per-period amplitude and shape changes


def fourier_template(coefficients: ArrayLike) -> Callable[[FloatArray], FloatArray]:
    """The 1-periodic shape ``f(z) = sum_h a_h cos(2 pi h z) + b_h sin(2 pi h z)``, one DoF.

    Returns a function ``z (...,) -> f (..., 1)``.

    Examples
    --------
    >>> f = fourier_template([(0.0, 1.0)])
    >>> f(np.array([0.0, 0.25])).round(6).tolist()
    [[0.0], [1.0]]
    """
    c = check_array(coefficients, "coefficients", ndim=2)
    if c.shape[1] != 2:
        raise ValueError(f"`coefficients` must have shape (n_harmonics, 2), got {c.shape}")
    h = np.arange(1, c.shape[0] + 1)

    def f(z: FloatArray) -> FloatArray:
        a = 2 * np.pi * np.asarray(z, dtype=float)[..., None] * h
        return (np.cos(a) @ c[:, 0] + np.sin(a) @ c[:, 1])[..., None]

    return f


@dataclass(frozen=True, eq=False)
class PhaseEstimate:
    """Result of :func:`estimate_phase`.

    Attributes
    ----------
    phase : SpeedProfilePhase over one period (``z`` from 0 to 1), the shared speed profile.
    phases : per demonstration, the estimated phase ``z_i(t)`` in periods at its times.
    offsets : (n_demos,) estimated phase offsets ``z_i(0)`` in periods.
    time_offsets : (n_demos,) the same offsets as times: ``z_shared(tau_i) = offsets_i``.
    speed_coefficients : (2 n_harmonics,) ``(a_h, b_h)`` of the warp (see :func:`estimate_phase`).
    residual_rms : RMS of the fit's residual, in the units of the positions.
    """

    phase: SpeedProfilePhase
    phases: tuple[FloatArray, ...]
    offsets: FloatArray
    time_offsets: FloatArray
    speed_coefficients: FloatArray
    residual_rms: float


def estimate_phase(
    times: Sequence[ArrayLike],
    positions: Sequence[ArrayLike],
    template: Callable[[FloatArray], FloatArray],
    *,
    period: float,
    n_harmonics: int = 3,
    n_knots: int = 20,
) -> PhaseEstimate:
    """Estimate a shared non-uniform phase speed and per-demonstration offsets (least squares).

    Model: ``q_i(t) = c_i + s_i * template(z_i(t))`` per DoF with the warp

        z_i(t) = phi_i + t / T + sum_h a_h sin(2 pi h t / T) + b_h (cos(2 pi h t / T) - 1),

    shared by all demonstrations except the offset ``phi_i``; ``z(t + T) = z(t) + 1``. The
    parameters ``(a, b, phi, c, s)`` are fitted by ``scipy.optimize.least_squares`` from the
    identity warp. The shared speed profile over one period is returned as
    :meth:`SpeedProfilePhase.from_phase` of ``z(t) - phi`` on ``[0, T]``.

    Parameters
    ----------
    times : per demonstration, (n_steps_i,) times starting at 0.
    positions : per demonstration, (n_steps_i, n_dofs).
    template : 1-periodic nominal shape, ``z (n,) -> (n, n_dofs)``.
    period : T in seconds.
    n_harmonics : harmonics of the warp (>= 1).
    n_knots : knots of the speed profile.

    Returns
    -------
    PhaseEstimate

    Raises
    ------
    ValueError
        Mismatched lengths, bad counts, or an estimated speed that is not positive everywhere
        (the warp would not be monotone: use fewer harmonics or a better template).

    Examples
    --------
    >>> t = np.arange(0, 2.0, 0.01)
    >>> z = t + 0.05 * np.sin(2 * np.pi * t)
    >>> f = fourier_template([(0.0, 1.0), (0.3, 0.0)])
    >>> est = estimate_phase([t], [f(z)], f, period=1.0, n_harmonics=1)
    >>> bool(np.max(np.abs(est.phases[0] - z)) < 1e-3)
    True
    """
    ts = [
        check_array(t, f"times[{i}]", ndim=1) for i, t in enumerate(check_sequence(times, "times"))
    ]
    ys = [
        check_array(y, f"positions[{i}]", ndim=2)
        for i, y in enumerate(check_sequence(positions, "positions"))
    ]
    if len(ts) != len(ys):
        raise ValueError(
            f"`times` and `positions` must have the same length, got {len(ts)} and {len(ys)}"
        )
    for i, (t, y) in enumerate(zip(ts, ys, strict=True)):
        if t.shape[0] != y.shape[0]:
            raise ValueError(
                f"`times[{i}]` has {t.shape[0]} entries, `positions[{i}]` {y.shape[0]} rows"
            )
    per = check_scalar(period, "period", low=0.0, low_inclusive=False)
    nh = check_int(n_harmonics, "n_harmonics", low=1)
    n, d = len(ys), ys[0].shape[1]
    h = np.arange(1, nh + 1)
    t_all = np.concatenate(ts)
    who = np.concatenate([np.full(t.shape[0], i) for i, t in enumerate(ts)])
    y_all = np.concatenate(ys)
    sin = np.sin(2 * np.pi * np.outer(t_all / per, h))
    cosm = np.cos(2 * np.pi * np.outer(t_all / per, h)) - 1.0

    def unpack(p: FloatArray) -> tuple[FloatArray, ...]:
        a, b = p[:nh], p[nh : 2 * nh]
        phi = p[2 * nh : 2 * nh + n]
        c = p[2 * nh + n : 2 * nh + n + n * d].reshape(n, d)
        s = p[2 * nh + n + n * d :].reshape(n, d)
        return a, b, phi, c, s

    def warp(p: FloatArray) -> FloatArray:
        a, b, phi, _, _ = unpack(p)
        return phi[who] + t_all / per + sin @ a + cosm @ b

    def residual(p: FloatArray) -> FloatArray:
        _, _, _, c, s = unpack(p)
        return (c[who] + s[who] * template(warp(p)) - y_all).ravel()

    p0 = np.concatenate([np.zeros(2 * nh + n + n * d), np.ones(n * d)])
    sol = least_squares(residual, p0)
    a, b, phi, _, _ = unpack(sol.x)
    grid = np.linspace(0.0, per, 1001)
    speed = (
        1.0
        + 2
        * np.pi
        * (
            np.cos(2 * np.pi * np.outer(grid / per, h)) @ (h * a)
            - np.sin(2 * np.pi * np.outer(grid / per, h)) @ (h * b)
        )
    ) / per
    if np.any(speed <= 0):
        raise ValueError(
            f"the estimated phase speed is not positive everywhere (min {speed.min():.3g}); "
            "use fewer `n_harmonics` or a closer `template`"
        )
    shared = (
        grid / per
        + np.sin(2 * np.pi * np.outer(grid / per, h)) @ a
        + (np.cos(2 * np.pi * np.outer(grid / per, h)) - 1.0) @ b
    )
    phase = SpeedProfilePhase.from_phase(grid, shared, n_knots=n_knots)
    z = warp(sol.x)
    phases = tuple(z[who == i] for i in range(n))
    # tau_i with z_shared(tau_i) = phi_i, on one period around 0
    tg = np.linspace(-0.5 * per, 0.5 * per, 2001)
    zg = (
        tg / per
        + np.sin(2 * np.pi * np.outer(tg / per, h)) @ a
        + (np.cos(2 * np.pi * np.outer(tg / per, h)) - 1.0) @ b
    )
    tau = np.interp(phi, zg, tg)
    return PhaseEstimate(
        phase, phases, phi.copy(), tau, np.concatenate([a, b]), float(np.sqrt(np.mean(sol.fun**2)))
    )


def sample_with_timing(
    model: ProMP,
    t: ArrayLike,
    time_offsets: FloatArray,
    n_samples: int,
    *,
    rng: np.random.Generator,
) -> FloatArray:
    """Samples ``(n_samples, n_steps, n_dofs)`` with weight *and* timing variability.

    Each sample draws ``w ~ N(mu_w, Sigma_w)`` and a time shift ``tau ~ N(mean, var)`` of the
    given ``time_offsets``, and is evaluated at ``t + tau`` (the periodic basis makes every
    shift valid). Vectorised: one basis evaluation on all shifted times.
    """
    tt = check_array(t, "t", ndim=1)
    offs = check_array(time_offsets, "time_offsets", ndim=1)
    ns = check_int(n_samples, "n_samples", low=1)
    spread = float(offs.std(ddof=1)) if offs.size > 1 else 0.0
    tau = rng.normal(float(offs.mean()), spread, ns)
    w = rng.multivariate_normal(model.weight_mean, model.weight_cov, ns, method="eigh")
    d, k = model.n_dofs, model.n_basis
    z = model.phase.z((tt[None, :] + tau[:, None]).ravel())  # type: ignore[union-attr]
    p = model.basis(z).reshape(ns, tt.size, k)
    return np.einsum("snk,sdk->snd", p, w.reshape(ns, d, k))


@dataclass(frozen=True, eq=False)
class RhythmicDMP:
    """A rhythmic DMP (Ijspeert et al., Neural Computation 2013) as a controller on the plant.

    ``tau^2 qdd = alpha_z (beta_z (g - q) - tau qd) + f(z)``, with the phase ``z = t / T``
    (periods; the phase angle is ``2 pi z``) and the periodic forcing term
    ``f(z) = sum_i psi_i(z) w_i / sum_i psi_i(z)``,
    ``psi_i = exp(h (cos(2 pi (z - c_i)) - 1))`` (a normalised von Mises basis,
    :class:`promp.VonMisesBasis`). ``g`` is the anchor (the mean position) and ``tau = T``,
    the time constant promp's discrete DMP uses for its duration, so the stiffness
    ``K_p = alpha_z beta_z / T^2`` and damping ``K_d = alpha_z / T`` are those of the discrete
    DMP of the same length.

    Parameters
    ----------
    weights : ndarray
        (n_basis, D) forcing-term weights.
    anchor : ndarray
        (D,) ``g``.
    period : float
        ``T`` (s).
    basis : VonMisesBasis
        The forcing term's basis.
    alpha_z, beta_z : float
        The spring-damper constants.

    Examples
    --------
    >>> t = np.arange(301) * 0.01
    >>> y = np.sin(2 * np.pi * t)[:, None]
    >>> dmp = RhythmicDMP.fit(t, y, 2 * np.pi * np.cos(2 * np.pi * t)[:, None], period=1.0)
    >>> ctl = dmp.controller(t, initial_mean=[0.0, 2 * np.pi], initial_cov=np.zeros((2, 2)))
    >>> from promp.control import closed_loop_moments
    >>> bool(np.max(np.abs(closed_loop_moments(ctl).mean[:, 0] - y[:, 0])) < 0.05)
    True
    """

    weights: FloatArray
    anchor: FloatArray
    period: float
    basis: VonMisesBasis
    alpha_z: float = 25.0
    beta_z: float = 6.25

    @property
    def stiffness(self) -> float:
        """``K_p = alpha_z beta_z / T^2``."""
        return self.alpha_z * self.beta_z / self.period**2

    @property
    def damping(self) -> float:
        """``K_d = alpha_z / T``."""
        return self.alpha_z / self.period

    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        positions: ArrayLike,
        velocities: ArrayLike,
        *,
        period: float,
        n_basis: int = 20,
        alpha_z: float = 25.0,
        beta_z: float = 6.25,
        ridge: float = 1e-8,
    ) -> RhythmicDMP:
        """Least-squares forcing term from one demonstration (all its periods).

        Parameters
        ----------
        t : array_like
            (n_steps,) uniform times.
        positions, velocities : array_like
            (n_steps, D) the demonstration; accelerations are its velocities' gradient.
        period : float
            ``T`` (s), > 0.
        n_basis : int
            Basis functions of the forcing term, >= 1.
        alpha_z, beta_z : float
            Spring-damper constants, > 0.
        ridge : float
            Tikhonov regulariser of the weights' normal equations, >= 0.

        Returns
        -------
        RhythmicDMP
            The fitted DMP.
        """
        tt = check_times(t, "t")
        y = check_array(positions, "positions", ndim=2)
        if y.shape[0] != tt.size:
            raise ValueError(f"`positions` must have {tt.size} rows, got {y.shape[0]}")
        yd = check_array(velocities, "velocities", shape=y.shape)
        per = check_scalar(period, "period", low=0.0, low_inclusive=False)
        az = check_scalar(alpha_z, "alpha_z", low=0.0, low_inclusive=False)
        bz = check_scalar(beta_z, "beta_z", low=0.0, low_inclusive=False)
        lam = check_scalar(ridge, "ridge", low=0.0)
        basis = VonMisesBasis(check_int(n_basis, "n_basis", low=1))
        ydd = np.gradient(yd, tt, axis=0)
        g = y.mean(axis=0)
        target = per**2 * ydd - az * (bz * (g - y) - per * yd)
        phi = basis(tt / per)  # (n_steps, n_basis)
        gram = phi.T @ phi + lam * np.eye(basis.n_basis)
        w = np.linalg.solve(gram, phi.T @ target)
        return cls(frozen_copy(w), frozen_copy(g), per, basis, az, bz)

    def forcing(self, t: ArrayLike) -> FloatArray:
        """The forcing term as an acceleration, ``f(t / T) / T^2``.

        Parameters
        ----------
        t : array_like
            (n_steps,) times (s).

        Returns
        -------
        ndarray
            (n_steps, D) the forcing accelerations.
        """
        tt = check_array(t, "t", ndim=1)
        return np.asarray(self.basis(tt / self.period) @ self.weights) / self.period**2

    def controller(
        self,
        t: ArrayLike,
        *,
        initial_mean: ArrayLike,
        initial_cov: ArrayLike,
        control_noise: ArrayLike = 0.0,
    ) -> FeedbackController:
        """The DMP's acceleration as a time-varying affine feedback law on the plant.

        Parameters
        ----------
        t : array_like
            (n_steps,) uniform grid.
        initial_mean : array_like
            (2D,) the start state's mean.
        initial_cov : array_like
            (2D, 2D) its covariance.
        control_noise : float or array_like
            ``Sigma_u`` (scalar times I or (D, D)).

        Returns
        -------
        FeedbackController
            ``K_t = [-K_p I, -K_d I]``, ``k_t = K_p g + f(t / T) / T^2``; ``method="dmp"``.
        """
        tt = check_times(t, "t")
        d = self.weights.shape[1]
        if np.ndim(control_noise) == 0:
            su = check_scalar(control_noise, "control_noise", low=0.0) * np.eye(d)
        else:
            su = check_array(control_noise, "control_noise", shape=(d, d))
        eye = np.eye(d)
        n = tt.size
        gain = np.concatenate([-self.stiffness * eye, -self.damping * eye], axis=1)
        return FeedbackController(
            t=tt,
            K=np.broadcast_to(gain, (n, d, 2 * d)).copy(),
            k=self.stiffness * self.anchor + self.forcing(tt),
            control_noise=np.broadcast_to(su, (n, d, d)).copy(),
            initial_mean=check_array(initial_mean, "initial_mean", shape=(2 * d,)),
            initial_cov=check_array(initial_cov, "initial_cov", shape=(2 * d, 2 * d)),
            method="dmp",
        )


def period_to_period_std(q: ArrayLike, steps_per_period: int) -> float:
    """How much single trajectories differ from one period to the next.

    For each trajectory, the std (ddof 1) across its whole periods of ``q`` at the same time
    within the period, averaged over those times and the trajectories: 0 for an exactly
    periodic trajectory.

    Parameters
    ----------
    q : array_like
        (n_trajectories, n_steps) positions on a grid with ``steps_per_period`` steps per
        period.
    steps_per_period : int
        Grid steps in one period, >= 1; at least two whole periods must fit.

    Returns
    -------
    float
        The mean within-trajectory std across periods.

    Examples
    --------
    >>> t = np.arange(300) * 0.01
    >>> round(period_to_period_std(np.sin(2 * np.pi * t)[None], 100), 12)
    0.0
    >>> round(period_to_period_std((np.sin(2 * np.pi * t) * (1 + (t >= 1)))[None], 100), 3)
    0.367
    """
    y = check_array(q, "q", ndim=2)
    n = check_int(steps_per_period, "steps_per_period", low=1)
    n_per = y.shape[1] // n
    if n_per < 2:
        raise ValueError(f"`q` must hold at least two periods of {n} steps, got {y.shape[1]} steps")
    per = y[:, : n_per * n].reshape(y.shape[0], n_per, n)
    return float(np.mean(per.std(axis=1, ddof=1)))


def run(*, quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run the rhythmic experiment (seed Fig. 3a).

    Parameters
    ----------
    quick : fewer Monte-Carlo samples.
    seed : seeds the demonstrations and the samples.

    Returns
    -------
    ExperimentResult
    """
    n_demos, n_periods, period, dt, n_basis = 10, 3, 1.0, 0.01, 20
    n_samples = 300 if quick else 3000
    seeds = np.random.SeedSequence([seed, 3]).spawn(4)
    demos = rhythmic_demos(
        n_demos,
        n_periods=n_periods,
        period=period,
        dt=dt,
        coefficients=NOMINAL_COEFFICIENTS,
        per_period_variability=PER_PERIOD_VARIABILITY,
        rng=np.random.default_rng(seeds[0]),
    )
    t = require(demos.times, "times")[0]
    y = np.stack(demos.positions)  # (n_demos, n_steps, 1)
    demo_mean, demo_std = y[:, :, 0].mean(axis=0), y[:, :, 0].std(axis=0, ddof=1)
    template = fourier_template(NOMINAL_COEFFICIENTS)
    est = estimate_phase(require(demos.times, "times"), demos.positions, template, period=period)
    basis = VonMisesBasis(n_basis)

    one = t <= period + 1e-9
    gen_phase = require(demos.phase, "phase")
    true_speed = np.stack(require(demos.phase_velocity, "phase_velocity"))[:, one].mean(axis=0)
    est_speed = est.phase.dz(t[one])
    true_offsets = np.array([z[0] for z in gen_phase])

    true_phase = SpeedProfilePhase.from_phase(t[one], np.stack(gen_phase)[:, one].mean(axis=0))
    tg = np.linspace(-0.5, 0.5, 2001) * period
    true_tau = np.interp(true_offsets, true_phase.z(tg), tg)
    models = {
        "linear": (ProMP.fit(list(y), basis, dt=dt, period=period), None),
        "estimated": (
            ProMP.fit(list(y), basis, phases=list(est.phases)).with_phase(est.phase),
            est.time_offsets,
        ),
        "true_phase": (
            ProMP.fit(list(y), basis, phases=list(gen_phase)).with_phase(true_phase),
            true_tau,
        ),
    }
    labels = {
        "linear": "ProMP, linear phase",
        "estimated": "ProMP, estimated phase + timing",
        "true_phase": "ProMP, generator's phase + timing",
        "dmp": "DMP (deterministic)",
    }
    metrics: dict[str, Any] = {}
    docs: dict[str, str] = {}

    def put(key: str, value: Any, doc: str) -> None:
        metrics[key] = value
        docs[key] = doc

    samples: dict[str, np.ndarray] = {}
    gen = np.random.default_rng(seeds[1])
    for key, (model, offsets) in models.items():
        if offsets is None:
            q = model.sample(t, n_samples, rng=gen)[:, :, 0]
        else:
            q = sample_with_timing(model, t, offsets, n_samples, rng=gen)[:, :, 0]
        samples[key] = q
        s = q.std(axis=0, ddof=1)
        put(
            f"{key}.std_ratio",
            float(s.mean() / demo_std.mean()),
            f"{labels[key]}: time-averaged std across {n_samples} samples / demos' (across demos)",
        )
        put(
            f"{key}.std_error_vs_demos",
            profile_error(s, demo_std),
            f"{labels[key]}: mean |std - demos' std| / mean demos' std (per step)",
        )
        put(
            f"{key}.mean_rmse",
            float(rmse(q.mean(axis=0), demo_mean)),
            f"{labels[key]}: RMSE of the sample mean vs the demos' mean",
        )
        # periodicity of a single sample: each sample repeats itself every period
        n_per = int(round(period / dt))
        put(
            f"{key}.sample_period_mismatch",
            float(np.max(np.abs(q[:, n_per:] - q[:, :-n_per]))),
            f"{labels[key]}: max |q(t + T) - q(t)| within samples (0: every sample periodic)",
        )
    mean_dist = models["estimated"][0].trajectory(t)
    n_per = int(round(period / dt))
    put(
        "estimated.distribution_period_mismatch",
        float(
            np.max(np.abs(mean_dist.position_mean[n_per:, 0] - mean_dist.position_mean[:-n_per, 0]))
        ),
        "max |mean(t + T) - mean(t)| of the estimated-phase ProMP (a periodic distribution)",
    )

    # Executed on the plant: the linear-phase ProMP (no template anywhere) by its feedback
    # controller, and a rhythmic DMP learned on the mean demonstration, under the same control
    # noise and from the same start distribution. The noise is the median of what the ProMP's
    # discrete design derives from its distribution (fixed by that rule before the run).
    lin_dist = models["linear"][0].trajectory(t)
    put(
        "linear.distribution_period_mismatch",
        float(
            np.max(np.abs(lin_dist.position_mean[n_per:, 0] - lin_dist.position_mean[:-n_per, 0]))
        ),
        "max |mean(t + T) - mean(t)| of the linear-phase ProMP (the one executed)",
    )
    derived = FeedbackController.from_trajectory(lin_dist)
    su = float(np.median(derived.control_noise[:-1, 0, 0]))
    ctl = FeedbackController.from_trajectory(lin_dist, control_noise=su * np.eye(1))
    cl = closed_loop_moments(ctl)
    cl_std = np.sqrt(np.maximum(cl.cov[:, 0, 0], 0.0))
    n_roll = 100 if quick else 1000
    q_cl = simulate(ctl, n_roll, rng=np.random.default_rng(seeds[2])).states[:, :, 0]
    vel = np.stack(require(demos.velocities, "velocities"))[:, :, 0]
    rdmp = RhythmicDMP.fit(
        t, demo_mean[:, None], vel.mean(axis=0)[:, None], period=period, n_basis=n_basis
    )
    dctl = rdmp.controller(
        t,
        initial_mean=ctl.initial_mean,
        initial_cov=ctl.initial_cov,
        control_noise=su,
    )
    dm = closed_loop_moments(dctl)
    d_std = np.sqrt(np.maximum(dm.cov[:, 0, 0], 0.0))
    qd = simulate(dctl, n_roll, rng=np.random.default_rng(seeds[3])).states[:, :, 0]
    n_per = int(round(period / dt))
    demo_p2p = period_to_period_std(y[:, :, 0], n_per)
    for key, std, q_roll, mean, what in (
        (
            "promp_closed_loop",
            cl_std,
            q_cl,
            cl.mean[:, 0],
            "ProMP (linear phase) executed by its feedback controller",
        ),
        (
            "rhythmic_dmp",
            d_std,
            qd,
            dm.mean[:, 0],
            "rhythmic DMP (periodic forcing term) on the mean demonstration",
        ),
    ):
        put(
            f"{key}.std_ratio",
            float(std.mean() / demo_std.mean()),
            f"{what}, control noise Σu = {fmt(su)}: time-averaged exact closed-loop std / "
            "demos' time-averaged std (across movements)",
        )
        put(
            f"{key}.std_error_vs_demos",
            profile_error(std, demo_std),
            f"{what}: mean |closed-loop std - demos' std| / mean demos' std (per step)",
        )
        put(
            f"{key}.mean_rmse",
            float(rmse(mean, demo_mean)),
            f"{what}: RMSE of the exact closed-loop mean vs the demos' mean",
        )
        put(
            f"{key}.period_to_period_std",
            period_to_period_std(q_roll, n_per),
            f"{what}: std across the periods of one execution at the same time in the period, "
            f"mean over times and {n_roll} rollouts",
        )
    put(
        "demos.period_to_period_std",
        demo_p2p,
        "demonstrations: std across the periods of one demonstration at the same time in the "
        "period, mean over times and demonstrations (0: exactly periodic)",
    )
    put("control_noise", su, "Σu of the plant for both executed methods (see parameters)")
    put("rhythmic_dmp.stiffness", rdmp.stiffness, "rhythmic DMP: K_p = alpha_z beta_z / T^2")
    put("demos.mean_std", float(demo_std.mean()), "demos: time-averaged std across demos")
    put(
        "phase.speed_error",
        profile_error(est_speed, true_speed),
        "mean |estimated - true dz/dt| / mean true dz/dt over one period",
    )
    put(
        "phase.speed_min_max_true",
        [float(true_speed.min()), float(true_speed.max())],
        "generator's phase speed range (periods/s)",
    )
    put(
        "phase.speed_min_max_estimated",
        [float(est_speed.min()), float(est_speed.max())],
        "estimated phase speed range (periods/s)",
    )
    put(
        "phase.offset_rmse",
        float(rmse(est.offsets - est.offsets.mean(), true_offsets - true_offsets.mean())),
        "RMSE of the estimated phase offsets vs the generator's (both centred), in periods",
    )
    put(
        "phase.offset_std_true",
        float(true_offsets.std(ddof=1)),
        "std of the generator's phase offsets, periods (scale for phase.offset_rmse)",
    )
    put("phase.fit_residual_rms", est.residual_rms, "RMS residual of the template fit")

    claims = _claims(metrics)
    labels["promp_closed_loop"] = "ProMP, linear phase, executed by its controller"
    labels["rhythmic_dmp"] = "rhythmic DMP, executed"
    rows = tuple(
        (
            labels[k],
            fmt(metrics[f"{k}.std_ratio"]),
            fmt(metrics.get(f"{k}.std_error_vs_demos")),
            fmt(metrics[f"{k}.mean_rmse"]),
            fmt(metrics.get(f"{k}.period_to_period_std", 0.0)),
        )
        for k in (*models, "promp_closed_loop", "rhythmic_dmp")
    )
    table = Table(
        "Rhythmic movement: variability of the reproduction (sampled rows: std across samples, "
        "every sample exactly periodic; executed rows: exact closed-loop std under Σu = "
        f"{fmt(su)}); demos' period-to-period std {fmt(demo_p2p)}",
        (
            "source",
            "std ratio (model / demos)",
            "std-profile error",
            "mean RMSE vs demos",
            "period-to-period std",
        ),
        rows,
    )
    ptable = Table(
        "Phase estimation (template fit)",
        ("quantity", "estimated", "generator"),
        (
            (
                "speed range [periods/s]",
                fmt(metrics["phase.speed_min_max_estimated"]),
                fmt(metrics["phase.speed_min_max_true"]),
            ),
            ("speed profile error", fmt(metrics["phase.speed_error"]), "0"),
            (
                "offset RMSE [periods]",
                fmt(metrics["phase.offset_rmse"]),
                f"offset std {fmt(metrics['phase.offset_std_true'])}",
            ),
        ),
    )
    parameters = {
        "n_demos": n_demos,
        "n_periods": n_periods,
        "period_s": period,
        "dt": dt,
        "basis": f"VonMisesBasis({n_basis})",
        "n_samples": n_samples,
        "n_rollouts": n_roll,
        "per_period_variability": PER_PERIOD_VARIABILITY,
        "generator": "rhythmic_demos: amplitude_std 0.1, coefficient_std 0.05, phase_std 0.02, "
        f"speed_modulation 0.3, speed_peak 0.25, per_period_variability "
        f"{PER_PERIOD_VARIABILITY}",
        "phase_estimation": "template = generator's nominal shape (used only for the "
        "'estimated' ProMP and the speed-profile claim); warp with 3 harmonics; "
        "SpeedProfilePhase.from_phase with 20 knots",
        "control_noise": "Σu = median of the noise the linear-phase ProMP's discrete design "
        "derives from its distribution (rule fixed before the run), the same for the ProMP "
        "controller and the rhythmic DMP; both start from the ProMP's distribution at t = 0",
        "rhythmic_dmp": f"Ijspeert-style, {n_basis} normalised von Mises bumps in z = t / T, "
        "alpha_z = 25, beta_z = 6.25, tau = T (K_p = 156, K_d = 25), anchor = mean position, "
        "fitted by least squares on the mean demonstration",
    }
    fig = _figure(
        t,
        y,
        est,
        samples["estimated"],
        demo_std,
        q_cl,
        cl_std,
        qd,
        d_std,
        true_speed,
        est_speed,
        one,
        period,
    )
    summary = (
        f"{n_demos} demonstrations of {n_periods} periods with period-to-period variability "
        f"(amplitude and shape vary smoothly from period to period, per_period_variability "
        f"{PER_PERIOD_VARIABILITY}); the phase speed varies between "
        f"{fmt(metrics['phase.speed_min_max_true'])} periods/s. **Executed** (no template "
        "anywhere): the linear-phase ProMP by its feedback controller and a rhythmic DMP "
        f"(periodic forcing term, Ijspeert et al.) on the same plant with the same Σu = "
        f"{fmt(su)} and start distribution; std values are exact closed-loop moments, the "
        f"period-to-period std comes from {n_roll} rollouts. **Sampled**: three ProMPs (linear "
        "phase, estimated phase + timing, generator's phase) whose samples are each exactly "
        "periodic. **Where the generator's nominal shape is used**: only as the template of "
        "the phase estimation (the 'estimated' ProMP and the speed-profile claim); without a "
        "template the absolute speed profile is not identifiable (see the module docstring). "
        "Std ratio = time-averaged std across movements / the demonstrations'."
    )
    return ExperimentResult(
        NAME, metrics, {NAME: fig}, claims, docs, (table, ptable), parameters, summary
    )


def _claims(m: dict[str, Any]) -> list[Claim]:
    lo, hi = STD_RATIO_RANGE
    r = m["estimated.std_ratio"]
    rc = m["promp_closed_loop.std_ratio"]
    p2p, demo_p2p = m["promp_closed_loop.period_to_period_std"], m["demos.period_to_period_std"]
    periodic = m["linear.distribution_period_mismatch"] < 1e-6
    held_cl = lo <= rc <= hi and periodic and p2p > P2P_MIN_FRACTION * demo_p2p
    held_s = lo <= r <= hi and m["estimated.distribution_period_mismatch"] < 1e-6
    rd = m["rhythmic_dmp.std_ratio"]
    held_d = rd < lo
    held_p = m["phase.speed_error"] < 0.1
    return [
        Claim(
            "Fig 3a: while the trajectory distribution is periodic, the single trajectories "
            "show the demonstrated variability [ProMP executed by its feedback controller]",
            f"closed-loop std ratio ProMP/demos {fmt(rc)}; period-to-period std of the "
            f"executions {fmt(p2p)} vs demos {fmt(demo_p2p)}; distribution period mismatch "
            f"{fmt(m['linear.distribution_period_mismatch'])}",
            held_cl,
            f"criterion: std ratio in [{lo}, {hi}], the distribution repeats every period, and "
            f"single executions differ from period to period (> {P2P_MIN_FRACTION} x the "
            "demos' period-to-period std)",
            ""
            if held_cl
            else (
                f"closed-loop std ratio {fmt(rc)} outside [{lo}, {hi}]"
                + (
                    ": one weight vector spans all periods, so the period-to-period part of "
                    "the demonstrations' variance is left out of the distribution"
                    if rc < lo
                    else ""
                )
                if not lo <= rc <= hi
                else "the executions repeat themselves from period to period (the noise the "
                "design derives is too small to vary them)"
            ),
        ),
        Claim(
            "Fig 3a: while the trajectory distribution is periodic, the single trajectories "
            "show the demonstrated variability [sampled, estimated phase + timing]",
            f"std ratio ProMP/demos {fmt(r)} (linear phase {fmt(m['linear.std_ratio'])}, "
            f"generator's phase {fmt(m['true_phase.std_ratio'])}); distribution period "
            f"mismatch {fmt(m['estimated.distribution_period_mismatch'])}",
            held_s,
            f"criterion: std ratio in [{lo}, {hi}] and the mean repeats every period; samples "
            "only (each exactly periodic); the phase estimate uses the generator's nominal "
            "shape as its template",
            ""
            if held_s
            else f"sampled std ratio {fmt(r)} outside [{lo}, {hi}]"
            + (" (the period-to-period variance is not in the weights)" if r < lo else ""),
        ),
        Claim(
            "Sec IV-B: the DMP approach would repeat always exactly the same movement",
            f"rhythmic DMP under the ProMP's control noise, same start distribution: "
            f"closed-loop std ratio DMP/demos {fmt(rd)} (ProMP {fmt(rc)}); period-to-period "
            f"std {fmt(m['rhythmic_dmp.period_to_period_std'])}",
            held_d,
            f"criterion: the DMP's std ratio < {lo} (it does not show the demonstrated "
            "variability: its spread is the noise's, not the demonstrations')",
            ""
            if held_d
            else f"under the ProMP's control noise (Σu = {fmt(m['control_noise'])}) the DMP's "
            f"spread (ratio {fmt(rd)}) is as large as the demonstrations': a noisy DMP does not "
            "repeat itself",
        ),
        Claim(
            "Fig 3a (bottom): the speed profile of the phase variable is adapted (learned)",
            f"speed profile error {fmt(m['phase.speed_error'])}, estimated range "
            f"{fmt(m['phase.speed_min_max_estimated'])} vs true "
            f"{fmt(m['phase.speed_min_max_true'])}",
            held_p,
            "criterion: profile error < 0.1; needs the generator's nominal shape as a template "
            "(not identifiable otherwise)",
            "" if held_p else "the template fit misses the speed profile",
        ),
    ]


def _figure(
    t: np.ndarray,
    y: np.ndarray,
    est: PhaseEstimate,
    q: np.ndarray,
    demo_std: np.ndarray,
    q_cl: np.ndarray,
    cl_std: np.ndarray,
    qd: np.ndarray,
    d_std: np.ndarray,
    true_speed: np.ndarray,
    est_speed: np.ndarray,
    one: np.ndarray,
    period: float,
) -> Any:
    fig, axes = new_figure(4, 1, figsize=(9, 11))
    a, b, c, d = axes[:, 0]
    for yi, z in zip(y[:, :, 0], est.phases, strict=True):
        a.plot(t, yi, color="0.3", lw=0.7)
        k = np.flatnonzero(np.diff(np.floor(z)) > 0) + 1  # start of each estimated period
        a.plot(t[k], yi[k], "rx", ms=6)
    a.plot([], [], color="0.3", lw=0.7, label="demonstrations")
    a.plot([], [], "rx", ms=6, label="start of a period (estimated phase)")
    a.set_ylabel("q")
    a.legend(fontsize=8, loc="lower right")
    a.set_title("(a) demonstrations (period-to-period variability)")
    for r in q_cl[:8]:
        b.plot(t, r, color="C0", lw=0.6, alpha=0.8)
    for r in qd[:8]:
        b.plot(t, r, color="C2", lw=0.6, alpha=0.8, ls="--")
    b.plot([], [], color="C0", lw=0.8, label="ProMP executed by its controller")
    b.plot([], [], color="C2", lw=0.8, ls="--", label="rhythmic DMP executed")
    b.set_ylabel("q")
    b.set_title("(b) eight executions of each method, same control noise")
    b.legend(fontsize=8, loc="lower right")
    c.plot(t, demo_std, color="C3", lw=2, label="demonstrations")
    c.plot(t, cl_std, color="C0", label="ProMP executed (exact)")
    c.plot(t, q.std(axis=0, ddof=1), color="C1", lw=0.8, label="ProMP samples, estimated phase")
    c.plot(t, d_std, color="C2", ls="--", label="rhythmic DMP executed (exact)")
    c.set_ylabel("std of q across movements")
    c.set_title("(c) variability across movements")
    c.legend(fontsize=8)
    d.plot(t[one], true_speed, color="k", label="generator")
    d.plot(t[one], est_speed, color="C0", ls="--", label="estimated (template fit)")
    d.axhline(1.0 / period, color="0.6", lw=0.8, label="constant")
    d.set_ylabel("dz/dt [periods/s]")
    d.set_title("(d) speed profile of the phase (one period)")
    d.legend(fontsize=8)
    for ax in (a, b, c, d):
        ax.set_xlabel("t [s]")
    return fig
