"""Tests for promp.gaussian: each closed-form operation against an independent dense computation."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import multivariate_normal

from promp import gaussian
from promp.gaussian import ConditioningError


def _random_spd(rng: np.random.Generator, n: int, *, jitter: float = 0.1) -> np.ndarray:
    a = rng.standard_normal((n, n))
    return a @ a.T / n + jitter * np.eye(n)


def _dense_posterior(mean, cov, h, y, noise):
    """Posterior of x from the joint Gaussian of (x, y), Schur complement built densely."""
    n = mean.shape[-1]
    joint = np.block([[cov, cov @ h.T], [h @ cov, h @ cov @ h.T + noise]])
    sxx, sxy, syy = joint[:n, :n], joint[:n, n:], joint[n:, n:]
    gain = sxy @ np.linalg.pinv(syy, rcond=1e-13, hermitian=True)
    mu_y = mean @ h.T
    return mean + (y - mu_y) @ gain.T, sxx - gain @ sxy.T


# ---------------------------------------------------------------------------------- condition
def test_condition_matches_dense_joint_gaussian():
    rng = np.random.default_rng(0)
    n, m = 7, 3
    mean = rng.standard_normal(n)
    cov = _random_spd(rng, n)
    h = rng.standard_normal((m, n))
    noise = _random_spd(rng, m, jitter=0.05) * 0.1
    y = rng.standard_normal(m)
    post = gaussian.condition(mean, cov, h, y, noise)
    ref_mean, ref_cov = _dense_posterior(mean, cov, h, y, noise)
    assert_allclose(post.mean, ref_mean, rtol=1e-10, atol=1e-12)
    assert_allclose(post.cov, ref_cov, rtol=1e-10, atol=1e-12)
    assert_allclose(post.cov, post.cov.T, rtol=0, atol=0)


def test_condition_batched_means_equal_loop():
    rng = np.random.default_rng(1)
    n, m, b = 5, 2, 4
    cov = _random_spd(rng, n)
    h = rng.standard_normal((m, n))
    noise = 0.01 * np.eye(m)
    means = rng.standard_normal((b, n))
    ys = rng.standard_normal((b, m))
    post = gaussian.condition(means, cov, h, ys, noise)
    assert post.mean.shape == (b, n)
    for i in range(b):
        single = gaussian.condition(means[i], cov, h, ys[i], noise)
        assert_allclose(post.mean[i], single.mean, rtol=1e-12, atol=1e-13)
        assert_allclose(post.cov, single.cov, rtol=1e-12, atol=1e-13)
    # one observation broadcast against a batch of prior means
    post_b = gaussian.condition(means, cov, h, ys[0], noise)
    for i in range(b):
        ref_mean, _ = _dense_posterior(means[i], cov, h, ys[0], noise)
        assert_allclose(post_b.mean[i], ref_mean, rtol=1e-10, atol=1e-12)


def test_condition_exact_observation_matches_dense_and_hits_target():
    rng = np.random.default_rng(2)
    n, m = 6, 2
    mean = rng.standard_normal(n)
    cov = _random_spd(rng, n)
    h = rng.standard_normal((m, n))
    y = np.array([0.7, -1.3])
    post = gaussian.condition(mean, cov, h, y, np.zeros((m, m)))
    ref_mean, ref_cov = _dense_posterior(mean, cov, h, y, np.zeros((m, m)))
    assert_allclose(post.mean, ref_mean, rtol=1e-10, atol=1e-12)
    assert_allclose(post.cov, ref_cov, rtol=1e-9, atol=1e-12)
    assert_allclose(h @ post.mean, y, rtol=0, atol=1e-12)
    assert_allclose(h @ post.cov @ h.T, 0.0, atol=1e-12)


def test_condition_exact_with_singular_innovation_low_rank_prior():
    # Prior of rank 2 in R^5; four exact observations of a point on the prior's support pin the
    # point down completely although S = H Sigma H^T (4x4) has rank 2.
    rng = np.random.default_rng(3)
    n, r, m = 5, 2, 4
    mean = rng.standard_normal(n)
    lf = rng.standard_normal((n, r))
    cov = lf @ lf.T
    x_true = mean + lf @ rng.standard_normal(r)
    h = rng.standard_normal((m, n))
    s = h @ cov @ h.T
    assert np.linalg.matrix_rank(s) == r  # the case under test: singular S
    post = gaussian.condition(mean, cov, h, h @ x_true, np.zeros((m, m)))
    assert np.all(np.isfinite(post.mean)) and np.all(np.isfinite(post.cov))
    assert_allclose(post.mean, x_true, rtol=0, atol=1e-9)
    assert_allclose(post.cov, 0.0, atol=1e-10)


def test_condition_exact_where_prior_variance_is_zero():
    # x0 has (numerically) zero prior variance; observing its own mean exactly is consistent.
    mean = np.array([0.5, 1.0, -1.0])
    cov = np.diag([1e-30, 1.0, 2.0])
    cov[1, 2] = cov[2, 1] = 0.5
    h = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    post = gaussian.condition(mean, cov, h, np.array([0.5, 2.0]), np.zeros((2, 2)))
    ref_mean, ref_cov = _dense_posterior(mean, cov, h[1:], np.array([2.0]), np.zeros((1, 1)))
    assert np.all(np.isfinite(post.mean))
    assert_allclose(post.mean, ref_mean, rtol=0, atol=1e-12)
    assert_allclose(post.cov, ref_cov, rtol=0, atol=1e-12)


def test_condition_repeated_exact_observation_is_consistent():
    rng = np.random.default_rng(4)
    mean = rng.standard_normal(3)
    cov = _random_spd(rng, 3)
    row = rng.standard_normal(3)
    h = np.stack([row, row])
    post = gaussian.condition(mean, cov, h, np.array([1.5, 1.5]), np.zeros((2, 2)))
    once = gaussian.condition(mean, cov, h[:1], np.array([1.5]), np.zeros((1, 1)))
    assert_allclose(post.mean, once.mean, rtol=0, atol=1e-10)
    assert_allclose(post.cov, once.cov, rtol=0, atol=1e-10)


def test_condition_contradictory_exact_observations_raise():
    rng = np.random.default_rng(5)
    mean = rng.standard_normal(3)
    cov = _random_spd(rng, 3)
    row = rng.standard_normal(3)
    h = np.stack([row, row])
    with pytest.raises(ConditioningError, match="inconsistent"):
        gaussian.condition(mean, cov, h, np.array([1.0, 2.0]), np.zeros((2, 2)))


def test_condition_exact_value_outside_zero_variance_support_raises():
    mean = np.array([0.5, 1.0])
    cov = np.diag([0.0, 1.0])
    h = np.eye(2)
    with pytest.raises(ConditioningError, match="zero variance"):
        gaussian.condition(mean, cov, h, np.array([0.7, 1.0]), np.zeros((2, 2)))


def test_condition_joseph_form_stays_psd_for_ill_conditioned_prior():
    rng = np.random.default_rng(6)
    n, m = 12, 5
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    cov = (q * np.logspace(-10, 2, n)) @ q.T
    cov = 0.5 * (cov + cov.T)
    mean = rng.standard_normal(n)
    for noise_scale in (0.0, 1e-8, 1e-2):
        h = rng.standard_normal((m, n))
        post = gaussian.condition(mean, cov, h, rng.standard_normal(m), noise_scale * np.eye(m))
        ev = np.linalg.eigvalsh(post.cov)
        assert ev[0] >= -1e-12 * ev[-1], (noise_scale, ev[0], ev[-1])
        # conditioning never increases variance in any direction
        ev_drop = np.linalg.eigvalsh(cov - post.cov)
        assert ev_drop[0] >= -1e-9 * np.abs(ev_drop).max()


# ---------------------------------------------------------------------------------- product
def _information_form(means, covs, exps):
    lam = sum(a * np.linalg.inv(c) for c, a in zip(covs, exps, strict=True))
    eta = sum(a * np.linalg.inv(c) @ m for m, c, a in zip(means, covs, exps, strict=True))
    cov = np.linalg.inv(lam)
    return cov @ eta, cov


def test_product_matches_information_form():
    rng = np.random.default_rng(7)
    n = 4
    means = [rng.standard_normal(n) for _ in range(3)]
    covs = [_random_spd(rng, n) for _ in range(3)]
    exps = np.array([0.5, 1.0, 2.5])
    g = gaussian.product(means, covs, exps)
    ref_mean, ref_cov = _information_form(means, covs, exps)
    assert_allclose(g.mean, ref_mean, rtol=1e-10, atol=1e-12)
    assert_allclose(g.cov, ref_cov, rtol=1e-10, atol=1e-12)


def test_product_zero_exponent_ignores_a_singular_factor():
    rng = np.random.default_rng(8)
    m1, c1 = rng.standard_normal(3), _random_spd(rng, 3)
    g = gaussian.product([m1, np.zeros(3)], [c1, np.zeros((3, 3))], np.array([1.0, 0.0]))
    assert_allclose(g.mean, m1, rtol=1e-12, atol=1e-12)
    assert_allclose(g.cov, c1, rtol=1e-10, atol=1e-12)


def test_product_singular_active_factor_raises():
    with pytest.raises(ValueError, match=r"primitives\[1\]. has a singular covariance"):
        gaussian.product([np.zeros(2), np.zeros(2)], [np.eye(2), np.zeros((2, 2))], np.ones(2))


def test_product_1d_against_numerical_density_product_on_a_grid():
    mus, sds, exps = [-0.4, 1.1], [0.7, 0.4], np.array([1.5, 0.6])
    g = gaussian.product([np.array([m]) for m in mus], [np.array([[s * s]]) for s in sds], exps)
    x = np.linspace(-8, 8, 200001)
    dens = np.ones_like(x)
    for m, s, a in zip(mus, sds, exps, strict=True):
        dens *= multivariate_normal(m, s * s).pdf(x) ** a
    dens /= np.trapezoid(dens, x)
    mean = np.trapezoid(x * dens, x)
    var = np.trapezoid((x - mean) ** 2 * dens, x)
    assert_allclose(g.mean[0], mean, rtol=0, atol=1e-8)
    assert_allclose(g.cov[0, 0], var, rtol=1e-7)


def test_batched_product_equals_per_step_product():
    rng = np.random.default_rng(9)
    p, t, n = 3, 5, 4
    means = rng.standard_normal((p, t, n))
    covs = np.stack([np.stack([_random_spd(rng, n) for _ in range(t)]) for _ in range(p)])
    exps = rng.uniform(0.0, 2.0, (t, p))
    exps[2, 1] = 0.0  # an inactive factor at one step
    covs[1, 2] = 0.0  # ... which may then be singular there
    mean, cov, prec = gaussian.batched_product(means, covs, exps)
    for s in range(t):
        active = [i for i in range(p) if exps[s, i] > 0]
        ref_mean, ref_cov = _information_form(
            [means[i, s] for i in active], [covs[i, s] for i in active], exps[s, active]
        )
        assert_allclose(mean[s], ref_mean, rtol=1e-10, atol=1e-12)
        assert_allclose(cov[s], ref_cov, rtol=1e-10, atol=1e-12)
        for i in range(p):
            ref_prec = np.linalg.inv(covs[i, s]) if exps[s, i] > 0 else np.zeros((n, n))
            assert_allclose(prec[i, s], ref_prec, rtol=1e-9, atol=1e-12)


def test_batched_product_singular_active_factor_raises():
    means = np.zeros((2, 3, 2))
    covs = np.broadcast_to(np.eye(2), (2, 3, 2, 2)).copy()
    covs[1, 1] = 0.0
    with pytest.raises(ValueError, match="primitive 1 has a singular state covariance"):
        gaussian.batched_product(means, covs, np.ones((3, 2)))


# ---------------------------------------------------------------------------------- densities
def test_logpdf_matches_scipy_including_batches():
    rng = np.random.default_rng(10)
    n = 5
    mean, cov = rng.standard_normal(n), _random_spd(rng, n)
    x = rng.standard_normal((3, 4, n))
    ref = multivariate_normal(mean, cov).logpdf(x.reshape(-1, n)).reshape(3, 4)
    assert_allclose(gaussian.logpdf(x, mean, cov), ref, rtol=1e-12, atol=1e-12)
    assert gaussian.logpdf(x[0, 0], mean, cov).shape == ()


def test_logpdf_not_positive_definite_raises():
    with pytest.raises(ValueError, match="`cov` must be positive definite"):
        gaussian.logpdf(np.zeros(2), np.zeros(2), np.diag([1.0, 0.0]))


def test_logpdf_woodbury_matches_scipy():
    rng = np.random.default_rng(11)
    m, r = 30, 4
    u = rng.standard_normal((m, r))
    nv = rng.uniform(0.01, 0.5, m)
    res = rng.standard_normal(m)
    ref = multivariate_normal(np.zeros(m), np.diag(nv) + u @ u.T).logpdf(res)
    assert_allclose(gaussian.logpdf_woodbury(res, nv, u), ref, rtol=1e-11)


# ---------------------------------------------------------------------------------- sampling
def test_sample_moments_converge():
    rng = np.random.default_rng(12)
    n, ns = 4, 40000
    mean, cov = rng.standard_normal(n), _random_spd(rng, n)
    x = gaussian.sample(mean, cov, ns, np.random.default_rng(13))
    assert x.shape == (ns, n)
    sd = np.sqrt(np.diag(cov))
    assert np.all(np.abs(x.mean(axis=0) - mean) < 5 * sd / np.sqrt(ns))
    se_cov = np.sqrt((np.outer(sd**2, sd**2) + cov**2) / ns)
    assert np.all(np.abs(np.cov(x, rowvar=False) - cov) < 5 * se_cov)


def test_sample_batched_mean_and_singular_cov():
    rng = np.random.default_rng(14)
    lf = rng.standard_normal((3, 1))
    cov = lf @ lf.T  # rank 1
    means = rng.standard_normal((2, 3))
    x = gaussian.sample(means, cov, 500, np.random.default_rng(15))
    assert x.shape == (500, 2, 3)
    assert np.all(np.isfinite(x))
    # every draw lies on the line mean + span(lf)
    dev = x - means
    resid = dev - (dev @ lf) @ lf.T / float((lf.T @ lf)[0, 0])
    assert_allclose(resid, 0.0, atol=1e-10)


def test_psd_factor_reproduces_singular_covariance_without_nan():
    rng = np.random.default_rng(16)
    lf = rng.standard_normal((5, 2))
    cov = lf @ lf.T
    cov[0, 0] -= 1e-17  # round-off negative eigenvalues must not become NaN
    f = gaussian.psd_factor(cov)
    assert np.all(np.isfinite(f))
    assert_allclose(f @ f.T, cov, rtol=0, atol=1e-12)


def test_precision_and_shift_singular_raises():
    with pytest.raises(ValueError, match="`p` has a singular covariance"):
        gaussian.precision_and_shift(np.zeros(2), np.zeros((2, 2)), "p")


def test_logpdf_lowrank_matches_dense_and_rejects_a_non_pd_core():
    rng = np.random.default_rng(21)
    r, nv, u = rng.standard_normal(5), rng.uniform(0.1, 1.0, 5), rng.standard_normal((5, 2))
    core = np.eye(2) + (u.T / nv) @ u
    got = gaussian.logpdf_lowrank(
        float(r @ (r / nv)), float(np.sum(np.log(nv))), core, (u.T / nv) @ r, 5
    )
    ref = multivariate_normal(np.zeros(5), np.diag(nv) + u @ u.T).logpdf(r)
    assert_allclose(got, ref, rtol=1e-12)
    with pytest.raises(ValueError, match="Woodbury core .* not positive definite"):
        gaussian.logpdf_lowrank(0.0, 0.0, -np.eye(2), np.zeros(2), 5)


def test_sample_with_a_given_factor_uses_it():
    rng = np.random.default_rng(22)
    f = rng.standard_normal((3, 2))
    x = gaussian.sample(np.ones(3), f @ f.T, 4, np.random.default_rng(1), factor=f)
    z = np.random.default_rng(1).standard_normal((4, 2))
    assert_allclose(x, 1.0 + z @ f.T, rtol=0, atol=0)
