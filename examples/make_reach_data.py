"""
Generate the sample reach recordings
====================================

Generate the sample recordings ``examples/data/reach/demo0.csv ... demo7.csv``.

Eight demonstrations of a 3-joint reach (shoulder, elbow, wrist; radians), each from its own
recording: different durations (1.6 to 2.4 s), sampling rates (15 to 25 Hz) and start times
(a robot's clock), with a little sensor noise. One file each, a header row ``t,shoulder,elbow,
wrist`` and one row per sample. They were generated once by this script and are committed;
run it again to regenerate them (the seed makes it deterministic):

    python examples/make_reach_data.py [--out examples/data/reach]
"""

from __future__ import annotations

import argparse
import os

import numpy as np


def reach(gen: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """One recording: times (n,) on the robot's clock and joint angles (n, 3)."""
    duration = gen.uniform(1.6, 2.4)
    rate = gen.uniform(15.0, 25.0)
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    s = np.clip(t / duration, 0.0, 1.0)
    smooth = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum-jerk progress 0 -> 1
    goal = np.array([0.9, -0.6, 0.3]) + gen.normal(0.0, [0.08, 0.06, 0.05])
    start = np.array([0.0, 0.2, 0.0]) + gen.normal(0.0, 0.02, 3)
    lift = gen.normal(0.25, 0.05) * np.sin(np.pi * s) ** 2  # the elbow lifts mid-way
    q = start + smooth[:, None] * (goal - start)
    q[:, 1] += lift
    q += 0.003 * gen.standard_normal(q.shape)
    t0 = gen.uniform(10.0, 100.0)  # the recording's clock does not start at 0
    return t0 + t, q


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "data", "reach"))
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    gen = np.random.default_rng(2013)
    for i in range(8):
        t, q = reach(gen)
        path = os.path.join(args.out, f"demo{i}.csv")
        np.savetxt(
            path,
            np.c_[t, q],
            delimiter=",",
            header="t,shoulder,elbow,wrist",
            comments="",
            fmt=["%.3f", "%.4f", "%.4f", "%.4f"],
        )
    print(f"wrote 8 demonstrations to {args.out}")


if __name__ == "__main__":
    main()
