"""promp: Probabilistic Movement Primitives (Paraschos, Neumann, Peters, Humanoids 2013)."""

from ._validation import PlausibilityWarning
from .basis import GaussianBasis, VonMisesBasis
from .control import (
    ClosedLoopMoments,
    FeedbackController,
    Rollouts,
    closed_loop_moments,
    simulate,
)
from .demonstrations import Demonstrations
from .dmp import DMP, DMPController, DMPSimulation, simulate_dmp
from .fitting import FitInfo
from .gaussian import ConditioningError
from .io import ModelFileError, load
from .kinematics import Kinematics, PlanarArm
from .learning import ConvergenceWarning, EMPrior
from .orientation import OrientationProMP, OrientationTrajectory
from .phase import LinearPhase, SpeedProfilePhase
from .primitive import ProMP, ViaPoint, product
from .task_space import TaskConditioning, TaskTrajectory
from .trajectory import TrajectoryDistribution, blend

__version__ = "0.1.0"

__all__ = [
    "DMP",
    "DMPController",
    "DMPSimulation",
    "Demonstrations",
    "ClosedLoopMoments",
    "FeedbackController",
    "Rollouts",
    "closed_loop_moments",
    "simulate",
    "simulate_dmp",
    "ConditioningError",
    "ConvergenceWarning",
    "EMPrior",
    "FitInfo",
    "Kinematics",
    "PlanarArm",
    "TaskConditioning",
    "TaskTrajectory",
    "GaussianBasis",
    "LinearPhase",
    "ModelFileError",
    "OrientationProMP",
    "OrientationTrajectory",
    "PlausibilityWarning",
    "ProMP",
    "SpeedProfilePhase",
    "TrajectoryDistribution",
    "ViaPoint",
    "VonMisesBasis",
    "__version__",
    "blend",
    "load",
    "product",
]
