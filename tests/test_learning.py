"""Tests for promp.learning through ProMP.fit: EM recovers a known model, its objective is monotone,
it stays well-posed with few demonstrations; the two-stage estimate against an independent ridge
fit and np.cov; the marginal likelihood against a dense computation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import multivariate_normal

import promp
from promp import ConvergenceWarning, GaussianBasis, ProMP, VonMisesBasis
from promp.learning import demo_statistics, fit_em


def _true_model(seed=0, n_dofs=2, n_basis=6):
    rng = np.random.default_rng(seed)
    nw = n_dofs * n_basis
    a = rng.standard_normal((nw, nw)) * 0.3
    cov = a @ a.T / nw + 0.01 * np.eye(nw)
    return ProMP(
        basis=GaussianBasis(n_basis),
        weight_mean=rng.standard_normal(nw),
        weight_cov=cov,
        duration=1.0,
    )


def _synthetic_demos(model, n_demos, *, noise, seed, offsets=True):
    """Demos of different lengths, durations and start times, with observation noise."""
    rng = np.random.default_rng(seed)
    w = rng.multivariate_normal(model.weight_mean, model.weight_cov, size=n_demos)
    demos, times = [], []
    d, k = model.n_dofs, model.n_basis
    for i in range(n_demos):
        n = int(rng.integers(40, 120))
        dur = rng.uniform(0.5, 2.0)
        t0 = rng.uniform(-3.0, 3.0) if offsets else 0.0
        t = t0 + np.linspace(0.0, dur, n)
        y = model.basis(np.linspace(0.0, 1.0, n)) @ w[i].reshape(d, k).T
        demos.append(y + noise * rng.standard_normal((n, d)))
        times.append(t)
    return demos, times


def _stats(demos, times, basis):
    zs = [(t - t[0]) / (t[-1] - t[0]) for t in times]
    grids, group, keys = [], [], {}
    for z in zs:
        key = z.tobytes()
        if key not in keys:
            keys[key] = len(grids)
            grids.append(basis(z))
        group.append(keys[key])
    return demo_statistics(grids, np.array(group), [np.asarray(y, float) for y in demos])


# ---------------------------------------------------------------------------------- EM
def test_em_recovers_known_model():
    true = _true_model(0)
    sigma = 0.02
    demos, times = _synthetic_demos(true, 200, noise=sigma, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = ProMP.fit(demos, true.basis, times=times)
    assert p.fit_info.method == "em" and p.fit_info.converged
    assert p.fit_info.n_demos == 200
    durations = [t[-1] - t[0] for t in times]
    assert p.duration == pytest.approx(np.mean(durations), rel=1e-12)
    z = np.linspace(0, 1, 30)
    a, b = true.trajectory(z), p.trajectory(z * p.duration)
    sd = a.position_std
    # 200 demos: the mean is within a few standard errors, the std within ~10 %
    assert np.all(np.abs(b.position_mean - a.position_mean) < 5 * sd / np.sqrt(200) + 3e-3)
    assert_allclose(b.position_std, sd, rtol=0.12)
    assert_allclose(p.observation_noise, sigma, rtol=0.05)


def test_em_log_posterior_monotone_and_likelihood_matches_dense():
    true = _true_model(2, n_basis=5)
    demos, times = _synthetic_demos(true, 8, noise=0.05, seed=3)
    stats = _stats(demos, times, true.basis)
    res = fit_em(stats, max_iter=500, tol=1e-9)
    lp = res.log_posterior
    assert lp.size == res.n_iter >= 3
    assert np.all(np.diff(lp) >= -1e-9 * np.abs(lp[:-1]))
    assert np.all(np.diff(res.log_likelihood[:3]) != 0)
    # the reported marginal log-likelihood is that of the returned parameters (converged run),
    # the sum over demos of log N(vec Y_i | Psi_i mu, Psi_i Sigma Psi_i^T + noise), built densely
    assert res.converged
    total = 0.0
    d, k = stats.n_dofs, stats.n_basis
    for y, t in zip(demos, times, strict=True):
        z = (t - t[0]) / (t[-1] - t[0])
        psi = np.kron(np.eye(d), true.basis(z))  # DoF-major rows: d * n + step
        cov = psi @ res.weight_cov @ psi.T + np.diag(np.repeat(res.noise_var, len(t)))
        total += multivariate_normal(psi @ res.weight_mean, cov).logpdf(y.T.reshape(-1))
    assert_allclose(res.log_likelihood[-1], total, rtol=1e-9)
    assert k == 5


def _dense_log_likelihood(stats_demos, basis, mean, cov, noise_var):
    total = 0.0
    for y, z in stats_demos:
        d = y.shape[1]
        psi = np.kron(np.eye(d), basis(z))  # DoF-major rows: d * n + step
        c = psi @ cov @ psi.T + np.diag(np.repeat(noise_var, len(z)))
        total += multivariate_normal(psi @ mean, c).logpdf(y.T.reshape(-1))
    return total


def _log_prior(
    demos, n_basis, cov, noise_var, *, nu0=1.0, prior_scale=0.1, alpha0=1.0, noise_floor=1e-3
):
    """The documented priors of fit_em (defaults), written out densely."""
    y = np.concatenate(demos)
    s = np.maximum(y.std(axis=0), 1e-6 * (1 + np.abs(y).max(axis=0)))
    s0 = np.kron(np.diag((prior_scale * s) ** 2), np.eye(n_basis))  # DoF by DoF
    _, logdet = np.linalg.slogdet(cov)
    lp = -0.5 * nu0 * (logdet + np.trace(np.linalg.solve(cov, s0)))
    beta0 = alpha0 * (noise_floor * s) ** 2
    return lp + np.sum(-(alpha0 + 1) * np.log(noise_var) - beta0 / noise_var)


def test_em_converges_to_a_stationary_point_of_the_dense_log_posterior():
    true = _true_model(30, n_basis=5)
    demos, times = _synthetic_demos(true, 6, noise=0.05, seed=31)
    stats = _stats(demos, times, true.basis)
    res = fit_em(stats, max_iter=5000, tol=1e-12)
    zd = [(y, (t - t[0]) / (t[-1] - t[0])) for y, t in zip(demos, times, strict=True)]

    def objective(mean, cov, noise):
        return _dense_log_likelihood(zd, true.basis, mean, cov, noise) + _log_prior(
            demos, 5, cov, noise
        )

    best = objective(res.weight_mean, res.weight_cov, res.noise_var)
    assert_allclose(best, res.log_posterior[-1], rtol=1e-9)
    rng = np.random.default_rng(0)
    sd = np.sqrt(np.diag(res.weight_cov))
    a = rng.standard_normal(res.weight_cov.shape)
    sym = 0.5 * (a + a.T) * np.outer(sd, sd) * 0.01
    for eps in (0.01, -0.01):
        for dof in range(2):
            nv = res.noise_var.copy()
            nv[dof] *= 1 + eps
            assert objective(res.weight_mean, res.weight_cov, nv) < best
        assert objective(res.weight_mean, res.weight_cov * (1 + eps), res.noise_var) < best
        assert (
            objective(res.weight_mean, res.weight_cov + eps * sym / 0.01 * 0.01, res.noise_var)
            < best
        )
        assert (
            objective(
                res.weight_mean + eps * sd * rng.standard_normal(sd.size),
                res.weight_cov,
                res.noise_var,
            )
            < best
        )


def test_em_many_distinct_phase_grids():
    # more distinct grids than one EM chunk holds (2**22 // n_weights**2 = 655 for 80 weights)
    rng = np.random.default_rng(40)
    basis = GaussianBasis(20)
    n_grids, n, d = 2**22 // 80**2 + 1, 30, 4
    zs = [np.linspace(0.0, 1.0, n) ** (1 + 0.002 * i) for i in range(n_grids)]
    demos = np.cumsum(rng.standard_normal((n_grids, n, d)), axis=1) * 0.1
    demos += 0.05 * rng.standard_normal(demos.shape)
    stats = demo_statistics([basis(z) for z in zs], np.arange(n_grids), list(demos))
    with pytest.warns(ConvergenceWarning, match="EM did not converge in 1 iterations"):
        one = fit_em(stats, max_iter=1)
    with pytest.warns(ConvergenceWarning):
        two = fit_em(stats, max_iter=2)
    # iteration 2 reports the marginal log-likelihood of the parameters after one M-step:
    # all demos have n steps, so the dense (n*D)-dimensional Gaussians batch into one stack
    psi = np.stack([np.kron(np.eye(d), basis(z)) for z in zs])  # DoF-major rows
    cov = psi @ one.weight_cov @ psi.transpose(0, 2, 1) + np.diag(np.repeat(one.noise_var, n))
    lc = np.linalg.cholesky(cov)
    r = demos.transpose(0, 2, 1).reshape(n_grids, -1) - psi @ one.weight_mean
    white = np.linalg.solve(lc, r[..., None])[..., 0]
    logdet = 2 * np.log(np.diagonal(lc, axis1=1, axis2=2)).sum(axis=1)
    dense = -0.5 * np.sum(np.sum(white**2, axis=1) + logdet + n * d * np.log(2 * np.pi))
    assert_allclose(two.log_likelihood[1], dense, rtol=1e-10)
    assert two.log_posterior[1] >= two.log_posterior[0]


def test_em_single_demonstration_is_well_posed():
    true = _true_model(4)
    demos, times = _synthetic_demos(true, 1, noise=0.01, seed=5)
    p = ProMP.fit(demos, true.basis, times=times)
    ev = np.linalg.eigvalsh(p.weight_cov)
    assert np.all(np.isfinite(p.weight_cov)) and np.all(np.isfinite(p.weight_mean))
    assert ev[0] > 0 and np.linalg.matrix_rank(p.weight_cov) == p.n_weights
    assert np.all(p.observation_noise > 0)
    tr = p.trajectory(np.linspace(0, p.duration, 20))
    assert_allclose(
        tr.position_mean,
        demos[0][np.linspace(0, len(demos[0]) - 1, 20).round().astype(int)],
        atol=0.1,
    )


def test_em_fewer_demos_than_weights_full_rank():
    true = _true_model(6, n_basis=20)  # 40 weights, 3 demos
    demos, times = _synthetic_demos(true, 3, noise=0.01, seed=7)
    p = ProMP.fit(demos, GaussianBasis(20), times=times)
    ev = np.linalg.eigvalsh(p.weight_cov)
    assert ev[0] > 0 and np.linalg.matrix_rank(p.weight_cov) == 40
    assert np.all(np.isfinite(p.trajectory(np.linspace(0, p.duration, 10)).cov))
    # full rank covariances make products and blends possible
    q = promp.product([p, p])
    assert_allclose(q.weight_cov, p.weight_cov / 2, rtol=1e-6, atol=1e-12 * ev[-1])


def test_em_convergence_warning():
    true = _true_model(8)
    demos, times = _synthetic_demos(true, 5, noise=0.02, seed=9)
    with pytest.warns(ConvergenceWarning, match="EM did not converge in 2 iterations"):
        p = ProMP.fit(demos, true.basis, times=times, max_iter=2)
    assert p.fit_info.converged is False and p.fit_info.n_iter == 2
    assert len(p.fit_info.log_likelihood_history) == 2


# ---------------------------------------------------------------------------------- two-stage
def test_two_stage_matches_independent_ridge_and_cov():
    true = _true_model(10)
    demos, times = _synthetic_demos(true, 12, noise=0.03, seed=11)
    ridge = 1e-6
    p = ProMP.fit(demos, true.basis, times=times, method="two_stage", ridge=ridge)
    ws, sq, n_obs = [], 0.0, 0
    # the ridge shrinks each DoF's weights towards the DoF's mean position
    ref = np.ones((true.n_basis, 1)) * np.concatenate(demos).mean(axis=0)  # (K, D)
    for y, t in zip(demos, times, strict=True):
        phi = true.basis((t - t[0]) / (t[-1] - t[0]))
        g = phi.T @ phi
        lam = ridge * np.trace(g) / phi.shape[1]
        w = np.linalg.solve(g + lam * np.eye(phi.shape[1]), phi.T @ y + lam * ref)  # (K, D)
        ws.append(w.T.reshape(-1))  # DoF by DoF
        sq = sq + ((y - phi @ w) ** 2).sum(axis=0)
        n_obs += len(t)
    ws = np.array(ws)
    assert_allclose(p.weight_mean, ws.mean(axis=0), rtol=1e-9, atol=1e-10)
    assert_allclose(p.weight_cov, np.cov(ws, rowvar=False), rtol=1e-8, atol=1e-10)
    assert_allclose(p.observation_noise**2, sq / n_obs, rtol=1e-6)
    assert p.fit_info.method == "two_stage" and p.fit_info.n_iter == 0


def test_two_stage_single_demo_zero_cov():
    true = _true_model(12)
    demos, times = _synthetic_demos(true, 1, noise=0.0, seed=13)
    p = ProMP.fit(demos, true.basis, times=times, method="two_stage")
    assert_allclose(p.weight_cov, 0.0, atol=0)


# ---------------------------------------------------------------------------------- inputs
def test_times_with_any_start_offset_and_dt():
    true = _true_model(14)
    demos, times = _synthetic_demos(true, 6, noise=0.02, seed=15, offsets=False)
    a = ProMP.fit(demos, true.basis, times=times)
    b = ProMP.fit(demos, true.basis, times=[t + 123.4 for t in times])
    c = ProMP.fit(demos, true.basis, times=[t - 7.0 for t in times])
    for q in (b, c):
        assert_allclose(q.weight_mean, a.weight_mean, rtol=1e-6, atol=1e-8)
        assert_allclose(q.weight_cov, a.weight_cov, rtol=1e-5, atol=1e-9)
        assert q.duration == pytest.approx(a.duration, rel=1e-9)
    # a common dt equals explicit times arange(n) * dt
    same_len = [y[:50] for y in demos]
    d1 = ProMP.fit(same_len, true.basis, dt=0.02)
    d2 = ProMP.fit(same_len, true.basis, times=[np.arange(50) * 0.02] * len(same_len))
    assert_allclose(d1.weight_mean, d2.weight_mean, rtol=1e-12, atol=1e-14)
    assert d1.duration == pytest.approx(49 * 0.02)
    # a (n_demos, n_steps, n_dofs) array of demos
    d3 = ProMP.fit(np.stack(same_len), true.basis, dt=0.02)
    assert_allclose(d3.weight_mean, d1.weight_mean, rtol=1e-12, atol=1e-14)


def test_fit_does_not_mutate_inputs():
    true = _true_model(16)
    demos, times = _synthetic_demos(true, 4, noise=0.02, seed=17)
    demos_c = [d.copy() for d in demos]
    times_c = [t.copy() for t in times]
    for d in demos + times:
        d.setflags(write=False)  # read-only inputs must work
    ProMP.fit(demos, true.basis, times=times)
    ProMP.fit(demos, true.basis, times=times, method="two_stage")
    for a, b in zip(demos + times, demos_c + times_c, strict=True):
        assert np.array_equal(a, b)


def test_fit_dof_names_and_explicit_phases():
    true = _true_model(18)
    demos, times = _synthetic_demos(true, 4, noise=0.02, seed=19)
    p = ProMP.fit(demos, true.basis, times=times, dof_names=["a", "b"])
    assert p.dof_names == ("a", "b")
    zs = [(t - t[0]) / (t[-1] - t[0]) for t in times]
    q = ProMP.fit(demos, true.basis, phases=zs)
    assert_allclose(q.weight_mean, p.weight_mean, rtol=1e-6, atol=1e-8)
    assert q.duration == 1.0


def test_periodic_fit_with_von_mises_and_period():
    rng = np.random.default_rng(20)
    period = 0.8
    demos, times = [], []
    for _ in range(6):
        t = rng.uniform(-1, 1) + np.linspace(0, 2.5 * period, 150)
        ph = 2 * np.pi * (t - t[0]) / period
        amp = 1 + 0.1 * rng.standard_normal()
        y = np.stack([amp * np.sin(ph), np.cos(2 * ph)], axis=1)
        demos.append(y + 0.01 * rng.standard_normal(y.shape))
        times.append(t)
    p = ProMP.fit(demos, VonMisesBasis(12), times=times, period=period)
    assert p.duration == period
    t = np.linspace(0, 3 * period, 60)  # beyond one period: periodic basis
    m = p.mean_positions(t)
    ph = 2 * np.pi * t / period
    assert_allclose(m[:, 0], np.sin(ph), atol=0.05)
    assert_allclose(m[:, 1], np.cos(2 * ph), atol=0.05)
    std = p.trajectory(t).position_std[:, 0]
    assert_allclose(std, 0.1 * np.abs(np.sin(ph)), atol=0.08)
    with pytest.raises(ValueError, match="`period` needs a periodic basis"):
        ProMP.fit(demos, GaussianBasis(5), times=times, period=period)


def test_em_callback_reports_every_iteration() -> None:
    import promp

    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 40)
    demos = [
        np.sin(np.pi * t)[:, None] * rng.normal(1, 0.1) + 0.01 * rng.normal(size=(40, 1))
        for _ in range(8)
    ]
    seen: list[tuple[int, float]] = []
    p = promp.ProMP.fit(
        demos, promp.GaussianBasis(6), dt=t[1], callback=lambda it, lp: seen.append((it, lp))
    )
    assert [i for i, _ in seen] == list(range(1, p.fit_info.n_iter + 1))
    assert np.all(np.diff([lp for _, lp in seen]) >= -1e-8)  # EM never decreases it


# ---------------------------------------------------------------------------------- EMPrior
def test_em_prior_fields_reach_fit_em_and_match_the_dense_objective():
    """Every EMPrior field changes the fit the documented way: the converged objective is
    the dense log-likelihood plus the log-prior written out with these fields."""
    true = _true_model(50, n_basis=4)
    demos, times = _synthetic_demos(true, 5, noise=0.05, seed=51)
    stats = _stats(demos, times, true.basis)
    nw = true.n_weights
    rng = np.random.default_rng(52)
    a = rng.standard_normal((nw, nw))
    s0 = a @ a.T / nw + 0.1 * np.eye(nw)
    mu0 = rng.standard_normal(nw)
    prior = promp.EMPrior(
        strength=3.0, cov=s0, mean_strength=2.0, mean=mu0, noise_strength=2.5, noise_floor=0.02
    )
    res = fit_em(stats, prior=prior, max_iter=3000, tol=1e-13)
    zd = [(y, (t - t[0]) / (t[-1] - t[0])) for y, t in zip(demos, times, strict=True)]
    y = np.concatenate(demos)
    s = y.std(axis=0)

    def objective(mean, cov, noise):
        ll = _dense_log_likelihood(zd, true.basis, mean, cov, noise)
        _, logdet = np.linalg.slogdet(cov)
        lp = -0.5 * 3.0 * (logdet + np.trace(np.linalg.solve(cov, s0)))
        dm = mean - mu0
        lp += -0.5 * 2.0 * dm @ np.linalg.solve(cov, dm)
        beta0 = 2.5 * (0.02 * s) ** 2
        return ll + lp + np.sum(-(2.5 + 1) * np.log(noise) - beta0 / noise)

    best = objective(res.weight_mean, res.weight_cov, res.noise_var)
    assert_allclose(best, res.log_posterior[-1], rtol=1e-9)
    for eps in (1e-3, -1e-3):  # a stationary point: every perturbation lowers it
        assert objective(res.weight_mean + eps, res.weight_cov, res.noise_var) < best
        assert objective(res.weight_mean, res.weight_cov * (1 + eps), res.noise_var) < best
        assert objective(res.weight_mean, res.weight_cov, res.noise_var * (1 + eps)) < best
    # the mean prior pulls towards mu0
    free = fit_em(stats, max_iter=3000, tol=1e-13)
    assert np.linalg.norm(res.weight_mean - mu0) < np.linalg.norm(free.weight_mean - mu0)


def test_fit_with_prior_equals_the_shortcuts():
    true = _true_model(53)
    demos, times = _synthetic_demos(true, 4, noise=0.02, seed=54)
    a = ProMP.fit(demos, true.basis, times=times, prior_strength=2.0, prior_scale=0.3)
    b = ProMP.fit(demos, true.basis, times=times, prior=promp.EMPrior(strength=2.0, scale=0.3))
    assert_allclose(a.weight_cov, b.weight_cov, rtol=0, atol=0)
    assert a.fit_info.prior == b.fit_info.prior == promp.EMPrior(strength=2.0, scale=0.3)
    c = ProMP.fit(demos, true.basis, times=times)
    assert c.fit_info.prior == promp.EMPrior() and not np.allclose(c.weight_cov, a.weight_cov)


@pytest.mark.parametrize(
    ("kw", "exc", "match"),
    [
        ({"strength": 0.0}, ValueError, r"`strength` must be > 0.0, got 0.0"),
        ({"strength": "a"}, TypeError, r"`strength` must be a real number"),
        ({"scale": -1.0}, ValueError, r"`scale` must be > 0.0, got -1.0"),
        ({"scale": np.nan}, ValueError, r"`scale` must be finite"),
        ({"mean_strength": -1.0}, ValueError, r"`mean_strength` must be >= 0.0"),
        ({"noise_strength": 0.0}, ValueError, r"`noise_strength` must be > 0.0"),
        ({"noise_floor": -1e-3}, ValueError, r"`noise_floor` must be > 0.0"),
        ({"cov": np.eye(2), "scale": 0.1}, ValueError, r"give `scale` or `cov`, not both"),
        ({"cov": np.ones((2, 3))}, ValueError, r"`cov` must be a non-empty square matrix"),
        ({"cov": np.ones(3)}, ValueError, r"`cov` must be 2-dimensional"),
        ({"cov": [[1.0, 2.0], [0.0, 1.0]]}, ValueError, r"`cov` must be symmetric"),
        ({"cov": -np.eye(2)}, ValueError, r"`cov` must be positive semi-definite"),
        ({"cov": [[1.0, np.inf], [np.inf, 1.0]]}, ValueError, r"`cov` must be finite"),
        ({"mean": np.zeros(2)}, ValueError, r"`mean` has no effect with `mean_strength`=0"),
        ({"mean": [[0.0]], "mean_strength": 1.0}, ValueError, r"`mean` must be 1-dimensional"),
        (
            {"mean": np.zeros(3), "mean_strength": 1.0, "cov": np.eye(2)},
            ValueError,
            r"`mean` must have 2 entries like `cov`, got 3",
        ),
    ],
)
def test_em_prior_validation(kw, exc, match):
    with pytest.raises(exc, match=match):
        promp.EMPrior(**kw)


def test_em_prior_is_frozen_and_compares_by_value():
    p = promp.EMPrior(cov=np.eye(2))
    assert p == promp.EMPrior(cov=np.eye(2)) and p != promp.EMPrior(cov=2 * np.eye(2))
    assert p.scale is None and promp.EMPrior().scale == 0.1
    with pytest.raises(AttributeError):
        p.strength = 2.0  # type: ignore[misc]
    assert not p.cov.flags.writeable
    assert promp.EMPrior.from_dict(p.to_dict()) == p


def test_fit_prior_argument_errors():
    true = _true_model(55)
    demos, times = _synthetic_demos(true, 3, noise=0.02, seed=56)
    with pytest.raises(ValueError, match=r"give `prior` or `prior_strength`, not both"):
        ProMP.fit(demos, true.basis, times=times, prior=promp.EMPrior(), prior_strength=2.0)
    with pytest.raises(ValueError, match=r"`prior` is a setting of method='em', not 'two_st"):
        ProMP.fit(demos, true.basis, times=times, method="two_stage", prior=promp.EMPrior())
    with pytest.raises(ValueError, match=r"`prior_scale` is a setting of method='em'"):
        ProMP.fit(demos, true.basis, times=times, method="two_stage", prior_scale=0.2)
    with pytest.raises(TypeError, match=r"`prior` must be a promp.EMPrior, got dict"):
        ProMP.fit(demos, true.basis, times=times, prior={"strength": 1.0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"`prior.cov` must have shape \(12, 12\)"):
        ProMP.fit(demos, true.basis, times=times, prior=promp.EMPrior(cov=np.eye(3)))
    with pytest.raises(ValueError, match=r"`prior.mean` must have 12 entries"):
        ProMP.fit(
            demos,
            true.basis,
            times=times,
            prior=promp.EMPrior(mean_strength=1.0, mean=np.zeros(5)),
        )
    with pytest.raises(TypeError, match=r"`prior` must be a promp.EMPrior, got float"):
        fit_em(_stats(demos, times, true.basis), prior=1.0)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------- numerics
@pytest.mark.parametrize("method", ["em", "two_stage"])
@pytest.mark.parametrize("offset", [1e6, -3e8])
def test_constant_offset_changes_nothing_but_the_mean(method, offset):
    """Positions far from zero (micrometres, encoder counts): the residuals are formed from
    centred data, so noise and std are those of the same data near zero (the residual
    y'y - 2w'b + w'Gw of the raw data lost 99 % of the noise at an offset of 1e6)."""
    rng = np.random.default_rng(60)
    t = np.linspace(0, 1, 100)
    amp = rng.normal(1, 0.1, (8, 2))
    demos = [
        np.stack([np.sin(np.pi * t) * a, np.cos(np.pi * t) * b], 1)
        + 0.01 * rng.standard_normal((100, 2))
        for a, b in amp
    ]
    fits = []
    for off in (0.0, offset):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            p = ProMP.fit([d + off for d in demos], GaussianBasis(10), dt=t[1], method=method)
        fits.append((p, p.trajectory(t)))
    (p0, d0), (p1, d1) = fits
    assert_allclose(p1.observation_noise, p0.observation_noise, rtol=1e-6)  # issue: < 1 %
    assert_allclose(d1.position_std, d0.position_std, rtol=1e-6)
    assert_allclose(d1.position_mean - offset, d0.position_mean, rtol=0, atol=1e-6)
    # and the noise is the data's: near the generating 0.01
    assert_allclose(p0.observation_noise, 0.01, rtol=0.15)


def test_two_stage_noise_from_residual_vectors_at_an_offset():
    """The two-stage noise against residual vectors formed explicitly, in extended precision."""
    rng = np.random.default_rng(61)
    t = np.linspace(0, 1, 60)
    basis = GaussianBasis(7)
    demos = [
        1e6 + np.sin(3 * t)[:, None] * rng.normal(1, 0.2) + 0.003 * rng.standard_normal((60, 1))
        for _ in range(5)
    ]
    p = ProMP.fit(demos, basis, dt=t[1], method="two_stage", ridge=0.0)
    phi = basis(t).astype(np.longdouble)
    sq = np.longdouble(0)
    for y in demos:
        yl = y.astype(np.longdouble)
        c = yl - yl.mean()  # exact least squares is offset-free for a normalised basis
        w, *_ = np.linalg.lstsq(phi.astype(float), c.astype(float), rcond=None)
        r = c - phi @ w.astype(np.longdouble)
        sq += np.sum(r * r)
    assert_allclose(p.observation_noise**2, float(sq / 300), rtol=1e-6)


# ---------------------------------------------------------------------------------- E-step
def _mixed_grid_stats(seed=70, n_basis=12, n_dofs=3, lengths=(5, 7, 7, 9, 30)):
    """Demos on grids with fewer observations than weights (5, 7, 9 steps x 3 DoFs < 36)
    and one with more (30 steps), far from zero."""
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis)
    uniq = sorted(set(lengths))
    grids = [basis(np.linspace(0, 1, n) ** 1.3) for n in uniq]
    group = np.array([uniq.index(n) for n in lengths])
    ys = [5 + np.cumsum(rng.standard_normal((n, n_dofs)), axis=0) for n in lengths]
    stats = demo_statistics(grids, group, ys)
    nw = n_basis * n_dofs
    a = rng.standard_normal((nw, nw))
    params = promp.learning.EMParams(
        rng.standard_normal(nw), a @ a.T / nw + 0.1 * np.eye(nw), np.array([0.1, 0.2, 0.05])
    )
    return stats, params, grids, group, ys


@pytest.mark.parametrize("stack", [None, 36 * 30, 36])
def test_observation_space_e_step_equals_weight_space(stack, monkeypatch):
    # stack: the default, a stack that must be summed part by part (grids of 15-27 rows into
    # 30) beside a grid of 90 rows larger than it, and one row at a time
    if stack is not None:
        monkeypatch.setattr(promp.learning.em, "SYRK_STACK", stack)
    stats, params, *_ = _mixed_grid_stats()
    e_w = promp.learning.e_step(stats, params, space="weights")
    e_o = promp.learning.e_step(stats, params, space="observations")
    e_a = promp.learning.e_step(stats, params)  # auto: both kinds of grid
    for e in (e_o, e_a):
        for name in ("means", "cov_sum", "trace_gv"):
            x, y = getattr(e_w, name), getattr(e, name)
            assert_allclose(y, x, rtol=0, atol=1e-10 * np.abs(x).max(), err_msg=name)
        assert_allclose(e.log_likelihood, e_w.log_likelihood, rtol=1e-12)
    assert promp.learning.uses_observation_space(9, 3, 12)
    assert not promp.learning.uses_observation_space(30, 3, 12)
    with pytest.raises(ValueError, match=r"`space` must be 'auto', 'weights' or 'observations'"):
        promp.learning.e_step(stats, params, space="dense")


def test_e_step_against_the_dense_joint_gaussian():
    """Posterior means, covariances and evidence per demo, from the joint Gaussian of weights
    and observations built densely."""
    stats, params, grids, group, ys = _mixed_grid_stats(seed=71)
    d, k = 3, 12
    e = promp.learning.e_step(stats, params)
    mu = params.mean + stats.offset
    cov_sum = np.zeros_like(params.cov)
    trace = np.zeros(d)
    ll = 0.0
    for i, y in enumerate(ys):
        p = grids[group[i]]
        psi = np.kron(np.eye(d), p)  # DoF-major rows
        r = np.diag(np.repeat(params.noise_var, p.shape[0]))
        s = psi @ params.cov @ psi.T + r
        gain = params.cov @ psi.T @ np.linalg.inv(s)
        m = mu + gain @ (y.T.reshape(-1) - psi @ mu)
        v = params.cov - gain @ psi @ params.cov
        assert_allclose(e.means[i] + stats.offset, m, rtol=1e-9, atol=1e-9)
        cov_sum += v
        trace += [np.trace(p.T @ p @ v[j * k : (j + 1) * k, j * k : (j + 1) * k]) for j in range(d)]
        ll += multivariate_normal(psi @ mu, s).logpdf(y.T.reshape(-1))
    assert_allclose(e.cov_sum, cov_sum, rtol=1e-9, atol=1e-12)
    assert_allclose(e.trace_gv, trace, rtol=1e-9)
    assert_allclose(e.log_likelihood, ll, rtol=1e-11)


def test_fit_with_more_weights_than_observations_per_demo():
    """n_basis larger than a demo's steps: the observation-space E-step; EM's objective is
    still monotone and its likelihood the dense one."""
    true = _true_model(72, n_basis=30)
    demos, times = _synthetic_demos(true, 4, noise=0.02, seed=73)
    demos = [y[:20] for y in demos]
    times = [t[:20] for t in times]
    stats = _stats(demos, times, true.basis)
    assert all(promp.learning.uses_observation_space(p.shape[0], 2, 30) for p in stats.grids)
    res = fit_em(stats, max_iter=3000, tol=1e-8)
    assert res.converged  # so the returned parameters are those of the last entry
    lp = res.log_posterior
    assert np.all(np.diff(lp) >= -1e-9 * np.abs(lp[:-1]))
    zd = [(y, (t - t[0]) / (t[-1] - t[0])) for y, t in zip(demos, times, strict=True)]
    dense = _dense_log_likelihood(zd, true.basis, res.weight_mean, res.weight_cov, res.noise_var)
    assert_allclose(res.log_likelihood[-1], dense, rtol=1e-9)


def _short_grid_stats(lengths, seed=80, n_basis=30, n_dofs=2):
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis, width=0.02)
    uniq = sorted(set(lengths))
    grids = [basis(np.linspace(0, 1, n)) for n in uniq]
    group = np.array([uniq.index(n) for n in lengths])
    ys = [3 + np.cumsum(rng.standard_normal((n, n_dofs)), axis=0) for n in lengths]
    return demo_statistics(grids, group, ys)


@pytest.mark.parametrize("lengths", [(10, 10, 10, 10), (6, 9, 9), (12,)])
def test_row_space_reduction_is_exact(lengths):
    """Fewer grid rows than basis functions: EM on the row space equals EM on all weights."""
    stats = _short_grid_stats(lengths)
    assert promp.learning.reduction.row_space(stats, promp.EMPrior()) is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        a = fit_em(stats, max_iter=60, tol=1e-10, ridge=1e-4)
        b = fit_em(stats, max_iter=60, tol=1e-10, ridge=1e-4, row_space_reduction=False)
    assert a.n_iter == b.n_iter
    assert_allclose(a.log_posterior, b.log_posterior, rtol=1e-10, atol=1e-9)
    assert_allclose(a.log_likelihood, b.log_likelihood, rtol=1e-10, atol=1e-9)
    assert_allclose(a.weight_mean, b.weight_mean, rtol=0, atol=1e-8)
    assert_allclose(a.weight_cov, b.weight_cov, rtol=0, atol=1e-9 * np.abs(b.weight_cov).max())
    assert_allclose(a.noise_var, b.noise_var, rtol=1e-8)
    assert np.linalg.eigvalsh(a.weight_cov)[0] > 0


def test_row_space_reduction_only_when_exact():
    stats = _short_grid_stats((10, 10))
    rs = promp.learning.reduction.row_space
    assert rs(stats, promp.EMPrior(cov=np.eye(60))) is None  # a non-isotropic S0
    assert rs(stats, promp.EMPrior(mean_strength=1.0)) is None  # a mean prior
    assert rs(_short_grid_stats((20, 12)), promp.EMPrior()) is None  # 32 rows >= 30
    red = rs(stats, promp.EMPrior())
    assert red.rank == 10 and red.stats.n_basis == 10
    assert_allclose(red.basis.T @ red.basis, np.eye(10), atol=1e-12)


def test_singular_least_squares_is_a_clear_error():
    t = np.linspace(0, 1, 5)
    demos = [np.sin(t)[:, None] * a for a in (0.9, 1.1)]
    with (
        pytest.warns(promp.PlausibilityWarning),
        pytest.raises(ValueError, match=r"give `ridge` > 0 or fewer basis functions"),
    ):
        ProMP.fit(demos, GaussianBasis(8), dt=t[1], method="two_stage", ridge=0.0)
