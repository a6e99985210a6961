"""
Feedback control on a simulated 7-DoF arm
=========================================

Execute a ProMP feedback controller on the simulated 7-DoF arm, with and without a push.

Fits a joint-space ProMP to generated arm demonstrations, derives the discrete stochastic
feedback controller, runs it on the MuJoCo arm through inverse dynamics, pushes the arm at
mid-movement, and compares with an open-loop replay of the mean. Writes one PNG figure.

Run: python examples/arm_execution.py [--out arm_execution.png] [--n-rollouts 30]
(needs ``promp[sim,plot]``)
"""

from __future__ import annotations

import argparse

import numpy as np

import promp
from promp.sim import ArmSimulator, Push
from promp.sim.execute import (
    arm_demonstrations,
    execute_on_arm,
    position_deviation,
    recovery_time,
    replay_mean_feedforward,
)

SHOWN_JOINTS = (0, 1, 3)
PUSH = Push(0.5, 0.02, [0.0, -70.0, 0.0, 70.0, 0.0, 0.0, 0.0])  # joints 2 and 4


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="arm_execution.png", help="PNG file to write")
    ap.add_argument("--n-rollouts", type=int, default=30, help="closed-loop rollouts to draw")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    demos = arm_demonstrations(50, rng=args.seed)
    model = promp.ProMP.fit(demos.positions, promp.GaussianBasis(25), times=demos.times)
    dist = model.trajectory(np.linspace(0.0, 1.0, 101))  # dt = 10 ms
    controller = promp.FeedbackController.from_trajectory(dist)
    sim = ArmSimulator()

    rollouts = execute_on_arm(controller, args.n_rollouts, simulator=sim, rng=args.seed + 1)
    pushed = execute_on_arm(
        controller, 1, simulator=sim, push=PUSH, initial_state=dist.mean[0], noise=False
    )
    replay = replay_mean_feedforward(dist, simulator=sim, push=PUSH)

    end = PUSH.t_start + PUSH.duration
    z_fb = np.abs(position_deviation(dist, pushed.states))[0].max(axis=-1)
    z_ff = np.abs(position_deviation(dist, replay.states))[0].max(axis=-1)
    rec = recovery_time(dist, pushed.states, after=end)[0]
    inside = np.mean(np.abs(position_deviation(dist, rollouts.states)) < 2.0)

    from promp.plotting import plot_rollouts

    fig = plot_rollouts(
        dist,
        rollouts.states,
        n_show=args.n_rollouts,
        dofs=SHOWN_JOINTS,
        title="ProMP feedback control on the 7-DoF arm (MuJoCo, inverse dynamics)",
        extra=[
            (pushed.states[0], "k", "pushed, feedback"),
            (replay.states[0], "C2", "pushed, feed-forward mean replay"),
        ],
    )
    for ax, j in zip(fig.axes, SHOWN_JOINTS, strict=True):
        ax.axvspan(
            PUSH.t_start,
            end,
            color="0.3",
            alpha=0.25,
            lw=0,
            label="push" if j == SHOWN_JOINTS[0] else None,
        )
        lo, hi = (
            dist.position_mean[:, j] - 6 * dist.position_std[:, j],
            dist.position_mean[:, j] + 6 * dist.position_std[:, j],
        )
        ax.set_ylim(lo.min(), hi.max())  # the replay leaves the axes: it never comes back
        ax.set_ylabel(f"joint {j + 1} [rad]")
    fig.axes[0].legend(loc="best", fontsize=7)
    fig.savefig(args.out, dpi=120)
    print(
        f"{args.n_rollouts} rollouts: {100 * inside:.1f} % of joint positions inside the 2-std "
        f"band; push: peak {z_fb.max():.1f} std, back inside after {rec:.2f} s with feedback; "
        f"feed-forward replay {z_ff[-1]:.1f} std off at the end; figure written to {args.out}"
    )


if __name__ == "__main__":
    main()
