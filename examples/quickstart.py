"""Fit a ProMP to generated demonstrations, condition it on a via-point, and plot it.

Run: python examples/quickstart.py [--out FIGURE.png]
"""

from __future__ import annotations

import argparse

import numpy as np

import promp


def make_demos(n_demos: int = 15, *, rng: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Two-DoF reaching demonstrations of different durations and sampling rates."""
    gen = np.random.default_rng(rng)
    demos, times = [], []
    for _ in range(n_demos):
        duration = gen.uniform(0.8, 1.2)
        t = np.linspace(0.0, duration, int(gen.integers(80, 120)))
        s = t / duration
        amp = gen.normal(1.0, 0.15)
        bump = gen.normal(0.3, 0.08)
        q1 = amp * (10 * s**3 - 15 * s**4 + 6 * s**5) + bump * np.sin(np.pi * s) ** 2
        q2 = 0.5 * np.sin(2 * np.pi * s) * gen.normal(1.0, 0.2) + 0.2 * s
        demos.append(np.stack([q1, q2], axis=1) + 0.005 * gen.standard_normal((t.size, 2)))
        times.append(t)
    return demos, times


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="quickstart.png")
    args = ap.parse_args(argv)
    demos, times = make_demos()
    model = promp.ProMP.fit(demos, promp.GaussianBasis(15), times=times)
    t_via = 0.6 * model.duration
    conditioned = model.condition(t_via, position=[1.0, -0.3], position_std=0.01)
    from promp.plotting import plot_primitive

    fig = plot_primitive(
        conditioned,
        demos=demos,
        demo_times=times,
        prior=model,
        n_samples=8,
        rng=1,
        title="ProMP conditioned on a via-point",
    )
    fig.savefig(args.out, dpi=120)
    print(
        f"fitted {model.n_dofs}-DoF ProMP to {len(demos)} demonstrations "
        f"(EM: {model.fit_info.n_iter} iterations); figure written to {args.out}"
    )


if __name__ == "__main__":
    main()
