"""
Task-space conditioning and orientation ProMPs: the evaluation
==============================================================

Evaluates task-space conditioning and orientation ProMPs; writes docs/task_space.md and figures.

1. Reachable Cartesian targets on the 7-DoF MuJoCo arm: the end-effector error of the
   conditioned mean, the iterations, and the spread of the samples' end-effector positions
   against the requested std.
2. Execution: the joint-space primitive conditioned on a Cartesian via-point, run by the
   feedback controller on the arm (inverse dynamics), end-effector error over rollouts.
3. The orientation ProMP against a naive Euclidean ProMP on quaternion components: unit-norm
   violation, geodesic error at via-orientations, held-out log-likelihood.

Run: python examples/task_space_evaluation.py [--out-dir docs] [--quick]
(needs ``promp[sim,plot]``)
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

import promp
from promp.kinematics import (
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
    rotation_angle,
)
from promp.sim import MujocoKinematics, load_arm_model
from promp.sim.execute import arm_demonstrations, execute_on_arm

T_VIA = 0.6


# --------------------------------------------------------------------------- 1. targets
def reachable_targets(model, kin, n_targets, seed):
    """Targets = forward kinematics of prior samples (reachable, plausible)."""
    q = model.sample([T_VIA], n_targets, rng=seed)[:, 0]
    targets, _ = kin.forward(q)
    errors, iters, iters_1e6, conv, dists = [], [], [], [], []
    for y in targets:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", promp.PlausibilityWarning)
            c = model.condition_task(T_VIA, kin, position=y)
        rep = c.task_conditioning
        pos, _ = kin.forward(c.mean_positions([T_VIA])[0])
        errors.append(float(np.linalg.norm(pos - y)))
        iters.append(rep.n_iter)
        iters_1e6.append(int(np.argmax(rep.error_history < 1e-6)))
        conv.append(rep.converged)
        dists.append(float(rep.prior_distance[0]))
    return {
        "targets": targets,
        "error": np.array(errors),
        "n_iter": np.array(iters),
        "n_iter_1e6": np.array(iters_1e6),
        "converged": np.array(conv),
        "prior_distance": np.array(dists),
    }


def spread_vs_std(model, kin, stds, n_targets, seed):
    """Samples' end-effector spread along the prior's task-space eigen-directions."""
    rows = []
    q = model.sample([T_VIA], n_targets, rng=seed)[:, 0]
    targets, _ = kin.forward(q)
    for s in stds:
        ratios_wide, ratios_pred = [], []
        for i, y in enumerate(targets):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", promp.PlausibilityWarning)
                c = model.condition_task(T_VIA, kin, position=y, position_std=s)
            jac = kin.jacobian(c.mean_positions([T_VIA])[0])[:3]
            prior = jac @ model.trajectory([T_VIA]).position_cov[0] @ jac.T
            lam, vec = np.linalg.eigh(prior)
            pos, _ = kin.forward(c.sample([T_VIA], 1000, rng=seed + 100 + i)[:, 0])
            spread = (pos @ vec).std(axis=0)
            expected = s / np.sqrt(1.0 + s * s / lam)
            wide = lam > (3 * s) ** 2
            ratios_wide.extend(spread[wide] / s)
            ratios_pred.extend(spread / expected)
        rows.append((s, np.array(ratios_wide), np.array(ratios_pred)))
    return rows


# --------------------------------------------------------------------------- 2. execution
def execution(model, kin, n_rollouts, seed):
    q = model.sample([T_VIA], 1, rng=seed)[0, 0]
    target, _ = kin.forward(q)
    target = target + np.array([0.0, 0.02, 0.0])  # 2 cm off a sampled posture: a real request
    s = 0.005
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.PlausibilityWarning)
        cond = model.condition_task(T_VIA, kin, position=target, position_std=s)
    t = np.linspace(0.0, 1.0, 101)  # dt = 10 ms
    out = {}
    for name, prim in (("prior", model), ("conditioned", cond)):
        ctl = promp.FeedbackController.from_trajectory(prim.trajectory(t))
        runs = execute_on_arm(ctl, n_rollouts, rng=seed + 1)
        k = int(np.argmin(np.abs(t - T_VIA)))
        ee, _ = kin.forward(runs.positions[:, k])
        ee_all, _ = kin.forward(runs.positions)
        out[name] = {
            "ee_at_via": ee,
            "ee_paths": ee_all,
            "error": np.linalg.norm(ee - target, axis=1),
            "limit_distance": runs.limit_distance,
        }
    pred = cond.task_trajectory([T_VIA], kin)
    out["target"] = target
    out["std"] = s
    out["t"] = t
    out["predicted_std"] = pred.position_std[0]
    out["mean_error"] = float(
        np.linalg.norm(kin.forward(cond.mean_positions([T_VIA])[0])[0] - target)
    )
    return out


# --------------------------------------------------------------------------- 3. orientation
T = np.linspace(0.0, 1.0, 60)
Q0 = quaternion_exp([0.4, -0.6, 1.2])


def _true_mean(t):
    return quaternion_multiply(
        quaternion_exp(np.stack([1.2 * np.sin(np.pi * t), 0.8 * t, -0.6 * t**2], axis=1)), Q0
    )


def orientation_demos(n, seed, spread):
    rng = np.random.default_rng(seed)
    basis = promp.GaussianBasis(5)(T)
    return [
        quaternion_multiply(
            quaternion_exp(basis @ (spread * rng.standard_normal((5, 3)))), _true_mean(T)
        )
        for _ in range(n)
    ]


def _align(qs, ref):
    """Sign-align quaternions (n, 4) to the hemisphere of ref (n, 4)."""
    return np.where(np.sum(qs * ref, axis=-1, keepdims=True) < 0, -qs, qs)


def _projected_normal_logpdf(u, mean, cov):
    """log of int_0^inf r^3 N(r u; mean, cov) dr: the density on S^3 (surface measure) of
    x / |x| for x ~ N(mean, cov) in R^4, by quadrature over r."""
    r = np.linspace(1e-6, 3.0, 6001)
    ci = np.linalg.inv(cov)
    _, logdet = np.linalg.slogdet(cov)
    a = u @ ci @ u
    b = u @ ci @ mean
    c = mean @ ci @ mean
    expo = -0.5 * (a * r * r - 2 * b * r + c)
    top = expo.max()
    integral = np.trapezoid(r**3 * np.exp(expo - top), r)
    return float(np.log(integral) + top - 0.5 * logdet - 2.0 * np.log(2 * np.pi))


def orientation_comparison(n_train, n_test, seed, spread):
    train = orientation_demos(n_train, seed, spread)
    test = orientation_demos(n_test, seed + 1, spread)
    basis = promp.GaussianBasis(10)
    ours = promp.OrientationProMP.fit(train, basis, dt=T[1])
    ref = train[0][0]
    naive = promp.ProMP.fit(
        [_align(q, np.broadcast_to(ref, q.shape)) for q in train], basis, dt=T[1]
    )
    res = {}
    # unit-norm violation of samples
    s_ours = ours.sample(T, 1000, rng=seed)
    s_naive = naive.sample(T, 1000, rng=seed)
    res["norm_ours"] = np.abs(np.linalg.norm(s_ours, axis=-1) - 1.0)
    res["norm_naive"] = np.abs(np.linalg.norm(s_naive, axis=-1) - 1.0)
    # geodesic error at via-orientations of held-out demos (3 via times each), the via given in
    # the demo's own sign, and sign-flipped (the same rotation)
    idx = np.array([12, 30, 48])
    geo = {
        k: []
        for k in ("ours_exact", "naive_exact", "ours_std", "naive_std", "ours_flip", "naive_flip")
    }
    pred = {"ours": [], "naive": [], "ours_flip": [], "naive_flip": []}
    for q in test:
        g = q[idx]
        for tag, sign in (("", 1.0), ("_flip", -1.0)):
            c = ours.condition(T[idx], orientation=sign * g)
            geo["ours" + (tag or "_exact")].extend(rotation_angle(c.trajectory(T[idx]).mean, g))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", promp.PlausibilityWarning)
                cn = naive.condition_on([promp.ViaPoint(T[i], position=sign * q[i]) for i in idx])
            m = cn.mean_positions(T[idx])
            geo["naive" + (tag or "_exact")].extend(
                rotation_angle(m / np.linalg.norm(m, axis=1, keepdims=True), g)
            )
            rest = np.setdiff1d(np.arange(T.size), idx)
            pred["ours" + tag].extend(rotation_angle(c.trajectory(T[rest]).mean, q[rest]))
            mn = cn.mean_positions(T[rest])
            pred["naive" + tag].extend(
                rotation_angle(mn / np.linalg.norm(mn, axis=1, keepdims=True), q[rest])
            )
        cs = ours.condition(T[idx], orientation=g, orientation_std=0.02)
        geo["ours_std"].extend(rotation_angle(cs.trajectory(T[idx]).mean, g))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", promp.PlausibilityWarning)
            cn = naive.condition_on(
                [promp.ViaPoint(T[i], position=q[i], position_std=0.01) for i in idx]
            )
        m = cn.mean_positions(T[idx])
        geo["naive_std"].extend(rotation_angle(m / np.linalg.norm(m, axis=1, keepdims=True), g))
    res["geodesic"] = {k: np.array(v) for k, v in geo.items()}
    res["prediction"] = {k: np.array(v) for k, v in pred.items()}
    # the naive mean through a sign-flipped via: its norm along the trajectory
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.PlausibilityWarning)
        cn = naive.condition_on([promp.ViaPoint(T[30], position=-test[0][30])])
    res["naive_flip_max_norm"] = float(np.linalg.norm(cn.mean_positions(T), axis=1).max())
    # held-out log-likelihood: per-step marginal densities on S^3 (surface measure)
    tr_o = ours.tangent.trajectory(T)
    noise = ours.tangent.observation_noise**2
    m_traj = ours.mean_trajectory(T)
    tr_n = naive.trajectory(T)
    nn = naive.observation_noise**2
    ll_o, ll_n = [], []
    for q in test:
        v = quaternion_log(quaternion_multiply(q, quaternion_conjugate(m_traj)))
        for k in range(T.size):
            cov = tr_o.position_cov[k] + np.diag(noise)
            r = v[k] - tr_o.position_mean[k]
            _, logdet = np.linalg.slogdet(cov)
            lv = -0.5 * (r @ np.linalg.solve(cov, r) + logdet + 3 * np.log(2 * np.pi))
            th = np.linalg.norm(v[k])
            jac = 0.125 * (np.sinc(th / (2 * np.pi))) ** 2  # dvol(S^3) / d^3 v of the exp map
            ll_o.append(lv - np.log(jac))
            mu = tr_n.position_mean[k]
            u = q[k] if q[k] @ mu >= 0 else -q[k]
            ll_n.append(_projected_normal_logpdf(u, mu, tr_n.position_cov[k] + np.diag(nn)))
    res["ll_ours"] = float(np.mean(ll_o))
    res["ll_naive"] = float(np.mean(ll_n))
    res["models"] = (ours, naive, test)
    return res


# --------------------------------------------------------------------------- figures
def figures(out_dir, tgt, exe, ori, spread_rows):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].semilogy(np.maximum(tgt["error"], 1e-17), "o", ms=3)
    axes[0].axhline(1e-6, color="C3", lw=1, label="target 1e-6 m")
    axes[0].set(xlabel="target", ylabel="|FK(mean) - target| [m]", title="exact conditioning")
    axes[0].legend(fontsize=7)
    bins = np.arange(0.5, max(tgt["n_iter"].max(), 10) + 1.5)
    axes[1].hist(tgt["n_iter_1e6"], bins=bins, alpha=0.7, label="to 1e-6 m")
    axes[1].hist(tgt["n_iter"], bins=bins, alpha=0.5, label="to convergence")
    axes[1].set(xlabel="iterations", ylabel="targets", title="iterations")
    axes[1].legend(fontsize=7)
    ax = axes[2]
    for i, (s, wide, _) in enumerate(spread_rows):
        ax.plot(
            np.full(wide.size, i) + 0.1 * np.random.default_rng(i).standard_normal(wide.size),
            wide,
            ".",
            ms=3,
            label=f"s = {1000 * s:g} mm",
        )
    ax.axhspan(0.9, 1.1, color="0.85", label="10 %")
    ax.set(
        xticks=range(len(spread_rows)),
        xticklabels=[f"{1000 * r[0]:g} mm" for r in spread_rows],
        ylabel="sample std / s",
        title="spread along wide directions",
    )
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "figures", "task_space_targets.png"), dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    t = exe["t"]
    for j, axis in enumerate("xyz"):
        ax = axes[j]
        for name, col in (("prior", "0.6"), ("conditioned", "C0")):
            paths = exe[name]["ee_paths"][..., j]
            ax.plot(t, paths.T, color=col, lw=0.6, alpha=0.5)
        ax.plot(T_VIA, exe["target"][j], "r*", ms=10, label="Cartesian via-point")
        ax.set(xlabel="t [s]", ylabel=f"end-effector {axis} [m]")
    axes[0].plot([], [], color="0.6", label="prior rollouts")
    axes[0].plot([], [], color="C0", label="conditioned rollouts")
    axes[0].legend(fontsize=7)
    ax = axes[3]
    ax.hist(1000 * exe["prior"]["error"], bins=15, alpha=0.6, color="0.6", label="prior")
    ax.hist(1000 * exe["conditioned"]["error"], bins=15, alpha=0.8, color="C0", label="conditioned")
    ax.set(xlabel=f"|EE - target| at t={T_VIA} [mm]", ylabel="rollouts", title="arm execution")
    ax.legend(fontsize=7)
    fig.suptitle("Joint-space ProMP conditioned on a Cartesian point, executed on the MuJoCo arm")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "figures", "task_space_execution.png"), dpi=110)
    plt.close(fig)

    ours, naive, test = ori["models"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    s_o = ours.sample(T, 20, rng=1)
    s_n = naive.sample(T, 20, rng=1)
    for i in range(4):
        axes[0].plot(T, s_o[..., i].T, color=f"C{i}", lw=0.5, alpha=0.6)
    axes[0].set(xlabel="t [s]", ylabel="quaternion components", title="orientation ProMP samples")
    axes[1].plot(T, np.linalg.norm(s_n, axis=-1).T, color="C3", lw=0.6, alpha=0.6)
    axes[1].plot(T, np.linalg.norm(s_o, axis=-1).T, color="C0", lw=0.8)
    axes[1].set(
        xlabel="t [s]", ylabel="|q|", title="sample norms: naive (red) vs orientation (blue)"
    )
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "figures", "orientation_promp.png"), dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- report
def _q(a, p):
    return float(np.percentile(a, p))


def measure_speed(model, kin, targets, n=30):
    """Median times (ms) of condition_task and of one joint-space condition."""
    q = model.mean_positions([T_VIA])[0]
    out: dict = {"task": [], "joint": [], "task_cpu": [], "joint_cpu": []}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.PlausibilityWarning)
        for i in range(n):
            t0, c0 = time.perf_counter(), time.process_time()
            model.condition_task(T_VIA, kin, position=targets[i % len(targets)])
            t1, c1 = time.perf_counter(), time.process_time()
            model.condition(T_VIA, position=q)
            t2, c2 = time.perf_counter(), time.process_time()
            out["task"].append(t1 - t0)
            out["joint"].append(t2 - t1)
            out["task_cpu"].append(c1 - c0)
            out["joint_cpu"].append(c2 - c1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    res = {k: 1e3 * float(np.median(v)) for k, v in out.items()}
    res.update(load=load, n=n)
    return res


def write_report(path, tgt, spread_rows, exe, oris, settings, speed):
    lines = [
        "# Task space: Cartesian via-points for joint-space primitives, orientation ProMPs",
        "",
        "Generated by `python examples/task_space_evaluation.py` "
        f"({settings}); numbers are from that run.",
        "",
        "## Method",
        "",
        "`ProMP.condition_task(t, kinematics, position=..., orientation=..., position_std=...,",
        "orientation_std=...)` conditions a joint-space primitive on end-effector poses through a",
        "`promp.Kinematics` (`promp.sim.MujocoKinematics(model, site)` for any MJCF, via",
        "`mj_kinematics`/`mj_jacSite`; `promp.PlanarArm` in plain numpy). Iterated linearisation",
        "around the posterior mean (Gauss-Newton / iterated EKF): each iteration linearises the",
        "kinematics at the current posterior mean posture and conditions the *prior* on the",
        "linear-Gaussian observation `J q ~ N(y - f(q_i) + J q_i, s^2 I)`; orientation errors are",
        "world-frame rotation vectors `log(quat(q) * conj(target))` with the SO(3) left-Jacobian",
        "correction. The iterates are computed on the joint marginal of the via times (the same",
        "means, by marginalisation), and the weights are conditioned once, at the final",
        "linearisation, by `ProMP.condition_linear` (the Laplace posterior). Each step is a",
        "Newton-KKT step (the Gauss-Newton update plus a finite-difference curvature term;",
        "Gauss-Newton where that is no descent) with a backtracking line search on the MAP",
        "objective, exact targets entering as an l1 penalty, and a second-order correction near",
        "the solution: plain Gauss-Newton overshot or stalled on targets along a direction of",
        "little variance near full stretch. The fixed point is the MAP posture: with exact",
        "targets the posture closest to",
        "the prior in the prior's own metric (tested against scipy's SLSQP on a redundant planar",
        "3-link arm), so redundancy is resolved by the primitive's distribution.",
        "`result.task_conditioning` reports `n_iter`, `converged`, the errors, the target's",
        "distance from the primitive (in std, unscented) and the error history. Warnings:",
        "`PlausibilityWarning` for a target > 5 std from the primitive's task-space distribution",
        "and for a conditioned mean that misses its target (out of reach); `ConvergenceWarning`.",
        "",
        "`ProMP.task_trajectory(t, kinematics, method='linearized' | 'unscented')` gives the",
        "per-step mean position, mean quaternion and the 6x6 covariance of [position, rotation",
        "vector] (tested against Monte Carlo through the kinematics).",
        "",
        "## 1. Reachable Cartesian targets (7-DoF MuJoCo arm)",
        "",
        f"{tgt['error'].size} targets: forward kinematics of prior samples at t = {T_VIA} s "
        "(reachable by construction; their distance from the primitive's task-space distribution: "
        f"median {np.median(tgt['prior_distance']):.1f} std, "
        f"max {tgt['prior_distance'].max():.1f}).",
        "Exact conditioning (`position_std = 0`):",
        "",
        "| quantity | median | 95 % | max |",
        "|---|---|---|---|",
        f"| end-effector error of the conditioned mean (m) | {np.median(tgt['error']):.2e} | "
        f"{_q(tgt['error'], 95):.2e} | {tgt['error'].max():.2e} |",
        f"| iterations until the error is < 1e-6 m | {np.median(tgt['n_iter_1e6']):.0f} | "
        f"{_q(tgt['n_iter_1e6'], 95):.0f} | {tgt['n_iter_1e6'].max()} |",
        f"| iterations to convergence (posture step < 1e-6) | {np.median(tgt['n_iter']):.0f} | "
        f"{_q(tgt['n_iter'], 95):.0f} | {tgt['n_iter'].max()} |",
        "",
        f"Converged: {int(tgt['converged'].sum())} of {tgt['converged'].size}. Target: error "
        "< 1e-6 m within 10 iterations: "
        f"{'met' if tgt['error'].max() < 1e-6 and tgt['n_iter_1e6'].max() <= 10 else 'NOT met'}.",
        "",
        "With `position_std = s` the posterior is `(P^-1 + I / s^2)^-1` (P the prior's task-space",
        "covariance, linearised): along an eigen-direction of P with variance `lam` the samples'",
        "spread is `s / sqrt(1 + s^2 / lam)`, i.e. `s` wherever the primitive is wider than a few",
        "`s`. Measured over 1000 samples per target (the arm's task-space spread at t = 0.6 s has",
        "one narrow direction, about 1 mm, where the posterior is narrower than `s`):",
        "",
        "| s | directions wider than 3 s: sample std / s (median, min, max) "
        "| all directions: sample std / predicted (median, min, max) |",
        "|---|---|---|",
    ]
    for s, wide, pred in spread_rows:
        lines.append(
            f"| {1000 * s:g} mm | {np.median(wide):.3f}, {wide.min():.3f}, {wide.max():.3f} "
            f"({wide.size} directions) | {np.median(pred):.3f}, {pred.min():.3f}, "
            f"{pred.max():.3f} |"
        )
    lines += [
        "",
        "![targets](figures/task_space_targets.png)",
        "",
        "## 2. Execution on the MuJoCo arm",
        "",
        f"The joint-space primitive is conditioned on a Cartesian point at t = {T_VIA} s (2 cm off",
        f"a sampled posture, `position_std` = {1000 * exe['std']:g} mm), its trajectory",
        "distribution is turned into the stochastic feedback controller",
        "(`FeedbackController.from_trajectory`) and run on the arm through inverse dynamics",
        f"(`promp.sim.execute_on_arm`, {exe['conditioned']['error'].size} rollouts, 10 ms control",
        "period). End-effector error at the via time:",
        "",
        "| primitive | mean error (mm) | median (mm) | 95 % (mm) |",
        "|---|---|---|---|",
    ]
    for name in ("prior", "conditioned"):
        e = 1000 * exe[name]["error"]
        lines.append(f"| {name} | {e.mean():.2f} | {np.median(e):.2f} | {_q(e, 95):.2f} |")
    ee = exe["conditioned"]["ee_at_via"]
    lines += [
        "",
        f"Conditioned mean's own error: {1000 * exe['mean_error']:.2f} mm (a std > 0 trades the",
        "target against the prior). Rollout spread at the via time per axis: "
        + ", ".join(f"{1000 * v:.2f}" for v in ee.std(axis=0))
        + " mm; predicted by `task_trajectory`: "
        + ", ".join(f"{1000 * v:.2f}" for v in exe["predicted_std"])
        + " mm. Smallest joint-limit distance over the rollouts: "
        f"{exe['conditioned']['limit_distance'].min():.2f} rad.",
        "",
        "![execution](figures/task_space_execution.png)",
        "",
        "## 3. Orientation ProMP against a naive Euclidean ProMP on quaternion components",
        "",
        "`promp.OrientationProMP.fit(quaternions, basis, dt=...)`: a mean trajectory on S^3",
        "(`m(t) = exp(Psi_t a) * r`, a smoothed intrinsic mean) and a 3-DoF ProMP over the",
        "world-frame rotation-vector deviations `v(t) = log(q(t) * conj(m(t)))`; samples are",
        "`exp(v) * m`. Conditioning on a via-orientation is an exact linear observation of `v`.",
        "Every logarithm picks the hemisphere, so sign flips in the demonstrations do not change",
        "the model (tested). The naive model is `ProMP.fit` on the four components of",
        "sign-aligned demonstrations (the best case for it).",
        f"Data: {settings_orientation(oris[0])}; spreads (std of the smooth deviations) "
        + ", ".join(f"{r['spread']:g}" for r in oris)
        + " rad.",
        "",
        "| metric | "
        + " | ".join(
            f"orientation ProMP ({r['spread']:g} rad) | naive ({r['spread']:g} rad)" for r in oris
        )
        + " |",
        "|---|" + "---|---|" * len(oris),
    ]

    def row(label, fn):
        return (
            f"| {label} | " + " | ".join(f"{fn(r, 'ours')} | {fn(r, 'naive')}" for r in oris) + " |"
        )

    lines += [
        row(
            "unit-norm violation of 1000 samples, max abs(norm - 1)",
            lambda r, m: f"{r['norm_' + m].max():.1e}",
        ),
        row("... median over samples and steps", lambda r, m: f"{np.median(r['norm_' + m]):.1e}"),
        row(
            "geodesic error at 3 exact via-orientations, max (rad)",
            lambda r, m: f"{r['geodesic'][m + '_exact'].max():.1e}",
        ),
        row(
            "... via given as -q (the same rotation), max (rad)",
            lambda r, m: f"{r['geodesic'][m + '_flip'].max():.1e}",
        ),
        row(
            "... via with std 0.02 rad (naive: 0.01 per component), median (rad)",
            lambda r, m: f"{np.median(r['geodesic'][m + '_std']):.1e}",
        ),
        row(
            "geodesic error of the conditioned mean at the other steps, median (rad)",
            lambda r, m: f"{np.median(r['prediction'][m]):.3f}",
        ),
        row(
            "... with the vias given as -q, median (rad)",
            lambda r, m: f"{np.median(r['prediction'][m + '_flip']):.3f}",
        ),
        row(
            "held-out log-likelihood per step, density on S^3 (surface measure)",
            lambda r, m: f"{r['ll_' + m]:.2f}",
        ),
        "",
        "The naive model's density on S^3 is that of `x / |x|` for its Gaussian `x` in R^4 (the",
        "projected normal, by quadrature over the radius); the orientation ProMP's is its tangent",
        "Gaussian times the exp map's volume factor `8 / sinc(theta / 2)^2`. Both are per-step",
        "marginals with the models' observation noise. Conditioned on one via given as -q (the",
        "same rotation), the naive mean leaves the sphere: its largest norm along the trajectory",
        "is "
        + ", ".join(f"{r['naive_flip_max_norm']:.1f} ({r['spread']:g} rad)" for r in oris)
        + ". Without sign flips the naive model is about as accurate as the orientation ProMP",
        "for these spreads once its outputs are normalised after the fact: the structural gains",
        "are unit-norm samples and conditioned means, and the double cover.",
        "",
        "![orientation](figures/orientation_promp.png)",
        "",
        "## Speed",
        "",
        "Task-space conditioning of the 7-DoF, 20-basis primitive (140 weights) on one exact",
        f"Cartesian point, median of {speed['n']} calls in this run: {speed['task']:.2f} ms wall,",
        f"{speed['task_cpu']:.2f} ms CPU; one joint-space `condition` of the same primitive: "
        f"{speed['joint']:.2f} ms wall, {speed['joint_cpu']:.2f} ms CPU (CPU ratio "
        f"{speed['task_cpu'] / speed['joint_cpu']:.1f}). Load average {speed['load']:.1f} on "
        f"{os.cpu_count()} core(s) during the run: a shared machine, so the ratio is the number",
        "to quote; the issue's target (<= 5 ms) is "
        + ("met in this run." if speed["task"] <= 5.0 else "not met (wall clock) in this run."),
        "`benchmarks/bench_task_space.py` measures more cases (a std, a full pose).",
        "",
    ]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))


def settings_orientation(ori):
    ours, _, test = ori["models"]
    return (
        f"{ori['n_train']} training and {len(test)} held-out synthetic demonstrations of "
        f"{T.size} steps (smooth deviations around a mean sweeping about 1.5 rad), "
        f"{ours.n_basis} basis functions"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out-dir", default="docs")
    ap.add_argument("--quick", action="store_true", help="fewer targets and rollouts")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    os.makedirs(os.path.join(args.out_dir, "figures"), exist_ok=True)
    n_targets = 10 if args.quick else 50
    n_spread = 3 if args.quick else 10
    n_roll = 6 if args.quick else 30
    t0 = time.perf_counter()
    demos = arm_demonstrations(50, rng=args.seed)
    model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(20), times=demos.times)
    kin = MujocoKinematics(load_arm_model(), "ee")
    tgt = reachable_targets(model, kin, n_targets, args.seed + 1)
    spread_rows = spread_vs_std(model, kin, (0.002, 0.005), n_spread, args.seed + 2)
    exe = execution(model, kin, n_roll, args.seed + 3)
    oris = []
    for spread in (0.15, 0.5):
        ori = orientation_comparison(20, 10, args.seed + 4, spread)
        ori["n_train"] = 20
        ori["spread"] = spread
        oris.append(ori)
    figures(args.out_dir, tgt, exe, oris[0], spread_rows)
    settings = (
        f"seed {args.seed}; arm primitive: 50 demonstrations of promp.sim.execute."
        f"arm_demonstrations, 20 basis functions per joint; {n_targets} targets; "
        f"{time.perf_counter() - t0:.0f} s"
    )
    speed = measure_speed(model, kin, tgt["targets"])
    write_report(
        os.path.join(args.out_dir, "task_space.md"), tgt, spread_rows, exe, oris, settings, speed
    )
    print(
        f"targets: max error {tgt['error'].max():.2e} m, max iterations to 1e-6 "
        f"{tgt['n_iter_1e6'].max()}; execution: mean error "
        f"{1000 * exe['conditioned']['error'].mean():.2f} mm; orientation: naive norm violation "
        f"{ori['norm_naive'].max():.2e}, ours {ori['norm_ours'].max():.2e}; wrote "
        f"{os.path.join(args.out_dir, 'task_space.md')}"
    )


if __name__ == "__main__":
    main()
