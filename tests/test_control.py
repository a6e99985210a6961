"""The feedback controller reproduces trajectory distributions (seed Section III)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp.control import FeedbackController, closed_loop_moments, simulate
from promp.plant import discrete_matrices

D, K = 2, 12


def _rand_promp(seed: int, noise: float = 1e-3) -> promp.ProMP:
    r = np.random.default_rng(seed)
    a = r.normal(size=(D * K, D * K)) * 0.3
    cov = a @ a.T / (D * K) + 0.02 * np.eye(D * K)
    return promp.ProMP(
        basis=promp.GaussianBasis(K),
        weight_mean=r.normal(size=D * K),
        weight_cov=cov,
        duration=1.0,
        observation_noise=[noise] * D,
    )


def _rel_cov_err(cov: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.linalg.norm(cov - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))


def _mc_moments(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = x.mean(axis=0)
    dev = x - m
    return m, np.einsum("rti,rtj->tij", dev, dev) / (x.shape[0] - 1)


def _grid(dt: float) -> np.ndarray:
    return np.linspace(0.0, 1.0, int(round(1.0 / dt)) + 1)


@pytest.fixture(scope="module")
def prim() -> promp.ProMP:
    return _rand_promp(0)


# ------------------------------------------------------------------ exact (no Monte Carlo)
@pytest.mark.parametrize("dt, tol", [(0.01, 0.005), (0.001, 0.001)])
def test_discrete_design_bias_is_small(prim: promp.ProMP, dt: float, tol: float) -> None:
    dist = prim.trajectory(_grid(dt))
    ctl = FeedbackController.from_trajectory(dist)
    cl = closed_loop_moments(ctl)
    assert _rel_cov_err(cl.cov, dist.cov).max() < tol
    std = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
    assert (np.abs(cl.mean - dist.mean) / std).max() < 0.02


def test_continuous_design_converges_as_dt_shrinks(prim: promp.ProMP) -> None:
    errs = []
    for dt in (0.01, 0.001):
        dist = prim.trajectory(_grid(dt))
        cl = closed_loop_moments(FeedbackController.from_trajectory(dist, method="continuous"))
        errs.append(_rel_cov_err(cl.cov, dist.cov).max())
    # first order in dt: ten times smaller steps, about ten times smaller error
    assert errs[1] < errs[0] / 5
    assert errs[1] < 0.05


def test_closed_loop_moments_match_an_explicit_recursion(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.02))
    ctl = FeedbackController.from_trajectory(dist)
    ad, bd = discrete_matrices(D, ctl.dt)
    m, s = dist.mean[0].copy(), dist.cov[0].copy()
    cl = closed_loop_moments(ctl)
    for i in range(ctl.n_steps - 1):
        a = ad + bd @ ctl.K[i]
        m = a @ m + bd @ ctl.k[i]
        s = a @ s @ a.T + bd @ ctl.control_noise[i] @ bd.T / ctl.dt
        assert_allclose(cl.mean[i + 1], m, rtol=1e-10, atol=1e-12)
        assert_allclose(cl.cov[i + 1], s, rtol=1e-9, atol=1e-12)


def test_gains_match_the_nips_formula_in_one_dof() -> None:
    """Continuous gains against the 1-DoF closed form of Paraschos et al. (NIPS 2013)."""
    p = promp.ProMP(
        basis=promp.GaussianBasis(6),
        weight_mean=np.linspace(0, 1, 6),
        weight_cov=np.diag(np.linspace(0.1, 0.3, 6)),
        duration=1.0,
        observation_noise=[1e-6],
    )
    t = _grid(0.01)
    dist = p.trajectory(t)
    su = np.full((t.size, 1, 1), 0.05)
    ctl = FeedbackController.from_trajectory(
        dist, method="continuous", control_noise=su[0], regularization=0.0 + 1e-15
    )
    p0, p1, p2 = p.features(t)
    sw = p.weight_cov
    for i in (10, 50, 90):
        psi = np.stack([p0[i], p1[i]])  # (2, K)
        dpsi = np.stack([p1[i], p2[i]])
        sig = psi @ sw @ psi.T
        a = np.array([[0, 1], [0, 0.0]])
        b = np.array([[0.0], [1.0]])
        m = dpsi @ sw @ psi.T - a @ sig - b @ b.T * 0.05 / 2
        k_ref = np.linalg.pinv(b) @ m @ np.linalg.inv(sig)
        assert_allclose(ctl.K[i], k_ref, rtol=1e-6)
        mu = psi @ p.weight_mean
        dmu = dpsi @ p.weight_mean
        kff = np.linalg.pinv(b) @ (dmu - (a + b @ k_ref) @ mu)
        assert_allclose(ctl.k[i], kff, rtol=1e-6, atol=1e-9)


def test_derived_control_noise_is_psd(prim: promp.ProMP) -> None:
    ctl = FeedbackController.from_trajectory(prim.trajectory(_grid(0.01)))
    ev = np.linalg.eigvalsh(ctl.control_noise)
    assert np.all(ev >= 0)
    assert np.all(np.isfinite(ctl.K)) and np.all(np.isfinite(ctl.k))


# ------------------------------------------------------------------ Monte Carlo, 10^4 rollouts
def test_rollouts_reproduce_distribution_at_10ms(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.01))
    r = simulate(FeedbackController.from_trajectory(dist), 10_000, rng=1)
    m, c = _mc_moments(r.states)
    err = _rel_cov_err(c, dist.cov)
    assert err[5:].max() <= 0.03
    std = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
    assert (np.abs(m - dist.mean) / std)[5:].max() < 5 / np.sqrt(10_000) * 1.5


def test_rollouts_reproduce_distribution_at_1ms_within_noise_floor(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.001))
    n = 10_000
    r = simulate(FeedbackController.from_trajectory(dist), n, rng=2)
    _, c = _mc_moments(r.states)
    err = _rel_cov_err(c, dist.cov)
    # the noise floor: the same statistic for exact independent samples of the distribution
    rng = np.random.default_rng(3)
    chol = np.linalg.cholesky(dist.cov)
    x = dist.mean + np.einsum("tij,rtj->rti", chol, rng.standard_normal((n,) + dist.mean.shape))
    _, cf = _mc_moments(x)
    floor = _rel_cov_err(cf, dist.cov)
    assert err[5:].max() <= floor[5:].max() + 0.01
    assert np.median(err[5:]) <= np.median(floor[5:]) + 0.01


def _act(t: np.ndarray) -> np.ndarray:
    s = 1.0 / (1.0 + np.exp(-(t - 0.5) / 0.05))
    return np.stack([1 - s, s], axis=1)


@pytest.mark.parametrize("case", ["conditioned", "product", "blend"])
def test_conditioned_product_and_blend_are_reproduced(prim: promp.ProMP, case: str) -> None:
    t = _grid(0.01)
    other = _rand_promp(1)
    if case == "conditioned":
        dist = prim.condition(0.5, position=[0.5, -0.5], position_std=0.01).trajectory(t)
    elif case == "product":
        dist = promp.product([prim, other]).trajectory(t)
    else:
        dist = promp.blend([prim, other], t, _act)
    ctl = FeedbackController.from_trajectory(dist)
    cl = closed_loop_moments(ctl)
    assert _rel_cov_err(cl.cov, dist.cov)[5:].max() <= 0.03
    r = simulate(ctl, 10_000, rng=4)
    m, c = _mc_moments(r.states)
    assert _rel_cov_err(c, dist.cov)[5:].max() <= 0.04
    if case == "conditioned":
        q = r.states[:, 50, :D]
        se = dist.position_std[50] / np.sqrt(10_000)
        assert np.all(np.abs(q.mean(axis=0) - dist.position_mean[50]) < 5 * se)
        assert np.all(np.abs(q.mean(axis=0) - [0.5, -0.5]) < 0.5 * 0.01)  # within the accuracy
        assert_allclose(q.std(axis=0), dist.position_std[50], rtol=0.05)
        assert_allclose(q.std(axis=0), [0.01, 0.01], rtol=0.1)  # the requested accuracy


def test_per_step_blend_is_not_kinematically_consistent(prim: promp.ProMP) -> None:
    """Eq. 14-15 on the full state: the controller cannot follow the blended positions."""
    t = _grid(0.01)
    dist = promp.blend([prim, _rand_promp(1)], t, _act, kinematics="per_step")
    cl = closed_loop_moments(FeedbackController.from_trajectory(dist))
    std = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
    assert (np.abs(cl.mean - dist.mean) / std).max() > 1.0  # documented limitation


def test_demos_from_one_start_point_give_finite_gains_and_95_percent_band() -> None:
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 101)
    demos = []
    for _ in range(20):
        a, c = rng.normal(1, 0.2), rng.normal(0, 0.3)
        demos.append(
            np.stack([a * np.sin(np.pi * t / 2) ** 2 + c * np.sin(np.pi * t) ** 2, c * t**2], 1)
        )
    for method in ("em", "two_stage"):
        p = promp.ProMP.fit(demos, promp.GaussianBasis(10), dt=t[1], method=method)
        dist = p.trajectory(np.linspace(0, 1, 201))
        ctl = FeedbackController.from_trajectory(dist)
        assert np.all(np.isfinite(ctl.K)) and np.all(np.isfinite(ctl.k))
        r = simulate(ctl, 4000, rng=0)
        q = r.states[:, 3:, :D]
        inside = np.abs(q - dist.position_mean[3:]) <= 2 * dist.position_std[3:]
        frac = inside.mean(axis=(0, 1))
        assert np.all(np.abs(frac - 0.9545) < 0.02), frac


def test_exact_start_needs_no_regularization() -> None:
    """A zero start variance: any `regularization` (it only shapes the reference split) gives
    finite gains, a one-step map of bounded size and the same accurate closed loop."""
    b = promp.GaussianBasis(8)
    p = promp.ProMP(basis=b, weight_mean=np.zeros(8), weight_cov=np.eye(8) * 0.1, duration=1.0)
    c0 = p.condition(0.0, position=[0.0], velocity=[0.0])  # exact start: Sigma_0 = 0
    dist = c0.trajectory(_grid(0.01))
    var = np.diagonal(dist.cov, axis1=1, axis2=2)
    for reg in (1e-4, 1e-12, None):
        ctl = FeedbackController.from_trajectory(dist, regularization=reg)
        assert np.all(np.isfinite(ctl.K))
        size = np.abs(ctl.K[:, 0, 0]) * ctl.dt**2 + np.abs(ctl.K[:, 0, 1]) * ctl.dt
        assert size.max() < 2.0  # measured 1.35: no step moves the state by twice its deviation
        cl = np.diagonal(closed_loop_moments(ctl).cov, axis1=1, axis2=2)
        assert (np.abs(cl - var)[2:].max(axis=0) / var.max(axis=0)).max() < 0.01


# ------------------------------------------------------------------ per-step API, determinism
def test_per_step_control_equals_simulation(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.02))
    ctl = FeedbackController.from_trajectory(dist)
    y = dist.mean[0] + 0.01
    assert_allclose(ctl.control(3, y), ctl.K[3] @ y + ctl.k[3])
    assert_allclose(ctl(3, y[None]), (ctl.K[3] @ y + ctl.k[3])[None])
    r0 = ctl.control(3, y, noise=True, rng=5)
    r1 = ctl.control(3, y, noise=True, rng=5)
    assert_allclose(r0, r1)


def test_simulate_is_deterministic_and_respects_initial_state(prim: promp.ProMP) -> None:
    ctl = FeedbackController.from_trajectory(prim.trajectory(_grid(0.02)))
    a = simulate(ctl, 7, rng=11)
    b = simulate(ctl, 7, rng=11)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.controls, b.controls)
    y0 = np.arange(2 * D, dtype=float)
    c = simulate(ctl, 3, initial_state=y0, rng=0)
    assert_allclose(c.states[:, 0], np.broadcast_to(y0, (3, 2 * D)))
    assert c.controls.shape == (3, ctl.n_steps - 1, D)
    # the plant: states follow the ZOH double integrator under the applied controls
    ad, bd = discrete_matrices(D, ctl.dt)
    assert_allclose(c.states[:, 1:], c.states[:, :-1] @ ad.T + c.controls @ bd.T, atol=1e-12)


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_discrete_gains_compensate_a_given_control_noise(prim: promp.ProMP, scale: float) -> None:
    """With plant noise other than the distribution's own, the gains adapt (stiffer for more)."""
    dist = prim.trajectory(_grid(0.01))
    own = FeedbackController.from_trajectory(dist)
    su = scale * np.median(own.control_noise, axis=0)
    ctl = FeedbackController.from_trajectory(dist, control_noise=su)
    err = _rel_cov_err(closed_loop_moments(ctl).cov, dist.cov)[5:]
    assert err.max() < 0.03
    # without the compensation (the derived gains with this noise) the error is far larger
    naive = FeedbackController(
        ctl.t, own.K, own.k, ctl.control_noise, ctl.initial_mean, ctl.initial_cov, "discrete"
    )
    assert _rel_cov_err(closed_loop_moments(naive).cov, dist.cov)[5:].max() > 3 * err.max()
    # more noise needs more feedback: the velocity gains grow in magnitude
    if scale > 1:
        assert np.median(np.abs(ctl.K[5:-5, :, D:])) > np.median(np.abs(own.K[5:-5, :, D:]))


def test_too_much_control_noise_warns_and_feedback_is_tightest(prim: promp.ProMP) -> None:
    from promp.control import ControlNoiseWarning

    dist = prim.trajectory(_grid(0.01))
    with pytest.warns(ControlNoiseWarning, match="exceeds what the distribution allows"):
        ctl = FeedbackController.from_trajectory(dist, control_noise=1e4 * np.eye(D))
    assert np.all(np.isfinite(ctl.K))
    cl = closed_loop_moments(ctl)
    # the loop is as tight as the noise allows: velocity variance about one step of noise
    vel_var = np.diagonal(cl.cov, axis1=1, axis2=2)[10:, D:]
    assert np.all(vel_var < 2 * 1e4 * ctl.dt)


def test_user_control_noise_is_used(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.02))
    su = 0.3 * np.eye(D)
    ctl = FeedbackController.from_trajectory(dist, control_noise=su)
    assert_allclose(ctl.control_noise, np.broadcast_to(su, ctl.control_noise.shape))


# ------------------------------------------------------------------ bad input
def test_bad_input(prim: promp.ProMP) -> None:
    t = _grid(0.02)
    dist = prim.trajectory(t)
    with pytest.raises(TypeError, match="TrajectoryDistribution"):
        FeedbackController.from_trajectory("nope")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="uniform time grid"):
        FeedbackController.from_trajectory(prim.trajectory(np.r_[0.0, 0.1, 0.15, 0.3]))
    with pytest.raises(ValueError, match="at least 3 time steps"):
        FeedbackController.from_trajectory(prim.trajectory([0.0, 0.5]))
    with pytest.raises(ValueError, match="method"):
        FeedbackController.from_trajectory(dist, method="magic")
    with pytest.raises(ValueError, match="positive semi-definite"):
        FeedbackController.from_trajectory(dist, control_noise=-np.eye(D))
    with pytest.raises(ValueError, match="control_noise"):
        FeedbackController.from_trajectory(dist, control_noise=np.eye(D + 1))
    with pytest.raises(ValueError, match="regularization"):
        FeedbackController.from_trajectory(dist, regularization=[-1.0] * (2 * D))
    batched = prim.condition(0.5, position=np.zeros((3, D)), position_std=0.1)
    with pytest.raises(ValueError, match="batched"):
        FeedbackController.from_trajectory(batched.trajectory(t))
    ctl = FeedbackController.from_trajectory(dist)
    with pytest.raises(ValueError, match="state"):
        ctl.control(0, np.zeros(3))
    with pytest.raises(ValueError, match="step"):
        ctl.control(ctl.n_steps, np.zeros(2 * D))
    with pytest.raises(ValueError, match="initial_state"):
        simulate(ctl, 2, initial_state=np.zeros((3, 2 * D)))
    with pytest.raises(ValueError, match="n_rollouts"):
        simulate(ctl, 0)
    with pytest.raises(TypeError, match="controller"):
        simulate(dist, 2)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="rng"):
        simulate(ctl, 2, rng="seed")  # type: ignore[arg-type]
    nocross = promp.TrajectoryDistribution(dist.t, dist.mean, dist.cov)
    with pytest.raises(ValueError, match="cross_cov"):
        FeedbackController.from_trajectory(nocross)
    with pytest.raises(ValueError, match="mean_dot"):
        FeedbackController.from_trajectory(nocross, method="continuous", control_noise=np.eye(D))


def test_singular_without_regularization_is_a_clear_error() -> None:
    b = promp.GaussianBasis(4)
    p = promp.ProMP(basis=b, weight_mean=np.zeros(4), weight_cov=np.zeros((4, 4)), duration=1.0)
    with pytest.raises(ValueError, match="regularization"):
        FeedbackController.from_trajectory(p.trajectory(_grid(0.05)), regularization=0.0)


def test_inputs_not_mutated(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.02))
    su = np.eye(D) * 0.2
    su0 = su.copy()
    ctl = FeedbackController.from_trajectory(dist, control_noise=su)
    y0 = np.ones(2 * D)
    y00 = y0.copy()
    simulate(ctl, 2, initial_state=y0, rng=0)
    ctl.control(1, y0)
    assert np.array_equal(su, su0) and np.array_equal(y0, y00)


# ------------------------------------------------------------------ sensor delay, runner
def test_sensor_delay_bad_input(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.05))
    for bad, msg in ((-1, "sensor_delay"), (1.5, "sensor_delay"), (dist.n_steps, "n_steps")):
        with pytest.raises((TypeError, ValueError), match=msg):
            FeedbackController.from_trajectory(dist, sensor_delay=bad)
    with pytest.raises((TypeError, ValueError), match="sensor_delay"):
        FeedbackController.from_trajectory(dist, sensor_delay="1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method='discrete'"):
        FeedbackController.from_trajectory(dist, sensor_delay=1, method="continuous")


@pytest.mark.parametrize("lag", [0, 1, 3])
def test_runner_equals_simulate_and_predicts_from_the_late_reading(
    prim: promp.ProMP, lag: int
) -> None:
    import dataclasses

    from promp.plant import step

    dist = prim.condition(0.0, position=[0.1, -0.2]).trajectory(_grid(0.02))
    ctl = FeedbackController.from_trajectory(dist, sensor_delay=lag)
    assert ctl.sensor_delay == lag
    quiet = dataclasses.replace(ctl, control_noise=np.zeros_like(ctl.control_noise))
    y0 = dist.mean[0] + 0.03
    ref = simulate(quiet, 1, initial_state=y0, rng=0).states[0]
    run = promp.ControllerRunner(quiet, initial_state=y0)
    ad, bd = discrete_matrices(D, ctl.dt)
    ys, us = [y0], []
    for i in range(ctl.n_steps - 1):
        u = run.step(ys[i - lag] if i >= lag else None)
        # by hand: the prediction from the late reading and the commands since
        yhat = ys[i - lag] if i >= lag else y0
        for j in range(max(i - lag, 0), i):
            yhat = ad @ yhat + bd @ us[j]
        assert_allclose(u, ctl.K[i] @ yhat + ctl.k[i], rtol=1e-12, atol=1e-12)
        us.append(u)
        ys.append(step(ys[-1], u, ctl.dt))
    assert run.steps_done == ctl.n_steps - 1
    assert_allclose(np.array(ys), ref, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="all are done"):
        run.step(ys[-1])


def test_runner_bad_input(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.05))
    ctl = FeedbackController.from_trajectory(dist, sensor_delay=1)
    with pytest.raises(TypeError, match="controller"):
        promp.ControllerRunner(dist)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="initial_state"):
        promp.ControllerRunner(ctl, initial_state=np.zeros(3))
    run = promp.ControllerRunner(ctl)
    with pytest.raises(ValueError, match="must be None at step 0"):
        run.step(np.zeros(2 * D))
    run.step()
    with pytest.raises(ValueError, match="is needed at step 1"):
        run.step()
    with pytest.raises(ValueError, match="reading"):
        run.step(np.zeros(3))
    u = run.step(np.zeros(2 * D), noise=True, rng=np.random.default_rng(0))
    assert u.shape == (D,) and np.all(np.isfinite(u))


def test_sensor_delay_simulate_matches_closed_loop_moments(prim: promp.ProMP) -> None:
    dist = prim.trajectory(_grid(0.02))
    ctl = FeedbackController.from_trajectory(dist, sensor_delay=2)
    cl = closed_loop_moments(ctl)
    m, c = _mc_moments(simulate(ctl, 20_000, rng=6).states)
    assert _rel_cov_err(c, cl.cov)[3:].max() < 0.04
    # the design accounts for the delay: ignoring it (the same gains, no prediction) is worse
    blind = FeedbackController(
        ctl.t, ctl.K, ctl.k, ctl.control_noise, ctl.initial_mean, ctl.initial_cov, "discrete"
    )
    own = _rel_cov_err(cl.cov, dist.cov)[3:].max()
    assert own < 0.03
    assert _rel_cov_err(closed_loop_moments(blind).cov, dist.cov)[3:].max() > 2 * own


# ------------------------------------------------------------------ design internals
def test_batched_path_equals_the_step_by_step_design(prim: promp.ProMP) -> None:
    """The batched prediction and the one-by-one design give the same controller."""
    from promp import control as cm

    dist = prim.condition(0.3, position=[0.2, 0.1]).trajectory(_grid(0.02))
    fast = FeedbackController.from_trajectory(dist)
    orig = cm._predicted_path

    def never_holds(*a: object, **k: object):  # type: ignore[no-untyped-def]
        out = orig(*a, **k)  # type: ignore[arg-type]
        return out[:5] + (np.ones_like(out[5]),)

    cm._predicted_path = never_holds  # type: ignore[assignment]
    try:
        slow = FeedbackController.from_trajectory(dist)
    finally:
        cm._predicted_path = orig  # type: ignore[assignment]
    assert_allclose(slow.K, fast.K, rtol=1e-6, atol=1e-6 * np.abs(fast.K).max())
    assert_allclose(slow.k, fast.k, rtol=1e-6, atol=1e-6 * np.abs(fast.k).max())
    assert_allclose(slow.control_noise, fast.control_noise, atol=1e-9)


def test_closed_loop_moments_never_negative_and_match_brute_force_with_delay() -> None:
    b = promp.GaussianBasis(6)
    p = promp.ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=np.eye(6), duration=1.0)
    c = p.condition(0.0, position=[0.0], velocity=[0.0]).condition(0.5, position=[0.3])
    dist = c.trajectory(_grid(0.01))
    for lag in (0, 2):
        ctl = FeedbackController.from_trajectory(dist, sensor_delay=lag)
        cl = closed_loop_moments(ctl)
        assert np.all(np.diagonal(cl.cov, axis1=1, axis2=2) >= 0)
        # brute force: the joint Gaussian of (y_t, y_hat_t) and the last noises, step by step
        ad, bd = discrete_matrices(1, ctl.dt)
        n = ctl.n_steps
        w = ctl.control_noise[:, 0, 0] / ctl.dt
        # state x = [y, y_hat, eps_{t-1}, ..., eps_{t-lag}]
        nx = 4 + lag
        mx = np.concatenate([ctl.initial_mean, ctl.initial_mean, np.zeros(lag)])
        cx = np.zeros((nx, nx))
        cx[:2, :2] = cx[:2, 2:4] = cx[2:4, :2] = cx[2:4, 2:4] = ctl.initial_cov
        late = np.linalg.matrix_power(ad, lag) @ bd
        for i in range(n - 1):
            a = np.zeros((nx, nx))
            bvec = np.zeros(nx)
            ku = ctl.K[i]
            a[:2, :2] = ad
            a[:2, 2:4] = bd @ ku
            a[2:4, 2:4] = ad + bd @ ku
            bvec[:2] = bvec[2:4] = (bd @ ctl.k[i][:, None])[:, 0]
            nv = np.zeros(nx)
            nv[:2] = bd[:, 0]
            if not lag:
                nv[2:4] = bd[:, 0]  # no delay: the controller sees the noise at once
            else:
                if i >= lag:
                    a[2:4, 4 + lag - 1] = late[:, 0]
                a[5:, 4 : 4 + lag - 1] = np.eye(lag - 1)
                nv[4] = 1.0
            mx = a @ mx + bvec
            cx = a @ cx @ a.T + w[i] * np.outer(nv, nv)
            assert_allclose(cl.mean[i + 1], mx[:2], rtol=1e-9, atol=1e-12)
            assert_allclose(cl.cov[i + 1], cx[:2, :2], rtol=1e-7, atol=1e-12)


def test_continuous_design_warns_when_its_gains_explode() -> None:
    b = promp.GaussianBasis(8)
    p = promp.ProMP(basis=b, weight_mean=np.zeros(8), weight_cov=np.eye(8) * 0.1, duration=1.0)
    dist = p.condition(0.0, position=[0.0], velocity=[0.0]).trajectory(_grid(0.02))
    with pytest.warns(promp.GainWarning, match=r"explode at \d+ step\(s\) \(0"):
        FeedbackController.from_trajectory(dist, method="continuous", regularization=1e-12)


def test_control_fast_path_equals_the_product_and_never_warns():
    p = promp.ProMP(
        basis=promp.GaussianBasis(6), weight_mean=np.zeros(6), weight_cov=np.eye(6), duration=1.0
    )
    ctl = promp.FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 51)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on any of these
        for y in ([0.1, -0.2], [1e200, 0.0], [1e305, 1e305]):
            state = np.array(y)
            u = ctl.control(5, state)
            assert np.array_equal(u, ctl.K[5] @ state + ctl.k[5])
            assert np.array_equal(u, ctl.control(5, list(y)))  # the validated path agrees
        for y in ([np.inf, 0.0], [np.nan, 0.0], [1e308, 1e308]):
            with pytest.raises(ValueError, match="state"):
                ctl.control(5, np.array(y))
