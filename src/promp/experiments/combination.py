"""Combination (seed Fig. 3b, eq. 12) and blending (Fig. 3c, eq. 13-15) of two primitives.

Two via-point tasks (:func:`promp.datasets.two_via_point_tasks`): the first task's
demonstrations are tight at two via-points, the second task's at two others, each wide
elsewhere. One ProMP is learned per task.

Combination. ``promp.product([p1, p2])`` co-activates both primitives; we measure its error and
std at all four via-points. A via-point counts as reached when the product's mean is within
two standard deviations of the demonstrations that define it (the demonstrator's own 95%
band).

Blending. ``promp.blend`` switches from the first to the second primitive at ``t = 0.5`` s with
sigmoid activations ``alpha_2 = 1 / (1 + exp(-(t - 0.5) / width))``, ``alpha_1 = 1 - alpha_2``.
We measure the RMS distance of the blended mean to each primitive's mean before
(``t`` in [0, 0.4] s) and after (``t`` in [0.6, 1] s) the switch, relative to the distance
between the two primitives there. The windows (:data:`BLEND_WINDOWS`) are the same for every
width, so a wide sigmoid is judged on the same times as a narrow one. Eq. 14-15 weight each
primitive by its activation *times its precision*, so a tight primitive takes over early even
at a small activation: the verdict depends on the width, and a sweep over ``width``
(``blend_width_sweep``) gives the verdict per width.

Execution. Both results are executed with the discrete feedback controller whose control
noise is derived from the distribution itself (the combination and the blend are new
distributions; no demonstrator noise exists for them), and the exact closed-loop moments are
compared with the desired ones. Eq. 14-15 applied to the state ``[q, qd]`` step by step
(``blend(..., kinematics="per_step")``) are not kinematically consistent while the activations
change: the velocity mean is not the derivative of the position mean and ``Cov(q, qd)`` is not
half the derivative of ``Var(q)``. promp's default (``kinematics="consistent"``) keeps the
eq. 14-15 positions and replaces the velocity moments by those the positions imply. Both are
executed; neither carries a true one-step covariance (the controller's discrete design uses
a substitute), so neither is expected to be reproduced exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from promp.basis import GaussianBasis
from promp.control import FeedbackController, closed_loop_moments, simulate
from promp.datasets import two_via_point_tasks
from promp.plotting import band
from promp.primitive import ProMP, product
from promp.trajectory import TrajectoryDistribution, blend

from .common import (
    Claim,
    ExperimentResult,
    Table,
    fmt,
    new_figure,
    profile_error,
    require,
    rmse,
    sigmoid_activations,
)

NAME = "combination"

T_SWITCH = 0.5
WIDTH = 0.025  # s, the sigmoid's time constant (1% -> 99% in 0.22 s)
WIDTHS = (0.01, 0.025, 0.05, 0.1)
KINEMATICS = ("per_step", "consistent")
BLEND_WINDOWS = (
    (0.0, 0.4),
    (0.6, 1.0),
)  # s: "before" and "after" the switch, fixed for every width
FOLLOW_TOL = 0.1  # blended mean within 10% of the primitives' separation
REPRODUCE_TOL = 0.1  # closed-loop std-profile error and mean error (in desired std)


def _closed_loop(dist: TrajectoryDistribution, control_noise: Any = None) -> dict[str, Any]:
    """Exact closed-loop moments of the discrete controller vs the desired distribution."""
    ctl = FeedbackController.from_trajectory(dist, control_noise=control_noise)
    mom = closed_loop_moments(ctl)
    std = np.sqrt(np.maximum(mom.cov[:, 0, 0], 0.0))
    want_m, want_s = dist.position_mean[:, 0], dist.position_std[:, 0]
    return {
        "controller": ctl,
        "mean": mom.mean[:, 0],
        "std": std,
        "mean_error_max": float(np.max(np.abs(mom.mean[:, 0] - want_m))),
        "mean_error_rel": float(np.mean(np.abs(mom.mean[:, 0] - want_m)) / np.mean(want_s)),
        "std_error": profile_error(std, want_s),
    }


def _follow(t: np.ndarray, blended: np.ndarray, m1: np.ndarray, m2: np.ndarray) -> dict[str, float]:
    (b0, b1), (a0, a1) = BLEND_WINDOWS
    eps = 1e-9
    before = (t >= b0 - eps) & (t <= b1 + eps)
    after = (t >= a0 - eps) & (t <= a1 + eps)
    sep_b, sep_a = rmse(m1[before], m2[before]), rmse(m1[after], m2[after])
    return {
        "before_to_first": float(rmse(blended[before], m1[before]) / sep_b),
        "before_to_second": float(rmse(blended[before], m2[before]) / sep_b),
        "after_to_first": float(rmse(blended[after], m1[after]) / sep_a),
        "after_to_second": float(rmse(blended[after], m2[after]) / sep_a),
    }


def run(*, quick: bool = False, seed: int = 0) -> ExperimentResult:
    """Run the combination and blending experiment (seed Fig. 3b-c).

    Parameters
    ----------
    quick : fewer rollouts (shown in the figure and used for rollout errors).
    seed : seeds the demonstrations and the rollouts.

    Returns
    -------
    ExperimentResult
    """
    n_demos, n_basis, dt = 20, 20, 0.01
    n_rollouts = 50 if quick else 1000
    seeds = np.random.SeedSequence([seed, 4]).spawn(3)
    tasks = two_via_point_tasks(n_demos, dt=dt, rng=np.random.default_rng(seeds[0]))
    t = require(tasks.first.times, "times")[0]
    su = np.asarray(tasks.first.control_noise)
    basis = GaussianBasis(n_basis)
    p1 = ProMP.fit(list(np.stack(tasks.first.positions)), basis, dt=dt)
    p2 = ProMP.fit(list(np.stack(tasks.second.positions)), basis, dt=dt)
    both = product([p1, p2])
    d1, d2, dp = p1.trajectory(t), p2.trajectory(t), both.trajectory(t)

    via_t, via_q = tasks.via_times, tasks.via_positions[:, 0]
    idx = np.rint(via_t / dt).astype(int)
    first_via = np.isin(
        np.round(via_t, 9), np.round(require(tasks.first.via_times, "via_times"), 9)
    )
    demo_std = np.where(
        first_via,
        np.stack(tasks.first.positions)[:, idx, 0].std(axis=0, ddof=1),
        np.stack(tasks.second.positions)[:, idx, 0].std(axis=0, ddof=1),
    )
    err = np.abs(dp.position_mean[idx, 0] - via_q)
    reached = err <= 2 * demo_std

    cl_prod = _closed_loop(dp)
    cl_prod_plant = _closed_loop(dp, su)
    sim = simulate(cl_prod["controller"], n_rollouts, rng=np.random.default_rng(seeds[1]))
    q_prod = sim.states[:, :, 0]
    roll_err = np.sqrt(np.mean((q_prod[:, idx] - via_q) ** 2, axis=0))

    act = sigmoid_activations(t, T_SWITCH, WIDTH)
    blends = {k: blend([p1, p2], t, act, kinematics=k) for k in KINEMATICS}
    bl = blends["consistent"]
    fol = _follow(t, bl.position_mean[:, 0], d1.position_mean[:, 0], d2.position_mean[:, 0])
    per = blends["per_step"]
    # eq. 14-15 on the full state: velocity mean vs the derivative of the position mean
    inconsistency = np.abs(per.velocity_mean[:, 0] - per.mean_dot[:, 0])  # type: ignore[index]
    cov_inconsistency = np.abs(per.cov[:, 0, 1] - 0.5 * per.cov_dot[:, 0, 0])  # type: ignore[index]
    cl_blend = {k: _closed_loop(b) for k, b in blends.items()}
    bsim = simulate(
        cl_blend["consistent"]["controller"], n_rollouts, rng=np.random.default_rng(seeds[2])
    )
    q_blend = bsim.states[:, :, 0]
    switch = np.abs(t - T_SWITCH) <= 4 * WIDTH

    sweep = []
    for w in WIDTHS:
        a_w = sigmoid_activations(t, T_SWITCH, w)
        b_w = {k: blend([p1, p2], t, a_w, kinematics=k) for k in KINEMATICS}
        f_w = _follow(
            t,
            b_w["consistent"].position_mean[:, 0],
            d1.position_mean[:, 0],
            d2.position_mean[:, 0],
        )
        sweep.append((w, f_w, {k: _closed_loop(b) for k, b in b_w.items()}))

    metrics: dict[str, Any] = {}
    docs: dict[str, str] = {}

    def put(key: str, value: Any, doc: str) -> None:
        metrics[key] = value
        docs[key] = doc

    put("via_times", via_t.tolist(), "the four via-point times (first task: 0.2, 0.8 s)")
    put("via_positions", via_q.tolist(), "the four via-point positions")
    put("product.via_error", err.tolist(), "|product mean - via-point| at each via-point")
    put("product.via_std", dp.position_std[idx, 0].tolist(), "product std at each via-point")
    put(
        "product.demo_std_at_via",
        demo_std.tolist(),
        "std of the defining task's demonstrations at each via-point (the criterion's scale)",
    )
    put(
        "product.via_reached",
        [bool(r) for r in reached],
        "error <= 2 x the defining demonstrations' std, per via-point",
    )
    put(
        "product.rollout_via_rms_error",
        roll_err.tolist(),
        f"RMS over {n_rollouts} closed-loop rollouts of q - via at each via-point",
    )
    put(
        "first.via_error",
        np.abs(d1.position_mean[idx, 0] - via_q).tolist(),
        "|first primitive's mean - via-point| at each via-point (alone it misses two)",
    )
    put(
        "second.via_error",
        np.abs(d2.position_mean[idx, 0] - via_q).tolist(),
        "|second primitive's mean - via-point| at each via-point",
    )
    for key, cl, doc in (
        ("product.closed_loop", cl_prod, "derived Σu"),
        (
            "product.closed_loop_plant_noise",
            cl_prod_plant,
            f"the tasks' Σu = {fmt(float(su[0, 0]))}",
        ),
        *((f"blend_{k}.closed_loop", cl_blend[k], "derived Σu") for k in KINEMATICS),
    ):
        what = key.split(".")[0]
        put(
            f"{key}.mean_error_max",
            cl["mean_error_max"],
            f"{what}, discrete controller with {doc}: max over t of |closed-loop mean - "
            "desired mean| (exact moments)",
        )
        put(
            f"{key}.mean_error_rel",
            cl["mean_error_rel"],
            f"{what}, {doc}: mean |closed-loop mean - desired| / mean desired std",
        )
        put(
            f"{key}.std_error",
            cl["std_error"],
            f"{what}, {doc}: std-profile error of the closed loop vs the desired std",
        )
    for k in KINEMATICS:
        err_k = np.abs(cl_blend[k]["mean"] - blends[k].position_mean[:, 0])
        put(
            f"blend_{k}.closed_loop.mean_error_max_in_switch",
            float(err_k[switch].max()),
            f"blend ({k}): max |closed-loop mean - blended mean| within 4 widths of the switch",
        )
        put(
            f"blend_{k}.closed_loop.mean_error_max_outside",
            float(err_k[~switch].max()),
            f"blend ({k}): max |closed-loop mean - blended mean| elsewhere",
        )
    put("blend.width", WIDTH, "sigmoid time constant of the activations (s)")
    for k, v in fol.items():
        put(
            f"blend.{k}",
            v,
            f"RMS distance of the blended mean to the {k.split('_')[-1]} "
            f"primitive's mean {k.split('_')[0]} the switch, / the primitives' separation",
        )
    put(
        "blend_per_step.mean_inconsistency_max",
        float(inconsistency.max()),
        "eq. 14-15 on [q, qd]: max over t of |velocity mean - d/dt position mean| (analytic)",
    )
    put(
        "blend_per_step.cov_inconsistency_max",
        float(cov_inconsistency.max()),
        "eq. 14-15 on [q, qd]: max over t of |Cov(q, qd) - (d/dt Var(q)) / 2| (analytic)",
    )
    put(
        "blend.velocity_max",
        float(np.max(np.abs(bl.velocity_mean[:, 0]))),
        "max |blended velocity mean| (scale for the inconsistency)",
    )
    width_sweep = []
    for w, f_w, _ in sweep:
        width_sweep.append(
            {
                "width": w,
                "before_to_first": f_w["before_to_first"],
                "after_to_second": f_w["after_to_second"],
                "held": bool(
                    f_w["before_to_first"] <= FOLLOW_TOL and f_w["after_to_second"] <= FOLLOW_TOL
                ),
            }
        )
    put(
        "blend_width_sweep",
        width_sweep,
        "per sigmoid width (s): distances of the blended mean to the first primitive in "
        f"{list(BLEND_WINDOWS[0])} s and to the second in {list(BLEND_WINDOWS[1])} s (/ the "
        f"primitives' separation), and whether both are <= {FOLLOW_TOL} (the claim's verdict)",
    )
    for w, f_w, c_w in sweep:
        put(
            f"blend_sweep.w{w:g}.before_to_first",
            f_w["before_to_first"],
            f"width {w:g} s: blend.before_to_first",
        )
        put(
            f"blend_sweep.w{w:g}.after_to_second",
            f_w["after_to_second"],
            f"width {w:g} s: blend.after_to_second",
        )
        for k in KINEMATICS:
            put(
                f"blend_sweep.w{w:g}.{k}.closed_loop_std_error",
                c_w[k]["std_error"],
                f"width {w:g} s: blend_{k}.closed_loop.std_error",
            )
            put(
                f"blend_sweep.w{w:g}.{k}.closed_loop_mean_error_max",
                c_w[k]["mean_error_max"],
                f"width {w:g} s: blend_{k}.closed_loop.mean_error_max",
            )

    vt = Table(
        "Combination: the product at the four via-points",
        (
            "t [s]",
            "via-point",
            "task",
            "product error",
            "product std",
            "demo std (task)",
            "reached",
            "rollout RMS error",
            "first alone",
            "second alone",
        ),
        tuple(
            (
                fmt(float(via_t[i])),
                fmt(float(via_q[i])),
                "first" if first_via[i] else "second",
                fmt(err[i]),
                fmt(metrics["product.via_std"][i]),
                fmt(demo_std[i]),
                fmt(bool(reached[i])),
                fmt(roll_err[i]),
                fmt(metrics["first.via_error"][i]),
                fmt(metrics["second.via_error"][i]),
            )
            for i in range(via_t.size)
        ),
    )
    ct = Table(
        "Closed-loop reproduction (exact moments, discrete design)",
        (
            "distribution",
            "control noise",
            "max mean error",
            "mean error [desired std]",
            "std-profile error",
        ),
        (
            (
                "product",
                "derived",
                fmt(cl_prod["mean_error_max"]),
                fmt(cl_prod["mean_error_rel"]),
                fmt(cl_prod["std_error"]),
            ),
            (
                "product",
                f"tasks' Σu = {fmt(float(su[0, 0]))}",
                fmt(cl_prod_plant["mean_error_max"]),
                fmt(cl_prod_plant["mean_error_rel"]),
                fmt(cl_prod_plant["std_error"]),
            ),
            *(
                (
                    f"blend, kinematics={k} (width {WIDTH:g} s)",
                    "derived",
                    fmt(cl_blend[k]["mean_error_max"]),
                    fmt(cl_blend[k]["mean_error_rel"]),
                    fmt(cl_blend[k]["std_error"]),
                )
                for k in KINEMATICS
            ),
        ),
    )
    st = Table(
        "Blending: sweep over the activation width (distances relative to the primitives' "
        f"separation in the fixed windows {list(BLEND_WINDOWS[0])} s and "
        f"{list(BLEND_WINDOWS[1])} s; closed loop: max mean error / std-profile error)",
        (
            "width [s]",
            "verdict",
            "before: to first",
            "before: to second",
            "after: to first",
            "after: to second",
            "closed loop, per_step",
            "closed loop, consistent",
        ),
        tuple(
            (
                fmt(w),
                "held"
                if f["before_to_first"] <= FOLLOW_TOL and f["after_to_second"] <= FOLLOW_TOL
                else "not held",
                fmt(f["before_to_first"]),
                fmt(f["before_to_second"]),
                fmt(f["after_to_first"]),
                fmt(f["after_to_second"]),
                *(f"{fmt(c[k]['mean_error_max'])} / {fmt(c[k]['std_error'])}" for k in KINEMATICS),
            )
            for w, f, c in sweep
        ),
    )
    parameters = {
        "n_demos_per_task": n_demos,
        "n_basis": n_basis,
        "dt": dt,
        "first_via_points": [[0.2, 0.6], [0.8, -0.4]],
        "second_via_points": [[0.4, 0.5], [0.6, 0.1]],
        "tasks_control_noise": float(su[0, 0]),
        "start_std": 0.1,
        "activation": f"sigmoid at t = {T_SWITCH} s, width {WIDTH} s",
        "blend_windows": [list(w) for w in BLEND_WINDOWS],
        "blend_width_sweep_widths": list(WIDTHS),
        "n_rollouts": n_rollouts,
        "controller": "discrete design, control noise derived from each distribution",
    }
    claims = _claims(metrics, reached, err, demo_std)
    fig = _figure(
        t, d1, d2, dp, blends, q_prod, q_blend, cl_prod, cl_blend, act, inconsistency, via_t, via_q
    )
    summary = (
        f"Two tasks of {n_demos} demonstrations each (control noise {fmt(float(su[0, 0]))}, "
        "start std 0.1); one ProMP per task, their product, and a blend switching at "
        f"{T_SWITCH} s (sigmoid width {WIDTH} s). The closed-loop numbers are exact moments of "
        "the discrete controller with its derived noise. With the tasks' own control noise "
        "instead, the discrete design cannot narrow the loop to the product's small std (see "
        "the second row of the closed-loop table). The blend is shown and executed with "
        "promp's default kinematics='consistent'; the per-step eq. 14-15 blend is executed too."
    )
    return ExperimentResult(
        NAME, metrics, {NAME: fig}, claims, docs, (vt, ct, st), parameters, summary
    )


def _claims(
    m: dict[str, Any], reached: np.ndarray, err: np.ndarray, demo_std: np.ndarray
) -> list[Claim]:
    missed = [
        f"t={fmt(m['via_times'][i])}: error {fmt(err[i])} > 2 x {fmt(demo_std[i])}"
        for i in np.flatnonzero(~reached)
    ]
    follows = m["blend.before_to_first"] <= FOLLOW_TOL and m["blend.after_to_second"] <= FOLLOW_TOL
    per_width = "; ".join(
        f"w = {fmt(r['width'])} s: {fmt(r['before_to_first'])} / {fmt(r['after_to_second'])} "
        f"({'held' if r['held'] else 'not held'})"
        for r in m["blend_width_sweep"]
    )
    blend_note = (
        f"criterion: both distances <= {FOLLOW_TOL} of the primitives' separation, in the fixed "
        f"windows {list(BLEND_WINDOWS[0])} s and {list(BLEND_WINDOWS[1])} s, at the default width "
        f"{WIDTH} s (chosen before the run). Per width (before / after): {per_width}. The "
        "verdict depends on the width because eq. 14-15 weight each primitive by activation x "
        "precision: the inactive primitive is much tighter near its own via-points (0.4 s for "
        "the second, 0.8 s for the first), so it dominates there once its activation is a few "
        "percent, which a wider sigmoid reaches farther from the switch"
    )
    blend_reason = ""
    if not follows:
        late = "before" if m["blend.before_to_first"] > FOLLOW_TOL else "after"
        blend_reason = (
            f"{late} the switch the inactive but tighter primitive takes over (activation x "
            "precision); held at w = "
            + (", ".join(fmt(r["width"]) for r in m["blend_width_sweep"] if r["held"]) or "none")
            + " s"
        )
    cp = m["product.closed_loop.std_error"]
    claims = [
        Claim(
            "Fig 3b: in the combination both primitives are active, and all four via-points "
            "are reached",
            f"product errors {fmt(err.tolist())} vs 2 x demo std {fmt((2 * demo_std).tolist())}"
            f"; rollout RMS errors {fmt(m['product.rollout_via_rms_error'])}",
            bool(np.all(reached)),
            "criterion: error <= 2 x the defining demonstrations' std at every via-point"
            + ("" if np.all(reached) else ". Missed: " + "; ".join(missed)),
        ),
        Claim(
            "Fig 3c: in the beginning the first primitive is active; after the switch at "
            "t = 0.5 s the second one is followed and the first is ignored",
            f"before: distance to first {fmt(m['blend.before_to_first'])}, to second "
            f"{fmt(m['blend.before_to_second'])}; after: to first "
            f"{fmt(m['blend.after_to_first'])}, to second {fmt(m['blend.after_to_second'])}",
            follows,
            blend_note,
            blend_reason,
        ),
        Claim(
            "Sec II-F / III: the feedback controller reproduces the combined distribution",
            f"closed-loop std-profile error {fmt(cp)}, max mean error "
            f"{fmt(m['product.closed_loop.mean_error_max'])}",
            cp <= REPRODUCE_TOL and m["product.closed_loop.mean_error_rel"] <= REPRODUCE_TOL,
            f"criterion: std-profile error and mean error (in desired std) <= {REPRODUCE_TOL}; "
            "discrete design with derived noise",
            ""
            if cp <= REPRODUCE_TOL and m["product.closed_loop.mean_error_rel"] <= REPRODUCE_TOL
            else f"closed-loop std-profile error {fmt(cp)} > {REPRODUCE_TOL}",
        ),
    ]
    notes = {
        "per_step": "eq. 14-15 applied to [q, qd] as printed: the velocity moments are not "
        f"those the positions imply (|v - dq/dt| up to "
        f"{fmt(m['blend_per_step.mean_inconsistency_max'])}, |Cov(q, qd) - dVar(q)/dt / 2| up "
        f"to {fmt(m['blend_per_step.cov_inconsistency_max'])}), and the one-step covariance "
        "is a substitute, so exact reproduction is not expected",
        "consistent": "promp's default: eq. 14-15 positions with the velocity mean and the "
        "position/velocity covariance implied by them; the one-step covariance is still a "
        "substitute",
    }
    for k in KINEMATICS:
        cb = m[f"blend_{k}.closed_loop.std_error"]
        claims.append(
            Claim(
                f"Sec II-F / III: the feedback controller reproduces the blended distribution "
                f"[kinematics={k}]",
                f"closed-loop std-profile error {fmt(cb)}, max mean error "
                f"{fmt(m[f'blend_{k}.closed_loop.mean_error_max'])} (within the switch "
                f"{fmt(m[f'blend_{k}.closed_loop.mean_error_max_in_switch'])}, elsewhere "
                f"{fmt(m[f'blend_{k}.closed_loop.mean_error_max_outside'])})",
                cb <= REPRODUCE_TOL and m[f"blend_{k}.closed_loop.mean_error_rel"] <= REPRODUCE_TOL,
                f"criterion as above. {notes[k]}",
                ""
                if cb <= REPRODUCE_TOL
                and m[f"blend_{k}.closed_loop.mean_error_rel"] <= REPRODUCE_TOL
                else (
                    "the per-step blend's velocity moments are not those its positions imply, "
                    "so no controller can follow both"
                    if k == "per_step"
                    else "the blend has no true one-step covariance; the controller's substitute "
                    "misses it where the activations change"
                ),
            )
        )
    return claims


def _figure(
    t: np.ndarray,
    d1: Any,
    d2: Any,
    dp: Any,
    blends: dict[str, Any],
    q_prod: np.ndarray,
    q_blend: np.ndarray,
    cl_prod: dict[str, Any],
    cl_blend: dict[str, Any],
    act: np.ndarray,
    inconsistency: np.ndarray,
    via_t: np.ndarray,
    via_q: np.ndarray,
) -> Any:
    fig, axes = new_figure(2, 2, figsize=(11, 7))
    a, b, c, d = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    bl = blends["consistent"]
    for ax in (a, b):
        band(ax, t, d1.position_mean[:, 0], d1.position_std[:, 0], "C3", "first")
        band(ax, t, d2.position_mean[:, 0], d2.position_std[:, 0], "C0", "second")
    band(a, t, dp.position_mean[:, 0], dp.position_std[:, 0], "C2", "product")
    for r in q_prod[:10]:
        a.plot(t, r, color="C2", lw=0.4, alpha=0.7)
    a.plot(via_t, via_q, "kx", ms=9, mew=2)
    a.set_title("(a) combination (Fig 3b): product of the two primitives (+ rollouts)")
    band(b, t, bl.position_mean[:, 0], bl.position_std[:, 0], "C2", "blend")
    for r in q_blend[:10]:
        b.plot(t, r, color="C2", lw=0.4, alpha=0.7)
    b.axvline(T_SWITCH, color="k", lw=0.8, ls=":")
    b.set_title(f"(b) blending (Fig 3c): switch at {T_SWITCH} s (+ rollouts)")
    for ax in (a, b):
        ax.set_xlabel("t [s]")
        ax.set_ylabel("q")
        ax.legend(fontsize=8, loc="lower left")
    c.plot(t, act[:, 0], color="C3", label="activation first")
    c.plot(t, act[:, 1], color="C0", label="activation second")
    c2 = c.twinx()
    c2.plot(t, inconsistency, color="k", lw=1, label="|v - dq/dt|, eq. 14-15 per step")
    c2.set_ylabel("|v - dq/dt|")
    c.set_xlabel("t [s]")
    c.set_ylabel("activation")
    c.set_title("(c) activations; kinematic inconsistency of the per-step blend")
    c.legend(fontsize=8, loc="center left")
    c2.legend(fontsize=8, loc="center right")
    d.plot(t, dp.position_std[:, 0], color="C2", lw=2, label="product: desired")
    d.plot(t, cl_prod["std"], color="k", ls="--", lw=1, label="product: closed loop")
    d.plot(t, bl.position_std[:, 0], color="C1", lw=2, label="blend: desired")
    d.plot(
        t,
        cl_blend["consistent"]["std"],
        color="C4",
        ls="--",
        lw=1,
        label="blend (consistent): closed loop",
    )
    d.plot(
        t,
        cl_blend["per_step"]["std"],
        color="C5",
        ls=":",
        lw=1.2,
        label="blend (per step): closed loop",
    )
    d.set_yscale("log")
    d.set_xlabel("t [s]")
    d.set_ylabel("std of q")
    d.set_title("(d) closed-loop std (exact) vs desired")
    d.legend(fontsize=8)
    return fig
