"""The controller reproduces the distributions users execute (issue 10's table and more).

Error measure, as in the issue: ``max_t |S_t - Sigma_t| / max_t Sigma_t`` on the variance of
each state component (positions and velocities), from the third step on; ``S`` the exact
closed-loop covariance (``closed_loop_moments``) or the Monte-Carlo one, ``Sigma`` the desired.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import promp
from promp.control import FeedbackController, closed_loop_moments, simulate

N_BASIS = 8


def _prior(seed: int, n_dofs: int) -> promp.ProMP:
    """A random prior with covariance across DoFs (a full weight covariance)."""
    r = np.random.default_rng(seed)
    nw = n_dofs * N_BASIS
    a = r.normal(size=(nw, nw)) * 0.3
    return promp.ProMP(
        basis=promp.GaussianBasis(N_BASIS),
        weight_mean=r.normal(size=nw),
        weight_cov=a @ a.T / nw + 0.02 * np.eye(nw),
        duration=1.0,
    )


def _case(p: promp.ProMP, case: str) -> promp.ProMP:
    """The issue's table: all exact (``position_std=0``, the default)."""
    d = p.n_dofs
    start = p.trajectory([0.0]).mean[0]
    if case == "start_state":  # the robot's own state: position and velocity
        return p.condition(0.0, position=start[:d], velocity=start[d:])
    if case == "start_position":
        return p.condition(0.0, position=start[:d])
    if case == "pinned":
        end = p.trajectory([1.0]).mean[0]
        return p.condition(0.0, position=start[:d]).condition(1.0, position=end[:d])
    if case == "via":
        mid = p.trajectory([0.5]).mean[0]
        return p.condition(0.5, position=mid[:d] + 0.2)
    raise AssertionError(case)


def _grid(n: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, n)


def _err(cov: np.ndarray, dist: promp.TrajectoryDistribution) -> np.ndarray:
    """The issue's error per state component, from the third step on."""
    got = np.diagonal(cov, axis1=1, axis2=2)[2:]
    want = np.diagonal(dist.cov, axis1=1, axis2=2)[2:]
    return np.abs(got - want).max(axis=0) / want.max(axis=0)


def _exact_err(dist: promp.TrajectoryDistribution, **kw) -> float:
    ctl = FeedbackController.from_trajectory(dist, **kw)
    cl = closed_loop_moments(ctl)
    assert np.all(np.diagonal(cl.cov, axis1=1, axis2=2) >= 0)  # never a negative variance
    return float(_err(cl.cov, dist).max())


def _mc_std_err(ctl: FeedbackController, dist: promp.TrajectoryDistribution, seed: int) -> float:
    """Median over steps and components of |std_MC / std - 1|, 10^4 rollouts."""
    x = simulate(ctl, 10_000, rng=seed).states
    sd = np.sqrt(np.maximum(np.diagonal(dist.cov, axis1=1, axis2=2), 0.0))[2:]
    ok = sd > 1e-6 * sd.max(axis=0)  # an exact via-point has no std to compare
    rel = np.abs(x.std(axis=0, ddof=1)[2:] / np.where(ok, sd, 1.0) - 1)
    return float(np.median(rel[ok]))


CASES = ["start_state", "start_position", "pinned", "via"]


# ------------------------------------------------------------------ the table, exact
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n_dofs", [1, 3])
@pytest.mark.parametrize("n_steps, tol", [(201, 0.03), (51, 0.06)])
def test_table_exact(case: str, n_dofs: int, n_steps: int, tol: float) -> None:
    for seed in range(3):
        dist = _case(_prior(seed, n_dofs), case).trajectory(_grid(n_steps))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", promp.ReachabilityWarning)  # first steps only
            err = _exact_err(dist)
        assert err <= tol, (seed, err)


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n_dofs", [1, 3])
def test_table_with_one_step_sensor_delay(case: str, n_dofs: int) -> None:
    for seed in range(2):
        dist = _case(_prior(seed, n_dofs), case).trajectory(_grid(101))  # 10 ms
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", promp.ReachabilityWarning)
            err = _exact_err(dist, sensor_delay=1)
        assert err <= 0.05, (seed, err)


# ------------------------------------------------------------------ the table, Monte Carlo
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("n_dofs, n_steps", [(1, 201), (3, 51)])
def test_table_monte_carlo(case: str, n_dofs: int, n_steps: int) -> None:
    dist = _case(_prior(0, n_dofs), case).trajectory(_grid(n_steps))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.ReachabilityWarning)
        ctl = FeedbackController.from_trajectory(dist)
    assert _mc_std_err(ctl, dist, seed=1) <= 0.03
    # the mean: Monte Carlo within 5 standard errors of the exact closed loop, which is within
    # a few % of the largest std of the desired mean (the ZOH plant's velocity is the
    # trapezoidal difference quotient of its positions, the distribution's is not exactly)
    cl = closed_loop_moments(ctl)
    x = simulate(ctl, 10_000, rng=2).states
    sd = np.sqrt(np.maximum(np.diagonal(cl.cov, axis1=1, axis2=2), 0.0))
    floor = 0.01 * sd.max(axis=0)  # near an exact via-point: a small fraction of the scale
    assert np.all(np.abs(x.mean(axis=0) - cl.mean) <= 5 * np.maximum(sd, floor) / 100)
    want_sd = np.sqrt(np.maximum(np.diagonal(dist.cov, axis1=1, axis2=2), 0.0)).max(axis=0)
    tol = 0.03 if n_steps > 100 else 0.06
    assert np.all(np.abs(cl.mean - dist.mean).max(axis=0) <= tol * want_sd)


def test_monte_carlo_with_sensor_delay_matches_the_exact_moments() -> None:
    dist = _case(_prior(1, 1), "start_position").trajectory(_grid(101))
    ctl = FeedbackController.from_trajectory(dist, sensor_delay=2)
    assert _mc_std_err(ctl, dist, seed=3) <= 0.03
    cl = closed_loop_moments(ctl)
    x = simulate(ctl, 10_000, rng=4).states
    rel = np.abs(x.std(axis=0, ddof=1)[2:] / np.sqrt(np.diagonal(cl.cov, axis1=1, axis2=2))[2:])
    assert np.median(np.abs(rel - 1)) < 0.015


def test_error_measure_detects_a_start_the_design_did_not_plan() -> None:
    """A negative control: the measure fails a loop started from another covariance."""
    dist = _case(_prior(0, 1), "start_state").trajectory(_grid(201))
    ctl = FeedbackController.from_trajectory(dist)
    # the per-step gains of the new design, run from a start the design did not assume
    cl = closed_loop_moments(ctl, initial_cov=dist.cov[0] + 1e-4 * np.eye(2))
    assert float(_err(cl.cov, dist).max()) > 0.03  # a deviation the loop did not plan for


# ------------------------------------------------------------------ soft via-points, products
@pytest.mark.parametrize("std", [1e-4, 1e-2, 0.1, 1.0])
def test_soft_via_points_of_any_std(std: float) -> None:
    p = _prior(2, 3)
    mid = p.trajectory([0.4]).mean[0]
    dist = p.condition(0.4, position=mid[:3] - 0.3, position_std=std).trajectory(_grid(201))
    assert _exact_err(dist) <= 0.03
    assert _exact_err(p.condition(0.4, position=mid[:3], position_std=std).trajectory(_grid(51)))


@pytest.mark.parametrize("n_steps, tol", [(201, 0.03), (51, 0.06)])
def test_products_of_conditioned_primitives(n_steps: int, tol: float) -> None:
    p1, p2 = _prior(3, 2), _prior(4, 2)
    y0 = p1.trajectory([0.0]).mean[0]
    # products live in weight space, where an exact observation has no information form
    q1 = p1.condition(0.0, position=y0[:2], position_std=1e-3)
    q2 = p2.condition(0.7, position=[0.3, -0.2], position_std=0.01)
    dist = promp.product([q1, q2]).trajectory(_grid(n_steps))
    assert _exact_err(dist) <= tol


# ------------------------------------------------------------------ blends
def _at_rest(p: promp.ProMP, y0: np.ndarray) -> promp.ProMP:
    d = p.n_dofs
    return p.condition(0.0, position=y0[:d], velocity=np.zeros(d))


@pytest.mark.parametrize("n_dofs", [1, 3])
@pytest.mark.parametrize("hard", [False, True])
@pytest.mark.parametrize("n_steps", [201, 51])
def test_blend_of_two_primitives_at_rest(n_dofs: int, hard: bool, n_steps: int) -> None:
    """Both start exactly at the robot's state, at rest (singular covariances at t=0)."""
    p1, p2 = _prior(5, n_dofs), _prior(6, n_dofs)
    y0 = p1.trajectory([0.0]).mean[0]
    t = _grid(n_steps)
    act = np.stack([1 - t, t], axis=1)  # hard: exactly zero at the ends
    if not hard:
        act = 0.01 + 0.98 * act
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no silent fallback, and nothing to warn about here
        dist = promp.blend([_at_rest(p1, y0), _at_rest(p2, y0)], t, act)
        assert _exact_err(dist) <= 0.05
    assert np.abs(dist.cov[0]).max() < 1e-12  # the exact start survives the blend
    ctl = FeedbackController.from_trajectory(dist)
    if n_dofs == 1 and n_steps == 201:
        assert _mc_std_err(ctl, dist, seed=5) <= 0.03


def test_blend_switching_faster_than_the_plant_warns_with_steps_and_shortfall() -> None:
    p1, p2 = _prior(7, 1), _prior(8, 1)
    q1 = p1.condition(0.5, position=[1.0])
    q2 = p2.condition(0.5, position=[-1.0], position_std=0.3)
    t = _grid(201)

    def switch(tt: np.ndarray) -> np.ndarray:
        s = 1.0 / (1.0 + np.exp(-(tt - 0.45) / 0.003))
        return np.stack([1 - s + 1e-9, s + 1e-9], axis=1)

    with pytest.warns(promp.ReachabilityWarning, match=r"step\(s\) \(\d+") as rec:
        dist = promp.blend([q1, q2], t, switch)
        FeedbackController.from_trajectory(dist)
    assert any("%" in str(w.message) for w in rec)


def test_too_much_given_noise_names_steps_and_shortfall() -> None:
    dist = _prior(0, 1).trajectory(_grid(101))
    with pytest.warns(promp.ControlNoiseWarning, match=r"at \d+ step\(s\) \(.*up to .* %"):
        FeedbackController.from_trajectory(dist, control_noise=1e3 * np.eye(1))
