"""Generalisation to new targets (seed Fig. 4): ProMP conditioning vs a DMP with a new goal.

Demonstrations by the optimal controller of :func:`promp.datasets.target_demos` go from 0
through one intermediate via-point to one of several training targets; the via-point height
moves with the target (``via = 0 + via_offset + 0.5 * target``), so the demonstrated "shape"
is a bump over a line that tilts with the target. One ProMP is learned from all of them and
conditioned on held-out targets at the final time (position and zero velocity); a DMP learned
on the mean demonstration gets the held-out target as its goal (``DMP.with_goal``). Both are
executed on the same plant with the demonstrations' control noise.

Shape distance. For every held-out target the same optimal controller also produces
*reference* demonstrations (new noise) that nobody learns from: they are what the demonstrator
would have done for that target. The shape distance of a method is the RMSE over time between
the mean of its executions and the mean of these reference demonstrations, reported in the
units of ``q`` and relative to the reference's peak-to-peak. As a scale, the same distance is
given for the mean demonstration of the *nearest training target* (what one gets by not
adapting at all but picking the closest demonstration).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from promp.basis import GaussianBasis
from promp.control import FeedbackController, closed_loop_moments, simulate
from promp.datasets import target_demos
from promp.dmp import DMP, simulate_dmp
from promp.primitive import ProMP

from .common import Claim, ExperimentResult, Table, dmp_controller, fmt, new_figure, require, rmse

NAME = "targets"

TRAIN_TARGETS = (0.4, 0.7, 1.0, 1.3, 1.6)
TEST_TARGETS = (0.1, 0.55, 0.85, 1.15, 1.45, 1.9)  # 0.1 and 1.9 lie outside the training range

VIA_GAINS = (0.0, 0.5, 1.0)  # via-point height = 1.0 + gain * target; 0.5 is the main run
REACH_TOL = 0.02  # |q(T) - target| for "reaches the target"
SHAPE_TOL = 0.05  # shape RMSE / reference peak-to-peak for "keeps the shape"


def run(*, quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run the target-generalisation experiment (seed Fig. 4).

    Parameters
    ----------
    quick : fewer rollouts and reference demonstrations.
    seed : seeds the demonstrations, the references and the rollouts.

    Returns
    -------
    ExperimentResult
    """
    n_per_target, n_basis, dt = 5, 20, 0.01
    n_ref = 10 if quick else 50
    n_rollouts = 50 if quick else 500
    pos_std, vel_std = 1e-3, 1e-2
    seeds = np.random.SeedSequence([seed, 2]).spawn(4)
    train = np.array(TRAIN_TARGETS)
    test = np.array(TEST_TARGETS)
    inside = (test >= train.min()) & (test <= train.max())
    demos = target_demos(
        train, n_per_target=n_per_target, dt=dt, rng=np.random.default_rng(seeds[0])
    )
    ref = target_demos(test, n_per_target=n_ref, dt=dt, rng=np.random.default_rng(seeds[1]))
    t = require(demos.times, "times")[0]
    su = np.asarray(demos.control_noise)
    y = np.stack(demos.positions)  # (n_demos, n_steps, 1)
    ref_mean = np.stack(ref.positions)[:, :, 0].reshape(test.size, n_ref, -1).mean(axis=1)
    ref_ptp = np.ptp(ref_mean, axis=1)
    train_mean = y[:, :, 0].reshape(train.size, n_per_target, -1).mean(axis=1)
    i_via = int(np.rint(0.5 / dt))

    model = ProMP.fit(list(y), GaussianBasis(n_basis), dt=dt)
    cond = model.condition(
        float(t[-1]),
        position=test[:, None],
        position_std=pos_std,
        velocity=np.zeros((test.size, 1)),
        velocity_std=vel_std,
    )
    dmps = {
        "dmp": DMP.fit(t, y.mean(axis=0)),
        "dmp_goal_scaling": DMP.fit(t, y.mean(axis=0), goal_scaling=True),
    }

    gen = np.random.default_rng(seeds[2])
    means: dict[str, np.ndarray] = {k: np.empty((test.size, t.size)) for k in ("promp", *dmps)}
    stds: dict[str, np.ndarray] = {k: np.empty((test.size, t.size)) for k in means}
    final_err: dict[str, np.ndarray] = {k: np.empty(test.size) for k in means}
    final_speed: dict[str, np.ndarray] = {k: np.empty(test.size) for k in means}
    for j, g in enumerate(test):  # one controller per target
        ctl = FeedbackController.from_trajectory(cond.unbatched(j).trajectory(t), control_noise=su)
        runs = {"promp": simulate(ctl, n_rollouts, rng=gen).states}
        for k, dmp in dmps.items():
            runs[k] = simulate_dmp(
                dmp.with_goal([g]), t, n_rollouts, control_noise=su, rng=gen
            ).states
        for k, s in runs.items():
            means[k][j] = s[:, :, 0].mean(axis=0)
            stds[k][j] = s[:, :, 0].std(axis=0, ddof=1)
            final_err[k][j] = np.mean(np.abs(s[:, -1, 0] - g))
            final_speed[k][j] = np.mean(np.abs(s[:, -1, 1]))

    nearest = np.argmin(np.abs(test[:, None] - train[None, :]), axis=1)
    shape = {k: rmse(m, ref_mean, axis=1) for k, m in means.items()}
    shape["nearest_demo"] = rmse(train_mean[nearest], ref_mean, axis=1)
    via_err = {k: np.abs(m[:, i_via] - ref_mean[:, i_via]) for k, m in means.items()}
    via_err["nearest_demo"] = np.abs(train_mean[nearest, i_via] - ref_mean[:, i_via])
    ref_spread = np.sqrt(
        np.mean(
            np.stack(ref.positions)[:, :, 0].reshape(test.size, n_ref, -1).var(axis=1, ddof=1),
            axis=1,
        )
    )

    sweep = [
        _gain_sweep(
            g,
            n_per_target=n_per_target,
            n_ref=n_ref,
            n_basis=n_basis,
            dt=dt,
            pos_std=pos_std,
            vel_std=vel_std,
            seeds=np.random.SeedSequence([seed, 2, i]).spawn(2),
        )
        for i, g in enumerate(VIA_GAINS)
    ]
    labels = {
        "promp": "ProMP conditioned on the target",
        "dmp": "DMP, new goal",
        "dmp_goal_scaling": "DMP, new goal, (g - y0) scaling",
        "nearest_demo": "nearest training target's mean demo (no adaptation)",
    }
    metrics: dict[str, Any] = {
        "test_targets": test.tolist(),
        "in_range": inside.tolist(),
        "reference.within_target_std": ref_spread.tolist(),
        "reference.ptp": ref_ptp.tolist(),
    }
    docs: dict[str, str] = {
        "test_targets": "held-out targets (none is a training target)",
        "in_range": "whether each test target lies inside the training range",
        "reference.within_target_std": "RMS over t of the std of the reference demonstrations "
        "of each target (the demonstrator's own variability)",
        "reference.ptp": "peak-to-peak of the reference mean trajectory of each target",
    }
    metrics["via_gain_sweep"] = sweep
    docs["via_gain_sweep"] = (
        "per via-point gain (via height = 1.0 + gain * target): ProMP and DMP shape RMSE / "
        "reference peak-to-peak (mean over in-range targets, exact closed-loop means, fresh "
        f"demonstrations), and the two shape verdicts (ProMP < {SHAPE_TOL}; DMP >= {SHAPE_TOL} "
        "and > 2x the ProMP's)"
    )
    for k in shape:
        metrics[f"{k}.shape_rmse"] = shape[k].tolist()
        docs[f"{k}.shape_rmse"] = (
            f"{labels[k]}: RMSE over t between the mean execution and "
            "the reference demonstrations' mean, per test target"
        )
        rel = shape[k] / ref_ptp
        metrics[f"{k}.shape_rmse_rel_in_range"] = float(np.mean(rel[inside]))
        docs[f"{k}.shape_rmse_rel_in_range"] = (
            f"{labels[k]}: shape RMSE / reference peak-to-peak, mean over in-range targets"
        )
        metrics[f"{k}.via_error"] = via_err[k].tolist()
        docs[f"{k}.via_error"] = f"{labels[k]}: |mean q(0.5 s) - reference mean q(0.5 s)|"
    for k in final_err:
        metrics[f"{k}.target_error"] = final_err[k].tolist()
        docs[f"{k}.target_error"] = f"{labels[k]}: mean over rollouts of |q(T) - target|"
        metrics[f"{k}.target_error_in_range"] = float(np.mean(final_err[k][inside]))
        docs[f"{k}.target_error_in_range"] = f"{labels[k]}: target error, mean over in-range"
        metrics[f"{k}.final_speed"] = final_speed[k].tolist()
        docs[f"{k}.final_speed"] = f"{labels[k]}: mean over rollouts of |qd(T)|"

    rows = []
    for j, g in enumerate(test):
        rows.append(
            (
                fmt(float(g)) + ("" if inside[j] else " (outside)"),
                fmt(final_err["promp"][j]),
                fmt(final_err["dmp"][j]),
                fmt(shape["promp"][j]),
                fmt(shape["dmp"][j]),
                fmt(shape["dmp_goal_scaling"][j]),
                fmt(shape["nearest_demo"][j]),
                fmt(via_err["promp"][j]),
                fmt(via_err["dmp"][j]),
                fmt(ref_spread[j]),
            )
        )
    table = Table(
        "Held-out targets: target error |q(T) - g| and shape RMSE to the reference demonstrations",
        (
            "target",
            "ProMP target err",
            "DMP target err",
            "ProMP shape",
            "DMP shape",
            "DMP (g-y0) shape",
            "nearest demo shape",
            "ProMP via err",
            "DMP via err",
            "reference spread",
        ),
        tuple(rows),
    )
    parameters = {
        "train_targets": train.tolist(),
        "test_targets": test.tolist(),
        "n_per_target": n_per_target,
        "n_reference_per_target": n_ref,
        "n_basis": n_basis,
        "dt": dt,
        "control_noise_Sigma_u": float(su[0, 0]),
        "n_rollouts": n_rollouts,
        "condition": f"q(T) = target (std {pos_std}), qd(T) = 0 (std {vel_std})",
        "controller": "discrete design, demos' Σu",
        "dmp": "trained on the mean of all "
        "demonstrations (goal = mean target), n_basis=30; with_goal(target)",
        "generator": "target_demos: via-point at 0.5 s at height 1.0 + 0.5 * target",
        "via_gain_sweep_gains": list(VIA_GAINS),
        "shape_claims_judged_on": "every gain of via_gain_sweep (chosen before the run)",
    }
    claims = _claims(metrics, inside)
    fig = _figure(t, y, require(demos.targets, "targets")[:, 0], test, means, stds, ref_mean, shape)
    summary = (
        f"One ProMP learned from {y.shape[0]} demonstrations to targets {fmt(train.tolist())}; "
        f"tested on {fmt(test.tolist())} (the first and last outside the training range). "
        f"Every number is from {n_rollouts} closed-loop executions per target under the demos' "
        f"Σu = {fmt(float(su[0, 0]))}. The demonstrator's trajectories depend linearly on the "
        "target (the LQR is linear and the via-point moves linearly with the target), which "
        "is exactly the structure Gaussian conditioning captures; a target family with a "
        "non-linear dependence would be a harder test for the ProMP. **Shape distance**: for "
        f"each held-out target the same optimal controller also makes {n_ref} reference "
        "demonstrations (fresh noise, never learned from), i.e. what the demonstrator would "
        "have done; the shape distance is the RMSE over time between the mean of a method's "
        "executions and the mean of those references (also given relative to the reference's "
        "peak-to-peak, and for the via-point height at 0.5 s alone). As a scale, 'nearest demo' "
        "is the same distance for the mean demonstration of the nearest training target (no "
        "adaptation at all). The DMP is learned on the mean of all demonstrations (its goal "
        "is the mean training target 1.0)."
    )
    return ExperimentResult(NAME, metrics, {NAME: fig}, claims, docs, (table,), parameters, summary)


def _gain_sweep(
    gain: float,
    *,
    n_per_target: int,
    n_ref: int,
    n_basis: int,
    dt: float,
    pos_std: float,
    vel_std: float,
    seeds: Any,
) -> dict[str, float]:
    """Shape errors (/ reference peak-to-peak, mean over in-range targets) for one via gain.

    Exact closed-loop means (:func:`promp.closed_loop_moments`), no rollouts: the ProMP
    conditioned on each held-out target and executed by its controller, the DMP (learned on
    the mean demonstration) with the target as its goal, both under the demos' ``Sigma_u``.
    """
    train, test = np.array(TRAIN_TARGETS), np.array(TEST_TARGETS)
    inside = (test >= train.min()) & (test <= train.max())
    s0, s1 = seeds
    demos = target_demos(
        train,
        n_per_target=n_per_target,
        dt=dt,
        via_target_gain=gain,
        rng=np.random.default_rng(s0),
    )
    ref = target_demos(
        test, n_per_target=n_ref, dt=dt, via_target_gain=gain, rng=np.random.default_rng(s1)
    )
    t = require(demos.times, "times")[0]
    su = np.asarray(demos.control_noise)
    y = np.stack(demos.positions)
    ref_mean = np.stack(ref.positions)[:, :, 0].reshape(test.size, n_ref, -1).mean(axis=1)
    ref_ptp = np.ptp(ref_mean, axis=1)
    model = ProMP.fit(list(y), GaussianBasis(n_basis), dt=dt)
    cond = model.condition(
        float(t[-1]),
        position=test[:, None],
        position_std=pos_std,
        velocity=np.zeros((test.size, 1)),
        velocity_std=vel_std,
    )
    dmp = DMP.fit(t, y.mean(axis=0))
    pm = np.empty((test.size, t.size))
    dm = np.empty((test.size, t.size))
    for j, g in enumerate(test):
        ctl = FeedbackController.from_trajectory(cond.unbatched(j).trajectory(t), control_noise=su)
        pm[j] = closed_loop_moments(ctl).mean[:, 0]
        dm[j] = closed_loop_moments(dmp_controller(dmp.with_goal([g]), t, control_noise=su)).mean[
            :, 0
        ]
    p_rel = rmse(pm, ref_mean, axis=1) / ref_ptp
    d_rel = rmse(dm, ref_mean, axis=1) / ref_ptp
    p_shape, d_shape = float(np.mean(p_rel[inside])), float(np.mean(d_rel[inside]))
    return {
        "gain": gain,
        "promp_shape_rmse_rel": p_shape,
        "dmp_shape_rmse_rel": d_shape,
        "promp_keeps_shape": bool(p_shape < SHAPE_TOL),
        "dmp_loses_shape": bool(d_shape >= SHAPE_TOL and d_shape > 2 * p_shape),
    }


def _claims(m: dict[str, Any], inside: np.ndarray) -> list[Claim]:
    p_err, d_err = m["promp.target_error_in_range"], m["dmp.target_error_in_range"]
    p_shape, d_shape = m["promp.shape_rmse_rel_in_range"], m["dmp.shape_rmse_rel_in_range"]
    out = np.flatnonzero(~inside)
    extra = ""
    if out.size:
        extra = (
            f"; outside the training range: ProMP shape "
            f"{fmt([m['promp.shape_rmse'][i] for i in out])}, DMP "
            f"{fmt([m['dmp.shape_rmse'][i] for i in out])}"
        )
    sweep = m["via_gain_sweep"]
    gains = [r["gain"] for r in sweep]
    p_sweep = [r["promp_shape_rmse_rel"] for r in sweep]
    d_sweep = [r["dmp_shape_rmse_rel"] for r in sweep]
    p_keeps = all(r["promp_keeps_shape"] for r in sweep)
    d_lost = all(r["dmp_loses_shape"] for r in sweep)
    return [
        Claim(
            "Fig 4b: the ProMPs can reach the target states",
            f"mean |q(T) - target| = {fmt(p_err)} (in-range targets)",
            p_err < REACH_TOL,
            f"criterion: < {REACH_TOL}",
        ),
        Claim(
            "Fig 4b: ... while keeping the demonstrated shape of the trajectory",
            f"shape RMSE / peak-to-peak over the via gains {fmt(gains)}: {fmt(p_sweep)} "
            f"(main run, gain 0.5, rollouts: {fmt(p_shape)} in-range{extra})",
            p_keeps,
            f"criterion: < {SHAPE_TOL} at every via gain of the sweep (exact closed-loop means)",
            ""
            if p_keeps
            else "the conditioned ProMP's shape error exceeds the tolerance at "
            "gain(s) "
            + fmt([g for g, r in zip(gains, sweep, strict=True) if not r["promp_keeps_shape"]]),
        ),
        Claim(
            "Fig 4c: the DMPs can reach the target states",
            f"mean |q(T) - target| = {fmt(d_err)} (in-range)",
            d_err < REACH_TOL,
            f"criterion: < {REACH_TOL}",
            "" if d_err < REACH_TOL else "the DMP's goal attractor leaves a final error",
        ),
        Claim(
            "Fig 4c / Sec IV-A: with the DMPs the similarity with the demonstrations is lost",
            f"DMP shape RMSE / peak-to-peak over the via gains {fmt(gains)}: {fmt(d_sweep)}, "
            f"ProMP {fmt(p_sweep)} (main run, gain 0.5: DMP {fmt(d_shape)}, with (g - y0) "
            f"scaling {fmt(m['dmp_goal_scaling.shape_rmse_rel_in_range'])}, ProMP "
            f"{fmt(p_shape)})",
            d_lost,
            f"criterion: DMP shape error >= {SHAPE_TOL} and > 2x the ProMP's at every via gain "
            "of the sweep (how the demonstrated via-point moves with the target decides how "
            "far a fixed-amplitude DMP is from it; chosen before the run)",
            ""
            if d_lost
            else "where the via-point moves with the target about as much as the goal (gain "
            + fmt([g for g, r in zip(gains, sweep, strict=True) if not r["dmp_loses_shape"]])
            + f"), shifting the goal keeps the DMP's shape error under {SHAPE_TOL} (still "
            "larger than the ProMP's)",
        ),
    ]


def _figure(
    t: np.ndarray,
    y: np.ndarray,
    demo_targets: np.ndarray,
    test: np.ndarray,
    means: dict[str, np.ndarray],
    stds: dict[str, np.ndarray],
    ref_mean: np.ndarray,
    shape: dict[str, np.ndarray],
) -> Any:
    fig, axes = new_figure(2, 2, figsize=(11, 7))
    a, b, c, d = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    lo, hi = min(demo_targets.min(), test.min()), max(demo_targets.max(), test.max())

    def color(g: float) -> Any:
        from matplotlib import colormaps

        return colormaps["viridis"](0.9 * (g - lo) / (hi - lo))

    for yi, g in zip(y[:, :, 0], demo_targets, strict=True):
        a.plot(t, yi, color=color(g), lw=0.8)
    a.set_title("(a) demonstrations (optimal control), colour = target")
    for ax, key, title in (
        (b, "promp", "(b) ProMP conditioned on held-out targets"),
        (c, "dmp", "(c) DMP with the held-out target as goal"),
    ):
        for j, g in enumerate(test):
            m, s = means[key][j], stds[key][j]
            ax.fill_between(t, m - 2 * s, m + 2 * s, color=color(g), alpha=0.25, lw=0)
            ax.plot(t, m, color=color(g), lw=1.8)
            ax.plot(
                t,
                ref_mean[j],
                color="k",
                ls="--",
                lw=0.9,
                label="reference demonstrations" if j == 0 else None,
            )
            ax.plot(t[-1], g, "kx", ms=8, mew=2)
        ax.plot([], [], color="0.4", lw=1.8, label="mean of the executions ±2 std")
        ax.plot([], [], "kx", ms=8, mew=2, label="target")
        ax.set_title(title)
        ax.legend(fontsize=8, loc="lower right")
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    # viridis over [0, 0.9] of its range, as color() uses it
    sm = ScalarMappable(norm=Normalize(lo, lo + (hi - lo) / 0.9), cmap=colormaps["viridis"])
    for ax in (a, b, c):
        ax.set_xlabel("t [s]")
        ax.set_ylabel("q")
        fig.colorbar(sm, ax=ax, label="target q(T)", boundaries=np.linspace(lo, hi, 256))
    width = 0.07
    for i, (k, lab) in enumerate(
        (
            ("promp", "ProMP"),
            ("dmp", "DMP"),
            ("dmp_goal_scaling", "DMP (g-y0) scaling"),
            ("nearest_demo", "nearest demo"),
        )
    ):
        d.bar(test + (i - 1.5) * width, shape[k], width=width, label=lab)
    d.set_yscale("log")  # the ProMP's errors are one to two decades below the DMP's
    d.set_xticks(test)
    d.set_xlabel("held-out target")
    d.set_ylabel("shape RMSE to reference (log)")
    d.set_title("(d) shape distance to the demonstrator's trajectories")
    d.legend(fontsize=8)
    return fig
