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

from promp._validation import check_array, check_int, check_scalar, check_sequence
from promp.basis import VonMisesBasis
from promp.datasets.synthetic import rhythmic_demos
from promp.dmp import DMP, simulate_dmp
from promp.phase import SpeedProfilePhase
from promp.plotting import band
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
        rng=np.random.default_rng(seeds[0]),
    )
    t = demos.times[0]
    y = np.stack(demos.positions)  # (n_demos, n_steps, 1)
    demo_mean, demo_std = y[:, :, 0].mean(axis=0), y[:, :, 0].std(axis=0, ddof=1)
    template = fourier_template(NOMINAL_COEFFICIENTS)
    est = estimate_phase(demos.times, demos.positions, template, period=period)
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

    dmp = DMP.fit(t, demo_mean[:, None])
    dsim = simulate_dmp(dmp, t, 20, control_noise=0.0, rng=np.random.default_rng(seeds[2]))
    qd = dsim.states[:, :, 0]
    put(
        "dmp.std_ratio",
        float(qd.std(axis=0).mean() / demo_std.mean()),
        "DMP: time-averaged std across 20 noise-free executions / demos'",
    )
    put(
        "dmp.mean_rmse",
        float(rmse(qd[0], demo_mean)),
        "DMP: RMSE of its execution vs the demos' mean",
    )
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
    rows = tuple(
        (
            labels[k],
            fmt(metrics[f"{k}.std_ratio"]),
            fmt(metrics.get(f"{k}.std_error_vs_demos")),
            fmt(metrics[f"{k}.mean_rmse"]),
        )
        for k in (*models, "dmp")
    )
    table = Table(
        "Rhythmic movement: variability of the reproduction",
        ("source", "std ratio (model / demos)", "std-profile error", "mean RMSE vs demos"),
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
        "generator": "rhythmic_demos defaults: amplitude_std 0.1, coefficient_std 0.05, "
        "phase_std 0.02, speed_modulation 0.3, speed_peak 0.25",
        "phase_estimation": "template = generator's nominal shape; warp with 3 harmonics; "
        "SpeedProfilePhase.from_phase with 20 knots",
        "dmp": "discrete DMP on the 3-period mean demonstration, no noise",
    }
    fig = _figure(
        t, y, est, samples["estimated"], demo_mean, demo_std, qd, true_speed, est_speed, one, period
    )
    summary = (
        f"{n_demos} demonstrations of {n_periods} periods; the phase speed varies between "
        f"{fmt(metrics['phase.speed_min_max_true'])} periods/s. The speed profile is estimated "
        "against the generator's nominal shape (without a template it is not identifiable, see "
        "the module docstring). Variability is compared as std across samples vs std across "
        f"demonstrations ({n_samples} samples). Every ProMP sample is exactly periodic "
        "(one weight vector per sample), like each demonstration; the variability is between "
        "movements, not between periods. Std ratio = time-averaged std across samples / "
        "time-averaged std across demonstrations. The timing variability (phase offsets, std "
        f"{fmt(metrics['phase.offset_std_true'])} periods) is reproduced by drawing a time "
        "shift per sample from the estimated offsets. promp has no rhythmic DMP; a discrete "
        "DMP on the 3-period mean stands in (the point, a deterministic policy, is the same)."
    )
    return ExperimentResult(
        NAME, metrics, {NAME: fig}, claims, docs, (table, ptable), parameters, summary
    )


def _claims(m: dict[str, Any]) -> list[Claim]:
    lo, hi = STD_RATIO_RANGE
    r = m["estimated.std_ratio"]
    return [
        Claim(
            "Fig 3a: while the trajectory distribution is periodic, the single trajectories "
            "show the demonstrated variability [estimated phase]",
            f"std ratio ProMP/demos {fmt(r)} (linear phase {fmt(m['linear.std_ratio'])}, "
            f"generator's phase {fmt(m['true_phase.std_ratio'])}); distribution period "
            f"mismatch {fmt(m['estimated.distribution_period_mismatch'])}",
            lo <= r <= hi and m["estimated.distribution_period_mismatch"] < 1e-6,
            f"criterion: std ratio in [{lo}, {hi}] and the mean repeats every period",
        ),
        Claim(
            "Sec IV-B: the DMP approach would repeat always exactly the same movement",
            f"std across 20 DMP executions / demos' std = {fmt(m['dmp.std_ratio'])}",
            m["dmp.std_ratio"] < 1e-9,
            "criterion: < 1e-9 (noise-free executions; a discrete DMP stands in for a "
            "rhythmic one)",
        ),
        Claim(
            "Fig 3a (bottom): the speed profile of the phase variable is adapted (learned)",
            f"speed profile error {fmt(m['phase.speed_error'])}, estimated range "
            f"{fmt(m['phase.speed_min_max_estimated'])} vs true "
            f"{fmt(m['phase.speed_min_max_true'])}",
            m["phase.speed_error"] < 0.1,
            "criterion: profile error < 0.1; needs the nominal shape as a template (not "
            "identifiable otherwise)",
        ),
    ]


def _figure(
    t: np.ndarray,
    y: np.ndarray,
    est: PhaseEstimate,
    q: np.ndarray,
    demo_mean: np.ndarray,
    demo_std: np.ndarray,
    qd: np.ndarray,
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
    a.set_title("(a) demonstrations; x = start of each period (estimated phase)")
    for s in q[:10]:
        b.plot(t, s, color="0.55", lw=0.6)
    band(b, t, q.mean(axis=0), q.std(axis=0, ddof=1) / 2, "C0", None)
    b.plot(t, qd[0], color="C2", lw=1.2, ls="--", label="DMP (every execution)")
    b.set_title("(b) ProMP samples (grey), mean ± std (blue), estimated phase + timing")
    b.legend(fontsize=8, loc="lower right")
    c.plot(t, demo_std, color="C3", lw=2, label="demonstrations")
    c.plot(t, q.std(axis=0, ddof=1), color="C0", label="ProMP samples")
    c.plot(t, qd.std(axis=0), color="C2", ls="--", label="DMP")
    c.set_ylabel("std of q")
    c.set_title("(c) variability across movements")
    c.legend(fontsize=8)
    d.plot(t[one], true_speed, color="k", label="generator")
    d.plot(t[one], est_speed, color="C0", ls="--", label="estimated")
    d.axhline(1.0 / period, color="0.6", lw=0.8, label="constant")
    d.set_ylabel("dz/dt [periods/s]")
    d.set_title("(d) speed profile of the phase (one period)")
    d.legend(fontsize=8)
    for ax in (a, b, c, d):
        ax.set_xlabel("t [s]")
    return fig
