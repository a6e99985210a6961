"""promp: Probabilistic Movement Primitives (Paraschos, Neumann, Peters, Humanoids 2013)."""

from ._validation import PlausibilityWarning
from .basis import GaussianBasis, VonMisesBasis
from .control import (
    ClosedLoopMoments,
    ControllerRunner,
    ControlNoiseWarning,
    FeedbackController,
    GainWarning,
    ReachabilityWarning,
    Rollouts,
    closed_loop_moments,
    simulate,
)
from .demonstrations import Demonstrations
from .dmp import DMP, DMPController, DMPSimulation, simulate_dmp
from .gaussian import ConditioningError
from .io import ModelFileError, load
from .learning import ConvergenceWarning
from .phase import LinearPhase, SpeedProfilePhase
from .primitive import ProMP, ViaPoint, product
from .trajectory import TrajectoryDistribution, blend

__version__ = "0.1.0"

__all__ = [
    "DMP",
    "DMPController",
    "DMPSimulation",
    "Demonstrations",
    "ClosedLoopMoments",
    "ControllerRunner",
    "ControlNoiseWarning",
    "FeedbackController",
    "GainWarning",
    "ReachabilityWarning",
    "Rollouts",
    "closed_loop_moments",
    "simulate",
    "simulate_dmp",
    "ConditioningError",
    "ConvergenceWarning",
    "GaussianBasis",
    "LinearPhase",
    "ModelFileError",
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
