"""ProMPMixture: EM against hand-checked and brute-force results."""

from __future__ import annotations

import os

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import logsumexp

import promp
from promp.mixture_em import ComponentCollapseError, _m_step


def _clusters(rng: np.random.Generator, n_per: int = 6, n_steps: int = 50):
    """Three patterns of two DoFs (sin, cos, ramp), durations varying."""
    demos, times, labels = [], [], []
    for lab, f in enumerate(
        (
            lambda z: np.c_[np.sin(np.pi * z), z],
            lambda z: np.c_[np.cos(np.pi * z), -z],
            lambda z: np.c_[z**2, np.sin(2 * np.pi * z)],
        )
    ):
        for _ in range(n_per):
            dur = rng.uniform(0.8, 1.2)
            t = np.linspace(0, dur, n_steps)
            demos.append(f(t / dur) * rng.normal(1, 0.05) + rng.normal(0, 0.01, (n_steps, 2)))
            times.append(t)
            labels.append(lab)
    return demos, times, np.array(labels)


@pytest.fixture(scope="module")
def data():
    return _clusters(np.random.default_rng(0))


@pytest.fixture(scope="module")
def mix(data):
    demos, times, _ = data
    return promp.ProMPMixture.fit(demos, promp.GaussianBasis(6), 3, times=times, rng=0)


def test_one_component_is_promp_fit(data):
    demos, times, _ = data
    b = promp.GaussianBasis(6)
    p = promp.ProMP.fit(demos, b, times=times, tol=1e-13, max_iter=3000)
    m = promp.ProMPMixture.fit(demos, b, 1, times=times, tol=1e-13, max_iter=3000)
    c = m.components[0]
    assert_allclose(m.weights, [1.0])
    assert_allclose(c.weight_mean, p.weight_mean, atol=1e-6)
    assert_allclose(c.weight_cov, p.weight_cov, atol=1e-6 * np.abs(p.weight_cov).max())
    assert_allclose(c.observation_noise, p.observation_noise, rtol=1e-5)


def test_hand_checked_two_clusters():
    # one basis function: each demo is a constant c_i + noise, its weight ~ its mean
    rng = np.random.default_rng(3)
    levels = np.array([1.0, 1.2, 0.9, 1.1, -2.0, -2.3, -1.8, -1.9])
    demos = [np.c_[np.full(200, c) + rng.normal(0, 1e-3, 200)] for c in levels]
    m = promp.ProMPMixture.fit(demos, promp.GaussianBasis(1), 2, dt=0.01, rng=0)
    order = np.argsort([c.weight_mean[0] for c in m.components])[::-1]
    assert_allclose(m.weights, [0.5, 0.5])
    resp = m.fit_info["responsibilities"][:, order]
    assert_allclose(resp, np.repeat(np.eye(2), 4, axis=0), atol=1e-12)
    means = np.array([np.mean(d) for d in demos])
    s0 = (0.1 * np.std(np.concatenate(demos))) ** 2  # ProMP.fit's prior, all data's spread
    for j, sl in zip(order, (slice(0, 4), slice(4, 8)), strict=True):
        c = m.components[j]
        mu = means[sl].mean()
        assert_allclose(c.weight_mean[0], mu, atol=1e-5)
        # (nu0 S0 + scatter) / (nu0 + N_j), nu0 = 1 (posterior variances ~1e-9 are negligible)
        var = (s0 + np.sum((means[sl] - mu) ** 2)) / (1 + 4)
        assert_allclose(c.weight_cov[0, 0], var, rtol=1e-4)
        assert_allclose(c.observation_noise, [1e-3], rtol=0.1)


def test_em_log_likelihood_is_the_mixture_density(data, mix):
    demos, times, labels = data
    ll = sum(mix.demo_log_likelihood(y, t) for y, t in zip(demos, times, strict=True))
    assert_allclose(mix.fit_info["log_likelihood"], ll, rtol=1e-6)
    # each pattern one component; a held-out demo's responsibilities agree
    resp = mix.fit_info["responsibilities"]
    for lab in range(3):
        assert len(set(np.argmax(resp[labels == lab], axis=1))) == 1
    r = mix.responsibilities(demos[0], times[0])
    assert_allclose(r, resp[0], atol=1e-6)
    comp = np.array([c.demo_log_likelihood(demos[0], times[0]) for c in mix.components])
    assert_allclose(
        mix.demo_log_likelihood(demos[0], times[0]), logsumexp(np.log(mix.weights) + comp)
    )


def test_reproducible_with_rng(data):
    demos, times, _ = data
    a = promp.ProMPMixture.fit(demos, promp.GaussianBasis(6), 3, times=times, rng=7)
    b = promp.ProMPMixture.fit(demos, promp.GaussianBasis(6), 3, times=times, rng=7)
    assert np.array_equal(a.weights, b.weights)
    for ca, cb in zip(a.components, b.components, strict=True):
        assert np.array_equal(ca.weight_cov, cb.weight_cov)


def test_mixture_beats_single_promp_held_out(data):
    demos, times, _ = data
    sel = promp.ProMPMixture.select(
        demos, promp.GaussianBasis(6), (1, 3), times=times, rng=0, n_folds=3
    )
    scores = sel.fit_info["selection"]["scores"]
    assert scores["3"] > scores["1"] and sel.n_components == 3
    bic = promp.ProMPMixture.select(
        demos, promp.GaussianBasis(6), (1, 3), times=times, rng=0, criterion="bic"
    )
    assert bic.fit_info["selection"]["criterion"] == "bic"
    assert set(bic.fit_info["selection"]["scores"]) == {"1", "3"}


def test_condition_reweights_by_evidence(mix):
    t0, y0, s = 0.5, np.array([0.0, -0.5]), 0.05
    q = mix.condition(t0, position=y0, position_std=s)
    # brute force: each component's density of the via-point from its per-step marginal
    ev = []
    for c in mix.components:
        d = c.trajectory([t0])
        cov = d.cov[0][:2, :2] + s**2 * np.eye(2)
        ev.append(
            np.log(np.linalg.det(2 * np.pi * cov)) * -0.5
            - 0.5 * (y0 - d.position_mean[0]) @ np.linalg.solve(cov, y0 - d.position_mean[0])
        )
    j = np.log(mix.weights) + np.array(ev)
    assert_allclose(q.weights, np.exp(j - logsumexp(j)), rtol=1e-8, atol=1e-300)
    for qc, c in zip(q.components, mix.components, strict=True):
        assert_allclose(qc.weight_mean, c.condition(t0, position=y0, position_std=s).weight_mean)
    # one DoF by name-free index, and a velocity
    q1 = mix.condition(
        0.3, position=[0.8], velocity=[1.0], position_std=0.1, velocity_std=0.5, dofs=[0]
    )
    assert_allclose(q1.weights.sum(), 1.0)
    with pytest.raises(ValueError, match="unbatched targets only"):
        mix.condition(0.5, position=np.zeros((2, 2)), position_std=0.1)


def test_sample_and_moments(mix):
    t = np.linspace(0, mix.duration, 5)
    s = mix.sample(t, 4000, rng=1)
    assert s.shape == (4000, 5, 2)
    mean, std = mix.moments(t)
    assert_allclose(s.mean(0), mean, atol=0.06)
    assert_allclose(s.std(0), std, atol=0.06)
    assert np.array_equal(mix.sample(t, 3, rng=2), mix.sample(t, 3, rng=2))


def test_phase_estimation_over_the_mixture(data, mix):
    demos, times, labels = data
    y, t = demos[0][:20], times[0][:20]
    grid = np.linspace(0.7, 1.4, 15)
    est = mix.estimate_phase(y, t, durations=grid)
    per = np.stack([c.estimate_phase(y, t, durations=grid).log_likelihoods for c in mix.components])
    lik = logsumexp(np.log(mix.weights)[:, None] + per, axis=0)
    lm, ls = promp.phase_estimation.duration_prior(mix.fit_info, mix.duration)
    lp = -0.5 * ((np.log(grid) - lm) / ls) ** 2
    lp -= logsumexp(lp)
    assert_allclose(est.log_evidence, logsumexp(lp + lik), rtol=1e-10)
    assert abs(mix.estimate_phase(y, t).duration - times[0][-1]) < 0.1
    q = mix.condition_on_observation(y, t, duration=1.0)
    ll1 = np.array(
        [c.estimate_phase(y, t, durations=[1.0]).log_likelihoods[0] for c in mix.components]
    )
    j = np.log(mix.weights) + ll1
    assert_allclose(q.weights, np.exp(j - logsumexp(j)), atol=1e-12)
    assert all(c.duration == pytest.approx(1.0) for c in q.components)
    assert q.weights[np.argmax(mix.fit_info["responsibilities"][0])] > 0.99


def test_save_load_round_trip(tmp_path, mix):
    path = os.fspath(tmp_path / "mix.json")
    mix.save(path)
    back = promp.load(path)
    assert isinstance(back, promp.ProMPMixture)
    assert np.array_equal(back.weights, mix.weights)
    for a, b in zip(back.components, mix.components, strict=True):
        assert np.array_equal(a.weight_cov, b.weight_cov)
        assert a.fit_info == b.fit_info


def test_bad_input(data):
    demos, times, _ = data
    b = promp.GaussianBasis(4)
    with pytest.raises(ValueError, match="`n_components` must be <= the number of demos"):
        promp.ProMPMixture.fit(demos[:2], b, 3, times=times[:2])
    with pytest.raises(ValueError, match="`n_components` must be >= 1"):
        promp.ProMPMixture.fit(demos, b, 0, times=times)
    same = [demos[0]] * 4
    with pytest.raises(ValueError, match="only 1 distinct demonstrations"):
        promp.ProMPMixture.fit(same, b, 2, times=[times[0]] * 4, rng=0)
    with pytest.raises(ValueError, match="exactly one of `times`"):
        promp.ProMPMixture.fit(demos, b, 2)
    with pytest.raises(ValueError, match="`criterion` must be 'cv' or 'bic'"):
        promp.ProMPMixture.select(demos, b, (1, 2), times=times, criterion="aic")
    with pytest.raises(ValueError, match="`n_folds` must be <="):
        promp.ProMPMixture.select(demos[:3], b, (1,), times=times[:3], n_folds=5)
    with pytest.raises(ValueError, match="exceeds a training fold"):
        promp.ProMPMixture.select(demos[:4], b, (4,), times=times[:4], n_folds=2)
    c = promp.ProMP(basis=b, weight_mean=np.zeros(8), weight_cov=np.eye(8), duration=1.0)
    with pytest.raises(ValueError, match="`weights` must be >= 0 and sum to 1"):
        promp.ProMPMixture((c, c), [0.7, 0.7])
    with pytest.raises(TypeError, match="sequence of ProMP"):
        promp.ProMPMixture(c, [1.0])
    other = promp.ProMP(
        basis=promp.GaussianBasis(3), weight_mean=np.zeros(6), weight_cov=np.eye(6), duration=1.0
    )
    with pytest.raises(ValueError, match="another basis"):
        promp.ProMPMixture((c, other), [0.5, 0.5])


def test_collapsing_component_is_an_error():
    # duplicates leave fewer distinct demonstrations than components: no seed for one
    rng = np.random.default_rng(0)
    demos = [np.c_[np.full(30, 1.0) + rng.normal(0, 1e-3, 30)]] * 3
    with pytest.raises(ComponentCollapseError, match="only 1 distinct demonstrations"):
        promp.ProMPMixture.fit(demos, promp.GaussianBasis(1), 2, dt=0.1, rng=0)
    # a component without responsibility in the M-step is empty: an error, not NaN
    resp = np.array([[1.0, 0.0], [1.0, 0.0]])
    m = np.zeros((2, 2, 1))
    with pytest.raises(ComponentCollapseError, match="component 1 is empty"):
        _m_step(resp, m, np.zeros((2, 1, 1)), np.ones((2, 1)), 0, np.eye(1), 1.0, None, None, None)


def test_recognize_accepts_mixtures(data, mix):
    demos, times, _ = data
    single = promp.ProMP.fit(demos[:6], promp.GaussianBasis(6), times=times[:6])
    y, t = demos[8][:20], times[8][:20]
    post = promp.recognize([single, mix], y, t)
    ev = np.array([m.estimate_phase(y, t).log_evidence for m in (single, mix)])
    assert_allclose(post, np.exp(ev - logsumexp(ev)), rtol=1e-9)
