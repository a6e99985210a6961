"""Tests for promp.primitive: moments against dense Psi Sigma Psi^T, conditioning against the dense
joint Gaussian, products against the information form, sampling statistics, retiming."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.stats import multivariate_normal

import promp
from promp import GaussianBasis, LinearPhase, ProMP, SpeedProfilePhase, ViaPoint, VonMisesBasis

FAST = settings(max_examples=30, deadline=None)
T_ = 1.5
SPEED_PHASE = SpeedProfilePhase([0.0, 0.4, 0.9, 1.5], [0.5, 2.0, 1.0, 1.5])


def _model(seed=0, *, n_dofs=3, n_basis=6, phase=None, basis=None, noise=True, names=None):
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis, margin=0.1) if basis is None else basis
    nw = n_dofs * basis.n_basis
    a = rng.standard_normal((nw, nw))
    cov = a @ a.T / nw + 0.05 * np.eye(nw)  # full rank, with cross-DoF blocks
    kwargs = {"duration": T_} if phase is None else {"phase": phase}
    return ProMP(
        basis=basis,
        weight_mean=rng.standard_normal(nw),
        weight_cov=cov,
        observation_noise=rng.uniform(0.02, 0.1, n_dofs) if noise else None,
        dof_names=names,
        **kwargs,
    )


def _time_features(p, t):
    """Basis values and time derivatives at t (chain rule written out here)."""
    z, dz, ddz = p.phase.z(t), p.phase.dz(t), p.phase.ddz(t)
    b0, b1, b2 = (p.basis(z, derivative=d) for d in (0, 1, 2))
    return b0, b1 * dz[:, None], b2 * (dz**2)[:, None] + b1 * ddz[:, None]


def _dense_phi(p, t):
    """Dense state observation matrices Phi_t (n, 2D, D*K) and dPhi_t/dt, by np.kron."""
    p0, p1, p2 = _time_features(p, t)
    eye = np.eye(p.n_dofs)
    phi = np.stack([np.vstack([np.kron(eye, p0[i]), np.kron(eye, p1[i])]) for i in range(len(t))])
    dphi = np.stack([np.vstack([np.kron(eye, p1[i]), np.kron(eye, p2[i])]) for i in range(len(t))])
    return phi, dphi


PHASES = [None, SPEED_PHASE]
PHASE_IDS = ["linear", "speed_profile"]


# ---------------------------------------------------------------------------------- moments
@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_trajectory_moments_match_dense(phase):
    p = _model(1, phase=phase)
    t = np.linspace(0.0, T_, 9)
    tr = p.trajectory(t)
    phi, dphi = _dense_phi(p, t)
    s = p.weight_cov
    d = p.n_dofs
    assert tr.mean.shape == (9, 2 * d) and tr.cov.shape == (9, 2 * d, 2 * d)
    assert_allclose(tr.mean, phi @ p.weight_mean, rtol=1e-12, atol=1e-12)
    assert_allclose(tr.cov, phi @ s @ phi.transpose(0, 2, 1), rtol=1e-11, atol=1e-12)
    assert_allclose(tr.cross_cov, phi[:-1] @ s @ phi[1:].transpose(0, 2, 1), rtol=1e-11, atol=1e-12)
    assert_allclose(tr.mean_dot, dphi @ p.weight_mean, rtol=1e-11, atol=1e-11)
    cd = dphi @ s @ phi.transpose(0, 2, 1)
    assert_allclose(tr.cov_dot, cd + cd.transpose(0, 2, 1), rtol=1e-10, atol=1e-10)
    assert_allclose(tr.rate_cov, cd, rtol=1e-10, atol=1e-10)  # Cov(dy/dt, y)
    assert_allclose(tr.position_mean, tr.mean[:, :d], rtol=0, atol=0)
    assert_allclose(
        tr.velocity_std, np.sqrt(np.diagonal(tr.cov, axis1=1, axis2=2)[:, d:]), rtol=1e-14
    )
    assert_allclose(tr.position_cov, tr.cov[:, :d, :d], rtol=0, atol=0)
    assert_allclose(p.mean_positions(t), tr.position_mean, rtol=1e-12, atol=1e-13)
    # observation noise carried on positions as variances
    assert_allclose(tr.observation_noise[:d], p.observation_noise**2, rtol=1e-14)


@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_position_cov_matches_dense(phase):
    p = _model(2, phase=phase)
    t = np.linspace(0.0, T_, 7)
    phi, _ = _dense_phi(p, t)
    psi = phi[:, : p.n_dofs, :].reshape(-1, p.n_weights)  # time-major rows t*D + d
    assert_allclose(p.position_cov(t), psi @ p.weight_cov @ psi.T, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_cov_dot_and_mean_dot_match_finite_differences(phase):
    p = _model(3, phase=phase)
    t = np.linspace(0.05, T_ - 0.05, 11)
    h = 1e-6
    tr, tp, tm = p.trajectory(t), p.trajectory(t + h), p.trajectory(t - h)
    fd_mean = (tp.mean - tm.mean) / (2 * h)
    fd_cov = (tp.cov - tm.cov) / (2 * h)
    assert_allclose(tr.mean_dot, fd_mean, rtol=0, atol=1e-6 * np.abs(fd_mean).max())
    assert_allclose(tr.cov_dot, fd_cov, rtol=0, atol=1e-6 * np.abs(fd_cov).max())


@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_velocity_is_time_derivative_of_position(phase):
    p = _model(4, phase=phase)
    t = np.linspace(0.05, T_ - 0.05, 13)
    tr = p.trajectory(t)
    h = 1e-6
    fd = (p.mean_positions(t + h) - p.mean_positions(t - h)) / (2 * h)
    assert_allclose(tr.velocity_mean, fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    # samples drawn with one seed share their weights, so their time differences are the
    # velocities of those very trajectories: check their moments against the analytic ones
    ns = 4000
    sp, sm = p.sample(t + h, ns, rng=11), p.sample(t - h, ns, rng=11)
    vel = (sp - sm) / (2 * h)
    sd = tr.velocity_std
    assert np.all(np.abs(vel.mean(axis=0) - tr.velocity_mean) < 5 * sd / np.sqrt(ns))
    assert_allclose(vel.std(axis=0), sd, rtol=5 / np.sqrt(2 * ns))
    # velocity (co)variances from second differences of the cross-time position covariance
    hh = 1e-4
    for ti in (0.3, 1.1):
        c = p.position_cov([ti - hh, ti, ti + hh]).reshape(3, p.n_dofs, 3, p.n_dofs)
        vv = (c[2, :, 2] - c[2, :, 0] - c[0, :, 2] + c[0, :, 0]) / (4 * hh * hh)
        qv = (c[1, :, 2] - c[1, :, 0]) / (2 * hh)
        cov = p.trajectory([ti]).cov[0]
        d = p.n_dofs
        assert_allclose(cov[d:, d:], vv, rtol=0, atol=1e-5 * np.abs(vv).max())
        assert_allclose(cov[:d, d:], qv, rtol=0, atol=1e-6 * np.abs(qv).max())


def test_sample_moments_converge():
    p = _model(5, n_dofs=2, n_basis=5)
    t = np.linspace(0.0, T_, 6)
    ns = 10_000
    x = p.sample(t, ns, rng=0)
    assert x.shape == (ns, 6, 2)
    mean = p.mean_positions(t)
    cov = p.position_cov(t)
    sd = np.sqrt(np.diag(cov))
    assert np.all(np.abs(x.mean(axis=0) - mean).reshape(-1) < 5 * sd / np.sqrt(ns))
    emp = np.cov(x.reshape(ns, -1), rowvar=False)
    se = np.sqrt((np.outer(sd**2, sd**2) + cov**2) / ns)
    assert np.all(np.abs(emp - cov) < 5 * se)
    # observation noise on top
    xn = p.sample(t, ns, rng=1, with_noise=True)
    var = np.diag(cov).reshape(6, 2) + p.observation_noise**2
    assert_allclose(xn.var(axis=0), var, rtol=5 * np.sqrt(2 / ns))


def test_sample_seeded_determinism():
    p = _model(6)
    t = np.linspace(0, T_, 5)
    a = p.sample(t, 4, rng=42)
    assert np.array_equal(a, p.sample(t, 4, rng=42))
    assert np.array_equal(p.sample(t, 4, rng=np.random.default_rng(42)), a)
    assert not np.allclose(p.sample(t, 4, rng=43), a)
    g = np.random.default_rng(0)
    first, second = p.sample(t, 4, rng=g), p.sample(t, 4, rng=g)
    assert not np.allclose(first, second)  # a Generator advances


def test_log_likelihood_matches_scipy_on_dense_covariance():
    p = _model(7)
    t = np.linspace(0.0, T_, 20)
    y = p.sample(t, 1, rng=3, with_noise=True)[0]
    cov = p.position_cov(t) + np.diag(np.tile(p.observation_noise**2, t.size))
    ref = multivariate_normal(p.mean_positions(t).reshape(-1), cov).logpdf(y.reshape(-1))
    assert_allclose(p.log_likelihood(y, t), ref, rtol=1e-10)
    # a rank-deficient weight covariance works too (the Woodbury core stays positive definite)
    q = ProMP(
        basis=p.basis,
        weight_mean=p.weight_mean,
        weight_cov=np.zeros_like(p.weight_cov),
        duration=T_,
        observation_noise=p.observation_noise,
    )
    ref0 = multivariate_normal(
        q.mean_positions(t).reshape(-1), np.diag(np.tile(q.observation_noise**2, t.size))
    ).logpdf(y.reshape(-1))
    assert_allclose(q.log_likelihood(y, t), ref0, rtol=1e-10)


def test_log_likelihood_requires_noise_and_unbatched():
    p = _model(8, noise=False)
    t = np.linspace(0, T_, 4)
    with pytest.raises(ValueError, match="needs a positive `observation_noise`"):
        p.log_likelihood(np.zeros((4, 3)), t)
    q = _model(8).condition(0.5, position=np.zeros((2, 3)), position_std=0.1)
    with pytest.raises(ValueError, match="needs an unbatched primitive"):
        q.log_likelihood(np.zeros((4, 3)), t)


# ---------------------------------------------------------------------------------- conditioning
def _dense_condition(p, rows, y, var):
    s = p.weight_cov
    h = np.asarray(rows)
    joint_xy = s @ h.T
    syy = h @ s @ h.T + np.diag(var)
    gain = np.linalg.solve(syy, joint_xy.T).T
    return p.weight_mean + (y - h @ p.weight_mean) @ gain.T, s - gain @ joint_xy.T


@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_condition_position_and_velocity_matches_dense(phase):
    p = _model(9, phase=phase)
    t0 = 0.6
    pos, vel = np.array([0.3, -0.2, 1.0]), np.array([0.5, 0.0, -1.0])
    pstd, vstd = np.array([0.01, 0.02, 0.05]), 0.1
    q = p.condition(t0, position=pos, velocity=vel, position_std=pstd, velocity_std=vstd)
    phi, _ = _dense_phi(p, np.array([t0]))
    ref_mean, ref_cov = _dense_condition(
        p, phi[0], np.r_[pos, vel], np.r_[pstd**2, np.full(3, vstd**2)]
    )
    assert_allclose(q.weight_mean, ref_mean, rtol=1e-9, atol=1e-10)
    assert_allclose(q.weight_cov, ref_cov, rtol=1e-9, atol=1e-10)
    assert len(q.via_points) == 1 and q.via_points[0].t == t0
    assert p.via_points == ()  # the original is untouched


def test_condition_subset_of_dofs_by_index_and_name():
    p = _model(10, names=("x", "y", "z"))
    t0 = 0.9
    phi, _ = _dense_phi(p, np.array([t0]))
    rows = phi[0][[2, 0]]  # positions of z then x
    ref_mean, ref_cov = _dense_condition(p, rows, np.array([1.0, -1.0]), np.array([1e-4, 4e-4]))
    by_index = p.condition(t0, position=[1.0, -1.0], position_std=[0.01, 0.02], dofs=[2, 0])
    by_name = p.condition(t0, position=[1.0, -1.0], position_std=[0.01, 0.02], dofs=["z", "x"])
    by_neg = p.condition(t0, position=[1.0, -1.0], position_std=[0.01, 0.02], dofs=[-1, 0])
    for q in (by_index, by_name, by_neg):
        assert_allclose(q.weight_mean, ref_mean, rtol=1e-9, atol=1e-10)
        assert_allclose(q.weight_cov, ref_cov, rtol=1e-9, atol=1e-10)
    # a single DoF given as a scalar
    one = p.condition(t0, velocity=0.5, velocity_std=0.1, dofs="y")
    ref1 = _dense_condition(p, phi[0][[4]], np.array([0.5]), np.array([0.01]))
    assert_allclose(one.weight_mean, ref1[0], rtol=1e-9, atol=1e-10)


def test_condition_on_several_equals_sequential():
    p = _model(11)
    vps = [
        ViaPoint(0.2, position=[0.1, 0.2, 0.3], position_std=0.05),
        ViaPoint(0.8, velocity=[1.0, 0.0, -1.0], velocity_std=0.2, dofs=[0, 1, 2]),
        ViaPoint(1.4, position=[0.5], position_std=0.0, dofs=[1]),
    ]
    joint = p.condition_on(vps)
    seq = p
    for v in vps:
        seq = seq.condition_on([v])
    assert_allclose(joint.weight_mean, seq.weight_mean, rtol=1e-8, atol=1e-9)
    assert_allclose(joint.weight_cov, seq.weight_cov, rtol=1e-7, atol=1e-9)
    assert joint.via_points == tuple(vps)
    assert len(seq.via_points) == 3
    # a bare ViaPoint is accepted too
    single = p.condition_on(vps[0])
    assert np.array_equal(single.weight_mean, p.condition_on([vps[0]]).weight_mean)


def test_condition_batched_equals_loop():
    p = _model(12)
    rng = np.random.default_rng(0)
    targets = rng.standard_normal((5, 3))
    vel = rng.standard_normal(3)  # shared, broadcast across the batch
    q = p.condition(0.7, position=targets, velocity=vel, position_std=0.02, velocity_std=0.3)
    assert q.batch_shape == (5,)
    assert q.weight_mean.shape == (5, p.n_weights)
    for i in range(5):
        single = p.condition(
            0.7, position=targets[i], velocity=vel, position_std=0.02, velocity_std=0.3
        )
        assert_allclose(q.weight_mean[i], single.weight_mean, rtol=1e-10, atol=1e-12)
        assert_allclose(q.weight_cov, single.weight_cov, rtol=1e-10, atol=1e-12)
        assert_allclose(q.unbatched(i).weight_mean, single.weight_mean, rtol=1e-10, atol=1e-12)
    t = np.linspace(0, T_, 4)
    tr = q.trajectory(t)
    assert tr.mean.shape == (5, 4, 6) and tr.cov.shape == (4, 6, 6)
    assert tr.mean_dot.shape == (5, 4, 6)
    assert q.sample(t, 3, rng=0).shape == (5, 3, 4, 3)
    assert q.mean_positions(t).shape == (5, 4, 3)
    with pytest.raises(ValueError, match="not batched"):
        p.unbatched(0)


def test_exact_conditioning_twice_where_variance_is_zero():
    p = _model(13)
    q = p.condition(0.5, position=[0.2, 0.4, -0.1])
    assert_allclose(q.trajectory([0.5]).position_std, 0.0, atol=1e-6)
    # the same exact value again: the innovation covariance is ~0 but consistent
    r = q.condition(0.5, position=[0.2, 0.4, -0.1])
    assert np.all(np.isfinite(r.weight_mean)) and np.all(np.isfinite(r.weight_cov))
    assert_allclose(r.weight_mean, q.weight_mean, rtol=0, atol=1e-8)
    assert_allclose(r.weight_cov, q.weight_cov, rtol=0, atol=1e-8)
    ev = np.linalg.eigvalsh(r.weight_cov)
    assert ev[0] >= -1e-12 * ev[-1]
    with pytest.raises(promp.ConditioningError, match="`via_points`: exact observations"):
        q.condition(0.5, position=[0.3, 0.4, -0.1])
    with pytest.raises(promp.ConditioningError, match="inconsistent"):
        p.condition_on(
            [ViaPoint(0.5, position=[0.0], dofs=[0]), ViaPoint(0.5, position=[1.0], dofs=[0])]
        )


@FAST
@given(
    t0=st.floats(0.0, T_),
    target=st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    std=st.one_of(st.just(0.0), st.floats(1e-3, 1.0)),
    seed=st.integers(0, 5),
    use_velocity=st.booleans(),
)
def test_conditioning_never_increases_variance(t0, target, std, seed, use_velocity):
    p = _model(seed)
    kw = (
        {"velocity": target, "velocity_std": std}
        if use_velocity
        else {"position": target, "position_std": std}
    )
    q = p.condition(t0, **kw)
    drop = np.linalg.eigvalsh(p.weight_cov - q.weight_cov)
    assert drop[0] >= -1e-9 * max(drop[-1], 1.0)
    t = np.linspace(0, T_, 15)
    prior, post = p.trajectory(t), q.trajectory(t)
    assert np.all(
        np.diagonal(post.cov, axis1=1, axis2=2) <= np.diagonal(prior.cov, axis1=1, axis2=2) + 1e-9
    )
    ev = np.linalg.eigvalsh(q.weight_cov)
    assert ev[0] >= -1e-12 * ev[-1]


@FAST
@given(
    t0=st.floats(0.0, T_),
    pos=st.lists(st.floats(-3, 3), min_size=2, max_size=2),
    vel=st.one_of(st.none(), st.lists(st.floats(-3, 3), min_size=2, max_size=2)),
    seed=st.integers(0, 5),
)
def test_zero_noise_conditioning_passes_through(t0, pos, vel, seed):
    p = _model(seed, n_dofs=2)
    q = p.condition(t0, position=pos, velocity=vel)
    tr = q.trajectory([t0])
    assert_allclose(tr.position_mean[0], pos, rtol=0, atol=1e-6)
    assert_allclose(tr.position_std[0], 0.0, atol=1e-5)
    if vel is not None:
        assert_allclose(tr.velocity_mean[0], vel, rtol=0, atol=1e-5)


# ---------------------------------------------------------------------------------- products
def _hand_product(ps, alpha):
    lam = sum(a * np.linalg.inv(p.weight_cov) for p, a in zip(ps, alpha, strict=True))
    eta = sum(
        a * np.linalg.solve(p.weight_cov, p.weight_mean) for p, a in zip(ps, alpha, strict=True)
    )
    cov = np.linalg.inv(lam)
    return cov @ eta, cov


def test_product_against_information_form_by_hand():
    ps = [_model(s, n_dofs=2) for s in (20, 21, 22)]
    for alpha in (np.ones(3), np.array([0.2, 1.5, 0.7])):
        q = promp.product(ps, None if np.all(alpha == 1) else alpha)
        ref_mean, ref_cov = _hand_product(ps, alpha)
        assert_allclose(q.weight_mean, ref_mean, rtol=1e-9, atol=1e-11)
        assert_allclose(q.weight_cov, ref_cov, rtol=1e-9, atol=1e-11)
        prec = sum(a / p.observation_noise**2 for p, a in zip(ps, alpha, strict=True))
        assert_allclose(q.observation_noise, 1 / np.sqrt(prec), rtol=1e-12)
    assert q.duration == T_ and q.fit_info is None


def test_product_zero_activation_drops_a_primitive():
    ps = [_model(23, n_dofs=2), _model(24, n_dofs=2)]
    q = promp.product(ps, [1.0, 0.0])
    assert_allclose(q.weight_mean, ps[0].weight_mean, rtol=1e-9, atol=1e-10)
    assert_allclose(q.weight_cov, ps[0].weight_cov, rtol=1e-9, atol=1e-10)


@FAST
@given(
    seeds=st.lists(st.integers(0, 50), min_size=2, max_size=3),
    alpha=st.lists(st.floats(0.1, 3.0), min_size=3, max_size=3),
    order=st.permutations([0, 1, 2]),
)
def test_product_commutes(seeds, alpha, order):
    ps = [_model(s, n_dofs=2, n_basis=4) for s in seeds]
    a = np.array(alpha[: len(ps)])
    perm = [i for i in order if i < len(ps)]
    q1 = promp.product(ps, a)
    q2 = promp.product([ps[i] for i in perm], a[perm])
    assert_allclose(q1.weight_mean, q2.weight_mean, rtol=1e-9, atol=1e-10)
    assert_allclose(q1.weight_cov, q2.weight_cov, rtol=1e-9, atol=1e-10)


# ---------------------------------------------------------------------------------- retiming
@pytest.mark.parametrize("phase", PHASES, ids=PHASE_IDS)
def test_retimed_moments(phase):
    p = _model(30, phase=phase).condition(0.6, position=[0.0, 0.1, 0.2], position_std=0.05)
    r = p.retimed(2 * T_)
    assert r.duration == pytest.approx(2 * T_)
    assert type(r.phase) is type(p.phase)
    assert r.via_points[0].t == pytest.approx(1.2)
    t = np.linspace(0, T_, 11)
    a, b = p.trajectory(t), r.trajectory(2 * t)
    d = p.n_dofs
    assert_allclose(b.position_mean, a.position_mean, rtol=1e-11, atol=1e-12)
    assert_allclose(b.velocity_mean, a.velocity_mean / 2, rtol=1e-10, atol=1e-12)
    assert_allclose(b.cov[:, :d, :d], a.cov[:, :d, :d], rtol=1e-10, atol=1e-12)
    assert_allclose(b.cov[:, d:, d:], a.cov[:, d:, d:] / 4, rtol=1e-10, atol=1e-12)
    assert_allclose(b.cov[:, :d, d:], a.cov[:, :d, d:] / 2, rtol=1e-10, atol=1e-12)
    assert np.array_equal(r.weight_mean, p.weight_mean)


def test_with_phase_keeps_the_path_and_changes_the_timing():
    p = _model(31)
    q = p.with_phase(SPEED_PHASE)
    t = np.linspace(0, T_, 9)
    z = SPEED_PHASE.z(t)
    # same positions at the same phase value
    assert_allclose(q.mean_positions(t), p.mean_positions(z * T_), rtol=1e-11, atol=1e-12)
    with pytest.raises(TypeError, match="`phase` must be a LinearPhase or SpeedProfilePhase"):
        p.with_phase(2.0)


def test_periodic_primitive_evaluates_outside_one_period():
    p = _model(32, basis=VonMisesBasis(7), n_dofs=2)
    t = np.linspace(0, T_, 8)
    a, b = p.trajectory(t), p.trajectory(t + 2 * T_)
    assert_allclose(b.mean, a.mean, rtol=1e-9, atol=1e-10)
    assert_allclose(b.cov, a.cov, rtol=1e-9, atol=1e-10)


# ---------------------------------------------------------------------------------- value
def test_arrays_read_only_and_copied():
    rng = np.random.default_rng(0)
    m, c = rng.standard_normal(4), np.eye(4)
    p = ProMP(basis=GaussianBasis(4), weight_mean=m, weight_cov=c, duration=1.0)
    m[0] = 100.0
    c[0, 0] = 100.0
    assert p.weight_mean[0] != 100.0 and p.weight_cov[0, 0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        p.weight_mean[0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        p.trajectory([0.5]).mean[0, 0] = 1.0
    assert p.n_dofs == 1 and p.n_weights == 4 and p.n_basis == 4 and p.batch_shape == ()
    assert isinstance(p.phase, LinearPhase) and p.phase.duration == 1.0


def test_features_time_derivatives():
    p = _model(33, phase=SPEED_PHASE)
    t = np.linspace(0.1, 1.4, 6)
    p0, p1, p2 = p.features(t)
    h = 1e-6
    fp, fm = p.features(t + h), p.features(t - h)
    assert_allclose(p1, (fp[0] - fm[0]) / (2 * h), rtol=0, atol=1e-7 * np.abs(p1).max())
    assert_allclose(p2, (fp[1] - fm[1]) / (2 * h), rtol=0, atol=1e-6 * np.abs(p2).max())
