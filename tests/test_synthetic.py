"""Tests for the synthetic generators of promp.datasets (optimal control and rhythmic)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from promp.datasets import (
    Demonstrations,
    ViaPointTasks,
    rhythmic_demos,
    target_demos,
    two_via_point_tasks,
    via_point_demos,
)

# ----------------------------------------------------------------------------------------------
# Independent brute force: the deterministic problem as one least-squares problem in all controls.


def _zoh(n_dofs: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(n_dofs))
    b = np.kron(np.array([[0.5 * dt * dt], [dt]]), np.eye(n_dofs))
    return a, b


def _brute_force_controls(
    *,
    n_dofs: int,
    dt: float,
    n_steps: int,
    x0: np.ndarray,
    via: list[tuple[int, np.ndarray]],
    goal: np.ndarray | None,
    via_weight: float,
    goal_weight: float,
    final_velocity_weight: float,
    control_cost: float,
) -> np.ndarray:
    """Minimise the cost over the stacked controls U = [u_0; ...; u_{N-1}] by least squares."""
    a, b = _zoh(n_dofs, dt)
    n_x, n_u = 2 * n_dofs, n_steps * n_dofs
    # x_k = a^k x0 + M_k U
    maps, free = [np.zeros((n_x, n_u))], [x0]
    for k in range(n_steps):
        m = a @ maps[-1]
        m[:, k * n_dofs : (k + 1) * n_dofs] += b
        maps.append(m)
        free.append(a @ free[-1])
    rows, rhs = [], []
    pos = slice(0, n_dofs)
    vel = slice(n_dofs, 2 * n_dofs)
    for k, r in via:
        rows.append(np.sqrt(via_weight) * maps[k][pos])
        rhs.append(np.sqrt(via_weight) * (r - free[k][pos]))
    if goal is not None:
        rows.append(np.sqrt(goal_weight) * maps[n_steps][pos])
        rhs.append(np.sqrt(goal_weight) * (goal - free[n_steps][pos]))
    rows.append(np.sqrt(final_velocity_weight) * maps[n_steps][vel])
    rhs.append(-np.sqrt(final_velocity_weight) * free[n_steps][vel])
    rows.append(np.sqrt(control_cost * dt) * np.eye(n_u))
    rhs.append(np.zeros(n_u))
    sol = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    return sol.reshape(n_steps, n_dofs)


WEIGHTS = {
    "via_weight": 300.0,
    "goal_weight": 80.0,
    "final_velocity_weight": 5.0,
    "control_cost": 0.02,
}


def test_lqr_matches_brute_force_quadratic_program() -> None:
    dt, n_steps = 0.1, 6
    via = [(0.2, np.array([0.7, -0.3])), (0.4, np.array([-0.2, 0.5]))]
    goal = np.array([0.3, 0.1])
    start = np.array([0.25, -0.4])
    demos = via_point_demos(
        1,
        via_points=via,
        goal=goal,
        duration=0.6,
        dt=dt,
        n_dofs=2,
        start=start,
        control_noise=0.0,
        **WEIGHTS,
        rng=0,
    )
    expected = _brute_force_controls(
        n_dofs=2,
        dt=dt,
        n_steps=n_steps,
        x0=np.concatenate([start, [0.0, 0.0]]),
        via=[(2, via[0][1]), (4, via[1][1])],
        goal=goal,
        **WEIGHTS,
    )
    assert np.abs(expected).max() > 1.0  # a non-trivial problem
    assert_allclose(demos.controls[0], expected, rtol=1e-7, atol=1e-9)
    # The states are the plant's response to those controls.
    a, b = _zoh(2, dt)
    x = np.concatenate([start, [0.0, 0.0]])
    for k in range(n_steps):
        x = a @ x + b @ expected[k]
        assert_allclose(demos.positions[0][k + 1], x[:2], rtol=1e-7, atol=1e-9)
        assert_allclose(demos.velocities[0][k + 1], x[2:], rtol=1e-7, atol=1e-9)


def test_lqr_feedback_is_optimal_from_every_start_state() -> None:
    # Random start states: the same gains must give the optimal open-loop controls for each.
    dt, n_steps = 0.1, 5
    demos = via_point_demos(
        3,
        via_points=[(0.3, 1.0)],
        goal=-0.5,
        duration=0.5,
        dt=dt,
        start=0.2,
        start_std=0.5,
        start_velocity_std=1.0,
        control_noise=0.0,
        **WEIGHTS,
        rng=3,
    )
    for i in range(3):
        x0 = np.array([demos.positions[i][0, 0], demos.velocities[i][0, 0]])
        expected = _brute_force_controls(
            n_dofs=1,
            dt=dt,
            n_steps=n_steps,
            x0=x0,
            via=[(3, np.array([1.0]))],
            goal=np.array([-0.5]),
            **WEIGHTS,
        )
        assert_allclose(demos.controls[i], expected, rtol=1e-7, atol=1e-9)
    assert np.ptp([d[0, 0] for d in demos.positions]) > 0.1


def test_target_demos_match_brute_force_per_target() -> None:
    targets = np.array([-1.0, 0.4])
    dt = 0.1
    demos = target_demos(
        targets,
        n_per_target=2,
        via_time=0.3,
        via_offset=0.8,
        via_target_gain=0.5,
        duration=0.5,
        dt=dt,
        start=0.1,
        control_noise=0.0,
        **WEIGHTS,
        rng=0,
    )
    assert demos.n_demos == 4
    for i in range(4):
        g = targets[i // 2]
        via_pos = 0.1 + 0.8 + 0.5 * (g - 0.1)
        assert_allclose(demos.via_positions[i], [[via_pos]], rtol=1e-12)
        assert_allclose(demos.targets[i], [g], rtol=1e-12)
        expected = _brute_force_controls(
            n_dofs=1,
            dt=dt,
            n_steps=5,
            x0=np.array([0.1, 0.0]),
            via=[(3, np.array([via_pos]))],
            goal=np.array([g]),
            **WEIGHTS,
        )
        assert_allclose(demos.controls[i], expected, rtol=1e-7, atol=1e-9)


# ----------------------------------------------------------------------------------------------
# via_point_demos: behaviour


def test_zero_noise_passes_via_points_and_goal() -> None:
    demos = via_point_demos(1, control_noise=0.0, rng=0)
    q = demos.positions[0][:, 0]
    assert_allclose(demos.via_times, [0.3, 0.65], rtol=1e-12)
    assert_allclose(q[[30, 65]], [1.0, -0.5], atol=2e-3)
    assert_allclose(q[-1], 0.5, atol=2e-3)
    assert abs(demos.velocities[0][-1, 0]) < 0.05
    assert q[0] == 0.0


def test_noise_variability_small_at_via_points_large_between() -> None:
    demos = via_point_demos(400, rng=1)
    q = np.stack(demos.positions)[:, :, 0]
    std = q.std(axis=0)
    at_via = std[[30, 65]]
    between = std[[15, 48, 83]]
    assert np.all(at_via < 0.015)
    assert np.all(between > 0.06)
    assert at_via.max() * 5.0 < between.min()
    # Certainty equivalence: the mean follows the noise-free trajectory.
    clean = via_point_demos(1, control_noise=0.0).positions[0][:, 0]
    sem = std / np.sqrt(q.shape[0])
    assert np.all(np.abs(q.mean(axis=0) - clean) < 4.5 * sem + 1e-12)


def test_control_noise_convention_open_loop() -> None:
    # Vanishing state costs and a huge control cost: u ~ 0, so the state is the integrated noise
    # eps ~ N(0, Sigma_u / dt): Var qd(T) = Sigma_u T, Var q(T) = Sigma_u dt^3 sum (m + 1/2)^2.
    sigma_u, dt, n_steps = 0.5, 0.02, 25
    demos = via_point_demos(
        4000,
        via_points=[(0.1, 0.0)],
        goal=None,
        duration=dt * n_steps,
        dt=dt,
        control_noise=sigma_u,
        via_weight=1e-12,
        final_velocity_weight=0.0,
        control_cost=1e12,
        rng=2,
    )
    assert np.abs(np.stack(demos.controls)).max() < 1e-6
    qd = np.stack(demos.velocities)[:, -1, 0]
    q = np.stack(demos.positions)[:, -1, 0]
    var_q = sigma_u * dt**3 * np.sum((np.arange(n_steps) + 0.5) ** 2)
    assert_allclose(qd.var(), sigma_u * dt * n_steps, rtol=0.08)
    assert_allclose(q.var(), var_q, rtol=0.08)


def test_start_spread_shrinks_at_via_point() -> None:
    demos = via_point_demos(200, control_noise=0.0, start_std=0.3, start_velocity_std=0.5, rng=4)
    q = np.stack(demos.positions)[:, :, 0]
    assert_allclose(q[:, 0].std(), 0.3, rtol=0.15)
    assert_allclose(np.stack(demos.velocities)[:, 0, 0].std(), 0.5, rtol=0.15)
    assert q[:, 30].std() < 0.01 * q[:, 0].std()


def test_multi_dof_correlated_noise_and_via_positions() -> None:
    cov = np.array([[2.0, 1.5], [1.5, 2.0]])
    demos = via_point_demos(
        300, via_points=[(0.5, [0.5, -0.5])], goal=[0.0, 1.0], n_dofs=2, control_noise=cov, rng=5
    )
    assert demos.n_dofs == 2
    assert_allclose(demos.control_noise, cov, rtol=0)
    assert demos.via_positions.shape == (300, 1, 2)
    q = np.stack(demos.positions)
    assert_allclose(q[:, 50].mean(axis=0), [0.5, -0.5], atol=0.01)
    mid = q[:, 25]
    corr = np.corrcoef(mid.T)[0, 1]
    assert corr > 0.5  # the correlated noise shows in the between-via spread


def test_control_effort_is_returned() -> None:
    demos = via_point_demos(5, rng=0)
    u = np.stack(demos.controls)
    assert u.shape == (5, 100, 1)
    # The recorded controls reproduce the velocities up to the noise: the noise-free rerun.
    clean = via_point_demos(1, control_noise=0.0)
    vel = np.concatenate([[0.0], np.cumsum(clean.controls[0][:, 0]) * 0.01])
    assert_allclose(clean.velocities[0][:, 0], vel, rtol=1e-10, atol=1e-12)


def test_via_time_snapped_to_grid() -> None:
    demos = via_point_demos(1, via_points=[(0.333, 0.4)], control_noise=0.0)
    assert_allclose(demos.via_times, [0.33], rtol=1e-12)


# ----------------------------------------------------------------------------------------------
# target_demos, two_via_point_tasks


def test_target_demos_reach_targets_with_shared_shape() -> None:
    targets = np.linspace(-1.0, 1.0, 5)
    demos = target_demos(targets, n_per_target=20, rng=6)
    q = np.stack(demos.positions)[:, :, 0].reshape(5, 20, -1)
    assert_allclose(q[:, :, -1], np.repeat(targets[:, None], 20, axis=1), atol=0.01)
    assert_allclose(q[:, :, 50].mean(axis=1), 1.0 + 0.5 * targets, atol=0.005)
    assert_array_equal(demos.targets[:, 0], np.repeat(targets, 20))
    # The shape relative to the straight start-target line is the same for every target.
    t = demos.times[0]
    bump = q.mean(axis=1) - targets[:, None] * t
    assert np.ptp(bump[:, 50]) < 0.02
    assert bump[:, 50].min() > 0.5


def test_two_via_point_tasks_product_passes_all_four() -> None:
    tasks = two_via_point_tasks(60, rng=7)
    assert isinstance(tasks, ViaPointTasks)
    assert_allclose(tasks.via_times, [0.2, 0.4, 0.6, 0.8], rtol=1e-12)
    assert_allclose(tasks.via_positions[:, 0], [0.6, 0.5, 0.1, -0.4], rtol=1e-12)
    idx = np.array([20, 40, 60, 80])

    def gauss(d: Demonstrations) -> tuple[np.ndarray, np.ndarray]:
        q = np.stack(d.positions)[:, idx, 0]
        return q.mean(axis=0), np.cov(q.T)

    (ma, ca), (mb, cb) = gauss(tasks.first), gauss(tasks.second)
    sa, sb = np.sqrt(np.diag(ca)), np.sqrt(np.diag(cb))
    # Each set is tight at its own via-points, wide at the other's.
    assert np.all(sa[[0, 3]] < 0.02) and np.all(sa[[1, 2]] > 0.1)
    assert np.all(sb[[1, 2]] < 0.02) and np.all(sb[[0, 3]] > 0.1)
    # The product of the two Gaussians over the four via times passes all four via-points.
    pa, pb = np.linalg.inv(ca), np.linalg.inv(cb)
    cov = np.linalg.inv(pa + pb)
    mean = cov @ (pa @ ma + pb @ mb)
    assert_allclose(mean, tasks.via_positions[:, 0], atol=0.02)
    # ... which neither set does alone.
    assert np.abs(ma - tasks.via_positions[:, 0]).max() > 0.1
    assert np.abs(mb - tasks.via_positions[:, 0]).max() > 0.1


# ----------------------------------------------------------------------------------------------
# rhythmic_demos


def _fourier_residual(z: np.ndarray, q: np.ndarray, n_harmonics: int) -> float:
    h = np.arange(1, n_harmonics + 1)
    design = np.hstack(
        [
            np.ones((z.size, 1)),
            np.cos(2 * np.pi * np.outer(z, h)),
            np.sin(2 * np.pi * np.outer(z, h)),
        ]
    )
    coef = np.linalg.lstsq(design, q, rcond=None)[0]
    return float(np.abs(design @ coef - q).max())


def test_rhythmic_positions_periodic_in_phase() -> None:
    demos = rhythmic_demos(6, n_periods=3, period=0.8, dt=0.004, n_dofs=2, period_std=0.15, rng=8)
    assert len(set(demos.n_steps)) > 1  # different durations
    for z, q in zip(demos.phase, demos.positions, strict=True):
        # q is exactly a 3-harmonic, 1-periodic function of z...
        assert _fourier_residual(z, q, 3) < 1e-10
        # ... but not of time at the nominal period (the phase speed is not uniform).
        assert _fourier_residual(demos.times[0][: z.size] / 0.8, q, 3) > 1e-3
        assert_allclose(z[-1] - z[0], 3.0, atol=0.02)


def test_rhythmic_velocities_equal_finite_differences() -> None:
    dt = 1e-4
    demos = rhythmic_demos(3, n_periods=1, dt=dt, n_dofs=2, rng=9)
    for q, v, z, dz in zip(
        demos.positions, demos.velocities, demos.phase, demos.phase_velocity, strict=True
    ):
        fd = (q[2:] - q[:-2]) / (2 * dt)
        assert_allclose(v[1:-1], fd, atol=1e-5 * np.abs(v).max())
        assert_allclose(dz[1:-1], (z[2:] - z[:-2]) / (2 * dt), atol=1e-6)


def test_rhythmic_phase_speed_profile() -> None:
    m, p = 0.4, 0.3
    demos = rhythmic_demos(
        1,
        n_periods=2,
        period=2.0,
        dt=0.001,
        phase_std=0.0,
        speed_modulation=m,
        speed_peak=p,
        rng=10,
    )
    z, dz, t = demos.phase[0], demos.phase_velocity[0], demos.times[0]
    assert z[0] == 0.0
    assert_allclose([dz.min(), dz.max()], [(1 - m) / 2.0, (1 + m) / 2.0], rtol=1e-5)
    # Fastest a fraction p into each period; z(t + T) = z(t) + 1.
    assert_allclose(t[np.argmax(dz[:2000])], p * 2.0, atol=1e-3)
    assert_allclose(z[2000:], z[: z.size - 2000] + 1.0, atol=1e-12)


def test_rhythmic_variability_between_demos() -> None:
    demos = rhythmic_demos(50, rng=11)
    q = np.stack(demos.positions)[:, :, 0]
    assert q.std(axis=0).mean() > 0.05
    flat = rhythmic_demos(5, amplitude_std=0.0, coefficient_std=0.0, phase_std=0.0, rng=11)
    assert_allclose(
        np.stack(flat.positions), np.broadcast_to(flat.positions[0], (5, 301, 1)), rtol=0, atol=0
    )


# ----------------------------------------------------------------------------------------------
# The value: shapes, immutability, reproducibility, no mutation


def test_shapes_and_read_only() -> None:
    demos = via_point_demos(4, n_dofs=3, via_points=[(0.5, [0.1, 0.2, 0.3])], goal=None, rng=0)
    assert demos.n_demos == 4 and demos.n_dofs == 3 and demos.n_steps == (101,) * 4
    assert demos.positions[0].shape == (101, 3) and demos.velocities[0].shape == (101, 3)
    assert demos.controls is not None and demos.controls[0].shape == (100, 3)
    assert demos.targets is None
    for arr in (
        *demos.times,
        *demos.positions,
        *demos.velocities,
        *demos.controls,
        demos.via_times,
        demos.via_positions,
        demos.control_noise,
    ):
        assert arr.dtype == np.float64
        assert not arr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        demos.positions[0][0, 0] = 1.0
    with pytest.raises(AttributeError):
        demos.times = ()  # type: ignore[misc]


def test_seeds_reproducible() -> None:
    for make in (
        lambda r: via_point_demos(5, start_std=0.1, rng=r),
        lambda r: target_demos([0.0, 1.0], n_per_target=2, rng=r),
        lambda r: rhythmic_demos(3, period_std=0.1, rng=r),
        lambda r: two_via_point_tasks(3, rng=r).second,
    ):
        a, b, c = make(42), make(np.random.default_rng(42)), make(43)
        assert_array_equal(np.concatenate(a.positions), np.concatenate(b.positions))
        assert not np.array_equal(
            np.concatenate(a.positions)[:50], np.concatenate(c.positions)[:50]
        )


def test_inputs_not_mutated() -> None:
    via = np.array([[0.3, 1.0], [0.6, -0.5]])
    cov = np.array([[1.0]])
    start = np.array([0.2])
    targets = np.array([0.0, 1.0])
    coef = np.array([[0.0, 1.0], [0.2, 0.1]])
    copies = [x.copy() for x in (via, cov, start, targets, coef)]
    via_point_demos(3, via_points=via, control_noise=cov, start=start, rng=0)
    target_demos(targets, start=start, control_noise=cov, rng=0)
    rhythmic_demos(2, coefficients=coef, rng=0)
    for x, c in zip((via, cov, start, targets, coef), copies, strict=True):
        assert_array_equal(x, c)
        assert x.flags.writeable


# ----------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"n_demos": 0}, ValueError, "`n_demos` must be >= 1"),
        ({"n_dofs": 0}, ValueError, "`n_dofs` must be >= 1"),
        ({"duration": -1.0}, ValueError, "`duration` must be > 0"),
        ({"dt": 2.0}, ValueError, "`dt` must be <= 1.0"),
        ({"dt": 0.03}, ValueError, "whole number of steps"),
        ({"via_points": []}, ValueError, "`via_points` must not be empty"),
        ({"via_points": 0.5}, TypeError, "`via_points` must be a sequence"),
        ({"via_points": np.zeros((2, 3))}, ValueError, r"must have shape \(n_via, 2\)"),
        ({"via_points": [0.5]}, TypeError, r"`via_points\[0\]` must be a \(time, position\)"),
        ({"via_points": [(0.5, 1.0, 2.0)]}, ValueError, "got 3 items"),
        ({"via_points": [(1.5, 1.0)]}, ValueError, r"`via_points\[0\] time` must be <= 1.0"),
        ({"via_points": [(0.0, 1.0)]}, ValueError, r"`via_points\[0\] time` must be > 0"),
        ({"via_points": [(0.5, [1.0, 2.0])]}, ValueError, "position` must be a scalar or have"),
        ({"via_points": [(0.5, 1.0), (0.501, 2.0)]}, ValueError, "distinct times"),
        ({"via_points": [("a", 1.0)]}, TypeError, "time` must be a real number"),
        ({"goal": [1.0, 2.0]}, ValueError, "`goal` must be a scalar or have length 1"),
        ({"start": np.nan}, ValueError, "`start` must be finite"),
        ({"start_std": -0.1}, ValueError, "`start_std` must be >= 0"),
        ({"start_velocity_std": [0.1, 0.2]}, ValueError, "`start_velocity_std` must be a scalar"),
        ({"control_noise": -1.0}, ValueError, "`control_noise` must be >= 0"),
        ({"control_noise": [1.0]}, ValueError, "`control_noise` must be 0 or 2-dimensional"),
        ({"control_noise": [[1.0, 0.0]]}, ValueError, r"`control_noise` must have shape \(1, 1\)"),
        (
            {"n_dofs": 2, "via_points": [(0.5, 0.0)], "control_noise": [[1.0, 2.0], [2.0, 1.0]]},
            ValueError,
            "`control_noise` must be positive semi-definite",
        ),
        ({"via_weight": 0.0}, ValueError, "`via_weight` must be > 0"),
        ({"goal_weight": -1.0}, ValueError, "`goal_weight` must be >= 0"),
        ({"final_velocity_weight": -1.0}, ValueError, "`final_velocity_weight` must be >= 0"),
        ({"control_cost": 0.0}, ValueError, "`control_cost` must be > 0"),
        ({"rng": "seed"}, TypeError, "`rng` must be a numpy.random.Generator"),
        ({"rng": -1}, ValueError, "`rng` seed must be >= 0"),
    ],
)
def test_via_point_demos_validation(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        via_point_demos(**kwargs)


@pytest.mark.parametrize(
    ("args", "kwargs", "error", "match"),
    [
        ([[[[0.0]]]], {}, ValueError, "`targets` must be 1 or 2-dimensional"),
        (["x"], {}, TypeError, "`targets` must be an array"),
        ([[0.0]], {"n_per_target": 0}, ValueError, "`n_per_target` must be >= 1"),
        ([[0.0]], {"via_time": 1.0}, ValueError, "`via_time` must be < 1.0"),
        ([[0.0]], {"via_time": 0.998}, ValueError, "`via_time` must lie on a step"),
        ([[0.0]], {"via_time": 0.001}, ValueError, "`via_time` must lie on a step"),
        ([[0.0]], {"via_offset": [1.0, 2.0]}, ValueError, "`via_offset` must be a scalar"),
        ([[0.0]], {"via_target_gain": None}, TypeError, "`via_target_gain` must be a real"),
        ([[0.0]], {"goal_weight": 0.0}, ValueError, "`goal_weight` must be > 0"),
        ([[0.0]], {"control_noise": -2.0}, ValueError, "`control_noise` must be >= 0"),
    ],
)
def test_target_demos_validation(args: list, kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        target_demos(*args, **kwargs)


def test_two_via_point_tasks_validation() -> None:
    with pytest.raises(ValueError, match="must not share a time"):
        two_via_point_tasks(first_via_points=[(0.2, 0.0)], second_via_points=[(0.2, 1.0)])
    with pytest.raises(ValueError, match=r"`second_via_points\[0\] time` must be <= 1.0"):
        two_via_point_tasks(second_via_points=[(2.0, 1.0)])
    with pytest.raises(ValueError, match="`n_demos` must be >= 1"):
        two_via_point_tasks(0)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"n_demos": 0}, ValueError, "`n_demos` must be >= 1"),
        ({"n_periods": 0}, ValueError, "`n_periods` must be >= 1"),
        ({"period": 0.0}, ValueError, "`period` must be > 0"),
        ({"dt": 2.0}, ValueError, "`dt` must be <= 1.0"),
        ({"coefficients": [1.0, 2.0]}, ValueError, "`coefficients` must be 2 or 3-dimensional"),
        ({"coefficients": [[1.0, 2.0, 3.0]]}, ValueError, r"`coefficients` must have shape"),
        (
            {"n_dofs": 2, "coefficients": np.zeros((3, 4, 2))},
            ValueError,
            r"`coefficients` must have shape \(n_harmonics, 2\) or \(2, n_harmonics, 2\)",
        ),
        ({"offset": [0.0, 1.0]}, ValueError, "`offset` must be a scalar"),
        ({"amplitude_std": -1.0}, ValueError, "`amplitude_std` must be >= 0"),
        ({"coefficient_std": -1.0}, ValueError, "`coefficient_std` must be >= 0"),
        ({"phase_std": -1.0}, ValueError, "`phase_std` must be >= 0"),
        ({"period_std": -1.0}, ValueError, "`period_std` must be >= 0"),
        ({"speed_modulation": 1.0}, ValueError, "`speed_modulation` must be < 1.0"),
        ({"speed_modulation": -0.1}, ValueError, "`speed_modulation` must be >= 0"),
        ({"speed_peak": np.inf}, ValueError, "`speed_peak` must be finite"),
        ({"rng": 1.5}, TypeError, "`rng` must be"),
    ],
)
def test_rhythmic_demos_validation(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        rhythmic_demos(**kwargs)
