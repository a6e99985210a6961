"""Controller speed: gains + rollouts, and the per-step ``control()`` call (medians).

Run: OMP_NUM_THREADS=1 python benchmarks/bench_controller.py [--sizes small,medium,large]

The setup is benchmarks/bench.py's: its synthetic demonstrations (``make_data``), the peers'
basis, the default EM fit. Per size it times, as medians over repeats:

- gains: ``FeedbackController.from_trajectory`` of the trajectory on the demonstrations' grid,
  for the unconditioned primitive and for the primitive conditioned exactly on its start state
  (the robot's own state), and with a one-step sensor delay;
- 1000 closed-loop rollouts (``simulate``);
- one ``control(step, state)`` call, and one ``ControllerRunner.step`` call.

Targets (issue 10): gains + 1000 rollouts <= 0.5 s at the large size; ``control()`` <= 20 us.
Timings on a shared machine are noisy: compare the ratios within one run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench import SIZES, machine_yardstick, make_data  # noqa: E402

import promp  # noqa: E402


def median_time(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def fmt(s: float) -> str:
    return f"{s * 1e6:.1f} us" if s < 1e-3 else f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.2f} s"


def bench_size(size: str, repeats: int) -> str:
    """One table row: medians for one of bench.py's sizes."""
    cfg = SIZES[size]
    t, y = make_data(cfg["N"], cfg["D"], cfg["T"])
    k, d = cfg["K"], cfg["D"]
    basis = promp.GaussianBasis(k, width=-1.0 / (8.0 * k**2 * np.log(0.7)))
    p = promp.ProMP.fit(y, basis, dt=float(t[1] - t[0]))
    dist = p.trajectory(t)
    y0 = dist.mean[0]
    exact = p.condition(0.0, position=y0[:d], velocity=y0[d:]).trajectory(t)
    r = repeats
    g = median_time(lambda: promp.FeedbackController.from_trajectory(dist), r)
    ge = median_time(lambda: promp.FeedbackController.from_trajectory(exact), r)
    gd = median_time(
        lambda: promp.FeedbackController.from_trajectory(dist, sensor_delay=1), max(r // 2, 1)
    )
    ctl = promp.FeedbackController.from_trajectory(dist)
    sim = median_time(lambda: promp.simulate(ctl, 1000, rng=0), r)
    both = median_time(
        lambda: promp.simulate(promp.FeedbackController.from_trajectory(dist), 1000, rng=0), r
    )
    state = y0 + 0.01
    n_calls = 2000
    per = [
        median_time(lambda: [ctl.control(i % (ctl.n_steps - 1), state) for i in range(200)], 1)
        / 200
        for _ in range(n_calls // 200)
    ]
    c_call = statistics.median(per)

    def run_loop() -> None:
        run = promp.ControllerRunner(ctl, initial_state=y0)
        for _ in range(ctl.n_steps - 1):
            run.step(state)

    rs = median_time(run_loop, 3) / (ctl.n_steps - 1)
    return (
        f"| {size} (N={cfg['N']}, D={d}, T={cfg['T']}, K={k}) | {fmt(g)} | {fmt(ge)} "
        f"| {fmt(gd)} | {fmt(sim)} | {fmt(both)} | {fmt(c_call)} | {fmt(rs)} |"
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--sizes", default="small,medium,large")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, load {os.getloadavg()}")
    print("yardstick before: dgemm {:.1f} GFLOP/s, copy {:.1f} GB/s".format(*machine_yardstick()))
    print(
        "| size | gains | gains, exact start | gains, 1-step delay | 1000 rollouts "
        "| gains + 1000 rollouts | control() | runner.step |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for size in args.sizes.split(","):
        print(bench_size(size, args.repeats), flush=True)
    print("yardstick after: dgemm {:.1f} GFLOP/s, copy {:.1f} GB/s".format(*machine_yardstick()))
    print(f"load {os.getloadavg()}")


if __name__ == "__main__":
    main()
