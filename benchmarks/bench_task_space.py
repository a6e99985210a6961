"""Benchmark: task-space conditioning of a 7-DoF, 20-basis primitive on one Cartesian point.

Times ``ProMP.condition_task`` (MuJoCo kinematics of the package's arm, exact and with a std,
position and full pose) against one joint-space ``ProMP.condition`` of the same primitive (the
floor: one linear-Gaussian update), and reports medians over repeats, the iterations, and the
load average (the machine may be shared: quote the ratio).

Run: OMP_NUM_THREADS=1 python benchmarks/bench_task_space.py [--repeats 50]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

import promp
from promp.sim import MujocoKinematics, load_arm_model
from promp.sim.execute import arm_demonstrations


def _median_ms(fn, repeats):
    """Median wall-clock and CPU (process) time in ms; CPU time excludes waiting for a core."""
    fn()  # warm up (imports, caches)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args(argv)
    demos = arm_demonstrations(50, rng=0)
    model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(20), times=demos.times)
    kin = MujocoKinematics(load_arm_model(), "ee")
    q = model.sample([0.6], 20, rng=1)[:, 0]
    pos, quat = kin.forward(q)
    it = iter(range(10**9))

    def pick():
        return next(it) % len(pos)

    warnings.simplefilter("ignore", promp.PlausibilityWarning)
    cases = {
        "condition_task, position, exact": lambda: model.condition_task(
            0.6, kin, position=pos[pick()]
        ),
        "condition_task, position, std 5 mm": lambda: model.condition_task(
            0.6, kin, position=pos[pick()], position_std=0.005
        ),
        "condition_task, full pose, exact": lambda: model.condition_task(
            0.6, kin, position=pos[i := pick()], orientation=quat[i]
        ),
        # a primitive reuses its last updates' gains for repeated via-point times; forgetting
        # them times one full update, the floor of an iteration that always makes new rows
        "joint-space condition (one update, the floor)": lambda: (
            model.__dict__.pop("_gain_cache", None),
            model.condition(0.6, position=q[pick()]),
        ),
        "kinematics: forward + jacobian of one posture": lambda: (
            kin.forward(q[0]),
            kin.jacobian(q[0]),
        ),
    }
    iters = [model.condition_task(0.6, kin, position=p).task_conditioning.n_iter for p in pos]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"7 DoFs x 20 basis functions (140 weights); load average {load:.2f}")
    print(
        f"iterations (exact position, 20 targets): median {np.median(iters):.0f}, max {max(iters)}"
    )
    floor = None
    rows = []
    for name, fn in cases.items():
        wall, cpu = _median_ms(fn, args.repeats)
        rows.append((name, wall, cpu))
        if name.startswith("joint-space"):
            floor = cpu
    for name, wall, cpu in rows:
        ratio = f"{cpu / floor:5.1f}x" if floor else ""
        print(f"{name:<48} median wall {wall:7.3f} ms, CPU {cpu:7.3f} ms  ({ratio} CPU)")


if __name__ == "__main__":
    main()
