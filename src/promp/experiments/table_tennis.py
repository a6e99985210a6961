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
    by its feedback controller (discrete design, ``promp.FeedbackController``, designed with the
    control noise the conditioned distribution implies; designed for the plant's ``Sigma_u``
    instead, its gains grow to ~1e5 near the hit and the closed loop with a one-period lag
    diverges).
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

import inspect
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from promp.basis import GaussianBasis
from promp.control import ControllerRunner, FeedbackController, GainWarning, ReachabilityWarning
from promp.dmp import DMP
from promp.primitive import ProMP
from promp.sim.arm import ArmSimulator
from promp.sim.table_tennis import (
    AnalyticalPlayer,
    BallFlight,
    racket_on_ball_grid,
    simulate_ball,
)

from .common import Claim, ExperimentResult, Table, dmp_controller, fmt, new_figure

FloatArray = NDArray[np.float64]

NAME = "table_tennis"
_DESIGN_WARNINGS: tuple[type[Warning], ...] = (ReachabilityWarning, GainWarning)
_HAS_SENSOR_DELAY = (
    "sensor_delay" in inspect.signature(FeedbackController.from_trajectory).parameters
)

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
    sensor_delay_steps : control periods of lag on the measured joint state (the seed: one).
    id_model_error : relative error of every link's mass and inertia in the model the inverse
        dynamics uses (sign per link drawn once per run from the seed).
    torque_limit_factor : the per-joint torque limit is this factor times the largest torque
        any demonstration needs on that joint (exact model, no noise): an arm sized for the
        demonstrated strokes with some headroom, as a light arm like the BioRob is.
    estimation_noise_levels : multipliers of the estimation noise for
        ``estimation_noise_sweep`` (0: exact ball state, 1: the main condition).
    n_reference_trials : trials per combination also run without control noise (the racket
        velocity deviation diagnostic), in the condition without estimation noise.
    n_sweep_trials : trials per combination at the sweep's levels other than 0 and 1 (those
        two run ``n_trials``), to keep the run time within budget.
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
    sensor_delay_steps: int = 1
    id_model_error: float = 0.15
    torque_limit_factor: float = 1.5
    estimation_noise_levels: tuple[float, ...] = (0.0, 1.0, 2.0)
    n_reference_trials: int = 5
    n_sweep_trials: int = 10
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
    saturation: FloatArray | None = None  # fraction of the swing's control steps at a limit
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
    levels = tuple(float(v) for v in s.estimation_noise_levels)
    if 0.0 not in levels or 1.0 not in levels:
        raise ValueError("`estimation_noise_levels` must contain 0 and 1")
    seeds = np.random.SeedSequence([seed, 5]).spawn(3 + len(levels))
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
    # The plant both methods are tracked on: inverse dynamics from a perturbed model, torque
    # limits sized on the demonstrations, and the sensor lag (in RacketArm.run).
    demo_torque = _demo_torque_peak(player, t, q, qd)
    limit = s.torque_limit_factor * demo_torque
    plant = player.arm.plant(
        torque_limit=limit,
        id_model_error=s.id_model_error,
        rng=np.random.default_rng(seeds[1]),
    )

    if combos is None:
        combos = QUICK_COMBINATIONS if quick else tuple(range(len(COMBINATIONS)))
    if n_trials is None:
        n_trials = 3 if quick else 20
    n_ref = min(n_trials, s.n_reference_trials)
    prefixes = {lv: _prefix(lv) for lv in levels}
    results: dict[str, dict[str, list[_Trials]]] = {}
    for lv, sub in zip(levels, seeds[3:], strict=True):
        sc = replace(
            s, est_position_std=lv * s.est_position_std, est_velocity_std=lv * s.est_velocity_std
        )
        gen = np.random.default_rng(sub)
        res: dict[str, list[_Trials]] = {m: [] for m in METHODS}
        n_lv = n_trials if lv in (0.0, 1.0) else min(n_trials, s.n_sweep_trials)
        if quick and lv not in (0.0, 1.0):
            n_lv = min(n_lv, 2)
        for c in combos:
            out = _trials(
                player,
                promp_model,
                dmp,
                c,
                n_lv,
                sc,
                gen,
                plant,
                n_reference=n_ref if lv == 0.0 else 0,
            )
            for m in METHODS:
                res[m].append(out[m])
        results[prefixes[lv]] = res

    metrics: dict[str, Any] = {
        "combinations": [_combo_label(c) for c in combos],
        "n_trials": n_trials,
        "torque_limit": limit.tolist(),
        "demo_torque_peak": demo_torque.tolist(),
    }
    docs: dict[str, str] = {
        "combinations": "serve (S1-S5) / target (T1-T3) of each combination",
        "n_trials": "trials per combination",
        "torque_limit": "per-joint torque limit of the plant (N m)",
        "demo_torque_peak": "per joint, the largest |torque| any demonstration needs with the "
        "exact model and no noise (N m; the limits are a fixed factor of it)",
    }
    for prefix in ("", "exec_only."):
        what = "" if not prefix else "without ball-state estimation noise (execution noise only): "
        mm, dd = _metrics(results[prefix])
        metrics.update({prefix + k: v for k, v in mm.items()})
        docs.update({prefix + k: what + v for k, v in dd.items()})
    sweep = []
    for lv in levels:
        res = results[prefixes[lv]]
        row: dict[str, Any] = {
            "level": lv,
            "n_trials_per_combination": len(res["promp"][0].error),
            "est_position_std": lv * s.est_position_std,
            "est_velocity_std": lv * s.est_velocity_std,
        }
        for m in METHODS:
            err = np.concatenate([r.error for r in res[m]])
            row[f"{m}_error_mean"] = float(np.mean(err))
            row[f"{m}_error_median"] = float(np.median(err))
            row[f"{m}_success_rate"] = float(np.mean(np.concatenate([r.success for r in res[m]])))
            row[f"{m}_hit_rate"] = float(np.mean(np.concatenate([r.hit for r in res[m]])))
        diff = np.concatenate([r.error for r in res["dmp"]]) - np.concatenate(
            [r.error for r in res["promp"]]
        )
        row["paired_error_difference_mean"] = float(np.mean(diff))
        row["paired_wilcoxon_p"] = _wilcoxon(diff)
        sweep.append(row)
    metrics["estimation_noise_sweep"] = sweep
    docs["estimation_noise_sweep"] = (
        "per estimation-noise level (multiplier of est_position_std / est_velocity_std): both "
        "methods' mean and median landing error (m), success and hit rate over all trials, the "
        "paired mean DMP - ProMP error and its Wilcoxon p"
    )
    claims = _claims(metrics, len(combos))
    fig = _figure(results[""], combos, sweep)
    rows = []
    for j, c in enumerate(combos):
        p, d = results[""]["promp"][j], results[""]["dmp"][j]
        rows.append(
            (
                _combo_label(c),
                _median_iqr(p.error),
                _median_iqr(d.error),
                fmt(_nanmean(np.where(p.hit, p.error, np.nan))),
                fmt(_nanmean(np.where(d.hit, d.error, np.nan))),
                fmt(np.mean(p.success)),
                fmt(np.mean(d.success)),
                fmt(np.mean(p.hit)),
                fmt(np.mean(d.hit)),
                fmt(metrics["paired_wilcoxon_p_per_combination"][j]),
            )
        )
    table = Table(
        f"Per combination ({n_trials} trials, with estimation noise): landing error (m, median "
        f"[IQR]), mean over the trials the method hit, success (< {SUCCESS_RADIUS} m on the "
        "opponent's half), hit rate, paired Wilcoxon p",
        (
            "serve/target",
            "ProMP error",
            "DMP error",
            "ProMP hits-only",
            "DMP hits-only",
            "ProMP success",
            "DMP success",
            "ProMP hit rate",
            "DMP hit rate",
            "p",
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
                    fmt(metrics[f"{prefix}{m}.hit_only_error_mean"]),
                    fmt(metrics[f"{prefix}{m}.overall_success_rate"]),
                    fmt(metrics[f"{prefix}{m}.overall_racket_error_at_hit"]),
                    fmt(metrics[f"{prefix}{m}.overall_shape_rmse"]),
                    fmt(metrics[f"{prefix}{m}.overall_peak_acceleration"]),
                    fmt(metrics[f"{prefix}{m}.overall_saturation"]),
                )
            )
    table2 = Table(
        "All trials: landing error (m; mean, median, mean over hits), success rate, racket "
        "centre error at the hitting time (m), shape RMSE to the player's stroke (rad), peak "
        "commanded acceleration (rad/s^2) and the fraction of swing steps at a torque limit",
        (
            "condition",
            "method",
            "mean error",
            "median error",
            "hits-only error",
            "success",
            "racket err at hit",
            "shape RMSE",
            "peak |qdd|",
            "at torque limit",
        ),
        tuple(rows2),
    )
    table3 = Table(
        "Estimation-noise sweep (all combinations and trials; level x "
        f"({s.est_position_std} m, {s.est_velocity_std} m/s))",
        (
            "level",
            "ProMP mean / median error",
            "DMP mean / median error",
            "ProMP success",
            "DMP success",
            "paired DMP - ProMP",
            "Wilcoxon p",
        ),
        tuple(
            (
                fmt(r["level"]),
                f"{fmt(r['promp_error_mean'])} / {fmt(r['promp_error_median'])}",
                f"{fmt(r['dmp_error_mean'])} / {fmt(r['dmp_error_median'])}",
                fmt(r["promp_success_rate"]),
                fmt(r["dmp_success_rate"]),
                fmt(r["paired_error_difference_mean"]),
                fmt(r["paired_wilcoxon_p"]),
            )
            for r in sweep
        ),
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
        "torque_limit": [round(float(v), 3) for v in limit],
        "ball": "c_d = 0.14 1/m, table e = 0.9 (vertical), k = 0.85 (horizontal), racket e = 0.8",
        "plant": f"MuJoCo arm, inverse dynamics from a model with every link's mass and inertia "
        f"off by {s.id_model_error:.0%} (sign per link from the seed), torques clipped at "
        f"{s.torque_limit_factor} x the demonstrations' peak per joint, joint state read with "
        f"{s.sensor_delay_steps} control period(s) of lag; the same for both methods",
        "controller": "ProMP: discrete design for the plant's Σu"
        + (
            f" and the {s.sensor_delay_steps}-step sensor delay (sensor_delay)"
            if _HAS_SENSOR_DELAY
            else " (this promp has no sensor_delay design: the lag is only in the tracking loop)"
        )
        + "; DMP: alpha_z = 25, beta_z = 6.25, moving goal",
        "chosen_before_the_run": "id_model_error, torque_limit_factor, sensor_delay_steps, the "
        "noise levels and the criteria; none was changed after seeing the results",
    }
    summary = (
        f"{q.shape[0]} demonstrations by the analytical player ({s.n_demos_per_combination} per "
        f"combination); {len(combos)} combinations x {n_trials} trials per estimation-noise "
        f"level ({fmt(list(levels))} x {s.est_position_std} m / {s.est_velocity_std} m/s, std "
        "per axis; level 1 is the Fig. 6 analogue, level 0 the execution-only diagnostic). The "
        "arm is the seed's imperfect robot: inverse dynamics from a model with "
        f"{s.id_model_error:.0%} mass/inertia error, torque limits "
        f"{fmt(limit.tolist(), 2)} N m, {s.sensor_delay_steps} control period (2 ms) of sensor "
        f"lag and control noise Σu = {s.control_noise} I. Both methods receive the same hitting "
        "state from the analytical player, the same estimates and the same noise draws in "
        "every trial (paired), and run through the same tracking loop. A miss counts about 3 m, "
        "so medians and the mean over hits are reported beside the mean."
    )
    return ExperimentResult(
        NAME, metrics, {NAME: fig}, claims, docs, (table, table2, table3), parameters, summary
    )


def _prefix(level: float) -> str:
    """Metric prefix of an estimation-noise level: "" for 1, "exec_only." for 0."""
    if level == 1.0:
        return ""
    if level == 0.0:
        return "exec_only."
    return f"est_noise_x{level:g}."


def _median_iqr(x: FloatArray) -> str:
    q1, q2, q3 = np.percentile(x, [25, 50, 75])
    return f"{q2:.3f} [{q1:.3f}, {q3:.3f}]"


def _demo_torque_peak(
    player: AnalyticalPlayer, t: FloatArray, q: FloatArray, qd: FloatArray
) -> FloatArray:
    """Per joint, the largest |torque| of the demonstrations with the exact model (N m)."""
    sim = ArmSimulator(player.arm.model)
    qdd = np.gradient(qd, t, axis=1)
    peak = np.zeros(q.shape[2])
    for qi, vi, ai in zip(q, qd, qdd, strict=True):  # MuJoCo is sequential
        for k in range(0, qi.shape[0], 2):
            peak = np.maximum(peak, np.abs(sim.inverse_dynamics(qi[k], vi[k], ai[k])))
    return peak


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


def _select(flight: BallFlight, rows: slice) -> BallFlight:
    """The balls ``rows`` of a batch."""
    return BallFlight(
        **{
            f.name: getattr(flight, f.name) if f.name == "t" else getattr(flight, f.name)[rows]
            for f in fields(BallFlight)
        }
    )


def _promp_controller(cond: ProMP, t_grid: FloatArray, s: Settings, nd: int) -> Any:
    """The conditioned ProMP's controller, designed for the plant: its Σu and its sensor lag."""
    kw: dict[str, Any] = {"control_noise": s.control_noise * np.eye(nd)}
    if _HAS_SENSOR_DELAY:
        kw["sensor_delay"] = s.sensor_delay_steps
    return FeedbackController.from_trajectory(cond.trajectory(t_grid), **kw)


def _trials(
    player: AnalyticalPlayer,
    promp_model: ProMP,
    dmp: DMP,
    combo: int,
    n: int,
    s: Settings,
    gen: np.random.Generator,
    plant: Any,
    *,
    n_reference: int = 0,
) -> dict[str, _Trials]:
    """``n`` paired trials of one combination on ``plant``. The first ``n_reference`` trials
    are also run without control noise (same plant and lag) to measure the noise-induced
    racket velocity deviation around the planned hitting time."""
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
    sat: dict[str, FloatArray] = {m: np.zeros(n) for m in METHODS}
    ks = [k_hit + round(1e-3 * o / s.dt) for o in OFFSETS_MS]
    dev: dict[str, FloatArray] = {m: np.full((n, len(ks)), np.nan) for m in METHODS}
    n_warned = 0
    y_start = np.concatenate([player.q_rest, np.zeros(nd)])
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
        # Where rounding makes the design's noise exceed what the (nearly singular) conditioned
        # covariance allows, it warns; the warnings are counted, not shown.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ctl = _promp_controller(cond, t_grid, s, nd)
        design = [w for w in caught if issubclass(w.category, _DESIGN_WARNINGS)]
        n_warned += bool(design)
        for w in caught:
            if not issubclass(w.category, _DESIGN_WARNINGS):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        # the DMP's acceleration K_p (g_m(t) - q) + K_d (gd - qd) + f(t) as the same affine law
        # on the grid (exactly DMP.acceleration at t = k dt, without its per-call overhead)
        dctl = dmp_controller(dmp.with_goal(plan.q[i], goal_velocity=plan.qd[i]), t_grid)
        policies = {
            "promp": lambda c=ctl: _promp_policy(c, y_start),
            "dmp": lambda c=dctl: _affine_policy(c),
        }
        for m in METHODS:
            run_ = player.arm.run(
                policies[m](),
                q0=player.q_rest,
                n_steps=n_arm,
                dt=s.dt,
                control_noise=sigma_u,
                measurement_delay=s.sensor_delay_steps,
                simulator=plant,
                rng=int(noise_seeds[i]),
            )
            runs[m].append(run_)
            peak[m][i] = float(np.max(np.abs(run_.accelerations[:k_hit])))
            if run_.saturated is not None:
                sat[m][i] = float(np.mean(run_.saturated[:k_hit]))
            if i < n_reference:
                ref = player.arm.run(
                    policies[m](),
                    q0=player.q_rest,
                    n_steps=n_arm,
                    dt=s.dt,
                    measurement_delay=s.sensor_delay_steps,
                    simulator=plant,
                )
                dev[m][i] = np.linalg.norm(
                    run_.racket.velocity[ks] - ref.racket.velocity[ks], axis=1
                )
    t_start = np.where(plan.valid, plan.t_hit - player.swing_time, np.nan)  # NaN: no racket
    bad = ~plan.valid
    n_ball = round(s.ball_time / player.model.dt)
    z_plane = player.table.height + player.model.radius
    out = {}
    # one ball simulation for both methods (the balls are independent, vectorised)
    racket = racket_on_ball_grid(
        [r for m in METHODS for r in runs[m]],
        np.tile(t_start, len(METHODS)),
        n_ball,
        dt=player.model.dt,
    )
    flights = simulate_ball(
        np.tile(p_true, (len(METHODS), 1)),
        np.tile(v_true, (len(METHODS), 1)),
        n_ball,
        model=player.model,
        table=player.table,
        racket=racket,
    )
    for j, m in enumerate(METHODS):
        flight = _select(flights, slice(j * n, (j + 1) * n))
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
            saturation=valid_only(sat[m]),
            invalid_plans=int(np.sum(bad)),
            contact_offset=np.where(
                flight.hit_step >= 0, (flight.hit_step * player.model.dt - plan.t_hit) * 1e3, np.nan
            ),
            velocity_deviation=valid_only(dev[m].T).T if n_reference else None,
            design_warnings=n_warned if m == "promp" else 0,
        )
    return out


def _promp_policy(ctl: FeedbackController, y_start: FloatArray) -> Callable[[int, Any], Any]:
    """A fresh ProMP policy for one run: with a sensor-delay design, the controller's
    :class:`~promp.control.ControllerRunner` predicts the current state from the lagged
    reading and the commands since (before the first reading: from the known start)."""
    if not _HAS_SENSOR_DELAY or ctl.sensor_delay == 0:
        return _affine_policy(ctl)
    runner = ControllerRunner(ctl, initial_state=y_start)
    lag = ctl.sensor_delay

    def policy(k: int, y: FloatArray) -> FloatArray:
        return runner.step(None if k < lag else y)

    return policy


def _affine_policy(ctl: FeedbackController) -> Callable[[int, Any], Any]:
    """``u_k = K_k y + k_k`` on the measured (lagged) state."""

    def policy(k: int, y: FloatArray) -> FloatArray:
        return np.asarray(ctl.K[k] @ y + ctl.k[k])

    return policy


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
        "saturation": (
            "saturation",
            _nanmean,
            "fraction of the swing's control steps with a joint at its torque limit, mean "
            "over trials",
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
        "saturation": ("saturation", _nanmean),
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
        hits = [np.where(r.hit, r.error, np.nan) for r in results[m]]
        metrics[f"{m}.hit_only_error_mean_per_combination"] = [_nanmean(h) for h in hits]
        docs[f"{m}.hit_only_error_mean_per_combination"] = (
            f"{LABELS[m]}: mean landing error over the trials in which it hit the ball, per "
            "combination (m; NaN: no hit)"
        )
        metrics[f"{m}.hit_only_error_mean"] = _nanmean(np.concatenate(hits))
        docs[f"{m}.hit_only_error_mean"] = (
            f"{LABELS[m]}: mean landing error over all trials in which it hit the ball (m): the "
            "error without the ~3 m of a miss"
        )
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
    pe_hit = np.concatenate([r.hit for r in results["promp"]])
    de_hit = np.concatenate([r.hit for r in results["dmp"]])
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
    per_diff = [d.error - p.error for p, d in zip(results["promp"], results["dmp"], strict=True)]
    metrics["paired_error_difference_per_combination"] = [float(np.mean(x)) for x in per_diff]
    docs["paired_error_difference_per_combination"] = (
        "per combination, mean over its trials of DMP error - ProMP error (m; > 0 favours the "
        "ProMP)"
    )
    metrics["paired_wilcoxon_p_per_combination"] = [_wilcoxon(x) for x in per_diff]
    docs["paired_wilcoxon_p_per_combination"] = (
        "per combination, two-sided Wilcoxon signed-rank p of the paired differences (NaN if "
        "all are zero)"
    )
    both = np.concatenate(
        [p.hit & d.hit for p, d in zip(results["promp"], results["dmp"], strict=True)]
    )
    metrics["both_hit_fraction"] = float(np.mean(both))
    docs["both_hit_fraction"] = "fraction of paired trials in which both methods hit the ball"
    metrics["both_hit_error_difference_mean"] = (
        float(np.mean(diff[both])) if both.any() else float("nan")
    )
    docs["both_hit_error_difference_mean"] = (
        "mean DMP - ProMP error over the paired trials in which both hit (m): the comparison "
        "free of misses"
    )
    metrics["both_hit_wilcoxon_p"] = _wilcoxon(diff[both])
    docs["both_hit_wilcoxon_p"] = "its Wilcoxon signed-rank p"
    metrics["hit_flips"] = [int(np.sum(pe_hit & ~de_hit)), int(np.sum(~pe_hit & de_hit))]
    docs["hit_flips"] = (
        "paired trials in which only the ProMP hit, and in which only the DMP hit (the trials "
        "that decide the mean, since a miss costs ~3 m)"
    )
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
    hits = (
        f"mean over hits {fmt(m['promp.hit_only_error_mean'])} (ProMP) vs "
        f"{fmt(m['dmp.hit_only_error_mean'])} m (DMP); median "
        f"{fmt(m['promp.overall_error_median'])} vs {fmt(m['dmp.overall_error_median'])} m"
    )
    flips = m["hit_flips"]
    sat = (
        f"swing steps at a torque limit {fmt(m['promp.overall_saturation'])} (ProMP) vs "
        f"{fmt(m['dmp.overall_saturation'])} (DMP); peak commanded |qdd| "
        f"{fmt(m['promp.overall_peak_acceleration'])} vs "
        f"{fmt(m['dmp.overall_peak_acceleration'])} rad/s^2"
    )
    sweep = m["estimation_noise_sweep"]
    sweep_txt = "; ".join(
        f"x{fmt(r['level'])}: {fmt(r['promp_error_mean'])} vs {fmt(r['dmp_error_mean'])} m, "
        f"success {fmt(r['promp_success_rate'])} vs {fmt(r['dmp_success_rate'])}"
        for r in sweep
    )
    pv = m.get("exec_only.promp.racket_velocity_deviation")
    dv = m.get("exec_only.dmp.racket_velocity_deviation")
    offs = m.get("exec_only.offsets_ms", list(OFFSETS_MS))
    why = ""
    if pv is not None and dv is not None:
        why = (
            f" Noise-induced racket velocity deviation at t* + {fmt(offs)} ms: ProMP "
            f"{fmt(pv, 2)} m/s, DMP {fmt(dv, 2)} m/s; the estimate moves the contact by "
            f"{fmt(m['promp.overall_contact_offset_ms'])} ms on average from t*."
        )
    held1 = n_err == n_combos and n_succ == n_combos and significant
    if held1:
        reason1 = ""
    elif significant:
        reason1 = (
            f"better overall (paired p = {fmt(p_val)}), but not in every combination (error "
            f"smaller in {n_err}/{n_combos}, success not lower in {n_succ}/{n_combos})"
        )
    else:
        reason1 = (
            f"no significant paired difference (DMP - ProMP {fmt(diff)} m, p = {fmt(p_val)}); "
            f"misses common to both dominate and {flips[0]} + {flips[1]} hit/miss flips decide "
            "the mean"
        )
    return [
        Claim(
            "Fig 6: the performance of ProMPs is superior in all the experiments, leading "
            "generally to smaller errors with an increased success rate",
            f"ProMP mean error smaller in {n_err}/{n_combos} combinations, success rate >= "
            f"DMP's in {n_succ}/{n_combos}; overall error {fmt(m['promp.overall_error_mean'])}"
            f" vs {fmt(m['dmp.overall_error_mean'])} m, {hits}; success "
            f"{fmt(m['promp.overall_success_rate'])} vs {fmt(m['dmp.overall_success_rate'])}",
            held1,
            "criterion: smaller mean error in every combination, success rate never lower, "
            "and the paired difference significant (Wilcoxon p < 0.05). Both methods get the "
            "same hitting state from the analytical player and run on the same imperfect "
            f"plant; {sat}; trials where only the ProMP / only the DMP hit: {flips[0]} / "
            f"{flips[1]}." + why,
            reason1,
        ),
        Claim(
            "Sec IV-A: the DMP approach has inferior performance when executed in a noisy "
            "environment",
            f"paired DMP - ProMP landing error {fmt(diff)} ± {fmt(sem)} m (mean ± sem, "
            f"Wilcoxon p = {fmt(p_val)}) with estimation noise; {fmt(ediff)} ± {fmt(esem)} m "
            f"(p = {fmt(ep_val)}) with execution noise only; over the trials both hit "
            f"{fmt(m['both_hit_error_difference_mean'])} m (p = "
            f"{fmt(m['both_hit_wilcoxon_p'])}). Estimation-noise sweep (ProMP vs DMP): "
            f"{sweep_txt}",
            significant,
            "criterion: DMP error larger on the paired trials with estimation and execution "
            "noise (level 1), Wilcoxon p < 0.05. With execution noise only the difference is "
            + ("significant in the ProMP's favour" if esig else "not significant")
            + f" ({fmt(m['exec_only.promp.overall_error_mean'])} vs "
            f"{fmt(m['exec_only.dmp.overall_error_mean'])} m).",
            ""
            if significant
            else f"paired DMP - ProMP {fmt(diff)} m, p = {fmt(p_val)}: the imperfect plant "
            "does not make the DMP measurably worse at this noise level",
        ),
        Claim(
            "Sec IV-A: the generalization capabilities of the DMP destroy the shape of the "
            "demonstrated trajectory",
            f"RMSE of the executed swing to the analytical player's stroke for the same "
            f"hitting state: ProMP {fmt(m['promp.overall_shape_rmse'])} rad, DMP "
            f"{fmt(m['dmp.overall_shape_rmse'])} rad; {sat}",
            m["dmp.overall_shape_rmse"] > 2 * m["promp.overall_shape_rmse"],
            "criterion: DMP shape RMSE > 2x the ProMP's.",
            ""
            if m["dmp.overall_shape_rmse"] > 2 * m["promp.overall_shape_rmse"]
            else "the DMP's swing stays within 2x the ProMP's distance to the demonstrated stroke",
        ),
    ]


def _figure(
    results: dict[str, list[_Trials]], combos: tuple[int, ...], sweep: list[dict[str, Any]]
) -> Any:
    fig, axes = new_figure(2, 2, figsize=(13, 8.5))
    a, b, c, d = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    x = np.arange(len(combos))
    w = 0.38
    colors = {"promp": "tab:blue", "dmp": "tab:red"}
    labels = [_combo_label(cb) for cb in combos]
    for j, m in enumerate(METHODS):
        off = (j - 0.5) * w
        q1, q2, q3 = np.percentile(np.stack([r.error for r in results[m]]), [25, 50, 75], axis=1)
        a.errorbar(
            x + off,
            q2,
            yerr=np.stack([q2 - q1, q3 - q2]),
            fmt="o",
            color=colors[m],
            capsize=3,
            label=f"{LABELS[m]}: median, IQR",
        )
        hit_mean = [_nanmean(np.where(r.hit, r.error, np.nan)) for r in results[m]]
        b.bar(x + off, hit_mean, w, color=colors[m], label=LABELS[m])
        c.bar(
            x + off, [np.mean(r.success) for r in results[m]], w, color=colors[m], label=LABELS[m]
        )
        lv = [r["level"] for r in sweep]
        d.plot(
            lv,
            [r[f"{m}_error_median"] for r in sweep],
            "o-",
            color=colors[m],
            label=f"{LABELS[m]}: median error",
        )
        d.plot(
            lv,
            [r[f"{m}_error_mean"] for r in sweep],
            "s--",
            color=colors[m],
            alpha=0.6,
            label=f"{LABELS[m]}: mean error",
        )
    a.axhline(
        SUCCESS_RADIUS, color="k", ls="--", lw=0.8, label=f"success radius {SUCCESS_RADIUS} m"
    )
    a.set_yscale("log")
    a.set_ylabel("landing error [m] (log)")
    a.set_title("(a) landing error with estimation noise: median and IQR (a miss ≈ 3 m)")
    b.set_ylabel("mean landing error over hits [m]")
    b.set_title("(b) hits only: mean error over the trials the method hit")
    c.set_ylabel("success rate")
    c.set_ylim(0, 1.05)
    c.set_title(f"(c) success: lands on the opponent's half within {SUCCESS_RADIUS} m")
    for ax in (a, b, c):
        ax.set_xticks(x)
        ax.set_xticklabels(labels, fontsize=8, rotation=45)
        ax.set_xlabel("combination (serve / target)")
        ax.legend(fontsize=8)
    d2 = d.twinx()
    for m in METHODS:
        d2.plot(
            [r["level"] for r in sweep],
            [r[f"{m}_success_rate"] for r in sweep],
            ":",
            color=colors[m],
            marker="^",
            label=f"{LABELS[m]}: success",
        )
    d2.set_ylabel("success rate (dotted)")
    d2.set_ylim(0, 1.05)
    d.set_xlabel("estimation noise level (x 1 cm, x 0.1 m/s)")
    d.set_ylabel("landing error [m]")
    d.set_title("(d) estimation-noise sweep, all combinations")
    d.legend(fontsize=8, loc="upper left")
    d2.legend(fontsize=8, loc="lower right")
    return fig
