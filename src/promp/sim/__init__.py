"""Simulated robots for executing ProMP controllers (optional extra ``promp[sim]``).

:mod:`promp.sim.arm`: a 7-DoF MuJoCo arm driven by inverse dynamics; :mod:`promp.sim.execute`:
the ProMP feedback controller executed on it, pushes, and a feed-forward replay for comparison;
:mod:`promp.sim.table_tennis`: ball flight, return planning, a racket arm and an analytical
player (imported on its own). Importing this package does not need MuJoCo; using a simulator
without it raises an ``ImportError`` naming ``pip install "promp[sim]"``.
"""

from promp.sim.arm import (
    ArmRun,
    ArmSimulator,
    Push,
    double_integrator_step_equivalent,
    load_arm_model,
)
from promp.sim.execute import (
    ArmRollouts,
    arm_demonstrations,
    execute_on_arm,
    position_deviation,
    recovery_time,
    replay_mean_feedforward,
)

__all__ = [
    "ArmRollouts",
    "ArmRun",
    "ArmSimulator",
    "Push",
    "double_integrator_step_equivalent",
    "arm_demonstrations",
    "execute_on_arm",
    "load_arm_model",
    "position_deviation",
    "recovery_time",
    "replay_mean_feedforward",
]
