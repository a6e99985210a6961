"""Leave-one-out evaluation of promp's learners on the 30 LASA handwriting shapes.

Run: python examples/lasa_evaluation.py [--out FIGURE.png] [--shapes A,B,...] [--n-basis K]
Prints the markdown table quoted in docs/lasa.md and writes a figure of a few shapes: the
training demonstrations, the EM model's mean +/- 2 std, a held-out demonstration and the
prediction after conditioning on its start point. Needs the optional extras
``promp[lasa,plot]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import promp
from promp.datasets import lasa_names, load_lasa
from promp.experiments.lasa_evaluation import lasa_leave_one_out, map_times

FIGURE_SHAPES = ("Angle", "CShape", "Multi_Models_1", "Sshape")
HELD_OUT = 6  # the demonstration the figure holds out (0-based)


def plot_shapes(names: tuple[str, ...], n_basis: int, out: str) -> None:
    """One row per shape: x(t), y(t) and the pen path in the plane."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from promp.plotting import band

    fig, axes = plt.subplots(
        len(names),
        3,
        figsize=(11, 2.6 * len(names) + 0.4),
        squeeze=False,
        gridspec_kw={"width_ratios": [1.2, 1.2, 1.0]},
    )
    for row, name in zip(axes, names, strict=True):
        shape = load_lasa(name)
        train = [i for i in range(shape.n_demos) if i != HELD_OUT]
        model = promp.ProMP.fit(
            [shape.positions[i] for i in train],
            promp.GaussianBasis(n_basis),
            times=[shape.times[i] for i in train],
        )
        y = shape.positions[HELD_OUT]
        t = map_times(shape.times[HELD_OUT], model.duration)
        cond = model.condition(0.0, position=y[0], position_std=model.observation_noise)
        prior, post = model.trajectory(t), cond.trajectory(t)
        for d, ax in enumerate(row[:2]):
            for j, i in enumerate(train):
                ax.plot(
                    map_times(shape.times[i], model.duration),
                    shape.positions[i][:, d],
                    color="0.6",
                    lw=0.7,
                    label="training demos" if j == 0 else None,
                )
            band(ax, t, prior.position_mean[:, d], prior.position_std[:, d], "C0", "EM")
            ax.plot(t, post.position_mean[:, d], color="C3", lw=1.6, label="conditioned on start")
            ax.plot(t, y[:, d], "k--", lw=1.2, label="held-out demo")
            ax.set_ylabel(f"{name}\n{'xy'[d]} [mm]" if d == 0 else "y [mm]")
        ax = row[2]
        for i in train:
            ax.plot(*shape.positions[i].T, color="0.6", lw=0.7)
        cov = prior.cov[:, :2, :2]
        for k in np.linspace(0, t.size - 1, 14).astype(int):  # 2-std ellipses of the model
            w, v = np.linalg.eigh(cov[k])
            ang = np.linspace(0, 2 * np.pi, 60)
            ell = (v * (2 * np.sqrt(np.maximum(w, 0.0)))) @ np.stack([np.cos(ang), np.sin(ang)])
            ax.plot(
                prior.position_mean[k, 0] + ell[0],
                prior.position_mean[k, 1] + ell[1],
                color="C0",
                lw=0.6,
                alpha=0.7,
            )
        ax.plot(*prior.position_mean.T, color="C0", lw=2)
        ax.plot(*post.position_mean.T, color="C3", lw=1.6)
        ax.plot(*y.T, "k--", lw=1.2)
        ax.plot(*y[0], "ko", ms=4)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [mm]")
    for ax in axes[-1, :2]:
        ax.set_xlabel("t [s] (mapped onto the model's duration)")
    axes[0, 0].legend(loc="best", fontsize=7)
    fig.suptitle(
        f"LASA: EM ProMP ({n_basis} Gaussians per DoF) from 6 demonstrations, "
        f"mean ± 2 std; demo {HELD_OUT + 1} held out",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=72)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="lasa.png", help="figure file (PNG)")
    ap.add_argument("--shapes", default=None, help="comma-separated shapes (default all 30)")
    ap.add_argument("--figure-shapes", default=",".join(FIGURE_SHAPES))
    ap.add_argument("--n-basis", type=int, default=25)
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args(argv)
    names = lasa_names() if args.shapes is None else tuple(args.shapes.split(","))
    t0 = time.perf_counter()
    ev = lasa_leave_one_out(names, n_basis=args.n_basis, progress=args.progress)
    seconds = time.perf_counter() - t0
    print(ev.to_markdown())
    em_wins = sum(
        ev.result(n, "em").mean_log_likelihood > ev.result(n, "two_stage").mean_log_likelihood
        for n in ev.names
    )
    folds = sum(
        int(np.sum(ev.result(n, "em").log_likelihood > ev.result(n, "two_stage").log_likelihood))
        for n in ev.names
    )
    ranks = {
        m: sorted({int(x) for n in ev.names for x in ev.result(n, m).weight_cov_rank})
        for m in ev.methods
    }
    unconverged = sum(int(np.sum(~r.converged)) for r in ev.results)
    helped = sum(
        ev.result(n, "em").mean_rmse_conditioned < ev.result(n, "em").mean_rmse for n in ev.names
    )
    print()
    print(
        f"n_basis = {ev.n_basis} per DoF ({2 * ev.n_basis} weights), {len(ev.names)} shapes "
        f"x 7 folds, {seconds:.1f} s. Held-out times: {ev.time_mapping}."
    )
    print(
        f"EM > two-stage held-out log-likelihood: {em_wins}/{len(ev.names)} shapes, "
        f"{folds}/{7 * len(ev.names)} folds. Weight-covariance ranks: {ranks}. "
        f"Unconverged EM fits: {unconverged}."
    )
    print(f"Conditioning on the start lowers EM's mean RMSE on {helped}/{len(ev.names)} shapes.")
    fig_names = tuple(s for s in args.figure_shapes.split(",") if s)
    if fig_names:
        plot_shapes(fig_names, args.n_basis, args.out)
        print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
