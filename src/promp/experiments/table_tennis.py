"""Table tennis (seed Section IV-A, Fig. 5-6): a ProMP conditioned on the hitting state vs a DMP.

Setup (all in :mod:`promp.sim.table_tennis`; its docstring lists the physical simplifications).
A ball is served from the opponent's side in one of five initial states, bounces once on the
robot's half and is returned by a 7-DoF arm (MuJoCo, driven through inverse dynamics) to one of
three targets on the opponent's half: 15 combinations. The analytical player computes, for a ball
state and a target, the hitting state ``(q*, qd*)`` at the hitting plane and a quintic stroke
rest -> hit (0.5 s) -> rest (0.5 s); its strokes are the demonstrations: four per combination,
each for the combination's serve perturbed by small noise (1 cm, 5 cm/s), so 60 in all.

Methods, executed on the same arm with the same noise:

``promp``
    One ProMP (25 Gaussian basis functions per joint, EM) learned from all 60 strokes; per trial
    conditioned on ``q*`` and ``qd*`` (exactly) at the hitting time of the stroke and executed
    by its feedback controller (discrete design, ``promp.FeedbackController``, designed for the
    plant's ``Sigma_u`` and its one-period measurement lag, ``sensor_delay=1``, run through a
    :class:`promp.ControllerRunner` that predicts the state over the lag).
``dmp``
    A DMP (30 basis functions, the moving goal of the seed's ref. [3]) learned on the rest ->
    hit part of the one demonstration closest to the demonstrations' mean (Euclidean distance of
    the joint trajectories); per trial its goal and goal velocity are set to ``q*`` and ``qd*``
    (``DMP.with_goal``), its built-in generalisation.

A trial: the ball's initial state is estimated with zero-mean Gaussian noise (position std
``est_position_std`` per axis, velocity std ``est_velocity_std``); the analytical player
predicts the hitting time and state from the *estimate*, so the estimate also sets when the
stroke starts (the "delay before the execution" of the seed). The arm runs with control noise
``Sigma_u = control_noise * I`` (acceleration noise ``N(0, Sigma_u / dt)`` per 2 ms control
period) and reads its state with a lag of one control period (as in the seed's simulation). The
true ball is then simulated against the executed racket. Both methods see the same estimates and
the same noise draws in each trial (paired comparison).

Two conditions, each 15 combinations x 20 trials (quick: 3 x 3): with the estimation noise
above (the Fig. 6 analogue), and a diagnostic without estimation noise (exact ball state,
control noise and lag only), in which each execution is also repeated without control noise to
measure the noise-induced racket velocity deviation at the planned hitting time ``t*`` and
+/- 10 and 20 ms around it (``racket_velocity_deviation``). With an estimated ball the racket
meets the ball away from ``t*`` (``contact_offset_ms``): how accurate an execution is around
``t*``, not only at ``t*``, decides the return.

Landing error: the distance from the target to where the ball first reaches the table-top
plane after passing the hitting plane: on the return flight after a hit, behind the robot after a
miss (a miss therefore counts with an error of about 3 m). Success (seed): the ball lands on the
opponent's half within 0.4 m of the target.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from promp.basis import GaussianBasis
from promp.control import ControllerRunner, ControlNoiseWarning, FeedbackController
from promp.dmp import DMP
from promp.primitive import ProMP
from promp.sim.table_tennis import (
    AnalyticalPlayer,
    BallFlight,
    racket_on_ball_grid,
    simulate_ball,
)

from .common import Claim, ExperimentResult, Table, fmt, new_figure

FloatArray = NDArray[np.float64]

NAME = "table_tennis"

SERVES = (  # initial ball (position, velocity) on the opponent's side
    ((0.0, 1.6, 1.0), (0.0, -5.0, 2.5)),
    ((0.4, 1.6, 1.0), (-0.5, -5.0, 2.3)),
    ((-0.4, 1.6, 1.0), (0.5, -5.2, 2.2)),
    ((-0.45, 1.6, 1.05), (0.35, -4.6, 2.6)),
    ((0.4, 1.6, 0.95), (-0.43, -5.5, 2.2)),
)
TARGETS = ((0.0, 0.95), (0.45, 0.7), (-0.45, 0.7))
COMBINATIONS = tuple((s, g) for s in range(len(SERVES)) for g in range(len(TARGETS)))
QUICK_COMBINATIONS = (0, 7, 14)
SUCCESS_RADIUS = 0.4  # m (seed, Fig. 6)
OFFSETS_MS = (-20, -10, 0, 10, 20)  # around the planned hitting time, for the deviation profile
METHODS = ("promp", "dmp")
LABELS = {"promp": "ProMP (conditioned on q*, qd*)", "dmp": "DMP (goal q*, goal velocity qd*)"}


@dataclass(frozen=True)
class Settings:
    """The parameters that matter (reported with the results).

    Attributes
    ----------
    n_demos_per_combination, demo_position_std, demo_velocity_std : demonstrations per
        combination and the noise (m, m/s, per axis) on the serve that makes them differ.
    est_position_std, est_velocity_std : the ball-state estimation noise (m, m/s, per axis).
        1 cm is a typical stereo-vision position error; a least-squares velocity over 10 frames
        at 100 Hz with that position noise has a std of about 0.1 m/s. Chosen before the runs
        and the same for both methods.
    control_noise : ``Sigma_u = control_noise * I`` (rad^2/s^3), the acceleration noise.
    measurement_delay : control periods of lag on the measured joint state (the seed: one).
    dt : control period (s).
    n_basis, dmp_n_basis : basis functions per joint of the ProMP and the DMP.
    after_hit : seconds of the stroke executed after the planned hitting time.
    ball_time : seconds of ball simulation from the serve.
    """

    n_demos_per_combination: int = 4
    demo_position_std: float = 0.01
    demo_velocity_std: float = 0.05
    est_position_std: float = 0.01
    est_velocity_std: float = 0.1
    control_noise: float = 0.5
    measurement_delay: int = 1
    dt: float = 0.002
    n_basis: int = 25
    dmp_n_basis: int = 30
    after_hit: float = 0.1  # s of the stroke executed after the hitting time
    ball_time: float = 1.7  # s of ball simulation


@dataclass(frozen=True)
class _Trials:
    error: FloatArray  # (n_trials,)
    success: NDArray[np.bool_]
    hit: NDArray[np.bool_]
    q_error: FloatArray  # mean |q(t*) - q*| over joints (rad)
    qd_error: FloatArray  # mean |qd(t*) - qd*| over joints (rad/s)
    racket_error: FloatArray  # |racket(t*) - planned racket centre| (m)
    shape_rmse: FloatArray  # RMSE over the swing to the player's stroke (rad)
    peak_acceleration: FloatArray  # max |u| commanded (rad/s^2)
    contact_offset: FloatArray  # actual - planned contact time (ms), NaN without contact
    velocity_deviation: FloatArray | None  # (n, len(OFFSETS_MS)) noise-induced racket |dv|
    design_warnings: int = 0  # ProMP controllers whose design warned (ControlNoiseWarning)
    invalid_plans: int = 0  # trials whose estimate gave no valid hitting plan (no stroke)


def run(*, quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run the table-tennis experiment (seed Fig. 6).

    Parameters
    ----------
    quick : 3 of the 15 combinations with 3 trials each (the full run: 15 x 20).
    seed : seeds the demonstrations, the estimation noise and the control noise.

    Returns
    -------
    ExperimentResult
    """
    return _run(Settings(), quick=quick, seed=seed)


def _run(
    s: Settings,
    *,
    quick: bool,
    seed: int,
    combos: tuple[int, ...] | None = None,
    n_trials: int | None = None,
) -> ExperimentResult:
    seeds = np.random.SeedSequence([seed, 5]).spawn(3)
    player = AnalyticalPlayer()
    t, q, qd = _demonstrations(player, s, np.random.default_rng(seeds[0]))
    promp_model = ProMP.fit(list(q), GaussianBasis(s.n_basis), dt=s.dt)
    k_hit = round(player.swing_time / s.dt)
    flat = q.reshape(q.shape[0], -1)
    i_dmp = int(np.argmin(np.linalg.norm(flat - flat.mean(axis=0), axis=1)))
    dmp = DMP.fit(
        t[: k_hit + 1],
        q[i_dmp, : k_hit + 1],
        velocities=qd[i_dmp, : k_hit + 1],
        n_basis=s.dmp_n_basis,
    )

    if combos is None:
        combos = QUICK_COMBINATIONS if quick else tuple(range(len(COMBINATIONS)))
    if n_trials is None:
        n_trials = 3 if quick else 20
    conditions = {"": s, "exec_only.": replace(s, est_position_std=0.0, est_velocity_std=0.0)}
    results: dict[str, dict[str, list[_Trials]]] = {}
    for (prefix, sc), sub in zip(conditions.items(), seeds[1:], strict=True):
        gen = np.random.default_rng(sub)
        res: dict[str, list[_Trials]] = {m: [] for m in METHODS}
        for c in combos:
            out = _trials(
                player, promp_model, dmp, c, n_trials, sc, gen, reference=prefix == "exec_only."
            )
            for m in METHODS:
                res[m].append(out[m])
        results[prefix] = res

    metrics: dict[str, Any] = {
        "combinations": [_combo_label(c) for c in combos],
        "n_trials": n_trials,
    }
    docs: dict[str, str] = {
        "combinations": "serve (S1-S5) / target (T1-T3) of each combination",
        "n_trials": "trials per combination",
    }
    for prefix, res in results.items():
        what = "" if not prefix else "without ball-state estimation noise (execution noise only): "
        mm, dd = _metrics(res)
        metrics.update({prefix + k: v for k, v in mm.items()})
        docs.update({prefix + k: what + v for k, v in dd.items()})
    claims = _claims(metrics, len(combos))
    fig = _figure(results[""], results["exec_only."], combos)
    rows = []
    for j, c in enumerate(combos):
        p, d = results[""]["promp"][j], results[""]["dmp"][j]
        rows.append(
            (
                _combo_label(c),
                f"{np.mean(p.error):.3f} ± {np.std(p.error):.3f}",
                f"{np.mean(d.error):.3f} ± {np.std(d.error):.3f}",
                fmt(np.mean(p.success)),
                fmt(np.mean(d.success)),
                fmt(np.mean(p.hit)),
                fmt(np.mean(d.hit)),
            )
        )
    table = Table(
        f"Landing error (m, mean ± std over {n_trials} trials) and success rate "
        f"(< {SUCCESS_RADIUS} m on the opponent's half) per combination",
        (
            "serve/target",
            "ProMP error",
            "DMP error",
            "ProMP success",
            "DMP success",
            "ProMP hit rate",
            "DMP hit rate",
        ),
        tuple(rows),
    )
    rows2 = []
    for prefix, label in (("", "with estimation noise"), ("exec_only.", "execution noise only")):
        for m in METHODS:
            rows2.append(
                (
                    label,
                    LABELS[m],
                    fmt(metrics[f"{prefix}{m}.overall_error_mean"]),
                    fmt(metrics[f"{prefix}{m}.overall_error_median"]),
                    fmt(metrics[f"{prefix}{m}.overall_success_rate"]),
                    fmt(metrics[f"{prefix}{m}.overall_racket_error_at_hit"]),
                    fmt(metrics[f"{prefix}{m}.overall_qd_error_at_hit"]),
                    fmt(metrics[f"{prefix}{m}.overall_shape_rmse"]),
                    fmt(metrics[f"{prefix}{m}.overall_peak_acceleration"]),
                )
            )
    table2 = Table(
        "All trials: landing error (m), success rate, accuracy at the hitting time "
        "(racket centre, m; joint velocity, rad/s), shape RMSE to the player's stroke "
        "(rad) and peak commanded acceleration (rad/s^2)",
        (
            "condition",
            "method",
            "mean error",
            "median error",
            "success",
            "racket err at hit",
            "qd err at hit",
            "shape RMSE",
            "peak |qdd|",
        ),
        tuple(rows2),
    )
    parameters: dict[str, Any] = {
        **asdict(s),
        "n_trials": n_trials,
        "combinations": [_combo_label(c) for c in combos],
        "serves": [list(map(list, sv)) for sv in SERVES],
        "targets": [list(g) for g in TARGETS],
        "success_radius": SUCCESS_RADIUS,
        "n_demos": int(q.shape[0]),
        "dmp_demo_index": i_dmp,
        "hitting_y": player.hitting_y,
        "flight_time": player.flight_time,
        "swing_time": player.swing_time,
        "return_time": player.return_time,
        "ball": "c_d = 0.14 1/m, table e = 0.9 (vertical), k = 0.85 (horizontal), racket e = 0.8",
        "controller": "ProMP: discrete design for the plant's control noise and its "
        "one-period measurement lag (sensor_delay=1, ControllerRunner); DMP: alpha_z = 25, "
        "beta_z = 6.25, moving goal",
    }
    summary = (
        f"{q.shape[0]} demonstrations by the analytical player ({s.n_demos_per_combination} per "
        f"combination); {len(combos)} combinations x {n_trials} trials, under two conditions: "
        f"ball-state estimation noise {s.est_position_std} m / {s.est_velocity_std} m/s (std per "
        "axis; the Fig. 6 analogue) and, as a diagnostic, no estimation noise. Both conditions "
        f"have control noise Σu = {s.control_noise} I and one control period (2 ms) of "
        "measurement lag. Both methods receive the same hitting state from the analytical player "
        "in every trial, so they differ only in how accurately they reach it and along which "
        "path."
    )
    return ExperimentResult(
        NAME, metrics, {NAME: fig}, claims, docs, (table, table2), parameters, summary
    )


def _combo_label(c: int) -> str:
    s, g = COMBINATIONS[c]
    return f"S{s + 1}/T{g + 1}"


def _demonstrations(
    player: AnalyticalPlayer, s: Settings, gen: np.random.Generator
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """All combinations' strokes: ``t (n_steps,)``, ``q, qd (n_demos, n_steps, 7)``."""
    n = s.n_demos_per_combination
    serve_p = np.array([SERVES[si][0] for si, _ in COMBINATIONS], dtype=float)
    serve_v = np.array([SERVES[si][1] for si, _ in COMBINATIONS], dtype=float)
    tgt = np.array([TARGETS[gi] for _, gi in COMBINATIONS], dtype=float)
    p = np.repeat(serve_p, n, axis=0)
    v = np.repeat(serve_v, n, axis=0)
    p = p + gen.normal(0.0, s.demo_position_std, p.shape)
    v = v + gen.normal(0.0, s.demo_velocity_std, v.shape)
    plan = player.plan(p, v, np.repeat(tgt, n, axis=0))
    if not np.all(plan.valid):
        raise RuntimeError("the analytical player failed on a demonstration (no valid hit)")
    return player.strokes(plan, dt=s.dt)


def _landing_error(
    flight: BallFlight, target: FloatArray, z_plane: float, hitting_y: float
) -> FloatArray:
    """Distance from the target to the first table-plane crossing after the hitting plane."""
    err = np.linalg.norm(flight.landing - target, axis=1)
    miss = ~np.isfinite(err)
    for i in np.flatnonzero(miss):  # few: the balls the racket did not return
        pos = flight.position[i]
        past = np.flatnonzero((pos[:, 1] <= hitting_y) & (pos[:, 2] <= z_plane))
        if past.size:
            err[i] = float(np.linalg.norm(pos[past[0], :2] - target))
        else:  # still in the air at the end of the simulation: beyond the hitting plane
            err[i] = float(np.linalg.norm(pos[-1, :2] - target))
    return err


def _trials(
    player: AnalyticalPlayer,
    promp_model: ProMP,
    dmp: DMP,
    combo: int,
    n: int,
    s: Settings,
    gen: np.random.Generator,
    *,
    reference: bool = False,
) -> dict[str, _Trials]:
    """``n`` paired trials of one combination. With ``reference``, each method is also run
    without control noise (same lag) to measure the noise-induced racket velocity deviation
    around the planned hitting time."""
    si, gi = COMBINATIONS[combo]
    p_true = np.tile(np.array(SERVES[si][0], dtype=float), (n, 1))
    v_true = np.tile(np.array(SERVES[si][1], dtype=float), (n, 1))
    target = np.array(TARGETS[gi], dtype=float)
    p_est = p_true + gen.normal(0.0, s.est_position_std, p_true.shape)
    v_est = v_true + gen.normal(0.0, s.est_velocity_std, v_true.shape)
    plan = player.plan(p_est, v_est, target)
    noise_seeds = gen.integers(0, 2**31 - 1, size=n)
    k_hit = round(player.swing_time / s.dt)
    n_arm = k_hit + round(s.after_hit / s.dt)
    t_grid = s.dt * np.arange(n_arm + 1)
    _, q_ref, _ = player.strokes(plan, dt=s.dt)  # what the demonstrator would do
    sigma_u = s.control_noise * np.eye(player.arm.n_dofs)
    nd = player.arm.n_dofs
    runs: dict[str, list[Any]] = {m: [] for m in METHODS}
    peak: dict[str, FloatArray] = {m: np.zeros(n) for m in METHODS}
    ks = [k_hit + round(1e-3 * o / s.dt) for o in OFFSETS_MS]
    dev: dict[str, FloatArray] = {m: np.zeros((n, len(ks))) for m in METHODS}
    n_warned = 0
    for i in range(n):  # MuJoCo is sequential: one execution per trial and method
        if not plan.valid[i]:
            # The estimate predicts no legal hit (or IK fails): the arm stays at rest, a miss.
            for m in METHODS:
                runs[m].append(
                    player.arm.run(
                        lambda k, y: np.zeros(nd), q0=player.q_rest, n_steps=n_arm, dt=s.dt
                    )
                )
            continue
        cond = promp_model.condition(player.swing_time, position=plan.q[i], velocity=plan.qd[i])
        # Designed for the plant it runs on: its control noise Sigma_u and the one-period lag of
        # the joint readings (sensor_delay; the runner predicts over the lag). A warning that the
        # noise exceeds what the (nearly singular) conditioned covariance allows is counted.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ControlNoiseWarning)
            ctl = FeedbackController.from_trajectory(
                cond.trajectory(t_grid), control_noise=sigma_u, sensor_delay=s.measurement_delay
            )
        n_warned += any(issubclass(w.category, ControlNoiseWarning) for w in caught)
        for w in caught:
            if not issubclass(w.category, ControlNoiseWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        adapted = dmp.with_goal(plan.q[i], goal_velocity=plan.qd[i])
        y_rest = np.concatenate([player.q_rest, np.zeros(nd)])

        def promp_policy(c: FeedbackController = ctl, y0: FloatArray = y_rest) -> Any:
            # a fresh runner per execution: it predicts the state over the reading's lag
            run = ControllerRunner(c, initial_state=y0)
            return lambda k, y: run.step(y if k >= c.sensor_delay else None)

        policies = {
            "promp": promp_policy,
            "dmp": lambda d=adapted: lambda k, y: d.acceleration(k * s.dt, y[:nd], y[nd:]),
        }
        for m in METHODS:
            run_ = player.arm.run(
                policies[m](),
                q0=player.q_rest,
                n_steps=n_arm,
                dt=s.dt,
                control_noise=sigma_u,
                measurement_delay=s.measurement_delay,
                rng=int(noise_seeds[i]),
            )
            runs[m].append(run_)
            peak[m][i] = float(np.max(np.abs(run_.accelerations[:k_hit])))
            if reference:
                ref = player.arm.run(
                    policies[m](),
                    q0=player.q_rest,
                    n_steps=n_arm,
                    dt=s.dt,
                    measurement_delay=s.measurement_delay,
                )
                dev[m][i] = np.linalg.norm(
                    run_.racket.velocity[ks] - ref.racket.velocity[ks], axis=1
                )
    t_start = np.where(plan.valid, plan.t_hit - player.swing_time, np.nan)  # NaN: no racket
    bad = ~plan.valid
    n_ball = round(s.ball_time / player.model.dt)
    z_plane = player.table.height + player.model.radius
    out = {}
    for m in METHODS:
        racket = racket_on_ball_grid(runs[m], t_start, n_ball, dt=player.model.dt)
        flight = simulate_ball(
            p_true, v_true, n_ball, model=player.model, table=player.table, racket=racket
        )
        err = _landing_error(flight, target, z_plane, player.hitting_y)
        landed = np.isfinite(flight.landing[:, 0])
        on_half = landed & player.table.on_opponent_half(np.nan_to_num(flight.landing))
        states = np.stack([r.states for r in runs[m]])  # (n, n_arm + 1, 14)
        at_hit = states[:, k_hit]
        racket_hit = np.stack([r.racket.position[k_hit] for r in runs[m]])

        def valid_only(x: FloatArray) -> FloatArray:
            return np.where(bad, np.nan, x)

        out[m] = _Trials(
            error=err,
            success=on_half & ~flight.net & (err < SUCCESS_RADIUS),
            hit=flight.hit_step >= 0,
            q_error=valid_only(np.mean(np.abs(at_hit[:, :nd] - plan.q), axis=1)),
            qd_error=valid_only(np.mean(np.abs(at_hit[:, nd:] - plan.qd), axis=1)),
            racket_error=valid_only(np.linalg.norm(racket_hit - plan.racket_position, axis=1)),
            shape_rmse=valid_only(
                np.sqrt(
                    np.mean((states[:, : k_hit + 1, :nd] - q_ref[:, : k_hit + 1]) ** 2, axis=(1, 2))
                )
            ),
            peak_acceleration=valid_only(peak[m]),
            invalid_plans=int(np.sum(bad)),
            contact_offset=np.where(
                flight.hit_step >= 0, (flight.hit_step * player.model.dt - plan.t_hit) * 1e3, np.nan
            ),
            velocity_deviation=valid_only(dev[m].T).T if reference else None,
            design_warnings=n_warned if m == "promp" else 0,
        )
    return out


def _metrics(results: dict[str, list[_Trials]]) -> tuple[dict[str, Any], dict[str, str]]:
    metrics: dict[str, Any] = {}
    docs: dict[str, str] = {}
    per: dict[str, tuple[str, Callable[[Any], Any], str]] = {
        "error_mean": ("error", np.mean, "mean landing error per combination (m)"),
        "error_std": ("error", np.std, "std of the landing error per combination (m)"),
        "error_median": ("error", np.median, "median landing error per combination (m)"),
        "success_rate": (
            "success",
            np.mean,
            f"fraction landing on the opponent's half within {SUCCESS_RADIUS} m",
        ),
        "hit_rate": ("hit", np.mean, "fraction of trials in which the racket touched the ball"),
        "q_error_at_hit": (
            "q_error",
            _nanmean,
            "mean over trials and joints of |q(t*) - q*| at the stroke's hitting time (rad)",
        ),
        "qd_error_at_hit": (
            "qd_error",
            _nanmean,
            "mean over trials and joints of |qd(t*) - qd*| (rad/s)",
        ),
        "racket_error_at_hit": (
            "racket_error",
            _nanmean,
            "mean distance of the racket centre from the planned one at the hitting time (m)",
        ),
        "shape_rmse": (
            "shape_rmse",
            _nanmean,
            "RMSE over the swing (rest -> hit) between the "
            "executed joint trajectory and the analytical player's stroke for the "
            "same hitting state, mean over trials (rad)",
        ),
        "peak_acceleration": (
            "peak_acceleration",
            _nanmean,
            "max over the swing and joints of the commanded |qdd|, mean over trials (rad/s^2)",
        ),
    }
    overall: dict[str, tuple[str, Callable[[Any], Any]]] = {
        "error_mean": ("error", np.mean),
        "error_median": ("error", np.median),
        "success_rate": ("success", np.mean),
        "hit_rate": ("hit", np.mean),
        "racket_error_at_hit": ("racket_error", _nanmean),
        "qd_error_at_hit": ("qd_error", _nanmean),
        "shape_rmse": ("shape_rmse", _nanmean),
        "peak_acceleration": ("peak_acceleration", _nanmean),
    }
    for m in METHODS:
        for key, (field_, fn, doc) in per.items():
            metrics[f"{m}.{key}"] = [float(fn(getattr(r, field_))) for r in results[m]]
            docs[f"{m}.{key}"] = f"{LABELS[m]}: {doc}"
        for key, (field_, fn) in overall.items():
            allv = np.concatenate([getattr(r, field_) for r in results[m]])
            metrics[f"{m}.overall_{key}"] = float(fn(allv))
            docs[f"{m}.overall_{key}"] = (
                f"{LABELS[m]}: {key.replace('_', ' ')} over all "
                "trials of all combinations (units as above)"
            )
    for m in METHODS:
        off = [np.abs(r.contact_offset) for r in results[m]]
        metrics[f"{m}.contact_offset_ms"] = [_nanmean(o) for o in off]
        docs[f"{m}.contact_offset_ms"] = (
            f"{LABELS[m]}: mean |actual - planned contact time| "
            "over the trials with a contact, per combination "
            "(ms; NaN: no contact)"
        )
        metrics[f"{m}.overall_contact_offset_ms"] = _nanmean(np.concatenate(off))
        docs[f"{m}.overall_contact_offset_ms"] = f"{LABELS[m]}: the same over all trials (ms)"
        if results[m][0].velocity_deviation is not None:
            devs = np.concatenate([r.velocity_deviation for r in results[m]])  # type: ignore[misc]
            metrics[f"{m}.racket_velocity_deviation"] = [_nanmean(c) for c in devs.T]
            docs[f"{m}.racket_velocity_deviation"] = (
                f"{LABELS[m]}: mean over trials of |racket velocity with control noise - "
                "without| at the planned hitting time + offsets_ms (m/s)"
            )
            metrics["offsets_ms"] = list(OFFSETS_MS)
            docs["offsets_ms"] = "time offsets from the planned hitting time (ms)"
    metrics["promp.controller_design_warnings"] = int(
        sum(r.design_warnings for r in results["promp"])
    )
    metrics["invalid_plans"] = int(sum(r.invalid_plans for r in results["promp"]))
    docs["invalid_plans"] = (
        "trials in which the estimated ball state gave no valid hitting plan "
        "(no bounce on the robot's half predicted, or IK failed): the arm "
        "does not swing, a miss for both methods"
    )
    docs["promp.controller_design_warnings"] = (
        "number of trials whose ProMP controller design warned that the implied control noise "
        "exceeds what the conditioned covariance allows at some step (rounding near the "
        "conditioned instant, where the covariance is nearly singular)"
    )
    pe = np.concatenate([r.error for r in results["promp"]])
    de = np.concatenate([r.error for r in results["dmp"]])
    diff = de - pe
    metrics["paired_error_difference_mean"] = float(np.mean(diff))
    metrics["paired_error_difference_sem"] = float(
        np.std(diff, ddof=1) / np.sqrt(diff.size) if diff.size > 1 else np.nan
    )
    metrics["paired_wilcoxon_p"] = _wilcoxon(diff)
    metrics["promp_better_fraction"] = float(np.mean(diff > 0))
    docs["paired_error_difference_mean"] = (
        "mean over all trials of DMP error - ProMP error "
        "(same estimate and noise in each pair; > 0 favours "
        "the ProMP) (m)"
    )
    docs["paired_error_difference_sem"] = "its standard error (m)"
    docs["paired_wilcoxon_p"] = (
        "two-sided Wilcoxon signed-rank p-value of the paired differences (NaN if all are zero)"
    )
    docs["promp_better_fraction"] = "fraction of paired trials where the ProMP landed closer"
    return metrics, docs


def _nanmean(x: Any) -> float:
    """Mean of the finite entries; NaN when there are none (without a RuntimeWarning)."""
    a = np.asarray(x, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.mean(a)) if a.size else float("nan")


def _wilcoxon(diff: FloatArray) -> float:
    from scipy.stats import wilcoxon

    if diff.size < 2 or np.all(diff == 0):
        return float("nan")
    return float(wilcoxon(diff).pvalue)


def _claims(m: dict[str, Any], n_combos: int) -> list[Claim]:
    pe, de = np.array(m["promp.error_mean"]), np.array(m["dmp.error_mean"])
    ps, ds = np.array(m["promp.success_rate"]), np.array(m["dmp.success_rate"])
    n_err = int(np.sum(pe < de))
    n_succ = int(np.sum(ps >= ds))

    def paired(prefix: str) -> tuple[float, float, float, bool]:
        p_val = m[prefix + "paired_wilcoxon_p"]
        diff = m[prefix + "paired_error_difference_mean"]
        sig = bool(np.isfinite(p_val) and p_val < 0.05 and diff > 0)
        return diff, m[prefix + "paired_error_difference_sem"], p_val, sig

    diff, sem, p_val, significant = paired("")
    ediff, esem, ep_val, esig = paired("exec_only.")
    hit_acc = (
        f"racket centre error at the planned hitting time "
        f"{fmt(m['promp.overall_racket_error_at_hit'])} (ProMP) vs "
        f"{fmt(m['dmp.overall_racket_error_at_hit'])} m (DMP)"
    )
    pv = m.get("exec_only.promp.racket_velocity_deviation")
    dv = m.get("exec_only.dmp.racket_velocity_deviation")
    offs = m.get("exec_only.offsets_ms", list(OFFSETS_MS))
    why = ""
    if pv is not None and dv is not None:
        why = (
            " The estimate moves the actual contact by "
            f"{fmt(m['promp.overall_contact_offset_ms'])} ms on average from the planned "
            "instant t*, where the conditioned ProMP's "
            "controller is most accurate: its noise-induced racket velocity deviation is "
            f"{fmt(pv, 2)} m/s at t* + {fmt(offs)} ms, the DMP's {fmt(dv, 2)} m/s."
        )
    return [
        Claim(
            "Fig 6: the performance of ProMPs is superior in all the experiments, leading "
            "generally to smaller errors with an increased success rate",
            f"ProMP mean error smaller in {n_err}/{n_combos} combinations, success rate >= "
            f"DMP's in {n_succ}/{n_combos}; overall error {fmt(m['promp.overall_error_mean'])}"
            f" vs {fmt(m['dmp.overall_error_mean'])} m, success "
            f"{fmt(m['promp.overall_success_rate'])} vs {fmt(m['dmp.overall_success_rate'])}",
            n_err == n_combos and n_succ == n_combos and significant,
            "criterion: smaller mean error in every combination, success rate never lower, "
            "and the paired difference significant (Wilcoxon p < 0.05). Both methods get the "
            "same hitting state from the analytical player, and the landing error is "
            f"dominated by the ball-state estimate; {hit_acc}." + why,
        ),
        Claim(
            "Sec IV-A: the DMP approach has inferior performance when executed in a noisy "
            "environment",
            f"paired DMP - ProMP landing error {fmt(diff)} ± {fmt(sem)} m (mean ± sem, "
            f"Wilcoxon p = {fmt(p_val)}) with estimation noise; {fmt(ediff)} ± {fmt(esem)} m "
            f"(p = {fmt(ep_val)}) with execution noise only",
            significant,
            "criterion: DMP error larger on the paired trials with estimation and execution "
            "noise, Wilcoxon p < 0.05. With execution noise only the difference is "
            + ("significant in the ProMP's favour" if esig else "not significant")
            + f" ({fmt(m['exec_only.promp.overall_error_mean'])} vs "
            f"{fmt(m['exec_only.dmp.overall_error_mean'])} m), far below the 0.4 m "
            "success radius.",
        ),
        Claim(
            "Sec IV-A: the generalization capabilities of the DMP destroy the shape of the "
            "demonstrated trajectory",
            f"RMSE of the executed swing to the analytical player's stroke for the same "
            f"hitting state: ProMP {fmt(m['promp.overall_shape_rmse'])} rad, DMP "
            f"{fmt(m['dmp.overall_shape_rmse'])} rad; peak commanded |qdd| "
            f"{fmt(m['promp.overall_peak_acceleration'])} vs "
            f"{fmt(m['dmp.overall_peak_acceleration'])} rad/s^2",
            m["dmp.overall_shape_rmse"] > 2 * m["promp.overall_shape_rmse"],
            "criterion: DMP shape RMSE > 2x the ProMP's. The changed shape does not by itself "
            "change the landing error here: only the hitting state reaches the ball, and the "
            "simulated arm has no torque or acceleration limits.",
        ),
    ]


def _figure(
    results: dict[str, list[_Trials]], exec_only: dict[str, list[_Trials]], combos: tuple[int, ...]
) -> Any:
    fig, axes = new_figure(3, 1, figsize=(12, 9))
    top, middle, bottom = axes[0, 0], axes[1, 0], axes[2, 0]
    x = np.arange(len(combos))
    w = 0.38
    colors = {"promp": "tab:blue", "dmp": "tab:red"}
    for j, m in enumerate(METHODS):
        off = (j - 0.5) * w
        for ax, res in ((top, results), (bottom, exec_only)):
            mean = np.array([np.mean(r.error) for r in res[m]])
            std = np.array([np.std(r.error) for r in res[m]])
            # errors are >= 0: the lower bar is cut at zero (misses make the std large)
            ax.bar(
                x + off,
                mean,
                w,
                yerr=np.stack([np.minimum(std, mean), std]),
                capsize=2,
                color=colors[m],
                label=LABELS[m],
            )
            ax.plot(
                x + off,
                [np.median(r.error) for r in res[m]],
                "o",
                color="k",
                ms=3,
                label="median" if m == METHODS[-1] else None,
            )
        middle.bar(
            x + off, [np.mean(r.success) for r in results[m]], w, color=colors[m], label=LABELS[m]
        )
    top.axhline(SUCCESS_RADIUS, color="k", ls="--", lw=0.8, label=f"{SUCCESS_RADIUS} m")
    top.set_ylabel("landing error [m]")
    top.set_title(
        "(a) Landing error with ball-state estimation noise (bars: mean ± std, "
        "dots: median; a miss counts about 3 m)"
    )
    top.legend(fontsize=8)
    middle.set_ylabel("success rate")
    middle.set_ylim(0, 1.05)
    middle.set_title(f"(b) Success: landing on the opponent's half within {SUCCESS_RADIUS} m")
    bottom.set_ylabel("landing error [m]")
    bottom.set_title(
        "(c) Diagnostic: landing error without estimation noise (execution noise and lag only)"
    )
    for ax in (top, middle, bottom):
        ax.set_xticks(x)
        ax.set_xticklabels([_combo_label(c) for c in combos], fontsize=8)
    bottom.set_xlabel("combination (serve / target)")
    return fig
