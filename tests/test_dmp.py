"""Tests for promp.dmp: the DMP baseline with a moving goal, executed on the noisy plant."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import solve_ivp

from promp import plant
from promp.dmp import DEFAULT_ALPHA_X, DMP, DMPSimulation, simulate_dmp

T = 1.0
N_STEPS = 201


def _demo(t: np.ndarray) -> np.ndarray:
    """Two DoFs: minimum jerk plus a bump and a final-velocity ramp; a second, different shape."""
    s = t / T
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    q1 = mj + 0.3 * np.exp(-((t - 0.5) ** 2) / (2 * 0.1**2)) + 0.5 * t**3 / (3 * T**2)
    q2 = 0.5 - 0.8 * mj + 0.2 * np.sin(2 * np.pi * s) * s
    return np.stack([q1, q2], axis=1)


def _demo_velocity(t: np.ndarray) -> np.ndarray:
    """Analytic derivative of :func:`_demo`."""
    s = t / T
    dmj = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    bump = 0.3 * np.exp(-((t - 0.5) ** 2) / (2 * 0.1**2)) * (-(t - 0.5) / 0.1**2)
    v1 = dmj + bump + 0.5 * t**2 / T**2
    v2 = -0.8 * dmj + 0.2 * (2 * np.pi * np.cos(2 * np.pi * s) * s + np.sin(2 * np.pi * s)) / T
    return np.stack([v1, v2], axis=1)


@pytest.fixture(scope="module")
def demo() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, T, N_STEPS)
    return t, _demo(t)


@pytest.fixture(scope="module")
def dmp(demo: tuple[np.ndarray, np.ndarray]) -> DMP:
    t, q = demo
    return DMP.fit(t, q)


# ------------------------------------------------------------------------------------- fitting
@pytest.mark.parametrize("final_velocity", [True, False])
def test_fit_reproduces_demonstration(demo, final_velocity: bool) -> None:
    t, q = demo
    d = DMP.fit(t, q, final_velocity=final_velocity)
    states = d.rollout(t)
    span = np.ptp(q, axis=0)
    rmse = np.sqrt(np.mean((states[:, :2] - q) ** 2, axis=0))
    assert np.all(rmse < 0.005 * span)  # measured ~0.09 % and 0.04 %
    assert_allclose(states[-1, :2], q[-1], atol=1e-3 * span.max())
    v_end = _demo_velocity(t)[-1]
    assert_allclose(states[-1, 2:], v_end, atol=0.02 * np.abs(v_end).max())
    v = _demo_velocity(t)
    assert np.all(np.max(np.abs(states[:, 2:] - v), axis=0) < 0.02 * np.ptp(v, axis=0))  # 1.1 %


def test_fit_attributes(demo) -> None:
    t, q = demo
    d = DMP.fit(t, q, n_basis=12, alpha_z=30.0)
    assert (d.n_dofs, d.n_basis) == (2, 12)
    assert d.weights.shape == (2, 12)
    assert d.duration == pytest.approx(T)
    assert d.tau == d.duration
    assert (d.alpha_z, d.beta_z, d.alpha_x) == (30.0, 7.5, DEFAULT_ALPHA_X)
    assert np.exp(-d.alpha_x) == pytest.approx(0.01)
    assert_array_equal(d.start, q[0])
    assert_array_equal(d.goal, q[-1])
    # Goal velocity by second-order finite differences (edge_order=2): close to the analytic one.
    assert_allclose(d.goal_velocity, _demo_velocity(t)[-1], rtol=1e-3)
    assert_array_equal(DMP.fit(t, q, final_velocity=False).goal_velocity, [0.0, 0.0])
    assert d.stiffness == pytest.approx(30.0 * 7.5 / T**2)
    assert d.damping == pytest.approx(30.0 / T)
    assert d.reference_amplitude is None
    assert_array_equal(d.amplitude, [1.0, 1.0])


def test_fit_with_given_velocities_and_nonuniform_time() -> None:
    # Non-uniform sampling is allowed for learning; exact velocities make the fit at least as good.
    s = np.linspace(0.0, 1.0, 301) ** 1.3
    t = T * s
    q, v = _demo(t), _demo_velocity(t)
    d = DMP.fit(t, q, velocities=v)
    assert_allclose(d.goal_velocity, v[-1], rtol=1e-12)
    assert_allclose(d.start_velocity, v[0], atol=1e-12)
    grid = np.linspace(0.0, T, 401)
    states = d.rollout(grid)
    assert np.max(np.abs(states[:, :2] - _demo(grid))) < 0.005 * np.ptp(q, axis=0).max()


def test_fit_matches_least_squares_brute_force(demo) -> None:
    # Independent: build the design matrix from the documented formulas, solve with lstsq.
    t, q = demo
    k = 8
    d = DMP.fit(t, q, n_basis=k, regularization=0.0)
    ax, az, bz = d.alpha_x, d.alpha_z, d.beta_z
    c = np.exp(-ax * np.arange(k) / (k - 1))
    h = 1.0 / (2.0 * (ax * c / (k - 1)) ** 2)
    assert_allclose(d.centers, c, rtol=1e-14)
    assert_allclose(d.widths, h, rtol=1e-12)
    x = np.exp(-ax * t / T)
    psi = np.exp(-h * (x[:, None] - c) ** 2)
    phi = psi / psi.sum(axis=1, keepdims=True) * x[:, None]
    v = np.gradient(q, t, axis=0, edge_order=2)
    a = np.gradient(v, t, axis=0, edge_order=2)
    g, gd = q[-1], v[-1]
    gm = g - gd * T * np.log(x)[:, None] / ax - gd * T  # Kober's moving goal
    target = T**2 * a - az * (bz * (gm - q) + T * gd - T * v)
    w_ref = np.linalg.lstsq(phi, target, rcond=None)[0].T
    assert_allclose(d.weights, w_ref, rtol=1e-6, atol=1e-6 * np.abs(w_ref).max())


def test_start_equal_goal_is_well_posed() -> None:
    # A movement that returns to its start: the (g - y0) scaling would make it degenerate.
    t = np.linspace(0.0, T, N_STEPS)
    s = t / T
    q = np.stack([0.3 + 0.4 * np.sin(np.pi * s) ** 2, -0.2 + 0.1 * np.sin(2 * np.pi * s)], axis=1)
    d = DMP.fit(t, q, final_velocity=False)
    assert np.all(np.isfinite(d.weights))
    states = d.rollout(t)
    span = np.ptp(q, axis=0)
    assert np.all(np.sqrt(np.mean((states[:, :2] - q) ** 2, axis=0)) < 0.005 * span)
    assert_allclose(states[-1, :2], q[-1], atol=1e-3)
    # The shape survives a goal change (additive forcing term) and the new goal is reached.
    moved = d.with_goal([0.8, 0.3]).rollout(t)
    assert_allclose(moved[-1, :2], [0.8, 0.3], atol=1e-3)
    assert np.max(moved[:, 0]) > 0.8 + 0.1  # the bump is still there
    with pytest.raises(ValueError, match="goal_scaling=True.*degenerate"):
        DMP.fit(t, q, goal_scaling=True)


def test_goal_scaling_classic_formulation(demo) -> None:
    t, q = demo
    d = DMP.fit(t, q, goal_scaling=True)
    fixed = DMP.fit(t, q)
    assert_allclose(d.reference_amplitude, q[-1] - q[0])
    assert_allclose(d.weights, fixed.weights, rtol=1e-12)  # a = 1 on the demonstration
    assert_allclose(d.rollout(t), fixed.rollout(t), rtol=1e-12, atol=1e-12)
    # Doubling g - y0 doubles the forcing term (Ijspeert's amplitude invariance).
    far = d.with_goal(2 * q[-1] - q[0])
    assert_allclose(far.amplitude, [2.0, 2.0])
    assert_allclose(far.forcing(t), 2.0 * d.forcing(t), rtol=1e-12)
    assert_allclose(fixed.with_goal(2 * q[-1] - q[0]).forcing(t), fixed.forcing(t))


# ---------------------------------------------------------------------------------- modulation
@pytest.mark.parametrize("goal_scaling", [False, True])
def test_with_goal_reaches_goal_and_goal_velocity(demo, goal_scaling: bool) -> None:
    t, q = demo
    d = DMP.fit(t, q, goal_scaling=goal_scaling)
    new = d.with_goal([1.5, -1.0], goal_velocity=[0.0, 2.0])
    assert_array_equal(new.goal, [1.5, -1.0])
    assert_array_equal(new.goal_velocity, [0.0, 2.0])
    assert_array_equal(new.start, d.start)
    states = new.rollout(t)
    assert_allclose(states[-1, :2], [1.5, -1.0], atol=1e-3)  # measured < 5.2e-4
    assert_allclose(states[-1, 2:], [0.0, 2.0], atol=0.03)  # measured < 1.4e-2
    assert not np.allclose(states[-1, :2], d.rollout(t)[-1, :2], atol=0.1)


def test_with_goal_start_change(dmp: DMP, demo) -> None:
    t, q = demo
    new = dmp.with_goal(start=[0.3, 0.9])
    assert_array_equal(new.goal, dmp.goal)
    states = new.rollout(t)
    assert_array_equal(states[0, :2], [0.3, 0.9])
    assert_allclose(states[-1, :2], q[-1], atol=1e-3)
    assert_allclose(states[-1, 2:], dmp.goal_velocity, atol=0.03)


def test_with_goal_fixed_amplitude_is_superposition(dmp: DMP, demo) -> None:
    # With a fixed amplitude the DMP is linear in (goal, start): the change of the rollout is the
    # spring-damper's response, independent of the forcing term.
    t, _ = demo
    new = dmp.with_goal([1.4, 0.1], goal_velocity=[0.2, -0.3], start=[0.1, 0.2])
    bare = DMP(
        np.zeros_like(dmp.weights),
        dmp.start,
        dmp.goal,
        dmp.goal_velocity,
        dmp.start_velocity,
        dmp.duration,
    )
    bare_new = bare.with_goal([1.4, 0.1], goal_velocity=[0.2, -0.3], start=[0.1, 0.2])
    assert_allclose(
        new.rollout(t) - dmp.rollout(t), bare_new.rollout(t) - bare.rollout(t), atol=1e-12
    )


def test_with_goal_scalar_broadcast_and_none() -> None:
    d = DMP(np.zeros((3, 4)), np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3), 1.0)
    assert_array_equal(d.with_goal(2.0).goal, [2.0, 2.0, 2.0])
    same = d.with_goal()
    assert same is not d
    assert_array_equal(same.goal, d.goal)


def test_retimed_is_exact_time_scaling(dmp: DMP) -> None:
    t = np.linspace(0.0, T, 301)
    slow = dmp.retimed(2 * T)
    assert slow.duration == 2 * T
    assert_allclose(slow.goal_velocity, dmp.goal_velocity / 2, rtol=1e-15)
    a = dmp.rollout(t)
    b = slow.rollout(2 * t)
    assert_allclose(b[:, :2], a[:, :2], rtol=1e-12, atol=1e-12)
    assert_allclose(b[:, 2:], a[:, 2:] / 2, rtol=1e-12, atol=1e-12)
    assert_allclose(slow.forcing(2 * t), dmp.forcing(t) / 4, rtol=1e-12, atol=1e-12)


@settings(max_examples=15, deadline=None)
@given(factor=st.floats(0.25, 4.0))
def test_retimed_property(factor: float) -> None:
    d = DMP(
        np.random.default_rng(3).normal(0.0, 50.0, (2, 6)),
        [0.0, 1.0],
        [1.0, -1.0],
        [0.5, 0.0],
        [0.0, 0.2],
        0.8,
    )
    t = np.linspace(0.0, 1.2, 121)
    a = d.rollout(t)
    b = d.retimed(0.8 * factor).rollout(t * factor)
    assert_allclose(b[:, :2], a[:, :2], rtol=1e-9, atol=1e-10)
    assert_allclose(b[:, 2:] * factor, a[:, 2:], rtol=1e-9, atol=1e-10)


# -------------------------------------------------------------------------------------- policy
def test_acceleration_formula_and_batch_equals_loop(dmp: DMP) -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(4, 3, 2))
    qd = rng.normal(size=(4, 3, 2))
    tk = 0.37
    batch = dmp.acceleration(tk, q, qd)
    assert batch.shape == (4, 3, 2)
    loop = np.array([[dmp.acceleration(tk, q[i, j], qd[i, j]) for j in range(3)] for i in range(4)])
    assert_allclose(batch, loop, rtol=1e-14)
    gm = dmp.goal + dmp.goal_velocity * (tk - T)
    ref = (dmp.alpha_z * (dmp.beta_z * (gm - q) + T * (dmp.goal_velocity - qd))) / T**2
    ref = ref + dmp.forcing(tk)[0]
    assert_allclose(batch, ref, rtol=1e-12)
    # Broadcasting q against qd.
    assert_allclose(
        dmp.acceleration(tk, q, qd[0, 0]),
        dmp.acceleration(tk, q, np.broadcast_to(qd[0, 0], q.shape)),
        rtol=1e-14,
    )


def test_rollout_matches_solve_ivp() -> None:
    # Independent brute force: Ijspeert's first-order form (y, z = tau dy/dt, x) with the phase
    # integrated as an ODE and Kober's goal g_m = g_m0 - gd tau ln(x) / alpha_x, solved by DOP853.
    t = np.linspace(0.0, T, N_STEPS)
    d = DMP.fit(t, _demo(t), n_basis=15).with_goal(
        [1.2, -0.5], goal_velocity=[0.3, 1.0], start=[0.1, 0.4]
    )
    k, ax, az, bz, tau = d.n_basis, d.alpha_x, d.alpha_z, d.beta_z, d.duration
    c = np.exp(-ax * np.arange(k) / (k - 1))
    h = 1.0 / (2.0 * (ax * c / (k - 1)) ** 2)
    gd = d.goal_velocity
    gm0 = d.goal - gd * tau

    def rhs(_: float, s: np.ndarray) -> np.ndarray:
        y, z, x = s[:2], s[2:4], s[4]
        psi = np.exp(-h * (x - c) ** 2)
        f = x * (d.weights @ psi) / psi.sum()
        gm = gm0 - gd * tau * np.log(x) / ax
        dz = (az * (bz * (gm - y) + tau * gd - z) + f) / tau
        return np.concatenate([z / tau, dz, [-ax * x / tau]])

    t_end = 1.5  # also past the duration, where the goal keeps moving at gd
    t_eval = np.linspace(0.0, t_end, 301)
    y0 = np.concatenate([d.start, tau * d.start_velocity, [1.0]])
    sol = solve_ivp(rhs, (0.0, t_end), y0, t_eval=t_eval, method="DOP853", rtol=1e-11, atol=1e-12)
    ref = np.concatenate([sol.y[:2].T, sol.y[2:4].T / tau], axis=1)
    errors = []
    for n in (1501, 15001):
        states = d.rollout(np.linspace(0.0, t_end, n))[:: (n - 1) // 300]
        errors.append(np.max(np.abs(states - ref), axis=0))
    assert np.all(errors[1][:2] < 1e-4)  # measured 5.6e-5
    assert np.all(errors[1][2:] < 2e-3)  # measured 7.9e-4
    # First-order convergence of the held-acceleration step: 10x smaller dt, ~10x smaller error.
    ratio = errors[0] / errors[1]
    assert np.all((ratio > 8.0) & (ratio < 12.0))


# ---------------------------------------------------------------------------------- simulation
def test_simulate_zero_noise_equals_rollout(dmp: DMP) -> None:
    t = np.linspace(0.0, T, 151)
    sim = simulate_dmp(dmp, t, 3)
    assert isinstance(sim, DMPSimulation)
    assert sim.states.shape == (3, 151, 4)
    assert sim.controls.shape == (3, 150, 2)
    ref = dmp.rollout(t)
    for r in range(3):  # equal to rounding (the batched products may sum in another order)
        assert_allclose(sim.states[r], ref, rtol=1e-13, atol=1e-13)
    assert_array_equal(sim.t, t)
    # Controls are the policy's output at each state.
    policy = [
        dmp.acceleration(tk, sim.states[:, k, :2], sim.states[:, k, 2:])
        for k, tk in enumerate(t[:-1])
    ]
    assert_allclose(sim.controls, np.stack(policy, axis=1), rtol=1e-13, atol=1e-12)


def test_simulate_initial_state(dmp: DMP) -> None:
    t = np.linspace(0.0, T, 101)
    y0 = np.array([[0.0, 0.0, 1.0, 0.0], [0.2, 0.1, 0.0, 0.0]])
    sim = simulate_dmp(dmp, t, 2, initial_state=y0)
    assert_array_equal(sim.states[:, 0], y0)
    assert_allclose(sim.states[1], dmp.rollout(t, initial_state=y0[1]), rtol=1e-13, atol=1e-13)
    one = simulate_dmp(dmp, t, 2, initial_state=y0[0])
    assert_array_equal(one.states[0], one.states[1])
    assert_allclose(sim.states[:, -1, :2], [dmp.goal, dmp.goal], atol=1e-3)


def test_simulate_noise_reproducible_and_applied_through_plant(dmp: DMP) -> None:
    t = np.linspace(0.0, T, 101)
    dt = t[1] - t[0]
    cov = np.array([[0.04, 0.01], [0.01, 0.02]])
    a = simulate_dmp(dmp, t, 500, control_noise=cov, rng=7)
    b = simulate_dmp(dmp, t, 500, control_noise=cov, rng=np.random.default_rng(7))
    assert_array_equal(a.states, b.states)
    c = simulate_dmp(dmp, t, 500, control_noise=cov, rng=8)
    assert not np.allclose(a.states, c.states)
    assert np.all(np.std(a.states[:, -1, :2], axis=0) > 0)
    # Recover the applied noise from the velocity increments; the positions must then follow the
    # exact ZOH step with the same (noisy) acceleration, and eps ~ N(0, Sigma_u / dt).
    y = a.states
    eps = (y[:, 1:, 2:] - y[:, :-1, 2:]) / dt - a.controls
    assert_allclose(plant.step(y[:, :-1], a.controls + eps, dt), y[:, 1:], rtol=1e-10, atol=1e-12)
    emp = np.cov(eps.reshape(-1, 2).T) * dt
    assert_allclose(emp, cov, rtol=0.05, atol=0.002)  # 50000 draws
    assert_allclose(a.controls[:, 0], np.broadcast_to(a.controls[0, 0], (500, 2)))


def test_simulate_moments_match_lyapunov_recursion(dmp: DMP) -> None:
    # The DMP is an affine state feedback with constant gains, so the deviation from the
    # deterministic rollout is a linear Gaussian process whose covariance is exactly
    # P_{k+1} = F P_k F^T + Bd (Sigma_u / dt) Bd^T with F = Ad - Bd [K_p I, K_d I].
    t = np.linspace(0.0, T, 101)
    dt = t[1] - t[0]
    n_rollouts = 4000
    sigma_u = np.array([0.05, 0.01])
    sim = simulate_dmp(dmp, t, n_rollouts, control_noise=sigma_u, rng=11)
    ad, bd = plant.discrete_matrices(2, dt)
    gain = np.hstack([dmp.stiffness * np.eye(2), dmp.damping * np.eye(2)])
    f = ad - bd @ gain
    p = np.zeros((4, 4))
    var = [np.zeros(4)]
    for _ in range(t.size - 1):
        p = f @ p @ f.T + bd @ np.diag(sigma_u / dt) @ bd.T
        var.append(np.diag(p).copy())
    std_ref = np.sqrt(np.array(var))
    std_emp = np.std(sim.states, axis=0)
    assert_allclose(std_emp[10:], std_ref[10:], rtol=0.08)  # sampling error ~1.1 %
    mean_err = np.abs(np.mean(sim.states, axis=0) - dmp.rollout(t))
    assert np.all(mean_err[1:] < 5 * std_ref[1:] / np.sqrt(n_rollouts))
    # Stationary position variance of the PD loop, sigma_u / (2 K_p K_d), reached by t = T.
    assert_allclose(std_ref[-1, :2], np.sqrt(sigma_u / (2 * dmp.stiffness * dmp.damping)), rtol=0.1)


def test_variance_does_not_depend_on_the_movement(dmp: DMP) -> None:
    # The seed's point (Fig. 2c): a DMP can follow a mean but cannot shape its variance. The
    # deviations from the deterministic rollout are identical for any weights, goal and start.
    t = np.linspace(0.0, T, 101)
    other = DMP(
        np.random.default_rng(1).normal(0.0, 100.0, (2, 9)),
        [1.0, 1.0],
        [-1.0, 2.0],
        [0.0, -3.0],
        [0.0, 0.0],
        T,
    )
    a = simulate_dmp(dmp, t, 50, control_noise=0.03, rng=5)
    b = simulate_dmp(other, t, 50, control_noise=0.03, rng=5)
    assert_allclose(a.states - dmp.rollout(t), b.states - other.rollout(t), atol=1e-10)


def test_control_noise_forms_agree(dmp: DMP) -> None:
    t = np.linspace(0.0, T, 51)
    s1 = simulate_dmp(dmp, t, 20, control_noise=0.02, rng=3)
    s2 = simulate_dmp(dmp, t, 20, control_noise=[0.02, 0.02], rng=3)
    s3 = simulate_dmp(dmp, t, 20, control_noise=0.02 * np.eye(2), rng=3)
    assert_allclose(s1.states, s2.states, rtol=1e-14)
    assert_allclose(np.cov(s1.states[:, -1].T), np.cov(s3.states[:, -1].T), rtol=0.6)
    # A singular PSD covariance (fully correlated noise) is accepted.
    s4 = simulate_dmp(dmp, t, 20, control_noise=[[0.02, 0.02], [0.02, 0.02]], rng=3)
    dev = s4.states[:, -1, :2] - dmp.rollout(t)[-1, :2]
    assert_allclose(dev[:, 0], dev[:, 1], rtol=1e-9, atol=1e-13)


# ------------------------------------------------------------------------------- immutability
def test_inputs_not_mutated_and_values_read_only(demo) -> None:
    t, q = demo
    t_in, q_in, v_in = t.copy(), q.copy(), _demo_velocity(t)
    v_copy = v_in.copy()
    d = DMP.fit(t_in, q_in, velocities=v_in)
    assert_array_equal(t_in, t)
    assert_array_equal(q_in, q)
    assert_array_equal(v_in, v_copy)
    q_in[0, 0] = 99.0  # the DMP keeps its own copy
    assert d.start[0] == q[0, 0]
    for name in ("weights", "start", "goal", "goal_velocity", "start_velocity"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(d, name)[0] = 1.0
    with pytest.raises(AttributeError):
        d.duration = 2.0  # type: ignore[misc]
    goal = np.array([1.0, 2.0])
    new = d.with_goal(goal)
    goal[0] = 5.0
    assert new.goal[0] == 1.0
    grid = np.linspace(0.0, T, 51)
    grid_copy = grid.copy()
    y0 = np.zeros(4)
    qs, qds = np.ones((3, 2)), np.zeros((3, 2))
    d.acceleration(0.1, qs, qds)
    sim = simulate_dmp(d, grid, 2, control_noise=np.array([0.1, 0.2]), initial_state=y0, rng=0)
    assert_array_equal(grid, grid_copy)
    assert_array_equal(y0, np.zeros(4))
    assert_array_equal(qs, np.ones((3, 2)))
    assert_array_equal(qds, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="read-only"):
        sim.states[0, 0, 0] = 1.0


# ---------------------------------------------------------------------------------- validation
def _args(**kw):
    base = dict(
        weights=np.zeros((2, 3)),
        start=[0.0, 0.0],
        goal=[1.0, 1.0],
        goal_velocity=[0.0, 0.0],
        start_velocity=[0.0, 0.0],
        duration=1.0,
    )
    base.update(kw)
    return base


@pytest.mark.parametrize(
    ("kw", "exc", "match"),
    [
        (dict(weights=np.zeros(3)), ValueError, "`weights` must be 2-dimensional"),
        (dict(weights=[[np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]]), ValueError, "`weights` must be fin"),
        (dict(start=[0.0, 0.0, 0.0]), ValueError, r"`start` must be a scalar or have shape \(2,\)"),
        (dict(goal="a"), TypeError, "`goal` must be an array"),
        (dict(goal_velocity=[np.inf, 0.0]), ValueError, "`goal_velocity` must be finite"),
        (dict(duration=0.0), ValueError, "`duration` must be > 0"),
        (dict(alpha_z=-1.0), ValueError, "`alpha_z` must be > 0"),
        (dict(beta_z=0.0), ValueError, "`beta_z` must be > 0"),
        (dict(alpha_x="x"), TypeError, "`alpha_x` must be a real number"),
        (dict(reference_amplitude=[1.0, 0.0]), ValueError, "`reference_amplitude` must be non-z"),
        (dict(reference_amplitude=[1.0]), ValueError, "`reference_amplitude` must be a scalar"),
    ],
)
def test_constructor_validation(kw, exc, match) -> None:
    with pytest.raises(exc, match=match):
        DMP(**_args(**kw))


@pytest.mark.parametrize(
    ("args", "kw", "exc", "match"),
    [
        (("t_rev", "q"), {}, ValueError, "`t` must be strictly increasing"),
        (("t2", "q2"), {}, ValueError, "`t` must have at least 3 time points"),
        (("t", "q1d"), {}, ValueError, "`positions` must be 2-dimensional"),
        (("t", "q_short"), {}, ValueError, "`positions` must have shape .* to match `t`"),
        (("t", "q_nan"), {}, ValueError, "`positions` must be finite"),
        (("t_nan", "q"), {}, ValueError, "`t` must be finite"),
        (("t", "q"), dict(velocities=np.zeros((5, 1))), ValueError, "`velocities` must have sh"),
        (("t", "q"), dict(n_basis=0), ValueError, "`n_basis` must be >= 1"),
        (("t", "q"), dict(n_basis=2.5), TypeError, "`n_basis` must be an integer"),
        (("t", "q"), dict(alpha_z=0.0), ValueError, "`alpha_z` must be > 0"),
        (("t", "q"), dict(beta_z=-1.0), ValueError, "`beta_z` must be > 0"),
        (("t", "q"), dict(alpha_x=0.0), ValueError, "`alpha_x` must be > 0"),
        (("t", "q"), dict(regularization=-1e-3), ValueError, "`regularization` must be >= 0"),
        (("t", "q"), dict(final_velocity=1), TypeError, "`final_velocity` must be a bool"),
        (("t", "q"), dict(goal_scaling="yes"), TypeError, "`goal_scaling` must be a bool"),
        (("t5", "q5"), dict(n_basis=30, regularization=0.0), ValueError, "increase `regulariz"),
    ],
)
def test_fit_validation(args, kw, exc, match) -> None:
    t = np.linspace(0.0, 1.0, 20)
    arrays = {
        "t": t,
        "t_rev": t[::-1],
        "t_nan": np.where(t == t[3], np.nan, t),
        "t2": t[:2],
        "t5": t[:5],
        "q": np.c_[t, t**2],
        "q2": np.zeros((2, 1)),
        "q5": np.c_[t[:5] ** 2],
        "q1d": t**2,
        "q_short": np.zeros((19, 2)),
        "q_nan": np.c_[t, np.where(t == t[7], np.nan, t)],
    }
    with pytest.raises(exc, match=match):
        DMP.fit(arrays[args[0]], arrays[args[1]], **kw)


def test_modulation_validation(dmp: DMP) -> None:
    with pytest.raises(ValueError, match=r"`goal` must be a scalar or have shape \(2,\)"):
        dmp.with_goal([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="`goal_velocity` must be finite"):
        dmp.with_goal(goal_velocity=[np.nan, 0.0])
    with pytest.raises(ValueError, match="`start` must be 0 or 1-dimensional"):
        dmp.with_goal(start=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="`duration` must be > 0"):
        dmp.retimed(0.0)
    with pytest.raises(ValueError, match="`duration` must be > 0"):
        dmp.retimed(-1.0)
    with pytest.raises(TypeError, match="`duration` must be a real number"):
        dmp.retimed(None)  # type: ignore[arg-type]


def test_acceleration_validation(dmp: DMP) -> None:
    with pytest.raises(TypeError, match="`t` must be a real number"):
        dmp.acceleration(np.array([0.1, 0.2]), np.zeros(2), np.zeros(2))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`t` must be finite"):
        dmp.acceleration(np.nan, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 2\)"):
        dmp.acceleration(0.1, np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 2\)"):
        dmp.acceleration(0.1, 0.0, np.zeros(2))
    with pytest.raises(ValueError, match=r"`qd` must have shape \(\.\.\., 2\)"):
        dmp.acceleration(0.1, np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="`q` and `qd` must broadcast together"):
        dmp.acceleration(0.1, np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="`qd` must be finite"):
        dmp.acceleration(0.1, np.zeros(2), [np.nan, 0.0])


def test_simulate_validation(dmp: DMP) -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(TypeError, match="`dmp` must be a DMP"):
        simulate_dmp("dmp", t, 2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`t` must be uniformly spaced"):
        simulate_dmp(dmp, t**2, 2)
    with pytest.raises(ValueError, match="`t` must be uniformly spaced"):
        dmp.rollout(t**2)
    with pytest.raises(ValueError, match="`t` must have at least 2 time points"):
        dmp.rollout([0.0])
    with pytest.raises(ValueError, match="`t` must be strictly increasing"):
        dmp.rollout(t[::-1])
    with pytest.raises(ValueError, match="`t` must be finite"):
        dmp.rollout(np.r_[t, np.nan])
    with pytest.raises(ValueError, match="`n_rollouts` must be >= 1"):
        simulate_dmp(dmp, t, 0)
    with pytest.raises(TypeError, match="`n_rollouts` must be an integer"):
        simulate_dmp(dmp, t, 2.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`control_noise` variances must be >= 0"):
        simulate_dmp(dmp, t, 2, control_noise=-0.1)
    with pytest.raises(ValueError, match="`control_noise` variances must be >= 0"):
        simulate_dmp(dmp, t, 2, control_noise=[0.1, -0.1])
    with pytest.raises(ValueError, match=r"`control_noise` must be a scalar, shape \(2,\)"):
        simulate_dmp(dmp, t, 2, control_noise=[0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match=r"`control_noise` must have shape \(2, 2\)"):
        simulate_dmp(dmp, t, 2, control_noise=np.eye(3))
    with pytest.raises(ValueError, match="`control_noise` must be positive semi-definite"):
        simulate_dmp(dmp, t, 2, control_noise=[[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="`control_noise` must be symmetric"):
        simulate_dmp(dmp, t, 2, control_noise=[[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match="`control_noise` must be finite"):
        simulate_dmp(dmp, t, 2, control_noise=np.nan)
    with pytest.raises(ValueError, match="`control_noise` must be 0 or 1 or 2-dimensional"):
        simulate_dmp(dmp, t, 2, control_noise=np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match=r"`initial_state` must have shape \(4,\) or \(2, 4\)"):
        simulate_dmp(dmp, t, 2, initial_state=np.zeros(2))
    with pytest.raises(ValueError, match=r"`initial_state` must have shape \(4,\) or \(2, 4\)"):
        simulate_dmp(dmp, t, 2, initial_state=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="`initial_state` must be finite"):
        simulate_dmp(dmp, t, 2, initial_state=[np.nan, 0, 0, 0])
    with pytest.raises(TypeError, match="`rng` must be"):
        simulate_dmp(dmp, t, 2, rng="seed")  # type: ignore[arg-type]


# ------------------------------------------------------------------- the DMP as a controller
def test_as_controller_is_the_acceleration_on_the_grid(dmp: DMP) -> None:
    t = np.linspace(0.0, 1.2, 61)
    ctl = dmp.as_controller(t)
    assert ctl.n_steps == 61 and ctl.dmp is dmp
    assert_allclose(ctl.dt, 0.02, rtol=1e-12)
    assert_array_equal(ctl.t, t)
    assert not ctl.t.flags.writeable
    rng = np.random.default_rng(1)
    y = rng.normal(size=(5, 4))
    for k in (0, 17, 60):
        ref = dmp.acceleration(t[k], y[:, :2], y[:, 2:])
        assert_allclose(ctl(k, y), ref, rtol=1e-13, atol=1e-12)
        assert_allclose(ctl(k, y[0]), ref[0], rtol=1e-13, atol=1e-12)  # one state, as on the arm


def test_as_controller_on_the_plant_loop_equals_simulate_dmp(dmp: DMP) -> None:
    t = np.linspace(0.0, 1.0, 101)
    sigma_u = np.array([[0.2, 0.05], [0.05, 0.1]])
    sim = simulate_dmp(dmp, t, 6, control_noise=sigma_u, rng=3)
    y0 = np.broadcast_to(np.concatenate([dmp.start, dmp.start_velocity]), (6, 4))
    w, v = np.linalg.eigh(sigma_u)
    run = plant.simulate_policy(
        dmp.as_controller(t), y0, 100, 0.01, noise_factor=v * np.sqrt(w) / np.sqrt(0.01), rng=3
    )
    assert_allclose(run.states, sim.states, rtol=1e-12, atol=1e-12)
    assert_allclose(run.controls, sim.controls, rtol=1e-12, atol=1e-12)


def test_as_controller_validation(dmp: DMP) -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="`t` must be uniformly spaced"):
        dmp.as_controller(t**2)
    with pytest.raises(ValueError, match="`t` must have at least 2 time points"):
        dmp.as_controller([0.0])
    # K_p = 156 1/s^2, K_d = 25 1/s: a 0.2 s step makes the sampled loop unstable
    with pytest.raises(ValueError, match="too coarse for this DMP"):
        dmp.as_controller(np.linspace(0.0, 1.0, 6))
    with pytest.raises(ValueError, match="too coarse for this DMP"):
        simulate_dmp(dmp, np.linspace(0.0, 1.0, 6), 2)
