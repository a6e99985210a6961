"""Tests for promp.conditioning: linear-Gaussian observations, via-point plausibility, products.

Every posterior is checked against the dense joint Gaussian of weights and observations, built
explicitly with loops over times and DoFs (no shared code with the library's row builder).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp import ConditioningError, GaussianBasis, PlausibilityWarning, ProMP, ViaPoint


def _random_primitive(rng: np.random.Generator, d: int = 2, k: int = 6) -> ProMP:
    nw = d * k
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=GaussianBasis(k),
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 0.1 * np.eye(nw),
        duration=2.0,
    )


def _phi(p: ProMP, t: float) -> np.ndarray:
    """Dense (2D, D*K) map from weights to the state [q, qd] at time t, by loops."""
    psi, dpsi, _ = p.features([t])
    d, k = p.n_dofs, p.n_basis
    phi = np.zeros((2 * d, d * k))
    for j in range(d):
        for b in range(k):
            phi[j, j * k + b] = psi[0, b]
            phi[d + j, j * k + b] = dpsi[0, b]
    return phi


def _dense_posterior(p: ProMP, ts, mats, values, covs):
    """Joint Gaussian of (w, o) by hand, then the textbook conditional."""
    h = np.concatenate([a @ _phi(p, t) for t, a in zip(ts, mats, strict=True)])
    r = np.zeros((h.shape[0], h.shape[0]))
    i = 0
    for c in covs:
        r[i : i + c.shape[0], i : i + c.shape[0]] = c
        i += c.shape[0]
    y = np.concatenate(values)
    mu, sig = p.weight_mean, p.weight_cov
    s = h @ sig @ h.T + r
    gain = np.linalg.solve(s, h @ sig).T
    return mu + gain @ (y - h @ mu), sig - gain @ h @ sig


def test_condition_linear_matches_dense_joint_gaussian_several_times():
    rng = np.random.default_rng(0)
    p = _random_primitive(rng)
    ts = np.array([0.3, 1.1, 1.8])
    mats = rng.standard_normal((3, 2, 4))
    vals = rng.standard_normal((3, 2))
    covs = []
    for _ in range(3):
        b = rng.standard_normal((2, 2))
        covs.append(0.01 * b @ b.T + 1e-3 * np.eye(2))
    q = p.condition_linear(ts, mats, vals, np.stack(covs))
    m_ref, c_ref = _dense_posterior(p, ts, mats, vals, covs)
    assert_allclose(q.weight_mean, m_ref, rtol=1e-9, atol=1e-10)
    assert_allclose(q.weight_cov, c_ref, rtol=1e-9, atol=1e-10)


def test_condition_linear_shared_matrix_value_and_cov_broadcast_over_times():
    rng = np.random.default_rng(1)
    p = _random_primitive(rng)
    ts = np.array([0.5, 1.5])
    a = rng.standard_normal((3, 4))
    v = rng.standard_normal(3)
    c = 0.02 * np.eye(3)
    q = p.condition_linear(ts, a, v, c)
    m_ref, c_ref = _dense_posterior(p, ts, [a, a], [v, v], [c, c])
    assert_allclose(q.weight_mean, m_ref, rtol=1e-9, atol=1e-10)
    assert_allclose(q.weight_cov, c_ref, rtol=1e-9, atol=1e-10)


def test_condition_linear_exact_hits_the_value():
    rng = np.random.default_rng(2)
    p = _random_primitive(rng)
    a = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])  # q0 - q1, qd0 + qd1
    q = p.condition_linear(0.7, a, [0.3, -0.2], np.zeros((2, 2)))
    d = q.trajectory([0.7])
    assert_allclose(a @ d.mean[0], [0.3, -0.2], atol=1e-9)
    assert_allclose(a @ d.cov[0] @ a.T, np.zeros((2, 2)), atol=1e-9)
    m_ref, c_ref = _dense_posterior(p, [0.7], [a], [np.array([0.3, -0.2])], [np.zeros((2, 2))])
    assert_allclose(q.weight_mean, m_ref, rtol=1e-8, atol=1e-9)
    assert_allclose(q.weight_cov, c_ref, rtol=1e-7, atol=1e-9)


def test_condition_linear_with_unit_rows_equals_via_points():
    rng = np.random.default_rng(3)
    p = _random_primitive(rng)
    a = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])  # q1 and qd0
    q1 = p.condition_linear(0.4, a, [0.5, -1.0], np.diag([0.01**2, 0.02**2]))
    q2 = p.condition_on(
        [
            ViaPoint(0.4, position=[0.5], position_std=0.01, dofs=[1]),
            ViaPoint(0.4, velocity=[-1.0], velocity_std=0.02, dofs=[0]),
        ]
    )
    assert_allclose(q1.weight_mean, q2.weight_mean, rtol=1e-12, atol=1e-12)
    assert_allclose(q1.weight_cov, q2.weight_cov, rtol=1e-12, atol=1e-12)
    assert q1.via_points == () and len(q2.via_points) == 2


def test_condition_linear_on_batched_primitive_and_contradiction():
    rng = np.random.default_rng(4)
    p = _random_primitive(rng)
    many = p.condition(1.0, position=np.array([[0.0, 0.0], [1.0, 1.0]]), position_std=0.1)
    a = np.array([[1.0, 0.0, 0.0, 0.0]])
    q = many.condition_linear(0.2, a, [0.1], 0.01 * np.eye(1))
    assert q.weight_mean.shape == (2, p.n_weights)
    for i in range(2):
        one = many.unbatched(i).condition_linear(0.2, a, [0.1], 0.01 * np.eye(1))
        assert_allclose(q.weight_mean[i], one.weight_mean, rtol=1e-12, atol=1e-12)
    with pytest.raises(ConditioningError, match="`condition_linear`: exact observations"):
        p.condition_linear([0.5, 0.5], a, [[0.0], [1.0]], np.zeros((1, 1)))


@pytest.mark.parametrize(
    ("cov", "match"),
    [
        (np.diag([0.01, -0.5]), "positive semi-definite, got smallest eigenvalue -0.5 at time 0"),
        (np.diag([0.01, 1e301]), r"`cov` must be <= 1e300"),
        ([[1.0, 2.0], [2.0, 1.0]], "positive semi-definite, got smallest eigenvalue -1 at time 0"),
        ([[1.0, 0.5], [0.0, 1.0]], r"`cov` must be symmetric, got max \|C - C\^T\| = 0.5"),
    ],
)
def test_condition_linear_cov_checks_diagonal_and_full(cov, match):
    p = _random_primitive(np.random.default_rng(5))
    a = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=match):
        p.condition_linear(0.3, a, [0.1, 0.2], cov)


@pytest.mark.parametrize(
    ("args", "exc", "match"),
    [
        ((3.0, np.eye(1, 4), [0.0], np.eye(1)), ValueError, r"`t` must lie within \[0, dur"),
        ((0.5, np.eye(1, 3), [0.0], np.eye(1)), ValueError, "`matrix` must have 4 columns"),
        ((0.5, np.ones(4), [0.0], np.eye(1)), ValueError, "`matrix` must be 2 or 3-dim"),
        ((0.5, np.zeros((0, 4)), [], np.eye(0)), ValueError, "`matrix` must not be empty"),
        (([0.1, 0.2], np.ones((3, 1, 4)), [0.0], np.eye(1)), ValueError, "must have n_times = 2"),
        ((0.5, np.eye(1, 4), [0.0, 1.0], np.eye(1)), ValueError, r"`value` must have shape \(1,"),
        (([0.1, 0.2], np.eye(1, 4), np.zeros((3, 1)), np.eye(1)), ValueError, "`value` must have"),
        ((0.5, np.eye(1, 4), [np.nan], np.eye(1)), ValueError, "`value` must be finite"),
        ((0.5, [[np.inf, 0, 0, 0]], [0.0], np.eye(1)), ValueError, "`matrix` must be finite"),
        ((0.5, np.eye(1, 4), [0.0], np.eye(2)), ValueError, r"`cov` must have shape \(1, 1\)"),
        ((0.5, np.eye(2, 4), [0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]]), ValueError, "symmetric"),
        ((0.5, np.eye(1, 4), [0.0], -np.eye(1)), ValueError, "positive semi-definite"),
        ((0.5, np.eye(1, 4), [0.0], 1e301 * np.eye(1)), ValueError, r"`cov` must be <= 1e300"),
        ((0.5, np.eye(1, 4), [0.0], np.ones(1)), ValueError, "`cov` must be 2 or 3-dim"),
        ((0.5, "a", [0.0], np.eye(1)), TypeError, "`matrix` must be an array"),
        ((0.5, np.eye(1, 4), None, np.eye(1)), TypeError, "`value` must be an array"),
    ],
)
def test_condition_linear_bad_input(args, exc, match):
    p = _random_primitive(np.random.default_rng(5))
    with pytest.raises(exc, match=match):
        p.condition_linear(*args)


# ------------------------------------------------------------------ plausibility (issue 13)
def test_via_point_beyond_five_prior_std_warns_naming_time_dof_and_std():
    p = _random_primitive(np.random.default_rng(6))
    d = p.trajectory([0.8])
    mu, sd = d.position_mean[0, 1], d.position_std[0, 1]
    with pytest.warns(
        PlausibilityWarning, match=r"t=0\.8, DoF 1 position lies 5\.5 prior standard"
    ):
        p.condition(0.8, position=[mu + 5.5 * sd], dofs=[1])
    named = ProMP(
        basis=p.basis,
        weight_mean=p.weight_mean,
        weight_cov=p.weight_cov,
        duration=p.duration,
        dof_names=("hip", "knee"),
    )
    with pytest.warns(
        PlausibilityWarning, match=r"DoF 1 \('knee'\) position lies 8 prior standard"
    ):
        named.condition(0.8, position=[mu - 8.0 * sd], dofs=["knee"])


def test_via_point_within_five_prior_std_is_silent():
    p = _random_primitive(np.random.default_rng(6))
    d = p.trajectory([0.8])
    mu, sd = d.position_mean[0], d.position_std[0]
    vd, vs = d.velocity_mean[0], d.velocity_std[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p.condition(0.8, position=mu + 4.9 * sd)
        p.condition(0.8, velocity=vd - 4.9 * vs)
        # the via-point's own std counts: 6 prior std away, but loose enough to be plausible
        p.condition(0.8, position=mu + 6.0 * sd, position_std=3.0 * sd)


def test_velocity_and_linear_observations_warn_too():
    p = _random_primitive(np.random.default_rng(7))
    d = p.trajectory([1.0])
    with pytest.warns(PlausibilityWarning, match="DoF 0 velocity lies 7"):
        p.condition(1.0, velocity=[d.velocity_mean[0, 0] + 7 * d.velocity_std[0, 0]], dofs=[0])
    a = np.array([[1.0, 0.0, 0.0, 0.0]])
    with pytest.warns(PlausibilityWarning, match=r"row 0 of `matrix` at t=1 lies 6"):
        p.condition_linear(
            1.0, a, [d.position_mean[0, 0] + 6 * d.position_std[0, 0]], np.zeros((1, 1))
        )


# ------------------------------------------------------------------ products (issue 14, 6b)
def test_product_keeps_tight_via_points_of_an_ill_conditioned_factor():
    rng = np.random.default_rng(8)
    p = _random_primitive(rng, d=2, k=10)
    other = _random_primitive(rng, d=2, k=10)
    other = ProMP(
        basis=p.basis,
        weight_mean=other.weight_mean,
        weight_cov=other.weight_cov,
        duration=p.duration,
    )
    ts = np.linspace(0.2, 1.8, 6)
    targets = p.mean_positions(ts) + 0.5 * p.trajectory(ts).position_std
    tight = p.condition_on(
        [ViaPoint(t, position=y, position_std=1e-7) for t, y in zip(ts, targets, strict=True)]
    )
    scale = float(np.sqrt(np.max(np.diag(p.weight_cov))))
    for order in ([tight, other], [other, tight]):
        prod = promp.product(order)
        err = np.abs(prod.mean_positions(ts) - targets).max()
        assert err < 1e-9 * scale, err
        # and it is the Kalman form of the same product (observe w = mean_2 with noise Sigma_2)
        s = tight.weight_cov + other.weight_cov
        gain = np.linalg.solve(s, tight.weight_cov).T
        m_ref = tight.weight_mean + gain @ (other.weight_mean - tight.weight_mean)
        c_ref = tight.weight_cov - gain @ tight.weight_cov
        assert_allclose(prod.weight_mean, m_ref, rtol=1e-8, atol=1e-9 * scale)
        assert_allclose(prod.weight_cov, c_ref, rtol=1e-7, atol=1e-10 * scale**2)


# ------------------------------------------------------------------- the reused update
def _fresh(p: ProMP) -> ProMP:
    """The same primitive as a new value (no reused updates)."""
    return ProMP(
        basis=p.basis, weight_mean=p.weight_mean, weight_cov=p.weight_cov, duration=p.duration
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        {"position": [0.3, -0.2]},
        {"position": [0.3, -0.2], "position_std": 0.05},
        {"velocity": [1.0], "velocity_std": [0.1], "dofs": [1]},
        {"position": [[0.3, -0.2], [1.0, 2.0], [0.0, 0.0]]},  # many targets
    ],
)
def test_repeated_condition_reuses_the_update_with_the_same_numbers(kwargs):
    p = _random_primitive(np.random.default_rng(31))
    first = p.condition(0.7, **kwargs)
    shifted = {
        k: (np.asarray(v) + 0.25 if k in ("position", "velocity") else v) for k, v in kwargs.items()
    }
    again = p.condition(0.7, **shifted)  # the same times, DoFs and accuracy: reused
    assert again.weight_cov is first.weight_cov  # shared, read-only
    assert not again.weight_cov.flags.writeable
    for got, q in ((first, _fresh(p)), (again, _fresh(p))):
        want = q.condition(0.7, **(kwargs if got is first else shifted))
        np.testing.assert_array_equal(got.weight_mean, want.weight_mean)
        np.testing.assert_array_equal(got.weight_cov, want.weight_cov)
    ts, mats = [0.7], [np.eye(4)[[0, 1]]] if "position" in kwargs else [np.eye(4)[[3]]]
    if "position" in kwargs and np.ndim(kwargs["position"]) == 1:
        std = float(kwargs.get("position_std", 0.0))
        mu, sig = _dense_posterior(
            p, ts, mats, [np.asarray(shifted["position"])], [std**2 * np.eye(2)]
        )
        assert_allclose(again.weight_mean, mu, atol=1e-9)
        assert_allclose(again.weight_cov, sig, atol=1e-9)


def test_reused_update_keys_on_time_dofs_and_accuracy_and_stays_small():
    from promp import conditioning

    p = _random_primitive(np.random.default_rng(32))
    a = p.condition(0.7, position=[0.1, 0.2])
    assert p.condition(0.7, position=[0.1, 0.2], position_std=0.1).weight_cov is not a.weight_cov
    assert p.condition(0.6, position=[0.1, 0.2]).weight_cov is not a.weight_cov
    assert p.condition(0.7, position=[0.1], dofs=[0]).weight_cov is not a.weight_cov
    assert p.condition(0.7, velocity=[0.1, 0.2]).weight_cov is not a.weight_cov  # a fifth key
    cache = p.__dict__["_gain_cache"]
    assert len(cache) == conditioning.GAIN_CACHE_ENTRIES  # the first key was forgotten
    assert p.condition(0.7, position=[0.1, 0.2]).weight_cov is not a.weight_cov
    # a conditioned primitive has a covariance of its own, so none of its parent's updates
    assert "_gain_cache" not in a.__dict__
    np.testing.assert_array_equal(
        a.condition(0.2, position=[0.0, 0.0]).weight_cov,
        _fresh(a).condition(0.2, position=[0.0, 0.0]).weight_cov,
    )


def test_reused_update_still_refuses_contradictions_and_still_warns():
    p = _random_primitive(np.random.default_rng(33))
    q = p.condition(0.7, position=[0.5, 0.5])  # exact: q has zero variance there
    q.condition(0.7, position=[0.5, 0.5])  # consistent: its update is kept
    with pytest.raises(ConditioningError, match="inconsistent"):
        q.condition(0.7, position=[0.6, 0.5])  # the kept update, a contradicting target
    p.condition(1.0, position=[0.0, 0.0])
    sd = float(np.sqrt(p.trajectory([1.0]).position_std[0, 0] ** 2))
    with pytest.warns(PlausibilityWarning, match="DoF 0"):
        p.condition(1.0, position=[6 * sd + p.mean_positions([1.0])[0, 0], 0.0])
