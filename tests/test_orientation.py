"""Tests for promp.OrientationProMP: unit-norm samples, the double cover, exact and noisy
via-orientations, tangent covariances against Monte Carlo, files, bad input."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp import OrientationProMP, ProMP
from promp.kinematics import (
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
    rotation_angle,
)

T = np.linspace(0.0, 1.0, 50)
Q0 = quaternion_exp([0.3, -0.5, 1.0])


def _true_mean(t):
    return quaternion_multiply(
        quaternion_exp(np.stack([0.9 * np.sin(np.pi * t), 0.6 * t, -0.4 * t**2], axis=1)), Q0
    )


def _demos(n=20, seed=0, spread=0.08):
    rng = np.random.default_rng(seed)
    basis = promp.GaussianBasis(5)(T)  # smooth deviations
    out = []
    for _ in range(n):
        v = basis @ (spread * rng.standard_normal((5, 3)))
        out.append(quaternion_multiply(quaternion_exp(v), _true_mean(T)))
    return out


@pytest.fixture(scope="module")
def model():
    return OrientationProMP.fit(_demos(), promp.GaussianBasis(8), dt=T[1])


def _tangent_moments(q, mean):
    v = quaternion_log(quaternion_multiply(q, quaternion_conjugate(mean)))  # (n, 3)
    return v.mean(axis=0), np.cov(v.T)


def test_samples_are_unit_quaternions(model):
    s = model.sample(T, 200, rng=1)
    assert s.shape == (200, 50, 4)
    assert np.max(np.abs(np.linalg.norm(s, axis=-1) - 1.0)) < 1e-12
    c = model.condition(0.5, orientation=_true_mean(np.array([0.5]))[0], orientation_std=0.01)
    s = c.sample(T, 50, rng=2)
    assert np.max(np.abs(np.linalg.norm(s, axis=-1) - 1.0)) < 1e-12


def test_mean_trajectory_recovers_the_generating_mean(model):
    assert np.max(rotation_angle(model.trajectory(T).mean, _true_mean(T))) < 0.05
    assert np.max(rotation_angle(model.mean_trajectory(T), _true_mean(T))) < 0.05
    # the tangent primitive is centred on the mean trajectory (a smoothed intrinsic mean)
    assert np.max(np.abs(model.tangent.mean_positions(T))) < 1e-3


def test_double_cover_sign_flips_do_not_change_the_model(model):
    rng = np.random.default_rng(3)
    flipped = [q * rng.choice([-1.0, 1.0], size=(q.shape[0], 1)) for q in _demos()]
    other = OrientationProMP.fit(flipped, promp.GaussianBasis(8), dt=T[1])
    a, b = model.trajectory(T), other.trajectory(T)
    assert np.max(rotation_angle(a.mean, b.mean)) < 1e-9
    assert_allclose(a.cov, b.cov, rtol=1e-6, atol=1e-12)


def test_exact_via_orientation_is_hit(model):
    held_out = _demos(1, seed=7, spread=0.15)[0]
    for i in (10, 25, 49):
        g = held_out[i]
        c = model.condition(T[i], orientation=-g)  # the other cover
        assert rotation_angle(c.trajectory([T[i]]).mean[0], g) < 1e-8
        s = c.sample([T[i]], 20, rng=4)[:, 0]
        assert np.max(rotation_angle(s, g)) < 1e-8
        assert np.max(c.trajectory([T[i]]).std) < 1e-6


def test_several_via_orientations_jointly(model):
    held_out = _demos(1, seed=8)[0]
    idx = [5, 30, 45]
    c = model.condition(T[idx], orientation=held_out[idx])
    assert np.max(rotation_angle(c.trajectory(T[idx]).mean, held_out[idx])) < 1e-8


def test_trajectory_covariance_matches_monte_carlo_after_conditioning(model):
    g = quaternion_multiply(quaternion_exp([0.15, -0.1, 0.05]), _true_mean(np.array([0.6]))[0])
    c = model.condition(0.6, orientation=g, orientation_std=0.03)
    t = np.array([0.2, 0.6, 0.9])
    tr = c.trajectory(t)
    s = c.sample(t, 6000, rng=5)
    for j in range(t.size):
        mean_v, cov = _tangent_moments(s[:, j], tr.mean[j])
        se = np.sqrt(np.diag(tr.cov[j]) / 6000)
        assert np.all(np.abs(mean_v) < 5 * se + 1e-4)  # tr.mean is the samples' mean
        assert_allclose(cov, tr.cov[j], rtol=0.1, atol=0.05 * np.max(np.diag(tr.cov[j])))
    # the via: the samples' tangent spread around g is about the posterior's
    v = quaternion_log(quaternion_multiply(s[:, 1], quaternion_conjugate(g)))
    assert np.all(v.std(axis=0) < 0.03)


def test_log_likelihood_prefers_in_distribution_trajectories(model):
    good = _demos(1, seed=9)[0]
    bad = quaternion_multiply(quaternion_exp([0.0, 0.0, 0.5]), good)
    assert model.log_likelihood(good, T) > model.log_likelihood(bad, T) + 100
    assert model.log_likelihood(-good, T) == pytest.approx(model.log_likelihood(good, T))


def test_save_load_round_trip(model, tmp_path):
    path = os.fspath(tmp_path / "ori.json")
    c = model.condition(0.5, orientation=_true_mean(np.array([0.5]))[0], orientation_std=0.02)
    c.save(path)
    for back in (promp.load(path), OrientationProMP.load(path)):
        assert isinstance(back, OrientationProMP)
        assert np.array_equal(back.reference, c.reference)
        assert np.array_equal(back.mean_weights, c.mean_weights)
        assert np.array_equal(back.tangent.weight_cov, c.tangent.weight_cov)
        assert np.array_equal(back.sample(T, 3, rng=0), c.sample(T, 3, rng=0))
    with pytest.raises(promp.ModelFileError, match="not a ProMP"):
        ProMP.load(path)
    other = os.fspath(tmp_path / "p.json")
    model.tangent.save(other)
    with pytest.raises(promp.ModelFileError, match="not an OrientationProMP"):
        OrientationProMP.load(other)


def test_bad_input(model):
    demos = _demos(3)
    zero = [d.copy() for d in demos]
    zero[1][4] = 0.0
    with pytest.raises(ValueError, match=r"`quaternions\[1\]` contains a zero quaternion"):
        OrientationProMP.fit(zero, promp.GaussianBasis(5), dt=T[1])
    with pytest.raises(ValueError, match=r"must have shape \(n_steps, 4\)"):
        OrientationProMP.fit([d[:, :3] for d in demos], promp.GaussianBasis(5), dt=T[1])
    with pytest.raises(ValueError, match="exactly one of `times`"):
        OrientationProMP.fit(demos, promp.GaussianBasis(5))
    with pytest.raises(ValueError, match=r"`times\[0\]` must have 50"):
        OrientationProMP.fit(demos, promp.GaussianBasis(5), times=[T[:10]] * 3)
    with pytest.raises(ValueError, match="`orientation` contains a zero quaternion"):
        model.condition(0.5, orientation=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"`orientation` must have shape \(4,\) or \(2, 4\)"):
        model.condition([0.2, 0.5], orientation=[1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="`orientation_std` must be >= 0"):
        model.condition(0.5, orientation=[1.0, 0.0, 0.0, 0.0], orientation_std=-1.0)
    with pytest.raises(ValueError, match="`t` must lie within"):
        model.condition(2.0, orientation=[1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="3-DoF"):
        OrientationProMP(
            [1.0, 0, 0, 0], np.zeros(5), ProMP.fit(demos, promp.GaussianBasis(5), dt=T[1])
        )
    with pytest.raises(TypeError, match="`tangent` must be a ProMP"):
        OrientationProMP([1.0, 0, 0, 0], np.zeros(15), "tangent")


def test_non_unit_quaternions_are_normalised_with_a_warning():
    demos = _demos(4, seed=11)
    with warnings.catch_warnings():
        warnings.simplefilter("error", promp.PlausibilityWarning)
        ref = OrientationProMP.fit(demos, promp.GaussianBasis(5), dt=T[1], method="two_stage")
        # a deviation of 1e-9 is round-off, not worth a warning
        OrientationProMP.fit([d * (1 + 1e-9) for d in demos], promp.GaussianBasis(5), dt=T[1])
    with pytest.warns(promp.PlausibilityWarning, match=r"`quaternions\[0\]` is not of unit norm"):
        scaled = OrientationProMP.fit(
            [d * 3.0 for d in demos], promp.GaussianBasis(5), dt=T[1], method="two_stage"
        )
    assert np.max(rotation_angle(scaled.trajectory(T).mean, ref.trajectory(T).mean)) < 1e-10
    model = ref
    g = _true_mean(np.array([0.5]))[0]
    with pytest.warns(promp.PlausibilityWarning, match="`orientation` is not of unit norm"):
        a = model.condition(0.5, orientation=2 * g)
    assert rotation_angle(a.trajectory([0.5]).mean[0], g) < 1e-8


def test_far_via_orientation_warns(model):
    g = quaternion_multiply(quaternion_exp([0.0, 2.0, 0.0]), _true_mean(np.array([0.5]))[0])
    with pytest.warns(promp.PlausibilityWarning, match="std from the distribution"):
        model.condition(0.5, orientation=g, orientation_std=0.01)
