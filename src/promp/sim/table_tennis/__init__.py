"""Simulated table tennis (seed Section IV-A, Fig. 5): ball flight, a racket arm and an analytical
player that generates hitting demonstrations.

Frame and units: metres and seconds in the table frame. The table top is the rectangle
``|x| <= 0.7625``, ``|y| <= 1.37`` at height ``z = 0.76``; the net stands at ``y = 0``. The robot
plays from ``y < -1.37`` (its half is ``y < 0``), the opponent's half is ``y > 0``. Positions
and velocities are ``(..., 3)``; a batch of balls is ``(n_balls, 3)``, a trajectory of a batch
``(n_balls, n_steps + 1, 3)``, time first within a ball. Joint states are
``[q_1..q_7, qd_1..qd_7]``.

The package, bottom up (each module imports only those above it):

- :mod:`~promp.sim.table_tennis.ball`: the table, the ball model, the racket impact and the
  vectorised ball flight (:func:`simulate_ball`);
- :mod:`~promp.sim.table_tennis.planning`: the predicted hitting state (:func:`predict_hit`),
  the outgoing velocity for a target (:func:`solve_return`) and the racket that produces it
  (:func:`racket_for_return`);
- :mod:`~promp.sim.table_tennis.racket_arm`: the MuJoCo arm holding the racket
  (:class:`RacketArm`) and the racket resampled on the ball's grid;
- :mod:`~promp.sim.table_tennis.player`: the analytical player (:class:`AnalyticalPlayer`)
  and its quintic strokes.

The ball does not act on the arm (its momentum is negligible), so an episode is simulated as:
the arm runs first (:class:`RacketArm`, MuJoCo inverse dynamics through
:class:`promp.sim.ArmSimulator`), its racket trajectory is recorded, then the ball is simulated
against that trajectory.

Simplifications (beyond those of each module): no spin, no Magnus force, no ball-racket
friction, a point contact detected on the 1 ms grid, the net as a thin wall, the racket
trajectory linearly resampled from the control period onto the ball's 1 ms grid (positions by
cubic Hermite interpolation with the measured velocities).

References
----------
A. Paraschos, G. Neumann, J. Peters, "A probabilistic approach to robot trajectory generation",
Humanoids 2013, Section IV-A and Fig. 5-6.
K. Muelling, J. Kober, J. Peters, "A biomimetic approach to robot table tennis", Adaptive
Behavior 19(5), 2011 (the analytical player).
"""

from promp.sim.table_tennis.ball import (
    BallFlight,
    BallModel,
    RacketTrajectory,
    Table,
    impact,
    simulate_ball,
)
from promp.sim.table_tennis.planning import (
    HitPrediction,
    predict_hit,
    racket_for_return,
    solve_return,
)
from promp.sim.table_tennis.player import (
    Q_NOMINAL,
    Q_REST,
    AnalyticalPlayer,
    HittingPlan,
    quintic,
)
from promp.sim.table_tennis.racket_arm import (
    ArmRunResult,
    IKResult,
    RacketArm,
    RacketStates,
    load_tt_arm_model,
    perturbed_model,
    racket_on_ball_grid,
)

__all__ = [
    "Q_NOMINAL",
    "Q_REST",
    "AnalyticalPlayer",
    "ArmRunResult",
    "BallFlight",
    "BallModel",
    "HitPrediction",
    "HittingPlan",
    "IKResult",
    "RacketArm",
    "RacketStates",
    "RacketTrajectory",
    "Table",
    "impact",
    "load_tt_arm_model",
    "perturbed_model",
    "predict_hit",
    "quintic",
    "racket_for_return",
    "racket_on_ball_grid",
    "simulate_ball",
    "solve_return",
]
