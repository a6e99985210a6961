"""The MuJoCo arm executes a primitive conditioned on its measured start state (issue 10)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp.control import closed_loop_moments

mujoco = pytest.importorskip("mujoco")
from promp.sim import ArmSimulator  # noqa: E402
from promp.sim.execute import arm_demonstrations, execute_on_arm  # noqa: E402

D = 7
N_ROLLOUTS = 200


@pytest.fixture(scope="module")
def setup():
    demos = arm_demonstrations(50, rng=0)
    model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(25), times=demos.times)
    sim = ArmSimulator()
    # the robot's measured state at the start: one demonstration's first sample
    y0 = np.concatenate([demos.positions[3][0], demos.velocities[3][0]])
    cond = model.condition(0.0, position=y0[:D], velocity=y0[D:])
    dist = cond.trajectory(np.linspace(0.0, 1.0, 101))
    return sim, y0, dist


@pytest.mark.parametrize("lag", [0, 1])
def test_arm_executes_a_primitive_conditioned_on_its_measured_start(setup, lag):
    sim, y0, dist = setup
    if lag:
        # with the reading one step late, the noise that starts the movement from a known
        # state is unknown to the controller for a step: one early step is off, and said so
        with pytest.warns(promp.ReachabilityWarning, match=r"1 step\(s\) \(3;"):
            ctl = promp.FeedbackController.from_trajectory(dist, sensor_delay=lag)
    else:
        ctl = promp.FeedbackController.from_trajectory(dist, sensor_delay=lag)
    skip = 4 if lag else 2
    arm = execute_on_arm(ctl, N_ROLLOUTS, simulator=sim, initial_state=y0, rng=1)
    # the arm realises the double integrator the controller was designed for, path by path
    ref = promp.simulate(ctl, N_ROLLOUTS, initial_state=y0, rng=1)
    assert_allclose(arm.states, ref.states, rtol=0, atol=1e-8)
    # the design reproduces the conditioned distribution (exact moments) ...
    cl = closed_loop_moments(ctl, initial_mean=y0, initial_cov=np.zeros((2 * D, 2 * D)))
    var = np.diagonal(cl.cov, axis1=1, axis2=2)[skip:]
    want = np.diagonal(dist.cov, axis1=1, axis2=2)[skip:]
    assert (np.abs(var - want).max(axis=0) / want.max(axis=0)).max() < 0.03
    # ... and so do the arm's rollouts: every rollout starts where the robot stands
    assert_allclose(arm.states[:, 0], np.broadcast_to(y0, (N_ROLLOUTS, 2 * D)), atol=0)
    sd = np.sqrt(want)
    ratio = arm.states.std(axis=0, ddof=1)[skip:] / sd - 1
    assert np.abs(np.median(ratio)) < 0.03  # pooled over steps and joints
    assert np.abs(ratio[10:]).max() < 0.3  # per step: 200 rollouts, ~700 correlated tests
    z = (arm.states.mean(axis=0)[skip:] - dist.mean[skip:]) / (sd / np.sqrt(N_ROLLOUTS))
    assert np.sqrt(np.mean(z**2)) < 1.5
