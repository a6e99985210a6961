"""Tests of promp.sim.execute: the ProMP feedback controller on the MuJoCo arm.

Statistical tolerances (fixed seeds) come from a Monte-Carlo study of the same controller with
``promp.simulate`` (whose rollouts the arm reproduces path by path, test 2), 2000 replications
of 200 rollouts, steps 1..100, 7 joints:

* max over steps and joints of |empirical mean - desired| / SE: median 2.79, 99th percentile
  4.05, 99.9th 4.31 (positions); 3.02 / 4.20 / 4.46 (velocities). We test at 4.5 and 4.75.
* max of |empirical std / desired std - 1|: median 0.150, 99th 0.212, 99.9th 0.248 (positions;
  velocities 0.160 / 0.210 / 0.227). A 15 % bound would fail for half of all seeds; we test at
  0.25. The design's own bias (exact closed-loop moments) is 1.6 % at most.
* pooled over steps and joints, mean of (std ratio - 1): 0.1 % .. 99.9 % in [-0.029, 0.024];
  RMS of the mean's z-scores: 99.9th percentile 1.41. We test at [-0.04, 0.035] and 1.5;
  these catch a std bias of 4 % or a mean offset of 0.1 std.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp.sim.execute import (
    ARM_GOAL,
    ARM_START,
    ArmRollouts,
    arm_demonstrations,
    execute_on_arm,
    position_deviation,
    recovery_time,
    replay_mean_feedforward,
)

mujoco = pytest.importorskip("mujoco")
from promp.sim import ArmSimulator, Push  # noqa: E402

D = 7
DT = 0.01
N_ROLLOUTS = 200
SEED = 0
PUSH = Push(0.5, 0.02, [0.0, -70.0, 0.0, 70.0, 0.0, 0.0, 0.0])  # joints 2 and 4
PUSH_END = 0.52
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "arm_execution.py"


@pytest.fixture(scope="module")
def setup():
    demos = arm_demonstrations(50, rng=0)
    model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(25), times=demos.times)
    dist = model.trajectory(np.linspace(0.0, 1.0, 101))
    ctl = promp.FeedbackController.from_trajectory(dist)
    sim = ArmSimulator()
    return demos, model, dist, ctl, sim


@pytest.fixture(scope="module")
def rollouts(setup):
    _, _, _, ctl, sim = setup
    return execute_on_arm(ctl, N_ROLLOUTS, simulator=sim, rng=SEED)


@pytest.fixture(scope="module")
def pushed(setup):
    _, _, dist, ctl, sim = setup
    fb = execute_on_arm(ctl, 1, simulator=sim, push=PUSH, initial_state=dist.mean[0], noise=False)
    ff = replay_mean_feedforward(dist, simulator=sim, push=PUSH)
    return fb, ff


# ------------------------------------------------------------------ (c) demos and joint limits


def test_demonstrations_stay_within_joint_limits(setup):
    demos, model, dist, _, sim = setup
    jr = sim.joint_range
    q = np.stack(demos.positions)
    margin = np.minimum(q - jr[:, 0], jr[:, 1] - q)
    assert margin.min() > 0.8  # every demo point at least 0.8 rad inside its limit
    lo = dist.position_mean - 4 * dist.position_std
    hi = dist.position_mean + 4 * dist.position_std
    assert np.all(lo > jr[:, 0]) and np.all(hi < jr[:, 1])
    assert_allclose(q[:, 0].mean(axis=0), ARM_START, atol=0.05)
    assert_allclose(q[:, -1].mean(axis=0), ARM_GOAL, atol=0.05)


def test_demonstration_velocities_are_the_derivative_of_positions():
    # Integrate the velocities (trapezoid) and compare with the positions. The deviation's
    # velocity is rough (an Ornstein-Uhlenbeck-like process), so the quadrature error shrinks
    # like dt, not dt^2; a velocity that missed the deviation would leave ~0.1 rad.
    errors = []
    for dt in (0.01, 0.001):
        demos = arm_demonstrations(3, dt=dt, rng=1)
        q, qd = np.stack(demos.positions), np.stack(demos.velocities)
        steps = 0.5 * (qd[:, 1:] + qd[:, :-1]) * dt
        integral = np.concatenate([np.zeros((3, 1, D)), np.cumsum(steps, axis=1)], axis=1)
        errors.append(np.abs(q - q[:, :1] - integral).max())
    assert errors[1] < 0.02
    assert errors[0] / errors[1] > 5.0


def test_demonstration_deviation_has_the_matern_correlation():
    ell, sd = 0.05, 0.05
    demos = arm_demonstrations(
        3000, deviation_std=sd, correlation_time=ell, endpoint_std=0.0, joint_correlation=0.3, rng=2
    )
    q = np.stack(demos.positions)
    dev = q - q.mean(axis=0)
    i, lag = 50, 5  # t = 0.5 s and 0.55 s
    c_time = np.mean(dev[:, i, 0] * dev[:, i + lag, 0]) / sd**2
    tau = lag * DT
    x = np.sqrt(3.0) * tau / ell
    assert_allclose(dev[:, i].std(axis=0), sd, rtol=0.06)
    assert_allclose(c_time, (1 + x) * np.exp(-x), atol=0.05)
    c_joint = np.mean(dev[:, i, 0] * dev[:, i, 4]) / sd**2
    assert_allclose(c_joint, 0.3, atol=0.05)


def test_rollouts_stay_inside_the_joint_limits(rollouts):
    assert rollouts.limit_distance.shape == (N_ROLLOUTS,)
    assert rollouts.limit_distance.min() > 0.5


def test_joint_limit_stops_the_arm_and_is_reported(setup):
    _, _, dist, ctl, sim = setup
    y0 = np.array(dist.mean[0])
    y0[3] = -2.06  # elbow 0.034 rad from its lower limit, moving fast towards it
    y0[D + 3] = -15.0
    arm = execute_on_arm(ctl, 1, simulator=sim, initial_state=y0, rng=0)
    ref = promp.simulate(ctl, 1, initial_state=y0, rng=0)
    assert arm.limit_distance[0] < 0.0  # reached (MuJoCo's soft limit: penetrated) the limit
    assert ref.states[0, :, 3].min() < -2.25  # the plant goes far through the limit...
    assert arm.positions[0, :, 3].min() > ref.states[0, :, 3].min() + 0.05  # ...the arm not
    assert np.max(np.abs(arm.states - ref.states)) > 1.0  # and no longer follows the plant


# ------------------------------------------------------------------ (a) reproduction


def test_arm_equals_the_double_integrator_path_by_path(setup, rollouts):
    _, _, _, ctl, _ = setup
    ref = promp.simulate(ctl, N_ROLLOUTS, rng=SEED)
    assert rollouts.states.shape == (N_ROLLOUTS, 101, 2 * D)
    assert_allclose(rollouts.states, ref.states, rtol=0, atol=1e-9)
    assert_allclose(rollouts.controls, ref.controls, rtol=0, atol=1e-7)


def _moment_errors(states, dist):
    sd = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
    n = states.shape[0]
    z = (states.mean(axis=0) - dist.mean) / (sd / np.sqrt(n))
    ratio = states.std(axis=0, ddof=1) / sd - 1
    return z[1:], ratio[1:]


def test_arm_reproduces_the_distribution_at_every_step(setup, rollouts):
    _, _, dist, _, _ = setup
    z, ratio = _moment_errors(rollouts.states, dist)
    assert np.abs(z[:, :D]).max() < 4.5
    assert np.abs(z[:, D:]).max() < 4.75
    assert np.abs(ratio).max() < 0.25


def test_arm_reproduces_the_distribution_pooled(setup, rollouts):
    _, _, dist, _, _ = setup
    z, ratio = _moment_errors(rollouts.states, dist)
    assert -0.04 < ratio.mean() < 0.035
    assert np.sqrt(np.mean(z**2)) < 1.5
    # the arm's std does not collapse or inflate anywhere over the movement
    rel = rollouts.positions.std(axis=0, ddof=1) / dist.position_std
    assert 0.9 < rel[1:].mean() < 1.1


def test_arm_agrees_with_independent_double_integrator_rollouts(setup, rollouts):
    _, _, _, ctl, _ = setup
    ref = promp.simulate(ctl, N_ROLLOUTS, rng=SEED + 1).states
    a, b = rollouts.states, ref
    se = np.sqrt(a.var(axis=0, ddof=1) / a.shape[0] + b.var(axis=0, ddof=1) / b.shape[0])
    z = (a.mean(axis=0) - b.mean(axis=0))[1:] / se[1:]
    assert np.abs(z).max() < 4.75
    ratio = a.std(axis=0, ddof=1)[1:] / b.std(axis=0, ddof=1)[1:]
    assert np.abs(np.log(ratio)).max() < 0.35  # two samples: sqrt(2) x the one-sample bound


def test_without_noise_the_arm_follows_the_mean(setup):
    _, _, dist, ctl, sim = setup
    arm = execute_on_arm(ctl, 1, simulator=sim, initial_state=dist.mean[0], noise=False)
    assert np.abs(position_deviation(dist, arm.states)).max() < 0.02


# ------------------------------------------------------------------ (b) a push at mid-movement


def test_feedback_returns_into_the_band_after_a_push(setup, pushed):
    _, _, dist, _, _ = setup
    fb, _ = pushed
    z = np.abs(position_deviation(dist, fb.states))[0].max(axis=-1)
    assert z[:50].max() < 0.02  # on the mean before the push
    assert z.max() > 5.0  # the push knocks the state more than 5 std out
    rec = recovery_time(dist, fb.states, after=PUSH_END)[0]
    assert 0.0 < rec <= 0.2
    assert z[-1] < 1.0
    assert fb.limit_distance[0] > 0.5


def test_feedforward_replay_stays_outside_after_a_push(setup, pushed):
    _, _, dist, _, sim = setup
    _, ff = pushed
    z = np.abs(position_deviation(dist, ff.states))[0].max(axis=-1)
    unpushed = replay_mean_feedforward(dist, simulator=sim)
    assert np.abs(position_deviation(dist, unpushed.states)).max() < 0.02
    assert z[60:].min() > 5.0  # outside the band for the whole rest of the movement
    assert z[-1] > 10.0
    assert np.isinf(recovery_time(dist, ff.states, after=PUSH_END)[0])
    assert ff.limit_distance[0] < 0.0  # it drifts into the elbow's joint limit


def test_noisy_pushed_rollouts_return_into_the_distribution(setup):
    _, _, dist, ctl, sim = setup
    pushed = execute_on_arm(ctl, 30, simulator=sim, push=PUSH, rng=5)
    base = execute_on_arm(ctl, 30, simulator=sim, rng=5)  # the same draws, no push
    effect = np.abs(pushed.positions - base.positions) / dist.position_std
    peak = effect.max(axis=(1, 2))
    assert np.all(peak > 5.0)
    assert np.all(effect[:, 72:].max(axis=(1, 2)) < 2.0)  # 0.2 s after the push
    assert np.all(effect[:, 85:].max(axis=(1, 2)) < 1.0)  # a residual that keeps decaying
    inside_p = np.mean(np.abs(position_deviation(dist, pushed.states))[:, 85:] < 2)
    inside_b = np.mean(np.abs(position_deviation(dist, base.states))[:, 85:] < 2)
    assert abs(inside_p - inside_b) < 0.02
    assert 0.9 < inside_b < 0.99


# ------------------------------------------------------------------ metrics


def test_position_deviation_and_recovery_time_by_hand(setup):
    _, _, dist, _, _ = setup
    y = np.array(dist.mean)
    y[40:61, 2] += 3.0 * dist.position_std[40:61, 2]
    y[45, 5] -= 2.5 * dist.position_std[45, 5]
    z = position_deviation(dist, y)
    assert z.shape == (1, 101, D)
    assert_allclose(z[0, 50, 2], 3.0, atol=1e-12)
    assert_allclose(z[0, 45, 5], -2.5, atol=1e-12)
    batch = np.stack([y, dist.mean, y])
    rec = recovery_time(dist, batch, after=0.3)
    assert_allclose(rec, [0.31, 0.0, 0.31], atol=1e-9)  # inside from t = 0.61 on
    assert_allclose(recovery_time(dist, y, after=0.7), [0.0], atol=0)
    assert_allclose(recovery_time(dist, y, after=0.3, level=3.5), [0.0], atol=0)
    y[-1, 0] += 3.0 * dist.position_std[-1, 0]
    assert np.isinf(recovery_time(dist, y, after=0.3)[0])


def test_feedforward_replay_without_push_tracks_the_mean_from_other_starts(setup):
    _, _, dist, _, sim = setup
    offset = np.zeros(2 * D)
    offset[:D] = dist.position_std[0]
    runs = replay_mean_feedforward(
        dist, simulator=sim, initial_state=np.stack([dist.mean[0], dist.mean[0] + offset])
    )
    assert runs.n_rollouts == 2
    z = position_deviation(dist, runs.states)
    assert np.abs(z[0]).max() < 0.02
    # open loop: the initial offset is carried along unchanged (no feedback)
    shift = runs.positions[1] - runs.positions[0]
    assert_allclose(shift, np.broadcast_to(dist.position_std[0], shift.shape), atol=1e-9)
    assert_allclose(runs.controls[0], runs.controls[1], atol=0)


def test_results_are_read_only_and_inputs_untouched(setup):
    _, _, dist, ctl, sim = setup
    y0 = np.array(dist.mean[0])
    before = y0.copy()
    arm = execute_on_arm(ctl, 1, simulator=sim, initial_state=y0, rng=0)
    assert_allclose(y0, before, atol=0)
    assert isinstance(arm, ArmRollouts)
    for a in (arm.t, arm.states, arm.controls, arm.torques, arm.limit_distance):
        assert not a.flags.writeable
    assert arm.positions.shape == arm.velocities.shape == (1, 101, D)
    assert arm.n_dofs == D and arm.n_rollouts == 1
    # same seed, same rollouts; noise=False keeps the initial-state draw
    again = execute_on_arm(ctl, 1, simulator=sim, initial_state=y0, rng=0)
    assert_allclose(again.states, arm.states, atol=0)
    a = execute_on_arm(ctl, 2, simulator=sim, rng=3, noise=False)
    b = execute_on_arm(ctl, 2, simulator=sim, rng=3)
    assert_allclose(a.states[:, 0], b.states[:, 0], atol=0)
    assert not np.allclose(a.states[:, -1], b.states[:, -1])


def test_torques_are_the_inverse_dynamics_of_the_commanded_accelerations(setup):
    _, _, dist, ctl, sim = setup
    arm = execute_on_arm(ctl, 1, simulator=sim, initial_state=dist.mean[0], rng=4)
    # The period's mean torque is the inverse dynamics of the commanded acceleration, up to the
    # change of state within the period (the ZOH ramp has mean 1 and tau is affine in qdd).
    y, u = arm.states[0, :-1], arm.controls[0]
    ref = np.stack([sim.inverse_dynamics(y[k, :D], y[k, D:], u[k]) for k in range(100)])
    err = np.abs(arm.torques[0] - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < 0.1
    zero = np.stack([sim.inverse_dynamics(y[k, :D], y[k, D:], 0 * u[k]) for k in range(100)])
    assert (
        np.abs(arm.torques[0] - zero).max(axis=0).min() > 0.5 * np.abs(ref - zero).max(axis=0).min()
    )  # the accelerations matter: not just gravity and damping


# ------------------------------------------------------------------ the example


def test_example_writes_the_figure(tmp_path):
    spec = importlib.util.spec_from_file_location("arm_execution", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "arm.png"
    module.main(["--out", str(out), "--n-rollouts", "4"])
    assert out.is_file() and out.stat().st_size > 10_000


# ------------------------------------------------------------------ bad input


def test_execute_on_arm_rejects_bad_input(setup):
    _, model, dist, ctl, sim = setup
    with pytest.raises(TypeError, match="`controller` must be a promp.FeedbackController"):
        execute_on_arm(dist, 1)
    with pytest.raises(ValueError, match="`n_rollouts` must be >= 1"):
        execute_on_arm(ctl, 0, simulator=sim)
    with pytest.raises(TypeError, match="`simulator` must be a promp.sim.ArmSimulator"):
        execute_on_arm(ctl, 1, simulator="arm")
    with pytest.raises(TypeError, match="`noise` must be a bool"):
        execute_on_arm(ctl, 1, simulator=sim, noise=1)
    with pytest.raises(ValueError, match=r"`initial_state` must have shape \(14,\) or \(2, 14\)"):
        execute_on_arm(ctl, 2, simulator=sim, initial_state=np.zeros((3, 14)))
    with pytest.raises(ValueError, match="`initial_state` must have shape"):
        execute_on_arm(ctl, 1, simulator=sim, initial_state=np.zeros(7))
    outside = np.array(dist.mean[0])
    outside[1] = 3.0
    with pytest.raises(ValueError, match="`q0` must be within the joint limits"):
        execute_on_arm(ctl, 1, simulator=sim, initial_state=outside)
    with pytest.raises(TypeError, match="`rng` must be"):
        execute_on_arm(ctl, 1, simulator=sim, rng="seed")
    with pytest.raises(TypeError, match=r"`push\[0\]` must be a promp.sim.Push"):
        execute_on_arm(ctl, 1, simulator=sim, push=[1.0])
    coarse = promp.FeedbackController.from_trajectory(model.trajectory(np.linspace(0, 1, 68)))
    with pytest.raises(ValueError, match="integer multiple >= 2 of the simulator's timestep"):
        execute_on_arm(coarse, 1, simulator=sim)
    fine = promp.FeedbackController.from_trajectory(model.trajectory(np.linspace(0, 0.1, 101)))
    with pytest.raises(ValueError, match="integer multiple >= 2"):
        execute_on_arm(fine, 1, simulator=sim)
    two = promp.FeedbackController.from_trajectory(
        promp.ProMP(
            basis=promp.GaussianBasis(5),
            weight_mean=np.zeros(10),
            weight_cov=np.eye(10),
            duration=1.0,
        ).trajectory(np.linspace(0, 1, 11))
    )
    with pytest.raises(ValueError, match="the controller has 2 DoFs but `simulator` has 7"):
        execute_on_arm(two, 1, simulator=sim)


def test_replay_rejects_bad_input(setup):
    _, model, dist, ctl, sim = setup
    with pytest.raises(TypeError, match="`dist` must be a promp.TrajectoryDistribution"):
        replay_mean_feedforward(ctl)
    batched = model.condition(0.5, position=np.zeros((2, D)), position_std=0.1)
    with pytest.raises(ValueError, match="`dist` is batched"):
        replay_mean_feedforward(batched.trajectory(np.linspace(0, 1, 11)), simulator=sim)
    t = np.concatenate([np.linspace(0, 0.5, 51), np.linspace(0.52, 1.0, 25)])
    with pytest.raises(ValueError, match="uniform time grid"):
        replay_mean_feedforward(model.trajectory(t), simulator=sim)
    with pytest.raises(ValueError, match="at least 2 time steps"):
        replay_mean_feedforward(model.trajectory([0.5]), simulator=sim)
    with pytest.raises(ValueError, match=r"`initial_state` must have shape \(14,\)"):
        replay_mean_feedforward(dist, simulator=sim, initial_state=np.zeros(13))


def test_metrics_reject_bad_input(setup):
    _, model, dist, _, _ = setup
    with pytest.raises(TypeError, match="`dist` must be a promp.TrajectoryDistribution"):
        position_deviation(np.zeros((101, 14)), np.zeros((101, 14)))
    with pytest.raises(ValueError, match=r"`states` must have shape \(101, 14\)"):
        position_deviation(dist, np.zeros((101, 7)))
    batched = model.condition(0.5, position=np.zeros((2, D)), position_std=0.1)
    with pytest.raises(ValueError, match="`dist` is batched"):
        position_deviation(batched.trajectory(np.linspace(0, 1, 11)), np.zeros((11, 14)))
    exact = model.condition(0.5, position=np.zeros(D), position_std=0.0)
    edist = exact.trajectory(np.linspace(0, 1, 101))
    with pytest.raises(ValueError, match="zero position std"):
        position_deviation(edist, np.zeros((101, 14)))
    with pytest.raises(ValueError, match="`after` must be <= 1.0"):
        recovery_time(dist, dist.mean, after=1.5)
    with pytest.raises(ValueError, match="`level` must be > 0"):
        recovery_time(dist, dist.mean, after=0.5, level=0.0)


def test_arm_demonstrations_rejects_bad_input():
    with pytest.raises(ValueError, match="`n_demos` must be >= 2"):
        arm_demonstrations(1)
    with pytest.raises(ValueError, match="`dt` must divide `duration`"):
        arm_demonstrations(3, dt=0.3)
    with pytest.raises(ValueError, match="`deviation_std` must be >= 0"):
        arm_demonstrations(3, deviation_std=-0.1)
    with pytest.raises(ValueError, match="`endpoint_std` must be >= 0"):
        arm_demonstrations(3, endpoint_std=-0.1)
    with pytest.raises(ValueError, match="`correlation_time` must be > 0"):
        arm_demonstrations(3, correlation_time=0.0)
    with pytest.raises(ValueError, match="`joint_correlation` must be < 1"):
        arm_demonstrations(3, joint_correlation=1.0)
    with pytest.raises(ValueError, match="`joint_correlation` must be >"):
        arm_demonstrations(3, joint_correlation=-0.5)
    with pytest.raises(TypeError, match="`duration` must be a real number"):
        arm_demonstrations(3, duration="1")
    with pytest.raises(TypeError, match="`rng` must be"):
        arm_demonstrations(3, rng=1.5)
