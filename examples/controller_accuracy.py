"""How well the feedback controller reproduces the distributions users execute.

Run: python examples/controller_accuracy.py [--rollouts N] [--seeds S]
Prints the markdown tables quoted in docs/controller.md:

1. issue 10's table: primitives conditioned exactly on the start state, the start position,
   pinned at both ends, one exact via-point; plus blends of two primitives at rest. Error
   ``max_t |S_t - Sigma_t| / max_t Sigma_t`` on the variance of each state component, from the
   third step on, the worst component and seed; ``S`` from ``closed_loop_moments`` (exact) and
   the median std error of ``simulate`` rollouts (Monte Carlo);
2. the two designs on an unconditioned 2-DoF primitive at three step sizes.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import promp
from promp.control import FeedbackController, closed_loop_moments, simulate


def random_prior(seed: int, n_dofs: int, n_basis: int = 8, noise: float | None = None):
    r = np.random.default_rng(seed)
    nw = n_dofs * n_basis
    a = r.normal(size=(nw, nw)) * 0.3
    return promp.ProMP(
        basis=promp.GaussianBasis(n_basis),
        weight_mean=r.normal(size=nw),
        weight_cov=a @ a.T / nw + 0.02 * np.eye(nw),
        duration=1.0,
        observation_noise=None if noise is None else [noise] * n_dofs,
    )


def table_case(p: promp.ProMP, case: str) -> promp.ProMP:
    d = p.n_dofs
    y0 = p.trajectory([0.0]).mean[0]
    if case == "conditioned on the start position and velocity":
        return p.condition(0.0, position=y0[:d], velocity=y0[d:])
    if case == "conditioned on the start position only":
        return p.condition(0.0, position=y0[:d])
    if case == "pinned at the start and at the end":
        return p.condition(0.0, position=y0[:d]).condition(
            1.0, position=p.trajectory([1.0]).mean[0][:d]
        )
    if case == "one exact via-point at mid-movement":
        return p.condition(0.5, position=p.trajectory([0.5]).mean[0][:d] + 0.2)
    raise ValueError(case)


CASES = [
    "conditioned on the start position and velocity",
    "conditioned on the start position only",
    "pinned at the start and at the end",
    "one exact via-point at mid-movement",
]


def blend_at_rest(seed: int, n_dofs: int, t: np.ndarray, hard: bool):
    p1, p2 = random_prior(seed, n_dofs), random_prior(seed + 100, n_dofs)
    y0 = p1.trajectory([0.0]).mean[0][:n_dofs]
    qs = [p.condition(0.0, position=y0, velocity=np.zeros(n_dofs)) for p in (p1, p2)]
    act = np.stack([1 - t, t], axis=1)
    return promp.blend(qs, t, act if hard else 0.01 + 0.98 * act)


def exact_err(dist: promp.TrajectoryDistribution, **kw) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.ReachabilityWarning)
        ctl = FeedbackController.from_trajectory(dist, **kw)
    got = np.diagonal(closed_loop_moments(ctl).cov, axis1=1, axis2=2)[2:]
    want = np.diagonal(dist.cov, axis1=1, axis2=2)[2:]
    return float((np.abs(got - want).max(axis=0) / want.max(axis=0)).max())


def mc_err(dist: promp.TrajectoryDistribution, n: int) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.ReachabilityWarning)
        ctl = FeedbackController.from_trajectory(dist)
    x = simulate(ctl, n, rng=1).states
    sd = np.sqrt(np.maximum(np.diagonal(dist.cov, axis1=1, axis2=2), 0.0))[2:]
    ok = sd > 1e-6 * sd.max(axis=0)
    return float(np.median(np.abs(x.std(axis=0, ddof=1)[2:] / np.where(ok, sd, 1) - 1)[ok]))


def pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def issue_table(rollouts: int, seeds: int) -> None:
    print(
        "| primitive (all exact) | DoFs | 5 ms exact | 20 ms exact | 10 ms, 1-step delay, exact "
        f"| MC median std error, {rollouts} rollouts (5 ms / 20 ms) |"
    )
    print("|---|---|---|---|---|---|")
    rows = [
        (c, lambda s, d, t, c=c: table_case(random_prior(s, d), c).trajectory(t)) for c in CASES
    ]
    rows += [
        ("blend of two primitives at rest, soft (0.01 + 0.98 (1-t, t))",
         lambda s, d, t: blend_at_rest(s, d, t, hard=False)),
        ("blend of two primitives at rest, hard ((1-t, t))",
         lambda s, d, t: blend_at_rest(s, d, t, hard=True)),
    ]  # fmt: skip
    for name, make in rows:
        for d in (1, 3):
            cells = []
            for n, kw in ((201, {}), (51, {}), (101, {"sensor_delay": 1})):
                t = np.linspace(0, 1, n)
                cells.append(pct(max(exact_err(make(s, d, t), **kw) for s in range(seeds))))
            mc = [pct(mc_err(make(0, d, np.linspace(0, 1, n)), rollouts)) for n in (201, 51)]
            print(f"| {name} | {d} | " + " | ".join(cells) + f" | {mc[0]} / {mc[1]} |", flush=True)


def design_table(rollouts: int) -> None:
    p = random_prior(0, 2, n_basis=12, noise=1e-3)
    print(
        "| dt | design | exact cov. error (max / median) | exact mean error / std (max) "
        f"| MC cov. error, {rollouts} rollouts (max / median) | MC floor (max / median) |"
    )
    print("|---|---|---|---|---|---|")

    def rel(c: np.ndarray, ref: np.ndarray) -> np.ndarray:
        return np.linalg.norm(c - ref, axis=(1, 2)) / np.linalg.norm(ref, axis=(1, 2))

    def mc_cov(x: np.ndarray) -> np.ndarray:
        dev = x - x.mean(0)
        return np.einsum("rti,rtj->tij", dev, dev) / (x.shape[0] - 1)

    for dt in (0.02, 0.01, 0.001):
        t = np.linspace(0, 1, int(round(1 / dt)) + 1)
        dist = p.trajectory(t)
        rng = np.random.default_rng(1)
        chol = np.linalg.cholesky(dist.cov)
        x = dist.mean + np.einsum(
            "tij,rtj->rti", chol, rng.standard_normal((rollouts,) + dist.mean.shape)
        )
        floor = rel(mc_cov(x), dist.cov)[5:]
        std = np.sqrt(np.diagonal(dist.cov, axis1=1, axis2=2))
        for method in ("discrete", "continuous"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", promp.GainWarning)
                ctl = FeedbackController.from_trajectory(dist, method=method)
            cl = closed_loop_moments(ctl)
            e = rel(cl.cov, dist.cov)[5:]
            me = (np.abs(cl.mean - dist.mean) / std)[5:].max()
            mc = rel(mc_cov(simulate(ctl, rollouts, rng=2).states), dist.cov)[5:]
            print(
                f"| {dt * 1e3:g} ms | {method} "
                f"| {100 * e.max():.2f} % / {100 * np.median(e):.2f} % "
                f"| {me:.3f} | {100 * mc.max():.2f} % / {100 * np.median(mc):.2f} % "
                f"| {100 * floor.max():.2f} % / {100 * np.median(floor):.2f} % |",
                flush=True,
            )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rollouts", type=int, default=10_000)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args(argv)
    issue_table(args.rollouts, args.seeds)
    print()
    design_table(args.rollouts)


if __name__ == "__main__":
    main()
