"""Via-point task (seed Fig. 2): ProMP feedback controller vs a DMP trained on the mean.

Twenty demonstrations by a stochastic optimal controller (finite-horizon LQR on the noisy double
integrator, :func:`promp.datasets.via_point_demos`) pass two via-points and a goal; their spread
shrinks there and grows in between. A ProMP is learned from them (EM) and executed by its
feedback controller; a DMP learned from the mean demonstration is executed on the same plant.
Both run under the demonstrations' control noise ``Sigma_u`` (what "fair" means here); the
ProMP is executed with three controllers, because the choice decides the result:

``promp_discrete``
    The discrete (one-step moment matching) design with the plant's ``Sigma_u``. Its gains
    ``K_t = Bd^+ (C_t^T Sigma_t^{-1} - Ad)`` do not depend on the noise, so a plant noise larger
    than the one the design derives widens the closed loop.
``promp_continuous``
    The continuous-time design (seed Section III / NIPS 2013) with the plant's ``Sigma_u``: the
    gains include ``-Sigma_s / 2`` and so compensate the given noise.
``promp_own_noise``
    The discrete design with the control noise it derives from the distribution (the
    controller that reproduces the learned distribution exactly); its noise is not the plant's,
    so it is not a like-for-like comparison with the DMP.

Exact closed-loop moments (:func:`promp.closed_loop_moments`; for the DMP through
:func:`promp.experiments.common.dmp_controller`) give every std without Monte-Carlo error;
rollouts give the errors and control efforts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import brentq

from promp.basis import GaussianBasis
from promp.control import FeedbackController, closed_loop_moments, simulate
from promp.datasets import via_point_demos
from promp.dmp import DMP, simulate_dmp
from promp.plotting import band
from promp.primitive import ProMP

from .common import (
    Claim,
    ExperimentResult,
    Table,
    away_mask,
    commanded_controls,
    dmp_controller,
    expected_effort,
    fmt,
    new_figure,
    profile_error,
    require,
)

NAME = "viapoint"
N_BASIS_SWEEP = (10, 15, 20, 30)
ALPHA_Z_SWEEP = (12.5, 25.0, 50.0, 100.0)
ALPHA_Z_BRACKET = (5.0, 200.0)  # matched-accuracy search; the DMP diverges at dt=0.01 beyond ~250

VARIANTS = {
    "promp_discrete": ("discrete", True, "ProMP, discrete design, demos' Σu"),
    "promp_continuous": ("continuous", True, "ProMP, continuous design, demos' Σu"),
    "promp_own_noise": ("discrete", False, "ProMP, discrete design, its derived Σu"),
}

# Thresholds of the claims (fixed before the runs; see the report).
REPRODUCE_TOL = 0.25  # std-profile error and mean error (in demo stds) for "reproduces"
FOLLOW_MEAN_TOL = 0.05  # DMP mean RMSE relative to the mean's peak-to-peak for "follows"


def _stats_at(q: np.ndarray, idx: np.ndarray, ref: np.ndarray) -> dict[str, Any]:
    """Bias, std and RMS error at the task points of samples ``q (n, n_steps)``."""
    at = q[:, idx]
    return {
        "via_bias": (at.mean(axis=0) - ref).tolist(),
        "via_std": at.std(axis=0, ddof=1).tolist(),
        "via_rms_error": float(np.sqrt(np.mean((at - ref) ** 2))),
    }


def run(*, quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run the via-point experiment (seed Fig. 2).

    Parameters
    ----------
    quick : fewer rollouts (for tests); the learned models are the same.
    seed : seeds the demonstrations and every rollout.

    Returns
    -------
    ExperimentResult
    """
    n_demos, n_basis, dt, window = 20, 20, 0.01, 0.1
    n_rollouts = 100 if quick else 2000
    seeds = np.random.SeedSequence([seed, 1]).spawn(5)
    demos = via_point_demos(n_demos, dt=dt, rng=np.random.default_rng(seeds[0]))
    t = require(demos.times, "times")[0]
    su = np.asarray(demos.control_noise)
    y_demo = np.stack(demos.positions)[:, :, 0]
    task_t = np.concatenate([require(demos.via_times, "via_times"), [t[-1]]])
    task_q = np.concatenate(
        [
            require(demos.via_positions, "via_positions")[0, :, 0],
            require(demos.targets, "targets")[0],
        ]
    )
    idx = np.rint(task_t / dt).astype(int)
    away = away_mask(t[:-1], task_t, window)  # control steps away from every task point
    late = t >= 0.1

    model = ProMP.fit(list(np.stack(demos.positions)), GaussianBasis(n_basis), dt=dt)
    dist = model.trajectory(t)
    demo_mean, demo_std = y_demo.mean(axis=0), y_demo.std(axis=0, ddof=1)
    demo_std_scale = float(np.mean(demo_std))

    metrics: dict[str, Any] = {}
    docs: dict[str, str] = {}

    def put(key: str, value: Any, doc: str) -> None:
        metrics[key] = value
        docs[key] = doc

    def profile_metrics(src: str, mean: np.ndarray, std: np.ndarray) -> None:
        put(
            f"{src}.mean_error_vs_demos",
            float(np.mean(np.abs(mean - demo_mean)) / demo_std_scale),
            "mean over t of |mean - demos' mean|, in units of the demos' time-averaged std",
        )
        put(
            f"{src}.std_error_vs_demos",
            profile_error(std, demo_std),
            "mean over t of |std - demos' std| / mean over t of demos' std",
        )
        put(
            f"{src}.std_max_over_min",
            float(std[late].max() / std[late].min()),
            "largest over smallest position std for t >= 0.1 s (variance adaptation)",
        )

    demo_u = np.stack(require(demos.controls, "controls"))[:, :, 0]
    for k, v in _stats_at(y_demo, idx, task_q).items():
        put(f"demos.{k}", v, f"demonstrations: {k} at the task points (via-points and goal)")
    put(
        "demos.effort_away",
        float(np.mean(demo_u[:, away] ** 2)),
        f"mean commanded u^2 over steps > {window} s from every task point",
    )
    put("demos.effort_total", float(np.mean(demo_u**2)), "mean commanded u^2 over all steps")
    put(
        "demos.feedback_effort_away",
        float(np.mean(demo_u[:, away].var(axis=0, ddof=1))),
        "variance across demos of the commanded u, averaged over steps away from task points "
        "(the part of the control spent on correcting the noise)",
    )
    put(
        "demos.std_max_over_min",
        float(demo_std[late].max() / demo_std[late].min()),
        "largest over smallest position std for t >= 0.1 s",
    )
    put(
        "model.via_std",
        dist.position_std[idx, 0].tolist(),
        "learned ProMP distribution: position std at the task points",
    )
    profile_metrics("model", dist.position_mean[:, 0], dist.position_std[:, 0])

    rollouts: dict[str, np.ndarray] = {}
    exact_std: dict[str, np.ndarray] = {}
    derived_noise = 0.0
    for i, (src, (method, plant_noise, label)) in enumerate(VARIANTS.items()):
        ctl = FeedbackController.from_trajectory(
            dist, method=method, control_noise=su if plant_noise else None
        )
        if not plant_noise:
            derived_noise = float(np.median(ctl.control_noise[:-1, 0, 0]))
        sim = simulate(ctl, n_rollouts, rng=np.random.default_rng(seeds[1 + i]))
        q = sim.states[:, :, 0]
        rollouts[src] = q
        mom = closed_loop_moments(ctl)
        std_exact = np.sqrt(np.maximum(mom.cov[:, 0, 0], 0.0))
        exact_std[src] = std_exact
        u = commanded_controls(ctl, sim.states)[:, :, 0]
        for k, v in _stats_at(q, idx, task_q).items():
            put(f"{src}.{k}", v, f"{label}: {k} at the task points ({n_rollouts} rollouts)")
        put(
            f"{src}.exact_via_std",
            std_exact[idx].tolist(),
            f"{label}: exact closed-loop position std at the task points",
        )
        put(
            f"{src}.effort_away",
            float(np.mean(u[:, away] ** 2)),
            f"{label}: mean commanded u^2 over steps > {window} s from every task point",
        )
        put(f"{src}.effort_total", float(np.mean(u**2)), f"{label}: mean commanded u^2")
        put(
            f"{src}.feedback_effort_away",
            float(np.mean(u[:, away].var(axis=0, ddof=1))),
            f"{label}: variance across rollouts of the commanded u, averaged over steps away "
            "from task points",
        )
        put(
            f"{src}.std_error_vs_model",
            profile_error(std_exact, dist.position_std[:, 0]),
            f"{label}: exact closed-loop std profile vs the learned distribution's",
        )
        profile_metrics(src, mom.mean[:, 0], std_exact)

    dmp = DMP.fit(t, demo_mean[:, None])
    dsim = simulate_dmp(dmp, t, n_rollouts, control_noise=su, rng=np.random.default_rng(seeds[4]))
    qd = dsim.states[:, :, 0]
    dmom = closed_loop_moments(dmp_controller(dmp, t, control_noise=su))
    dstd = np.sqrt(np.maximum(dmom.cov[:, 0, 0], 0.0))
    for k, v in _stats_at(qd, idx, task_q).items():
        put(f"dmp.{k}", v, f"DMP on the mean, demos' Σu: {k} at the task points")
    put("dmp.exact_via_std", dstd[idx].tolist(), "DMP: exact closed-loop std at the task points")
    du = dsim.controls[:, :, 0]
    put(
        "dmp.effort_away",
        float(np.mean(du[:, away] ** 2)),
        f"DMP: mean commanded u^2 over steps > {window} s from every task point",
    )
    put("dmp.effort_total", float(np.mean(du**2)), "DMP: mean commanded u^2")
    put(
        "dmp.feedback_effort_away",
        float(np.mean(du[:, away].var(axis=0, ddof=1))),
        "DMP: variance across rollouts of the commanded u, averaged over steps away from task "
        "points",
    )
    profile_metrics("dmp", dmom.mean[:, 0], dstd)
    put(
        "dmp.mean_rmse_rel",
        float(np.sqrt(np.mean((dmom.mean[:, 0] - demo_mean) ** 2)) / np.ptp(demo_mean)),
        "DMP: RMSE of its mean vs the demos' mean, relative to the mean's peak-to-peak",
    )
    put(
        "derived_control_noise",
        derived_noise,
        "median Σu that the discrete design derives from the learned distribution",
    )
    put("task_times", task_t.tolist(), "times of the task points (via-points, then the goal)")

    # sensitivity: exact closed-loop numbers (no Monte Carlo) for other settings
    def exact_row(ctl: FeedbackController) -> tuple[float, float, float]:
        mom = closed_loop_moments(ctl)
        std = np.sqrt(np.maximum(mom.cov[:, 0, 0], 0.0))
        via = float(np.sqrt(np.mean((mom.mean[idx, 0] - task_q) ** 2 + std[idx] ** 2)))
        effort = float(np.mean(expected_effort(ctl, mom.mean, mom.cov)[away]))
        return via, effort, profile_error(std, demo_std)

    def exact_feedback(ctl: FeedbackController) -> float:
        mom = closed_loop_moments(ctl)
        k_mat = ctl.K[:-1]
        spread = np.einsum("tij,tjk,tik->t", k_mat, mom.cov[:-1], k_mat)
        return float(np.mean(spread[away]))

    basis_rows = []
    for nb in N_BASIS_SWEEP:
        m_b = ProMP.fit(list(np.stack(demos.positions)), GaussianBasis(nb), dt=dt)
        d_b = m_b.trajectory(t)
        model_err = profile_error(d_b.position_std[:, 0], demo_std)
        own = FeedbackController.from_trajectory(d_b)
        own_noise = float(np.median(own.control_noise[:-1, 0, 0]))
        put(
            f"basis_sweep.n{nb}.model_std_error",
            model_err,
            f"n_basis={nb}: learned distribution's std-profile error vs the demos",
        )
        put(
            f"basis_sweep.n{nb}.derived_control_noise",
            own_noise,
            f"n_basis={nb}: median Σu derived by the discrete design",
        )
        row: list[Any] = [nb, fmt(model_err), fmt(own_noise)]
        for src, (method, plant_noise, label) in VARIANTS.items():
            c_b = FeedbackController.from_trajectory(
                d_b, method=method, control_noise=su if plant_noise else None
            )
            err_b = exact_row(c_b)[2]
            put(
                f"basis_sweep.n{nb}.{src}.std_error_vs_demos",
                err_b,
                f"n_basis={nb}, {label}: exact closed-loop std-profile error vs the demos",
            )
            row.append(fmt(err_b))
        basis_rows.append(tuple(row))
    gain_rows = []
    for src in ("promp_discrete", "promp_continuous"):
        method = VARIANTS[src][0]
        via, effort, se = exact_row(
            FeedbackController.from_trajectory(dist, method=method, control_noise=su)
        )
        gain_rows.append((VARIANTS[src][2], fmt(via), fmt(effort, 4), fmt(se)))
        put(
            f"{src}.via_rms_error_exact",
            via,
            f"{VARIANTS[src][2]}: exact RMS error at the task points",
        )
        put(
            f"{src}.effort_away_exact",
            effort,
            f"{VARIANTS[src][2]}: exact E[u^2] away from the task points",
        )
    for az in ALPHA_Z_SWEEP:
        dmp_a = DMP.fit(t, demo_mean[:, None], alpha_z=az)
        via, effort, se = exact_row(dmp_controller(dmp_a, t, control_noise=su))
        gain_rows.append(
            (
                f"DMP, alpha_z = {az:g} (K_p = {dmp_a.stiffness:g}, K_d = {dmp_a.damping:g})",
                fmt(via),
                fmt(effort, 4),
                fmt(se),
            )
        )
        put(
            f"dmp_sweep.alpha_z{az:g}.via_rms_error_exact",
            via,
            f"DMP with alpha_z={az:g}: exact RMS error at the task points",
        )
        put(
            f"dmp_sweep.alpha_z{az:g}.effort_away_exact",
            effort,
            f"DMP with alpha_z={az:g}: exact E[u^2] away from the task points",
        )

    # matched accuracy: the DMP gain alpha_z at which its exact RMS error at the task points
    # equals the ProMP's, and both efforts there (the claim is judged on this)
    def dmp_exact(az: float) -> tuple[float, float, float]:
        return exact_row(
            dmp_controller(DMP.fit(t, demo_mean[:, None], alpha_z=az), t, control_noise=su)
        )

    matched_rows = []
    for src in ("promp_discrete", "promp_continuous"):
        want = metrics[f"{src}.via_rms_error_exact"]
        lo, hi = ALPHA_Z_BRACKET
        f_lo, f_hi = dmp_exact(lo)[0] - want, dmp_exact(hi)[0] - want
        if f_lo * f_hi > 0:  # no gain in the bracket matches: report the closest end
            az = lo if abs(f_lo) < abs(f_hi) else hi
        else:
            az = float(
                np.exp(
                    brentq(
                        lambda la, w=want: dmp_exact(float(np.exp(la)))[0] - w,
                        np.log(lo),
                        np.log(hi),
                        xtol=1e-6,
                    )
                )
            )
        via_m, effort_m, _ = dmp_exact(az)
        label = VARIANTS[src][2]
        prefix = "matched_accuracy." if src == "promp_discrete" else f"matched_accuracy.{src}."
        put(
            f"{prefix}dmp_alpha_z",
            az,
            f"DMP gain alpha_z whose exact RMS error at the task points equals that of the {label}"
            f" (searched in {list(ALPHA_Z_BRACKET)})",
        )
        put(
            f"{prefix}dmp_via_rms_error",
            via_m,
            "DMP at that alpha_z: exact RMS error at the task points",
        )
        put(
            f"{prefix}dmp_effort_away",
            effort_m,
            "DMP at that alpha_z: exact E[u^2] away from the task points",
        )
        put(
            f"{prefix}promp_effort_away",
            metrics[f"{src}.effort_away_exact"],
            f"{label}: exact E[u^2] away from the task points (same quantity)",
        )
        put(f"{prefix}promp_via_rms_error", want, f"{label}: exact RMS error at the task points")
        dmp_m = dmp_controller(DMP.fit(t, demo_mean[:, None], alpha_z=az), t, control_noise=su)
        promp_c = FeedbackController.from_trajectory(
            dist, method=VARIANTS[src][0], control_noise=su
        )
        put(
            f"{prefix}dmp_feedback_effort_away",
            exact_feedback(dmp_m),
            "DMP at that alpha_z: exact Var(u) (tr K Sigma K^T) averaged over the steps away",
        )
        put(
            f"{prefix}promp_feedback_effort_away",
            exact_feedback(promp_c),
            f"{label}: exact Var(u) (tr K Sigma K^T) averaged over the steps away",
        )
        matched_rows.append(
            (
                label,
                fmt(want),
                fmt(az),
                fmt(via_m),
                fmt(effort_m, 4),
                fmt(metrics[f"{src}.effort_away_exact"], 4),
            )
        )
    matched_table = Table(
        "Matched accuracy: the DMP's gain set so that its exact RMS error at the task points "
        "equals the ProMP's (exact moments, demos' Σu)",
        (
            "ProMP controller",
            "ProMP RMS error",
            "DMP alpha_z",
            "DMP RMS error",
            "DMP E[u^2] away",
            "ProMP E[u^2] away",
        ),
        tuple(matched_rows),
    )
    basis_table = Table(
        "Sensitivity to the number of basis functions (exact closed-loop std-profile error "
        "vs the demonstrations)",
        ("n_basis", "learned model", "derived Σu (median)", *(v[2] for v in VARIANTS.values())),
        tuple(basis_rows),
    )
    gain_table = Table(
        "Sensitivity to the DMP's gains (exact moments, demos' Σu): a stiffer DMP is more "
        "accurate at the via-points and spends more control",
        ("controller", "RMS error at task points", "E[u^2] away", "std-profile error"),
        tuple(gain_rows),
    )

    parameters = {
        "n_demos": n_demos,
        "n_basis": n_basis,
        "basis": "GaussianBasis (centres in [0, 1])",
        "dt": dt,
        "control_noise_Sigma_u": float(su[0, 0]),
        "n_rollouts": n_rollouts,
        "learner": "EM (default prior)",
        "dmp": "n_basis=30, alpha_z=25, beta_z=6.25, final velocity of the mean",
        "effort_window_s": window,
        "matched_accuracy": "alpha_z found by root search (brentq in log alpha_z, bracket "
        f"{list(ALPHA_Z_BRACKET)}) on the exact RMS error at the task points; the effort "
        "claim is judged there (chosen before the run), the default-gain result is kept beside it",
        "via_points": [[float(a), float(b)] for a, b in zip(task_t, task_q, strict=True)],
    }

    srcs = ["demos", "model", *VARIANTS, "dmp"]
    labels = {
        "demos": "demonstrations",
        "model": "learned ProMP (distribution)",
        **{k: v[2] for k, v in VARIANTS.items()},
        "dmp": "DMP on the mean, demos' Σu",
    }
    rows = []
    for s in srcs:
        via_std = metrics.get(f"{s}.exact_via_std", metrics.get(f"{s}.via_std"))
        rows.append(
            (
                labels[s],
                fmt(metrics.get(f"{s}.via_rms_error")),
                fmt(via_std),
                fmt(metrics.get(f"{s}.std_error_vs_demos")),
                fmt(metrics.get(f"{s}.mean_error_vs_demos")),
                fmt(metrics.get(f"{s}.effort_away"), 4),
                fmt(metrics.get(f"{s}.feedback_effort_away"), 4),
                fmt(metrics.get(f"{s}.effort_total"), 4),
            )
        )
    table = Table(
        f"Via-point task: task points at t = {fmt(task_t.tolist())} s",
        (
            "source",
            "RMS error at task points",
            "std at task points",
            "std-profile error",
            "mean error [demo std]",
            "effort away",
            "feedback effort away",
            "effort total",
        ),
        tuple(rows),
    )

    claims = _claims(metrics)
    fig = _figure(
        t, y_demo, demo_mean, demo_std, rollouts, exact_std, dist, qd, dstd, task_t, task_q
    )
    summary = (
        f"{n_demos} LQR demonstrations (Σu = {fmt(float(su[0, 0]))}) through the via-points "
        f"{fmt(task_q[:-1].tolist())} at t = {fmt(task_t[:-1].tolist())} s and the goal "
        f"{fmt(float(task_q[-1]))}. The ProMP ({n_basis} Gaussian bases, EM) is executed "
        f"{n_rollouts} times by each controller variant, the DMP (learned on the demos' mean) "
        f"{n_rollouts} times, all on the same plant. The discrete design derives Σu ≈ "
        f"{fmt(derived_noise)} from the learned distribution, far below the demonstrations' "
        f"{fmt(float(su[0, 0]))}: the smooth basis representation has almost deterministic "
        "one-step transitions, so most of the demonstrated variance must come from the "
        "feedback, not the noise. Std values are exact closed-loop moments; errors and "
        "efforts are rollout averages. Effort = mean commanded u² (the controller's output "
        f"before the noise) over the steps farther than {window} s from every task point; "
        "'feedback effort' = the variance of the commanded u across executions there. "
        "Std-profile error = mean over t of |std - demos' std| / mean over t of demos' std; "
        "mean error = mean over t of |mean - demos' mean| in units of the demos' "
        "time-averaged std. The sensitivity tables use exact moments (no sampling)."
    )
    return ExperimentResult(
        NAME,
        metrics,
        {NAME: fig},
        claims,
        docs,
        (table, matched_table, basis_table, gain_table),
        parameters,
        summary,
    )


def _claims(m: dict[str, Any]) -> list[Claim]:
    def sweep(what: str) -> str:
        return ", ".join(
            f"{fmt(m[f'dmp_sweep.alpha_z{az:g}.{what}'], 4)} at alpha_z = {az:g}"
            for az in ALPHA_Z_SWEEP
        )

    claims = [
        Claim(
            "Fig 2b: the demonstrations show a lot of variability due to the noise in the system "
            "(and it shrinks at the via-points)",
            f"demo std at task points {fmt(m['demos.via_std'])}, largest/smallest std (t >= 0.1 s) "
            f"{fmt(m['demos.std_max_over_min'])}",
            m["demos.std_max_over_min"] > 3.0,
            "criterion: largest/smallest std > 3 (a property of the generator, checked so the rest "
            "is meaningful)",
        )
    ]
    for src, (_, plant_noise, label) in VARIANTS.items():
        se, me = m[f"{src}.std_error_vs_demos"], m[f"{src}.mean_error_vs_demos"]
        held = se <= REPRODUCE_TOL and me <= REPRODUCE_TOL
        reason = (
            ""
            if held
            else (
                " Not held: the discrete gains do not depend on the noise, and the plant's Σu is "
                "larger than the one the design derives, so the closed loop is wider than the "
                "demonstrations."
                if src == "promp_discrete"
                else " Not held."
            )
        )
        claims.append(
            Claim(
                f"Fig 2a: the ProMP can exactly reproduce the demonstrated trajectory distribution "
                f"[{label}]",
                f"std-profile error {fmt(se)} (learned model alone "
                f"{fmt(m['model.std_error_vs_demos'])}), mean error {fmt(me)} demo std, "
                f"std at task points "
                f"{fmt(m[f'{src}.exact_via_std'])} vs demos {fmt(m['demos.via_std'])}",
                held,
                f"criterion: std-profile error and mean error both <= {REPRODUCE_TOL} (a 20-sample "
                f"std has ~16% sampling error).{reason}"
                + ("" if plant_noise else " Uses the controller's own Σu, not the plant's."),
                ""
                if held
                else (
                    "the discrete gains ignore the plant's Σu, which is larger than the derived "
                    "one, so the closed loop is wider than the demonstrations"
                    if src == "promp_discrete"
                    else f"closed-loop std-profile error {fmt(se)} / mean error {fmt(me)} exceed "
                    f"{REPRODUCE_TOL}"
                ),
            )
        )
    dmp_follow = m["dmp.mean_rmse_rel"]
    claims.append(
        Claim(
            "Fig 2c: the DMP can follow the mean of the demonstrations",
            f"RMSE of the DMP's mean vs the demos' mean = {fmt(dmp_follow)} of its peak-to-peak",
            dmp_follow <= FOLLOW_MEAN_TOL,
            f"criterion: <= {FOLLOW_MEAN_TOL}",
        )
    )
    claims.append(
        Claim(
            "Fig 2c: the DMP can not adapt its variance",
            f"largest/smallest std: DMP {fmt(m['dmp.std_max_over_min'])}, demos "
            f"{fmt(m['demos.std_max_over_min'])}",
            m["dmp.std_max_over_min"] < 2.0 < m["demos.std_max_over_min"],
            "criterion: DMP ratio < 2 while the demos' ratio > 2",
        )
    )
    for src in ("promp_discrete", "promp_continuous"):
        label = VARIANTS[src][2]
        claims.append(
            Claim(
                f"Fig 2c: the accuracy at the via-points is worse for the DMP than for the ProMP "
                f"[{label}]",
                f"RMS error at task points: DMP {fmt(m['dmp.via_rms_error'])}, ProMP "
                f"{fmt(m[f'{src}.via_rms_error'])}",
                m["dmp.via_rms_error"] > m[f"{src}.via_rms_error"],
                "criterion: DMP error > ProMP error, same plant and Σu. Depends on the DMP's "
                "gains (default alpha_z = 25): exact errors " + sweep("via_rms_error_exact"),
                ""
                if m["dmp.via_rms_error"] > m[f"{src}.via_rms_error"]
                else "at its default gain the DMP is as accurate as the ProMP",
            )
        )
        prefix = "matched_accuracy." if src == "promp_discrete" else f"matched_accuracy.{src}."
        d_m, p_m = m[f"{prefix}dmp_effort_away"], m[f"{prefix}promp_effort_away"]
        held = d_m > p_m
        claims.append(
            Claim(
                f"Fig 2c: the DMP's control actions are higher in non-relevant areas, at matched "
                f"accuracy [{label}]",
                f"exact E[u^2] away from task points with the DMP's gain set to the ProMP's "
                f"accuracy (alpha_z = {fmt(m[f'{prefix}dmp_alpha_z'])}, RMS error "
                f"{fmt(m[f'{prefix}promp_via_rms_error'])}): DMP {fmt(d_m, 4)}, ProMP "
                f"{fmt(p_m, 4)}; at the DMP's default gain (alpha_z = 25, rollouts): DMP "
                f"{fmt(m['dmp.effort_away'], 4)}, ProMP {fmt(m[f'{src}.effort_away'], 4)}",
                held,
                "criterion: DMP effort > ProMP effort at the gain where both are equally "
                "accurate at the task points, same plant and Σu (chosen before the run: at its "
                "default gain the DMP is less accurate, so its lower effort buys nothing). "
                "Effort = mean commanded u^2, dominated by the accelerations of the movement "
                "itself. DMP efforts for other gains (exact): " + sweep("effort_away_exact"),
                ""
                if held
                else "a DMP as accurate as the ProMP at the via-points spends less control "
                "away from them",
            )
        )
        fd, fp = m[f"{prefix}dmp_feedback_effort_away"], m[f"{prefix}promp_feedback_effort_away"]
        claims.append(
            Claim(
                "Fig 2c: the DMP's control actions are higher in non-relevant areas, counting "
                f"only the feedback part (variance of u), at matched accuracy [{label}]",
                f"exact Var(u) away from task points at matched accuracy: DMP {fmt(fd, 4)}, "
                f"ProMP {fmt(fp, 4)}; at the default gain (rollouts): DMP "
                f"{fmt(m['dmp.feedback_effort_away'], 4)}, ProMP "
                f"{fmt(m[f'{src}.feedback_effort_away'], 4)} (demos "
                f"{fmt(m['demos.feedback_effort_away'], 4)})",
                fd > fp,
                "criterion: DMP > ProMP at matched accuracy, same plant and Σu. A second reading "
                "of the claim, reported beside the first rather than instead of it",
                ""
                if fd > fp
                else "the ProMP's time-varying gains spend more feedback than a uniformly stiff "
                "DMP of the same accuracy",
            )
        )
    return claims


def _figure(
    t: np.ndarray,
    y_demo: np.ndarray,
    demo_mean: np.ndarray,
    demo_std: np.ndarray,
    rollouts: dict[str, np.ndarray],
    exact_std: dict[str, np.ndarray],
    dist: Any,
    qd: np.ndarray,
    dstd: np.ndarray,
    task_t: np.ndarray,
    task_q: np.ndarray,
) -> Any:
    fig, axes = new_figure(2, 2, figsize=(11, 7))
    n_show = 20
    a, b, c, d = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    band(a, t, demo_mean, demo_std, "C3", "demonstrations")
    q = rollouts["promp_discrete"]
    band(a, t, q.mean(axis=0), q.std(axis=0, ddof=1), "C0", "ProMP rollouts", alpha=0.2)
    for r in q[:n_show]:
        a.plot(t, r, color="C0", lw=0.5, alpha=0.6)
    a.set_title("(a) ProMP controller, discrete design, demos' Σu")
    band(b, t, demo_mean, demo_std, "C3", "demonstrations")
    for r in y_demo[:5]:
        b.plot(t, r, color="k", lw=0.8)
    b.set_title("(b) five of the demonstrations")
    band(c, t, demo_mean, demo_std, "C3", "demonstrations")
    band(c, t, qd.mean(axis=0), qd.std(axis=0, ddof=1), "C2", "DMP rollouts", alpha=0.2)
    for r in qd[:n_show]:
        c.plot(t, r, color="C2", lw=0.5, alpha=0.6)
    c.set_title("(c) DMP trained on the mean, demos' Σu")
    for ax in (a, b, c):
        ax.plot(task_t, task_q, "kx", ms=9, mew=2)
        ax.set_ylabel("q")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8, loc="lower left")
    d.plot(t, demo_std, color="C3", lw=2, label="demonstrations")
    d.plot(t, dist.position_std[:, 0], color="k", ls=":", label="learned ProMP")
    styles = {
        "promp_discrete": ("C0", "-"),
        "promp_continuous": ("C4", "--"),
        "promp_own_noise": ("C1", "-."),
    }
    for src, s in exact_std.items():
        d.plot(t, s, color=styles[src][0], ls=styles[src][1], label=VARIANTS[src][2])
    d.plot(t, dstd, color="C2", label="DMP")
    d.set_yscale("log")
    d.set_ylim(1e-3, None)
    d.set_title("(d) position std (exact closed-loop moments)")
    d.set_xlabel("t [s]")
    d.set_ylabel("std of q")
    d.legend(fontsize=8)
    return fig
