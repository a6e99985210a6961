"""Every fast path against the plain path it replaces (no timing: speed is measured in
``benchmarks/``).

* batched conditioning (one gain, one product) against a loop of single conditionings and the
  dense joint Gaussian;
* sampling (one GEMM over all samples and DoFs) against a per-sample loop on the same draws, and
  its moments against the closed form;
* per-step trajectory moments (per-DoF contractions) against dense ``Phi_t Sigma Phi_t^T``;
* the full position covariance (tiled in-place symmetrisation) against the dense product;
* features with subnormals flushed against the raw basis;
* closed-loop rollouts (batched noise, in-place recursion) against a plain loop;
* the EM objective (GEMM quadratic forms) against the dense marginal likelihood.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.stats import multivariate_normal

from promp import FeedbackController, GaussianBasis, ProMP, ViaPoint, simulate
from promp._linalg import (
    inverse_cholesky_lower,
    mirror_upper,
    sqrt_factor,
    symmetrize_inplace,
)
from promp.gaussian import symmetrize
from promp.plant import discrete_matrices

DURATION = 2.0


def _model(seed=0, *, n_dofs=3, n_basis=7, duration=DURATION):
    rng = np.random.default_rng(seed)
    nw = n_dofs * n_basis
    a = rng.standard_normal((nw, nw))
    cov = a @ a.T / nw + 0.05 * np.eye(nw)  # full rank with cross-DoF blocks
    return ProMP(
        basis=GaussianBasis(n_basis, margin=0.1),
        weight_mean=rng.standard_normal(nw),
        weight_cov=cov,
        duration=duration,
        observation_noise=rng.uniform(0.02, 0.1, n_dofs),
        dof_names=("a", "b", "c"),
    )


def _raw_features(p, t):
    """Basis values and time derivatives straight from the basis (chain rule, no flushing)."""
    z, dz, ddz = p.phase.z(t), p.phase.dz(t), p.phase.ddz(t)
    b0, b1, b2 = (p.basis(z, derivative=d) for d in (0, 1, 2))
    return b0, b1 * dz[:, None], b2 * (dz**2)[:, None] + b1 * ddz[:, None]


def _dense_phi(p, t):
    """Dense state observation matrices ``(n, 2D, D*K)`` and their time derivatives."""
    p0, p1, p2 = _raw_features(p, np.asarray(t, dtype=float))
    eye = np.eye(p.n_dofs)
    phi = np.stack([np.vstack([np.kron(eye, p0[i]), np.kron(eye, p1[i])]) for i in range(len(t))])
    dphi = np.stack([np.vstack([np.kron(eye, p1[i]), np.kron(eye, p2[i])]) for i in range(len(t))])
    return phi, dphi


def _dense_condition(mean, cov, h, y, noise):
    """Textbook Gaussian conditioning (explicit solve), independent of promp.gaussian."""
    s = h @ cov @ h.T + noise
    g = np.linalg.solve(s, h @ cov).T
    return mean + (y - mean @ h.T) @ g.T, cov - g @ h @ cov


# ------------------------------------------------------------------- batched conditioning
CASES = {
    "position": {"position": True},
    "velocity": {"velocity": True},
    "both_with_std": {
        "position": True,
        "velocity": True,
        "position_std": 0.05,
        "velocity_std": [0.1, 0.2, 0.3],
    },
    "subset_by_name": {"position": True, "dofs": ("c", "a")},
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_batched_condition_equals_loop_and_dense(case):
    rng = np.random.default_rng(11)
    p = _model(1)
    spec = CASES[case]
    dofs = spec.get("dofs")
    idx = [p.dof_names.index(n) for n in dofs] if dofs else list(range(p.n_dofs))
    n_t, t0 = 6, 0.7
    kw = {"dofs": dofs}
    for kind in ("position", "velocity"):
        if spec.get(kind):
            kw[kind] = rng.standard_normal((n_t, len(idx)))
            kw[f"{kind}_std"] = spec.get(f"{kind}_std", 0.0)
    q = p.condition(t0, **kw)
    assert q.batch_shape == (n_t,)
    assert q.weight_mean.shape == (n_t, p.n_weights)
    assert q.weight_cov.shape == (p.n_weights, p.n_weights)
    # the plain path: one conditioning per target
    for i in range(n_t):
        one = {k: (v[i] if k in ("position", "velocity") else v) for k, v in kw.items()}
        qi = p.condition(t0, **one)
        assert qi.batch_shape == ()
        assert_allclose(q.weight_mean[i], qi.weight_mean, rtol=1e-12, atol=1e-12)
        assert_allclose(q.weight_cov, qi.weight_cov, rtol=0, atol=1e-14)
        assert_allclose(q.unbatched(i).weight_mean, qi.weight_mean, rtol=1e-12, atol=1e-12)
    # independent check: the dense joint Gaussian
    phi = _dense_phi(p, [t0])[0][0]
    d = p.n_dofs
    rows, ys, var = [], [], []
    for kind, off in (("position", 0), ("velocity", d)):
        if kind in kw:
            rows.append(phi[[off + j for j in idx]])
            ys.append(kw[kind])
            var.append(np.broadcast_to(np.asarray(kw[f"{kind}_std"], float) ** 2, (len(idx),)))
    m, c = _dense_condition(
        p.weight_mean, p.weight_cov, np.vstack(rows), np.hstack(ys), np.diag(np.concatenate(var))
    )
    assert_allclose(q.weight_mean, m, rtol=1e-9, atol=1e-9)
    assert_allclose(q.weight_cov, c, rtol=1e-9, atol=1e-10)


def test_batched_condition_on_several_via_points_equals_loop():
    rng = np.random.default_rng(3)
    p = _model(2)
    tgt = rng.standard_normal((4, 3))
    vps = [
        ViaPoint(0.4, position=tgt, position_std=0.01),
        ViaPoint(1.5, velocity=[0.3], dofs=["b"]),
    ]
    q = p.condition_on(vps)
    for i in range(4):
        qi = p.condition_on([ViaPoint(0.4, position=tgt[i], position_std=0.01), vps[1]])
        assert_allclose(q.weight_mean[i], qi.weight_mean, rtol=1e-12, atol=1e-12)
        assert_allclose(q.weight_cov, qi.weight_cov, rtol=0, atol=1e-14)


def test_batched_trajectory_carries_the_batch_dimension():
    rng = np.random.default_rng(4)
    p = _model(3)
    q = p.condition(1.0, position=rng.standard_normal((5, 3)), position_std=0.02)
    t = np.linspace(0, DURATION, 13)
    tr = q.trajectory(t)
    assert tr.mean.shape == (5, 13, 6) and tr.cov.shape == (13, 6, 6)
    assert tr.mean_dot.shape == (5, 13, 6)
    for i in range(5):
        ti = q.unbatched(i).trajectory(t)
        assert_allclose(tr.mean[i], ti.mean, rtol=1e-12, atol=1e-12)
        assert_allclose(tr.mean_dot[i], ti.mean_dot, rtol=1e-12, atol=1e-12)
        assert_allclose(tr.cov, ti.cov, rtol=0, atol=0)
        assert_allclose(q.mean_positions(t)[i], ti.position_mean, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------- sampling
def _plain_samples(p, t, n_samples, seed):
    """Per-sample loop on the same draws as ProMP.sample: w = mu + L z, y = P w per DoF."""
    gen = np.random.default_rng(seed)
    factor = p._factor()
    z = gen.standard_normal(p.batch_shape + (n_samples, factor.shape[1]))
    w = p.weight_mean[..., None, :] + z @ factor.T
    p0 = _raw_features(p, t)[0]
    w = w.reshape(-1, p.n_dofs, p.n_basis)
    out = np.stack([p0 @ w[j].T for j in range(w.shape[0])])
    return out.reshape(p.batch_shape + (n_samples, len(t), p.n_dofs))


def test_sample_equals_per_sample_loop_unbatched_and_batched():
    t = np.linspace(0, DURATION, 17)
    p = _model(5)
    s = p.sample(t, 40, rng=7)
    assert s.shape == (40, 17, 3)
    assert_allclose(s, _plain_samples(p, t, 40, 7), rtol=1e-12, atol=1e-12)
    q = p.condition(
        0.5, position=np.random.default_rng(0).standard_normal((3, 3)), position_std=0.05
    )
    sb = q.sample(t, 25, rng=8)
    assert sb.shape == (3, 25, 17, 3)
    assert_allclose(sb, _plain_samples(q, t, 25, 8), rtol=1e-12, atol=1e-12)
    # with noise: same shape, and different from the noise-free draw
    sn = q.sample(t, 25, rng=8, with_noise=True)
    assert sn.shape == sb.shape and not np.allclose(sn, sb)


def test_sample_moments_match_closed_form():
    t = np.linspace(0, DURATION, 11)
    p = _model(6, n_dofs=2 + 1)
    q = p.condition(1.2, position=np.array([[0.5, 0.0, -0.5], [1.0, 1.0, 1.0]]), position_std=0.1)
    n = 20000
    s = q.sample(t, n, rng=9)
    cov = q.position_cov(t)
    sd = np.sqrt(np.diag(cov)).reshape(len(t), 3)
    for i in range(2):
        mean = q.unbatched(i).mean_positions(t)
        assert np.all(np.abs(s[i].mean(0) - mean) < 5 * sd / np.sqrt(n) + 1e-12)
        emp = np.cov(s[i].reshape(n, -1), rowvar=False)
        assert_allclose(emp, cov, atol=0.05 * np.max(np.diag(cov)))


# --------------------------------------------------------------------- trajectory moments
def test_trajectory_fast_path_matches_dense():
    p = _model(7)
    t = np.linspace(0, DURATION, 15)
    tr = p.trajectory(t)
    phi, dphi = _dense_phi(p, t)
    s = p.weight_cov
    assert_allclose(tr.mean, phi @ p.weight_mean, rtol=1e-12, atol=1e-12)
    assert_allclose(tr.cov, phi @ s @ phi.transpose(0, 2, 1), rtol=1e-11, atol=1e-12)
    assert_allclose(tr.cross_cov, phi[:-1] @ s @ phi[1:].transpose(0, 2, 1), rtol=1e-11, atol=1e-12)
    rate = dphi @ s @ phi.transpose(0, 2, 1)
    assert_allclose(tr.rate_cov, rate, rtol=1e-10, atol=1e-10)
    assert_allclose(tr.cov_dot, rate + rate.transpose(0, 2, 1), rtol=1e-10, atol=1e-10)
    assert_allclose(tr.mean_dot, dphi @ p.weight_mean, rtol=1e-11, atol=1e-11)


# ---------------------------------------------------------------------- full covariance
@pytest.mark.parametrize("n_steps", [9, 100], ids=["one_tile", "ragged_tiles"])
def test_position_cov_matches_dense(n_steps):
    p = _model(8)
    t = np.linspace(0, DURATION, n_steps)
    c = p.position_cov(t)
    p0 = _raw_features(p, t)[0]
    psi = np.kron(p0, np.eye(p.n_dofs))  # time-major rows i*D + d ...
    # ... with columns reordered to the weight order d*K + k
    perm = (np.arange(p.n_basis)[None, :] * p.n_dofs + np.arange(p.n_dofs)[:, None]).ravel()
    psi = psi[:, perm]
    assert c.shape == (n_steps * 3, n_steps * 3)
    assert_allclose(c, psi @ p.weight_cov @ psi.T, rtol=1e-11, atol=1e-12)
    assert_array_equal(c, c.T)  # exactly symmetric


@pytest.mark.parametrize("m, block", [(1, 4), (13, 4), (16, 4), (37, 8), (300, 256)])
def test_tiled_symmetrize_equals_plain_entry_for_entry(m, block):
    a = np.random.default_rng(m).standard_normal((m, m))
    want = symmetrize(a)
    got = symmetrize_inplace(a.copy(), block=block)
    assert_array_equal(got, want)


@pytest.mark.parametrize("m, block", [(1, 4), (13, 4), (16, 4), (37, 8), (300, 256)])
def test_mirror_upper_copies_the_upper_triangle_down(m, block):
    a = np.random.default_rng(m).standard_normal((m, m))
    want = np.triu(a) + np.triu(a, 1).T
    got = mirror_upper(a.copy(), block=block)
    assert_array_equal(got, want)


# --------------------------------------------------------------------------- subnormals
def test_features_flush_subnormals_without_changing_values():
    # a narrow basis: far from each centre the functions underflow into subnormals
    p = ProMP(
        basis=GaussianBasis(40, width=2e-4),
        weight_mean=np.zeros(40),
        weight_cov=np.eye(40),
        duration=1.0,
    )
    t = np.linspace(0, 1, 400)
    raw = _raw_features(p, t)
    assert np.any((raw[0] != 0) & (np.abs(raw[0]) < np.finfo(float).tiny))  # the premise
    for got, want in zip(p.features(t), raw, strict=True):
        assert not np.any((got != 0) & (np.abs(got) < np.finfo(float).tiny))
        assert_allclose(got, want, rtol=1e-15, atol=1e-150 * np.abs(want).max())
    # a fit on such a grid gives the same model as one on the raw basis matrix
    rng = np.random.default_rng(0)
    demos = np.sin(np.linspace(0, 3, 400))[None, :, None] + 0.1 * rng.standard_normal((4, 1, 1))
    m = ProMP.fit(demos, GaussianBasis(40, width=2e-4), dt=1 / 399, method="two_stage")
    p0 = raw[0]
    lam = 1e-8 * np.trace(p0.T @ p0) / 40
    ref = lam * demos.mean()  # the ridge shrinks towards the DoF's mean position
    w = np.linalg.solve(p0.T @ p0 + lam * np.eye(40), p0.T @ demos[..., 0].T + ref).T
    assert_allclose(m.weight_mean, w.mean(0), rtol=1e-8, atol=1e-8)


# ------------------------------------------------------------------------------ rollouts
def test_simulate_equals_plain_recursion():
    p = _model(9, n_dofs=3, n_basis=6)
    t = np.linspace(0, DURATION, 60)
    ctl = FeedbackController.from_trajectory(p.trajectory(t))
    nr, seed = 30, 5
    ro = simulate(ctl, nr, rng=seed)
    # plain path on the same draws: initial states, then per-step noise via einsum
    gen = np.random.default_rng(seed)
    d, n, dt = ctl.n_dofs, ctl.n_steps, ctl.dt
    w, v = np.linalg.eigh(ctl.initial_cov)
    y = ctl.initial_mean + gen.standard_normal((nr, 2 * d)) @ (v * np.sqrt(np.maximum(w, 0))).T
    fac = np.linalg.cholesky(ctl.control_noise[:-1] / dt)  # the factor where PD
    assert_allclose(sqrt_factor(ctl.control_noise[:-1] / dt), fac, rtol=0, atol=0)
    eps = np.einsum("trd,ted->tre", gen.standard_normal((n - 1, nr, d)), fac)
    ad, bd = discrete_matrices(d, dt)
    states, controls = [y], []
    for i in range(n - 1):
        u = y @ ctl.K[i].T + ctl.k[i] + eps[i]
        y = y @ ad.T + u @ bd.T
        states.append(y)
        controls.append(u)
    assert_allclose(ro.states, np.stack(states, axis=1), rtol=1e-11, atol=1e-11)
    assert_allclose(ro.controls, np.stack(controls, axis=1), rtol=1e-11, atol=1e-11)
    # and the output obeys the plant exactly, whatever the draws
    assert_allclose(
        ro.states[:, 1:], ro.states[:, :-1] @ ad.T + ro.controls @ bd.T, rtol=1e-13, atol=1e-13
    )


# ------------------------------------------------------------------------------------ EM
def test_em_objective_matches_dense_marginal_likelihood():
    rng = np.random.default_rng(12)
    n, t = 6, np.linspace(0, 1, 40)
    demos = np.stack(
        [
            np.stack([np.sin(3 * t) * a + b, np.cos(2 * t) * b], axis=1)
            for a, b in rng.uniform(0.5, 1.5, (n, 2))
        ]
    )
    demos = demos + 0.01 * rng.standard_normal(demos.shape)
    p = ProMP.fit(demos, GaussianBasis(6), dt=t[1], max_iter=500, tol=1e-10)
    assert p.fit_info.converged  # so the returned parameters are those of the last entry
    p0 = _raw_features(p, t)[0]
    psi = np.kron(np.eye(2), p0)  # DoF-major vec(Y) = [y_dof0 (40), y_dof1 (40)]
    cov = psi @ p.weight_cov @ psi.T + np.diag(np.repeat(p.observation_noise**2, len(t)))
    dense = sum(multivariate_normal(psi @ p.weight_mean, cov).logpdf(y.T.ravel()) for y in demos)
    assert_allclose(p.fit_info.log_likelihood, dense, rtol=1e-9)
    assert_allclose(sum(p.log_likelihood(y, t) for y in demos), dense, rtol=1e-9)


def test_feature_cache_is_bounded_and_cannot_be_corrupted():
    from promp import conditioning

    p = ProMP(basis=GaussianBasis(6), weight_mean=np.zeros(6), weight_cov=np.eye(6), duration=1.0)
    t = np.linspace(0, 1, 50)
    psi, _, _ = p.features(t)
    psi[:] = 123.0  # the caller's copy: the cache must not see this
    again, _, _ = p.features(t)
    assert_allclose(again.sum(axis=1), 1.0, rtol=1e-12)
    cached = conditioning.features(p.basis, p.phase, t, 0)[0]
    assert not cached.flags.writeable
    for n in range(200, 260):  # many distinct grids: the LRU stays within its byte budget
        conditioning.features(p.basis, p.phase, np.linspace(0, 1, n), 2)
    assert conditioning._CACHE_BYTES[0] <= conditioning._CACHE_MAX_BYTES


def test_lean_results_share_frozen_arrays_and_match_a_validated_rebuild():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((8, 8))
    p = ProMP(
        basis=GaussianBasis(4), weight_mean=rng.standard_normal(8), weight_cov=a @ a.T, duration=2.0
    )
    q = p.condition(1.0, position=[0.1, 0.2], position_std=0.05)
    assert not q.weight_mean.flags.writeable and not q.weight_cov.flags.writeable
    rebuilt = ProMP(
        basis=q.basis, weight_mean=q.weight_mean, weight_cov=q.weight_cov, duration=q.duration
    )
    t = np.linspace(0, 2, 7)
    d1, d2 = q.trajectory(t), rebuilt.trajectory(t)
    for name in ("mean", "cov", "cross_cov", "mean_dot", "cov_dot", "rate_cov"):
        assert_array_equal(getattr(d1, name), getattr(d2, name))
        assert not getattr(d1, name).flags.writeable
    r = q.retimed(3.0)  # the covariance is kept: so is the cached factor, and sampling agrees
    assert r.weight_cov is q.weight_cov
    assert_array_equal(r.sample([0.0, 3.0], 3, rng=1), q.sample([0.0, 2.0], 3, rng=1))


@pytest.mark.parametrize("m", [1, 2, 7, 30])
def test_inverse_cholesky_equals_the_inverse_of_numpys_factor(m):
    rng = np.random.default_rng(m)
    a = rng.standard_normal((m, m + 2))
    spd = a @ a.T + 0.1 * np.eye(m)
    li = inverse_cholesky_lower(spd)
    assert li is not None
    assert_allclose(li, np.linalg.inv(np.linalg.cholesky(spd)), rtol=1e-10, atol=1e-12)
    assert_allclose(li @ spd @ li.T, np.eye(m), atol=1e-10)
    assert np.all(np.triu(li, 1) == 0.0)
    if m > 1:  # not positive definite: None, never a factor of garbage
        assert inverse_cholesky_lower(spd - 2.0 * np.linalg.eigvalsh(spd)[-1] * np.eye(m)) is None
