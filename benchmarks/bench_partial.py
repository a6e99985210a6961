#!/usr/bin/env python
"""Speed of the partial-observation operations of issue 12, on one core.

Run from the repository root (``OMP_NUM_THREADS=1`` etc. are set here before numpy loads)::

    PYTHONPATH=src python benchmarks/bench_partial.py            # prints a Markdown table
    PYTHONPATH=src python benchmarks/bench_partial.py --quick    # fewer repeats, smaller EM

Targets (the issue's):

* ``estimate_phase`` over 50 candidate durations, 7-DoF 50-basis primitive, 300 observed
  samples of 3 DoFs: <= 20 ms;
* ``recognize`` over 30 LASA models (one per shape, 20 basis, 100 observed samples of 2 DoFs):
  <= 50 ms;
* ``ProMPMixture.fit`` at 200 demos x 7 DoFs x 1000 steps x 50 basis, 3 components: <= 3x one
  ``ProMP.fit`` on the same data (three patterns: ``bench.make_data`` with three seeds).

Each cell is the median of repeated runs after one warm-up, wall time (``time.perf_counter``)
and CPU time of this process (``time.process_time``; on a shared machine the closer measure
of one core's work); the EM row reports the ratio of wall medians and the iterations of both
fits (EM iterations are the cost unit). The machine's load average and a 1-thread dgemm rate
at the start and the end say how shared the machine was.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ[_v] = "1"

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__)))
from bench import make_data  # noqa: E402

import promp  # noqa: E402


def median_times(f, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time of ``f()`` in seconds over ``repeats`` runs after a warm-up."""
    f()
    ts, cs = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return float(np.median(ts)), float(np.median(cs))


def median_time(f, repeats: int) -> float:
    """Median wall time of ``f()`` in seconds over ``repeats`` runs after one warm-up."""
    return median_times(f, repeats)[0]


def bench_estimate_phase(repeats: int) -> dict:
    t, y = make_data(40, 7, 400, seed=1)
    model = promp.ProMP.fit(list(y), promp.GaussianBasis(50), dt=t[1], max_iter=50)
    obs_t = np.linspace(0.0, 0.5, 300)  # the first half, at the model's nominal duration
    obs = model.mean_positions(obs_t)[:, :3]
    sec, cpu = median_times(lambda: model.estimate_phase(obs, obs_t, dofs=[0, 1, 2]), repeats)
    return {
        "op": "estimate_phase: 50 candidates, 7 DoFs x 50 basis, 300 samples of 3 DoFs",
        "median_ms": 1e3 * sec,
        "cpu_ms": 1e3 * cpu,
        "target": "<= 20 ms",
    }


def bench_recognize(repeats: int) -> dict:
    from promp.datasets import lasa_names, load_lasa

    models = []
    obs = None
    for name in lasa_names():
        shape = load_lasa(name)
        demos = [y[::10] for y in shape.positions]
        times = [t[::10] for t in shape.times]
        models.append(promp.ProMP.fit(demos, promp.GaussianBasis(20), times=times))
        if obs is None:
            obs = (demos[0][:30], times[0][:30])  # 30 % of a demo (100 samples of 1000)
    y, t = obs
    sec, cpu = median_times(lambda: promp.recognize(models, y, t), repeats)
    return {
        "op": "recognize: 30 LASA models (20 basis), 30 samples of 2 DoFs",
        "median_ms": 1e3 * sec,
        "cpu_ms": 1e3 * cpu,
        "target": "<= 50 ms",
    }


def bench_mixture(repeats: int, quick: bool) -> dict:
    n, d, steps, k = (60, 7, 300, 25) if quick else (200, 7, 1000, 50)
    # three patterns (a mixture's use case): the reference generator with three seeds
    sizes = (n - 2 * (n // 3), n // 3, n // 3)
    demos = [yy for i, m in enumerate(sizes) for yy in make_data(m, d, steps, seed=2 + i)[1]]
    t = np.linspace(0.0, 1.0, steps)
    b = promp.GaussianBasis(k)
    fit_iters, mix_iters = [], []

    def one():
        fit_iters.append(promp.ProMP.fit(demos, b, dt=t[1]).fit_info.n_iter)

    def mix():
        mix_iters.append(promp.ProMPMixture.fit(demos, b, 3, dt=t[1], rng=0).fit_info["n_iter"])

    a, a_cpu = median_times(one, repeats)
    m, m_cpu = median_times(mix, repeats)
    return {
        "op": f"ProMPMixture.fit 3 components vs ProMP.fit: {n} demos x {d} DoFs x {steps} "
        f"steps x {k} basis",
        "median_ms": 1e3 * m,
        "cpu_ms": 1e3 * m_cpu,
        "ratio": m / a,
        "cpu_ratio": m_cpu / a_cpu,
        "promp_fit_ms": 1e3 * a,
        "iterations": (int(np.median(fit_iters)), int(np.median(mix_iters))),
        "target": "<= 3x ProMP.fit",
    }


def dgemm_gflops() -> float:
    """The machine's 1-thread dgemm rate now (1000 x 1000), a yardstick for shared machines."""
    a = np.random.default_rng(0).standard_normal((1000, 1000))
    sec = median_time(lambda: a @ a, 5)
    return 2e9 / sec / 1e9


def main(argv: list[str] | None = None) -> list[dict]:
    """Run the three benchmarks and print a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, a smaller EM size")
    args = ap.parse_args(argv)
    r = 3 if args.quick else 15
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f} at the start".format(*os.getloadavg()))
    print(f"dgemm (1000 x 1000, 1 thread): {dgemm_gflops():.1f} GFLOP/s at the start")
    rows = [
        bench_estimate_phase(r),
        bench_recognize(r),
        bench_mixture(1 if args.quick else 3, args.quick),
    ]
    print(f"dgemm (1000 x 1000, 1 thread): {dgemm_gflops():.1f} GFLOP/s at the end")
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f} at the end".format(*os.getloadavg()))
    print()
    print("| operation | median (wall) | median (CPU) | target |")
    print("|---|---|---|---|")
    for row in rows:
        cell = f"{row['median_ms']:.1f} ms"
        cpu = f"{row['cpu_ms']:.1f} ms"
        if "ratio" in row:
            cell += (
                f" = {row['ratio']:.2f} x ProMP.fit ({row['promp_fit_ms']:.0f} ms; EM "
                f"iterations {row['iterations'][0]} vs {row['iterations'][1]})"
            )
            cpu += f" = {row['cpu_ratio']:.2f} x"
        print(f"| {row['op']} | {cell} | {cpu} | {row['target']} |")
    return rows


if __name__ == "__main__":
    main()
