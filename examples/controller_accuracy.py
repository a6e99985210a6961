"""
Accuracy of the controller designs
==================================

How well each controller design reproduces a distribution, exactly and by Monte Carlo.

Run: python examples/controller_accuracy.py [--rollouts N]
Prints the markdown table quoted in docs/controller.md.
"""

from __future__ import annotations

import argparse

import numpy as np

import promp
from promp.control import FeedbackController, closed_loop_moments, simulate


def random_promp(seed: int, n_dofs: int = 2, n_basis: int = 12) -> promp.ProMP:
    r = np.random.default_rng(seed)
    nw = n_dofs * n_basis
    a = r.normal(size=(nw, nw)) * 0.3
    return promp.ProMP(
        basis=promp.GaussianBasis(n_basis),
        weight_mean=r.normal(size=nw),
        weight_cov=a @ a.T / nw + 0.02 * np.eye(nw),
        duration=1.0,
        observation_noise=[1e-3] * n_dofs,
    )


def rel_err(c: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.linalg.norm(c - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rollouts", type=int, default=10_000)
    args = ap.parse_args(argv)
    p = random_promp(0)
    print(
        "| dt | design | exact cov. error (max / median) | exact mean error / std (max) "
        f"| MC cov. error, {args.rollouts} rollouts (max / median) | MC floor (max / median) |"
    )
    print("|---|---|---|---|---|---|")
    for dt in (0.02, 0.01, 0.001):
        t = np.linspace(0, 1, int(round(1 / dt)) + 1)
        dist = p.trajectory(t)
        rng = np.random.default_rng(1)
        chol = np.linalg.cholesky(dist.cov)
        x = dist.mean + np.einsum(
            "tij,rtj->rti", chol, rng.standard_normal((args.rollouts,) + dist.mean.shape)
        )
        floor = rel_err(
            np.einsum("rti,rtj->tij", x - x.mean(0), x - x.mean(0)) / (args.rollouts - 1), dist.cov
        )[5:]
        std = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
        for method in ("discrete", "continuous"):
            ctl = FeedbackController.from_trajectory(dist, method=method)
            cl = closed_loop_moments(ctl)
            e = rel_err(cl.cov, dist.cov)[5:]
            me = (np.abs(cl.mean - dist.mean) / std)[5:].max()
            s = simulate(ctl, args.rollouts, rng=2).states
            mc = rel_err(
                np.einsum("rti,rtj->tij", s - s.mean(0), s - s.mean(0)) / (args.rollouts - 1),
                dist.cov,
            )[5:]
            print(
                f"| {dt * 1e3:g} ms | {method} "
                f"| {100 * e.max():.2f} % / {100 * np.median(e):.2f} % "
                f"| {me:.3f} | {100 * mc.max():.2f} % / {100 * np.median(mc):.2f} % "
                f"| {100 * floor.max():.2f} % / {100 * np.median(floor):.2f} % |",
                flush=True,
            )


if __name__ == "__main__":
    main()
