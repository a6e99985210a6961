"""Tests of promp.sim.table_tennis (ball, racket arm, analytical player) and its experiment."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

mujoco = pytest.importorskip("mujoco")

from promp.sim.table_tennis import (  # noqa: E402
    AnalyticalPlayer,
    BallModel,
    RacketArm,
    RacketTrajectory,
    Table,
    impact,
    load_tt_arm_model,
    perturbed_model,
    predict_hit,
    quintic,
    racket_for_return,
    racket_on_ball_grid,
    simulate_ball,
    solve_return,
)

G = 9.81
NO_DRAG = BallModel(drag=0.0)
SERVE = ([0.0, 1.6, 1.0], [0.0, -5.0, 2.5])


@pytest.fixture(scope="module")
def arm() -> RacketArm:
    return RacketArm()


@pytest.fixture(scope="module")
def player(arm: RacketArm) -> AnalyticalPlayer:
    return AnalyticalPlayer(arm)


# ------------------------------------------------------------------------------------ ball
def test_no_drag_flight_is_the_exact_parabola():
    # off the table (x = 2 m), so nothing but gravity acts
    p0 = np.array([[2.0, 0.3, 3.0], [2.5, -1.0, 2.0]])
    v0 = np.array([[0.5, -2.0, 3.0], [-1.0, 4.0, 0.0]])
    f = simulate_ball(p0, v0, 500, model=NO_DRAG)
    t = f.t[None, :, None]
    expected = p0[:, None] + v0[:, None] * t + 0.5 * np.array([0, 0, -G]) * t**2
    assert_allclose(f.position, expected, rtol=0, atol=1e-10)
    assert_allclose(f.velocity[:, -1], v0 + np.array([0, 0, -G]) * f.t[-1], atol=1e-10)
    assert f.bounces.tolist() == [0, 0]


def test_drag_flight_matches_an_independent_ode_solver():
    from scipy.integrate import solve_ivp

    cd = 0.14
    p0, v0 = np.array([2.0, 0.0, 2.0]), np.array([1.0, 6.0, 3.0])

    def rhs(_t, y):
        v = y[3:]
        return np.concatenate([v, -cd * np.linalg.norm(v) * v - [0, 0, G]])

    sol = solve_ivp(rhs, (0, 0.6), np.concatenate([p0, v0]), rtol=1e-11, atol=1e-12, t_eval=[0.6])
    f = simulate_ball(p0, v0, 600, model=BallModel(drag=cd))
    assert_allclose(f.position[0, -1], sol.y[:3, 0], atol=2e-6)
    assert_allclose(f.velocity[0, -1], sol.y[3:, 0], atol=2e-6)
    # drag does slow the ball: clearly different from the drag-free parabola
    free = simulate_ball(p0, v0, 600, model=NO_DRAG)
    assert np.linalg.norm(free.position[0, -1] - f.position[0, -1]) > 0.05


def test_bounce_restitution_and_friction():
    table = Table()
    e, k = 0.9, 0.85
    h0 = 0.5  # drop height of the ball's bottom above the table top
    z0 = table.height + 0.02 + h0
    f = simulate_ball(
        [0.0, -0.5, z0],
        [0.4, 0.0, 0.0],
        1000,
        model=BallModel(drag=0.0, table_restitution=e, table_friction=k),
    )
    z = f.position[0, :, 2]
    i = int(np.argmax(f.velocity[0, :, 2] > 0))  # first step after the bounce
    apex = z[i:].max() - (table.height + 0.02)
    assert_allclose(apex, e**2 * h0, rtol=2e-4)  # exact up to the 1 ms sampling of the apex
    assert f.bounces[0] >= 1
    assert_allclose(f.velocity[0, i, 0], k * 0.4, rtol=1e-12)
    # the bounce point: the free fall time from h0 at 0.4 m/s
    assert_allclose(f.first_bounce[0], [0.4 * np.sqrt(2 * h0 / G), -0.5], atol=1e-9)


def test_ball_stops_at_the_net():
    f = simulate_ball([0.0, -0.5, 0.85], [0.0, 5.0, 0.0], 300, model=NO_DRAG)
    assert f.net[0]
    assert abs(f.position[0, -1, 1]) < 1e-12
    assert f.landing_step[0] == -1  # no racket contact: no landing recorded


def test_impact_reflects_the_relative_normal_velocity():
    rng = np.random.default_rng(0)
    v, vr = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    n = rng.normal(size=(5, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out = impact(v, vr, 3.0 * n, 0.7)  # the normal is normalised inside
    rel_in, rel_out = v - vr, out - vr
    assert_allclose(np.sum(rel_out * n, 1), -0.7 * np.sum(rel_in * n, 1), atol=1e-12)
    tang = rel_in - np.sum(rel_in * n, 1, keepdims=True) * n
    assert_allclose(rel_out - np.sum(rel_out * n, 1, keepdims=True) * n, tang, atol=1e-12)


def test_racket_for_return_inverts_the_impact():
    rng = np.random.default_rng(1)
    v_in = rng.normal(size=(4, 3)) + [0, -3, 0]
    v_out = rng.normal(size=(4, 3)) + [0, 5, 2]
    n, vr = racket_for_return(v_in, v_out, 0.8)
    assert_allclose(impact(v_in, vr, n, 0.8), v_out, atol=1e-12)
    assert_allclose(np.linalg.norm(np.cross(vr, n), axis=1), 0.0, atol=1e-12)


def test_solve_return_lands_on_the_target():
    pos = np.array([[0.0, -1.6, 1.0], [0.2, -1.6, 1.1]])
    tgt = np.array([[0.0, 0.9], [-0.4, 0.6]])
    v = solve_return(pos, tgt, 0.55)
    f = simulate_ball(pos, v, 700)
    assert_allclose(f.first_bounce, tgt, atol=1e-4)
    assert not f.net.any()


def test_predict_hit_is_the_simulated_state_at_the_plane():
    hp = predict_hit(*SERVE, hitting_y=-1.6)
    assert hp.valid[0]
    f = simulate_ball(*SERVE, 1500)
    k = int(hp.step[0])
    assert f.position[0, k, 1] <= -1.6 < f.position[0, k - 1, 1]
    assert_allclose(hp.position[0], f.position[0, k], atol=1e-12)
    assert_allclose(hp.velocity[0], f.velocity[0, k], atol=1e-12)
    assert_allclose(hp.t[0], k * 1e-3)
    # a ball into the net never reaches the plane: invalid, NaN state
    bad = predict_hit([[0.0, 1.6, 0.9], SERVE[0]], [[0.0, -5.0, 0.0], SERVE[1]])
    assert bad.valid.tolist() == [False, True]
    assert np.isnan(bad.position[0]).all() and np.isnan(bad.t[0])


def test_inputs_are_not_mutated_and_results_are_read_only():
    p0 = np.array([[0.0, 1.6, 1.0]])
    v0 = np.array([[0.0, -5.0, 2.5]])
    p_copy, v_copy = p0.copy(), v0.copy()
    f = simulate_ball(p0, v0, 50)
    hp = predict_hit(p0, v0)
    assert_allclose(p0, p_copy, atol=0)
    assert_allclose(v0, v_copy, atol=0)
    for arr in (f.position, f.velocity, f.hit_step, f.net, hp.position, hp.valid):
        with pytest.raises(ValueError, match="read-only"):
            arr[...] = 0


def test_table_halves():
    tb = Table()
    pts = np.array([[0.0, 0.5], [0.0, -0.5], [0.8, 0.5], [0.0, 1.4]])
    assert tb.on_table(pts).tolist() == [True, True, False, False]
    assert tb.on_opponent_half(pts).tolist() == [True, False, False, False]


# ------------------------------------------------------------------------------------ arm
def test_model_has_racket_site():
    m = load_tt_arm_model()
    assert m.nv == 7 and m.nq == 7
    assert m.site("racket").id >= 0


def test_ik_reaches_random_reachable_poses(arm: RacketArm, player: AnalyticalPlayer):
    rng = np.random.default_rng(2)
    for _ in range(5):
        q_true = np.array(player.q_nominal) + rng.normal(0, 0.15, 7)
        pos, nrm = arm.racket_pose(q_true)
        res = arm.inverse_kinematics(pos[0], nrm[0], q_init=player.q_nominal)
        assert res.converged
        p2, n2 = arm.racket_pose(res.q)  # independent forward kinematics
        assert_allclose(p2[0], pos[0], atol=1e-5)
        assert abs(abs(float(n2[0] @ nrm[0])) - 1.0) < 1e-9


def test_racket_velocity_matches_finite_differences(arm: RacketArm, player: AnalyticalPlayer):
    q = np.array(player.q_nominal)
    qd = arm.joint_velocity(q, [0.3, 1.5, 0.6])
    h = 1e-6
    (pp,), (nrm_p,) = arm.racket_pose(q + h * qd)
    (pm,), (nrm_m,) = arm.racket_pose(q - h * qd)
    st = arm.racket_states(np.concatenate([q, qd])[None])
    assert_allclose(st.velocity[0], [0.3, 1.5, 0.6], atol=1e-9)
    assert_allclose((pp - pm) / (2 * h), st.velocity[0], atol=1e-6)
    # the normal does not turn (only spin about the normal is allowed)
    assert_allclose((nrm_p - nrm_m) / (2 * h), 0.0, atol=1e-6)
    assert_allclose(np.cross(st.angular_velocity[0], st.normal[0]), 0.0, atol=1e-9)


def test_spin_free_joint_velocity_leaves_the_spin_about_the_normal_free(
    arm: RacketArm, player: AnalyticalPlayer
):
    q = np.array(player.q_nominal)
    w = np.array([0.4, -0.2, 0.7])
    qd = arm.joint_velocity(q, [0.3, 1.5, 0.6], w, spin_free=True)
    st = arm.racket_states(np.concatenate([q, qd])[None])
    n = st.normal[0]
    proj = np.eye(3) - np.outer(n, n)
    assert_allclose(st.velocity[0], [0.3, 1.5, 0.6], atol=1e-9)
    # the normal turns as prescribed by w; the spin about n is whatever costs least
    assert_allclose(proj @ st.angular_velocity[0], proj @ w, atol=1e-9)
    # least norm: no smaller qd meets the same (projected) constraints, checked by brute force
    unit = np.eye(7)  # the Jacobian's columns, from racket_states of unit joint velocities
    rows = np.vstack(
        [
            np.column_stack([arm.racket_states(np.r_[q, e][None]).velocity[0] for e in unit]),
            proj
            @ np.column_stack(
                [arm.racket_states(np.r_[q, e][None]).angular_velocity[0] for e in unit]
            ),
        ]
    )
    ref = np.linalg.pinv(rows) @ np.concatenate([[0.3, 1.5, 0.6], proj @ w])
    assert_allclose(qd, ref, atol=1e-8)
    # spin_free=False prescribes the full angular velocity
    qd_full = arm.joint_velocity(q, [0.3, 1.5, 0.6], w)
    assert_allclose(arm.racket_states(np.r_[q, qd_full][None]).angular_velocity[0], w, atol=1e-9)
    with pytest.raises(TypeError, match="`spin_free` must be a bool"):
        arm.joint_velocity(q, [0.3, 1.5, 0.6], spin_free=1)  # type: ignore[arg-type]


def test_run_applies_the_measurement_delay(arm: RacketArm, player: AnalyticalPlayer):
    seen: list[np.ndarray] = []

    def policy(k, y):
        seen.append(np.array(y))
        return np.full(7, 1.0)

    run = arm.run(policy, q0=player.q_rest, n_steps=5, dt=0.002, measurement_delay=1)
    assert_allclose(seen[0], run.states[0])
    for k in range(1, 5):
        assert_allclose(seen[k], run.states[k - 1])
    # the ZOH double integrator at the control instants (constant acceleration 1)
    t = run.t
    assert_allclose(run.states[:, :7], player.q_rest + 0.5 * t[:, None] ** 2, atol=1e-9)
    assert run.racket.position.shape == (6, 3)


def test_quintic_boundary_conditions():
    t = np.linspace(0.0, 0.5, 5001)
    q, qd = quintic([0.1, -0.2], [0.0, 1.0], [1.0, 0.5], [3.0, -2.0], 0.5, t)
    assert_allclose(q[[0, -1]], [[0.1, -0.2], [1.0, 0.5]], atol=1e-12)
    assert_allclose(qd[[0, -1]], [[0.0, 1.0], [3.0, -2.0]], atol=1e-12)
    assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=1e-6)
    acc = np.gradient(qd, t, axis=0, edge_order=2)
    assert_allclose(acc[[0, -1]], 0.0, atol=1e-3)


def test_racket_on_ball_grid_interpolates_and_blanks(arm: RacketArm, player: AnalyticalPlayer):
    run = arm.run(lambda k, y: np.full(7, 2.0), q0=player.q_rest, n_steps=10, dt=0.002)
    rk = racket_on_ball_grid([run], [0.005], 40)
    assert np.isnan(rk.position[0, :5]).all() and np.isnan(rk.position[0, 26:]).all()
    # on the run's own instants: exactly the run's racket
    assert_allclose(rk.position[0, 5:26:2], run.racket.position, atol=1e-12)
    # in between: the racket of the state half-way (the plant is a ZOH double integrator)
    t_mid = 0.001
    q_mid = player.q_rest + 0.5 * 2.0 * t_mid**2
    (p_mid,), _ = arm.racket_pose(q_mid)
    assert_allclose(rk.position[0, 6], p_mid, atol=1e-7)


# ------------------------------------------------------------------------- analytical player
def test_analytical_strokes_return_the_ball_to_the_target(player: AnalyticalPlayer):
    serves_p = np.array([SERVE[0], [0.4, 1.6, 1.0]])
    serves_v = np.array([SERVE[1], [-0.5, -5.0, 2.3]])
    targets = np.array([[0.0, 0.95], [-0.45, 0.7]])
    plan = player.plan(serves_p, serves_v, targets)
    assert plan.valid.all()
    dt = 0.002
    t, q, qd = player.strokes(plan, dt=dt)
    k_hit = round(player.swing_time / dt)
    assert_allclose(q[:, k_hit], plan.q, atol=1e-12)
    assert_allclose(qd[:, k_hit], plan.qd, atol=1e-12)
    assert_allclose(q[:, 0], np.broadcast_to(player.q_rest, (2, 7)), atol=1e-12)
    acc = np.diff(qd, axis=1) / dt
    runs = []
    for i in range(2):  # executed on the arm by inverse dynamics, tracking the stroke

        def policy(k, y, i=i):
            return acc[i, k] + 400.0 * (q[i, k] - y[:7]) + 40.0 * (qd[i, k] - y[7:])

        runs.append(player.arm.run(policy, q0=q[i, 0], n_steps=k_hit + 50, dt=dt))
    racket = racket_on_ball_grid(runs, plan.t_hit - player.swing_time, 1600)
    f = simulate_ball(serves_p, serves_v, 1600, racket=racket)
    assert (f.hit_step >= 0).all()
    assert_allclose(f.landing, targets, atol=0.02)
    assert not f.net.any()


def test_player_marks_impossible_balls_invalid(player: AnalyticalPlayer):
    # the first ball goes into the net: no hitting plan, the second is fine
    plan = player.plan([[0.0, 1.6, 0.9], SERVE[0]], [[0.0, -5.0, 0.0], SERVE[1]], [0.0, 0.9])
    assert plan.valid.tolist() == [False, True]
    assert np.isnan(plan.t_hit[0]) and np.isnan(plan.racket_position[0]).all()
    assert_allclose(plan.q[0], player.q_nominal)
    assert_allclose(plan.qd[0], 0.0)


def test_player_racket_meets_the_predicted_ball(player: AnalyticalPlayer):
    plan = player.plan(*SERVE, [0.45, 0.7])
    (pos,), (nrm,) = player.arm.racket_pose(plan.q)
    assert_allclose(pos, plan.racket_position[0], atol=1e-5)
    gap = float((plan.ball_position[0] - pos) @ nrm)
    assert_allclose(abs(gap), 0.026, atol=1e-5)  # ball radius + half the blade thickness


# ------------------------------------------------------------------------------ validation
def test_validation_errors(arm: RacketArm, player: AnalyticalPlayer):
    with pytest.raises(ValueError, match="table_restitution"):
        BallModel(table_restitution=1.5)
    with pytest.raises(ValueError, match="dt"):
        BallModel(dt=0.0)
    with pytest.raises(ValueError, match="length"):
        Table(length=-1.0)
    with pytest.raises(TypeError, match="model"):
        simulate_ball(*SERVE, 10, model="ball")
    with pytest.raises(TypeError, match="table"):
        simulate_ball(*SERVE, 10, table=1)
    with pytest.raises(ValueError, match="must match"):
        simulate_ball([[0, 0, 1], [0, 0, 1]], [0, 0, 0], 10)
    with pytest.raises(ValueError, match="position"):
        simulate_ball([0, 0], [0, 0, 0], 10)
    with pytest.raises(ValueError, match="n_steps"):
        simulate_ball(*SERVE, 0)
    with pytest.raises(TypeError, match="racket"):
        simulate_ball(*SERVE, 10, racket=np.zeros((1, 11, 3)))
    nan = np.full((1, 6, 3), np.nan)
    with pytest.raises(ValueError, match="racket"):
        simulate_ball(*SERVE, 10, racket=RacketTrajectory(nan, nan, nan, nan))
    with pytest.raises(ValueError, match="normal"):
        RacketTrajectory(nan, np.zeros((1, 5, 3)), nan, nan)
    with pytest.raises(ValueError, match="restitution"):
        impact([0, 0, 1], [0, 0, 0], [0, 0, 1], 2.0)
    with pytest.raises(ValueError, match="no impact"):
        racket_for_return([0, 1, 0], [0, 1, 0], 0.8)
    with pytest.raises(ValueError, match="did not converge"):
        solve_return([0.0, -1.6, 1.0], [0.0, 0.9], 0.55, max_iter=1)
    with pytest.raises(ValueError, match="flight_time"):
        solve_return([0.0, -1.6, 1.0], [0.0, 0.9], 0.0)
    with pytest.raises(ValueError, match="max_time"):
        predict_hit(*SERVE, max_time=-1.0)
    with pytest.raises(TypeError, match="hitting_y"):
        predict_hit(*SERVE, hitting_y="far")
    with pytest.raises(TypeError, match="model"):
        RacketArm(model="arm")
    with pytest.raises(ValueError, match="racket"):
        from promp.sim import load_arm_model

        RacketArm(load_arm_model())  # arm7 has no racket site
    with pytest.raises(ValueError, match="normal"):
        arm.inverse_kinematics([0, -1.6, 1.0], [0, 0, 0], q_init=player.q_nominal)
    with pytest.raises(ValueError, match="q_init"):
        arm.inverse_kinematics([0, -1.6, 1.0], [0, 1, 0], q_init=np.zeros(6))
    with pytest.raises(ValueError, match="measurement_delay"):
        arm.run(
            lambda k, y: np.zeros(7), q0=player.q_rest, n_steps=2, dt=0.002, measurement_delay=-1
        )
    with pytest.raises(ValueError, match="duration"):
        quintic([0.0], [0.0], [1.0], [0.0], 0.0, [0.0])
    with pytest.raises(TypeError, match="arm"):
        AnalyticalPlayer("arm")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="q_rest"):
        AnalyticalPlayer(arm, q_rest=np.zeros(3))
    plan = player.plan(*SERVE, [0.0, 0.9])
    with pytest.raises(ValueError, match="divide"):
        player.strokes(plan, dt=0.003)
    run = arm.run(lambda k, y: np.zeros(7), q0=player.q_rest, n_steps=2, dt=0.002)
    with pytest.raises(ValueError, match="t_start"):
        racket_on_ball_grid([run], [0.0, 0.1], 10)


# ------------------------------------------------------------------------------ experiment
# ------------------------------------------------------------------------ imperfect plant
def test_perturbed_model_scales_masses_and_inertias_only():
    m = load_tt_arm_model()
    p = perturbed_model(m, 0.15, rng=3)
    has_mass = m.body_mass > 0
    ratio = p.body_mass[has_mass] / m.body_mass[has_mass]
    assert_allclose(np.abs(ratio - 1.0), 0.15, atol=1e-12)
    assert len(set(np.sign(ratio - 1.0))) == 2  # both signs occur (random per link)
    assert_allclose(
        p.body_inertia[has_mass] / m.body_inertia[has_mass], ratio[:, None] * np.ones(3)
    )
    assert_allclose(p.body_pos, m.body_pos)  # the kinematics are untouched
    assert m.body_mass[1] == load_tt_arm_model().body_mass[1]  # the caller's model unchanged
    # fixed per seed, and the unperturbed copy is exact
    assert_allclose(perturbed_model(m, 0.15, rng=3).body_mass, p.body_mass)
    assert_allclose(perturbed_model(m, 0.0, rng=3).body_mass, m.body_mass)


def test_perturbed_model_really_changes_the_torques(arm: RacketArm, player: AnalyticalPlayer):
    from promp.sim import ArmSimulator

    m = arm.model
    exact = ArmSimulator(m)
    wrong = ArmSimulator(m, inverse_model=perturbed_model(m, 0.2, rng=0))
    q, qd, qdd = player.q_rest + 0.1, np.full(7, 0.5), np.linspace(-20.0, 20.0, 7)
    tau, tau_w = exact.inverse_dynamics(q, qd, qdd), wrong.inverse_dynamics(q, qd, qdd)
    rel = np.linalg.norm(tau_w - tau) / np.linalg.norm(tau)
    assert 0.02 < rel < 0.2  # every link off by 20 %, the signs mixed
    # brute force: the torque of a model whose masses/inertias are scaled by hand
    by_hand = load_tt_arm_model()
    by_hand.body_mass[:] = perturbed_model(m, 0.2, rng=0).body_mass
    by_hand.body_inertia[:] = perturbed_model(m, 0.2, rng=0).body_inertia
    assert_allclose(tau_w, ArmSimulator(by_hand).inverse_dynamics(q, qd, qdd), rtol=1e-12)
    # so the plant no longer realises the commanded acceleration: tracking is imperfect
    policy = lambda k, y: np.full(7, 5.0)  # noqa: E731
    r_exact = arm.run(policy, q0=player.q_rest, n_steps=20, dt=0.002)
    r_wrong = arm.run(
        policy, q0=player.q_rest, n_steps=20, dt=0.002, simulator=arm.plant(id_model_error=0.2)
    )
    assert_allclose(r_exact.states[:, :7], player.q_rest + 2.5 * r_exact.t[:, None] ** 2, atol=1e-9)
    assert np.max(np.abs(r_wrong.states - r_exact.states)) > 1e-4


def test_torque_limits_clip(arm: RacketArm, player: AnalyticalPlayer):
    limit = np.array([5.0, 5.0, 5.0, 5.0, 1.0, 1.0, 1.0])
    plant = arm.plant(torque_limit=limit)
    policy = lambda k, y: np.full(7, 200.0)  # noqa: E731  (far more than the limits allow)
    run = arm.run(policy, q0=player.q_rest, n_steps=10, dt=0.002, simulator=plant)
    assert run.torques is not None and run.saturated is not None
    assert np.all(np.abs(run.torques) <= limit + 1e-12)
    assert np.all(run.saturated)
    free = arm.run(policy, q0=player.q_rest, n_steps=10, dt=0.002)
    assert not np.any(free.saturated)
    assert np.max(np.abs(free.torques)) > 5.0
    # clipped torques: the arm falls behind the commanded acceleration
    assert np.all(np.abs(run.states[-1, 7:]) < np.abs(free.states[-1, 7:]))


def test_the_lag_delays_the_reading_on_the_imperfect_plant(
    arm: RacketArm, player: AnalyticalPlayer
):
    plant = arm.plant(torque_limit=100.0, id_model_error=0.1, rng=1)
    seen: list[np.ndarray] = []

    def policy(k, y):
        seen.append(np.array(y))
        return np.full(7, 1.0)

    run = arm.run(
        policy, q0=player.q_rest, n_steps=6, dt=0.002, measurement_delay=1, simulator=plant
    )
    for k in range(1, 6):
        assert_allclose(seen[k], run.states[k - 1])  # the reading of the previous step
        assert not np.allclose(seen[k], run.states[k])
    seen.clear()
    run2 = arm.run(
        policy, q0=player.q_rest, n_steps=6, dt=0.002, measurement_delay=2, simulator=plant
    )
    assert_allclose(seen[4], run2.states[2])


def test_plant_and_simulator_validation(arm: RacketArm, player: AnalyticalPlayer):
    from promp.sim import ArmSimulator

    with pytest.raises(ValueError, match="relative_error"):
        perturbed_model(arm.model, 1.0)
    with pytest.raises(ValueError, match="relative_error"):
        perturbed_model(arm.model, -0.1)
    with pytest.raises(TypeError, match="model"):
        perturbed_model("arm", 0.1)
    with pytest.raises(TypeError, match="simulator"):
        arm.run(lambda k, y: np.zeros(7), q0=player.q_rest, n_steps=2, dt=0.002, simulator=3)
    with pytest.raises(TypeError, match="inverse_model"):
        ArmSimulator(arm.model, inverse_model="x")
    two = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint type='hinge'/><geom size='0.1'/></body></worldbody>"
        "</mujoco>"
    )
    with pytest.raises(ValueError, match="inverse_model"):
        ArmSimulator(arm.model, inverse_model=two)
    with pytest.raises(ValueError, match="simulator"):
        arm.run(
            lambda k, y: np.zeros(7),
            q0=player.q_rest,
            n_steps=2,
            dt=0.002,
            simulator=ArmSimulator(two),
        )
    with pytest.raises(ValueError, match="torque_limit"):
        arm.plant(torque_limit=-1.0)


def test_dmp_affine_law_is_the_dmp_acceleration(player: AnalyticalPlayer):
    from promp.dmp import DMP
    from promp.experiments.common import dmp_controller

    t = 0.002 * np.arange(251)
    q = player.q_rest + np.outer(np.sin(np.pi * t / t[-1]), np.linspace(0.1, 0.7, 7))
    dmp = DMP.fit(t, q, n_basis=15).with_goal(q[-1] + 0.05, goal_velocity=np.full(7, 0.3))
    ctl = dmp_controller(dmp, t)
    rng = np.random.default_rng(0)
    for k in (0, 40, 125, 249):
        y = rng.normal(size=14)
        assert_allclose(
            ctl.K[k] @ y + ctl.k[k], dmp.acceleration(t[k], y[:7], y[7:]), rtol=1e-10, atol=1e-9
        )


@pytest.fixture(scope="module")
def experiment():
    from promp.experiments import table_tennis

    return table_tennis._run(table_tennis.Settings(), quick=True, seed=0, combos=(0, 7), n_trials=2)


def test_experiment_metrics_and_sweep(experiment):
    m = experiment.metrics
    for meth in ("promp", "dmp"):
        assert np.isfinite(m[f"{meth}.hit_only_error_mean"])
        assert m[f"{meth}.hit_only_error_mean"] <= m[f"{meth}.overall_error_mean"] + 1e-12
        assert len(m[f"{meth}.hit_only_error_mean_per_combination"]) == 2
        assert 0.0 <= m[f"{meth}.overall_saturation"] <= 1.0
    sweep = m["estimation_noise_sweep"]
    assert [r["level"] for r in sweep] == [0.0, 1.0, 2.0]
    for r in sweep:
        for meth in ("promp", "dmp"):
            assert {f"{meth}_error_mean", f"{meth}_success_rate"} <= set(r)
    # the sweep's levels 0 and 1 are the two conditions reported in full
    assert sweep[1]["promp_error_mean"] == pytest.approx(m["promp.overall_error_mean"])
    assert sweep[0]["dmp_success_rate"] == pytest.approx(m["exec_only.dmp.overall_success_rate"])
    assert len(m["paired_wilcoxon_p_per_combination"]) == 2
    assert len(m["paired_error_difference_per_combination"]) == 2
    p = experiment.parameters
    assert p["sensor_delay_steps"] == 1 and p["id_model_error"] > 0
    assert len(p["torque_limit"]) == 7
    assert_allclose(p["torque_limit"], 1.5 * np.array(m["demo_torque_peak"]), rtol=1e-3)


def test_quick_experiment_returns_finite_metrics(experiment):
    from promp.experiments.common import Claim, ExperimentResult

    res = experiment
    assert isinstance(res, ExperimentResult)
    assert res.name == "table_tennis"
    assert set(res.metric_docs) == set(res.metrics)
    for key, value in res.metrics.items():
        if key == "combinations":
            continue
        if "wilcoxon_p" in key or "contact_offset" in key or "hit_only" in key:
            continue  # NaN when all paired differences are zero / a combination has no hit
        if key == "estimation_noise_sweep":
            value = [v for r in value for k, v in r.items() if "wilcoxon" not in k]
        vals = np.atleast_1d(np.asarray(value, dtype=float))
        assert np.all(np.isfinite(vals)), key
    assert len(res.metrics["promp.error_mean"]) == 2
    # with exact ball states the noisy execution still returns every ball near the target
    assert res.metrics["exec_only.promp.overall_success_rate"] == 1.0
    assert res.metrics["exec_only.dmp.overall_success_rate"] == 1.0
    assert all(isinstance(c, Claim) for c in res.claims)
    assert "table_tennis" in res.figures


def test_experiment_survives_estimates_without_a_hitting_plan():
    from dataclasses import replace

    from promp.experiments import table_tennis

    # a wild estimate (1 m/s velocity noise) may predict no legal hit: no stroke, a miss
    s = replace(table_tennis.Settings(), est_velocity_std=1.0, estimation_noise_levels=(0.0, 1.0))
    res = table_tennis._run(s, quick=True, seed=1, combos=(0,), n_trials=4)
    m = res.metrics
    assert 0 < m["invalid_plans"] < 4  # valid and invalid plans in one batch
    assert np.all(np.isfinite(m["promp.error_mean"])) and np.all(np.isfinite(m["dmp.error_mean"]))
    assert m["exec_only.invalid_plans"] == 0
