"""Tests for promp.task_space (ProMP.condition_task, ProMP.task_trajectory): against the dense
linear-Gaussian update, a brute-force constrained optimisation (scipy.optimize), and Monte
Carlo through the forward kinematics."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize

import promp
from promp import PlanarArm, ProMP, ViaPoint
from promp.kinematics import quaternion_exp, quaternion_multiply, rotation_angle


def _planar_model(seed=0, n_basis=6, scale=0.05):
    rng = np.random.default_rng(seed)
    nw = 3 * n_basis
    a = rng.standard_normal((nw, nw))
    cov = scale * a @ a.T / nw + 0.01 * np.eye(nw)
    mean = np.repeat([0.4, 0.6, 0.5], n_basis) + 0.1 * rng.standard_normal(nw)
    return ProMP(basis=promp.GaussianBasis(n_basis), weight_mean=mean, weight_cov=cov, duration=1.0)


ARM = PlanarArm([1.0, 0.8, 0.6])


@pytest.fixture(scope="module")
def arm7():
    pytest.importorskip("mujoco")
    from promp.sim import MujocoKinematics, load_arm_model
    from promp.sim.execute import arm_demonstrations

    demos = arm_demonstrations(20, rng=0)
    model = ProMP.fit(demos.positions, promp.GaussianBasis(12), times=demos.times)
    return model, MujocoKinematics(load_arm_model(), "ee")


class _Linear:
    """A linear 'kinematics' f(q) = A q + b, identity orientation."""

    def __init__(self, a, b):
        self.a, self.b = a, b

    def forward(self, q):
        q = np.asarray(q)
        quat = np.zeros(q.shape[:-1] + (4,))
        quat[..., 0] = 1.0
        return q @ self.a.T + self.b, quat

    def jacobian(self, q):
        q = np.asarray(q)
        jac = np.zeros(q.shape[:-1] + (6, q.shape[-1]))
        jac[..., :3, :] = self.a
        return jac


def _dense_rows(p, t):
    """Dense position observation matrix Psi_t (D, D*K) by np.kron."""
    psi = p.basis(p.phase.z(np.atleast_1d(t)))[0]
    return np.kron(np.eye(p.n_dofs), psi)


# --------------------------------------------------------------------------- algebra
def test_linear_kinematics_is_one_dense_linear_gaussian_update():
    p = _planar_model(1)
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal((3, 3)), rng.standard_normal(3)
    s = 0.05
    y = _Linear(a, b).forward(p.mean_positions([0.4])[0])[0] + np.array([0.03, -0.02, 0.05])
    q = p.condition_task(0.4, _Linear(a, b), position=y, position_std=s)
    h = a @ _dense_rows(p, 0.4)
    sig = p.weight_cov
    gain = np.linalg.solve(h @ sig @ h.T + s**2 * np.eye(3), h @ sig).T
    mean = p.weight_mean + gain @ (y - b - h @ p.weight_mean)
    assert_allclose(q.weight_mean, mean, rtol=1e-9, atol=1e-10)
    assert_allclose(q.weight_cov, sig - gain @ h @ sig, rtol=1e-8, atol=1e-11)
    rep = q.task_conditioning
    assert rep.converged and rep.n_iter <= 2  # exact after one step; the second confirms it
    assert p.task_conditioning is None


def test_exact_position_hits_reachable_targets_7dof(arm7):
    model, kin = arm7
    q_targets = model.sample([0.6], 6, rng=3)[:, 0]
    targets, _ = kin.forward(q_targets)  # reachable by construction
    for y in targets:
        c = model.condition_task(0.6, kin, position=y)
        rep = c.task_conditioning
        pos, _ = kin.forward(c.mean_positions([0.6])[0])
        assert np.linalg.norm(pos - y) < 1e-6
        assert rep.converged and rep.position_error[0] < 1e-6
        assert int(np.argmax(rep.error_history < 1e-6)) <= 10  # iterations to 1e-6 m
        assert rep.error_history[0] > 1e-3  # the prior mean was not already there


class _JacobianOnly:
    """The kinematics without its optional position Hessian: finite-difference curvature."""

    def __init__(self, kin):
        self.forward, self.jacobian = kin.forward, kin.jacobian


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
@pytest.mark.parametrize("arm", ["planar", "mujoco"])
def test_position_hessian_and_finite_differences_give_the_same_posterior(arm, arm7):
    if arm == "planar":
        model, kin = _planar_model(3), ARM
        targets = [[1.2, 1.4, 0.0], [0.3, 2.2, 0.0], [2.3, 0.2, 0.0]]
        t = 0.5
    else:
        model, kin = arm7
        targets = kin.forward(model.sample([0.6], 3, rng=8)[:, 0])[0]
        t = 0.6
    for y in targets:
        a = model.condition_task(t, kin, position=y)
        b = model.condition_task(t, _JacobianOnly(kin), position=y)
        assert_allclose(a.weight_mean, b.weight_mean, rtol=0, atol=1e-9)
        assert_allclose(a.weight_cov, b.weight_cov, rtol=0, atol=1e-9)


def test_redundancy_resolved_by_the_prior_metric():
    """The conditioned mean posture is the closest posture to the prior (Mahalanobis in the
    prior's joint marginal) that reaches the target: brute force with SLSQP."""
    p = _planar_model(3)
    t = 0.5
    tr = p.trajectory([t])
    m, c = tr.position_mean[0], tr.position_cov[0]
    target = np.array([1.1, 1.6])
    q = p.condition_task(t, ARM, position=[*target, 0.0])
    q_star = q.mean_positions([t])[0]
    ci = np.linalg.inv(c)
    res = minimize(
        lambda x: (x - m) @ ci @ (x - m),
        m,
        jac=lambda x: 2 * ci @ (x - m),
        constraints=[{"type": "eq", "fun": lambda x: ARM.forward(x)[0][:2] - target}],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert res.success
    assert_allclose(q_star, res.x, atol=1e-6)
    # and not merely any solution: the unweighted closest posture is another one
    res_eye = minimize(
        lambda x: (x - m) @ (x - m),
        m,
        constraints=[{"type": "eq", "fun": lambda x: ARM.forward(x)[0][:2] - target}],
        method="SLSQP",
        options={"ftol": 1e-14},
    )
    assert np.max(np.abs(res_eye.x - q_star)) > 1e-3


def test_position_std_gives_the_requested_spread(arm7):
    model, kin = arm7
    s = 0.002
    y, _ = kin.forward(model.sample([0.5], 1, rng=4)[0, 0])
    c = model.condition_task(0.5, kin, position=y, position_std=s)
    jac = kin.jacobian(c.mean_positions([0.5])[0])[:3]  # the Laplace linearisation
    prior = jac @ model.trajectory([0.5]).position_cov[0] @ jac.T
    samples = c.sample([0.5], 1000, rng=5)[:, 0]
    pos, _ = kin.forward(samples)
    # The posterior is (P^-1 + I / s^2)^-1: along an eigenvector of the prior's task
    # covariance P with variance lam the std is s / sqrt(1 + s^2 / lam), i.e. s (within 10 %)
    # wherever the primitive is wider than about 2 s.
    lam, vec = np.linalg.eigh(prior)
    spread = (pos @ vec).std(axis=0)
    expected = s / np.sqrt(1.0 + s**2 / lam)
    assert_allclose(spread, expected, rtol=0.1)
    wide = lam > (3 * s) ** 2
    assert wide.sum() >= 2
    assert_allclose(spread[wide], s, rtol=0.1)
    predicted = c.task_trajectory([0.5], kin).position_cov[0]
    assert_allclose(np.sqrt(np.diag(vec.T @ predicted @ vec)), spread, rtol=0.1)


def test_exact_pose_hits_position_and_orientation(arm7):
    model, kin = arm7
    pos, quat = kin.forward(model.sample([0.7], 3, rng=6)[:, 0])
    for y, g in zip(pos, quat, strict=True):
        sign = -1.0  # the other cover of the same rotation
        c = model.condition_task(0.7, kin, position=y, orientation=sign * g)
        p_, q_ = kin.forward(c.mean_positions([0.7])[0])
        assert np.linalg.norm(p_ - y) < 1e-6
        assert rotation_angle(q_, g) < 1e-8
        assert c.task_conditioning.converged


def test_orientation_only_with_std(arm7):
    model, kin = arm7
    _, g = kin.forward(model.sample([0.5], 1, rng=7)[0, 0])
    c = model.condition_task(0.5, kin, orientation=g, orientation_std=0.002)
    samples = c.sample([0.5], 400, rng=8)[:, 0]
    _, qs = kin.forward(samples)
    angles = rotation_angle(qs, g)
    # tangent errors ~ N(0, ~s^2 I_3): the angle is Maxwell-like, rms ~ sqrt(3) s
    assert 0.6 * np.sqrt(3) * 0.002 < np.sqrt(np.mean(angles**2)) < 1.1 * np.sqrt(3) * 0.002


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
def test_several_task_via_points_and_a_joint_via_point(arm7):
    model, kin = arm7
    ts = np.array([0.3, 0.8])
    draws = model.sample(ts, 1, rng=9)[0]
    targets, _ = kin.forward(draws)
    joint = ViaPoint(0.55, position=[0.35], dofs=[0])
    c = model.condition_task(ts, kin, position=targets, via_points=[joint])
    pos, _ = kin.forward(c.mean_positions(ts))
    assert_allclose(pos, targets, atol=1e-6)
    assert_allclose(c.mean_positions([0.55])[0, 0], 0.35, atol=1e-9)
    assert c.via_points == (joint,)
    # the joint solve: adding the joint via-point afterwards (exactly) gives the same posterior
    # only if conditioning is joint; conditioning on the task points alone does not hit it
    alone = model.condition_task(ts, kin, position=targets)
    assert abs(alone.mean_positions([0.55])[0, 0] - 0.35) > 1e-4


def test_inputs_not_mutated():
    p = _planar_model(4)
    y = np.array([1.1, 1.6, 0.0])
    y0 = y.copy()
    t = np.array([0.5])
    p.condition_task(t, ARM, position=y)
    assert_allclose(y, y0, rtol=0, atol=0)
    assert_allclose(t, [0.5], rtol=0, atol=0)


# --------------------------------------------------------------------------- distribution
def _mc_moments(model, kin, t, n, seed):
    qs = model.sample(t, n, rng=seed)  # (n, steps, D)
    pos, quat = kin.forward(qs)
    return (
        pos.mean(axis=0),
        np.einsum("nti,ntj->tij", pos - pos.mean(0), pos - pos.mean(0)) / (n - 1),
        quat,
    )


@pytest.mark.parametrize("method", ["linearized", "unscented"])
def test_task_trajectory_matches_monte_carlo_small_spread(arm7, method):
    fitted, kin = arm7
    model = ProMP(  # a fifth of the fitted joint spread: the kinematics is nearly linear
        basis=fitted.basis,
        weight_mean=fitted.weight_mean,
        weight_cov=0.04 * fitted.weight_cov,
        duration=fitted.duration,
    )
    t = np.linspace(0.0, 1.0, 5)
    tr = model.task_trajectory(t, kin, method=method)
    mean, cov, quat = _mc_moments(model, kin, t, 4000, 10)
    std = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
    assert_allclose(tr.position, mean, atol=1e-3)
    assert_allclose(tr.position_std, std, rtol=0.1, atol=1e-4)
    assert np.all(rotation_angle(tr.orientation, quat[0]) < 0.5)
    assert tr.cov.shape == (5, 6, 6) and tr.method == method


def test_unscented_beats_linearized_for_a_wide_distribution():
    p = _planar_model(5, scale=2.0)  # wide joint spread: the kinematics is visibly nonlinear
    t = np.linspace(0.1, 0.9, 4)
    mean, cov, _ = _mc_moments(p, ARM, t, 40000, 11)
    lin = p.task_trajectory(t, ARM)
    ut = p.task_trajectory(t, ARM, method="unscented")
    err_lin = np.linalg.norm(lin.position - mean, axis=1)
    err_ut = np.linalg.norm(ut.position - mean, axis=1)
    assert np.all(err_ut < err_lin)
    cerr_lin = np.linalg.norm(lin.position_cov - cov, axis=(1, 2))
    cerr_ut = np.linalg.norm(ut.position_cov - cov, axis=(1, 2))
    assert np.mean(cerr_ut) < np.mean(cerr_lin)
    # orientation: rotation about z by the summed angle, exactly Gaussian in the tangent
    qs = p.sample(t, 40000, rng=12)
    phi_var = np.var(qs.sum(axis=-1), axis=0)
    assert_allclose(ut.orientation_cov[:, 2, 2], phi_var, rtol=0.05)
    assert_allclose(lin.orientation_cov[:, 2, 2], phi_var, rtol=0.05)


# --------------------------------------------------------------------------- bad input
def test_bad_input():
    p = _planar_model(6)
    with pytest.raises(TypeError, match="Kinematics protocol"):
        p.condition_task(0.5, object(), position=[1.0, 1.0, 0.0])
    with pytest.raises(TypeError, match="Kinematics protocol"):
        p.task_trajectory([0.5], "arm")
    with pytest.raises(ValueError, match="give `position` and/or `orientation`"):
        p.condition_task(0.5, ARM)
    with pytest.raises(ValueError, match="`orientation` contains a zero quaternion"):
        p.condition_task(0.5, ARM, orientation=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"`position` must have shape \(3,\) or \(1, 3\)"):
        p.condition_task(0.5, ARM, position=[1.0, 1.0])
    with pytest.raises(ValueError, match=r"`position` must have shape \(3,\) or \(2, 3\)"):
        p.condition_task([0.2, 0.5], ARM, position=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="`position_std` must be >= 0"):
        p.condition_task(0.5, ARM, position=[1.0, 1.0, 0.0], position_std=-0.1)
    with pytest.raises(ValueError, match="`orientation_std` must be a scalar or have length 1"):
        p.condition_task(0.5, ARM, orientation=[1, 0, 0, 0], orientation_std=[0.1, 0.1])
    with pytest.raises(ValueError, match="`t` must be strictly increasing"):
        p.condition_task([0.5, 0.2], ARM, position=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="`t` must lie within"):
        p.condition_task(3.0, ARM, position=[1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="`max_iter` must be >= 1"):
        p.condition_task(0.5, ARM, position=[1.0, 1.0, 0.0], max_iter=0)
    with pytest.raises(ValueError, match="`method` must be 'linearized' or 'unscented'"):
        p.task_trajectory([0.5], ARM, method="sigma")
    many = ViaPoint(0.2, position=np.zeros((2, 3)), position_std=0.1)
    with pytest.raises(ValueError, match="`via_points` must not be batched"):
        p.condition_task(0.5, ARM, position=[1.0, 1.0, 0.0], via_points=[many])
    batched = p.condition(0.5, position=np.zeros((2, 3)), position_std=0.1)
    with pytest.raises(ValueError, match="unbatched"):
        batched.condition_task(0.5, ARM, position=[1.0, 1.0, 0.0])


def test_non_unit_orientation_is_normalised_with_a_warning():
    p = _planar_model(7)
    g = quaternion_exp([0.0, 0.0, 1.4])
    with pytest.warns(promp.PlausibilityWarning, match="`orientation` is not of unit norm"):
        a = p.condition_task(0.5, ARM, orientation=2.0 * g)
    b = p.condition_task(0.5, ARM, orientation=g)
    assert_allclose(a.weight_mean, b.weight_mean, rtol=1e-12, atol=1e-12)


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
def test_off_plane_exact_target_is_an_error():
    p = _planar_model(8)
    with pytest.raises(promp.ConditioningError, match="Jacobian cannot"):
        p.condition_task(0.5, ARM, position=[1.0, 1.0, 0.3])
    tilt = quaternion_multiply(quaternion_exp([0.3, 0.0, 0.0]), quaternion_exp([0, 0, 1.0]))
    with pytest.raises(promp.ConditioningError, match="Jacobian cannot"):
        p.condition_task(0.5, ARM, orientation=tilt)


def test_far_out_of_reach_warns():
    p = _planar_model(9)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        q = p.condition_task(0.5, ARM, position=[20.0, 5.0, 0.0])
    messages = [str(w.message) for w in caught]
    assert any("std from the primitive's task-space distribution" in m for m in messages)
    assert any("out of reach" in m for m in messages)
    assert not q.task_conditioning.converged or q.task_conditioning.position_error[0] > 1.0


def test_slightly_out_of_reach_with_std_converges_to_a_stretched_arm():
    p = _planar_model(10)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        q = p.condition_task(0.5, ARM, position=[2.5, 0.6, 0.0], position_std=0.01)
    assert any("out of reach" in str(w.message) for w in caught)
    pos, _ = ARM.forward(q.mean_positions([0.5])[0])
    assert np.linalg.norm(pos) > 0.97 * ARM.reach  # as far toward the target as it goes


# ------------------------------------------- near the workspace boundary (low-variance direction)
REACH_ARM = PlanarArm([0.5, 0.4, 0.3])


@pytest.fixture(scope="module")
def reach_model():
    """The shipped reach demonstrations: a nearly stretched 3-link arm, so the end-effector's
    radial direction has millimetres of variance and the tangential one centimetres."""
    from pathlib import Path

    files = sorted((Path(__file__).resolve().parents[1] / "examples/data/reach").glob("*.csv"))
    d = promp.read_demos(files)
    return ProMP.fit(d.positions, promp.GaussianBasis(10), times=d.times)


def _radial_targets(model, t, gaps, tangential):
    """Targets ``gap`` inside the arm's full reach, shifted tangentially by ``tangential``."""
    p = model.task_trajectory([t], REACH_ARM).position[0]
    u = p[:2] / np.linalg.norm(p[:2])
    out = []
    for gap in gaps:
        for s in tangential:
            xy = u + s * np.array([-u[1], u[0]])
            out.append([*((REACH_ARM.reach - gap) * xy / np.linalg.norm(xy)), 0.0])
    return p, np.array(out)


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
@pytest.mark.parametrize("frac", [0.15, 0.5, 0.73])
def test_exact_targets_along_the_low_variance_direction_are_hit(reach_model, frac):
    """1-2 cm off the mean radially (4-9 prior std), down to 0.1 mm from full stretch: Gauss-
    Newton with the old quadratic penalty stalled or ran off here (ConditioningError, 11-15
    iterations, misses of 1e-5 m)."""
    t = frac * reach_model.duration
    mean, targets = _radial_targets(reach_model, t, [3e-3, 1e-3, 3e-4, 1e-4], [-0.01, 0, 0.01])
    lo = np.linalg.eigvalsh(reach_model.task_trajectory([t], REACH_ARM).position_cov[0][:2, :2])
    assert np.sqrt(lo[0]) < 3e-3  # the radial direction is narrow
    for y in targets:
        c = reach_model.condition_task(t, REACH_ARM, position=y)
        rep = c.task_conditioning
        pos, _ = REACH_ARM.forward(c.mean_positions([t])[0])
        assert np.linalg.norm(pos - y) < 1e-6
        assert rep.converged and rep.n_iter <= 10
        assert int(np.argmax(rep.error_history < 1e-6)) <= 10


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
def test_inward_low_variance_targets_are_hit(reach_model):
    t = 0.3 * reach_model.duration
    tr = reach_model.task_trajectory([t], REACH_ARM)
    w, v = np.linalg.eigh(tr.position_cov[0][:2, :2])
    inward = -np.sign(v[:, 0] @ tr.position[0][:2]) * v[:, 0]
    for off in (0.01, 0.015, 0.02):
        y = tr.position[0] + off * np.array([*inward, 0.0])
        c = reach_model.condition_task(t, REACH_ARM, position=y)
        assert np.linalg.norm(REACH_ARM.forward(c.mean_positions([t])[0])[0] - y) < 1e-6
        assert c.task_conditioning.n_iter <= 10


def _map_posture(model, t, y, s):
    """Brute-force MAP posture of ``q ~ N(m, C)``, ``f(q) ~ N(y, s^2 I)`` (BFGS)."""
    tr = model.trajectory([t])
    m, c = tr.position_mean[0], tr.position_cov[0]
    ci = np.linalg.inv(c)

    def obj(q):
        r = REACH_ARM.forward(q)[0] - y
        return (q - m) @ ci @ (q - m) + r @ r / s**2

    res = minimize(obj, m, method="BFGS", options={"gtol": 1e-10})
    return res.x


@pytest.mark.filterwarnings("ignore::promp.PlausibilityWarning")
@pytest.mark.parametrize("off", [-0.02, -0.01, 0.01, 0.02])
def test_low_variance_target_with_std_is_the_map_compromise(reach_model, off):
    """With position_std = 5 mm against a prior std of ~2.5 mm, the mean moves only part of
    the way: the Bayesian compromise, equal to the brute-force MAP posture."""
    t = 0.6 * reach_model.duration
    _, targets = _radial_targets(reach_model, t, [0.0], [0.0])
    p = reach_model.task_trajectory([t], REACH_ARM).position[0]
    u = (targets[0] - p) / np.linalg.norm(targets[0] - p)
    y = p + off * u
    if np.linalg.norm(y[:2]) > REACH_ARM.reach:
        y = p - off * u  # keep it reachable: inward
    c = reach_model.condition_task(t, REACH_ARM, position=y, position_std=0.005)
    assert c.task_conditioning.converged and c.task_conditioning.n_iter <= 10
    assert_allclose(c.mean_positions([t])[0], _map_posture(reach_model, t, y, 0.005), atol=1e-5)


def test_position_std_spread_on_the_reach_arm(reach_model):
    """Samples' end-effector std: s in the wide (tangential) direction, the posterior's
    s / sqrt(1 + s^2 / lam) in the narrow (radial) one (1000 samples, 10 %)."""
    t, s = 0.5 * reach_model.duration, 0.005
    tr = reach_model.task_trajectory([t], REACH_ARM)
    lam, vec = np.linalg.eigh(tr.position_cov[0][:2, :2])
    y = tr.position[0] - 0.01 * np.array([*vec[:, 1], 0.0])
    c = reach_model.condition_task(t, REACH_ARM, position=y, position_std=s)
    pos, _ = REACH_ARM.forward(c.sample([t], 1000, rng=11)[:, 0])
    spread = (pos[:, :2] @ vec).std(axis=0)
    assert lam[1] > (5 * s) ** 2 and lam[0] < s**2
    assert_allclose(spread[1], s, rtol=0.1)
    assert_allclose(spread[0], s / np.sqrt(1.0 + s**2 / lam[0]), rtol=0.1)


def test_exact_target_just_out_of_reach_warns_not_raises(reach_model):
    t = 0.5 * reach_model.duration
    _, targets = _radial_targets(reach_model, t, [-0.01], [0.0])  # 1 cm beyond full reach
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reach_model.condition_task(t, REACH_ARM, position=targets[0])
    assert any("out of reach" in str(w.message) for w in caught)


# --------------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def arm_files(arm7, tmp_path_factory):
    from importlib.resources import files

    model, kin = arm7
    d = tmp_path_factory.mktemp("cli")
    path = str(d / "arm.json")
    model.save(path)
    target, _ = kin.forward(model.sample([0.6], 1, rng=20)[0, 0])
    mjcf = str(files("promp.sim") / "assets" / "arm7.xml")
    return path, mjcf, target, d


def test_cli_task_via(arm_files, capsys):
    from promp.cli import main

    path, mjcf, target, d = arm_files
    out = str(d / "hit.json")
    xyz = ",".join(f"{v:.12f}" for v in target)
    code = main(
        ["condition", path, "-o", out, "--task-via", f"0.6:{xyz}", "--mjcf", mjcf, "--site", "ee"]
    )
    assert code == 0
    assert "converged" in capsys.readouterr().out
    from promp.sim import MujocoKinematics, load_arm_model

    cond = promp.load(out)
    pos, _ = MujocoKinematics(load_arm_model(), "ee").forward(cond.mean_positions([0.6])[0])
    assert np.linalg.norm(pos - target) < 1e-6
    # with a std, several points and a joint-space via-point mixed in
    code = main(
        [
            "condition", path, "-o", out, "--task-via", f"0.6:{xyz}@0.01",
            "--task-via", f"0.2:{xyz}@0.5", "--via", "0.4:0.3,0,0,0,0,0,0@1",
            "--mjcf", mjcf, "--site", "ee",
        ]
    )  # fmt: skip
    assert code == 0
    assert "2 task-space via-point(s) and 1 joint-space" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task-via", "0.6:0.1,0.2"], "expected 3 values X,Y,Z"),
        (["--task-via", "0.6:0.1,0.2,0.3", "--site", "ee"], "needs --mjcf ARM.xml and --site"),
        (["--at", "0.5", "--position", "0,0,0,0,0,0,0", "--site", "ee"], "--mjcf/--site are for"),
        (["--task-via", "0.6:0.1,0.2,0.3@-1"], "must be >= 0"),
        (["--task-via", "0.6:1,1,1", "--task-via", "0.6:1,1,1"], "same time"),
        (["--task-via", "x:1,1,1"], "--task-via time"),
        (["--task-via", "0.6:1,1,1", "--site", "hand"], "no site 'hand'"),
        (["--task-via", "0.6:1,1,1", "--mjcf", "nope.xml"], "existing MJCF file"),
    ],
)
def test_cli_task_via_bad_input(arm_files, capsys, extra, message):
    from promp.cli import main

    path, mjcf, _, d = arm_files
    args = ["condition", path, "-o", str(d / "bad.json"), *extra]
    if "--task-via" in extra and "--mjcf" not in extra and "needs" not in message:
        args += ["--mjcf", mjcf]
    if "--task-via" in extra and "--site" not in extra and "needs" not in message:
        args += ["--site", "ee"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_cli_task_via_wrong_robot(arm_files, capsys, tmp_path):
    from promp.cli import main

    _, mjcf, _, _ = arm_files
    planar = _planar_model(12)
    path = str(tmp_path / "planar.json")
    planar.save(path)
    code = main(
        ["condition", path, "-o", str(tmp_path / "o.json"), "--task-via", "0.5:0.1,0.2,1.0",
         "--mjcf", mjcf, "--site", "ee"]
    )  # fmt: skip
    assert code == 2
    assert "has 7 joints, the model has 3" in capsys.readouterr().err


def test_arm_reaches_a_cartesian_via_point_in_execution(arm7):
    """Item 6: condition on a Cartesian point, run the feedback controller on the MuJoCo arm."""
    from promp.sim.execute import execute_on_arm

    model, kin = arm7
    target, _ = kin.forward(model.sample([0.6], 1, rng=30)[0, 0])
    cond = model.condition_task(0.6, kin, position=target, position_std=0.005)
    t = np.linspace(0.0, 1.0, 51)  # dt = 20 ms
    k = 30  # t = 0.6
    errors = {}
    for name, prim in (("prior", model), ("conditioned", cond)):
        ctl = promp.FeedbackController.from_trajectory(prim.trajectory(t))
        runs = execute_on_arm(ctl, 4, rng=31)
        ee, _ = kin.forward(runs.positions[:, k])
        errors[name] = np.linalg.norm(ee - target, axis=1)
    assert np.mean(errors["conditioned"]) < 0.03
    assert np.mean(errors["conditioned"]) < 0.5 * np.mean(errors["prior"])
