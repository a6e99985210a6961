"""ContextualProMP: joint Gaussian (mixture) over context and weights, GMR."""

from __future__ import annotations

import os

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

import promp


def _reaching(rng: np.random.Generator, n: int, nonlinear: bool = False):
    """Movements to a 2-D goal (the context); optionally a via-height nonlinear in the goal."""
    goals = rng.uniform(-1, 1, (n, 2))
    t = np.linspace(0, 1, 60)
    demos = []
    for g in goals:
        bump = np.sin(np.pi * t) * (np.sin(3 * g[0]) if nonlinear else 0.3 * g[1])
        y = np.c_[g[0] * (1 - np.cos(np.pi * t)) / 2, g[1] * t + bump]
        demos.append(y + rng.normal(0, 0.005, y.shape))
    return demos, goals, t


@pytest.fixture(scope="module")
def linear():
    demos, goals, t = _reaching(np.random.default_rng(0), 15)
    return promp.ContextualProMP.fit(demos, goals, promp.GaussianBasis(7), dt=t[1]), goals, t


def test_joint_gaussian_context_block_is_the_contexts_moments(linear):
    cp, goals, _ = linear
    assert cp.n_components == 1 and cp.n_context == 2
    assert_allclose(cp.means[0, :2], goals.mean(0), atol=1e-12)
    # (nu0 S0 + scatter) / (nu0 + n), S0 = diag((0.1 std)^2), nu0 = 1
    dev = goals - goals.mean(0)
    s0 = np.diag((0.1**2) * goals.var(0))
    assert_allclose(cp.covs[0, :2, :2], (s0 + dev.T @ dev) / (1 + 15), rtol=1e-10)


def test_given_is_the_joint_conditional(linear):
    cp, _, t = linear
    c = np.array([0.3, -0.6])
    p = cp.given(c)
    m, s = cp.means[0], cp.covs[0]
    gain = np.linalg.solve(s[:2, :2], s[:2, 2:]).T
    assert_allclose(p.weight_mean, m[2:] + gain @ (c - m[:2]), atol=1e-10)
    assert_allclose(p.weight_cov, s[2:, 2:] - gain @ s[:2, 2:], atol=1e-10)
    # a linear task: the goal is reached
    assert_allclose(p.mean_positions([1.0])[0], c, atol=0.02)
    assert isinstance(p, promp.ProMP) and p.observation_noise is not None
    mix = cp.given(c, collapse=False)
    assert isinstance(mix, promp.ProMPMixture) and mix.n_components == 1


def test_mixture_gmr_weights_and_moment_matching():
    demos, goals, t = _reaching(np.random.default_rng(1), 30, nonlinear=True)
    cp = promp.ContextualProMP.fit(
        demos, goals, promp.GaussianBasis(7), dt=t[1], n_components=3, rng=0
    )
    c = np.array([0.2, 0.1])
    mix = cp.given(c, collapse=False)
    nc = cp.n_context
    lh = np.array(
        [
            np.log(cp.weights[j])
            + multivariate_normal(cp.means[j, :nc], cp.covs[j, :nc, :nc]).logpdf(c)
            for j in range(3)
        ]
    )
    assert_allclose(mix.weights, np.exp(lh - logsumexp(lh)), rtol=1e-8, atol=1e-300)
    one = cp.given(c)
    mus = np.stack([q.weight_mean for q in mix.components])
    covs = np.stack([q.weight_cov for q in mix.components])
    h = mix.weights
    mu = h @ mus
    cov = np.einsum("j,jab->ab", h, covs + np.einsum("ja,jb->jab", mus, mus)) - np.outer(mu, mu)
    assert_allclose(one.weight_mean, mu, atol=1e-10)
    assert_allclose(one.weight_cov, cov, atol=1e-10)


def test_mixture_captures_nonlinear_dependence():
    def data(rng, n):  # a via-height sin(3 g), nonlinear in the 1-D context g
        g = rng.uniform(-1, 1, n)
        t = np.linspace(0, 1, 60)
        demos = [
            np.c_[a * (1 - np.cos(np.pi * t)) / 2, np.sin(3 * a) * np.sin(np.pi * t)]
            + rng.normal(0, 0.005, (60, 2))
            for a in g
        ]
        return demos, g, t

    rng = np.random.default_rng(2)
    demos, goals, t = data(rng, 40)
    test_demos, test_goals, _ = data(rng, 10)
    err = {}
    for n in (1, 4):
        cp = promp.ContextualProMP.fit(
            demos, goals, promp.GaussianBasis(7), dt=t[1], n_components=n, rng=0, n_init=3
        )
        err[n] = np.mean(
            [
                np.sqrt(np.mean((cp.given(g).mean_positions(t) - y) ** 2))
                for y, g in zip(test_demos, test_goals, strict=True)
            ]
        )
    assert err[4] < 0.5 * err[1]


def test_save_load_round_trip(tmp_path, linear):
    cp = linear[0]
    path = os.fspath(tmp_path / "ctx.json")
    cp.save(path)
    back = promp.load(path)
    assert isinstance(back, promp.ContextualProMP)
    assert np.array_equal(back.covs, cp.covs) and back.n_context == cp.n_context
    assert np.array_equal(back.given([0.1, 0.2]).weight_mean, cp.given([0.1, 0.2]).weight_mean)


def test_bad_input(linear):
    cp, goals, t = linear
    demos, _, _ = _reaching(np.random.default_rng(0), 15)
    b = promp.GaussianBasis(5)
    with pytest.raises(ValueError, match="`contexts` must have 15 rows"):
        promp.ContextualProMP.fit(demos, goals[:3], b, dt=t[1])
    bad = goals.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="`contexts` must be finite"):
        promp.ContextualProMP.fit(demos, bad, b, dt=t[1])
    with pytest.raises(ValueError, match="`n_components` must be <= the number of demos"):
        promp.ContextualProMP.fit(demos, goals, b, dt=t[1], n_components=16)
    with pytest.raises(ValueError, match="`context` must have 2 value"):
        cp.given([1.0])
    with pytest.raises(ValueError, match="`context` must be finite"):
        cp.given([np.inf, 0.0])
    with pytest.raises(ValueError, match="`weights` must be >= 0 and sum to 1"):
        promp.ContextualProMP(
            basis=b, weights=[0.5], means=np.zeros((1, 6)), covs=np.eye(6)[None], n_context=1
        )
    with pytest.raises(ValueError, match="`means` must have shape"):
        promp.ContextualProMP(
            basis=b, weights=[1.0], means=np.zeros((1, 7)), covs=np.eye(7)[None], n_context=1
        )
    # a 1-D context array is one context per demo
    cp1 = promp.ContextualProMP.fit(demos, goals[:, 0], b, dt=t[1])
    assert cp1.n_context == 1 and cp1.given(0.5).n_dofs == 2
