"""Tests for promp.trajectory: TrajectoryDistribution and blend (seed eq. 13-15)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp import GaussianBasis, ProMP, TrajectoryDistribution

T_ = 2.0


def _model(seed, *, n_dofs=2, n_basis=6, basis=None):
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis, margin=0.1) if basis is None else basis
    nw = n_dofs * basis.n_basis
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=basis,
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 0.1 * np.eye(nw),
        duration=T_,
        observation_noise=rng.uniform(0.01, 0.1, n_dofs),
    )


def _activations(t):
    s = t / T_
    return np.stack([1.0 - 0.8 * s, 0.3 + np.sin(np.pi * s) ** 2, 0.2 + s * s], axis=1)


PS = [_model(0), _model(1), _model(2)]


def test_blend_matches_per_step_product_by_hand():
    t = np.linspace(0, T_, 9)
    a = _activations(t)
    out = promp.blend(PS, t, a, kinematics="per_step")
    trs = [p.trajectory(t) for p in PS]
    for s in range(len(t)):
        lam = sum(a[s, i] * np.linalg.inv(trs[i].cov[s]) for i in range(3))
        eta = sum(a[s, i] * np.linalg.solve(trs[i].cov[s], trs[i].mean[s]) for i in range(3))
        cov = np.linalg.inv(lam)
        assert_allclose(out.cov[s], cov, rtol=1e-8, atol=1e-12)
        assert_allclose(out.mean[s], cov @ eta, rtol=1e-8, atol=1e-10)
    assert out.mean.shape == (9, 4) and out.cov.shape == (9, 4, 4)
    assert_allclose(out.t, t, rtol=0, atol=0)
    # callable activations give the same moments
    out_c = promp.blend(PS, t, _activations, kinematics="per_step")
    assert_allclose(out_c.mean, out.mean, rtol=1e-12, atol=1e-12)
    assert_allclose(out_c.cov, out.cov, rtol=1e-12, atol=1e-14)
    # noise: the smallest of the components'
    assert_allclose(
        out.observation_noise, np.min([tr.observation_noise for tr in trs], axis=0), rtol=0, atol=0
    )


def test_consistent_kinematics_keeps_positions_and_differentiates_them():
    d = 2
    t = np.linspace(0.1, T_ - 0.1, 11)
    ref = promp.blend(PS, t, _activations, kinematics="per_step")
    out = promp.blend(PS, t, _activations)  # default: consistent
    # positions are eq. 14-15 unchanged; so is the velocity covariance
    assert_allclose(out.mean[:, :d], ref.mean[:, :d], rtol=0, atol=0)
    assert_allclose(out.cov[:, :d, :d], ref.cov[:, :d, :d], rtol=0, atol=0)
    assert_allclose(out.cov[:, d:, d:], ref.cov[:, d:, d:], rtol=0, atol=0)
    # the velocity mean is the time derivative of the blended position mean (finite
    # differences of the blend on shifted grids) ...
    h = 1e-6
    fd = (
        promp.blend(PS, t + h, _activations).position_mean
        - promp.blend(PS, t - h, _activations).position_mean
    ) / (2 * h)
    assert_allclose(out.velocity_mean, fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    # ... which the per-step velocity mean is not, while the activations change
    assert np.abs(ref.velocity_mean - fd).max() > 1e-2 * np.abs(fd).max()
    # the symmetric part of Cov(q, qd) is half the derivative of Cov(q, q)
    fd_qq = (
        promp.blend(PS, t + h, _activations).cov[:, :d, :d]
        - promp.blend(PS, t - h, _activations).cov[:, :d, :d]
    ) / (2 * h)
    qv = out.cov[:, :d, d:]
    assert_allclose(
        0.5 * (qv + np.swapaxes(qv, 1, 2)), 0.5 * fd_qq, rtol=0, atol=1e-6 * np.abs(fd_qq).max()
    )
    assert np.all(np.linalg.eigvalsh(out.cov)[:, 0] > 0)
    # the position rows of mean_dot are analytic and unchanged
    assert_allclose(out.mean_dot[:, :d], ref.mean_dot[:, :d], rtol=0, atol=0)


@pytest.mark.parametrize("kinematics", ["per_step", "consistent"])
def test_single_active_primitive_is_reproduced(kinematics):
    t = np.linspace(0, T_, 12)
    a = np.zeros((12, 3))
    a[:, 1] = 1.0
    out = promp.blend(PS, t, a, kinematics=kinematics)
    ref = PS[1].trajectory(t)
    assert_allclose(out.mean, ref.mean, rtol=1e-9, atol=1e-10)
    assert_allclose(out.cov, ref.cov, rtol=1e-8, atol=1e-10)
    assert_allclose(out.cross_cov, ref.cross_cov, rtol=1e-7, atol=1e-9)
    assert_allclose(out.mean_dot[:, :2], ref.mean_dot[:, :2], rtol=1e-8, atol=1e-8)
    if kinematics == "per_step":
        assert_allclose(out.mean_dot, ref.mean_dot, rtol=1e-8, atol=1e-8)
        assert_allclose(out.cov_dot, ref.cov_dot, rtol=1e-7, atol=1e-8)
    # a constant exponent alpha keeps the mean and divides the covariance by alpha
    out3 = promp.blend(PS, t, 3.0 * a, kinematics=kinematics)
    assert_allclose(out3.mean, ref.mean, rtol=1e-9, atol=1e-10)
    assert_allclose(out3.cov, ref.cov / 3, rtol=1e-8, atol=1e-10)
    assert_allclose(out3.cross_cov, ref.cross_cov / 3, rtol=1e-7, atol=1e-9)


def test_blend_of_trajectory_distributions_equals_blend_of_primitives():
    t = np.linspace(0, T_, 7)
    a = _activations(t)
    for kin in ("per_step", "consistent"):
        out = promp.blend([p.trajectory(t) for p in PS], t, a, kinematics=kin)
        ref = promp.blend(PS, t, a, kinematics=kin)
        for name in ("mean", "cov", "cross_cov", "mean_dot", "cov_dot"):
            assert_allclose(getattr(out, name), getattr(ref, name), rtol=0, atol=0)


def test_blend_derivatives_match_finite_differences_on_shifted_grids():
    t = np.linspace(0.1, T_ - 0.1, 10)
    h = 1e-6
    kw = {"kinematics": "per_step"}
    out = promp.blend(PS, t, _activations, **kw)
    op = promp.blend(PS, t + h, _activations, **kw)
    om = promp.blend(PS, t - h, _activations, **kw)
    fd_mean = (op.mean - om.mean) / (2 * h)
    fd_cov = (op.cov - om.cov) / (2 * h)
    assert_allclose(out.mean_dot, fd_mean, rtol=0, atol=1e-6 * np.abs(fd_mean).max())
    assert_allclose(out.cov_dot, fd_cov, rtol=0, atol=1e-6 * np.abs(fd_cov).max())


def test_consistent_blend_derivatives_approximate_finite_differences():
    # the consistent mode differentiates its replaced velocity moments numerically on the grid
    t = np.linspace(0.1, T_ - 0.1, 200)
    h = 1e-6
    out = promp.blend(PS, t, _activations)
    fd_mean = (
        promp.blend(PS, t + h, _activations).mean - promp.blend(PS, t - h, _activations).mean
    ) / (2 * h)
    fd_cov = (
        promp.blend(PS, t + h, _activations).cov - promp.blend(PS, t - h, _activations).cov
    ) / (2 * h)
    inner = slice(1, -1)  # np.gradient is first order at the ends
    assert_allclose(out.mean_dot[inner], fd_mean[inner], rtol=0, atol=2e-3 * np.abs(fd_mean).max())
    assert_allclose(out.cov_dot[inner], fd_cov[inner], rtol=0, atol=2e-3 * np.abs(fd_cov).max())


def test_blend_array_activation_derivative_uses_gradient():
    # activations linear in t: np.gradient is exact, so array and callable must agree
    t = np.linspace(0, T_, 15)

    def lin(tt):
        return np.stack([1.0 + tt, 3.0 - tt, 0.5 + 0.0 * tt], axis=1)

    a = promp.blend(PS, t, lin(t), kinematics="per_step")
    b = promp.blend(PS, t, lin, kinematics="per_step")
    assert_allclose(a.mean_dot, b.mean_dot, rtol=1e-6, atol=1e-7)
    assert_allclose(a.cov_dot, b.cov_dot, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("kinematics", ["per_step", "consistent"])
def test_consecutive_step_joint_is_psd(kinematics):
    t = np.linspace(0, T_, 30)
    out = promp.blend(PS, t, _activations, kinematics=kinematics)
    c = out.cross_cov
    assert c.shape == (29, 4, 4)
    joint = np.block([[out.cov[:-1], c], [np.swapaxes(c, 1, 2), out.cov[1:]]])
    ev = np.linalg.eigvalsh(joint)
    assert np.all(ev[:, 0] >= -1e-10 * ev[:, -1])


def test_single_step_blend():
    out = promp.blend(PS, [1.0], np.array([[1.0, 1.0, 0.0]]))
    assert out.cross_cov is None or out.cross_cov.shape == (0, 4, 4)
    assert out.mean.shape == (1, 4)


# ---------------------------------------------------------------------------------- errors
def test_blend_activation_errors():
    t = np.linspace(0, T_, 5)
    a = np.ones((5, 3))
    bad = a.copy()
    bad[2] = 0.0
    with pytest.raises(ValueError, match=r"`activations` must not all be zero at any step"):
        promp.blend(PS, t, bad)
    neg = a.copy()
    neg[1, 1] = -0.1
    with pytest.raises(ValueError, match=r"`activations` must be >= 0, got minimum"):
        promp.blend(PS, t, neg)
    with pytest.raises(ValueError, match=r"`activations` must have shape \(5, 3\), got \(5, 2\)"):
        promp.blend(PS, t, a[:, :2])
    with pytest.raises(ValueError, match=r"`activations` must have shape \(5, 3\), got \(4, 3\)"):
        promp.blend(PS, t, a[:4])
    with pytest.raises(ValueError, match=r"`activations\(t\)` must have shape"):
        promp.blend(PS, t, lambda tt: np.ones((len(tt), 2)))
    with pytest.raises(ValueError, match="`activations` must be finite"):
        promp.blend(PS, t, np.full((5, 3), np.nan))
    with pytest.raises(ValueError, match="`kinematics` must be 'consistent' or 'per_step'"):
        promp.blend(PS, t, a, kinematics="smooth")
    bare = [TrajectoryDistribution(t, p.trajectory(t).mean, p.trajectory(t).cov) for p in PS]
    with pytest.raises(ValueError, match='kinematics="consistent" needs the primitives'):
        promp.blend(bare, t, a)
    assert promp.blend(bare, t, a, kinematics="per_step").mean_dot is None


def test_blend_primitive_errors():
    t = np.linspace(0, T_, 5)
    a = np.ones((5, 2))
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has 3 DoFs, expected 2"):
        promp.blend([PS[0], _model(5, n_dofs=3)], t, a)
    with pytest.raises(ValueError, match="`primitives` must not be empty"):
        promp.blend([], t, np.ones((5, 0)))
    with pytest.raises(TypeError, match="`primitives` must be a sequence"):
        promp.blend(PS[0], t, a)
    with pytest.raises(TypeError, match=r"`primitives\[1\]` must be a ProMP or Traj"):
        promp.blend([PS[0], 3.0], t, a)
    with pytest.raises(ValueError, match=r"`primitives\[1\].t` must equal `t`"):
        promp.blend([PS[0], PS[1].trajectory(t * 0.5)], t, a)
    batched = PS[0].condition(1.0, position=np.zeros((2, 2)), position_std=0.1)
    with pytest.raises(ValueError, match=r"`primitives\[0\]` is batched"):
        promp.blend([batched, PS[1]], t, a)
    with pytest.raises(ValueError, match="`t` must lie within"):
        promp.blend(PS[:2], np.linspace(0, 2 * T_, 5), a)
    singular = ProMP(
        basis=PS[0].basis,
        weight_mean=PS[0].weight_mean,
        weight_cov=np.zeros_like(PS[0].weight_cov),
        duration=T_,
    )
    # a deterministic primitive is an exact constraint: the blend is that primitive
    out = promp.blend([PS[0], singular], t, a, kinematics="per_step")
    assert_allclose(out.mean, singular.trajectory(t).mean, rtol=0, atol=1e-9)
    assert np.abs(out.cov).max() < 1e-12


def test_trajectory_distribution_validation():
    t = np.linspace(0, 1, 4)
    mean, cov = np.zeros((4, 2)), np.broadcast_to(np.eye(2), (4, 2, 2))
    td = TrajectoryDistribution(t, mean, cov)
    assert td.n_steps == 4 and td.n_dofs == 1 and td.batch_shape == ()
    assert_allclose(td.dt, np.diff(t), rtol=0, atol=0)
    with pytest.raises(ValueError, match=r"`cov` must have shape \(4, 2D, 2D\)"):
        TrajectoryDistribution(t, mean, np.broadcast_to(np.eye(3), (4, 3, 3)))
    with pytest.raises(ValueError, match=r"`cov` must have shape"):
        TrajectoryDistribution(t, mean, cov[:3])
    with pytest.raises(ValueError, match=r"`mean` must have shape \(\.\.\., 4, 2\)"):
        TrajectoryDistribution(t, np.zeros((4, 4)), cov)
    with pytest.raises(ValueError, match=r"`cross_cov` must have shape \(3, 2, 2\)"):
        TrajectoryDistribution(t, mean, cov, cross_cov=cov)
    with pytest.raises(ValueError, match=r"`observation_noise` must have shape \(2,\)"):
        TrajectoryDistribution(t, mean, cov, observation_noise=np.ones(3))
    with pytest.raises(ValueError, match="`mean` must be finite"):
        TrajectoryDistribution(t, np.full((4, 2), np.nan), cov)
    with pytest.raises(ValueError, match="`t` must be 1-dimensional"):
        TrajectoryDistribution(np.zeros((4, 1)), mean, cov)


def test_trajectory_distribution_copies_and_freezes():
    t = np.linspace(0, 1, 3)
    mean, cov = np.zeros((3, 2)), np.stack([np.eye(2)] * 3)
    td = TrajectoryDistribution(t, mean, cov)
    mean[0, 0] = 5.0
    cov[0, 0, 0] = 5.0
    assert td.mean[0, 0] == 0.0 and td.cov[0, 0, 0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        td.cov[0, 0, 0] = 2.0
    # negative round-off variances clamp to a zero std instead of NaN
    c2 = np.stack([np.diag([-1e-18, 1.0])] * 3)
    assert np.all(TrajectoryDistribution(t, np.zeros((3, 2)), c2).position_std == 0.0)


# ------------------------------------------------------------------ singular covariances (issue 10)
def _exact_start(p, std=0.0):
    y0 = p.trajectory([0.0]).mean[0]
    d = p.n_dofs
    return p.condition(0.0, position=y0[:d] * 0 + 0.1, velocity=np.zeros(d), position_std=std)


def _lin(t):
    s = t / T_
    return np.stack([1.0 - s, s], axis=1)


@pytest.mark.parametrize("kinematics", ["per_step", "consistent"])
def test_blend_with_exact_starts_is_the_limit_of_soft_ones(kinematics):
    """Both primitives start exactly at the robot's state: the exact result in the limit."""
    t = np.linspace(0, T_, 41)
    ex = promp.blend([_exact_start(p) for p in PS[:2]], t, _lin, kinematics=kinematics)
    assert np.abs(ex.cov[0]).max() < 1e-12
    assert_allclose(ex.mean[0], [0.1, 0.1, 0.0, 0.0], atol=1e-12)
    errs = []
    for std in (1e-4, 1e-5, 1e-6):
        soft = [p.condition(0.0, position=[0.1, 0.1], position_std=std) for p in PS[:2]]
        soft = [q.condition(0.0, velocity=[0.0, 0.0], velocity_std=std) for q in soft]
        so = promp.blend(soft, t, _lin, kinematics=kinematics)
        errs.append([np.abs(so.mean - ex.mean).max(), np.abs(so.cov - ex.cov).max()])
    errs = np.array(errs)  # measured: mean 2e-3 / 4e-4 / 3e-5, cov 2e-4 / 3e-5 / 1e-6
    assert np.all(np.diff(errs, axis=0) < 0)  # converges as the std shrinks ...
    assert errs[-1, 0] < 1e-4 and errs[-1, 1] < 1e-5  # ... to the exact blend


def test_blend_derivatives_with_singular_covariances_match_finite_differences():
    t = np.linspace(0.2, 1.8, 9)
    h = 1e-5
    qs = [_exact_start(p) for p in PS[:2]]
    # a via-point with zero variance inside the window, too
    qs[1] = qs[1].condition(1.05, position=[0.5, -0.5])
    kw = {"kinematics": "per_step"}
    out = promp.blend(qs, t, _lin, **kw)
    op, om = promp.blend(qs, t + h, _lin, **kw), promp.blend(qs, t - h, _lin, **kw)
    assert_allclose(out.mean_dot, (op.mean - om.mean) / (2 * h), rtol=1e-4, atol=1e-5)
    assert_allclose(out.cov_dot, (op.cov - om.cov) / (2 * h), rtol=1e-4, atol=1e-5)


def test_hard_blend_never_falls_back_to_per_step_moments():
    """Activations exactly (1 - s, s): every step gets the consistent velocity moments."""
    t = np.linspace(0, T_, 201)
    d = 2
    # switching the second primitive on at t=0 moves the positions faster than the blended
    # velocity variance allows at the first steps: raised there, and said so
    with pytest.warns(promp.ReachabilityWarning, match=r"3 step\(s\) \(0-2"):
        out = promp.blend(PS[:2], t, _lin)
    ref = promp.blend(PS[:2], t, _lin, kinematics="per_step")
    assert_allclose(out.velocity_mean, ref.mean_dot[:, :d], rtol=1e-10, atol=1e-12)
    sym = 0.5 * (out.cov[:, :d, d:] + np.swapaxes(out.cov[:, :d, d:], 1, 2))
    assert_allclose(sym, 0.5 * ref.cov_dot[:, :d, :d], rtol=1e-9, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(out.cov)[:, 0] > -1e-12)


def test_blend_too_fast_for_the_plant_raises_the_velocity_variance_and_warns():
    t = np.linspace(0, T_, 401)
    a = PS[0].condition(1.0, position=[1.0, 1.0], position_std=0.01)
    b = PS[1].condition(1.0, position=[-1.0, -1.0], position_std=0.5)

    def fast(tt):
        s = 1.0 / (1.0 + np.exp(-(tt - 0.9) / 0.004))
        return np.stack([1 - s + 1e-9, s + 1e-9], axis=1)

    with pytest.warns(promp.ReachabilityWarning, match=r"velocity variance is raised"):
        out = promp.blend([a, b], t, fast)
    ref = promp.blend([a, b], t, fast, kinematics="per_step")
    assert np.all(np.linalg.eigvalsh(out.cov)[:, 0] > -1e-9)  # PSD everywhere
    vv = np.diagonal(out.cov[:, 2:, 2:], axis1=1, axis2=2)
    assert np.all(vv >= np.diagonal(ref.cov[:, 2:, 2:], axis1=1, axis2=2) - 1e-12)
