"""Phase estimation, conditioning on an observed prefix, recognition, held-out scoring."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

import promp
from promp import gaussian
from promp.phase_estimation import (
    FALLBACK_LOG_STD,
    MIN_LOG_STD,
    PhaseSupportError,
    duration_prior,
)


def _demos(rng: np.random.Generator, n: int = 10) -> tuple[list, list]:
    """Three DoFs, durations varying +-25 %, amplitudes and an offset varying."""
    times, demos = [], []
    for dur in rng.uniform(0.8, 1.25, n):
        t = np.linspace(0, dur, int(60 * dur))
        z = t / dur
        a, b = rng.normal(1, 0.15, 2)
        y = np.c_[a * np.sin(np.pi * z), b * np.cos(np.pi * z) + 0.3 * a, a * z**2]
        times.append(t)
        demos.append(y + rng.normal(0, 0.01, y.shape))
    return demos, times


@pytest.fixture(scope="module")
def model() -> promp.ProMP:
    demos, times = _demos(np.random.default_rng(0))
    return promp.ProMP.fit(demos, promp.GaussianBasis(7), times=times, dof_names=("a", "b", "c"))


def _dense_loglik(p: promp.ProMP, y: np.ndarray, t: np.ndarray, dofs: list[int], T: float):
    """log N of the observation from the explicit (n_obs * n_dofs) joint Gaussian."""
    q = p.retimed(T)
    cov = q.position_cov(t)
    mean = q.mean_positions(t)
    sel = np.zeros((t.size, p.n_dofs), bool)
    sel[:, dofs] = True
    sel = sel.ravel()
    noise = np.tile(p.observation_noise**2, t.size)[sel]
    c = cov[np.ix_(sel, sel)] + np.diag(noise)
    return multivariate_normal(mean[:, dofs].ravel(), c).logpdf(y.ravel())


def _observation(T: float = 1.1, frac: float = 0.45, n: int = 18, seed: int = 1):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, frac * T, n))  # irregular spacing
    z = t / T
    return t, np.c_[np.sin(np.pi * z), z**2] + rng.normal(0, 0.01, (n, 2))


def test_likelihood_per_candidate_matches_dense_gaussian(model):
    t, y = _observation()
    cand = np.array([0.5, 0.7, 0.95, 1.1, 1.3, 2.0])
    est = model.estimate_phase(y, t, dofs=["a", "c"], durations=cand)
    for i, T in enumerate(cand):
        if T < t[-1]:
            assert est.log_likelihoods[i] == -np.inf and est.posterior[i] == 0
            continue
        assert_allclose(est.log_likelihoods[i], _dense_loglik(model, y, t, [0, 2], T), rtol=1e-9)
    # evidence and posterior from the dense likelihoods and the discretised log-normal prior
    m, s = duration_prior(model.fit_info, model.duration)
    lp = -0.5 * ((np.log(cand) - m) / s) ** 2
    lp -= logsumexp(lp)
    dense = np.array(
        [_dense_loglik(model, y, t, [0, 2], T) if T >= t[-1] else -np.inf for T in cand]
    )
    assert_allclose(est.log_evidence, logsumexp(lp + dense), rtol=1e-10)
    assert_allclose(est.posterior, np.exp(lp + dense - logsumexp(lp + dense)), atol=1e-12)
    assert_allclose(est.log_prior, lp, atol=1e-12)


def test_singular_covariance_path_matches_dense(model):
    # a rank-deficient weight covariance takes the factor form of the Woodbury identity
    w, v = np.linalg.eigh(model.weight_cov)
    w[:-5] = 0.0
    low = promp.ProMP(
        basis=model.basis,
        weight_mean=model.weight_mean,
        weight_cov=gaussian.symmetrize((v * w) @ v.T),
        duration=model.duration,
        observation_noise=model.observation_noise,
    )
    t, y = _observation()
    est = low.estimate_phase(y, t, dofs=[0, 2], durations=[1.0, 1.2])
    for i, T in enumerate((1.0, 1.2)):
        assert_allclose(est.log_likelihoods[i], _dense_loglik(low, y, t, [0, 2], T), rtol=1e-7)


def test_map_duration_and_phase(model):
    T = 1.15
    t = np.linspace(0, 0.5 * T, 30)
    z = t / T
    est = model.estimate_phase(np.c_[np.sin(np.pi * z), z**2], t, dofs=["a", "c"])
    assert abs(est.duration - T) < 0.06
    assert_allclose(est.posterior.sum(), 1.0, atol=1e-12)
    assert est.durations.shape == (50,) and np.all(np.diff(est.durations) > 0)
    assert_allclose(est.phase, t[-1] / est.duration, rtol=1e-12)
    assert est.duration == est.durations[np.argmax(est.posterior)]
    with pytest.raises(AttributeError):
        est.duration = 1.0  # frozen


def test_duration_prior_sources():
    d = [1.0, 2.0, 4.0]
    m, s = duration_prior({"durations": d}, np.mean(d))
    assert_allclose(m, np.log(2.0))
    assert_allclose(s, np.std(np.log(d)))  # ML, as FitInfo
    # a primitive retimed to twice its nominal duration: the prior moves with it
    m2, _ = duration_prior({"durations": d}, 2 * np.mean(d))
    assert_allclose(m2, np.log(4.0))
    assert duration_prior({"duration_log_mean": 0.3, "duration_log_std": 0.5}, 9.0) == (0.3, 0.5)
    assert duration_prior(None, 2.0) == (np.log(2.0), FALLBACK_LOG_STD)
    assert duration_prior({"durations": [1.5]}, 1.5) == (np.log(1.5), MIN_LOG_STD)

    class Typed:  # a typed fit record (attributes) works like a dict
        durations = (1.0, 1.0)

    assert duration_prior(Typed(), 1.0) == (0.0, MIN_LOG_STD)
    info = promp.FitInfo.from_durations([1.0, 1.5])
    assert_allclose(
        duration_prior(info, 1.25),
        (info.duration_log_mean, max(info.duration_log_std, MIN_LOG_STD)),
    )


def test_observation_longer_than_every_candidate(model):
    t, y = _observation(T=1.1, frac=0.9)
    with pytest.raises(PhaseSupportError, match="longer than every candidate"):
        model.estimate_phase(y, t, dofs=[0, 2], durations=[0.3, 0.5])


@pytest.mark.parametrize(
    ("positions", "t", "dofs", "match"),
    [
        (np.zeros((0, 3)), np.zeros(0), None, "`t` must not be empty"),
        (np.zeros((3, 3)), [0.0, 0.2, 0.1], None, "strictly increasing"),
        (np.zeros((3, 3)), [-0.1, 0.0, 0.1], None, r"`t` must be >= 0"),
        (np.zeros((3, 2)), [0.0, 0.1, 0.2], None, r"`positions` must have shape \(3, 3\)"),
        (np.zeros((3, 1)), [0.0, 0.1, 0.2], ["z"], "unknown DoF name 'z'"),
        (np.zeros((3, 1)), [0.0, 0.1, 0.2], [5], "out of range"),
        (np.zeros((3, 2)), [0.0, 0.1, 0.2], [0, 0], "distinct DoFs"),
        (np.full((3, 3), np.nan), [0.0, 0.1, 0.2], None, "finite"),
    ],
)
def test_bad_observations(model, positions, t, dofs, match):
    with pytest.raises(ValueError, match=match):
        model.estimate_phase(positions, t, dofs=dofs)
    with pytest.raises(ValueError, match=match):
        model.condition_on_observation(positions, t, dofs=dofs, duration=1.0)


def test_bad_models_and_durations(model):
    t, y = _observation()
    bare = promp.ProMP(
        basis=model.basis, weight_mean=model.weight_mean, weight_cov=model.weight_cov, duration=1.0
    )
    with pytest.raises(ValueError, match="positive `observation_noise`"):
        bare.estimate_phase(y, t, dofs=[0, 2])
    many = model.condition(0.5, position=np.zeros((2, 3)), position_std=0.1)
    with pytest.raises(ValueError, match="unbatched"):
        many.estimate_phase(y, t, dofs=[0, 2])
    with pytest.raises(ValueError, match="unbatched"):
        many.condition_on_observation(y, t, dofs=[0, 2])
    with pytest.raises(ValueError, match="`durations` must be > 0"):
        model.estimate_phase(y, t, dofs=[0, 2], durations=[0.0, 1.0])
    with pytest.raises(ValueError, match="`n_candidates` must be >= 1"):
        model.estimate_phase(y, t, dofs=[0, 2], n_candidates=0)
    with pytest.raises(ValueError, match=r"`t` must lie within \[0, duration"):
        model.condition_on_observation(y, t, dofs=[0, 2], duration=0.2)


def test_condition_on_observation_matches_dense_conditioning(model):
    t, y = _observation()
    T = 1.1
    q = model.condition_on_observation(y, t, dofs=["a", "c"], duration=T)
    assert q.duration == pytest.approx(T)
    # brute force: the joint Gaussian over the observed samples and the future of every DoF
    r = model.retimed(T)
    future = np.linspace(0.6, T, 7)
    allt = np.concatenate([t, future])
    cov = r.position_cov(allt)
    mean = r.mean_positions(allt).ravel()
    n, d = t.size, model.n_dofs
    obs = np.zeros((allt.size, d), bool)
    obs[:n, [0, 2]] = True
    obs = obs.ravel()
    s = cov[np.ix_(obs, obs)] + np.diag(np.tile(model.observation_noise[[0, 2]] ** 2, n))
    gain = np.linalg.solve(s, cov[np.ix_(obs, ~obs)]).T
    cond_mean = mean[~obs] + gain @ (y.ravel() - mean[obs])
    cond_cov = cov[np.ix_(~obs, ~obs)] - gain @ cov[np.ix_(obs, ~obs)]
    pred_mean = q.mean_positions(allt).ravel()[~obs]
    pred_cov = q.position_cov(allt)[np.ix_(~obs, ~obs)]
    assert_allclose(pred_mean, cond_mean, atol=1e-8)
    assert_allclose(pred_cov, cond_cov, atol=1e-9)
    # the default duration is the MAP estimate
    q2 = model.condition_on_observation(y, t, dofs=["a", "c"])
    assert q2.duration == pytest.approx(model.estimate_phase(y, t, dofs=[0, 2]).duration)
    # inputs untouched, results immutable
    assert not q.weight_mean.flags.writeable


def test_condition_on_observation_exact_without_noise(model):
    exact = promp.ProMP(
        basis=model.basis,
        weight_mean=model.weight_mean,
        weight_cov=model.weight_cov,
        duration=model.duration,
    )
    t = np.array([0.1, 0.4])
    y = np.array([[0.3], [0.8]])
    q = exact.condition_on_observation(y, t, dofs=[0], duration=1.0)
    assert_allclose(q.mean_positions(t)[:, 0], y[:, 0], atol=1e-8)
    tt = np.linspace(0, 0.5, 40)  # more exact samples than weights: they contradict
    with pytest.raises(promp.ConditioningError, match="inconsistent"):
        exact.condition_on_observation(np.c_[np.sin(9 * tt)], tt, dofs=[0], duration=1.0)


def test_interaction_promp_predicts_unobserved_dofs(model):
    # observe the "human" DoFs a, b; the "robot" DoF c is predicted (a * z^2)
    T, a, b = 1.0, 1.2, 0.9
    t = np.linspace(0, 0.5 * T, 25)
    z = t / T
    y = np.c_[a * np.sin(np.pi * z), b * np.cos(np.pi * z) + 0.3 * a]
    q = model.condition_on_observation(y, t, dofs=["a", "b"])
    prior_err = abs(model.retimed(T).mean_positions([T])[0, 2] - a)
    post_err = abs(q.mean_positions([q.duration])[0, 2] - a)
    assert post_err < 0.3 * prior_err


def test_demo_log_likelihood_is_phase_normalised(model):
    demos, times = _demos(np.random.default_rng(5), 1)
    y, t = demos[0], times[0]
    ll = model.demo_log_likelihood(y, t)
    # the same demo shifted and slowed scores the same (its own clock)
    assert_allclose(model.demo_log_likelihood(y, 3.0 + 2.0 * t), ll, rtol=1e-12)
    # brute force: the dense Gaussian at the normalised times
    tn = (t - t[0]) / (t[-1] - t[0]) * model.duration
    cov = model.position_cov(tn) + np.diag(np.tile(model.observation_noise**2, t.size))
    dense = multivariate_normal(model.mean_positions(tn).ravel(), cov).logpdf(y.ravel())
    assert_allclose(ll, dense, rtol=1e-9)
    assert_allclose(ll, model.log_likelihood(y, tn), rtol=1e-9)
    with pytest.raises(ValueError, match="at least 2 samples"):
        model.demo_log_likelihood(y[:1], t[:1])
    with pytest.raises(ValueError, match=r"`positions` must have shape"):
        model.demo_log_likelihood(y[:, :2], t)


def test_recognize(model):
    flipped = promp.ProMP(
        basis=model.basis,
        weight_mean=-model.weight_mean,
        weight_cov=model.weight_cov,
        duration=model.duration,
        observation_noise=model.observation_noise,
    )
    t, y = _observation()
    post = promp.recognize([flipped, model], y, t, dofs=[0, 2])
    assert post.shape == (2,) and post[1] > 0.999
    assert_allclose(post.sum(), 1.0)
    # brute force: evidences of estimate_phase, with a prior
    ev = np.array([m.estimate_phase(y, t, dofs=[0, 2]).log_evidence for m in (flipped, model)])
    prior = np.array([0.9, 0.1])
    j = np.log(prior) + ev
    assert_allclose(
        promp.recognize([flipped, model], y, t, dofs=[0, 2], prior=prior),
        np.exp(j - logsumexp(j)),
        rtol=1e-10,
    )
    assert promp.recognize([flipped, model], y, t, dofs=[0, 2], prior=[1, 0])[1] == 0.0
    # a model whose durations cannot cover the observation gets probability 0
    short = model.retimed(0.2)
    tl = np.linspace(0, 0.9, 20)
    yl = np.c_[np.sin(np.pi * tl / 1.1), (tl / 1.1) ** 2]
    p2 = promp.recognize([short, model], yl, tl, dofs=[0, 2])
    assert p2[0] == 0.0 and p2[1] == 1.0
    with pytest.raises(ValueError, match="no model can cover"):
        promp.recognize([short], yl, tl, dofs=[0, 2])
    with pytest.raises(ValueError, match="non-empty sequence"):
        promp.recognize([], y, t)
    with pytest.raises(TypeError, match="models\\[0\\]"):
        promp.recognize([object()], y, t)
    with pytest.raises(ValueError, match="`prior` must be >= 0"):
        promp.recognize([model, flipped], y, t, dofs=[0, 2], prior=[0, 0])
    with pytest.raises(ValueError, match=r"`prior` must have shape \(2\)"):
        promp.recognize([model, flipped], y, t, dofs=[0, 2], prior=[1.0])


def test_blocked_batch_matches_dense_evidence(model, monkeypatch):
    # recognize's batch (all models' candidates, in cache-sized blocks) against the evidence
    # summed from the dense joint Gaussian of every candidate; tiny blocks force the split
    # over models and over one model's candidates
    from promp import phase_estimation as pe

    t, y = _observation()
    models = [model, model.retimed(0.9), model.retimed(0.45)]  # some candidates too short
    dense = []
    for m in models:
        lm, ls = duration_prior(m.fit_info, m.duration)
        cand, lprior = pe.candidate_grid(lm, ls, 8)
        ll = [_dense_loglik(m, y, t, [0, 2], T) if T >= t[-1] else -np.inf for T in cand]
        dense.append(logsumexp(lprior + np.array(ll)))
    want = np.exp(np.array(dense) - logsumexp(dense))
    for block in (pe.BLOCK, 3 * 15**2, 1):
        monkeypatch.setattr(pe, "BLOCK", block)
        got = promp.recognize(models, y, t, dofs=[0, 2], n_candidates=8)
        assert_allclose(got, want, rtol=1e-8, atol=1e-300)
        ev = [m.estimate_phase(y, t, dofs=[0, 2], n_candidates=8).log_evidence for m in models]
        assert_allclose(ev, dense, rtol=1e-10)


@pytest.mark.parametrize(
    "basis",
    [promp.GaussianBasis(50), promp.GaussianBasis(20, margin=0.1), promp.GaussianBasis(2)],
    ids=repr,
)
def test_exponent_range_equals_the_full_reductions(basis):
    # the pair of centres found by arithmetic gives exactly the column maxima, also at, next
    # to and between centres, and outside them
    from promp.basis import _exponent_range, _gaussian_exponent

    c, h = basis.centers, basis.width
    z = np.concatenate(
        [
            np.random.default_rng(4).uniform(-0.5, 1.5, 5000),
            c,
            np.nextafter(c, 2),
            np.nextafter(c, -2),
            c[1:] - np.diff(c) / 2,
        ]
    )
    full = _gaussian_exponent(c[:, None] - z[None, :], h)
    top, low = _exponent_range(c, z, h)
    assert np.array_equal(top, full.max(axis=0))
    assert np.array_equal(low, full.min(axis=0))


@pytest.mark.parametrize("basis", [promp.GaussianBasis(30), promp.VonMisesBasis(12)], ids=repr)
def test_flushed_basis_values_equal_the_basis(basis):
    # the fast values of phase estimation: the basis' own numbers (to the rounding of the
    # normalising sum, added in another order), exact zeros below 1e-150
    c = basis.centers  # also exactly at, next to and between centres (where the pair of
    # centres around z found by arithmetic can shift by one)
    z = np.concatenate(
        [
            np.linspace(-0.5, 1.5, 401),
            c,
            np.nextafter(c, 2),
            np.nextafter(c, -2),
            c[1:] - np.diff(c) / 2,
        ]
    )
    ref = basis(z)
    fast = basis._values_t(z.copy()).T
    kept = ref >= 1.01e-150
    assert_allclose(fast[kept], ref[kept], rtol=4e-16 * basis.n_basis, atol=0)
    assert np.all(fast[ref < 0.99e-150] == 0.0)
    assert np.any(~kept) == (not basis.periodic)  # far from a Gaussian's centres: flushed
    assert basis._values_t(np.zeros(0)).shape == (basis.n_basis, 0)
