#!/usr/bin/env python
"""Evaluation of issue 12 (partial observations and contexts): numbers and figures for
``docs/partial_observations.md``.

Run from the repository root (a few minutes on one core)::

    PYTHONPATH=src python benchmarks/eval_partial.py                 # writes the docs page
    PYTHONPATH=src python benchmarks/eval_partial.py --quick --out /tmp/x.md --figures /tmp

Four experiments, each with a fixed seed:

1. Synthetic Interaction ProMP: 2 "human" and 2 "robot" DoFs driven by shared latent
   amplitudes, durations varying +-30 %; the human DoFs of a held-out movement are observed
   up to a fraction of its duration; we report the duration error of ``estimate_phase`` and
   the RMSE of the predicted robot trajectory (over the whole movement, phase-aligned) against
   the fraction observed, beside the oracle that knows the duration and the unconditioned
   prior.
2. LASA recognition: 30 shapes, leave-one-demo-out (the held-out demo's shape is refitted on
   its other 6 demos), accuracy of ``promp.recognize`` against the fraction observed, beside a
   dynamic-time-warping nearest neighbour (``dtaidistance.dtw_ndim``) over the same-fraction
   prefixes of all training demos (the baseline is told the fraction; the ProMPs are not).
3. Contextual ProMPs against movement_primitives + gmr (per-demo least-squares weights, a joint
   GMM over context and weights, GMR) on reaching movements whose via-height depends
   nonlinearly on the goal: RMSE of the predicted mean for held-out contexts.
4. LASA Multi_Models_1-4, leave-one-demo-out: held-out log-likelihood, and DTW / discrete
   Frechet / area (``similaritymeasures``) of the reproduction after observing the first 10 %
   of the held-out demo, for ProMP mixtures, the single ProMP and movement_primitives' ProMP.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

import promp  # noqa: E402

FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


# --------------------------------------------------------------------------- 1. interaction
def interaction_data(rng: np.random.Generator, n: int, n_steps: int = 100):
    """Human DoFs (0, 1) and robot DoFs (2, 3) sharing latent amplitudes; durations +-30 %."""
    out = []
    for _ in range(n):
        dur = rng.uniform(0.7, 1.3)
        t = np.linspace(0.0, dur, n_steps)
        z = t / dur
        a, b = rng.normal(1.0, 0.2, 2)
        y = np.c_[
            a * np.sin(np.pi * z),
            b * (1 - np.cos(np.pi * z)) / 2,
            0.6 * a * z**2 + 0.4 * b * np.sin(np.pi * z),
            b * np.sin(2 * np.pi * z) * 0.5 + a * z,
        ]
        out.append((t, y + rng.normal(0, 0.01, y.shape)))
    return out


def run_interaction(quick: bool) -> dict:
    rng = np.random.default_rng(0)
    train = interaction_data(rng, 12 if quick else 40)
    test = interaction_data(rng, 3 if quick else 30)
    model = promp.ProMP.fit(
        [y for _, y in train],
        promp.GaussianBasis(12),
        times=[t for t, _ in train],
        dof_names=("h1", "h2", "r1", "r2"),
    )
    fr = FRACTIONS[::3] if quick else FRACTIONS
    zs = np.linspace(0, 1, 50)
    res = {k: np.zeros((len(test), len(fr))) for k in ("est", "oracle", "prior", "derr")}
    prior_pred = model.mean_positions(zs * model.duration)[:, 2:]
    for i, (t, y) in enumerate(test):
        dur = t[-1]
        truth = np.stack([np.interp(zs * dur, t, y[:, j]) for j in (2, 3)], axis=1)
        for k, f in enumerate(fr):
            m = t <= f * dur + 1e-12
            obs_t, obs = t[m], y[m][:, :2]
            est = model.estimate_phase(obs, obs_t, dofs=["h1", "h2"])
            q = model.condition_on_observation(obs, obs_t, dofs=["h1", "h2"], duration=est.duration)
            o = model.condition_on_observation(obs, obs_t, dofs=["h1", "h2"], duration=dur)
            res["derr"][i, k] = abs(est.duration - dur) / dur
            res["est"][i, k] = _rmse(q.mean_positions(zs * q.duration)[:, 2:], truth)
            res["oracle"][i, k] = _rmse(o.mean_positions(zs * o.duration)[:, 2:], truth)
            res["prior"][i, k] = _rmse(prior_pred, truth)
    return {
        "fractions": fr,
        **{k: np.median(v, axis=0) for k, v in res.items()},
        "n_train": len(train),
        "n_test": len(test),
    }


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


# --------------------------------------------------------------------------- 2. recognition
def _lasa(step: int, quick: bool):
    from promp.datasets import lasa_names, load_lasa

    shapes = {}
    names = list(lasa_names())
    for name in names[:4] + ["Multi_Models_1"] if quick else names:
        s = load_lasa(name)
        shapes[name] = ([y[::step] for y in s.positions], [t[::step] for t in s.times])
    return shapes


def run_recognition(quick: bool, shapes: dict) -> dict:
    from dtaidistance import dtw_ndim

    names = [n for n in shapes if not n.startswith("Multi")][:4] if quick else list(shapes)
    basis = promp.GaussianBasis(20)
    full = {n: promp.ProMP.fit(shapes[n][0], basis, times=shapes[n][1]) for n in names}
    fr = (0.1, 0.3, 1.0) if quick else (0.1, 0.2, 0.3, 0.5, 1.0)
    hit_p = np.zeros((0, len(fr)))
    hit_d = np.zeros((0, len(fr)))
    folds = [(n, i) for n in names for i in range(len(shapes[n][0]))]
    if quick:
        folds = folds[::14]
    for n, i in folds:
        ys, ts = shapes[n]
        models = dict(full)
        models[n] = promp.ProMP.fit(
            [y for j, y in enumerate(ys) if j != i],
            basis,
            times=[t for j, t in enumerate(ts) if j != i],
        )
        order = list(models)
        row_p, row_d = [], []
        for f in fr:
            m = max(2, int(round(f * len(ts[i]))))
            pick = np.unique(np.linspace(0, m - 1, min(m, 15)).astype(int))  # <= 15 samples
            obs, obs_t = ys[i][pick], ts[i][pick]
            post = promp.recognize([models[k] for k in order], obs, obs_t, n_candidates=20)
            row_p.append(order[int(np.argmax(post))] == n)
            best, label = np.inf, None
            for k in names:
                for j, (yk, tk) in enumerate(zip(*shapes[k], strict=True)):
                    if k == n and j == i:
                        continue
                    mk = max(2, int(round(f * len(tk))))
                    dist = dtw_ndim.distance(
                        np.ascontiguousarray(ys[i][:m]), np.ascontiguousarray(yk[:mk]), use_c=True
                    )
                    if dist < best:
                        best, label = dist, k
            row_d.append(label == n)
        hit_p = np.vstack([hit_p, row_p])
        hit_d = np.vstack([hit_d, row_d])
    return {
        "fractions": fr,
        "promp": hit_p.mean(0),
        "dtw": hit_d.mean(0),
        "n_folds": len(folds),
        "n_shapes": len(names),
    }


# --------------------------------------------------------------------------- 3. contextual
def contextual_data(rng: np.random.Generator, n: int):
    g = rng.uniform(-1, 1, (n, 2))
    t = np.linspace(0, 1, 60)
    demos = [
        np.c_[a * (1 - np.cos(np.pi * t)) / 2, b * t + np.sin(3 * a) * np.sin(np.pi * t)]
        + rng.normal(0, 0.005, (60, 2))
        for a, b in g
    ]
    return demos, g, t


def run_contextual(quick: bool) -> dict:
    from gmr import GMM
    from movement_primitives.promp import ProMP as MPProMP

    rng = np.random.default_rng(3)
    demos, ctx, t = contextual_data(rng, 20 if quick else 60)
    test, tctx, _ = contextual_data(rng, 5 if quick else 40)
    rows = []
    for n in (1, 3, 6) if not quick else (1, 3):
        start = time.perf_counter()
        cp = promp.ContextualProMP.fit(
            demos, ctx, promp.GaussianBasis(10), dt=t[1], n_components=n, rng=0, n_init=3
        )
        fit_s = time.perf_counter() - start
        err = [_rmse(cp.given(c).mean_positions(t), y) for y, c in zip(test, tctx, strict=True)]
        rows.append(("promp.ContextualProMP", n, float(np.mean(err)), fit_s))
        start = time.perf_counter()
        mp = MPProMP(n_dims=2, n_weights_per_dim=10)
        w = np.array([mp.weights(t, y) for y in demos])
        gmm = GMM(n_components=n, random_state=0).from_samples(np.hstack([ctx, w]))
        fit_s = time.perf_counter() - start
        err = []
        for y, c in zip(test, tctx, strict=True):
            wc = gmm.condition(np.arange(2), c).to_mvn().mean
            err.append(_rmse(mp.trajectory_from_weights(t, wc), y))
        rows.append(("movement_primitives + gmr", n, float(np.mean(err)), fit_s))
    return {"rows": rows, "n_train": len(demos), "n_test": len(test)}


# --------------------------------------------------------------------------- 4. multi-models
def run_multimodels(quick: bool, shapes: dict) -> dict:
    import similaritymeasures as sm
    from movement_primitives.promp import ProMP as MPProMP

    names = [f"Multi_Models_{i}" for i in (1, 2, 3, 4)][: 1 if quick else 4]
    basis = promp.GaussianBasis(20)
    configs = ["ProMP (1)", "mixture (2)", "mixture (3)", "movement_primitives"]
    out = {c: {"ll": [], "dtw": [], "frechet": [], "area": []} for c in configs}
    for name in names:
        ys, ts = shapes[name]
        for i in range(len(ys)) if not quick else range(1):
            tr_y = [y for j, y in enumerate(ys) if j != i]
            tr_t = [t for j, t in enumerate(ts) if j != i]
            y, t = ys[i], ts[i]
            n_obs = max(2, len(t) // 10)
            models = {
                "ProMP (1)": promp.ProMP.fit(tr_y, basis, times=tr_t),
                "mixture (2)": promp.ProMPMixture.fit(tr_y, basis, 2, times=tr_t, rng=0, n_init=3),
                "mixture (3)": promp.ProMPMixture.fit(tr_y, basis, 3, times=tr_t, rng=0, n_init=3),
            }
            for c, m in models.items():
                out[c]["ll"].append(m.demo_log_likelihood(y, t) / y.size)
                dur = m.duration
                tn = (t - t[0]) / (t[-1] - t[0]) * dur
                q = m.condition_on_observation(y[:n_obs], tn[:n_obs], duration=dur)
                if isinstance(q, promp.ProMPMixture):
                    q = q.components[int(np.argmax(q.weights))]
                _shape_metrics(out[c], q.mean_positions(tn), y, sm)
            # movement_primitives: EM (imitate) on phase-normalised times, its own noise variance
            mp = MPProMP(n_dims=2, n_weights_per_dim=20)
            zs = [(tt - tt[0]) / (tt[-1] - tt[0]) for tt in tr_t]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mp.imitate(zs, tr_y, n_iter=100)
            z = (t - t[0]) / (t[-1] - t[0])
            phi = mp._rbfs_nd_sequence(z)  # (2K, 2n), DoF-major columns
            mean = phi.T @ mp.weight_mean
            cov = phi.T @ mp.weight_cov @ phi + mp.variance * np.eye(phi.shape[1])
            from scipy.stats import multivariate_normal

            ll = multivariate_normal(mean, cov, allow_singular=True).logpdf(y.T.ravel())
            out["movement_primitives"]["ll"].append(ll / y.size)
            cond = mp
            for k in range(0, n_obs, max(1, n_obs // 5)):  # sequential = joint for Gaussians
                cond = cond.condition_position(y[k], y_cov=mp.variance * np.eye(2), t=z[k])
            _shape_metrics(out["movement_primitives"], cond.mean_trajectory(z), y, sm)
    summary = {}
    for c, d in out.items():
        ll = np.asarray(d["ll"])
        summary[c] = {k: float(np.mean(v)) for k, v in d.items() if k != "ll"}
        summary[c]["ll"] = float(np.mean(ll[np.isfinite(ll)])) if np.any(np.isfinite(ll)) else None
        summary[c]["ll_inf"] = int(np.sum(~np.isfinite(ll)))
    return {"names": names, "summary": summary, "n_folds": len(out["ProMP (1)"]["ll"])}


def _shape_metrics(acc: dict, pred: np.ndarray, y: np.ndarray, sm) -> None:
    acc["dtw"].append(float(sm.dtw(pred, y)[0]))
    acc["frechet"].append(float(sm.frechet_dist(pred, y)))
    acc["area"].append(float(sm.area_between_two_curves(pred, y)))


# --------------------------------------------------------------------------- report
def figures(res: dict, folder: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(folder, exist_ok=True)
    paths = []
    it = res["interaction"]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    f = 100 * np.asarray(it["fractions"])
    ax[0].plot(f, it["est"], "o-", label="estimated duration")
    ax[0].plot(f, it["oracle"], "s--", label="oracle duration")
    ax[0].plot(f, it["prior"], ":", label="prior (unconditioned)")
    ax[0].set(
        xlabel="fraction observed (%)", ylabel="robot RMSE (median)", title="Interaction ProMP"
    )
    ax[0].legend()
    ax[1].plot(f, 100 * it["derr"], "o-")
    ax[1].set(
        xlabel="fraction observed (%)",
        ylabel="|duration error| (%, median)",
        title="Phase estimation",
    )
    fig.tight_layout()
    paths.append(os.path.join(folder, "partial_interaction.png"))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    rc = res["recognition"]
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    f = 100 * np.asarray(rc["fractions"])
    ax.plot(f, 100 * rc["promp"], "o-", label="promp.recognize")
    ax.plot(f, 100 * rc["dtw"], "s--", label="DTW 1-NN (told the fraction)")
    ax.set(
        xlabel="fraction observed (%)",
        ylabel="accuracy (%)",
        title=f"LASA recognition ({rc['n_shapes']} shapes)",
        ylim=(0, 102),
    )
    ax.legend()
    fig.tight_layout()
    paths.append(os.path.join(folder, "partial_recognition.png"))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def write_doc(res: dict, path: str, fig_paths: list[str], seconds: float) -> None:
    rel = [os.path.relpath(p, os.path.dirname(os.path.abspath(path))) for p in fig_paths]
    it, rc, cx, mm = res["interaction"], res["recognition"], res["contextual"], res["multi"]
    lines = [
        "# Partial observations and contexts (issue 12)",
        "",
        "Generated by `benchmarks/eval_partial.py` (do not edit by hand; rerun it). "
        f"Run time {seconds:.0f} s on one core.",
        "",
        "What is measured, and the API: `ProMP.estimate_phase`, `ProMP.condition_on_observation`, "
        "`promp.recognize`, `ProMP.demo_log_likelihood`, `promp.ProMPMixture`, "
        "`promp.ContextualProMP`, `promp predict`. Method notes are at the end.",
        "",
        "## 1. Synthetic Interaction ProMP",
        "",
        f"{it['n_train']} training and {it['n_test']} held-out movements of 2 human and 2 robot "
        "DoFs (shared latent amplitudes), durations uniform in [0.7, 1.3] s (+-30 %), 12 basis "
        "functions. The human DoFs of a held-out movement are observed from its onset up to a "
        "fraction of its duration; the robot DoFs are predicted for the whole movement "
        "(phase-aligned RMSE over 50 phases). Medians over the held-out movements.",
        "",
        f"![interaction]({rel[0]})",
        "",
        "| fraction observed | duration error | robot RMSE, estimated duration | "
        "robot RMSE, oracle duration | robot RMSE, prior |",
        "|---|---|---|---|---|",
    ]
    for k, f in enumerate(it["fractions"]):
        lines.append(
            f"| {100 * f:.0f} % | {100 * it['derr'][k]:.1f} % | {it['est'][k]:.4f} | "
            f"{it['oracle'][k]:.4f} | {it['prior'][k]:.4f} |"
        )
    lines += [
        "",
        "## 2. LASA recognition",
        "",
        f"{rc['n_shapes']} shapes, leave-one-demo-out ({rc['n_folds']} folds; the held-out "
        "demo's shape is refitted on its other demos, 20 basis functions, demos subsampled to "
        "100 steps). `promp.recognize` sees at most 15 samples of the observed prefix and their "
        "times since onset (20 candidate durations per model); the baseline is a 1-nearest-"
        "neighbour under dependent multivariate DTW (`dtaidistance.dtw_ndim`, C library) between "
        "the observed prefix and the same-fraction prefix of every training demo, so it is told "
        "how much of the movement it sees.",
        "",
        f"![recognition]({rel[1]})",
        "",
        "| fraction observed | promp.recognize | DTW 1-NN |",
        "|---|---|---|",
    ]
    for k, f in enumerate(rc["fractions"]):
        lines.append(
            f"| {100 * f:.0f} % | {100 * rc['promp'][k]:.1f} % | {100 * rc['dtw'][k]:.1f} % |"
        )
    lines += [
        "",
        "## 3. Contextual ProMPs against movement_primitives + gmr",
        "",
        f"Reaching movements to a 2-D goal (the context) whose via-height is `sin(3 g_x)`, "
        f"{cx['n_train']} training and {cx['n_test']} held-out contexts, 10 basis functions per "
        "DoF. promp: `ContextualProMP.fit` (EM over the joint with the weights latent, 3 "
        "restarts) and `.given(context)` (GMR moment-matched). movement_primitives 0.9.1: "
        "least-squares weights per demo, `gmr.GMM.from_samples` on [context, weights], "
        "`condition(...).to_mvn().mean`. Mean RMSE of the predicted mean trajectory.",
        "",
        "| model | components | RMSE (held-out contexts) | fit time (s) |",
        "|---|---|---|---|",
    ]
    for name, n, err, sec in cx["rows"]:
        lines.append(f"| {name} | {n} | {err:.4f} | {sec:.2f} |")
    lines += [
        "",
        "## 4. LASA Multi_Models_1-4: mixtures",
        "",
        f"{', '.join(mm['names'])}, leave-one-demo-out ({mm['n_folds']} folds), 20 basis "
        "functions, demos subsampled to 100 steps. Held-out log-likelihood per scalar sample "
        "(`demo_log_likelihood`: the demo on its own clock, phase-normalised; "
        "movement_primitives: the dense Gaussian of its `imitate` weight distribution (EM, at "
        "most 100 iterations) with its own noise variance). Shape metrics (similaritymeasures: "
        "DTW, discrete Frechet, area "
        "between curves; mm, lower is better) of the reproduction after observing the first "
        "10 % of the held-out demo (promp: `condition_on_observation` at the known phase, a "
        "mixture's most probable component afterwards; movement_primitives: `condition_position` "
        "on 5 of those samples with its noise variance). movement_primitives' held-out density is "
        "zero (-inf) because `imitate`'s noise variance is far below its own residuals (see "
        "[lasa.md](lasa.md)).",
        "",
        "| model | held-out log-lik / sample (mean) | DTW | Frechet | area |",
        "|---|---|---|---|---|",
    ]
    for name, d in mm["summary"].items():
        ll = "n/a" if d["ll"] is None else f"{d['ll']:.3f}"
        if d["ll_inf"]:
            ll += f" ({d['ll_inf']} of {mm['n_folds']} folds -inf, left out)"
        lines.append(f"| {name} | {ll} | {d['dtw']:.1f} | {d['frechet']:.2f} | {d['area']:.1f} |")
    lines += [
        "",
        "## Method notes",
        "",
        "- `estimate_phase` evaluates the exact marginal likelihood of the observed samples "
        "(the primitive's weight distribution, retimed to each candidate duration, with its "
        "observation noise) for every candidate in one batched Cholesky of the "
        "`(n_selected * n_basis)` Woodbury system, and a log-normal prior from the "
        "demonstrations' durations (`FitInfo.duration_log_mean/std`, log-std floored at 0.1), "
        "discretised on 50 log-spaced candidates over +-3.5 log-std. Candidates shorter than the "
        "observation have probability 0.",
        "- `condition_on_observation` conditions on all observed samples jointly in weight space "
        "(`I + L^T H^T R^-1 H L`, PSD by construction), exact without observation noise.",
        "- `ProMPMixture.fit` is the exact EM of a mixture of ProMPs with the weights latent; "
        "each component keeps `ProMP.fit`'s prior from the whole data's spread. "
        "`ContextualProMP.fit` is the same EM with a context-dependent mean per component.",
        '- Speed (`benchmarks/bench_partial.py`): see the section "Partial observations '
        '(issue 12)" of [benchmarks.md](benchmarks.md).',
    ]
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> dict:
    """Run the evaluation and write the page; return the results."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a tiny configuration (tests)")
    ap.add_argument("--out", default="docs/partial_observations.md")
    ap.add_argument("--figures", default="docs/figures")
    ap.add_argument("--cache", help="JSON file keeping finished experiments (resume a run)")
    args = ap.parse_args(argv)
    import json

    cached: dict = {}
    if args.cache and os.path.exists(args.cache):
        with open(args.cache, encoding="utf-8") as f:
            cached = json.load(f)
    start = time.perf_counter()
    shapes = _lasa(10, args.quick)
    res = {}
    for key, fn in (
        ("interaction", lambda: run_interaction(args.quick)),
        ("recognition", lambda: run_recognition(args.quick, shapes)),
        ("contextual", lambda: run_contextual(args.quick)),
        ("multi", lambda: run_multimodels(args.quick, shapes)),
    ):
        if key in cached:
            res[key] = {
                k: np.asarray(v) if isinstance(v, list) and k != "rows" and k != "names" else v
                for k, v in cached[key].items()
            }
            continue
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", promp.PlausibilityWarning)
            res[key] = fn()
        res[key]["seconds"] = time.perf_counter() - t0
        print(f"{key}: {res[key]['seconds']:.1f} s", file=sys.stderr, flush=True)
        if args.cache:
            cached[key] = {
                k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in res[key].items()
            }
            with open(args.cache, "w", encoding="utf-8") as f:
                json.dump(cached, f)
    paths = figures(res, args.figures)
    total = sum(float(r.get("seconds", 0.0)) for r in res.values())
    write_doc(res, args.out, paths, total or time.perf_counter() - start)
    print(f"wrote {args.out}", file=sys.stderr)
    return res


if __name__ == "__main__":
    main()
