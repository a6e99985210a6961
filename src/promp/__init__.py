"""promp: Probabilistic Movement Primitives (Paraschos, Neumann, Peters, Humanoids 2013)."""

from ._validation import PlausibilityWarning
from .basis import GaussianBasis, VonMisesBasis
from .contextual import ContextualProMP
from .control import (
    ClosedLoopMoments,
    FeedbackController,
    Rollouts,
    closed_loop_moments,
    simulate,
)
from .dmp import DMP, DMPSimulation, simulate_dmp
from .fitting import FitInfo
from .gaussian import ConditioningError
from .io import ModelFileError, load
from .learning import ConvergenceWarning, EMPrior
from .mixture import ProMPMixture
from .phase import LinearPhase, SpeedProfilePhase
from .phase_estimation import PhaseEstimate, PhaseSupportError, recognize
from .primitive import ProMP, ViaPoint, product
from .trajectory import TrajectoryDistribution, blend

__version__ = "0.1.0"

__all__ = [
    "DMP",
    "DMPSimulation",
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
    "GaussianBasis",
    "LinearPhase",
    "ModelFileError",
    "PlausibilityWarning",
    "ProMP",
    "ProMPMixture",
    "ContextualProMP",
    "PhaseEstimate",
    "PhaseSupportError",
    "recognize",
    "SpeedProfilePhase",
    "TrajectoryDistribution",
    "ViaPoint",
    "VonMisesBasis",
    "__version__",
    "blend",
    "load",
    "product",
]
