"""Tests for promp.plant: the double integrator and its one closed-loop simulation."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from promp import plant


def _explicit_loop(policy, y0, n_steps, dt, factors, z):
    """The plant written out with the discrete matrices, one rollout at a time, noise given."""
    d = y0.shape[1] // 2
    ad, bd = plant.discrete_matrices(d, dt)
    states = np.empty((y0.shape[0], n_steps + 1, 2 * d))
    controls = np.empty((y0.shape[0], n_steps, d))
    for r in range(y0.shape[0]):
        y = y0[r].copy()
        states[r, 0] = y
        for k in range(n_steps):
            u = np.asarray(policy(k, y[None]))[0]
            controls[r, k] = u
            y = ad @ y + bd @ (u + factors[k] @ z[k, r])
            states[r, k + 1] = y
    return states, controls


def test_matches_the_explicit_loop_with_time_varying_gains_and_noise() -> None:
    rng = np.random.default_rng(0)
    d, n, nr, dt = 2, 30, 4, 0.02
    gains = rng.normal(size=(n, d, 2 * d))
    ff = rng.normal(size=(n, d))
    factors = np.tril(rng.normal(size=(n, d, d)))

    def policy(k, y):
        return y @ gains[k].T + ff[k]

    y0 = rng.normal(size=(nr, 2 * d))
    run = plant.simulate_policy(policy, y0, n, dt, noise_factor=factors, rng=5)
    z = np.random.default_rng(5).standard_normal((n, nr, d))  # one (nr, d) draw per step
    states, controls = _explicit_loop(policy, y0, n, dt, factors, z)
    assert_allclose(run.states, states, rtol=1e-12, atol=1e-12)
    assert_allclose(run.controls, controls, rtol=1e-12, atol=1e-12)
    noise = np.einsum("kde,kre->rkd", factors, z)
    assert_allclose(run.applied - run.controls, noise, rtol=1e-12, atol=1e-12)
    # without the policy's own outputs: one buffer, the applied accelerations, same states
    lean = plant.simulate_policy(
        policy, y0, n, dt, noise_factor=factors, rng=5, keep_controls=False
    )
    assert lean.controls is lean.applied
    assert_array_equal(lean.states, run.states)
    assert_array_equal(lean.applied, run.applied)
    with pytest.raises(TypeError, match="keep_controls"):
        plant.simulate_policy(policy, y0, n, dt, keep_controls="no")


def test_constant_noise_factor_equals_the_per_step_one() -> None:
    d, n = 1, 12
    fac = np.array([[0.7]])

    def policy(k, y):
        return -3.0 * y[:, :1]

    y0 = np.ones((3, 2))
    a = plant.simulate_policy(policy, y0, n, 0.1, noise_factor=fac, rng=1)
    b = plant.simulate_policy(policy, y0, n, 0.1, noise_factor=np.repeat(fac[None], n, 0), rng=1)
    assert_array_equal(a.states, b.states)
    assert a.states.shape == (3, n + 1, 2 * d)


def test_steps_like_plant_step() -> None:
    # The loop's update Ad y + Bd u is the map of `step`, to rounding.
    rng = np.random.default_rng(3)
    u = rng.normal(size=(20, 5, 3))
    y0 = rng.normal(size=(5, 6))
    run = plant.simulate_policy(lambda k, y: u[k], y0, 20, 0.013)
    y = y0
    for k in range(20):
        y = plant.step(y, u[k], 0.013)
        assert_allclose(run.states[:, k + 1], y, rtol=1e-13, atol=1e-13)


def test_noise_has_the_wiener_covariance_monte_carlo() -> None:
    # One step from rest with zero control: qd_1 = dt eps, eps ~ N(0, Sigma_u / dt), so
    # Cov(qd_1) = Sigma_u dt and Cov(q_1) = Sigma_u dt^3 / 4.
    sigma_u = np.array([[2.0, 0.6], [0.6, 1.0]])
    dt, nr = 0.05, 200_000
    fac = np.linalg.cholesky(sigma_u / dt)
    run = plant.simulate_policy(lambda k, y: 0.0, np.zeros((nr, 4)), 1, dt, noise_factor=fac, rng=2)
    y1 = run.states[:, 1]
    assert_allclose(np.cov(y1[:, 2:].T), sigma_u * dt, rtol=0.02)
    assert_allclose(np.cov(y1[:, :2].T), sigma_u * dt**3 / 4, rtol=0.02)
    assert_allclose(run.controls, 0.0)


def test_a_stateful_policy_with_a_measurement_delay() -> None:
    # The policy keeps its own buffer and acts on the state two steps old: the run equals the
    # explicit delayed recursion.
    n, dt, delay = 50, 0.01, 2
    buffer: list[np.ndarray] = []

    def delayed(k, y):
        buffer.append(y.copy())
        seen = buffer[max(k - delay, 0)]
        return -40.0 * (seen[:, :1] - 1.0) - 12.0 * seen[:, 1:]

    run = plant.simulate_policy(delayed, np.zeros((2, 2)), n, dt, noise_factor=[[0.3]], rng=4)
    z = np.random.default_rng(4).standard_normal((n, 2, 1))
    ys = [np.zeros((2, 2))]
    for k in range(n):
        seen = ys[max(k - delay, 0)]
        u = -40.0 * (seen[:, :1] - 1.0) - 12.0 * seen[:, 1:] + 0.3 * z[k]
        ys.append(plant.step(ys[-1], u, dt))
    assert_allclose(run.states, np.stack(ys, axis=1), rtol=1e-12, atol=1e-12)
    assert len(buffer) == n  # called once per step


def test_outputs_and_the_policys_view_are_read_only_and_no_noise_means_no_draws() -> None:
    seen_flags = []

    def policy(k, y):
        seen_flags.append(y.flags.writeable)
        return np.zeros(1)  # broadcast to every rollout

    gen = np.random.default_rng(0)
    before = gen.bit_generator.state
    y0 = np.array([[1.0, 0.0], [2.0, 0.0]])
    run = plant.simulate_policy(policy, y0, 3, 0.1, rng=gen)
    assert gen.bit_generator.state == before
    assert not any(seen_flags)
    assert run.applied is run.controls
    for a in (run.states, run.controls):
        assert not a.flags.writeable
    assert_array_equal(run.states[:, -1, 0], [1.0, 2.0])
    assert y0.flags.writeable and y0[0, 0] == 1.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"policy": 3}, TypeError, "`policy` must be callable"),
        ({"initial_state": np.zeros(2)}, ValueError, "`initial_state` must be 2-dimensional"),
        ({"initial_state": np.zeros((2, 3))}, ValueError, "must have 2 n_dofs columns"),
        ({"n_steps": 0}, ValueError, "`n_steps` must be >= 1"),
        ({"n_steps": 2.5}, TypeError, "`n_steps` must be an integer"),
        ({"dt": 0.0}, ValueError, "`dt` must be > 0"),
        ({"noise_factor": np.eye(2)}, ValueError, r"`noise_factor` must have shape \(1, 1\)"),
        ({"noise_factor": np.ones((4, 1, 1))}, ValueError, r"or \(3, 1, 1\)"),
        ({"noise_factor": [[np.nan]]}, ValueError, "`noise_factor` must be finite"),
        ({"noise_factor": [[1.0]], "rng": "x"}, TypeError, "`rng` must be"),
        ({"policy": lambda k, y: np.zeros((3, 1))}, ValueError, r"shape \(2, 1\).*at step 0"),
    ],
)
def test_validation(kwargs, error, match) -> None:
    args = {
        "policy": lambda k, y: np.zeros(1),
        "initial_state": np.zeros((2, 2)),
        "n_steps": 3,
        "dt": 0.1,
    }
    args.update(kwargs)
    with pytest.raises(error, match=match):
        plant.simulate_policy(**args)


def test_matrices_and_step() -> None:
    a, b = plant.continuous_matrices(2)
    ad, bd = plant.discrete_matrices(2, 0.1)
    # exact ZOH: Ad = expm(A dt), Bd = int_0^dt expm(A s) ds B (A is nilpotent: A^2 = 0)
    assert_allclose(ad, np.eye(4) + 0.1 * a, atol=1e-15)
    assert_allclose(bd, (0.1 * np.eye(4) + 0.005 * a) @ b, atol=1e-15)
    y, u = np.array([1.0, 2.0, 3.0, 4.0]), np.array([5.0, 6.0])
    assert_allclose(plant.step(y, u, 0.1), ad @ y + bd @ u, rtol=1e-15)


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("keep", [False, True])
def test_a_linear_policy_runs_fused_like_the_same_law_called(noise, keep) -> None:
    # The fused closed-loop step [u; y'] = [K; Ad + Bd K] y + [e; Bd e] is the called loop's
    # map to rounding, with the same draws; a LinearPolicy longer than the run is cut.
    rng = np.random.default_rng(7)
    d, n, nr, dt = 3, 40, 5, 0.02
    gains = 0.3 * rng.normal(size=(n + 2, d, 2 * d))
    ff = rng.normal(size=(n + 2, d))
    factors = np.tril(rng.normal(size=(n, d, d))) if noise else None
    y0 = rng.normal(size=(nr, 2 * d))
    law = plant.LinearPolicy(gains, ff)
    args = {"noise_factor": factors, "rng": 11, "keep_controls": keep}
    fused = plant.simulate_policy(law, y0, n, dt, **args)
    called = plant.simulate_policy(lambda k, y: law(k, y), y0, n, dt, **args)
    for name in ("states", "controls", "applied"):
        assert_allclose(getattr(fused, name), getattr(called, name), rtol=1e-11, atol=1e-11)
        assert not getattr(fused, name).flags.writeable
    assert (fused.controls is fused.applied) == (not (keep and noise))
    law_out = np.einsum("kde,rke->rkd", gains[:n], fused.states[:, :-1]) + ff[:n]
    if keep or not noise:  # the law's own outputs, noise-free
        assert_allclose(fused.controls, law_out, rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: plant.LinearPolicy(np.zeros((3, 1, 3)), np.zeros((3, 1))), "2 n_dofs"),
        (lambda: plant.LinearPolicy(np.zeros((3, 1, 2)), np.zeros((2, 1))), "`offset` must"),
        (lambda: plant.LinearPolicy(np.zeros((3, 2)), np.zeros((3, 1))), "`gain` must be 3"),
        (lambda: plant.LinearPolicy(np.full((3, 1, 2), np.nan), np.zeros((3, 1))), "finite"),
    ],
)
def test_linear_policy_validation(make, match) -> None:
    with pytest.raises(ValueError, match=match):
        make()


def test_a_linear_policy_must_cover_the_run() -> None:
    law = plant.LinearPolicy(np.zeros((2, 1, 2)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="at least 3 steps and 1 DoFs"):
        plant.simulate_policy(law, np.zeros((2, 2)), 3, 0.1)
    with pytest.raises(ValueError, match="at least 2 steps and 2 DoFs"):
        plant.simulate_policy(law, np.zeros((2, 4)), 2, 0.1)
