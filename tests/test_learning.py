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
    for y, t in zip(demos, times, strict=True):
        phi = true.basis((t - t[0]) / (t[-1] - t[0]))
        g = phi.T @ phi
        lam = ridge * np.trace(g) / phi.shape[1]
        w = np.linalg.solve(g + lam * np.eye(phi.shape[1]), phi.T @ y)  # (K, D)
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
